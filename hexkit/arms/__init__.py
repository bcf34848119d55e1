"""Serial arms: the paper's INDI idea on torque-controlled fixed-base arms, in joint space.

- :mod:`hexkit.arms.robots`: the example-robot-data catalogue (:data:`ROBOTS`, shared with
  ``hexkit condition --robot``), loading, and inertia / payload mismatches;
- :mod:`hexkit.arms.conditioning`: cond(M^-1) and the constant-G_n INDI margin over random
  configurations (what ``hexkit condition --robot`` reports);
- :mod:`hexkit.arms.control`: joint-space INDI and computed torque;
- :mod:`hexkit.arms.simulation`: their closed loop on the true arm and the mismatch comparison.

Why a subpackage that reuses the hexapod's stack rather than a reduction to what the CLI uses:
the arm study (INDI keeps a UR5 within 0.1 mrad through a 30 % inertia mismatch where computed
torque is 20x worse) is a tested result that carries the paper's claim beyond the hexapod, and
most of what it had re-implemented is generic in the number of channels. So the arm controllers
are :class:`hexkit.controllers.base.Controller` s taking the hexapod's
:class:`~hexkit.sensors.Measurement` and :class:`~hexkit.controllers.base.ReferenceSample` (the
six leg channels become the n joints), their outer loop is
:meth:`~hexkit.controllers.base.LoopGains.virtual_control`, and the sensor is the hexapod's
:class:`~hexkit.sensors.LegSensor` on n channels: one set of sensor and outer-loop formulas.
Two parts stay arm-specific on purpose: the result type (:class:`SerialSimResult`: joint
histories and summary keys in [rad] and [N m]; the hexapod's ``SimResult`` is a leg/platform
record with a documented npz layout) and the RK4 step on ``pin.aba`` (the hexapod's integrators
step its 13-vector with a quaternion renormalisation, compiled).

``hexkit.serial`` and ``hexkit.serial_robots`` re-export these names for older imports.
"""

from .conditioning import SerialMap, serial_conditioning
from .control import JointSines, SerialComputedTorqueController, SerialIndiController, joint_sensor
from .robots import (ROBOTS, SerialRobot, add_payload, configuration, load_robot, load_serial_robot, mass_matrix,
                     random_configurations, robots_dir, scale_inertias)
from .simulation import SerialSimResult, compare_mismatch, rk4_step, simulate_serial

__all__ = [
    "ROBOTS",
    "JointSines",
    "SerialComputedTorqueController",
    "SerialIndiController",
    "SerialMap",
    "SerialRobot",
    "SerialSimResult",
    "add_payload",
    "compare_mismatch",
    "configuration",
    "joint_sensor",
    "load_robot",
    "load_serial_robot",
    "mass_matrix",
    "random_configurations",
    "rk4_step",
    "robots_dir",
    "scale_inertias",
    "serial_conditioning",
    "simulate_serial",
]
