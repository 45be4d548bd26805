"""A simulated impact as read back from its files (``impact.json`` + ``impact.npz``).

An :class:`~rmin_pin.impact.scenario.result.ImpactResult` is not rebuilt from its files (its
scenario and placement are objects, not data). :class:`SavedImpact` holds what the files
do keep of a run: the robot's design, the motion ``qg(t)``, the IFMD as placed and the
impactor's displacement ``xi(t)``, enough to replay the impact
(``rmin-pin view --replay DIR/impact.npz``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rmin_pin.errors import SavedResultError
from rmin_pin.robots.embedded import finite_arrays, finite_number, read_result
from rmin_pin.robots.parameters import RobotParameters

__all__ = ["IMPACT_SERIES", "SavedImpact"]

#: series every impact record holds (:meth:`ImpactResult.series`)
IMPACT_SERIES = ("t_s", "sensor_force_N", "qg")


@dataclass(frozen=True, eq=False)
class SavedImpact:
    """What the files of one impact keep (times relative to the first contact).

    Attributes
    ----------
    robot, design_hash : str
        Name and hash of the design that was simulated.
    key : str
        Scenario key, e.g. ``"rmin_Co_head_1.00"``.
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    qg : numpy.ndarray, shape (N, ng)
        Generalised coordinates ``[qa; qu]`` of Eq. (17) at those times [rad].
    xi : numpy.ndarray, shape (N,)
        Impactor displacement along the IFMD axis [m]: the sensor force over the
        spring stiffness (``sensor_force = kh xi``, Sec. 5.1).
    sensor_force : numpy.ndarray, shape (N,)
        The spring force read by the sensor [N].
    axis : numpy.ndarray, shape (2,)
        Unit vector of the IFMD axis, at angle theta_c (Table 4): the direction in
        which the robot pushes the impactor.
    surface : float
        Position ``axis . X`` of the free foam surface with the impactor at rest [m].
    center : numpy.ndarray, shape (2,)
        Point of the IFMD axis the face is centred on [m].
    face_width, foam_thickness : float
        Width of the impactor face and thickness of the foam [m].
    spring_stiffness : float
        kh [N/m] (Table 3).
    design : RobotParameters or None
        The design simulated (None only for records that predate embedding it).
    """

    robot: str
    design_hash: str
    key: str
    t: np.ndarray
    qg: np.ndarray
    xi: np.ndarray
    sensor_force: np.ndarray
    axis: np.ndarray
    surface: float
    center: np.ndarray
    face_width: float
    foam_thickness: float
    spring_stiffness: float
    design: RobotParameters | None = field(default=None, repr=False, compare=False)

    def __repr__(self) -> str:
        return (
            f"SavedImpact({self.robot!r}, design {self.design_hash[:8]}, {self.key}: "
            f"{self.t.size} samples, t = {self.t[0]:.4g} .. {self.t[-1]:.4g} s, qg "
            f"{self.qg.shape}, peak sensor force {self.sensor_force.max(initial=0.0):.1f} N)"
        )

    @property
    def face_point(self) -> np.ndarray:
        """Centre of the free foam surface with the impactor at rest [m]."""
        return self.center + (self.surface - float(self.axis @ self.center)) * self.axis

    @classmethod
    def from_summary(
        cls,
        summary: dict,
        series: dict[str, np.ndarray],
        design: RobotParameters | None = None,
        source: str | Path = "impact record",
    ) -> SavedImpact:
        """From :meth:`ImpactResult.summary` and :meth:`ImpactResult.series`, checked:
        finite series on increasing times, ``qg`` of the design's width, a positive
        IFMD spring and a unit axis (a replay of them draws finite poses).

        Raises
        ------
        SavedResultError
            If the summary or the series lack what an impact record holds, or hold
            values no impact has (one line naming ``source`` and the value).
        """
        missing = [k for k in ("robot", "design_hash", "ifmd", "scenario") if k not in summary]
        missing += [k for k in IMPACT_SERIES if k not in series]
        if missing:
            raise SavedResultError(f"{source}: not an impact record: missing {', '.join(missing)}")
        ifmd = summary["ifmd"]
        if not isinstance(ifmd, dict):
            raise SavedResultError(f"{source}: ifmd is not a table")
        number = {k: finite_number(ifmd, k, f"{source}: ifmd", positive=k in _POSITIVE)
                  for k in _IFMD_NUMBERS}  # fmt: skip
        center = np.asarray(ifmd.get("center_m"), dtype=float)
        if center.shape != (2,) or not np.isfinite(center).all():
            raise SavedResultError(f"{source}: ifmd.center_m = {ifmd.get('center_m')!r} "
                                   "is not a finite point (x, z)")  # fmt: skip
        t = np.asarray(series["t_s"], dtype=float)
        qg = np.asarray(series["qg"], dtype=float)
        force = np.asarray(series["sensor_force_N"], dtype=float)
        finite_arrays({"t_s": t, "qg": qg, "sensor_force_N": force}, source)
        if t.ndim != 1 or t.size < 2 or not (np.diff(t) > 0).all():
            raise SavedResultError(f"{source}: t_s is not an increasing series of times")
        width = None if design is None else 2 * (design.n_links_per_leg - 1)
        if qg.shape[0] != t.size or force.shape != t.shape or (width and qg.shape[1] != width):
            raise SavedResultError(
                f"{source}: series of shapes t {t.shape}, qg {qg.shape}, sensor_force "
                f"{force.shape} do not fit together{'' if width is None else ' and the design'}"
            )
        kh = number["spring_N_per_m"]
        theta_c = math.radians(number["theta_c_deg"])
        scenario = summary["scenario"]
        return cls(
            robot=str(summary["robot"]),
            design_hash=str(summary["design_hash"]),
            key=str(scenario.get("key", "")) if isinstance(scenario, dict) else "",
            t=t,
            qg=qg,
            xi=force / kh,
            sensor_force=force,
            axis=np.array([math.cos(theta_c), math.sin(theta_c)]),
            surface=number["surface_m"],
            center=center,
            face_width=number["face_width_m"],
            foam_thickness=number["foam_thickness_m"],
            spring_stiffness=kh,
            design=design,
        )

    @classmethod
    def load(cls, path: str | Path) -> SavedImpact:
        """Read ``<stem>.json`` and ``<stem>.npz`` (``rmin-pin impact --out DIR`` writes
        ``DIR/impact.json`` and ``DIR/impact.npz``; ``path`` may name either), with the
        design they embed (:meth:`ImpactResult.load` is the same).

        Raises
        ------
        SavedResultError
            A missing, truncated or edited file, a missing key, a NaN, a design that
            does not match its hash, or values no impact has.
        """
        summary, series, design = read_result(path, "impact", (), IMPACT_SERIES)
        return cls.from_summary(summary, series, design, path)


#: numbers of the IFMD an impact record holds (``positive``: > 0)
_IFMD_NUMBERS = ("theta_c_deg", "spring_N_per_m", "surface_m", "face_width_m", "foam_thickness_m")
_POSITIVE = ("spring_N_per_m", "face_width_m", "foam_thickness_m")
