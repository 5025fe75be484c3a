"""Scene families: named, seeded, every count from 10 to 200 inside the workspace, each with its shape."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.cli.main import main
from harvestplan.errors import SceneError
from harvestplan.robot.io import load_robot, paper_robot
from harvestplan.scene.families import FAMILY_NAMES, overlap_zones
from harvestplan.scene.generators import make_scene


@pytest.mark.parametrize("kind", FAMILY_NAMES)
@pytest.mark.parametrize("robot_name", ["paper", "apple12"])
def test_family_deterministic_counts_inside_workspace(kind: str, robot_name: str) -> None:
    """Same seed, same scene; another seed, another; 10 and 200 fruits, all inside the workspace box."""
    r = load_robot(robot_name)
    box = r.workspace_bounds()
    for n in (10, 200):
        a = make_scene(r, n, np.random.default_rng([4, n]), kind)
        b = make_scene(r, n, np.random.default_rng([4, n]), kind)
        c = make_scene(r, n, np.random.default_rng([5, n]), kind)
        assert a == b and not a == c and a.num_fruits == n
        assert np.all(a.positions_m >= box[:, 0] - 1e-12) and np.all(a.positions_m <= box[:, 1] + 1e-12)
    assert make_scene(r, 0, np.random.default_rng(0), kind).num_fruits == 0


def _share(kind: str, test) -> float:  # noqa: ANN001
    r = paper_robot()
    p = np.concatenate([make_scene(r, 200, np.random.default_rng(s), kind).positions_m for s in range(4)])
    return float(np.mean(test(p)))


def test_families_have_their_shape() -> None:
    """Top-heavy is high, bottom-heavy low, overlap in the zone two beams reach, dense in a small box."""
    assert _share("top-heavy", lambda p: p[:, 2] > 1.0) > 0.75
    assert _share("bottom-heavy", lambda p: p[:, 2] < 1.0) > 0.75
    (zl, zh), = overlap_zones(paper_robot())[0]
    assert (zl, zh) == (0.8, 1.2)
    assert _share("overlap", lambda p: (p[:, 2] >= zl) & (p[:, 2] <= zh)) > 0.7
    assert _share("uniform", lambda p: (p[:, 2] >= zl) & (p[:, 2] <= zh)) < 0.3
    r = paper_robot()
    for s in range(3):
        d = make_scene(r, 100, np.random.default_rng(s), "dense").positions_m
        assert np.ptp(d[:, 0]) <= 0.41 and np.ptp(d[:, 2]) <= 0.67


def test_sparse_spreads_more_than_uniform_and_one_side_is_lopsided() -> None:
    """Sparse fruits keep a larger nearest-neighbour distance than uniform ones; one-side is skewed in x."""
    r = paper_robot()

    def nn(p: np.ndarray) -> float:
        d = np.linalg.norm(p[:, None, [0, 2]] - p[None, :, [0, 2]], axis=2) + np.eye(len(p)) * 9
        return float(d.min(1).mean())

    sp = np.mean([nn(make_scene(r, 60, np.random.default_rng(s), "sparse").positions_m) for s in range(3)])
    un = np.mean([nn(make_scene(r, 60, np.random.default_rng(s), "uniform").positions_m) for s in range(3)])
    assert sp > 1.4 * un
    for s in range(4):
        x = make_scene(r, 200, np.random.default_rng(s), "one-side").positions_m[:, 0]
        assert abs(np.mean(x < 0.6) - 0.5) > 0.2


def test_unknown_family_is_an_error(capsys) -> None:  # noqa: ANN001
    """An unknown family name raises SceneError naming the families; the CLI exits 2 with one line."""
    with pytest.raises(SceneError, match="overlap"):
        make_scene(paper_robot(), 5, np.random.default_rng(0), "spiral")
    assert main(["scene", "--out", "never.csv", "--kind", "spiral"]) == 2
    assert capsys.readouterr().err.strip().startswith("error:")


def test_scene_command_makes_every_family(tmp_path, capsys) -> None:  # noqa: ANN001
    """`harvestplan scene --kind NAME` writes each family; `--help` lists them all."""
    for kind in FAMILY_NAMES:
        out = tmp_path / f"{kind}.csv"
        assert main(["scene", "--out", str(out), "--kind", kind, "--num-fruits", "30", "--seed", "3"]) == 0
        assert len(out.read_text().strip().splitlines()) == 31
    capsys.readouterr()
    assert main(["scene", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert all(k in text for k in FAMILY_NAMES)
