""":class:`DisplayControls`: the "Display" GUI folder shared by the live and the replay viewer:
reference and magnified-error ghosts, leg colouring by force, shadows, and the camera (presets
and following the platform).

Camera presets, in the base frame (z up) unless said otherwise: "Start" (the initial oblique
view), "Top", "Side" (from -y), and "Pilot's eye", which sits in the platform frame above the
cockpit's front edge and looks ahead. "Follow platform" moves each browser's camera with the
platform: it translates with the platform origin, and in "Pilot's eye" it rides rigidly with the
platform pose. A preset is applied to the browser that pressed it (each browser has its own
camera); following writes 2 camera messages per browser per drawn frame, so it is off by default.
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import Pose
from .inputs import CheckedNumber
from .presets import SliderRange

__all__ = ["CAMERA_PRESETS", "DisplayControls", "camera_for"]

# name -> (eye, target, in platform frame?) [m]
CAMERA_PRESETS: dict[str, tuple[tuple, tuple, bool]] = {
    "Start": ((5.2, -5.2, 3.6), (0.0, 0.0, 1.3), False),
    "Top": ((0.0, -0.01, 12.0), (0.0, 0.0, 1.3), False),
    "Side": ((0.0, -7.5, 1.5), (0.0, 0.0, 1.3), False),
    "Pilot's eye": ((1.4, 0.0, 1.1), (6.0, 0.0, -1.0), True),
}
ERROR_GAIN_RANGE = SliderRange(1.0, 1e5, 1.0)


def camera_for(preset: str, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) in the base frame [m] of a preset, for the platform ``pose``
    (T_base_platform; used by presets in the platform frame)."""
    eye, target, in_platform = CAMERA_PRESETS[preset]
    eye, target = np.array(eye, dtype=float), np.array(target, dtype=float)
    if in_platform:
        R, p = np.asarray(pose.rotation), np.asarray(pose.position)
        return p + R @ eye, p + R @ target
    return eye, target


class DisplayControls:
    """Builds the Display folder on ``server.gui`` for a :class:`~hexkit.viewer.scene.HexapodScene`.

    Args:
        server: The viser server. scene: The scene the controls drive.
        force_colours: Offer colouring the legs by force (and its scale).
    """

    def __init__(self, server, scene, force_colours: bool = True):
        self.server, self.scene = server, scene
        self.preset = "Start"
        self._follow_from: Pose | None = None  # platform pose at the last camera move
        gui = server.gui
        with gui.add_folder("Display", expand_by_default=False):
            self.show_reference = gui.add_checkbox("Reference pose (ghost)", initial_value=True)
            self.show_error = gui.add_checkbox("Error ghost (magnified)", initial_value=False,
                                               hint="the reference moved by N times the platform's pose error")
            self.error_gain = gui.add_number("Error magnification N [x]", initial_value=scene.error_gain,
                                             min=ERROR_GAIN_RANGE.lo, max=ERROR_GAIN_RANGE.hi, step=1.0)
            self.colour_forces = gui.add_checkbox("Colour legs by force", initial_value=False)
            self.force_scale = gui.add_number("Force colour scale [kN]", initial_value=scene.force_scale / 1e3,
                                              min=1.0, max=1000.0, step=1.0)
            self.shadows = gui.add_checkbox("Shadows", initial_value=False)
            self.camera = gui.add_button_group("Camera", tuple(CAMERA_PRESETS))
            self.follow = gui.add_checkbox("Follow platform", initial_value=False)
        self.show_reference.on_update(lambda e: setattr(scene, "reference_visible", bool(e.target.value)))
        self.show_error.on_update(lambda e: setattr(scene, "error_ghost_visible", bool(e.target.value)))
        self.colour_forces.on_update(lambda e: setattr(scene, "force_colouring", bool(e.target.value)))
        self.shadows.on_update(lambda e: server.scene.configure_default_lights(cast_shadow=bool(e.target.value)))
        self.force_input = CheckedNumber(self.force_scale, "Force colour scale [kN]", SliderRange(1.0, 1000.0, 1.0),
                                         self._set_force_scale, lambda: scene.force_scale / 1e3)
        self.gain_input = CheckedNumber(self.error_gain, "Error magnification N", ERROR_GAIN_RANGE,
                                        self._set_gain, lambda: scene.error_gain)
        self.camera.on_click(self._on_camera)
        self.follow.on_update(lambda e: setattr(self, "_follow_from", None))
        self.last_pose: Pose | None = None

    def _set_force_scale(self, kn: float) -> float:
        self.scene.force_scale = 1e3 * float(kn)
        return float(kn)

    def _set_gain(self, gain: float) -> float:
        self.scene.error_gain = float(gain)
        return float(gain)

    @property
    def key(self) -> tuple:
        """What, besides the state, changes the drawing (a redraw is due when it changes)."""
        s = self.scene
        return (s.force_colouring, s.force_scale, s.error_ghost_visible, s.error_gain, s.reference_visible)

    def _on_camera(self, event) -> None:
        self.preset = str(event.target.value)
        if event.client is not None:
            self.apply_preset(event.client, self.preset)

    def apply_preset(self, client, preset: str) -> None:
        """Put ``client``'s camera on a preset (at the last drawn platform pose)."""
        pose = self.last_pose or self.scene.neutral_pose
        eye, target = camera_for(preset, pose)
        with client.atomic():
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = eye
            client.camera.look_at = target
        self._follow_from = pose

    def drawn(self, pose: Pose) -> None:
        """Call after each drawn frame: moves the cameras when following the platform."""
        self.last_pose = pose
        if not self.follow.value:
            return
        before, self._follow_from = self._follow_from, pose
        if before is None:
            return
        rigid = CAMERA_PRESETS.get(self.preset, (None, None, False))[2]
        for client in list(self.server.get_clients().values()):
            try:
                if rigid:
                    eye, target = camera_for(self.preset, pose)
                    client.camera.position = eye
                    client.camera.look_at = target
                else:
                    client.camera.position = np.asarray(client.camera.position) + (pose.position - before.position)
            except (AssertionError, ValueError):  # the browser has not reported its camera yet
                pass

    def close(self) -> None:
        self.force_input.close()
        self.gain_input.close()
