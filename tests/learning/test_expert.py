"""Rollout expert iteration: the training view matches the planner, labels, rounds, resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th

from harvestplan.learning.config import config_from_dict


def _tiny_expert(rounds: int) -> object:
    return config_from_dict({
        "preset": "cpu-pilot", "init_policy": "", "n_max": 30, "eval_scenes": 2,
        "net": {"d_model": 16, "num_layers": 1, "num_heads": 2},
        "expert": {"rounds": rounds, "episodes": 2, "chunk": 1, "min_fruits": 5, "max_fruits": 40, "label_states": 6,
                   "epochs": 1, "val_scenes": 1, "val_max_fruits": 25, "kl_coef": 1.0},
        "stages": [{"name": "families", "mode": "random", "steps": 0, "min_fruits": 5, "max_fruits": 30,
                    "families": ["uniform", "sparse"]}],
    })


@pytest.mark.parametrize("robot_name", ["paper", "apple12"])
def test_student_view_gives_the_planners_decision(robot_name):
    """The flat observation a label is stored with makes the network choose what the planner chose (token limit included)."""
    from harvestplan.learning.bc import _forward
    from harvestplan.learning.expert import student_view
    from harvestplan.learning.policy_files import load_policy
    from harvestplan.learning.policy_planner import PolicyRunner
    from harvestplan.robot.io import load_robot
    from harvestplan.scene.generators import make_scene
    from harvestplan.sim.simulator import Simulator

    policy, meta = load_policy(None)
    robot = load_robot(robot_name)
    scene = make_scene(robot, 70, np.random.default_rng(1), "clumps")
    runner = PolicyRunner(policy, meta, robot, max_tokens=50)
    sim = Simulator(robot, scene, record_trace=False)
    for _ in range(15):
        top = int(np.argmax(runner.logits([sim], scene.observed_m)[0]))
        obs, mask, rows = student_view(runner, sim, scene.observed_m)
        with th.no_grad():
            _, logits = _forward(policy, th.as_tensor(obs[None]), th.as_tensor(mask[None]))
        f, a = divmod(int(logits.argmax()), runner.M)
        assert int(rows[f]) * runner.M + a == top
        sim.decide(*divmod(top, runner.M))


def test_completion_value_is_the_shorter_of_greedy_and_student_completions():
    """A candidate's value is min(greedy completion, the student's own rollout), both timed by the simulator."""
    from harvestplan.learning.expert import completion_values
    from harvestplan.learning.policy_files import load_policy
    from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
    from harvestplan.planners.base import run_online
    from harvestplan.planners.greedy import greedy_plan
    from harvestplan.planners.state import PlanningState
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.generators import make_scene
    from harvestplan.sim.simulator import Simulator

    policy, meta = load_policy(None)
    robot = paper_robot()
    scene = make_scene(robot, 20, np.random.default_rng(4), "uniform")
    runner = PolicyRunner(policy, meta, robot, max_tokens=50)
    sim = Simulator(robot, scene, record_trace=False)
    top = divmod(int(np.argmax(runner.logits([sim], scene.observed_m)[0])), runner.M)
    value = completion_values(runner, sim, scene.public(), [top], "both")[0]
    student = run_online(PPOPlanner(runner=runner), robot, scene, seed=0).result.makespan_s
    after = sim.copy(record_trace=False)
    after.decide(*top)
    greedy = greedy_plan(PlanningState.from_simulator(after, scene.public()))[3]
    assert value == pytest.approx(min(student, greedy))


def test_rounds_resume_reuse_labels_and_pick_the_best_round(tmp_path):
    """A stopped run resumes; a 1-round run continued to 2 rounds records only round 2, keeps round 1's chunks and ships the best round."""
    from harvestplan.learning.policy_io import load_policy_file
    from harvestplan.learning.train import train

    with pytest.raises(KeyboardInterrupt):  # stopped before its first episode: round 0 kept, nothing recorded
        train(_tiny_expert(1), tmp_path, progress=False, max_wall_s=0.0)
    assert not (tmp_path / "expert" / "r01").exists()
    assert "expert-interrupted" in (tmp_path / "timing.csv").read_text()
    train(_tiny_expert(1), tmp_path, resume=True, progress=False)
    part = tmp_path / "expert" / "r01" / "part000.npz"
    stamp = part.stat().st_mtime_ns
    train(_tiny_expert(2), tmp_path, resume=True, progress=False)
    assert part.stat().st_mtime_ns == stamp and (tmp_path / "expert" / "r02" / "part001.npz").exists()
    state = json.loads((tmp_path / "expert" / "state.json").read_text())
    assert sorted(state["scores"]) == ["0", "1", "2"]
    best = min(state["scores"], key=lambda k: (state["scores"][k]["val_ppo_over_greedy"], int(k)))
    meta = load_policy_file(tmp_path / "checkpoints" / "best").meta
    assert meta["expert_best_round"] == int(best) and set(meta["expert_scores"]) == {"0", "1", "2"}
    with np.load(part) as z:
        assert z["obs"].shape[0] == z["labels"].shape[0] > 0 and z["masks"][np.arange(len(z["labels"])), z["labels"]].all()
        assert (z["cands"] == z["labels"][:, None]).any(axis=1).all()  # the label is one of its candidates
        assert np.isfinite(z["vals"][z["cands"] >= 0]).all() and z["cands"].shape == z["vals"].shape


