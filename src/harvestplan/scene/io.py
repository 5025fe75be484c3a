"""Read and write scenes: CSV (``x_m,y_m,z_m[,attempts]``) and JSON.

CSV is what a perception pipeline writes: one fruit a line, comma-separated, ``.`` as the
decimal point, in the robot's base frame. Rules (each violation is a :class:`SceneError`
naming the row and the fix):

* A header line is optional. With a header, columns are found **by name**, in any order:
  ``x_m``, ``y_m``, ``z_m`` (also ``x``/``y``/``z``, ``x [m]``, ``x (m)``: metres), ``x_mm``
  or ``x_cm`` (also ``x [mm]``, ``x (cm)``: converted to metres), and an optional
  ``attempts`` column (attempts the fruit needs, simulation only). An unknown or repeated
  column name is refused. Without a header, columns are ``x, y, z[, attempts]`` in metres.
* A UTF-8 byte-order mark (Excel's "CSV UTF-8") is accepted. Lines starting with ``#`` and
  blank lines are skipped.
* Ambiguous numbers are refused, never guessed: ``;``-separated files and quoted cells with a
  comma decimal (``"0,5"``), and rows whose cell count differs from the header's or the first
  row's (what ``0,5`` becomes in a comma-separated file).
* At most :data:`harvestplan.util.validate.MAX_SCENE_FRUITS` fruits (larger scenes are refused,
  so every scene that loads is simulated to the end).

JSON carries everything a :class:`Scene` holds::

    {"format": "harvestplan-scene/1", "name": "...",
     "positions_m": [[x, y, z], ...],
     "attempts_needed": [...], "drop_attempt": [...], "appear_time_s": [...],
     "observed_m": [[x, y, z], ...]}

Only ``positions_m`` is required; every number must be a JSON number (no strings, booleans,
NaN or Infinity). Empty scenes load (the CLI refuses them, see
:func:`harvestplan.cli.common.check_scene_reach`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.scene.scene import Scene
from harvestplan.util.files import atomic_write_text
from harvestplan.util.validate import MAX_SCENE_FRUITS, loads_json_bounded, read_text_bounded

SCENE_FORMAT = "harvestplan-scene/1"
_UNITS = {"": 1.0, "m": 1.0, "cm": 0.01, "mm": 0.001}
_NAME = re.compile(r"^(x|y|z)(?:_(m|cm|mm)|\s*[\[(]\s*(m|cm|mm)\s*[\])])?$")
_ATTEMPTS = ("attempts", "attempts_needed")
_COMMA_DECIMAL = re.compile(r"^\s*[-+]?\d*,\d+\s*$")


def _parse_float(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        hint = "; use '.' as the decimal point" if "," in text else "; write coordinates as numbers"
        raise SceneError(f"{where}: {text!r} is not a number{hint}") from None
    if not math.isfinite(value):
        raise SceneError(f"{where}: coordinate is {text!r}; every coordinate must be finite")
    return value


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _header_columns(cells: list[str], where: str) -> tuple[list[int], list[float], int | None]:
    """Column index and unit scale of x, y, z, and the attempts column (or None), from a header row."""
    found: dict[str, tuple[int, float]] = {}
    attempts = None
    for i, raw in enumerate(cells):
        name = raw.strip().lower()
        m = _NAME.match(name)
        if name in _ATTEMPTS:
            if attempts is not None:
                raise SceneError(f"{where}: column 'attempts' appears twice")
            attempts = i
        elif m:
            axis, unit = m.group(1), m.group(2) or m.group(3) or ""
            if axis in found:
                raise SceneError(f"{where}: column {axis!r} appears twice ({cells[found[axis][0]]!r} and {raw!r})")
            found[axis] = (i, _UNITS[unit])
        else:
            raise SceneError(f"{where}: unknown column {raw!r}; use x_m, y_m, z_m (or _mm, _cm) and optionally attempts")
    missing = [a for a in "xyz" if a not in found]
    if missing:
        raise SceneError(f"{where}: header has no column for {', '.join(missing)}; name the columns x_m, y_m, z_m")
    return [found[a][0] for a in "xyz"], [found[a][1] for a in "xyz"], attempts


def _csv_rows(text: str, name: str) -> list[tuple[int, list[str]]]:
    rows = []
    reader = csv.reader(io.StringIO(text))
    try:
        numbered = list(enumerate(reader, start=1))
    except csv.Error as exc:  # a NUL byte or a broken quote: not a text CSV file
        raise SceneError(f"{name} line {reader.line_num}: not a readable CSV scene ({exc}); "
                         "write plain comma-separated text (x_m,y_m,z_m per line)") from None
    for lineno, row in numbered:
        if not row or not any(c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if any(";" in c for c in row):
            raise SceneError(f"{name} line {lineno}: cells are separated by ';'; write a comma-separated file "
                             "with '.' as the decimal point")
        if any(_COMMA_DECIMAL.match(c) for c in row):
            raise SceneError(f"{name} line {lineno}: a number with a comma decimal ({row!r}); use '.' as the decimal point")
        rows.append((lineno, [c.strip() for c in row]))
        if len(rows) > MAX_SCENE_FRUITS + 1:
            raise SceneError(f"{name} has more than {MAX_SCENE_FRUITS} fruits, the limit; split the scene")
    return rows


def read_csv(path: str | Path) -> Scene:
    """Read a CSV scene file (see module docstring)."""
    p = Path(path)
    try:
        text = read_text_bounded(p, "scene file", SceneError)
    except SceneError as exc:
        raise SceneError(f"cannot read scene file: {exc}") from None
    rows = _csv_rows(text, p.name)
    cols, scale, att_col, width = [0, 1, 2], [1.0, 1.0, 1.0], None, None
    if rows and not any(_is_number(c) for c in rows[0][1]):
        lineno, header = rows.pop(0)
        cols, scale, att_col = _header_columns(header, f"{p.name} line {lineno}")
        width = len(header)
    if width is None and rows:
        width = len(rows[0][1])
        if width not in (3, 4):
            raise SceneError(f"{p.name} line {rows[0][0]}: expected 3 or 4 columns (x_m, y_m, z_m[, attempts]), got {width}; "
                             "a comma decimal ('0,5') splits a number in two, use '.'")
        att_col = 3 if width == 4 else None
    pos, att = [], []
    for lineno, cells in rows:
        where = f"{p.name} line {lineno}"
        if len(cells) != width:
            raise SceneError(f"{where}: expected {width} columns like the first line, got {len(cells)}; "
                             "a comma decimal ('0,5') splits a number in two, use '.'")
        pos.append([_parse_float(cells[c], where) * k for c, k in zip(cols, scale)])
        if att_col is not None:
            a = _parse_float(cells[att_col], where)
            if a < 1 or a != int(a) or a > 1000:
                raise SceneError(f"{where}: attempts must be an integer in [1, 1000], got {cells[att_col]!r}")
            att.append(int(a))
    return Scene(np.array(pos, dtype=float).reshape(-1, 3), np.array(att) if att else None, name=p.stem)


def write_csv(scene: Scene, path: str | Path) -> None:
    """Write positions (and attempts when a fruit needs more than one) as CSV, atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    dyn = bool(np.any(scene.attempts_needed > 1))
    w.writerow(["x_m", "y_m", "z_m"] + (["attempts"] if dyn else []))
    for i, (x, y, z) in enumerate(scene.positions_m):
        w.writerow([repr(float(x)), repr(float(y)), repr(float(z))] + ([int(scene.attempts_needed[i])] if dyn else []))
    atomic_write_text(Path(path), buf.getvalue())


