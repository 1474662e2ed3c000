"""The tables of a spec that describe cables: ``[[cables]]`` and ``[platform]``.

:func:`parse_cables` reads every ``[[cables]]`` table (with the spec's
``[cable_defaults]``) into :class:`~cablekit.robots.cable.Cable`;
:func:`parse_platform` reads a platform robot's ``[platform]`` table and
each cable's anchor and attachment into a
:class:`~cablekit.robots.platform.PlatformBody`. Errors give the file and line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cablekit.errors import SpecError
from cablekit.robots.cable import CABLE_KEYS, Cable
from cablekit.robots.platform import (
    Orientation,
    PlatformBody,
    check_inertia,
    check_vec3,
    default_translation_limit,
)
from cablekit.robots.platform import shown as short_repr
from cablekit.robots.spec_text import SpecLines, number

__all__ = ["parse_cables", "parse_platform"]

_PLATFORM_KEYS = ("orientation", "mass", "com", "inertia", "translation_limit")
_POINT_KEYS = ("anchor", "attachment")


def parse_cables(
    raw: Any, defaults: Mapping[str, Any], lines: SpecLines, path: Path | None, table: bool = False
) -> tuple[Cable, ...]:
    """The ``[[cables]]`` tables, each key given or from ``defaults`` (``[cable_defaults]``).

    ``table``: a ``[platform]`` spec, whose cables give anchor and attachment
    instead of a route (``anchor_i -> attach_i``).
    """
    if not isinstance(raw, list) or not raw:
        raise SpecError(
            "cables must be a non-empty array of tables ([[cables]])", path, lines.cable(0)
        )
    for key in defaults:
        if key not in CABLE_KEYS:
            raise SpecError(
                f"unknown cable_defaults key {key!r}; valid: {', '.join(CABLE_KEYS)}",
                path,
                lines.find(rf"^\s*{re.escape(key)}\s*="),
            )
    cables: list[Cable] = []
    seen: set[str] = set()
    for index, entry in enumerate(raw):
        line = lines.cable(index)
        if not isinstance(entry, Mapping):
            raise SpecError(f"cables[{index}] must be a table", path, line)
        if not entry:
            raise SpecError(
                f"cables[{index}] is empty: a [[cables]] header with no keys (is the file "
                "truncated?); valid: a table with at least route = [...]",
                path,
                line,
            )
        placement = _POINT_KEYS if table else ("route",)
        unknown = [k for k in entry if k not in ("name", *placement, *CABLE_KEYS)]
        if unknown:
            hint = " (a [platform] spec gives anchor and attachment, not route)" if table else ""
            raise SpecError(
                f"cables[{index}]: unknown key {unknown[0]!r}{hint}; valid: name, "
                + ", ".join((*placement, *CABLE_KEYS)),
                path,
                lines.find(rf"^\s*{re.escape(unknown[0])}\s*=", line or 1) or line,
            )
        name = entry.get("name", f"cable{index + 1}")
        if not isinstance(name, str):
            raise SpecError(
                f"cables[{index}]: name must be a string, got {short_repr(name)}", path, line
            )
        if name in seen:
            raise SpecError(f"duplicate cable name {name!r}", path, line)
        seen.add(name)
        route = [f"anchor_{index + 1}", f"attach_{index + 1}"] if table else entry.get("route")
        if not isinstance(route, list):
            raise SpecError(f"cable {name!r}: route must be a list of frame names", path, line)
        values: dict[str, float] = {}
        for key in CABLE_KEYS:
            if key in entry or key in defaults:
                value = entry.get(key, defaults.get(key))
                values[key] = number(value, f"cable {name!r}: {key}", path, line)
        try:
            cables.append(Cable(name=name, route=tuple(route), **values))
        except SpecError as exc:
            raise SpecError(exc.message, path, line) from None
    return tuple(cables)


def parse_platform(
    name: str, raw: Any, cables: list[Any], lines: SpecLines, path: Path | None
) -> PlatformBody:
    """The ``[platform]`` table and every cable's ``anchor`` and ``attachment``."""
    header = lines.find(r"^\s*\[\s*platform\s*\]")

    def key_line(key: str, start: int | None) -> int | None:
        return lines.find(rf"^\s*{re.escape(key)}\s*=", start or 1) or start

    if not isinstance(raw, Mapping):
        raise SpecError("platform must be a table ([platform])", path, header)
    unknown = [k for k in raw if k not in _PLATFORM_KEYS]
    if unknown:
        raise SpecError(
            f"platform: unknown key {unknown[0]!r}; valid: {', '.join(_PLATFORM_KEYS)}",
            path,
            key_line(unknown[0], header),
        )
    for key in ("mass", "inertia"):
        if key not in raw:
            raise SpecError(
                f"platform: missing required key {key!r}; valid keys: {', '.join(_PLATFORM_KEYS)}",
                path,
                header,
            )
    anchors: list[tuple[float, float, float]] = []
    attachments: list[tuple[float, float, float]] = []
    for index, entry in enumerate(cables):
        start = lines.cable(index)
        cable = entry.get("name", f"cable{index + 1}")
        for key, into, frame in (
            ("anchor", anchors, "world"),
            ("attachment", attachments, "platform"),
        ):
            if key not in entry:
                raise SpecError(
                    f"cable {cable!r}: missing {key} = [x, y, z] ({frame} frame) [m]; a "
                    "[platform] spec gives every cable an anchor and an attachment",
                    path,
                    start,
                )
            try:
                into.append(check_vec3(entry[key], f"cable {cable!r}: {key}"))
            except SpecError as exc:
                raise SpecError(exc.message, path, key_line(key, start)) from None
    values: dict[str, Any] = {}
    for key in _PLATFORM_KEYS:
        if key not in raw:
            continue
        try:
            if key == "com":
                values[key] = check_vec3(raw[key], "platform.com")
            elif key == "inertia":
                values[key] = check_inertia(raw[key])
            else:
                values[key] = raw[key]
        except SpecError as exc:
            raise SpecError(exc.message, path, key_line(key, header)) from None
    values.setdefault("com", (0.0, 0.0, 0.0))
    values.setdefault("translation_limit", default_translation_limit(anchors))
    values.setdefault("orientation", Orientation.ZYX.value)
    try:
        return PlatformBody(
            name=name, anchors=tuple(anchors), attachments=tuple(attachments), **values
        )
    except SpecError as exc:
        field_name = next((k for k in _PLATFORM_KEYS if f"platform.{k}" in exc.message), None)
        line = key_line(field_name, header) if field_name else header
        raise SpecError(exc.message, path, line) from None
