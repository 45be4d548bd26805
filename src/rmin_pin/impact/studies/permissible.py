"""Maximum permissible speed by simulation (Sec. 5.3.2-5.3.3, ISO/TS 15066).

For a scenario (robot, configuration, body part with a transient threshold ``F_max``:
leg 260 N, belly 220 N) the permissible speed is the end-effector speed ``ve`` at
which the **simulated** peak force equals ``F_max``. It is found on simulated
impacts, not by extrapolating a fit:

1. **Bracket**: from the force-speed points already simulated (a campaign's curve)
   the highest speed below the threshold and the lowest above it; missing ends are
   found by simulating at speeds multiplied (divided) by 1.5.
2. **Bisection**: the bracket is split at the speed where the power law
   ``F = a ve^b`` through its two ends reaches ``F_max`` (the force rises faster than
   linearly with the speed), kept within the middle 80 % of the bracket (plain
   bisection when that interpolation stalls), until a simulated peak is within
   ``rtol / 2`` of ``F_max`` (default: 0.5 %).

The ISO/TS 15066 Annex A estimate (effective mass of the robot at the contact point,
motors free, against the IFMD's ``mp`` and ``kh``) is given beside it
(:func:`annex_a_estimate`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from rmin_pin.errors import InputError, RMinError
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact

__all__ = ["PermissibleSpeed", "permissible_speed", "annex_a_estimate"]

_GROWTH = 1.5
_MAX_RUNS = 12


@dataclass(frozen=True)
class PermissibleSpeed:
    """The speed at which the simulated peak force equals the threshold.

    Attributes
    ----------
    key : str
        Scenario key without the speed (e.g. ``"rmin_Co_leg"``).
    force_limit : float
        ``F_max`` [N].
    ve_max : float or None
        Permissible end-effector speed [m/s] (None: not reached below ``v_cap``).
    vi_max : float or None
        Speed of the contact point at that impact [m/s].
    peak_force : float or None
        Simulated peak force at ``ve_max`` [N] (within ``rtol / 2`` of ``F_max``).
    bracket : tuple of float
        Last bracket ``(below, above)`` [m/s].
    runs : tuple of (float, float)
        ``(ve, F)`` of the impacts simulated for the search.
    note : str
        How the search ended.
    """

    key: str
    force_limit: float
    ve_max: float | None
    vi_max: float | None
    peak_force: float | None
    bracket: tuple
    runs: tuple
    note: str

    def as_dict(self) -> dict:
        return {
            "key": self.key,
            "force_limit_N": self.force_limit,
            "ve_max_m_s": self.ve_max,
            "vi_max_m_s": self.vi_max,
            "peak_force_N": self.peak_force,
            "bracket_m_s": list(self.bracket),
            "runs": [list(r) for r in self.runs],
            "note": self.note,
        }


def permissible_speed(
    scenario: ImpactScenario,
    force_limit: float | None = None,
    curve: Sequence[tuple[float, float, float]] = (),
    rtol: float = 0.01,
    v_min: float = 0.05,
    v_cap: float = 6.0,
    simulate=simulate_impact,
) -> PermissibleSpeed:
    """Permissible speed of ``scenario`` (its ``speed`` is only a first guess).

    Parameters
    ----------
    scenario : ImpactScenario
        The scenario; every simulation uses its settings with another ``speed``.
    force_limit : float, optional
        Threshold [N] (default: the IFMD body part's, Sec. 5.3.2).
    curve : list of (ve, peak force, vi)
        Points already simulated with the same settings (e.g. the campaign's).
    rtol : float
        Relative tolerance on the force: stop within ``rtol / 2`` of the threshold.
    v_min, v_cap : float
        Search range [m/s].
    simulate : callable
        ``scenario -> result`` (a mechanism's: ``simulate_mechanism_impact``).

    Raises
    ------
    ValueError
        No threshold for this body part (the head).
    """
    limit = scenario.ifmd().force_limit if force_limit is None else float(force_limit)
    if limit is None:
        raise InputError(f"no transient force threshold for the {scenario.body}")
    key = f"{scenario.robot_name}_{scenario.configuration().name}_{scenario.body}"
    pts = {float(v): (float(f), float(vi)) for v, f, vi in curve}
    runs: list[tuple[float, float]] = []

    def peak(v: float) -> tuple[float, float]:
        if v not in pts:
            res = simulate(replace(scenario, speed=v))
            pts[v] = (res.peak_force, res.contact_speed)
            runs.append((v, res.peak_force))
        return pts[v]

    def done(v, note):
        f, vi = pts[v]
        return PermissibleSpeed(key, limit, v, vi, f, (lo, hi), tuple(runs), note)

    below = [v for v, (f, _) in pts.items() if f < limit]
    above = [v for v, (f, _) in pts.items() if f >= limit]
    lo = max(below) if below else None
    hi = min((v for v in above if lo is None or v > lo), default=None)
    v = scenario.speed if lo is None and hi is None else None
    try:
        while lo is None:  # bracket from below
            v = hi / _GROWTH if hi is not None else (v or scenario.speed)
            if v < v_min:
                return PermissibleSpeed(key, limit, None, None, None, (0.0, hi), tuple(runs),
                                        f"F >= F_max already at {v_min} m/s")  # fmt: skip
            if peak(v)[0] < limit:
                lo = v
            else:
                hi = v
        while hi is None:  # bracket from above
            v = lo * _GROWTH
            if v > v_cap:
                return PermissibleSpeed(key, limit, None, None, None, (lo, math.inf),
                                        tuple(runs), f"F < F_max up to {v_cap} m/s")  # fmt: skip
            if peak(v)[0] >= limit:
                hi = v
            else:
                lo = v
    except RMinError as exc:
        return PermissibleSpeed(key, limit, None, None, None, (lo or 0.0, hi or math.inf),
                                tuple(runs), f"search stopped at {v:.3g} m/s: {exc}")  # fmt: skip
    for v in (lo, hi):
        if abs(pts[v][0] / limit - 1.0) <= 0.5 * rtol:
            return done(v, "a simulated point of the curve")
    for _ in range(_MAX_RUNS):
        f_lo, f_hi = pts[lo][0], pts[hi][0]
        if f_lo > 0 and f_hi > f_lo:
            b = math.log(f_hi / f_lo) / math.log(hi / lo)
            v = lo * (limit / f_lo) ** (1.0 / b)
        else:
            v = 0.5 * (lo + hi)
        v = min(max(v, lo + 0.1 * (hi - lo)), hi - 0.1 * (hi - lo))
        try:
            f = peak(v)[0]
        except RMinError as exc:
            return PermissibleSpeed(key, limit, None, None, None, (lo, hi), tuple(runs),
                                    f"search stopped at {v:.3g} m/s: {exc}")  # fmt: skip
        if abs(f / limit - 1.0) <= 0.5 * rtol:
            return done(v, f"bisection, {len(runs)} runs")
        if f < limit:
            lo = v
        else:
            hi = v
    return done(min((lo, hi), key=lambda x: abs(pts[x][0] / limit - 1.0)), "run limit reached")


def annex_a_estimate(scenario: ImpactScenario) -> dict:
    """ISO/TS 15066 Annex A's estimate at the quasi-static contact configuration.

    ``v = F / sqrt(mu k)`` with ``mu`` the reduced mass of the robot's effective mass
    at the contact point (:func:`rmin_pin.safety.effective_mass.effective_mass`,
    motors free) and the IFMD's ``mp``, ``k = kh`` (and, for reference, the body
    model of Annex A).
    """
    from rmin_pin.core.loading import as_robot
    from rmin_pin.robots.configurations import contact_point
    from rmin_pin.safety.effective_mass import effective_mass
    from rmin_pin.safety.iso15066 import BodyRegion, paper_setting, transient_contact
    from rmin_pin.statics.equilibrium import inverse_geometrico_static

    robot = as_robot(scenario.robot)
    cfg = scenario.configuration()
    eq = inverse_geometrico_static(robot, list(cfg.p))
    point = contact_point(robot, cfg)
    m_r = effective_mass(robot, eq, point, cfg.theta_c, motors="free").mass
    dev = scenario.ifmd()
    body = scenario.body
    region = BodyRegion(
        f"ifmd_{body}", f"IFMD {body}", dev.impactor_mass, dev.spring_stiffness, dev.force_limit
    )
    out = {"effective_mass_kg": m_r, "point": point}
    if dev.force_limit is not None:
        out["ifmd"] = transient_contact(region, m_r, 1.0).as_dict()
        iso = paper_setting(body, "iso_ts_15066")
        out["iso_body_model"] = transient_contact(iso, m_r, 1.0, dev.force_limit).as_dict()
    else:
        out["ifmd"] = transient_contact(region, m_r, 1.0, force_limit=1.0).as_dict()
    return out
