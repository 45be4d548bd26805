"""The model-form study of Sec. 5 (issue 18): which modelling choices decide the impact
forces and the ratios ``r = F_fivebar / F_rmin``.

**Options** (:data:`MODEL_OPTIONS`): the modelling choices the study varies, each a
:class:`rmin_pin.impact.scenario.model_options.ModelOption` with its plausible range and the
source of that range. The registry is a plain tuple; a module that implements new
options concatenates its own tuple here (``MODEL_OPTIONS = BASE_OPTIONS + ...``).

**Plan** (:func:`study_plan`): the default model once, then every option at each of
its values, *one at a time* from the default model, for every scenario (robot x body
part x configuration of Table 4 x speed ``ve(tc)``). A value equal to the option's
default is the default model's run (not computed twice). Each run has a unique key
naming the model variant and the scenario, e.g. ``foam_restitution=0.3__rmin_Co_head_1.00``.

**Runner** (:func:`run_model_study`): the runs go through the impact campaign's runner
(:func:`rmin_pin.impact.studies.campaign.run_campaign`: processes, one record per run written
atomically with a digest under ``<out>/scenarios/<key>.json``, stored records reused,
so a killed study continues where it stopped; the body parts and model variants that
share an approach share its computation). A scenario that cannot run (motor
saturation, a contact off the intended link, a link collision) is recorded with its
reason and appears as ``failed`` in the tables. Then the tables of
:mod:`rmin_pin.impact.studies.model_study_table` (``runs.csv``, ``forces.csv``, ``ratios.csv``,
``tornado_<ratio>.csv``) and ``study.json`` are written; the tornado figures are
:mod:`rmin_pin.viz.plots_model_study`'s (``rmin-pin impact-study`` writes them).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from rmin_pin.errors import InputError, RMinError
from rmin_pin.executor import Executor, check_processes
from rmin_pin.files import atomic_write_text, directory_lock, output_directory
from rmin_pin.impact.contact.ifmd import IFMD, Foam
from rmin_pin.impact.scenario.contact_options import CONTACT_OPTIONS
from rmin_pin.impact.scenario.model_options import ModelOption, apply_option
from rmin_pin.impact.scenario.robot_model import ROBOT_OPTIONS
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.impact.studies.campaign import run_campaign
from rmin_pin.impact.studies.model_study_table import (
    DEFAULT,
    RunRow,
    TornadoRow,
    influence_summary,
    ratio_table,
    run_rows,
    tornado_table,
    value_label,
    write_tables,
)

__all__ = [
    "BASE_OPTIONS",
    "MODEL_OPTIONS",
    "STUDY_ROBOTS",
    "STUDY_BODIES",
    "STUDY_CONFIGS",
    "STUDY_SPEEDS",
    "UnknownOptionError",
    "StudyRun",
    "ModelStudy",
    "select_options",
    "value_label",
    "study_plan",
    "run_model_study",
]

STUDY_ROBOTS = ("rmin", "fivebar")
STUDY_BODIES = ("head", "leg", "belly")
STUDY_CONFIGS = ("Co", "Cp", "So", "Sp")
STUDY_SPEEDS = (1.0, 2.0)  # [m/s], ve(tc)


def _default(cls: type, name: str) -> Any:
    """Default of the dataclass field ``cls.name``: today's model, one source of truth."""
    (f,) = (f for f in fields(cls) if f.name == name)
    if f.default is MISSING:  # pragma: no cover - every varied field has a default
        raise TypeError(f"{cls.__name__}.{name} has no default")
    return f.default


