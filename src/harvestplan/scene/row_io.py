"""Read and write rows, like scenes: CSV (``x_m,y_m,z_m[,attempts]``) and JSON.

A row CSV is a scene CSV in the row's world frame (x in metres from the row's start); its
length is the largest x rounded up to the next metre, and it carries no trees. JSON carries
everything::

    {"format": "harvestplan-row/1", "name": "...", "length_m": 50.0,
     "tree_x_m": [0.5, 1.5, ...],
     "scene": {...a harvestplan-scene/1 object...}}

A plain scene JSON is read as a row too (length as for CSV).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.scene.io import read_csv, scene_from_dict, scene_to_dict, write_csv
from harvestplan.scene.row import Row
from harvestplan.scene.scene import Scene
from harvestplan.util.files import atomic_write_text

ROW_FORMAT = "harvestplan-row/1"


def _row_of(scene: Scene, name: str) -> Row:
    x = scene.positions_m[:, 0]
    length = max(1.0, math.ceil(float(x.max()))) if len(x) else 1.0
    if len(x) and x.min() < 0:
        raise SceneError(f"row {name}: fruit x must be >= 0 (metres from the row's start), found {x.min():.3f}")
    return Row(scene, float(length), np.zeros(0), name)


def row_to_dict(row: Row) -> dict:
    """JSON-ready dictionary of ``row``."""
    return {"format": ROW_FORMAT, "name": row.name, "length_m": row.length_m,
            "tree_x_m": row.tree_x_m.tolist(), "scene": scene_to_dict(row.scene)}


def row_from_dict(d: object, where: str = "row") -> Row:
    """Inverse of :func:`row_to_dict` (a scene object is accepted too)."""
    if isinstance(d, dict) and "positions_m" in d:
        scene = scene_from_dict(d, where)
        return _row_of(scene, scene.name or where)
    if not isinstance(d, dict) or "scene" not in d or "length_m" not in d:
        raise SceneError(f"{where}: a JSON row is an object with 'length_m' and a 'scene' (see harvestplan.scene.row_io)")
    try:
        length = float(d["length_m"])
        trees = np.array(d.get("tree_x_m") or [], dtype=float)
    except (TypeError, ValueError):
        raise SceneError(f"{where}: length_m must be a number and tree_x_m a list of numbers") from None
    scene = scene_from_dict(d["scene"], where)
    return Row(scene, length, trees, str(d.get("name", "")))


def load_row(path: str | Path) -> Row:
    """Read a row by its extension (``.csv`` or ``.json``)."""
    p = Path(path)
    if not p.is_file():
        raise SceneError(f"row file {p} not found")
    if p.suffix.lower() == ".csv":
        return _row_of(read_csv(p), p.stem)
    if p.suffix.lower() != ".json":
        raise SceneError(f"row file {p} has extension {p.suffix!r}; use .csv or .json")
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read row file {p}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise SceneError(f"{p.name} is not valid JSON: {exc}") from None
    row = row_from_dict(d, p.name)
    return row if row.name else Row(row.scene, row.length_m, row.tree_x_m, p.stem)


def save_row(row: Row, path: str | Path) -> None:
    """Write a row by its extension, atomically (CSV keeps positions and attempts only)."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        write_csv(row.scene, p)
    elif p.suffix.lower() == ".json":
        atomic_write_text(p, json.dumps(row_to_dict(row), indent=1))
    else:
        raise SceneError(f"row file {p} has extension {p.suffix!r}; use .csv or .json")
