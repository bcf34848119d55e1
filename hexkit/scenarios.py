"""Named, documented simulation presets (the paper's figures and the baselines).

Mass mismatch convention: ``mass_scale`` is the controller's nominal platform mass (and inertia)
divided by the true one. ``paper-mass50`` uses a model 50 % heavier than the platform (1.5),
``paper-mass50-light`` one 50 % lighter (0.5); the paper does not say which sign it ran.

All paper scenarios run the paper's reference (horizontal circle, radius 0.5 m, period 5 s) at
1000 Hz on the plant with joint friction (the paper's detailed SRS model has friction; the
values are assumed, :class:`hexkit.params.FrictionParams`), lengths measured and differentiated
numerically as on the SRS.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .controllers import IndiController, LoopGains, NdiController, PidController, PidGains
from .errors import ParameterError, UnknownOptionError
from .model import HexapodModel
from .params import FrictionParams
from .sensors import SensorParams
from .simulation import Simulation
from .trajectories import Circle, Trajectory

__all__ = ["CONTROLLERS", "SCENARIOS", "PAPER_SCENARIOS", "Scenario", "build_controller", "get_scenario"]

CONTROLLERS = ("indi", "ndi", "pid")


@dataclass(frozen=True)
class Scenario:
    """A simulation preset.

    Attributes:
        name, description: identification; description is one line.
        controller: "indi", "ndi" or "pid".
        g_source, g_model: INDI's G_n (see :class:`hexkit.controllers.IndiController`).
        mass_scale: nominal / true platform mass and inertia.
        gains: INDI / NDI outer loop; pid_gains: PID gains.
        synchronised: INDI F_0 alignment.
        trajectory: reference. duration: default run length [s]. rate_hz: control rate [Hz].
        friction: true plant friction (None: frictionless). sensor: sensor model.
        paper_figure: the paper figure it reproduces, if any.
    """

    name: str
    description: str
    controller: str = "indi"
    g_source: str = "state"
    g_model: str = "full"
    mass_scale: float = 1.0
    gains: LoopGains = LoopGains()
    pid_gains: PidGains = PidGains()
    synchronised: bool = True
    trajectory: Trajectory = field(default_factory=Circle)
    duration: float = 10.0
    rate_hz: float = 1000.0
    friction: FrictionParams | None = field(default_factory=FrictionParams)
    sensor: SensorParams = SensorParams()
    paper_figure: str = ""

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise UnknownOptionError("controller", self.controller, CONTROLLERS)
        for name in ("mass_scale", "duration", "rate_hz"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v == v and abs(v) != float("inf") and v > 0):
                raise ParameterError(name, f"must be a finite number > 0, got {v!r}")

    def replace(self, **changes) -> "Scenario":
        return dataclasses.replace(self, **changes)

    def simulation(self, hexapod: HexapodModel) -> Simulation:
        """A ready-to-run :class:`Simulation` of this scenario."""
        meta = {"scenario": self.name, "description": self.description, "mass_scale": self.mass_scale,
                "g_source": self.g_source, "g_model": self.g_model, "synchronised": self.synchronised,
                "friction": dataclasses.asdict(self.friction) if self.friction else None,
                "sensor": dataclasses.asdict(self.sensor), "trajectory": repr(self.trajectory)}
        return Simulation(hexapod, build_controller(self, hexapod), self.trajectory, rate_hz=self.rate_hz,
                          sensor=self.sensor, friction=self.friction, name=self.name, meta=meta)


def build_controller(s: Scenario, hexapod: HexapodModel):
    """The controller a scenario describes."""
    if s.controller == "indi":
        return IndiController(hexapod, s.gains, s.g_source, s.g_model, s.mass_scale, s.sensor, s.synchronised)
    if s.controller == "ndi":
        return NdiController(hexapod, s.gains, s.mass_scale)
    return PidController(hexapod, s.pid_gains, s.mass_scale)


_LIST = [
    Scenario("paper-nominal", "INDI, G from the true state, full model (Figs. 4-5)", paper_figure="4-5"),
    Scenario("paper-setpoint", "INDI, G at the set-point, platform-only M_s (Eq. 24, Fig. 6)",
             g_source="setpoint", g_model="platform", paper_figure="6"),
    Scenario("paper-mass50", "as paper-setpoint, model platform mass +50 % (Fig. 7)",
             g_source="setpoint", g_model="platform", mass_scale=1.5, paper_figure="7"),
    Scenario("paper-mass50-light", "as paper-setpoint, model platform mass -50 % (Fig. 7, other sign)",
             g_source="setpoint", g_model="platform", mass_scale=0.5, paper_figure="7"),
    Scenario("ndi-nominal", "NDI (computed torque), exact inertias, state from forward kinematics",
             controller="ndi"),
    Scenario("ndi-mass50", "NDI with model platform mass +50 % (the paper's contrast)", controller="ndi",
             mass_scale=1.5),
    Scenario("pid-nominal", "leg-space PID with gravity feed-forward, 4 Hz", controller="pid"),
]
SCENARIOS: dict[str, Scenario] = {s.name: s for s in _LIST}
PAPER_SCENARIOS = tuple(s.name for s in _LIST)


def get_scenario(name: str) -> Scenario:
    """The preset called ``name``; :class:`UnknownOptionError` lists the valid names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise UnknownOptionError("scenario", name, SCENARIOS) from None
