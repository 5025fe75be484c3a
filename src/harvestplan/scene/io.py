"""Read and write scenes: CSV (``x_m,y_m,z_m[,attempts]``) and JSON.

CSV is what a perception pipeline writes: one fruit a line, metres in the robot's base
frame, an optional fourth column with the attempts the fruit needs (simulation only). A
header line is optional (``x,y,z`` or ``x_m,y_m,z_m``).

JSON carries everything a :class:`Scene` holds::

    {"format": "harvestplan-scene/1", "name": "...",
     "positions_m": [[x, y, z], ...],
     "attempts_needed": [...], "drop_attempt": [...], "appear_time_s": [...],
     "observed_m": [[x, y, z], ...]}

Only ``positions_m`` is required.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.scene.scene import Scene
from harvestplan.util.files import atomic_write_text

SCENE_FORMAT = "harvestplan-scene/1"


def _parse_float(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SceneError(f"{where}: {text!r} is not a number; write coordinates in metres") from None
    if not math.isfinite(value):
        raise SceneError(f"{where}: coordinate is {text!r}; every coordinate must be finite")
    return value


def read_csv(path: str | Path) -> Scene:
    """Read a CSV scene file (see module docstring)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read scene file {p}: {exc}") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if rows and rows[0] and rows[0][0].strip().lower() in ("x", "x_m"):
        rows = rows[1:]
    pos, att = [], []
    for i, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if len(cells) not in (3, 4):
            raise SceneError(f"{p.name} row {i}: expected 3 or 4 columns (x_m, y_m, z_m[, attempts]), got {len(cells)}")
        pos.append([_parse_float(c, f"{p.name} row {i}") for c in cells[:3]])
        if len(cells) == 4:
            a = _parse_float(cells[3], f"{p.name} row {i}")
            if a < 1 or a != int(a):
                raise SceneError(f"{p.name} row {i}: attempts must be an integer >= 1, got {cells[3]!r}")
            att.append(int(a))
    if att and len(att) != len(pos):
        raise SceneError(f"{p.name}: give the attempts column on every row or on none")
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


def scene_from_dict(d: object, where: str = "scene") -> Scene:
    """Inverse of :func:`scene_to_dict`, with clear errors."""
    if not isinstance(d, dict) or "positions_m" not in d:
        raise SceneError(f"{where}: a JSON scene is an object with a 'positions_m' list of [x, y, z]")
    try:
        pos = np.array(d["positions_m"], dtype=float).reshape(-1, 3) if d["positions_m"] else np.zeros((0, 3))
        appear = d.get("appear_time_s")
        if appear is not None:
            appear = np.array([math.inf if t is None else t for t in appear], dtype=float)
        return Scene(
            pos,
            None if d.get("attempts_needed") is None else np.array(d["attempts_needed"]),
            None if d.get("drop_attempt") is None else np.array(d["drop_attempt"]),
            appear,
            None if d.get("observed_m") is None else np.array(d["observed_m"], dtype=float).reshape(-1, 3),
            name=str(d.get("name", "")),
        )
    except (TypeError, ValueError) as exc:
        if isinstance(exc, SceneError):
            raise
        raise SceneError(f"{where}: malformed scene ({exc}); positions_m must be a list of [x, y, z] numbers") from None


def read_json(path: str | Path) -> Scene:
    """Read a JSON scene file."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read scene file {p}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise SceneError(f"{p.name} is not valid JSON: {exc}") from None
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
        raise SceneError(f"scene file {p} not found")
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
