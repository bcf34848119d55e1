"""Serial arms: moved to :mod:`hexkit.arms` (closed-loop simulation in :mod:`hexkit.arms.simulation`,
controllers in :mod:`hexkit.arms.control`); these names are re-exported for older imports."""

from .arms import (JointSines, SerialComputedTorqueController, SerialIndiController, SerialRobot, SerialSimResult,
                   add_payload, compare_mismatch, load_serial_robot, scale_inertias, simulate_serial)

__all__ = ["JointSines", "SerialComputedTorqueController", "SerialIndiController", "SerialRobot", "SerialSimResult",
           "add_payload", "compare_mismatch", "load_serial_robot", "scale_inertias", "simulate_serial"]
