"""Scene generators: reproducible, inside the workspace, uneven when clustered; dynamic options."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import SceneError
from harvestplan.robot.io import load_robot, paper_robot
from harvestplan.scene.generators import (
    clustered_scene,
    make_scene,
    uniform_scene,
    with_drops,
    with_new_detections,
    with_position_noise,
    with_retries,
    with_success_probability,
)


@pytest.mark.parametrize("kind", ["uniform", "clustered"])
@pytest.mark.parametrize("robot_name", ["paper", "apple12"])
def test_same_seed_same_scene_inside_workspace(kind: str, robot_name: str) -> None:
    """The same seed gives the same scene, every fruit inside the workspace box."""
    r = load_robot(robot_name)
    a = make_scene(r, 60, np.random.default_rng(5), kind)
    b = make_scene(r, 60, np.random.default_rng(5), kind)
    c = make_scene(r, 60, np.random.default_rng(6), kind)
    assert a == b and not a == c and a.num_fruits == 60
    box = r.workspace_bounds()
    assert np.all(a.positions_m >= box[:, 0]) and np.all(a.positions_m <= box[:, 1])


def test_clustered_is_uneven() -> None:
    """Clustered canopies are lumpier than uniform ones: fruits sit much closer to their neighbours."""
    r = paper_robot()

    def mean_nn(p: np.ndarray) -> float:
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        return float(d.min(axis=1).mean())

    u = [mean_nn(uniform_scene(r, 200, np.random.default_rng(s)).positions_m) for s in range(5)]
    c = [mean_nn(clustered_scene(r, 200, np.random.default_rng(s)).positions_m) for s in range(5)]
    assert np.mean(c) < 0.7 * np.mean(u)
    heights = np.concatenate([clustered_scene(r, 200, np.random.default_rng(s)).positions_m[:, 2] for s in range(5)])
    counts = np.histogram(heights, bins=4, range=(0.0, 2.0))[0]
    assert counts.max() > 1.5 * counts.min()  # more fruit at some heights than others


def test_retries_fraction() -> None:
    """with_retries: each fruit needs 2 attempts with probability p (0, 1, and about 0.2)."""
    s = uniform_scene(paper_robot(), 5000, np.random.default_rng(0))
    assert np.all(with_retries(s, np.random.default_rng(1), 0.0).attempts_needed == 1)
    assert np.all(with_retries(s, np.random.default_rng(1), 1.0).attempts_needed == 2)
    frac = float(np.mean(with_retries(s, np.random.default_rng(1)).attempts_needed == 2))
    assert 0.17 < frac < 0.23
    assert with_retries(s, np.random.default_rng(1)).is_dynamic and not s.is_dynamic


def test_dynamic_options_shapes_and_ranges() -> None:
    """Success probability, drops, detections and noise produce valid per-fruit arrays."""
    rng = np.random.default_rng(0)
    s = uniform_scene(paper_robot(), 500, rng)
    g = with_success_probability(s, rng, 0.5, max_attempts=3)
    assert set(np.unique(g.attempts_needed)) <= {1, 2, 3}
    d = with_drops(g, rng, 1.0)
    assert np.all((d.drop_attempt == 0) == (g.attempts_needed == 1)) and np.all(d.drop_attempt[d.drop_attempt > 0] == 1)
    n = with_new_detections(s, rng, 0.5, 30.0)
    assert np.all((n.appear_time_s >= 0) & (n.appear_time_s <= 30.0)) and np.any(n.appear_time_s > 0)
    o = with_position_noise(s, rng, 0.02)
    assert np.array_equal(o.positions_m, s.positions_m) and 0.01 < np.std(o.observed_m - s.positions_m) < 0.03


def test_bad_generator_arguments_raise() -> None:
    """Unknown generators, negative counts and probabilities out of range raise SceneError."""
    r, rng = paper_robot(), np.random.default_rng(0)
    s = uniform_scene(r, 5, rng)
    for call in (lambda: make_scene(r, 5, rng, "spiral"), lambda: uniform_scene(r, -1, rng),
                 lambda: with_retries(s, rng, 1.5), lambda: with_success_probability(s, rng, 0.0),
                 lambda: with_drops(s, rng, -0.1), lambda: with_new_detections(s, rng, 0.5, -1.0),
                 lambda: with_position_noise(s, rng, -0.01)):
        with pytest.raises(SceneError):
            call()
