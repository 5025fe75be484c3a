"""Validation at the edge: numbers, budgets, seeds, output paths and bounded file reading.

Every check here raises a :class:`harvestplan.errors.HarvestPlanError` subclass whose message
names the bad value and the fix, so the CLI turns it into one ``error:`` line and exit code 2
and the library's entry points refuse bad arguments the same way. Keep new edge checks here
(one place), so commands and entry points share them.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import tomllib
from collections.abc import Iterable
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError

MAX_BUDGET_S = 86_400.0  # one day: a search budget beyond this is a typo (inf, 1e9), not a plan
MAX_SEED = 2**63 - 1  # numpy seeds are non-negative; int64 keeps them in one machine word
MAX_SCENE_FRUITS = 20_000  # scenes larger than this are refused (simulation is fully run below it)
MAX_INPUT_BYTES = 32 * 1024 * 1024  # scene and plan files (a 20,000-fruit plan is about 25 MB)
MAX_CONFIG_BYTES = 1024 * 1024  # robot descriptions and training configs people edit
MAX_TOML_KEY_PARTS = 8  # dotted keys deeper than this cost tomllib quadratic time; no schema needs them
MAX_NESTING = 64  # JSON and TOML nesting depth accepted (the schemas nest at most 5 levels)


class BadOptionError(HarvestPlanError, ValueError):
    """A numeric option or argument is out of range (NaN, infinite, negative, too large)."""


class OutputPathError(HarvestPlanError, OSError):
    """An output path cannot be written (folder missing and not creatable, not writable, a folder)."""


def check_int(value: object, name: str, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int in ``[lo, hi]``; bools, floats such as 1.7 and strings are refused."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise BadOptionError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise BadOptionError(f"{name} is {v}; it must be in [{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
    return v


def check_float(value: object, name: str, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); NaN and inf refused."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise BadOptionError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v):
        raise BadOptionError(f"{name} is {v}; it must be a finite number")
    if lo is not None and (v < lo or (lo_open and v <= lo)):
        raise BadOptionError(f"{name} is {v}; it must be {'>' if lo_open else '>='} {lo}")
    if hi is not None and v > hi:
        raise BadOptionError(f"{name} is {v}; it must be <= {hi}")
    return v


def check_budget(value: float | None, name: str = "time budget") -> float | None:
    """A planner's time budget in seconds: ``None`` (the planner's default) or in ``(0, MAX_BUDGET_S]``."""
    if value is None:
        return None
    return check_float(value, f"{name} (s)", 0.0, MAX_BUDGET_S, lo_open=True)


def check_seed(value: object, name: str = "seed") -> int:
    """A seed: an integer in ``[0, 2**63 - 1]``."""
    return check_int(value, name, 0, MAX_SEED)


def check_num_fruits(value: object, name: str = "number of fruits") -> int:
    """A scene size: an integer in ``[1, MAX_SCENE_FRUITS]``."""
    return check_int(value, name, 1, MAX_SCENE_FRUITS)


def check_outputs(paths: Iterable[Path | None], inputs: Iterable[Path | str | None] = ()) -> list[Path]:
    """Check output files before any work: distinct from each other and from the inputs, not
    folders, in a writable folder. Returns the paths (``None`` entries dropped); touches nothing.
    """
    out = [Path(p) for p in paths if p is not None]
    ins = {Path(os.path.realpath(p)) for p in inputs if p is not None and Path(p).exists()}
    seen: dict[Path, Path] = {}
    for p in out:
        key = Path(os.path.realpath(p))
        if key in seen:
            raise OutputPathError(f"two outputs would be written to {p}; give each output its own path")
        if key in ins:
            raise OutputPathError(f"output {p} is also an input of this command; write to another path")
        seen[key] = p
        if p.is_dir():
            raise OutputPathError(f"output {p} is a folder; give a file path")
        if p.exists() and not p.is_file():
            raise OutputPathError(f"output {p} exists and is not a regular file; choose another path")
        _check_parent_writable(p)
    return out


def _check_parent_writable(p: Path) -> None:
    probe = _existing_ancestor(p, f"cannot write {p}")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(f"cannot write {p}: the file is read-only; choose another path")
    _probe_write(probe, f"cannot write {p}")


def _existing_ancestor(p: Path, what: str) -> Path:
    probe = Path(os.path.abspath(p)).parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputPathError(f"{what}: {probe} is a file, not a folder")
    return probe


def _probe_write(folder: Path, what: str) -> None:
    """Create and remove a hidden temporary file in ``folder`` (permissions alone miss read-only mounts)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".harvestplan-probe-", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputPathError(f"{what}: folder {folder} is not writable ({exc.strerror or exc}); choose another path") from None


