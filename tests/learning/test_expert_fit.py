"""The expert refit's targets from rollout makespans, held-out early stopping and old chunks."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from harvestplan.errors import ConfigError
from harvestplan.learning.expert_config import ExpertConfig
from harvestplan.learning.expert_fit import candidate_targets, evaluate, fit


def _data() -> dict[str, np.ndarray]:
    cands = np.array([[4, 7, 2, -1], [1, 3, -1, -1]])
    vals = np.array([[100.0, 99.0, 103.0, np.nan], [50.0, 50.0, np.nan, np.nan]], np.float32)
    return {"cands": cands, "vals": vals, "labels": np.array([7, 1])}


def test_soft_target_follows_the_makespans_and_ignores_padding():
    """The soft target is exp(-(v - min v) / T) over the real candidates, 0 on padding, and sums to 1."""
    _, q, w = candidate_targets(_data(), ExpertConfig(target="soft", soft_temp_s=1.0))
    assert q.sum(axis=1) == pytest.approx([1.0, 1.0])
    assert q[0, 1] > q[0, 0] > q[0, 2] > 0 and q[0, 3] == 0 and q[1, 2:].sum() == 0
    assert q[0, 0] / q[0, 1] == pytest.approx(np.exp(-1.0), rel=1e-5)
    assert q[1, 0] == pytest.approx(0.5) and (w == 1).all()


def test_label_target_is_one_hot_and_spread_weights_clip_at_one():
    """The label target puts all mass on the label; weight_scale_s weighs a state by its makespan spread."""
    _, q, w = candidate_targets(_data(), ExpertConfig(weight_scale_s=2.0))
    assert q.tolist() == [[0, 1, 0, 0], [1, 0, 0, 0]]
    assert w == pytest.approx([1.0, 0.0])  # spreads 4 s (clipped) and 0 s


def test_fit_moves_probability_to_the_shorter_candidate_and_keeps_the_best_held_out_epoch():
    """A soft refit raises the shorter candidate's probability; held-out states (a share, or given) are scored."""
    from harvestplan.learning.bc import _forward
    from harvestplan.learning.expert import student_view
    from harvestplan.learning.policy_files import module_from_file, shipped_policy_path
    from harvestplan.learning.policy_io import load_policy_file
    from harvestplan.learning.policy_planner import PolicyRunner
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.generators import make_scene
    from harvestplan.sim.simulator import Simulator

    pf = load_policy_file(shipped_policy_path())
    policy = module_from_file(pf, "shipped")  # a fresh copy: the planners' cached module stays untouched
    robot = paper_robot()
    runner = PolicyRunner(policy, pf.meta, robot, max_tokens=50)
    obs, masks, cands = [], [], []
    for seed in range(8):
        scene = make_scene(robot, 12, np.random.default_rng(seed), "uniform")
        o, m, _ = student_view(runner, Simulator(robot, scene, record_trace=False), scene.observed_m)
        with th.no_grad():
            _, lg = _forward(policy, th.as_tensor(o[None]), th.as_tensor(m[None]))
        top2 = th.topk(lg[0], 2).indices.tolist()
        obs.append(o)
        masks.append(m)
        cands.append(top2)
    cands_np = np.array(cands)
    data = {"obs": np.array(obs), "masks": np.array(masks), "labels": cands_np[:, 1], "cands": cands_np,
            "vals": np.tile(np.array([[110.0, 100.0]], np.float32), (8, 1))}
    def p_short() -> float:
        with th.no_grad():
            _, lg = _forward(policy, th.as_tensor(data["obs"]), th.as_tensor(data["masks"]))
        return float(th.softmax(lg, dim=1).gather(1, th.as_tensor(cands_np[:, 1:2])).mean())

    before = p_short()
    fit(policy, data, ExpertConfig(target="soft", soft_temp_s=1.0, epochs=10, learning_rate=1e-3), seed=0)
    assert p_short() > before + 0.1
    stats = fit(policy, data, ExpertConfig(target="soft", epochs=2, holdout_share=0.25), seed=0)
    assert 1 <= stats["epoch"] <= 2 and {"holdout_loss", "holdout_regret_s", "holdout_accuracy"} <= set(stats)
    held = {k: v[:3] for k, v in data.items()}
    stats = fit(policy, {k: v[3:] for k, v in data.items()}, ExpertConfig(epochs=2), seed=0, holdout=held)
    again = evaluate(policy, held, ExpertConfig())
    assert stats["holdout_loss"] == pytest.approx(again["loss"]) and stats["holdout_regret_s"] == again["regret_s"]


def test_chunks_without_candidates_load_with_the_label_as_the_only_one(tmp_path):
    """A chunk saved before candidates were stored loads with its label as its only candidate, padded to the widest."""
    from harvestplan.learning.expert import load_chunks, save_chunk

    base = {"obs": np.zeros((2, 3), np.float32), "masks": np.ones((2, 4), bool), "labels": np.array([1, 2])}
    save_chunk(tmp_path / "old.npz", base)
    save_chunk(tmp_path / "new.npz", {**base, "cands": np.array([[1, 0, -1], [2, 3, 0]]),
                                      "vals": np.array([[5, 6, np.nan], [1, 2, 3]], np.float32)})
    d = load_chunks([tmp_path / "old.npz", tmp_path / "new.npz"])
    assert d["cands"].tolist() == [[1, -1, -1], [2, -1, -1], [1, 0, -1], [2, 3, 0]]
    assert d["vals"][:2, 0].tolist() == [0.0, 0.0] and np.isnan(d["vals"][0, 1])


@pytest.mark.parametrize("bad", [{"target": "rank"}, {"soft_temp_s": 0.0}, {"holdout_share": 1.0},
                                 {"weight_scale_s": -1.0}])
def test_bad_refit_settings_are_rejected(bad):
    """Unknown targets and out-of-range refit settings raise a ConfigError naming the key."""
    with pytest.raises(ConfigError, match="expert"):
        ExpertConfig(**bad)
