"""The visual geometry of a hexapod URDF, read once and tied to Pinocchio frames.

Every ``<visual>`` of the URDF (parsed with yourdfpy, which ignores the ``<loop_joint>``
closures) becomes a :class:`Visual`: a triangle mesh in its own frame, its placement
``T_link_visual`` in the link frame, the Pinocchio frame id of the link (so that
``data.oMf[frame_id] @ T_link_visual`` is ``T_world_visual``) and its role:

- ``"static"``: on a body fixed to the world (the base plate); drawn once.
- ``"leg"``: on a body moved by the joints of leg i (cross link, cylinder, piston).
- ``"body"``: on any other moving body (the platform and what is fixed to it).

Primitives (box, cylinder, sphere) are tessellated with trimesh; ``<mesh>`` files are read at
start-up only, relative to the URDF's directory (``package://`` is stripped). Nothing here is
ever read on request of a browser.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh
import yourdfpy

from ..errors import ModelError
from ..model.loader import HexapodModel

__all__ = ["Visual", "joint_visuals", "load_visuals"]

_DEFAULT_RGBA = (0.7, 0.7, 0.7, 1.0)
_CYLINDER_SECTIONS = 32


@dataclass(frozen=True)
class Visual:
    """One URDF visual, ready to draw.

    Attributes:
        link: Name of the URDF link.
        frame_id: Pinocchio frame of that link (``data.oMf[frame_id]`` is ``T_world_link``).
        T_link_visual: Placement of the geometry in the link frame.
        vertices: Mesh vertices in the visual frame, shape (V, 3), [m], float32.
        faces: Triangles, shape (F, 3), uint32.
        rgba: Colour, 4 floats in [0, 1].
        key: Geometry identity (kind, sizes, colour); equal keys draw as one batched mesh.
        role: "static", "leg" or "body" (see the module docstring).
        leg: Leg index 0-5 for role "leg", else None.
        joint_id: Pinocchio joint the link moves with (0 for static visuals).
    """

    link: str
    frame_id: int
    T_link_visual: pin.SE3
    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]
    key: tuple
    role: str
    leg: int | None
    joint_id: int

    @property
    def rgb_uint8(self) -> tuple[int, int, int]:
        return tuple(int(round(255 * c)) for c in self.rgba[:3])


def _resolve_mesh(filename: str, urdf_dir: Path) -> Path:
    name = filename
    for prefix in ("package://", "file://"):
        if name.startswith(prefix):
            name = name[len(prefix):]
    path = Path(name)
    candidates = [path] if path.is_absolute() else [urdf_dir / path, urdf_dir / Path(*path.parts[1:])]
    for c in candidates:
        if c.is_file():
            return c
    raise ModelError(f"mesh file {filename!r} not found (looked in {', '.join(map(str, candidates))})")


def _geometry(geometry, urdf_dir: Path, link: str) -> tuple[np.ndarray, np.ndarray, tuple]:
    if geometry.box is not None:
        size = tuple(float(x) for x in geometry.box.size)
        mesh, key = trimesh.creation.box(extents=size), ("box", size)
    elif geometry.cylinder is not None:
        r, h = float(geometry.cylinder.radius), float(geometry.cylinder.length)
        # trimesh and URDF agree: axis along z, centred on the origin.
        mesh, key = trimesh.creation.cylinder(radius=r, height=h, sections=_CYLINDER_SECTIONS), ("cylinder", r, h)
    elif geometry.sphere is not None:
        r = float(geometry.sphere.radius)
        mesh, key = trimesh.creation.icosphere(subdivisions=2, radius=r), ("sphere", r)
    elif geometry.mesh is not None:
        path = _resolve_mesh(geometry.mesh.filename, urdf_dir)
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except Exception as exc:  # trimesh raises many types for unreadable files
            raise ModelError(f"link {link!r}: cannot read mesh {path}: {exc}") from None
        scale = geometry.mesh.scale
        scale = np.ones(3) if scale is None else np.broadcast_to(np.asarray(scale, dtype=float), (3,))
        mesh.apply_scale(scale)
        key = ("mesh", str(path), tuple(float(s) for s in scale))
    else:
        raise ModelError(f"link {link!r}: a <visual> without box, cylinder, sphere or mesh geometry")
    return np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32), key


def _rgba(material, materials: dict) -> tuple[float, float, float, float]:
    if material is None:
        return _DEFAULT_RGBA
    color = material.color
    if color is None and material.name in materials:
        color = materials[material.name].color
    if color is None:
        return _DEFAULT_RGBA
    return tuple(float(c) for c in np.asarray(color.rgba, dtype=float).reshape(4))


def _roles(hexapod: HexapodModel) -> dict[int, int]:
    """Joint id -> leg index for every joint of every leg chain."""
    leg_of_joint = {}
    for i, ids in enumerate(zip(hexapod.u1_joint_ids, hexapod.u2_joint_ids, hexapod.act_joint_ids)):
        for j in ids:
            leg_of_joint[j] = i
    return leg_of_joint


def load_visuals(hexapod: HexapodModel, urdf_path: str | Path | None = None) -> list[Visual]:
    """The visuals of ``urdf_path`` (default: the file ``hexapod`` was loaded from).

    Raises:
        ModelError: the URDF cannot be parsed, a link has no Pinocchio frame, or a mesh file is
            missing or unreadable.
    """
    path = Path(urdf_path) if urdf_path is not None else Path(hexapod.urdf_path)
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises lxml / value errors of several kinds
        raise ModelError(f"{path}: yourdfpy could not parse the URDF: {exc}") from None
    materials = {m.name: m for m in urdf.robot.materials}
    model = hexapod.model
    leg_of_joint = _roles(hexapod)
    visuals = []
    for link in urdf.robot.links:
        if not link.visuals:
            continue
        if not model.existFrame(link.name, pin.FrameType.BODY):
            raise ModelError(f"{path}: link {link.name!r} has visuals but no Pinocchio body frame")
        fid = model.getFrameId(link.name, pin.FrameType.BODY)
        joint = model.frames[fid].parentJoint
        if joint == 0:
            role, leg = "static", None
        elif joint in leg_of_joint:
            role, leg = "leg", leg_of_joint[joint]
        else:
            role, leg = "body", None
        for v in link.visuals:
            origin = np.eye(4) if v.origin is None else np.asarray(v.origin, dtype=float)
            vertices, faces, key = _geometry(v.geometry, path.parent, link.name)
            rgba = _rgba(v.material, materials)
            visuals.append(Visual(link.name, fid, pin.SE3(origin[:3, :3].copy(), origin[:3, 3].copy()),
                                  vertices, faces, rgba, key + (rgba,), role, leg, joint))
    if not visuals:
        raise ModelError(f"{path}: the URDF has no <visual> elements to draw")
    return visuals


_JOINT_RGBA = (0.25, 0.25, 0.28, 1.0)


def joint_visuals(hexapod: HexapodModel, size: float = 0.09) -> list[Visual]:
    """Drawn joints (the URDF has no visuals for them): at each lower gimbal a cross (bars along
    the two universal-joint axes, x and y of the body after the first gimbal joint, so it turns
    with that joint), role "leg"; at each upper gimbal a sphere on the platform link, role
    "body" (it moves with the platform node, no extra handle writes).

    Args:
        size: Sphere radius and half the cross bar length [m].
    """
    model = hexapod.model
    bars = trimesh.util.concatenate([trimesh.creation.box(extents=(2 * size, 0.35 * size, 0.35 * size)),
                                     trimesh.creation.box(extents=(0.35 * size, 2 * size, 0.35 * size))])
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.8 * size)
    out = []
    for i, jid in enumerate(hexapod.u1_joint_ids):
        fid = next(k for k, f in enumerate(model.frames) if f.parentJoint == jid and f.type == pin.FrameType.BODY)
        T = model.frames[fid].placement.inverse()  # the cross centred on the joint (the gimbal centre)
        out.append(Visual(model.frames[fid].name, fid, T, np.asarray(bars.vertices, dtype=np.float32),
                          np.asarray(bars.faces, dtype=np.uint32), _JOINT_RGBA, ("u-joint", size, _JOINT_RGBA),
                          "leg", i, jid))
    pid = hexapod.platform_frame_id
    T_joint_link = model.frames[pid].placement
    for i, p_platform_joint in enumerate(np.asarray(hexapod.geometry.upper_joints, dtype=float)):
        T = T_joint_link.inverse() * pin.SE3(np.eye(3), p_platform_joint)
        out.append(Visual(model.frames[pid].name, pid, T, np.asarray(ball.vertices, dtype=np.float32),
                          np.asarray(ball.faces, dtype=np.uint32), _JOINT_RGBA, ("s-joint", size, _JOINT_RGBA),
                          "body", None, model.frames[pid].parentJoint))
    return out
