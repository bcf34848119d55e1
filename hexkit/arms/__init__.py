"""Serial arms: the paper's INDI idea on torque-controlled fixed-base arms, in joint space, and
their conditioning against the hexapod's.

Layer 8: may import :mod:`hexkit.studies` and every layer below.
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "JointSines": "control",
    "ROBOTS": "robots",
    "RobotReport": "report",
    "SerialComputedTorqueController": "control",
    "SerialIndiController": "control",
    "SerialMap": "conditioning",
    "SerialRobot": "robots",
    "SerialSimResult": "simulation",
    "add_payload": "robots",
    "compare_mismatch": "simulation",
    "joint_sensor": "control",
    "load_robot": "robots",
    "load_serial_robot": "robots",
    "mass_matrix": "robots",
    "random_configurations": "robots",
    "rk4_step": "simulation",
    "robot_report": "report",
    "robots_dir": "robots",
    "scale_inertias": "robots",
    "serial_conditioning": "conditioning",
    "simulate_serial": "simulation",
})