def check_output_dir(path: Path) -> Path:
    """Check that a folder for outputs exists or can be created, and is writable (nothing is left behind)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputPathError(f"output folder {p} is a file; give a folder path")
    folder = p if p.is_dir() else _existing_ancestor(p / "x", f"cannot create folder {p}")
    _probe_write(folder, f"cannot write into {p}")
    return p


def read_text_bounded(path: Path, what: str, error: type[HarvestPlanError], max_bytes: int = MAX_INPUT_BYTES) -> str:
    """Read a UTF-8 text file (a BOM is accepted and dropped), refusing files above ``max_bytes``."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} {p} not found" + ("" if not p.exists() else " (it is not a regular file)"))
    try:
        size = p.stat().st_size
        if size > max_bytes:
            raise error(f"{what} {p} is {size} bytes; the limit is {max_bytes} bytes")
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {p} is larger than the limit of {max_bytes} bytes")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {p} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None


def _bracket_depth(text: str) -> int:
    """Maximum ``[``/``{`` nesting depth of ``text`` (brackets in strings count too: an over-estimate)."""
    raw = np.frombuffer(text.encode("utf-8", "replace"), dtype=np.uint8)
    step = np.isin(raw, _OPEN).astype(np.int64) - np.isin(raw, _CLOSE).astype(np.int64)
    return int(np.cumsum(step).max()) if len(step) else 0


_OPEN = np.frombuffer(b"[{", dtype=np.uint8)
_CLOSE = np.frombuffer(b"]}", dtype=np.uint8)


def loads_json_bounded(text: str, where: str, error: type[HarvestPlanError], *, allow_nonfinite: bool = False) -> Any:
    """``json.loads`` with a nesting limit; non-finite numbers (NaN, Infinity) refused unless ``allow_nonfinite``."""
    if _bracket_depth(text) > MAX_NESTING:
        raise error(f"{where} nests deeper than {MAX_NESTING} levels; it is not a harvestplan file")

    def bad_constant(name: str) -> float:
        raise error(f"{where} holds {name}; every number must be finite")

    try:
        return json.loads(text) if allow_nonfinite else json.loads(text, parse_constant=bad_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{where} is not valid JSON: {exc}") from None
    except RecursionError:
        raise error(f"{where} nests too deeply; it is not a harvestplan file") from None


_KEY_PART = re.compile(r"^\s*\[*([^=\]#]*)")


def loads_toml_bounded(text: str, where: str, error: type[HarvestPlanError]) -> dict[str, Any]:
    """``tomllib.loads`` with bounded cost: long dotted keys and deep nesting refused before parsing."""
    for lineno, line in enumerate(text.splitlines(), start=1):
        m = _KEY_PART.match(line)
        if m and m.group(1).count(".") >= MAX_TOML_KEY_PARTS:
            raise error(f"{where} line {lineno}: a key with more than {MAX_TOML_KEY_PARTS} dotted parts; "
                        "harvestplan files nest at most a few levels")
    if _bracket_depth(text) > MAX_NESTING:
        raise error(f"{where} nests deeper than {MAX_NESTING} levels; it is not a harvestplan file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where} is not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{where} nests too deeply; it is not a harvestplan file") from None


def is_exact_int(value: object) -> bool:
    """True for Python and numpy integers, False for bools, floats (even 1.0) and strings."""
    return isinstance(value, (Integral, np.integer)) and not isinstance(value, (bool, np.bool_))


def check_suffix(path: Path | None, suffixes: tuple[str, ...], option: str) -> None:
    """Refuse an output whose extension does not match what is written there (a PNG named .csv)."""
    if path is not None and Path(path).suffix.lower() not in suffixes:
        raise BadOptionError(f"{option} {path} has extension {Path(path).suffix!r}; this file is {' or '.join(suffixes)}")
