"""Control: the reference moves (Sec. 4.3), the computed-torque controller (Eq. 22)
and closed-loop tracking.

* :mod:`~rmin_pin.control.trajectory`: Cartesian motion laws and the motor references
  of the quasi-static inverse;
* :mod:`~rmin_pin.control.computed_torque`: the encoder state estimate, the
  controller of Eqs. (20)-(25) and impact detection (Sec. 5.1.1);
* :mod:`~rmin_pin.control.tracking`: the sampled closed loop on the true dynamics.
"""

from rmin_pin.control.computed_torque import (
    ComputedTorqueController,
    ComputedTorqueGains,
    ControllerTick,
    EncoderStateEstimator,
    Measurement,
    TrackingErrorDetector,
    saturate,
)
from rmin_pin.control.tracking import TrackingResult, initial_state, track
from rmin_pin.control.trajectory import (
    REFERENCE_HEIGHT,
    REFERENCE_LENGTH,
    REFERENCE_PEAK_SPEED,
    SECOND_DERIVATIVE_STEP,
    CartesianLine,
    CartesianTrajectory,
    MotorReference,
    QuinticLaw,
    motor_reference,
    quasi_static_jacobian,
    reference_move,
)

__all__ = [
    "REFERENCE_HEIGHT",
    "REFERENCE_LENGTH",
    "REFERENCE_PEAK_SPEED",
    "SECOND_DERIVATIVE_STEP",
    "CartesianLine",
    "CartesianTrajectory",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "ControllerTick",
    "EncoderStateEstimator",
    "Measurement",
    "MotorReference",
    "QuinticLaw",
    "TrackingErrorDetector",
    "TrackingResult",
    "initial_state",
    "motor_reference",
    "quasi_static_jacobian",
    "reference_move",
    "saturate",
    "track",
]
