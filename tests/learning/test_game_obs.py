"""The paper's method: its preset, the game-observation training path, the ppo-paper planner, curves."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harvestplan.errors import ConfigError
from harvestplan.experiments.paper_method import fit_curves, summarise
from harvestplan.learning.config import config_from_dict, preset
from harvestplan.learning.curriculum import LearningEnv, StageSampler
from harvestplan.learning.game_obs import PaperMethodPlanner
from harvestplan.learning.train import train
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def test_paper_method_preset_is_the_papers_method():
    """Fig. 4 net, the game's S_k, pure PPO, Table 1, eq. 12 clipping, the three stages in order."""
    cfg = preset("paper-method")
    assert (cfg.network, cfg.observation, cfg.bc.teacher) == ("paper", "game", "")
    assert (cfg.ppo.gamma, cfg.ppo.learning_rate, cfg.ppo.clip_range_vf) == (0.95, 5e-4, cfg.ppo.clip_range)
    assert [s.mode for s in cfg.stages] == ["fixed", "counts", "random"]
    assert (cfg.vec_env, cfg.device, cfg.ppo.n_envs) == ("dummy", "auto", 16)
    assert (cfg.ppo.n_envs * cfg.ppo.n_steps, cfg.ppo.batch_size, cfg.ppo.n_epochs) == (2048, 512, 5)
    assert cfg.total_steps >= 10_000_000


def test_game_observation_needs_the_flat_network():
    """The per-fruit network cannot read the game's flat S_k: a clear config error."""
    with pytest.raises(ConfigError, match="network"):
        config_from_dict({"preset": "paper-method", "network": "fruit_attention"})


def test_learning_env_passes_the_game_observation_through():
    """observation = game: the wrapper returns the wrapped env's own faithful observation."""
    robot = paper_robot()
    stage = preset("paper-method").stages[0]
    env = LearningEnv(robot, 50, stage, seed=0, layout_seed=0, observation="game")
    obs, _ = env.reset()
    assert obs.shape == env.env.observation_space.shape == env.observation_space.shape
    obs2, *_ = env.step(int(np.flatnonzero(env.action_masks())[0]))
    assert obs2.shape == obs.shape and not np.array_equal(obs, obs2)


def test_layouts_stage_draws_from_four_fixed_layouts():
    """A ``layouts`` stage cycles through num_layouts fixed scenes with counts over its range."""
    cfg = config_from_dict({"preset": "paper-method", "stages": [
        {"name": "four", "mode": "layouts", "steps": 10, "min_fruits": 20, "max_fruits": 50}]})
    sampler = StageSampler(paper_robot(), cfg.stages[0], layout_seed=0)
    rng = np.random.default_rng(0)
    counts = {sampler.draw(rng).num_fruits for _ in range(40)}
    assert counts == {20, 30, 40, 50}


def _tiny_paper_method(tmp_path):
    cfg = config_from_dict({
        "preset": "paper-method", "n_max": 12, "vec_env": "dummy", "device": "cpu", "eval_every_steps": 10_000,
        "checkpoint_every_steps": 64, "snapshot_every_steps": 128, "eval_scenes": 2,
        "ppo": {"n_envs": 2, "n_steps": 32, "batch_size": 32, "n_epochs": 1},
        "net": {"num_tokens": 4, "token_dim": 8, "features_dim": 32},
        "stages": [{"name": "fixed", "mode": "fixed", "steps": 64, "min_fruits": 12, "max_fruits": 12},
                   {"name": "counts", "mode": "counts", "steps": 64, "min_fruits": 5, "max_fruits": 12},
                   {"name": "random", "mode": "random", "steps": 64, "min_fruits": 5, "max_fruits": 12}]})
    return cfg, train(cfg, tmp_path / "run", progress=False)


def test_tiny_paper_method_run_and_its_planner(tmp_path):
    """A tiny run trains, snapshots, evaluates held-out scenes; ppo-paper then harvests every fruit; a snapshot ships."""
    cfg, res = _tiny_paper_method(tmp_path)
    run = tmp_path / "run"
    assert res.steps >= cfg.total_steps
    assert (run / "checkpoints" / "step_0000000128.json").exists()
    meta = json.loads((run / "checkpoints" / "last.json").read_text())
    assert meta["observation"] == "game" and meta["layout"]["source"] == "game"
    robot = paper_robot()
    scene = make_scene(robot, 10, np.random.default_rng(3))
    out = PaperMethodPlanner(policy=run / "checkpoints" / "last").solve(robot, scene, seed=0)
    assert out.result.remaining == 0 and out.result.picked + out.result.invalid == 10
    again = PaperMethodPlanner(policy=run / "checkpoints" / "last").solve(robot, scene, seed=0)
    assert again.result.makespan_s == out.result.makespan_s  # argmax decoding is deterministic
    summary = summarise(run, tmp_path / "rep")
    assert summary["steps"] >= cfg.total_steps and (tmp_path / "rep" / "paper_method_curve.png").exists()
    assert summary["stage"] == "random"
    _check_shipping(tmp_path)


