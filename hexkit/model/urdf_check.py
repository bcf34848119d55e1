"""Checks of a URDF's elements before Pinocchio reads it, with errors that name the element.

Pinocchio accepts negative, zero or non-physical inertias and NaN origins, and reports a missing
link only generically; :func:`check_urdf` refuses them first:

- every ``<origin xyz rpy>``, ``<axis xyz>``, ``<limit ...>`` and ``<mesh scale>`` holds finite
  numbers (the right count of them);
- every joint's parent and child link exists; link names are unique; no link has two parent
  joints (a closure goes in a ``<loop_joint>``, read by :func:`parse_closures`);
- ``<inertial>``: mass finite and >= 0; with mass > 0 the inertia tensor is positive definite and
  physical (each principal moment at most the sum of the other two, the triangle inequality of
  a real mass distribution); with mass 0 the tensor is zero;
- ``<mesh filename>`` stays inside the URDF's directory (relative paths without ``..`` escaping
  it) or is a ``package://`` URI without ``..``; absolute paths (``/etc/passwd``) and ``file://``
  URIs outside the directory are refused. :func:`resolve_mesh` applies the same rule when a mesh
  is opened.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path, PurePosixPath

import numpy as np

from ..errors import ModelError

__all__ = ["check_urdf", "parse_closures", "resolve_mesh"]

_REL_TOL = 1e-9  # triangle inequality and definiteness, relative to the largest moment


def _floats(text: str | None, count: int, where: str, path: Path, attr: str, default: str | None = None) -> np.ndarray:
    if text is None:
        if default is None:
            raise ModelError(f"{path}: {where}: missing attribute {attr}")
        text = default
    try:
        vals = np.array([float(v) for v in text.split()])
    except ValueError:
        raise ModelError(f"{path}: {where}: {attr}={text!r} is not {count} numbers") from None
    if vals.size != count:
        raise ModelError(f"{path}: {where}: {attr}={text!r} has {vals.size} values, expected {count}")
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"{path}: {where}: {attr}={text!r} is not finite")
    return vals


def _check_origin(el: ET.Element, where: str, path: Path) -> None:
    o = el.find("origin")
    if o is not None:
        _floats(o.get("xyz"), 3, f"{where} <origin>", path, "xyz", "0 0 0")
        _floats(o.get("rpy"), 3, f"{where} <origin>", path, "rpy", "0 0 0")


def _check_inertial(link: ET.Element, where: str, path: Path) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    _check_origin(inertial, f"{where} <inertial>", path)
    m_el = inertial.find("mass")
    if m_el is None:
        raise ModelError(f"{path}: {where} <inertial> has no <mass>")
    m = _floats(m_el.get("value"), 1, f"{where} <mass>", path, "value")[0]
    if m < 0:
        raise ModelError(f"{path}: {where} <mass value={m_el.get('value')!r}>: mass must be >= 0 [kg]")
    i_el = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {}
    for k in keys:
        raw = None if i_el is None else i_el.get(k)
        vals[k] = _floats(raw, 1, f"{where} <inertia>", path, k, "0")[0]
    I = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                  [vals["ixy"], vals["iyy"], vals["iyz"]],
                  [vals["ixz"], vals["iyz"], vals["izz"]]])
    if m == 0:
        if np.any(I != 0):
            raise ModelError(f"{path}: {where}: mass 0 with a non-zero inertia tensor")
        return
    moments = np.linalg.eigvalsh(I)
    scale = max(abs(moments).max(), 1e-300)
    shown = ", ".join(f"{k}={vals[k]:g}" for k in keys)
    if moments[0] <= _REL_TOL * scale:
        raise ModelError(f"{path}: {where} <inertia {shown}>: not positive definite (principal moments "
                         f"{', '.join(f'{x:.4g}' for x in moments)} kg m^2)")
    a, b, c = moments
    if c > (a + b) * (1 + _REL_TOL):
        raise ModelError(f"{path}: {where} <inertia {shown}>: not physical; the largest principal moment "
                         f"{c:.4g} exceeds the sum of the other two {a + b:.4g} kg m^2 (triangle inequality)")


def _mesh_inside(filename: str, base: Path) -> Path | None:
    """The resolved path of a mesh ``filename`` if it stays inside ``base``, else None."""
    name = filename[len("file://"):] if filename.startswith("file://") else filename
    candidate = Path(name) if Path(name).is_absolute() else base / name
    try:
        resolved = candidate.resolve()
        root = base.resolve()
    except (OSError, RuntimeError):
        return None
    return resolved if resolved == root or root in resolved.parents else None


def resolve_mesh(urdf_path: str | Path, filename: str, package_dirs: dict[str, str | Path] | None = None) -> Path:
    """Where a ``<mesh filename>`` of ``urdf_path`` lives, confined to the URDF's directory or,
    for ``package://NAME/...``, to ``package_dirs[NAME]`` (default: the URDF's directory).

    Raises:
        ModelError: the name escapes its root (absolute path, ``..``, a symlink out of it).
    """
    urdf_path = Path(urdf_path)
    base = urdf_path.parent
    if filename.startswith("package://"):
        rest = PurePosixPath(filename[len("package://"):])
        if rest.is_absolute() or ".." in rest.parts or len(rest.parts) < 2:
            raise ModelError(f"{urdf_path}: <mesh filename={filename!r}>: a package:// URI must be "
                             "package://NAME/relative/path without '..'")
        pkg, sub = rest.parts[0], PurePosixPath(*rest.parts[1:])
        root = Path((package_dirs or {}).get(pkg, base))
        found = _mesh_inside(str(sub), root)
        if found is None:
            raise ModelError(f"{urdf_path}: <mesh filename={filename!r}> leaves the package root {root}")
        return found
    found = _mesh_inside(filename, base)
    if found is None:
        raise ModelError(f"{urdf_path}: <mesh filename={filename!r}> is outside the URDF's directory {base.resolve()}; "
                         "meshes must be relative paths inside it or package:// URIs")
    return found


def parse_closures(root: ET.Element, path: Path) -> list[tuple[str, str, str]]:
    """The ``<loop_joint>`` closures of a URDF as (name, frame1 link, frame2 link).

    Raises:
        ModelError: a closure that is not spherical or lacks a frame link, naming it.
    """
    closures = []
    for el in root.iter("loop_joint"):
        name = el.get("name", "?")
        f1, f2 = el.find("frame1"), el.find("frame2")
        if el.get("type") != "spherical":
            raise ModelError(f"{path}: closure {name!r} has type {el.get('type')!r}; only 'spherical' is supported")
        if f1 is None or f2 is None or not f1.get("link") or not f2.get("link"):
            raise ModelError(f"{path}: closure {name!r} needs <frame1 link=...> and <frame2 link=...>")
        closures.append((name, f1.get("link"), f2.get("link")))
    return closures


def _check_tree(root: ET.Element, path: Path) -> None:
    # URDF holds trees: a link with two parent joints is a closure written as a tree joint.
    parents: dict[str, str] = {}
    for j in root.iter("joint"):
        child, parent = j.find("child"), j.find("parent")
        if child is None or parent is None:
            raise ModelError(f"{path}: joint {j.get('name')!r} lacks a parent or child")
        c = child.get("link")
        if c in parents:
            raise ModelError(
                f"{path}: link {c!r} has two parents (joints {parents[c]!r} and {j.get('name')!r}); "
                "URDF holds trees only, write the second connection as a <loop_joint>"
            )
        parents[c] = j.get("name")


def check_urdf(root: ET.Element, path: Path) -> None:
    """Check the elements of a parsed URDF (see the module docstring).

    Raises:
        ModelError: the first bad element, named (link or joint, element, attribute, value).
    """
    links: dict[str, ET.Element] = {}
    for link in root.iter("link"):
        name = link.get("name")
        if not name:
            raise ModelError(f"{path}: a <link> has no name")
        if name in links:
            raise ModelError(f"{path}: link {name!r} is defined twice")
        links[name] = link
    for name, link in links.items():
        where = f"link {name!r}"
        _check_inertial(link, where, path)
        for kind in ("visual", "collision"):
            for el in link.iter(kind):
                _check_origin(el, f"{where} <{kind}>", path)
                for mesh in el.iter("mesh"):
                    fn = mesh.get("filename")
                    if not fn:
                        raise ModelError(f"{path}: {where} <{kind}> <mesh> has no filename")
                    if mesh.get("scale") is not None:
                        _floats(mesh.get("scale"), 3, f"{where} <mesh>", path, "scale")
                    try:
                        resolve_mesh(path, fn)
                    except ModelError as exc:
                        raise ModelError(f"{path}: {where} <{kind}>: {str(exc).split(': ', 1)[1]}") from None
    for j in root.iter("joint"):
        where = f"joint {j.get('name')!r}"
        for end in ("parent", "child"):
            el = j.find(end)
            link = None if el is None else el.get("link")
            if link is not None and link not in links:
                raise ModelError(f"{path}: {where}: {end} link {link!r} does not exist")
        _check_origin(j, where, path)
        axis = j.find("axis")
        if axis is not None:
            a = _floats(axis.get("xyz"), 3, f"{where} <axis>", path, "xyz", "1 0 0")
            if not np.any(a):
                raise ModelError(f"{path}: {where} <axis xyz={axis.get('xyz')!r}>: the axis is zero")
        limit = j.find("limit")
        if limit is not None:
            for attr in ("lower", "upper", "effort", "velocity"):
                if limit.get(attr) is not None:
                    v = _floats(limit.get(attr), 1, f"{where} <limit>", path, attr)[0]
                    if attr in ("effort", "velocity") and v < 0:
                        raise ModelError(f"{path}: {where} <limit {attr}={limit.get(attr)!r}>: must be >= 0")
    _check_tree(root, path)
