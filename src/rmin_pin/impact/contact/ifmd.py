"""Impact force measurement device (IFMD) of Sec. 5.1.2 and its foam contact.

**Device** (Sec. 5.1.2, Table 3, Fig. 9). An impactor of mass ``mp`` slides on a
prismatic joint along the IFMD axis ``n`` (direction theta_c of Table 4); a spring
``kh`` links it to a force sensor fixed on the positioning table (ground); a foam
pad (Shore A hardness, thickness ``lf``) covers the impactor face. The paper names a
"translating impactor, a changeable spring, a changeable soft material cover (foam),
and a force sensor" and "a stiff positioning table to position the force sensor with
respect to the chassis of the robot": the sensor sits between the spring and the
table, so the **measured force is the spring force** ``F = kh xi`` (``xi`` the
impactor displacement from its rest position; gravity along the axis only shifts
that rest position, the spring being linear, and cancels). The foam force on the
robot is also returned (:attr:`ContactState.force`); both are compared in the
docs. The sensor signal is low-pass filtered as in the paper (fourth-order
Butterworth, 1 kHz, data at 7 kHz: :func:`sensor_signal`).

**Foam** (thin elastic layer, Winkler foundation). The foam's Young modulus follows
from its Shore A hardness ``S`` by

* Gent (1958), "On the relation between indentation hardness and Young's modulus",
  Trans. Inst. Rubber Ind. 34, 46-57 (as used in ASTM D2240 literature):
  ``E [MPa] = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S))`` (default);
* Qi, Joyce & Boyce (2003), "Durometer hardness and the stress-strain behavior of
  elastomeric materials", Rubber Chem. Technol. 76, 419-435:
  ``S = 100 erf(3.186e-4 sqrt(E [Pa]))`` (softer at low hardness; an option).

The foam's contact law (Winkler layer, Hunt-Crossley damping, capsule silhouettes)
is in :mod:`rmin_pin.impact.contact.foam`; the point-mass check in
:mod:`rmin_pin.impact.contact.rigid`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.impact.contact.foam_laws import FOAM_LAWS, bonded_modulus_factor, densification_strain
from rmin_pin.impact.contact.sensor_filter import SENSOR_SOS, butterworth_sos, zero_phase_filter

__all__ = [
    "SHORE_RELATIONS",
    "BODY_PARTS",
    "shore_a_to_young_modulus",
    "Foam",
    "IFMD",
    "ifmd_setting",
    "sensor_signal",
]

SHORE_RELATIONS = ("gent", "qi")
#: Body parts of the paper's IFMD (Table 3) and their keys in ``data/body_regions.json``.
BODY_PARTS = {"head": "skull_forehead", "leg": "upper_leg", "belly": "belly"}


def shore_a_to_young_modulus(shore_a: float, relation: str = "gent") -> float:
    """Young modulus [Pa] of an elastomer of Shore A hardness ``shore_a``.

    Parameters
    ----------
    shore_a : float
        Hardness, 0 < S < 100.
    relation : {"gent", "qi"}
        Gent (1958) or Qi, Joyce & Boyce (2003); see the module docstring.
    """
    s = float(shore_a)
    if not (0.0 < s < 100.0):
        raise InputError(f"Shore A hardness must be in (0, 100), got {shore_a}")
    if relation == "gent":
        return 1e6 * 0.0981 * (56.0 + 7.62336 * s) / (0.137505 * (254.0 - 2.54 * s))
    if relation == "qi":
        from scipy.special import erfinv

        return float((erfinv(s / 100.0) / 3.186e-4) ** 2)
    raise InputError(f"relation must be one of {SHORE_RELATIONS}, got {relation!r}")


@dataclass(frozen=True)
class Foam:
    """Foam pad of the IFMD (Table 3) and its constitutive law.

    Attributes
    ----------
    shore_a : float
        Hardness (Shore A).
    thickness : float
        ``lf`` [m].
    relation : {"gent", "qi"}
        Shore A -> Young modulus relation.
    law : {"winkler", "neo_hookean", "gibson_ashby"}
        Pressure as a function of the local strain (:mod:`rmin_pin.impact.contact.foam_laws`):
        linear (default), incompressible neo-Hookean elastomer, or Gibson & Ashby's
        elastomeric foam with plateau and densification.
    relative_density : float
        ``rho*/rho_s`` of the foam of ``law="gibson_ashby"`` (densification strain
        ``1 - 1.4 R``).
    bonded : bool
        The pad is bonded to the impactor plate: apparent modulus
        ``E (1 + 2 k S^2)`` (Gent & Lindley 1959) with ``S = face_width / (4 lf)``.
    loss_factor : float
        ``tan(delta)`` of a Kelvin-Voigt layer replacing the Hunt-Crossley damping
        (0: Hunt-Crossley from the restitution).
    loss_frequency : float
        ``f_ref`` [Hz] at which ``loss_factor`` sets the layer's viscosity.
    """

    shore_a: float
    thickness: float  # [m]
    relation: str = "gent"
    law: str = "winkler"
    relative_density: float = 0.2
    bonded: bool = False
    loss_factor: float = 0.0
    loss_frequency: float = 50.0  # [Hz]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.thickness) and self.thickness > 0):
            raise InputError(f"foam thickness must be > 0 m, got {self.thickness}")
        shore_a_to_young_modulus(self.shore_a, self.relation)  # validates both
        if self.law not in FOAM_LAWS:
            raise InputError(f"foam law must be one of {FOAM_LAWS}, got {self.law!r}")
        if not (0.0 < self.relative_density < 0.5):
            raise InputError(
                f"foam relative_density must be in (0, 0.5) (densification strain "
                f"1 - 1.4 R > 0.3), got {self.relative_density}"
            )
        if not isinstance(self.bonded, bool):
            raise InputError(f"foam bonded must be True or False, got {self.bonded!r}")
        if not (math.isfinite(self.loss_factor) and 0.0 <= self.loss_factor <= 2.0):
            raise InputError(f"foam loss_factor must be in [0, 2], got {self.loss_factor}")
        if not (math.isfinite(self.loss_frequency) and self.loss_frequency > 0):
            raise InputError(f"foam loss_frequency must be > 0 Hz, got {self.loss_frequency}")

    @property
    def young_modulus(self) -> float:
        """E [Pa]."""
        return shore_a_to_young_modulus(self.shore_a, self.relation)

    @property
    def foundation_modulus(self) -> float:
        """Winkler modulus ``E / lf`` [N/m^3] (pressure per unit compression)."""
        return self.young_modulus / self.thickness

    @property
    def densification_strain(self) -> float:
        """``eps_D = 1 - 1.4 rho*/rho_s`` (Gibson & Ashby)."""
        return densification_strain(self.relative_density)


@dataclass(frozen=True)
class IFMD:
    """The impact force measurement device of Sec. 5.1.2 set for one body part.

    Attributes
    ----------
    body : str
        ``"head"``, ``"leg"``, ``"belly"`` (or any label).
    impactor_mass : float
        ``mp`` [kg].
    spring_stiffness : float
        ``kh`` [N/m].
    foam : Foam
    face_width : float
        Width of the impactor face (the foam pad) in the plane of motion [m].
    restitution : float
        Coefficient of restitution ``e`` of the foam at ``restitution_speed``.
    restitution_speed : float
        ``v_ref`` [m/s].
    n_strips : int
        Strips across the face (contact discretisation).
    force_limit : float or None
        ISO/TS 15066 transient threshold quoted by the paper [N] (None: head).
    linear_stiffness : float or None
        If given, the foam is a linear spring of this stiffness [N/m] shared by the
        strips (``f = k delta / n_strips`` each) instead of the Winkler tube law: the
        two-spring stack of the ISO/TS 15066-style devices, for checks.
    guide_friction : float
        Coulomb friction force of the impactor's prismatic guide [N] (``mu N``;
        :mod:`rmin_pin.impact.contact.impactor`). It acts on the guide, not through the sensor.
    sensor_stiffness : float
        Stiffness of the force sensor in series with the spring [N/m] (infinite: a
        rigid sensor); the chain has ``kh ks / (kh + ks)``.
    spring_preload : float
        Preload of the spring [N]: the impactor rests on a stop until the foam pushes
        harder; the spring force is ``F0 + kh xi``.
    """

    body: str
    impactor_mass: float  # [kg]
    spring_stiffness: float  # [N/m]
    foam: Foam
    face_width: float = 0.05  # [m]
    restitution: float = 0.5
    restitution_speed: float = 1.0  # [m/s]
    n_strips: int = 48
    force_limit: float | None = None  # [N]
    linear_stiffness: float | None = None  # [N/m]
    guide_friction: float = 0.0  # [N]
    sensor_stiffness: float = math.inf  # [N/m]
    spring_preload: float = 0.0  # [N]

    def __post_init__(self) -> None:
        if self.linear_stiffness is not None and not self.linear_stiffness > 0:
            raise InputError(f"linear_stiffness must be > 0 N/m, got {self.linear_stiffness}")
        for name in ("impactor_mass", "spring_stiffness", "face_width", "restitution_speed"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"IFMD {name} must be finite and > 0, got {v}")
        if not (0.0 < self.restitution <= 1.0):
            raise InputError(f"restitution must be in (0, 1], got {self.restitution}")
        if int(self.n_strips) < 2:
            raise InputError(f"n_strips must be >= 2, got {self.n_strips}")
        if not (math.isfinite(self.guide_friction) and self.guide_friction >= 0):
            raise InputError(f"IFMD guide_friction must be finite and >= 0 N, got "
                             f"{self.guide_friction}")  # fmt: skip
        if not self.sensor_stiffness > 0:  # inf allowed
            raise InputError(f"IFMD sensor_stiffness must be > 0 N/m (inf: rigid), got "
                             f"{self.sensor_stiffness}")  # fmt: skip
        if not (math.isfinite(self.spring_preload) and self.spring_preload >= 0):
            raise InputError(f"IFMD spring_preload must be finite and >= 0 N, got "
                             f"{self.spring_preload}")  # fmt: skip

    @property
    def damping_factor(self) -> float:
        """Hunt-Crossley ``chi = 3 (1 - e) / (2 v_ref)`` [s/m]."""
        return 1.5 * (1.0 - self.restitution) / self.restitution_speed

    @property
    def natural_frequency(self) -> float:
        """``sqrt(kh / mp) / (2 pi)`` [Hz] of the impactor on its spring."""
        return math.sqrt(self.spring_stiffness / self.impactor_mass) / (2.0 * math.pi)

    @property
    def series_stiffness(self) -> float:
        """Spring and sensor in series, ``kh ks / (kh + ks)`` [N/m] (``kh`` if rigid)."""
        if math.isinf(self.sensor_stiffness):
            return self.spring_stiffness
        kh, ks = self.spring_stiffness, self.sensor_stiffness
        return kh * ks / (kh + ks)

    @property
    def shape_factor(self) -> float:
        """``S`` = loaded / free area of the square pad, ``face_width / (4 lf)``."""
        return self.face_width / (4.0 * self.foam.thickness)

    @property
    def pad_modulus(self) -> float:
        """Winkler modulus of the pad as mounted [N/m^3]: ``E / lf``, times
        ``1 + 2 k S^2`` when bonded
        (:func:`rmin_pin.impact.contact.foam_laws.bonded_modulus_factor`).
        """
        if not self.foam.bonded:
            return self.foam.foundation_modulus
        factor = bonded_modulus_factor(self.foam.shore_a, self.shape_factor)
        return self.foam.foundation_modulus * factor

    def with_(self, **changes) -> IFMD:
        """A copy with fields changed (``foam_*`` keys change the foam)."""
        foam = {k[5:]: changes.pop(k) for k in list(changes) if k.startswith("foam_")}
        out = replace(self, **changes)
        return replace(out, foam=replace(out.foam, **foam)) if foam else out


def ifmd_setting(body: str, **overrides) -> IFMD:
    """The IFMD of Table 3 for ``body`` in ``{"head", "leg", "belly"}``.

    Values come from ``data/body_regions.json`` (set ``"ifmd"``): impactor mass,
    manufacturer's spring stiffness kh (not the recommended one), foam hardness and
    thickness, and the transient threshold quoted in Sec. 5.3.2. ``overrides`` are
    passed to :meth:`IFMD.with_` (e.g. ``restitution=0.3``, ``foam_relation="qi"``).

    Raises
    ------
    ValueError
        Unknown body part (the message lists them).
    """
    if body not in BODY_PARTS:
        raise InputError(f"unknown body part {body!r}; the IFMD has {', '.join(BODY_PARTS)}")
    text = resources.files("rmin_pin").joinpath("data/body_regions.json").read_text()
    entry = json.loads(text)["sets"]["ifmd"]["regions"][BODY_PARTS[body]]
    ft = entry.get("transient_force_N")
    dev = IFMD(
        body=body,
        impactor_mass=float(entry["effective_mass_kg"]),
        spring_stiffness=1e3 * float(entry["spring_constant_N_per_mm"]),
        foam=Foam(float(entry["foam_shore_a"]), 1e-3 * float(entry["foam_thickness_mm"])),
        force_limit=None if ft is None else float(ft),
    )
    return dev.with_(**overrides) if overrides else dev


def sensor_signal(
    t: np.ndarray,
    force: np.ndarray,
    rate: float = 7000.0,
    cutoff: float = 1000.0,
    order: int = 4,
    force_rate: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The force as acquired by the paper's sensor (Sec. 5.1.2).

    Resamples ``force(t)`` at ``rate`` (7 kHz data acquisition) and applies a
    Butterworth low-pass filter of ``order`` 4 and -3 dB frequency ``cutoff`` 1 kHz,
    forward and backward (:mod:`rmin_pin.impact.contact.sensor_filter`; zero phase: the paper
    does not say whether the filter was causal, and at the impact's frequencies, tens
    of hertz, either gives the same peak).

    The resampling is linear between the samples, or cubic Hermite with the force's
    rate ``force_rate`` when given (the spring force ``kh xi`` has the rate
    ``kh xi'`` in the state): at a peak of pulsation ``w`` sampled every ``h`` the
    linear interpolation loses about ``(w h)^2 / 8`` of it (3e-4 at 40 Hz and
    0.2 ms), the cubic one ``(w h)^4 / 384``.

    Returns
    -------
    (t_s, f_s) : numpy.ndarray
        Sample times [s] and filtered force [N].
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise InputError("sensor_signal needs at least two samples")
    ts = np.arange(t[0], t[-1], 1.0 / rate)
    force = np.asarray(force, dtype=float)
    if force_rate is None:
        fs = np.interp(ts, t, force)
    else:
        fs = _hermite_resample(t, force, np.asarray(force_rate, dtype=float), ts)
    if ts.size <= 3 * (2 * order + 1):
        return ts, fs
    paper = (order, cutoff, rate) == (4, 1000.0, 7000.0)
    sos = SENSOR_SOS if paper else butterworth_sos(order, cutoff, rate)
    return ts, zero_phase_filter(sos, fs)


def _hermite_resample(t, f, df, ts) -> np.ndarray:
    """Cubic Hermite interpolation of samples ``f`` with rates ``df`` at times ``ts``."""
    i = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    r = (ts - t[i]) / h
    r2, r3 = r * r, r * r * r
    return ((2 * r3 - 3 * r2 + 1) * f[i] + (r3 - 2 * r2 + r) * h * df[i]
            + (-2 * r3 + 3 * r2) * f[i + 1] + (r3 - r2) * h * df[i + 1])  # fmt: skip