#: The options of today's model (issue 18, step 1), one at a time from the default.
BASE_OPTIONS: tuple[ModelOption, ...] = (
    ModelOption(
        "foam_restitution", "ifmd.restitution", _default(IFMD, "restitution"), (0.3, 0.8),
        unit="-", group="foam",
        description="coefficient of restitution e of the foam at 1 m/s (Hunt-Crossley "
        "damping chi = 3 (1 - e) / (2 v_ref))",
        source="not measured in the paper; 0.3-0.8 spans the rebound resilience of soft "
        "elastomers and flexible foams (rebound tests such as ISO 4662 for rubber, "
        "ISO 8307 for flexible foam); docs/impact.md, 'Foam'",
    ),  # fmt: skip
    ModelOption(
        "face_width", "ifmd.face_width", _default(IFMD, "face_width"), (0.03, 0.08),
        unit="m", group="ifmd",
        description="width of the impactor face (foam pad) in the plane of motion",
        source="not given in the paper (Sec. 5.1.2, Fig. 9 shows the impactor without "
        "dimensions); 50 mm is assumed (docs/impact.md, 'Face'), 30-80 mm an assumed span "
        "of pad widths around it, wider than the 20-30 mm tubes it meets",
    ),  # fmt: skip
    ModelOption(
        "foam_relation", "ifmd.foam_relation", _default(Foam, "relation"), ("gent", "qi"),
        unit="", group="foam",
        description="Shore A hardness -> Young modulus of the foam",
        source="Gent (1958), Trans. Inst. Rubber Ind. 34, 46-57; Qi, Joyce & Boyce (2003), "
        "Rubber Chem. Technol. 76, 419-435 (impact/contact/ifmd.py)",
    ),  # fmt: skip
    ModelOption(
        "ifmd_orientation", "scenario.orientation", _default(ImpactScenario, "orientation"),
        ("table", "normal"), unit="", group="ifmd",
        description="IFMD axis along theta_c of Table 4 or normal to the distal arm at impact",
        source="Table 4 prints theta_c; Sec. 5.2.1 says the IFMD is placed normal to the "
        "distal arm; the two differ by a few degrees (docs/impact.md)",
    ),  # fmt: skip
    ModelOption(
        "detector_threshold", "scenario.detector_threshold",
        _default(ImpactScenario, "detector_threshold"),
        (math.radians(0.25), math.radians(2.0)), unit="rad", group="detector",
        description="motor tracking error that detects the impact and switches the "
        "controller to gravity compensation",
        source="the prototype's detector is not described (Sec. 5.1.1); 0.5 deg is "
        "assumed, above the free-motion tracking errors (at most 0.3 deg, docs/impact.md); "
        "0.25 deg is close to them, 2 deg a coarse threshold",
    ),  # fmt: skip
    ModelOption(
        "dt_contact", "scenario.dt_contact", _default(ImpactScenario, "dt_contact"),
        (_default(ImpactScenario, "dt_contact") / 2,), unit="s", group="numerics",
        description="RK4 step near the foam, halved (a check: should not move the results)",
        source="numerical check",
    ),  # fmt: skip
    ModelOption(
        "n_strips", "ifmd.n_strips", _default(IFMD, "n_strips"),
        (2 * _default(IFMD, "n_strips"),), unit="-", group="numerics",
        description="strips across the impactor face, doubled (a check: should not move "
        "the results)",
        source="numerical check",
    ),  # fmt: skip
)

#: The registry of the study: today's options, the pad and IFMD options
#: (:mod:`rmin_pin.impact.scenario.contact_options`) and the robot-side ones
#: (:mod:`rmin_pin.impact.scenario.robot_model`; its detector threshold is the one above).
MODEL_OPTIONS: tuple[ModelOption, ...] = (
    BASE_OPTIONS
    + CONTACT_OPTIONS
    + tuple(o for o in ROBOT_OPTIONS if o.name not in {b.name for b in BASE_OPTIONS})
)


class UnknownOptionError(RMinError, ValueError):
    """An option name that is not in the registry (``name``; ``known`` lists them)."""

    def __init__(self, name: str, known: tuple[str, ...]) -> None:
        self.name, self.known = name, known
        super().__init__(f"unknown model option {name!r}; the options are {', '.join(known)}")


def select_options(
    names: Iterable[str] | None, options: tuple[ModelOption, ...] = MODEL_OPTIONS
) -> tuple[ModelOption, ...]:
    """The options of ``options`` named in ``names`` (all if None), in the given order.

    Raises
    ------
    UnknownOptionError
        A name that is not an option's.
    """
    by_name = {o.name: o for o in options}
    if names is None:
        return tuple(options)
    out = []
    for n in names:
        if n not in by_name:
            raise UnknownOptionError(n, tuple(by_name))
        out.append(by_name[n])
    return tuple(out)


@dataclass(frozen=True)
class StudyRun:
    """One run of the study: a model variant on one scenario.

    Attributes
    ----------
    option : str
        The option varied, or ``"default"`` for the default model.
    value : object
        Its value (None for the default model).
    label : str
        :func:`value_label` of the value (``""`` for the default model).
    scenario : ImpactScenario
    key : str
        File name of the run's record (shared with the default model's run when the
        value is the option's default).
    """

    option: str
    value: Any
    label: str
    scenario: ImpactScenario
    key: str


def _is_default(option: ModelOption, value: Any) -> bool:
    return type(value) is type(option.default) and value == option.default


def study_plan(
    options: tuple[ModelOption, ...] = MODEL_OPTIONS,
    robots: Iterable[str] = STUDY_ROBOTS,
    bodies: Iterable[str] = STUDY_BODIES,
    configs: Iterable[str] = STUDY_CONFIGS,
    speeds: Iterable[float] = STUDY_SPEEDS,
    settings: Mapping[str, Any] | None = None,
) -> list[StudyRun]:
    """Every run of the study (module docstring, Plan), checked before any work.

    ``settings`` go to every :class:`ImpactScenario` (e.g. ``t_after``).

    Raises
    ------
    ValueError
        A bad scenario (robot, body, configuration, speed) or an option value its
        target refuses (the message names the option); two values of one option with
        the same label; two options of the same name.
    """
    names = [o.name for o in options]
    if len(set(names)) != len(names) or DEFAULT in names:
        raise InputError(f"option names must be distinct and not {DEFAULT!r}: {names}")
    bases = [
        ImpactScenario(robot=r, config=c, body=b, speed=float(v), **dict(settings or {}))
        for r in robots for c in configs for b in bodies for v in speeds
    ]  # fmt: skip
    plan = [StudyRun(DEFAULT, None, "", s, f"{DEFAULT}__{s.key}") for s in bases]
    for opt in options:
        labels = [value_label(v) for v in opt.values]
        if len(set(labels)) != len(labels):
            raise InputError(f"option {opt.name!r}: values {opt.values} share a label")
        for value, label in zip(opt.values, labels, strict=True):
            for base, default_run in zip(bases, plan[: len(bases)], strict=True):
                if _is_default(opt, value):
                    plan.append(StudyRun(opt.name, value, label, base, default_run.key))
                    continue
                try:
                    s = apply_option(base, opt, value)
                except (ValueError, TypeError) as exc:
                    raise InputError(f"option {opt.name!r} = {value!r}: {exc}") from exc
                plan.append(StudyRun(opt.name, value, label, s, f"{opt.name}={label}__{s.key}"))
    return plan


