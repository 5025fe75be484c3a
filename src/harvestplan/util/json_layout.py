"""JSON text that stays small and still reads and diffs line by line.

``json.dumps(indent=1)`` puts every number of a long array on a line of its own (a 100-fruit
plan file was 0.92 MB, a third of it indentation and line breaks); ``json.dumps`` without an
indent is one line nobody can read or diff. :func:`dumps_layout` is in between:

* a value that fits on one line of ``width`` characters is written on one line (a queue
  entry, a pick's stage, a short list of coordinates), and so is a *record*, a dict of plain
  values, even when it is longer (an axis move: one line each, however long its numbers);
* a longer list of plain values (numbers, strings) is wrapped, as many values to a line as fit
  (joined by bare commas: these are columns of data, such as a plan's waypoints);
* any other container gets one member per line, indented by ``indent`` spaces.

The text is ordinary JSON (``json.loads`` reads it back to an equal value; numbers are
written exactly as ``json.dumps`` writes them), so readers and schemas need no change.
Hand-written because :mod:`json` has no option between "all on one line" and "every value
on a line".
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

SEPARATORS = (", ", ": ")


def dumps_layout(value: Any, *, width: int = 120, indent: int = 1) -> str:
    """``value`` as JSON text, one-line containers where they fit, long plain lists wrapped (ends with a newline)."""
    if width < 20 or indent < 0:
        raise ValueError("width must be >= 20 and indent >= 0")
    return "\n".join(_lines(value, "", "", width, " " * indent)) + "\n"


def _scalar(value: Any) -> bool:
    return not isinstance(value, (dict, list, tuple))


def _plain(value: Any) -> str:
    """A plain value as ``json.dumps`` writes it (floats and ints without going through the encoder)."""
    if type(value) is float and math.isfinite(value):
        return float.__repr__(value)
    if type(value) is int:
        return int.__repr__(value)
    return json.dumps(value)


def _key(key: Any) -> str:
    """A dict key as JSON writes it (``json.dumps`` turns int, float, bool and None keys into strings)."""
    return json.dumps(key) if isinstance(key, str) else json.dumps({key: None})[1:-len(": null}")]


def _one_line(value: Any, room: int) -> str | None:
    """``value`` on one line if that takes at most ``room`` characters or it is plain or a record, else None."""
    if _scalar(value):
        return _plain(value)
    if isinstance(value, dict) and all(_scalar(v) for v in value.values()):
        return json.dumps(value, separators=SEPARATORS)  # a record: one line, however long
    return _capped(value, room)


def _capped(value: Any, room: int) -> str | None:
    """``value`` on one line, or None as soon as the text would pass ``room`` characters."""
    if _scalar(value):
        text = _plain(value)
        return text if len(text) <= room else None
    if 3 * len(value) > room:  # each member takes at least a character and a ", ": it cannot fit
        return None
    is_dict = isinstance(value, dict)
    pairs = value.items() if is_dict else (("", v) for v in value)
    parts, used = [], 2
    for key, member in pairs:
        head = _key(key) + ": " if is_dict else ""
        text = _capped(member, room - used - len(head))
        if text is None:
            return None
        parts.append(head + text)
        used += len(head) + len(text) + 2
        if used > room + 2:  # the last member needs no ", "
            return None
    body = ", ".join(parts)
    return "{" + body + "}" if is_dict else "[" + body + "]"


def _lines(value: Any, prefix: str, pad: str, width: int, step: str) -> Iterator[str]:
    """The lines of ``value``; the first starts with ``pad + prefix`` (``prefix``: ``"key": `` or nothing)."""
    flat = _one_line(value, width - len(pad) - len(prefix) - 1)  # 1: room for a trailing comma
    if flat is not None:
        yield pad + prefix + flat
        return
    inner = pad + step
    if isinstance(value, dict):
        members = [(_key(k) + ": ", v) for k, v in value.items()]
        opening, closing = "{", "}"
    elif all(_scalar(v) for v in value):
        yield pad + prefix + "["
        yield from _wrapped([_plain(v) for v in value], inner, width)
        yield pad + "]"
        return
    else:
        members = [("", v) for v in value]
        opening, closing = "[", "]"
    yield pad + prefix + opening
    for i, (key, member) in enumerate(members):
        lines = list(_lines(member, key, inner, width, step))
        if i < len(members) - 1:
            lines[-1] += ","
        yield from lines
    yield pad + closing


def _wrapped(texts: list[str], pad: str, width: int) -> Iterator[str]:
    """Plain values ``texts`` (already JSON), as many to a line as fit in ``width``, joined by bare commas."""
    line = ""
    for i, text in enumerate(texts):
        item = text + ("," if i < len(texts) - 1 else "")
        if line and len(pad) + len(line) + len(item) > width:
            yield pad + line
            line = item
        else:
            line += item
    if line:
        yield pad + line
