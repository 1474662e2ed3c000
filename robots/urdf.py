"""Build Pinocchio models from URDF, with errors that give the file and line.

Pinocchio's URDF parser reports only "does not contain a valid URDF model";
:func:`build_model` first checks the structure itself so that a malformed
file is reported with the element, the line and what would be valid.
"""

from __future__ import annotations

import math
import xml.parsers.expat
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from cablekit.errors import URDFError

__all__ = ["build_model", "is_urdf_text"]

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    line: int
    parent: _Element | None


def is_urdf_text(source: str | Path) -> bool:
    """Whether ``source`` is URDF XML text rather than a file name."""
    return isinstance(source, str) and source.lstrip().startswith("<")


def _parse(text: str, path: Path | None) -> list[_Element]:
    elements: list[_Element] = []
    stack: list[_Element] = []
    parser = xml.parsers.expat.ParserCreate()

    def start(tag: str, attrs: dict[str, str]) -> None:
        element = _Element(tag, attrs, parser.CurrentLineNumber, stack[-1] if stack else None)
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
    return elements


def _floats(element: _Element, key: str, count: int, path: Path | None) -> None:
    if key not in element.attrs:
        return
    parts = element.attrs[key].split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise URDFError(
            f"<{element.tag} {key}={element.attrs[key]!r}>: expected {count} finite numbers",
            path,
            element.line,
        )


def _check_structure(elements: list[_Element], path: Path | None) -> None:
    if not elements or elements[0].tag != "robot":
        tag = elements[0].tag if elements else "nothing"
        raise URDFError(f"root element is <{tag}>, expected <robot>", path, 1)
    root = elements[0]
    links: dict[str, _Element] = {}
    for el in elements:
        if el.tag == "link" and el.parent is root:
            name = el.attrs.get("name", "")
            if not name:
                raise URDFError("<link> without a name attribute", path, el.line)
            if name in links:
                raise URDFError(
                    f"link {name!r} defined twice (first at line {links[name].line})", path, el.line
                )
            links[name] = el
        if el.tag in ("origin", "axis"):
            _floats(el, "xyz", 3, path)
            _floats(el, "rpy", 3, path)
    if not links:
        raise URDFError("the robot has no <link>", path, root.line)
    children: dict[str, str] = {}
    for joint in (el for el in elements if el.tag == "joint" and el.parent is root):
        name = joint.attrs.get("name", "")
        kind = joint.attrs.get("type", "")
        if not name:
            raise URDFError("<joint> without a name attribute", path, joint.line)
        if kind not in _JOINT_TYPES:
            raise URDFError(
                f"joint {name!r} has type {kind!r}; valid types: {', '.join(_JOINT_TYPES)}",
                path,
                joint.line,
            )
        sub = {el.tag: el for el in elements if el.parent is joint}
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
        child = sub["child"].attrs["link"]
        if child in children:
            raise URDFError(
                f"link {child!r} is the child of two joints ({children[child]!r}, {name!r})",
                path,
                joint.line,
            )
        children[child] = name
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
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise URDFError(
            f"the links must form one tree; found {len(roots)} roots: {', '.join(roots[:10])}",
            path,
            root.line,
        )


def build_model(source: str | Path) -> tuple[pin.Model, Path | None]:
    """Build a Pinocchio model from a URDF file path or URDF XML text.

    Args:
        source: Path of a ``.urdf`` file, or the XML text itself.

    Returns:
        The model and the file path (``None`` for XML text).

    Raises:
        URDFError: The file is missing, not well-formed, or not a valid URDF;
            the message gives the file, the line and what is expected.
    """
    path: Path | None
    if is_urdf_text(source):
        path, text = None, str(source)
    else:
        path = Path(source)
        try:
            text = path.read_text()
        except OSError as exc:
            raise URDFError(f"cannot read URDF file: {exc.strerror}", path) from None
    _check_structure(_parse(text, path), path)
    try:
        model = pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as exc:
        raise URDFError(f"Pinocchio rejected the URDF: {exc}", path) from None
    return model, path
