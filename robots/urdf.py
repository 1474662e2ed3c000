"""Build Pinocchio models from URDF, with errors that give the file and line.

Pinocchio's URDF parser reports only "does not contain a valid URDF model",
and urdfdom silently drops an element it cannot read (a ``<mass value="nan">``
leaves the link massless). :func:`build_model` therefore checks the structure,
the names and every inertial itself, so that a malformed file is reported with
the element, the line and what would be valid before Pinocchio sees it.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from cablekit.errors import CablekitWarning, URDFError
from cablekit.robots.reading import read_text

__all__ = ["FREE_FLYER", "build_model", "is_urdf_text"]

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_AXIS_TYPES = ("revolute", "continuous", "prismatic", "planar")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: A decimal number as urdfdom reads it (Python's float() also takes "1_0", "nan", "inf").
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
#: Names Pinocchio gives its own world joint and frame.
_RESERVED = ("universe",)
#: Name of the free-flyer joint :func:`build_model` puts at the root of a floating base.
FREE_FLYER = "root_joint"
#: Relative tolerance of the inertia checks (eigenvalues >= 0, triangle inequality).
_INERTIA_RTOL = 1e-9
#: Largest accepted |coordinate| of an origin [m] and inertial value [kg, kg m^2]: beyond
#: them cable lengths and the mass matrix overflow.
_MAX_XYZ = 1e9
_MAX_INERTIAL = 1e15


@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    line: int
    parent: _Element | None
    children: list[_Element] = field(default_factory=list)

    def child(self, tag: str) -> _Element | None:
        """The first child element called ``tag``."""
        return next((c for c in self.children if c.tag == tag), None)


def is_urdf_text(source: str | Path) -> bool:
    """Whether ``source`` is URDF XML text rather than a file name."""
    return isinstance(source, str) and source.lstrip().startswith("<")


def _parse(text: str, path: Path | None) -> list[_Element]:
    elements: list[_Element] = []
    stack: list[_Element] = []
    parser = xml.parsers.expat.ParserCreate()

    def start(tag: str, attrs: dict[str, str]) -> None:
        parent = stack[-1] if stack else None
        element = _Element(tag, attrs, parser.CurrentLineNumber, parent)
        if parent is not None:
            parent.children.append(element)
        elements.append(element)
        stack.append(element)

    def end(tag: str) -> None:
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as exc:
        raise URDFError(f"not well-formed XML: {exc}", path, exc.lineno) from None
    except (RecursionError, MemoryError) as exc:
        raise URDFError(f"XML too large or deep to parse ({type(exc).__name__})", path) from None
    return elements


def _numbers(text: str) -> list[float] | None:
    """The finite numbers in ``text`` (urdfdom's syntax), or ``None`` if any is not one."""
    parts = text.split()
    if not all(_NUMBER.fullmatch(p) for p in parts):
        return None
    values = [float(p) for p in parts]
    return values if all(math.isfinite(v) for v in values) else None


def _floats(element: _Element, key: str, count: int, path: Path | None) -> list[float] | None:
    if key not in element.attrs:
        return None
    values = _numbers(element.attrs[key])
    if values is None or len(values) != count:
        raise URDFError(
            f"<{element.tag} {key}={element.attrs[key]!r}>: expected {count} finite numbers",
            path,
            element.line,
        )
    if key == "xyz" and element.tag == "origin" and max(map(abs, values)) > _MAX_XYZ:
        raise URDFError(
            f"<origin xyz={element.attrs[key]!r}>: out of range; valid: |x|, |y|, |z| <= "
            f"{_MAX_XYZ:g} m",
            path,
            element.line,
        )
    return values


def _number(element: _Element, key: str, link: str, path: Path | None) -> float:
    """The required finite number ``key`` of an inertial element."""
    if key not in element.attrs:
        raise URDFError(
            f"link {link!r}: <{element.tag}> has no {key}= attribute", path, element.line
        )
    values = _numbers(element.attrs[key])
    if values is None or len(values) != 1:
        raise URDFError(
            f"link {link!r}: <{element.tag} {key}={element.attrs[key]!r}>: "
            "expected a finite number",
            path,
            element.line,
        )
    if abs(values[0]) > _MAX_INERTIAL:
        raise URDFError(
            f"link {link!r}: <{element.tag} {key}={element.attrs[key]!r}>: out of range; "
            f"valid: |{key}| <= {_MAX_INERTIAL:g}",
            path,
            element.line,
        )
    return values[0]


def _link_inertia(link: _Element, name: str, path: Path | None) -> float:
    """Check a link's ``<inertial>``; return its mass [kg] (0 without one)."""
    inertial = link.child("inertial")
    if inertial is None:
        return 0.0
    mass_el = inertial.child("mass")
    if mass_el is None:
        raise URDFError(f"link {name!r}: <inertial> has no <mass>", path, inertial.line)
    inertia_el = inertial.child("inertia")
    if inertia_el is None:
        raise URDFError(f"link {name!r}: <inertial> has no <inertia>", path, inertial.line)
    mass = _number(mass_el, "value", name, path)
    if mass < 0:
        raise URDFError(
            f"link {name!r}: mass = {mass} kg is invalid; valid: >= 0", path, mass_el.line
        )
    ixx, ixy, ixz, iyy, iyz, izz = (_number(inertia_el, k, name, path) for k in _INERTIA_KEYS)
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(matrix)
    tol = _INERTIA_RTOL * max(float(np.abs(moments).max()), 1e-300)
    shown = f"(ixx={ixx:g}, iyy={iyy:g}, izz={izz:g}, ixy={ixy:g}, ixz={ixz:g}, iyz={iyz:g})"
    if moments[0] < -tol:
        raise URDFError(
            f"link {name!r}: inertia {shown} [kg m^2] is not positive semi-definite "
            f"(principal moments {', '.join(f'{m:g}' for m in moments)}); "
            "valid: principal moments >= 0",
            path,
            inertia_el.line,
        )
    if moments[0] + moments[1] < moments[2] - tol:
        # Not physical, but the mass matrix stays symmetric PSD, and CAD exports
        # (anymal, pr2, allegro in example-robot-data) do it: warn, do not refuse.
        where = f"{path}:{inertia_el.line}: " if path is not None else f"line {inertia_el.line}: "
        warnings.warn(
            f"{where}link {name!r}: inertia {shown} [kg m^2] violates the triangle inequality "
            f"(principal moments {', '.join(f'{m:g}' for m in moments)}); "
            "valid: each principal moment <= the sum of the other two",
            CablekitWarning,
            stacklevel=2,
        )
    return mass if mass > 0 or moments[2] > 0 else 0.0


def _quoted(names: list[str], limit: int = 10) -> str:
    more = f" and {len(names) - limit} more" if len(names) > limit else ""
    return ", ".join(repr(n) for n in names[:limit]) + more


def _unique_name(
    el: _Element, tag: str, reserved_for: str, seen: dict[str, _Element], path: Path | None
) -> str:
    """The ``name`` of a ``<link>``/``<joint>``: present, not reserved, not defined twice.

    Raises:
        URDFError: A missing, reserved (``universe``) or repeated name, with its line.
    """
    name = el.attrs.get("name", "")
    if not name:
        raise URDFError(f"<{tag}> without a name attribute", path, el.line)
    if name in _RESERVED:
        raise URDFError(
            f"{tag} name {name!r} is reserved ({reserved_for}); rename the {tag}", path, el.line
        )
    if name in seen:
        raise URDFError(
            f"{tag} {name!r} defined twice (first at line {seen[name].line})", path, el.line
        )
    return name


def _check_structure(elements: list[_Element], path: Path | None, floating_base: bool) -> None:
    if not elements or elements[0].tag != "robot":
        tag = elements[0].tag if elements else "nothing"
        raise URDFError(f"root element is <{tag}>, expected <robot>", path, 1)
    root = elements[0]
    for el in elements:
        if el.tag in ("origin", "axis"):
            _floats(el, "xyz", 3, path)
            _floats(el, "rpy", 3, path)
    links, masses = _check_links(root, path)
    joints, children, carried = _check_joints(root, links, path, floating_base)
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise URDFError(
            f"the links must form one tree; found {len(roots)} roots: {', '.join(roots[:10])}",
            path,
            root.line,
        )
    order = _tree_order(roots[0], carried)
    if len(order) != len(links):
        reached = set(order)
        lost = [name for name in links if name not in reached]
        cycle = sorted(children[name] for name in lost)
        raise URDFError(
            f"links {_quoted(lost)} are not connected to the root link {roots[0]!r} "
            f"(joints {_quoted(cycle)} form a cycle)",
            path,
            links[lost[0]].line,
        )
    if not floating_base and all(joints[j].attrs["type"] == "fixed" for j in joints):
        raise URDFError(
            "no moving joint: nq = 0; a cable robot needs at least one", path, root.line
        )
    _check_moved_mass(order, carried, masses, joints, path, floating_base)


def _check_links(root: _Element, path: Path | None) -> tuple[dict[str, _Element], dict[str, float]]:
    """Every ``<link>`` by name, and its mass [kg]; at least one."""
    links: dict[str, _Element] = {}
    masses: dict[str, float] = {}
    for el in root.children:
        if el.tag != "link":
            continue
        name = _unique_name(el, "link", "Pinocchio's world frame", links, path)
        links[name] = el
        masses[name] = _link_inertia(el, name, path)
    if not links:
        raise URDFError("the robot has no <link>", path, root.line)
    return links, masses


def _check_joints(
    root: _Element, links: dict[str, _Element], path: Path | None, floating_base: bool
) -> tuple[dict[str, _Element], dict[str, str], dict[str, list[tuple[str, str]]]]:
    """Every ``<joint>`` by name, the joint of each child link, the joints below each link."""
    children: dict[str, str] = {}
    joints: dict[str, _Element] = {}
    carried: dict[str, list[tuple[str, str]]] = {}  # parent link -> [(joint, child link)]
    for joint in (el for el in root.children if el.tag == "joint"):
        name = _unique_name(joint, "joint", "Pinocchio's world joint", joints, path)
        if name in links:
            raise URDFError(
                f"joint {name!r} has the name of link {name!r} (line {links[name].line}); "
                "Pinocchio needs every link and joint name to be unique",
                path,
                joint.line,
            )
        if floating_base and name == FREE_FLYER:
            raise URDFError(
                f"joint {name!r} has the name of the floating base's free-flyer joint; rename "
                "the joint, or load without floating_base",
                path,
                joint.line,
            )
        joints[name] = joint
        parent, child = _check_joint(joint, name, links, path)
        if child in children:
            raise URDFError(
                f"link {child!r} is the child of two joints ({children[child]!r}, {name!r})",
                path,
                joint.line,
            )
        children[child] = name
        carried.setdefault(parent, []).append((name, child))
        _check_joint_motion(joint, name, path)
    return joints, children, carried


def _check_joint(
    joint: _Element, name: str, links: dict[str, _Element], path: Path | None
) -> tuple[str, str]:
    """A joint's type and its parent and child links, which must exist; ``(parent, child)``."""
    kind = joint.attrs.get("type", "")
    if kind not in _JOINT_TYPES:
        raise URDFError(
            f"joint {name!r} has type {kind!r}; valid types: {', '.join(_JOINT_TYPES)}",
            path,
            joint.line,
        )
    sub = {el.tag: el for el in reversed(joint.children)}
    for role in ("parent", "child"):
        if role not in sub or not sub[role].attrs.get("link"):
            raise URDFError(f"joint {name!r} has no <{role} link=...>", path, joint.line)
        link = sub[role].attrs["link"]
        if link not in links:
            raise URDFError(
                f"joint {name!r}: {role} link {link!r} is not defined; "
                f"links: {', '.join(sorted(links)[:10])}",
                path,
                sub[role].line,
            )
    return sub["parent"].attrs["link"], sub["child"].attrs["link"]


def _check_joint_motion(joint: _Element, name: str, path: Path | None) -> None:
    """A joint's axis (non-zero) and, for a revolute or prismatic one, its limits."""
    kind = joint.attrs["type"]
    sub = {el.tag: el for el in reversed(joint.children)}
    axis = sub.get("axis")
    if kind in _AXIS_TYPES and axis is not None:
        xyz = _floats(axis, "xyz", 3, path)
        if xyz is not None and not any(xyz):
            raise URDFError(
                f"joint {name!r}: <axis xyz={axis.attrs['xyz']!r}> is zero; "
                "valid: a non-zero direction",
                path,
                axis.line,
            )
    if kind in ("revolute", "prismatic"):
        limit = sub.get("limit")
        if limit is None:
            raise URDFError(
                f"joint {name!r} is {kind} but has no <limit lower= upper= effort= velocity=>",
                path,
                joint.line,
            )
        for key in ("lower", "upper", "effort", "velocity"):
            if key in limit.attrs:
                _floats(limit, key, 1, path)
        lower = float(limit.attrs.get("lower", 0.0))
        upper = float(limit.attrs.get("upper", 0.0))
        if lower > upper:
            raise URDFError(
                f"joint {name!r}: limit lower = {lower} > upper = {upper}", path, limit.line
            )


def _tree_order(root: str, carried: dict[str, list[tuple[str, str]]]) -> list[str]:
    """Links reachable from ``root``, parents before children."""
    order = [root]
    for link in order:  # grows while iterating: a breadth-first walk
        order.extend(child for _, child in carried.get(link, ()))
    return order


def _check_moved_mass(
    order: list[str],
    carried: dict[str, list[tuple[str, str]]],
    masses: dict[str, float],
    joints: dict[str, _Element],
    path: Path | None,
    floating_base: bool,
) -> None:
    """Every moving joint must carry some mass, else the mass matrix is singular."""
    total = dict(masses)
    for link in reversed(order):
        total[link] += sum(total[child] for _, child in carried.get(link, ()))
    if floating_base and total[order[0]] <= 0:
        raise URDFError(
            f"the floating base moves no mass: every link is massless, so the mass matrix "
            f"would be singular; valid: an <inertial> with <mass value> > 0 on one link "
            f"(root link {order[0]!r})",
            path,
        )
    for link in order:
        for joint, child in carried.get(link, ()):
            element = joints[joint]
            if element.attrs["type"] != "fixed" and total[child] <= 0:
                raise URDFError(
                    f"joint {joint!r} moves no mass: link {child!r} and the links it carries "
                    "are massless, so the mass matrix would be singular; valid: an "
                    "<inertial> with <mass value> > 0 on one of them",
                    path,
                    element.line,
                )


def build_model(
    source: str | Path, *, floating_base: bool = False
) -> tuple[pin.Model, Path | None]:
    """Build a Pinocchio model from a URDF file path or URDF XML text.

    Args:
        source: Path of a ``.urdf`` file, or the XML text itself.
        floating_base: Attach the URDF's root link to the world by a
            free-flyer joint called :data:`FREE_FLYER` (``"root_joint"``):
            position [m] and unit quaternion (x, y, z, w) in q, so
            nq = nv + 1; velocities in the root body's frame.

    Returns:
        The model and the file path (``None`` for XML text).

    Raises:
        URDFError: The file is missing, not UTF-8, not well-formed, or not a
            valid URDF (bad names, a joint cycle, no moving joint, an inertial
            that is not finite, negative or not physical, a zero axis); the
            message gives the file, the line and what is expected.
    """
    path: Path | None
    if is_urdf_text(source):
        path, text = None, str(source)
        try:
            text.encode("utf-8")
        except UnicodeEncodeError as exc:
            line = text.count("\n", 0, exc.start) + 1
            raise URDFError(
                f"URDF text is not encodable as UTF-8 at character {exc.start} ({exc.reason})",
                None,
                line,
            ) from None
    else:
        path = Path(source)
        text = read_text(path, URDFError, "URDF file")
    _check_structure(_parse(text, path), path, floating_base)
    try:
        if floating_base:
            model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer(), FREE_FLYER)
        else:
            model = pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as exc:
        raise URDFError(f"Pinocchio rejected the URDF: {exc}", path) from None
    return model, path
