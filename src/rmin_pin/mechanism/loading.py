"""Loading a mechanism (built-in name, folder or YAML file, description, family design)
into a checked :class:`~rmin_pin.mechanism.model.MechanismModel`.

Loading checks the whole description: against its URDF (:class:`MechanismModel`) and at
its home pose (:func:`~rmin_pin.mechanism.gsm.home_equilibrium`: it must close and have
an equilibrium in its working mode there), so every later call starts from a mechanism
known to work.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from rmin_pin.errors import InputError
from rmin_pin.mechanism.builtins import builtin_mechanism, from_design, is_mechanism_source
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.epr_defaults import bare_epr_mechanism
from rmin_pin.mechanism.files import read_mechanism
from rmin_pin.mechanism.gsm import home_equilibrium
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.parameters import RobotParameters

__all__ = ["MechanismSource", "is_mechanism_source", "load_mechanism"]

MechanismSource = str | Path | Mechanism | RobotParameters


def load_mechanism(
    source: MechanismSource | MechanismModel, keys: Mapping[str, object] | None = None
) -> MechanismModel:
    """A checked mechanism model.

    Parameters
    ----------
    source : str, pathlib.Path, Mechanism, RobotParameters or MechanismModel
        A built-in name (``"3rrr"``, ``"rmin_torsion"``, or a family robot ``"rmin"``
        ...), a folder or YAML file (:mod:`rmin_pin.mechanism.files`), a folder of the
        R-Min family (URDF + ``.closures.json``, ``rmin-pin urdf --robot rmin``), a
        description, or a design of the R-Min family
        (:func:`~rmin_pin.mechanism.builtins.from_design`).
    keys : mapping, optional
        Keys of a built-in generator (:func:`~rmin_pin.mechanism.builtins.mechanism_keys`,
        e.g. ``{"torsion.stiffness": 5.0}``).

    Raises
    ------
    InputError
        Keys for a source that is not a built-in generator, an unknown key, a value that
        is not physical (the message names the key).
    ------
    ModelError
        Unknown name, unreadable or inconsistent files, a description that contradicts
        its URDF, cannot close, or has no equilibrium in its working mode at home.
    """
    builtin = isinstance(source, str) and not (
        source.endswith((".yaml", ".yml")) or Path(source).exists() or "/" in source
    )
    if keys and not builtin:
        raise InputError(f"keys {sorted(keys)} apply to a built-in generator (3rrr, "
                         f"rmin_torsion...), not to {source!r}: edit its files")  # fmt: skip
    if isinstance(source, MechanismModel):
        return source
    if isinstance(source, Mechanism):
        mech = source
    elif isinstance(source, RobotParameters):
        mech = from_design(source)
    elif isinstance(source, str) and builtin:
        mech = builtin_mechanism(source, keys)
    elif isinstance(source, str | Path) and _family_folder(Path(source)) is not None:
        from rmin_pin.core.loading import load_files

        urdf = _family_folder(Path(source))
        assert urdf is not None
        mech = from_design(load_files(urdf).params)
    elif isinstance(source, str | Path):
        mech = read_mechanism(source, bare=bare_epr_mechanism)
    else:
        raise TypeError(
            f"expected a mechanism name, folder, file or description, got {type(source).__name__}"
        )
    mm = MechanismModel(mech)
    mm.home_equilibrium = home_equilibrium(mm)  # the one write, at load time
    return mm


def _family_folder(path: Path) -> Path | None:
    """The URDF of a folder written by ``rmin-pin urdf`` for the R-Min family (one
    ``.urdf`` with its ``.closures.json`` and no mechanism YAML), else None."""
    if not path.is_dir() or any(path.glob("*.yaml")):
        return None
    found = [u for u in sorted(path.glob("*.urdf")) if u.with_suffix(".closures.json").is_file()]
    return found[0] if len(found) == 1 else None