def scene_to_dict(scene: Scene) -> dict:
    """JSON-ready dictionary of ``scene``."""
    d: dict = {"format": SCENE_FORMAT, "name": scene.name, "positions_m": scene.positions_m.tolist()}
    if np.any(scene.attempts_needed != 1):
        d["attempts_needed"] = scene.attempts_needed.tolist()
    if np.any(scene.drop_attempt != 0):
        d["drop_attempt"] = scene.drop_attempt.tolist()
    if np.any(scene.appear_time_s != 0):
        d["appear_time_s"] = [t if math.isfinite(t) else None for t in scene.appear_time_s.tolist()]
    if not np.array_equal(scene.observed_m, scene.positions_m):
        d["observed_m"] = scene.observed_m.tolist()
    return d


def _numbers(value: object, where: str, field: str, *, rows: int | None = None, width: int | None = None,
             allow_none: bool = False) -> np.ndarray:
    """A JSON list of numbers (or of ``width``-long lists of numbers) as a float array, strictly typed."""
    if not isinstance(value, list):
        raise SceneError(f"{where}: {field} must be a list, got {type(value).__name__}")
    if len(value) > MAX_SCENE_FRUITS:
        raise SceneError(f"{where}: {field} has {len(value)} entries, more than the limit of {MAX_SCENE_FRUITS} fruits")
    if rows is not None and len(value) != rows:
        raise SceneError(f"{where}: {field} has {len(value)} entries but there are {rows} fruits; give one per fruit")
    flat = value
    if width is not None:
        if not all(isinstance(r, list) and len(r) == width for r in value):
            raise SceneError(f"{where}: malformed scene: every entry of {field} must be a list of {width} numbers [x, y, z]")
        flat = [v for r in value for v in r]
    for v in flat:
        ok = (isinstance(v, (int, float)) and not isinstance(v, bool)) or (allow_none and v is None)
        if not ok:
            raise SceneError(f"{where}: malformed scene: {field} holds {v!r}; every value must be a JSON number")
    arr = np.array([math.inf if v is None else v for v in flat], dtype=float)
    return arr.reshape(-1, width) if width is not None else arr


