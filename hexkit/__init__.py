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
    # errors
    "DivergenceError": "errors",
    "HexkitError": "errors",
    "ModelError": "errors",
    "ParameterError": "errors",
    "StrokeError": "errors",
    # the model
    "FrictionParams": "model.params",
    "HexapodModel": "model.loader",
    "Pose": "model.kinematics",
    "SRSParams": "model.params",
    "Twist": "model.kinematics",
    "conditioning": "model.effectiveness",
    "effectiveness_pinocchio": "model.effectiveness",
    "forward_kinematics": "model.kinematics",
    "generate_urdf": "model.urdf",
    "inverse_kinematics": "model.kinematics",
    "pose_from_offset": "model.kinematics",
    "load": "model.loader",
    # devices, motion and control
    "ActuatorParams": "devices.actuators",
    "SensorParams": "devices.sensors",
    "Sine": "motion.trajectories",
    "Circle": "motion.trajectories",
    "IndiController": "control.indi",
    "LoopGains": "control.protocol",
    "PoseSeries": "motion.trajectories",
    "WashoutParams": "motion.cueing",
    "washout": "motion.cueing",
    # simulation
    "SCENARIOS": "sim.scenarios",
    "Scenario": "sim.scenarios",
    "SimResult": "sim.results",
    "Simulation": "sim.simulation",
    "get_scenario": "sim.scenarios",
    # studies
    "certify": "studies.motion_tests",
    "condition_report": "studies.conditioning",
    "error_budget": "studies.budget",
    "reproduce_paper": "studies.paper",
    "run_sweep": "studies.sweeps",
    "sample_workspace": "studies.workspace",
})