def _check_shipping(tmp_path):
    """A step snapshot ships weights only, keeps its step, and runs as ppo-paper; an absent step names those present."""
    from harvestplan.errors import PolicyFileError
    from harvestplan.experiments.paper_method import ship_checkpoint
    from harvestplan.learning.policy_io import load_policy_file

    stem, step = ship_checkpoint(tmp_path / "run", "128", dst_stem=tmp_path / "shipped")
    pf = load_policy_file(stem)
    assert step == pf.step == 128 and not pf.optim_tensors and "optimizer" not in pf.meta
    robot = paper_robot()
    out = PaperMethodPlanner(policy=stem).solve(robot, make_scene(robot, 8, np.random.default_rng(1)), seed=0)
    assert out.result.remaining == 0
    with pytest.raises(PolicyFileError, match="128"):
        ship_checkpoint(tmp_path / "run", "999", dst_stem=tmp_path / "other")


def test_fits_recover_a_known_curve():
    """The log-linear fit recovers a curve that is exactly log-linear."""
    s = np.logspace(5, 7, 12)
    f = fit_curves(s, 300.0 - 10.0 * np.log10(s))
    assert f["loglinear"]["q_per_decade"] == pytest.approx(-10.0)
    assert f["loglinear"]["at_1e+07"] == pytest.approx(230.0)


def test_resume_with_more_env_copies_continues_the_same_run(tmp_path):
    """Resuming with 4 env copies instead of 2 keeps the step count, the stage and the optimizer state."""
    from dataclasses import replace

    from harvestplan.learning.policy_io import load_policy_file

    cfg, first = _tiny_paper_method(tmp_path)
    run = tmp_path / "run"
    stem = run / "checkpoints" / "last"
    before = load_policy_file(stem, robot=paper_robot())
    more = cfg.with_(stages=(*cfg.stages[:2], replace(cfg.stages[2], steps=128)),
                     ppo=replace(cfg.ppo, n_envs=4, n_steps=16))
    second = train(more, run, resume=True, progress=False)
    after = load_policy_file(stem, robot=paper_robot())
    assert before.step == first.steps and second.steps == after.step >= first.steps + 64
    assert after.meta["stage"] == 2 and after.meta["config"]["ppo"]["n_envs"] == 4
    # Adam's step counter went on from the checkpoint's (a fresh optimizer would count only the new updates)
    new_updates = (second.steps - first.steps) // (4 * 16) * more.ppo.n_epochs * (4 * 16 // more.ppo.batch_size)
    assert float(after.optim_tensors["optim/0/step"]) == float(before.optim_tensors["optim/0/step"]) + new_updates


def test_sigterm_stops_training_with_a_checkpoint(tmp_path):
    """SIGTERM (how a background run is stopped) saves ``last`` and stops like Ctrl-C, resumable."""
    import os
    import signal
    import threading
    import time
    from dataclasses import replace

    cfg, _ = _tiny_paper_method(tmp_path)
    long = cfg.with_(stages=(replace(cfg.stages[0], steps=10**7),), checkpoint_every_steps=10**7)
    out = tmp_path / "long"
    progress = out / "tb" / long.run_name / "progress.csv"

    def stop() -> None:  # once PPO has logged its first rollout, the handler is in place
        for _ in range(1200):
            if progress.exists() and len(progress.read_text().splitlines()) >= 2:
                break
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=stop, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        train(long, out, progress=False)
    step = json.loads((out / "checkpoints" / "last.json").read_text())["step"]
    assert 0 < step < 10**7
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_a_resumed_segment_supersedes_rows_past_its_checkpoint(tmp_path):
    """Rows an interrupted segment ran past the checkpoint are dropped; the run stands at the newest segment's end."""
    from harvestplan.experiments.paper_method import load_progress, segment_rates

    tb = tmp_path / "tb" / "run"
    tb.mkdir(parents=True)
    head = "time/total_timesteps,charts/steps_per_s,charts/makespan_s,time/time_elapsed\n"
    (tb / "progress_until_0000000100_1.csv").write_text(head + "".join(f"{s},10,{300 - s / 10},{s}\n" for s in (50, 100, 150, 200)))
    (tb / "progress.csv").write_text(head + "".join(f"{s},40,{290 - s / 10},{s}\n" for s in (140, 180)))
    prog = load_progress(tmp_path)
    assert prog["steps"].tolist() == [50, 100, 140, 180]
    assert prog["makespan_s"].tolist() == [295.0, 290.0, 276.0, 272.0]
    segs = segment_rates(tmp_path)
    assert [(d["first_step"], d["last_step"], d["steps_per_s"]) for d in segs] == [(50, 200, 10.0), (140, 180, 40.0)]