_SCENE_KEYS = {"format", "name", "positions_m", "attempts_needed", "drop_attempt", "appear_time_s", "observed_m"}


def scene_from_dict(d: object, where: str = "scene") -> Scene:
    """Inverse of :func:`scene_to_dict`, with clear errors (unknown keys and loose types refused)."""
    if not isinstance(d, dict) or "positions_m" not in d:
        raise SceneError(f"{where}: a JSON scene is an object with a 'positions_m' list of [x, y, z]")
    unknown = set(d) - _SCENE_KEYS
    if unknown:
        raise SceneError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(_SCENE_KEYS)}")
    if d.get("format", SCENE_FORMAT) != SCENE_FORMAT:
        raise SceneError(f"{where}: format {d.get('format')!r} is not {SCENE_FORMAT!r}")
    if not isinstance(d.get("name", ""), str):
        raise SceneError(f"{where}: name must be a string")
    pos = _numbers(d["positions_m"], where, "positions_m", width=3)
    n = len(pos)
    opt = {k: None if d.get(k) is None else _numbers(d[k], where, k, rows=n, allow_none=k == "appear_time_s")
           for k in ("attempts_needed", "drop_attempt", "appear_time_s")}
    obs = None if d.get("observed_m") is None else _numbers(d["observed_m"], where, "observed_m", width=3)
    for k in ("attempts_needed", "drop_attempt"):
        a = opt[k]
        if a is not None and (np.any(a != np.round(a)) or np.any(a > 1000)):
            raise SceneError(f"{where}: {k} must be one integer (at most 1000) per fruit")
    try:
        return Scene(pos, opt["attempts_needed"], opt["drop_attempt"], opt["appear_time_s"], obs, name=d.get("name", ""))
    except SceneError as exc:  # the constructor's checks (negative times, drop counts, shapes) name no file
        raise SceneError(f"{where}: {exc}; fix the file") from None


def read_json(path: str | Path) -> Scene:
    """Read a JSON scene file."""
    p = Path(path)
    try:
        text = read_text_bounded(p, "scene file", SceneError)
    except SceneError as exc:
        raise SceneError(f"cannot read scene file: {exc}") from None
    d = loads_json_bounded(text, p.name, SceneError)
    from harvestplan.schemas import check_format, validate

    check_format(d, SCENE_FORMAT, f"scene file {p.name}", SceneError)
    scene = scene_from_dict(d, p.name)  # the specific messages first, then the whole file against its schema
    validate(d, "scene", f"scene file {p.name}", SceneError)
    return scene if scene.name else scene.with_(name=p.stem)


def write_json(scene: Scene, path: str | Path) -> None:
    """Write ``scene`` as JSON, atomically."""
    atomic_write_text(Path(path), json.dumps(scene_to_dict(scene), indent=1))


def load_scene(path: str | Path) -> Scene:
    """Read a scene by its extension (``.csv`` or ``.json``)."""
    p = Path(path)
    if not p.is_file():
        raise SceneError(f"scene file {p} " + ("is not a regular file" if p.exists() else "not found"))
    if p.suffix.lower() == ".csv":
        return read_csv(p)
    if p.suffix.lower() == ".json":
        return read_json(p)
    raise SceneError(f"scene file {p} has extension {p.suffix!r}; use .csv or .json")


def save_scene(scene: Scene, path: str | Path) -> None:
    """Write a scene by its extension (``.csv`` or ``.json``)."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        write_csv(scene, p)
    elif p.suffix.lower() == ".json":
        write_json(scene, p)
    else:
        raise SceneError(f"scene file {p} has extension {p.suffix!r}; use .csv or .json")
