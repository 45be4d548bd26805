"""The result of a simulated impact (:class:`ImpactResult`) and its JSON summary."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rmin_pin.core.coordinates import (
    FIVEBAR_GENERALIZED_COORDINATES,
    RMIN_GENERALIZED_COORDINATES,
)
from rmin_pin.files import save_csv, series_columns, series_frame
from rmin_pin.impact.contact.foam import Face
from rmin_pin.impact.scenario.saved import SavedImpact
from rmin_pin.impact.scenario.setting import ImpactPlacement, ImpactScenario
from rmin_pin.robots.embedded import save_result

__all__ = ["ImpactResult", "SecondaryContact"]


@dataclass(frozen=True)
class SecondaryContact:
    """A contact of one link with the foam (the first one or a later one).

    Attributes
    ----------
    link : str
        The link (e.g. ``"link_23"``).
    t_start, t_end : float
        When it starts and ends, from the first contact [s].
    peak_force : float
        Largest foam force carried by that link during it [N].
    share_of_peak : float
        Its share of the foam force at the time of the peak foam force (0 if it
        does not touch then).
    peak_ratio : float
        ``peak_force`` over the peak foam force of the whole run.
    """

    link: str
    t_start: float
    t_end: float
    peak_force: float
    share_of_peak: float
    peak_ratio: float

    def as_dict(self) -> dict:
        return {
            "link": self.link,
            "t_start_s": self.t_start,
            "t_end_s": self.t_end,
            "peak_force_N": self.peak_force,
            "share_of_peak": self.share_of_peak,
            "peak_ratio": self.peak_ratio,
        }


@dataclass(frozen=True, eq=False)
class ImpactResult:
    """A simulated impact. Times are relative to the first contact (``t = 0``).

    Attributes
    ----------
    scenario : ImpactScenario
    placement : ImpactPlacement
    t : numpy.ndarray
        Sample times [s] (fine during the contact).
    sensor_force : numpy.ndarray
        Spring force ``kh xi`` read by the sensor [N] (unfiltered).
    contact_force : numpy.ndarray
        Foam force on the impactor along the axis [N].
    contact_point_speed : numpy.ndarray
        ``|vi(t)|``, speed of the intended contact point at each time of ``t`` [m/s]
        (Sec. 5.3.3; ``contact_speed`` is its value at the first contact).
    t_filtered, sensor_filtered : numpy.ndarray
        The sensor signal at 7 kHz after the 1 kHz Butterworth filter.
    peak_force : float
        Maximum of the filtered sensor signal [N] (the paper's impact force).
    peak_force_raw, peak_contact_force : float
        Maxima of the unfiltered spring force and of the foam force [N].
    ee_velocity, contact_velocity : numpy.ndarray
        Velocities of P and of the intended point at the first contact [m/s].
    contact_position : numpy.ndarray
        Intended point at the first contact [m].
    axis_offset : float
        Its distance from the IFMD axis at the first contact [m].
    center_of_pressure : numpy.ndarray
        Force-weighted contact point at the peak of the foam force [m].
    max_depth, max_strain : float
        Largest foam compression [m] and ``max_depth / lf``.
    contact_duration : float
        Length of the first contact [s].
    detection_time : float or None
        When the controller switched to gravity compensation [s].
    energy : dict
        ``E0, E1`` (mechanical energy at the start and end of the impact run),
        ``motor_work``, ``dissipated`` [J].
    qg, t_qg : numpy.ndarray
        Generalised coordinates along the run and their times.
    snapshot_qg : numpy.ndarray
        ``qg`` 100 ms after the first contact (Fig. 13).
    snapshot_xi : float
        Impactor displacement at that time [m].
    face : Face
        The IFMD face as placed (at rest).
    contact_qg, contact_dqg : numpy.ndarray
        ``qg`` and its rates at the first contact.
    contact_q, snapshot_q : numpy.ndarray
        Tree configuration at the first contact and 100 ms later (no chart needed
        to draw the robot).
    contacts : tuple of SecondaryContact
        Every contact of a link with the foam, in order (the first is the impact).
    closure_force_max : float
        Largest closure force (the multipliers of Eq. 17 at P) during the run [N].
    closure_drift_max : float
        Largest closure residual during the run [m] (0 for the reduced plant).
    collision : str or None
        A self-collision of the links after the first contact, which ended the run
        (what and when), or None.
    speed_passes : int
        Free runs used to reach the speed.
    accel : float
        Peak acceleration of the approach ramp used [m/s^2].
    command_speed : float
        Cruise speed of the reference [m/s].
    saturated_before_contact : bool
        Whether the motor torques saturated before the contact (False: approaches
        that saturate are replaced by a gentler ramp, see ``accel``).
    wall_time, simulated_time : float
        [s]; their ratio is the real-time factor.
    backend : str
        Plant (``"tree"`` or ``"reduced"``) and contact evaluation, e.g. ``"tree/fast"``.
    """

    scenario: ImpactScenario
    placement: ImpactPlacement
    t: np.ndarray
    sensor_force: np.ndarray
    contact_force: np.ndarray
    contact_point_speed: np.ndarray
    t_filtered: np.ndarray
    sensor_filtered: np.ndarray
    peak_force: float
    peak_force_raw: float
    peak_contact_force: float
    ee_velocity: np.ndarray
    contact_velocity: np.ndarray
    contact_position: np.ndarray
    axis_offset: float
    center_of_pressure: np.ndarray
    max_depth: float
    max_strain: float
    contact_duration: float
    detection_time: float | None
    energy: dict
    qg: np.ndarray
    t_qg: np.ndarray
    snapshot_qg: np.ndarray
    snapshot_xi: float
    face: Face
    contact_qg: np.ndarray
    contact_dqg: np.ndarray
    contact_q: np.ndarray
    snapshot_q: np.ndarray
    contacts: tuple
    closure_force_max: float
    closure_drift_max: float
    collision: str | None
    speed_passes: int
    accel: float
    command_speed: float
    saturated_before_contact: bool
    wall_time: float
    simulated_time: float
    backend: str

    @property
    def ee_speed(self) -> float:
        return float(np.linalg.norm(self.ee_velocity))

    @property
    def contact_speed(self) -> float:
        """``|vi(tc)|``, speed of the intended contact point [m/s] (Sec. 5.3.3)."""
        return float(np.linalg.norm(self.contact_velocity))

    @property
    def theta_i(self) -> float:
        """Direction of the contact-point velocity [rad] (Table 4's theta_i, dynamic)."""
        return math.atan2(self.contact_velocity[1], self.contact_velocity[0])

    @property
    def real_time_factor(self) -> float:
        """Wall time per simulated second."""
        return self.wall_time / self.simulated_time

    def to_dict(self) -> dict:
        """The scalars (and small vectors) of the run, JSON-friendly: :meth:`summary`
        without the force profile (the time series are in :meth:`series`)."""
        return self.summary(profile=False)

    def series(self) -> dict[str, np.ndarray]:
        """The logged time series (``t`` relative to the first contact).

        ``t_s`` with ``sensor_force_N``, ``contact_force_N``, ``contact_point_speed_m_s``
        and ``qg`` (one row per time of ``t_s``); ``t_filtered_s`` with
        ``sensor_filtered_N`` (the 7 kHz filtered sensor signal of Sec. 5.2).
        """
        return {
            "t_s": self.t,
            "sensor_force_N": self.sensor_force,
            "contact_force_N": self.contact_force,
            "contact_point_speed_m_s": self.contact_point_speed,
            "qg": self.qg,
            "t_filtered_s": self.t_filtered,
            "sensor_filtered_N": self.sensor_filtered,
        }

    def _columns(self) -> dict[str, np.ndarray]:
        """The series on the grid ``t_s`` as flat columns (``qg`` one column per joint)."""
        series = self.series()
        del series["t_filtered_s"], series["sensor_filtered_N"]
        names = {len(c): c for c in (RMIN_GENERALIZED_COORDINATES, FIVEBAR_GENERALIZED_COORDINATES)}
        qg_names = tuple(f"{c}_rad" for c in names[self.qg.shape[1]])
        return series_columns(series, {"qg": qg_names})

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.json`` (:meth:`to_dict`, the design and a digest) and
        ``<stem>.npz`` (:meth:`series`), each atomically; :meth:`load` reads them back.

        Returns ``(json_path, npz_path)``.
        """
        return save_result(path, self.to_dict(), self.series(), self.scenario.design())

    @classmethod
    def load(cls, path: str | Path) -> SavedImpact:
        """What the files written by :meth:`save` keep of the run: a
        :class:`~rmin_pin.impact.scenario.saved.SavedImpact` (design, motion, IFMD; an
        ImpactResult itself is not rebuilt, its scenario and placement are not data).

        Raises
        ------
        SavedResultError
            A missing, truncated or edited file, or values that are not an impact's.
        """
        return SavedImpact.load(path)

    def saved(self) -> SavedImpact:
        """What the files of this run keep (:meth:`load` of :meth:`save`), without
        writing them."""
        return SavedImpact.from_summary(
            self.summary(profile=False), self.series(), self.scenario.design()
        )

    def __repr__(self) -> str:
        return (
            f"ImpactResult({self.scenario.robot_name!r}, {self.scenario.configuration().name} "
            f"{self.scenario.body} at {self.scenario.speed:g} m/s: peak force "
            f"{self.peak_force:.1f} N, contact {self.contact_duration * 1e3:.1f} ms, "
            f"{self.t.size} samples, qg {self.qg.shape})"
        )

    def save_csv(self, path: str | Path) -> Path:
        """Write the series on the grid ``t_s`` (force, contact-point speed, ``qg``) as CSV."""
        return save_csv(path, self._columns())

    def to_frame(self):
        """The series on the grid ``t_s`` as a :class:`pandas.DataFrame` (needs pandas)."""
        return series_frame(self._columns())

    def summary(self, profile: bool = True) -> dict:
        """JSON-friendly summary (the CLI's output; the campaign's files)."""
        s = self.scenario
        pl = self.placement
        out = {
            "scenario": s.as_dict(),
            "robot": s.robot_name,
            "design_hash": s.design_hash,
            "config": s.configuration().name,
            "body": s.body,
            "speed_setpoint_m_s": s.speed,
            "peak_force_N": self.peak_force,
            "peak_force_raw_N": self.peak_force_raw,
            "peak_contact_force_N": self.peak_contact_force,
            "contact_point": pl.target,
            "contact_position_m": self.contact_position.tolist(),
            "axis_offset_m": self.axis_offset,
            "first_touch_link": pl.first_link,
            "first_touch_point_m": pl.first_point.tolist(),
            "first_touch_offset_m": pl.first_offset,
            "center_of_pressure_m": self.center_of_pressure.tolist(),
            "ee_speed_m_s": self.ee_speed,
            "ee_velocity_m_s": self.ee_velocity.tolist(),
            "contact_point_speed_m_s": self.contact_speed,
            "contact_point_velocity_m_s": self.contact_velocity.tolist(),
            "theta_i_deg": math.degrees(self.theta_i),
            "theta_c_deg": math.degrees(pl.theta_c),
            "theta_c_table_deg": math.degrees(pl.theta_c_table),
            "arm_normal_deg": math.degrees(pl.arm_normal),
            "max_depth_m": self.max_depth,
            "max_strain": self.max_strain,
            "contact_duration_s": self.contact_duration,
            "detection_time_s": self.detection_time,
            "energy_J": self.energy,
            "speed_passes": self.speed_passes,
            "approach_accel_m_s2": self.accel,
            "command_speed_m_s": self.command_speed,
            "saturated_before_contact": self.saturated_before_contact,
            "contact_qg": self.contact_qg.tolist(),
            "snapshot_qg_100ms": self.snapshot_qg.tolist(),
            "contact_q": self.contact_q.tolist(),
            "snapshot_q_100ms": self.snapshot_q.tolist(),
            "contacts": [c.as_dict() for c in self.contacts],
            "secondary_contacts": [c.as_dict() for c in self.contacts[1:]],
            "closure_force_max_N": self.closure_force_max,
            "closure_drift_max_m": self.closure_drift_max,
            "collision": self.collision,
            "snapshot_xi_100ms_m": self.snapshot_xi,
            "ifmd": {
                "center_m": self.face.center.tolist(),
                "theta_c_deg": math.degrees(pl.theta_c),
                "face_width_m": float(self.face.strip_width * self.face.y.size),
                "surface_m": self.face.surface,
                "impactor_mass_kg": s.ifmd().impactor_mass,
                "spring_N_per_m": s.ifmd().spring_stiffness,
                "foam_shore_a": s.ifmd().foam.shore_a,
                "foam_thickness_m": s.ifmd().foam.thickness,
                "foam_young_modulus_Pa": s.ifmd().foam.young_modulus,
                "restitution": s.ifmd().restitution,
            },
            "wall_time_s": self.wall_time,
            "simulated_time_s": self.simulated_time,
            "real_time_factor": self.real_time_factor,
            "backend": self.backend,
        }
        if profile:
            keep = self.t_filtered <= 0.1
            out["profile"] = {
                "t_s": np.round(self.t_filtered[keep], 6).tolist(),
                "force_N": np.round(self.sensor_filtered[keep], 3).tolist(),
            }
        return out