@dataclass(frozen=True)
class ModelStudy:
    """Result of :func:`run_model_study` (the tables are also in ``out``).

    Attributes
    ----------
    out : Path
    options : tuple of ModelOption
    rows : tuple of RunRow
        One per run (``runs.csv``).
    ratios : dict
        ``{(option, label): {ratio name: r}}`` (``ratios.csv``; the default model under
        ``("default", "")``).
    tornado : dict
        ``{ratio name: tuple of TornadoRow}``, most influential option first.
    summary : dict
        The content of ``study.json``.
    """

    out: Path
    options: tuple[ModelOption, ...]
    rows: tuple[RunRow, ...]
    ratios: dict
    tornado: dict[str, tuple[TornadoRow, ...]] = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def run_model_study(
    out: str | Path,
    options: tuple[ModelOption, ...] = MODEL_OPTIONS,
    robots: Iterable[str] = STUDY_ROBOTS,
    bodies: Iterable[str] = STUDY_BODIES,
    configs: Iterable[str] = STUDY_CONFIGS,
    speeds: Iterable[float] = STUDY_SPEEDS,
    processes: int = 2,
    progress: bool = True,
    settings: Mapping[str, Any] | None = None,
    retry_failed: bool = False,
    executor: Executor | None = None,
) -> ModelStudy:
    """Run the model-form study into ``out``, resumably and in parallel (module docstring).

    Parameters
    ----------
    out : path
        Output folder (records under ``out/scenarios``; tables and ``study.json``).
    options : tuple of ModelOption
        Varied one at a time from the default model (default :data:`MODEL_OPTIONS`).
    robots, bodies, configs, speeds
        The scenarios; ratios ``F_fivebar / F_robot`` need ``"fivebar"`` among ``robots``.
    processes : int
        Workers (>= 1) of the executor opened for the runs
        (:func:`rmin_pin.impact.studies.campaign.run_campaign`).
    progress : bool
        Progress bar on stderr.
    settings : mapping, optional
        Settings of every :class:`ImpactScenario` (e.g. ``t_after``, ``dt_free``).
    retry_failed : bool
        Recompute the runs stored as failed (they are deterministic: kept by default).
    executor : rmin_pin.executor.Executor, optional
        An open executor to run on (``processes`` is then unused).

    Raises
    ------
    ValueError
        Bad scenarios or option values (:func:`study_plan`), before any run.
    rmin_pin.files.OutputError
        ``out`` is a file or in use by another run.
    """
    wall = time.perf_counter()
    load = os.getloadavg()
    processes = check_processes(processes)
    robots, bodies = tuple(robots), tuple(bodies)
    configs, speeds = tuple(configs), tuple(float(v) for v in speeds)
    plan = study_plan(options, robots, bodies, configs, speeds, settings)
    unique = {run.key: run.scenario for run in plan}
    out = output_directory(out)
    with directory_lock(out):
        found = sum((out / "scenarios" / f"{k}.json").exists() for k in unique)
        records = run_campaign(out, list(unique.values()), processes, progress,
                               keys=list(unique), retry_errors=retry_failed,
                               executor=executor)  # fmt: skip
        by_key = dict(zip(unique, records, strict=True))
        rows = run_rows(plan, by_key, options)
        ratios = ratio_table(rows, robots)
        tornado = tornado_table(ratios, options)
        summary = {
            "settings": {
                "options": [
                    {"name": o.name, "target": o.target, "default": o.default,
                     "values": list(o.values), "unit": o.unit, "group": o.group}
                    for o in options
                ],  # fmt: skip
                "robots": list(robots), "bodies": list(bodies), "configs": list(configs),
                "speeds_m_s": list(speeds), "processes": processes,
                "scenario_settings": dict(settings or {}),
            },  # fmt: skip
            "runs": len(plan),
            "simulations": len(unique),
            "records_found_at_start": found,
            **influence_summary(rows, ratios, tornado, options),
            "wall_time_s": None,
            "load_average_start": list(load),
            "load_average_end": list(os.getloadavg()),
        }
        summary["wall_time_s"] = time.perf_counter() - wall
        write_tables(out, rows, ratios, tornado)
        atomic_write_text(out / "study.json", json.dumps(summary, indent=1, default=str))
    return ModelStudy(out, tuple(options), tuple(rows), ratios, tornado, summary)