def test_cpu_pilot_preset_trains_on_training_families_and_checks_its_keys():
    """The cpu-pilot preset holds the benchmark's families out, spans 10-200 fruits, and rejects unknown keys."""
    from harvestplan.errors import ConfigError
    from harvestplan.learning.config import preset

    cfg = preset("cpu-pilot")
    assert cfg.expert.rounds > 0 and (cfg.expert.min_fruits, cfg.expert.max_fruits) == (10, 200)
    assert not {"overlap", "one-side", "bottom-heavy", "dense"} & set(cfg.stages[-1].families)
    assert cfg.total_steps == 0 and not cfg.bc.teacher
    with pytest.raises(ConfigError, match="unknown keys"):
        config_from_dict({"preset": "cpu-pilot", "expert": {"round": 2}})
    with pytest.raises(ConfigError, match="paper_share"):
        config_from_dict({"preset": "cpu-pilot", "expert": {"paper_share": 0.9, "apple12_share": 0.5}})


def test_signals_only_raise_a_flag_during_expert_iteration():
    """SIGTERM during the rounds sets the stop flag (read between episodes) instead of raising inside a kernel."""
    import os
    import signal

    from harvestplan.learning.train import _signals_to_flag

    flag: list[int] = []
    prev = _signals_to_flag(flag)
    try:
        os.kill(os.getpid(), signal.SIGTERM)
    finally:
        for sig, handler in prev.items():
            signal.signal(sig, handler)
    assert flag == [signal.SIGTERM] and signal.getsignal(signal.SIGTERM) == prev[signal.SIGTERM]


def test_completion_matrix_columns_and_the_seeded_mean():
    """completion_matrix's columns are the student's and greedy's values then seeded samples; 'mean' averages them."""
    from harvestplan.learning.expert import completion_matrix, completion_values
    from harvestplan.learning.policy_files import load_policy
    from harvestplan.learning.policy_planner import PolicyRunner
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.generators import make_scene
    from harvestplan.sim.simulator import Simulator

    policy, meta = load_policy(None)
    robot = paper_robot()
    scene = make_scene(robot, 15, np.random.default_rng(3), "clumps")
    runner = PolicyRunner(policy, meta, robot, max_tokens=50)
    sim, pub = Simulator(robot, scene, record_trace=False), scene.public()
    lg = runner.logits([sim], scene.observed_m)[0]
    cands = [divmod(int(a), runner.M) for a in np.argsort(-lg, kind="stable")[:3]]
    before = sim.available_mask().copy()
    mat = completion_matrix(runner, sim, pub, cands, 3, 1.0, np.random.default_rng(9))
    assert mat.shape == (3, 5) and np.all(np.isfinite(mat))
    np.testing.assert_array_equal(mat[:, 0], completion_values(runner, sim, pub, cands, "student"))
    np.testing.assert_array_equal(mat[:, 1], completion_values(runner, sim, pub, cands, "greedy"))
    np.testing.assert_array_equal(mat.mean(axis=1), completion_values(runner, sim, pub, cands, "mean", 3, 1.0,
                                                                      np.random.default_rng(9)))
    cold = completion_matrix(runner, sim, pub, cands, 2, 1e-6, np.random.default_rng(1))
    np.testing.assert_array_equal(cold[:, 2], cold[:, 0])  # a cold sample is the greedy decoding
    np.testing.assert_array_equal(sim.available_mask(), before)  # the state itself is untouched


def test_mean_completion_settings_are_checked():
    """expert.completion 'mean' is accepted; a negative sample count or temperature is a one-line ConfigError."""
    from harvestplan.errors import ConfigError
    from harvestplan.learning.expert_config import ExpertConfig

    assert ExpertConfig(completion="mean", samples=4, sample_temp=0.5).samples == 4
    with pytest.raises(ConfigError, match="expert.samples"):
        ExpertConfig(samples=-1)
    with pytest.raises(ConfigError, match="expert.sample_temp"):
        ExpertConfig(sample_temp=0.0)


def test_teacher_driver_follows_the_labels_and_is_checked():
    """driver 'teacher' executes every label (never worse than the student's plan here); an unknown driver is refused."""
    from dataclasses import replace

    from harvestplan.errors import ConfigError
    from harvestplan.learning.expert import pilot_episode
    from harvestplan.learning.expert_config import ExpertConfig
    from harvestplan.learning.policy_files import load_policy
    from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
    from harvestplan.planners.base import run_online
    from harvestplan.robot.io import load_robot
    from harvestplan.scene.generators import make_scene

    policy, meta = load_policy(None)
    robot = load_robot("paper")
    scene = make_scene(robot, 12, np.random.default_rng(4), "clumps")
    runner = PolicyRunner(policy, meta, robot, max_tokens=50)
    ecfg = ExpertConfig(label_states=12, tie_s=0.25, completion="student")
    student = pilot_episode(runner, robot, scene, ecfg, np.random.default_rng(0))
    teacher = pilot_episode(runner, robot, scene, replace(ecfg, driver="teacher"), np.random.default_rng(0))
    own = run_online(PPOPlanner(runner=runner), robot, scene, seed=0).result.makespan_s
    assert student["makespan_s"] == pytest.approx(own)  # the student drives: its own plan
    assert len(teacher["labels"]) == scene.num_fruits  # every state labelled (label_states >= fruits)
    assert teacher["makespan_s"] <= own + 1e-9  # each executed label is no worse than the student's completion
    with pytest.raises(ConfigError, match="expert.driver"):
        ExpertConfig(driver="random")
