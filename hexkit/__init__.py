"""hexkit: hexapod (Stewart platform) flight-simulator motion systems in Pinocchio.

A URDF of the SIMONA Research Simulator with its six kinematic loops, constrained multibody
dynamics, the control-effectiveness matrix G = H^T M^-1 H, INDI control and its baselines,
workspace conditioning analysis and a viser viewer.

This namespace holds the names a user's script needs; everything else lives in its subpackage
(``docs/architecture.md``): :mod:`hexkit.model`, :mod:`hexkit.devices`, :mod:`hexkit.motion`,
:mod:`hexkit.control`, :mod:`hexkit.sim`, :mod:`hexkit.studies`, :mod:`hexkit.arms`,
:mod:`hexkit.report`, :mod:`hexkit.cli`, :mod:`hexkit.viewer`. Names load on first access, so
``import hexkit`` does not load Pinocchio, numba or scipy.
"""

from __future__ import annotations

from ._lazy import attach
from ._version import __version__ as __version__

__getattr__, __dir__, __all__ = attach(__name__, {
    "ActuatorParams": "devices.actuators",
    "AircraftMotion": "motion.aircraft",
    "Circle": "motion.trajectories",
    "ConstrainedDynamics": "model.dynamics",
    "DivergenceError": "errors",
    "FrictionParams": "model.params",
    "HexapodModel": "model.loader",
    "HexkitError": "errors",
    "IndiController": "control.indi",
    "LoopGains": "control.protocol",
    "ModelError": "errors",
    "ParameterError": "errors",
    "Pose": "model.kinematics",
    "PoseSeries": "motion.trajectories",
    "SCENARIOS": "sim.scenarios",
    "SRSParams": "model.params",
    "Scenario": "sim.scenarios",
    "SensorParams": "devices.sensors",
    "SimResult": "sim.results",
    "Simulation": "sim.simulation",
    "Sine": "motion.trajectories",
    "StrokeError": "errors",
    "Twist": "model.kinematics",
    "WashoutParams": "motion.cueing",
    "certify": "studies.motion_tests",
    "condition_report": "studies.conditioning",
    "conditioning": "model.effectiveness",
    "effectiveness_pinocchio": "model.effectiveness",
    "error_budget": "studies.budget",
    "forward_kinematics": "model.kinematics",
    "generate_urdf": "model.urdf",
    "get_scenario": "sim.scenarios",
    "inverse_kinematics": "model.kinematics",
    "load": "model.loader",
    "pose_from_offset": "model.kinematics",
    "reproduce_paper": "studies.paper",
    "run_sweep": "studies.sweeps",
    "sample_workspace": "studies.workspace",
    "washout": "motion.cueing",
})
