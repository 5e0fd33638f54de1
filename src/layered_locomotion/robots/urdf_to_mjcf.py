"""Building a floating-base MuJoCo model (an :class:`mujoco.MjSpec`) from a URDF.

MuJoCo's URDF importer needs three corrections before its model can be compared
with Pinocchio's:

* ``package://`` mesh URIs are not understood, so they are rewritten to absolute
  paths (in an in-memory copy of the URDF; the file itself is never modified);
* it fuses fixed-joint links into their parent by default (``fusestatic``), which
  would drop frames such as Talos' ``left_sole_link``; fusing is disabled so every
  URDF link survives as a MuJoCo body, exactly like Pinocchio's body frames;
* it orders the tree by the URDF's document order, while Pinocchio orders it by
  its own traversal (sibling branches sorted by name), so the ``<joint>``
  elements are re-ordered to Pinocchio's order before MuJoCo reads them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco

from layered_locomotion.exceptions import ModelError

FREE_JOINT_NAME = "root_joint"
"""Name given to the added MuJoCo free joint (the one Pinocchio gives its free-flyer)."""


class UrdfSpec(NamedTuple):
    spec: mujoco.MjSpec
    root_body: str
    """Name of the URDF root link, which carries the free joint."""


def parse_urdf(path: Path) -> ET.Element:
    """Parse a URDF file into its ``<robot>`` element.

    Raises:
        ModelError: the file is missing, is not XML, or is not a URDF.
    """
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError as exc:
        raise ModelError(f"URDF file not found: {path}") from exc
    except ET.ParseError as exc:
        raise ModelError(f"malformed URDF (XML) file {path}: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"{path} is not a URDF: root element is <{root.tag}>, expected <robot>")
    return root


def resolve_mesh_uri(uri: str, *, urdf_dir: Path, package_dirs: Sequence[Path]) -> Path:
    """Absolute path of a URDF mesh ``filename`` (``package://``, ``file://`` or relative).

    ``package://name/rest`` is looked up as ``<dir>/name/rest`` or, for a ``<dir>``
    that is itself named ``name``, as ``<dir>/rest``, in ``package_dirs`` and then in
    the URDF's folder and its parents.

    Raises:
        ModelError: the mesh file does not exist.
    """
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        searched = [*package_dirs, urdf_dir, *urdf_dir.parents]
        for base in searched:
            for candidate in (base / package / rest, base / rest if base.name == package else None):
                if candidate is not None and candidate.is_file():
                    return candidate.resolve()
        raise ModelError(
            f"cannot resolve mesh {uri!r}: package {package!r} not found in "
            f"{[str(d) for d in searched]}"
        )
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    if not path.is_absolute():
        path = urdf_dir / path
    if not path.is_file():
        raise ModelError(f"mesh file {uri!r} referenced by the URDF in {urdf_dir} not found ({path})")
    return path.resolve()


def _root_link(robot: ET.Element, path: Path) -> str:
    links = [link.get("name") for link in robot.findall("link")]
    children = {child.get("link") for joint in robot.findall("joint") for child in joint.findall("child")}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ModelError(f"URDF {path} must have exactly one root link, found {roots}")
    return str(roots[0])


def mjspec_from_urdf(
    path: Path,
    *,
    joint_order: Sequence[str],
    package_dirs: Sequence[Path] = (),
    root_body: str | None = None,
) -> UrdfSpec:
    """A MuJoCo spec of the URDF at ``path`` with a free joint on the root link.

    Args:
        path: URDF file.
        joint_order: URDF joint names (movable and fixed) in the order the tree must
            be built, i.e. Pinocchio's; joints not listed keep their relative order
            after the listed ones.
        package_dirs: where ``package://`` URIs are resolved (see :func:`resolve_mesh_uri`).
        root_body: expected root link; checked if given.

    Raises:
        ModelError: unreadable URDF, unresolvable mesh, wrong root link, or a MuJoCo
            import error (wrapped).
    """
    robot = parse_urdf(path)
    root = _root_link(robot, path)
    if root_body is not None and root_body != root:
        links = sorted(str(link.get("name")) for link in robot.findall("link"))
        raise ModelError(
            f"root_body {root_body!r} is not the root link of {path} (the root is {root!r}); "
            f"links: {links}"
        )

    for mesh in robot.iter("mesh"):
        uri = mesh.get("filename")
        if uri:
            mesh.set(
                "filename",
                str(resolve_mesh_uri(uri, urdf_dir=path.parent, package_dirs=package_dirs)),
            )

    rank = {name: i for i, name in enumerate(joint_order)}
    joints = robot.findall("joint")  # direct children only: <transmission> also nests <joint>
    for joint in joints:
        robot.remove(joint)
    joints.sort(key=lambda j: rank.get(str(j.get("name")), len(rank)))  # stable sort
    robot.extend(joints)

    # discardvisual is applied while parsing, so it must be in the document; keep the
    # visual meshes for viewers (MuJoCo imports them non-colliding, group 1).
    extension = robot.find("mujoco")
    if extension is None:
        extension = ET.SubElement(robot, "mujoco")
    compiler = extension.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(extension, "compiler")
    compiler.set("discardvisual", "false")
    compiler.set("fusestatic", "false")
    compiler.set("strippath", "false")

    try:
        spec = mujoco.MjSpec.from_string(ET.tostring(robot, encoding="unicode"))
    except Exception as exc:  # MuJoCo raises ValueError with its parser message
        raise ModelError(f"MuJoCo cannot import URDF {path}: {exc}") from exc
    # Pinocchio gives links without <inertial> zero mass; MuJoCo would otherwise
    # derive their inertia from the collision geoms.
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.modelfiledir = str(path.parent)

    body = spec.worldbody.first_body()
    if body is None or body.name != root:
        raise ModelError(f"MuJoCo's import of {path} has root body {getattr(body, 'name', None)!r}, expected {root!r}")
    body.add_freejoint(name=FREE_JOINT_NAME)
    return UrdfSpec(spec, root)
