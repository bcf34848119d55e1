""":class:`HexapodScene`: a hexapod drawn in a viser scene from its URDF visuals, posed from
Pinocchio.

One kinematics for the whole project: a platform pose goes through
:func:`hexkit.model.kinematics.configuration` (analytic IK) to the closed tree configuration q, and
``pinocchio.framesForwardKinematics`` gives every body's ``data.oMf[i]`` = ``T_world_<frame i>``
(the world frame of the model is the hexapod's base frame, z up). Quaternions are xyzw inside
hexkit and wxyz in viser; :func:`wxyz_from_rotation` is the only conversion.

Drawing (viser 1.1.1 costs about 70 us per handle write, DESIGN.md section 6, so the number of
writes per update is what matters):

- static visuals (base plate): plain meshes, written once;
- leg visuals: one batched mesh per distinct geometry (all six cylinders are one node, all six
  pistons another), 2 writes per group per update, plus 1 for the colours when the legs are
  coloured by force;
- other moving bodies (platform): one frame node per link with its visuals as fixed children,
  2 writes per link per update;
- the reference pose: a frame with axes and a translucent copy of the platform visuals, 2 writes;
  the copy is 2 % larger than the platform, so at small errors it wraps the platform instead of
  z-fighting with it (the coincident faces flickered);
- the magnified error ghost (:func:`magnified_pose`): a second translucent copy at the reference
  pose moved by ``error_gain`` times the error of the actual pose, so micrometre errors become
  visible; 2 writes while shown.

The drawn joints (:func:`~hexkit.viewer.visuals.joint_visuals`) add one batched group (the six
universal-joint crosses, 2 writes) and balls under the platform node (no writes).

For the SRS that is 10 writes per update (+1 per leg group with force colouring, +2 with the
error ghost).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pinocchio as pin

from ..model.kinematics import Pose, configuration
from ..model.loader import HexapodModel
from .visuals import Visual, joint_visuals, load_visuals

__all__ = ["HexapodScene", "force_colours", "magnified_pose", "wxyz_from_rotation"]

_GHOST_OPACITY = 0.3
_GHOST_SCALE = 1.02  # reference ghost size / platform size [-]
_REFERENCE_RGB = (120, 220, 140)
_ERROR_RGB = (230, 60, 200)
_TENSION_RGB = np.array([40.0, 90.0, 230.0])  # force < 0 (the leg pulls)
_COMPRESSION_RGB = np.array([230.0, 40.0, 30.0])  # force > 0 (the leg pushes)


def wxyz_from_rotation(R: np.ndarray) -> np.ndarray:
    """Unit quaternion in viser's (w, x, y, z) order for a rotation matrix, shape (4,)."""
    # Fortran order: pin 4.1.0's Quaternion(R) leaks 80 B per call on a C-order 3x3 array.
    xyzw = pin.Quaternion(np.asfortranarray(R, dtype=float)).normalized().coeffs()
    return np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])


def magnified_pose(reference: Pose, actual: Pose, gain: float) -> Pose:
    """The reference pose moved by ``gain`` times the error of ``actual``: position
    p_ref + gain (p - p_ref), rotation R_ref exp(gain log(R_ref^T R)) (both in the base frame;
    the rotation error is taken in the reference platform frame). gain 1 gives ``actual``."""
    p = reference.position + gain * (np.asarray(actual.position) - reference.position)
    R_err = np.asarray(reference.rotation).T @ np.asarray(actual.rotation)
    R = np.asarray(reference.rotation) @ pin.exp3(gain * pin.log3(np.asfortranarray(R_err)))
    return Pose(p, R)


def force_colours(base_rgb: np.ndarray, forces: np.ndarray, scale: float) -> np.ndarray:
    """Per-leg colours: ``base_rgb`` blended towards red (push, F > 0) or blue (pull, F < 0) by
    ``|F| / scale`` (saturating at 1).

    Args:
        base_rgb: Colour at zero force, shape (3,) or (6, 3), [0-255].
        forces: Actuator forces, shape (6,), [N].
        scale: Force of full colour in [N], > 0.

    Returns:
        uint8 colours, shape (6, 3).
    """
    f = np.clip(np.asarray(forces, dtype=float) / scale, -1.0, 1.0)[:, None]
    target = np.where(f > 0, _COMPRESSION_RGB, _TENSION_RGB)
    rgb = (1 - np.abs(f)) * np.broadcast_to(base_rgb, (6, 3)) + np.abs(f) * target
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


class _LegGroup:
    """Identical leg visuals drawn as one batched mesh; ``legs[n]`` is the leg of instance n."""

    def __init__(self, handle, visuals: list[Visual]):
        self.handle = handle
        self.visuals = visuals
        self.frame_ids = [v.frame_id for v in visuals]
        self.placements = [v.T_link_visual for v in visuals]
        self.legs = np.array([v.leg for v in visuals])
        self.base_rgb = np.array([v.rgb_uint8 for v in visuals], dtype=float)
        self.by_force = visuals[0].key[0] != "u-joint"  # joints keep their colour


