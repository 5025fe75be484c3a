"""The hostile corpus through the CLI entry function: one error line, exit 2, no traceback, no hang, nothing on disk changed."""

from __future__ import annotations

import contextlib
import io
import signal
from pathlib import Path

import numpy as np
import pytest
from hostile_cases import _Sparse, all_cli_cases

from harvestplan.cli.main import main
from harvestplan.export.plan_file import write_plan
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import load_robot, save_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.io import save_scene

HANG_LIMIT_S = 60  # a case still running after this is a hang (not a timing assertion: a watchdog)


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """Valid base files every case starts from: scene.csv (12 fruits), robot.toml (paper), plan.json (nearest)."""
    d = tmp_path_factory.mktemp("hostile_base")
    robot = load_robot("paper")
    scene = make_scene(robot, 12, np.random.default_rng(0), "uniform")
    save_robot(robot, d / "robot.toml")
    save_scene(scene, d / "scene.csv")
    res = get_planner("nearest").solve(robot, scene, seed=0)
    write_plan(d / "plan.json", res.plan, res.result, robot, scene, planner="nearest")
    return d


def _cases() -> list:
    import tomli_w

    from harvestplan.robot.io import robot_to_dict

    return all_cli_cases(tomli_w.dumps(robot_to_dict(load_robot("paper"))))


CASES = _cases()


def _write(folder: Path, name: str, content: object, base: Path) -> None:
    p = folder / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if callable(content):
        content = content(base)
    if isinstance(content, _Sparse):
        with p.open("wb") as fh:
            fh.truncate(content.size)
    elif isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(str(content), encoding="utf-8")


def _tree(folder: Path) -> dict[str, tuple[int, float, bytes]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime, p.read_bytes()[:4096] if p.stat().st_size < 1 << 20 else b"")
            for p in sorted(folder.rglob("*")) if p.is_file()}


@contextlib.contextmanager
def _watchdog(seconds: int):
    def boom(signum, frame):  # noqa: ANN001
        raise TimeoutError(f"hang: still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def test_corpus_is_large_enough():
    """The corpus holds at least 150 CLI cases with unique names."""
    names = [c[0] for c in CASES]
    assert len(names) == len(set(names)) and len(names) >= 150


@pytest.mark.parametrize(("name", "argv", "files"), CASES, ids=[c[0] for c in CASES])
def test_hostile_cli_case(name, argv, files, base, tmp_path):
    """A bad input exits 2 with one ``error:`` line (warnings aside), no traceback, and leaves the folder unchanged."""
    for f in ("scene.csv", "robot.toml", "plan.json"):
        (tmp_path / f).write_bytes((base / f).read_bytes())
    for fname, content in files.items():
        _write(tmp_path, fname, content, base)
    before = _tree(tmp_path)
    err = io.StringIO()
    with _watchdog(HANG_LIMIT_S), contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main([a.replace("{d}", str(tmp_path)) for a in argv])
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error: ")]
    others = [ln for ln in lines if not ln.startswith(("error: ", "warning: "))]
    assert rc == 2, (name, rc, lines)
    assert len(errors) == 1 and not others, (name, lines)
    assert "Traceback" not in err.getvalue()
    assert _tree(tmp_path) == before, name
