"""hexkit: hexapod (Stewart platform) flight-simulator motion systems in Pinocchio.

A URDF of the SIMONA Research Simulator with its six kinematic loops, constrained multibody
dynamics, the control-effectiveness matrix G = H^T M^-1 H, INDI control and its baselines,
workspace conditioning analysis and a viser viewer.
"""

from __future__ import annotations

import importlib as _importlib

from ._version import __version__

# Public name -> the module that defines it. Loaded on first access (PEP 562), so that importing
# hexkit (e.g. for ``hexkit --help`` or ``--version``) does not load Pinocchio, numba or scipy.
_LAZY = {
    "ActuatorParams": "actuators",
    "AircraftMotion": "aircraft_motion",
    "Circle": "trajectories",
    "ConditionReport": "condition_report",
    "ConditioningMap": "analysis",
    "ConstrainedDynamics": "dynamics",
    "ConvergenceError": "errors",
    "CueResult": "cueing",
    "DivergenceError": "errors",
    "ErrorBudget": "budget",
    "FadeIn": "trajectories",
    "FilteredStep": "trajectories",
    "FrictionParams": "params",
    "HexapodModel": "model",
    "HexkitError": "errors",
    "HydraulicParams": "actuators",
    "ImuParams": "sensors",
    "IndiController": "controllers",
    "LoopGains": "controllers",
    "MassProperties": "newton_euler",
    "ModelError": "errors",
    "MotionTestReport": "motion_tests",
    "NdiController": "controllers",
    "OutputError": "errors",
    "PaperReproduction": "paper",
    "ParameterError": "errors",
    "PidController": "controllers",
    "PidGains": "controllers",
    "Pose": "kinematics",
    "PoseSeries": "trajectories",
    "ReducedDynamics": "dynamics",
    "ReferenceFileError": "errors",
    "SCENARIOS": "scenarios",
    "SRSParams": "params",
    "SRS_LOOP": "loops",
    "Scenario": "scenarios",
    "SensorParams": "sensors",
    "SimResult": "simulation",
    "Simulation": "simulation",
    "Sine": "trajectories",
    "SingularPoseError": "errors",
    "SrsLoop": "loops",
    "StrokeError": "errors",
    "Trajectory": "trajectories",
    "Twist": "kinematics",
    "UnknownOptionError": "errors",
    "WashoutParams": "cueing",
    "WorkspaceError": "analysis",
    "WriteError": "errors",
    "certify": "motion_tests",
    "closed_form_accelerations": "newton_euler",
    "conditioning": "effectiveness",
    "conditioning_map": "analysis",
    "configuration": "kinematics",
    "default_urdf_path": "model",
    "effectiveness_closed_form": "effectiveness",
    "effectiveness_pinocchio": "effectiveness",
    "effectiveness_platform_only": "effectiveness",
    "error_budget": "budget",
    "forward_kinematics": "kinematics",
    "generate_urdf": "urdf",
    "get_scenario": "scenarios",
    "grid_offsets": "analysis",
    "inverse_kinematics": "kinematics",
    "leg_jacobian": "kinematics",
    "load": "model",
    "load_serial_robot": "serial",
    "pose_from_offset": "kinematics",
    "random_offsets": "analysis",
    "rate_study": "studies",
    "reach_limits": "analysis",
    "reproduce_paper": "paper",
    "run_sweep": "sweeps",
    "sample_workspace": "analysis",
    "state_from_pose": "dynamics",
    "state_to_pose_twist": "dynamics",
    "washout": "cueing",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:  # a submodule, e.g. hexkit.analysis
        import importlib.util

        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return _importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'hexkit' has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