class HexapodScene:
    """The hexapod's viser nodes and the one method that poses them.

    Args:
        scene: ``server.scene`` of a :class:`viser.ViserServer`.
        hexapod: The model (its Pinocchio frames pose the visuals).
        visuals: Output of :func:`hexkit.viewer.visuals.load_visuals`; default: read from the
            URDF the model was loaded from.
        root: Scene-tree path of the hexapod nodes.
        show_reference: Draw the reference pose (frame and translucent platform).
        draw_joints: Add :func:`hexkit.viewer.visuals.joint_visuals` (universal-joint crosses,
            spherical-joint balls) to the URDF's visuals.
    """

    def __init__(self, scene, hexapod: HexapodModel, visuals: list[Visual] | None = None,
                 root: str = "/hexapod", show_reference: bool = True, draw_joints: bool = True):
        self._scene = scene
        self._hexapod = hexapod
        self._data = hexapod.model.createData()
        self._root = root
        self._visuals = list(visuals if visuals is not None else load_visuals(hexapod))
        if draw_joints:
            self._visuals += joint_visuals(hexapod)
        self._force_colouring = False
        self._colours_dirty = False
        self.force_scale = 3.0e4
        self.writes_per_update = 0
        g = hexapod.geometry
        neutral = Pose(g.neutral_position, g.neutral_rotation)
        self._frames_at(neutral)
        oMf = self._data.oMf
        self._static = []
        self._groups: list[_LegGroup] = []
        self._bodies: dict[int, object] = {}  # frame id -> frame handle
        grouped: dict[tuple, list[Visual]] = defaultdict(list)
        by_link: dict[int, list[Visual]] = defaultdict(list)
        for v in self._visuals:
            if v.role == "leg":
                grouped[v.key].append(v)
            elif v.role == "body":
                by_link[v.frame_id].append(v)
            else:
                T = oMf[v.frame_id] * v.T_link_visual
                self._static.append(scene.add_mesh_simple(
                    f"{root}/static/{v.link}_{len(self._static)}", v.vertices, v.faces, color=v.rgb_uint8,
                    wxyz=wxyz_from_rotation(T.rotation), position=T.translation))
        for n, (key, vs) in enumerate(grouped.items()):
            vs.sort(key=lambda v: v.leg)
            positions, wxyzs = self._instance_poses(vs)
            handle = scene.add_batched_meshes_simple(
                f"{root}/legs/group{n}", vs[0].vertices, vs[0].faces,
                batched_wxyzs=wxyzs, batched_positions=positions,
                batched_colors=np.array([v.rgb_uint8 for v in vs], dtype=np.uint8), lod="off")
            self._groups.append(_LegGroup(handle, vs))
        for fid, vs in by_link.items():
            name = f"{root}/{vs[0].link}"
            T = oMf[fid]
            self._bodies[fid] = scene.add_frame(name, show_axes=False, wxyz=wxyz_from_rotation(T.rotation),
                                                position=T.translation)
            for j, v in enumerate(vs):
                scene.add_mesh_simple(f"{name}/visual{j}", v.vertices, v.faces, color=v.rgb_uint8,
                                      wxyz=wxyz_from_rotation(v.T_link_visual.rotation),
                                      position=v.T_link_visual.translation)
        self._reference = self._error_ghost = None
        self.error_gain = 100.0
        if show_reference:
            self._reference = self._add_reference(f"{root}_reference", by_link, neutral)
            self._error_ghost = self._add_reference(f"{root}_error_ghost", by_link, neutral, rgb=_ERROR_RGB,
                                                    scale=1.0, axes=False)
            self._error_ghost.visible = False

    def _add_reference(self, name: str, by_link: dict[int, list[Visual]], pose: Pose, rgb=_REFERENCE_RGB,
                       scale: float = _GHOST_SCALE, axes: bool = True):
        """A frame at the reference platform pose (= ``oMi`` of the free-flyer joint) holding a
        translucent copy, ``scale`` times larger, of every visual rigidly attached to the
        platform joint."""
        model = self._hexapod.model
        handle = self._scene.add_frame(name, show_axes=axes, axes_length=2.0, axes_radius=0.02,
                                       wxyz=wxyz_from_rotation(pose.rotation), position=pose.position)
        n = 0
        for fid, vs in by_link.items():
            frame = model.frames[fid]
            if frame.parentJoint != self._hexapod.platform_joint_id:
                continue
            for v in vs:
                T = frame.placement * v.T_link_visual  # in the free-flyer joint frame
                self._scene.add_mesh_simple(f"{name}/ghost{n}", v.vertices * np.float32(scale), v.faces,
                                            color=rgb, opacity=_GHOST_OPACITY, wxyz=wxyz_from_rotation(T.rotation),
                                            position=T.translation, cast_shadow=False, receive_shadow=False)
                n += 1
        return handle

    def _frames_at(self, pose: Pose) -> None:
        q, _ = configuration(self._hexapod, pose, check_stroke=False)
        pin.framesForwardKinematics(self._hexapod.model, self._data, q)

    def _instance_poses(self, visuals) -> tuple[np.ndarray, np.ndarray]:
        oMf = self._data.oMf
        positions = np.empty((len(visuals), 3))
        wxyzs = np.empty((len(visuals), 4))
        for n, v in enumerate(visuals):
            T = oMf[v.frame_id] * v.T_link_visual
            positions[n] = T.translation
            wxyzs[n] = wxyz_from_rotation(T.rotation)
        return positions, wxyzs

    @property
    def force_colouring(self) -> bool:
        """Colour the legs by actuator force (see :func:`force_colours`)."""
        return self._force_colouring

    @force_colouring.setter
    def force_colouring(self, on: bool) -> None:
        self._force_colouring = bool(on)
        self._colours_dirty = True

    @property
    def reference_visible(self) -> bool:
        return self._reference is not None and self._reference.visible

    @reference_visible.setter
    def reference_visible(self, on: bool) -> None:
        if self._reference is not None:
            self._reference.visible = bool(on)

    @property
    def error_ghost_visible(self) -> bool:
        """Show the magnified error ghost (pose :func:`magnified_pose` with :attr:`error_gain`)."""
        return self._error_ghost is not None and self._error_ghost.visible

    @error_ghost_visible.setter
    def error_ghost_visible(self, on: bool) -> None:
        if self._error_ghost is not None:
            self._error_ghost.visible = bool(on)

    def error_ghost_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) [m], wxyz (4,)) last written to the error ghost."""
        return np.array(self._error_ghost.position), np.array(self._error_ghost.wxyz)

    def update(self, pose: Pose, forces: np.ndarray | None = None, reference: Pose | None = None) -> int:
        """Pose every moving node for the platform ``pose`` (T_base_platform); colour the legs
        by ``forces`` (6,) [N] when force colouring is on; move the reference frame to
        ``reference``. Call it inside ``with server.atomic():`` so clients apply it at once.

        Returns:
            The number of handle writes made.
        """
        self._frames_at(pose)
        writes = 0
        by_force = self._force_colouring and forces is not None
        restore = self._colours_dirty and not self._force_colouring
        for group in self._groups:
            positions, wxyzs = self._instance_poses(group.visuals)
            group.handle.batched_positions = positions
            group.handle.batched_wxyzs = wxyzs
            writes += 2
            if by_force and group.by_force:
                group.handle.batched_colors = force_colours(group.base_rgb, np.asarray(forces)[group.legs],
                                                            self.force_scale)
                writes += 1
            elif restore and group.by_force:
                group.handle.batched_colors = group.base_rgb.astype(np.uint8)
                writes += 1
        if restore:
            self._colours_dirty = False
        oMf = self._data.oMf
        for fid, handle in self._bodies.items():
            handle.position = oMf[fid].translation
            handle.wxyz = wxyz_from_rotation(oMf[fid].rotation)
            writes += 2
        if reference is not None and self._reference is not None:
            self._reference.position = reference.position
            self._reference.wxyz = wxyz_from_rotation(reference.rotation)
            writes += 2
            if self._error_ghost.visible:
                ghost = magnified_pose(reference, pose, self.error_gain)
                self._error_ghost.position = ghost.position
                self._error_ghost.wxyz = wxyz_from_rotation(ghost.rotation)
                writes += 2
        self.writes_per_update = writes
        return writes

    def body_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) [m], wxyz (4,)) last written to the frame node of a moving body."""
        fid = self._hexapod.model.getFrameId(link, pin.FrameType.BODY)
        handle = self._bodies[fid]
        return np.array(handle.position), np.array(handle.wxyz)

    def leg_instance_positions(self) -> list[np.ndarray]:
        """Last written positions of each batched leg group, shape (n, 3) each, [m]."""
        return [np.array(g.handle.batched_positions) for g in self._groups]

    @property
    def neutral_pose(self) -> Pose:
        """The model's neutral platform pose (T_base_platform)."""
        g = self._hexapod.geometry
        return Pose(g.neutral_position, g.neutral_rotation)

    @property
    def platform_link(self) -> str:
        return self._hexapod.model.frames[self._hexapod.platform_frame_id].name

    def remove(self) -> None:
        """Remove every node this scene added."""
        handles = list(self._static) + [g.handle for g in self._groups] + list(self._bodies.values())
        if self._reference is not None:
            handles += [self._reference, self._error_ghost]
        for h in handles:
            h.remove()
        self._static, self._groups, self._bodies, self._reference, self._error_ghost = [], [], {}, None, None
