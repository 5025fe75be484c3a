"""Tiny real trainings: both networks, checkpoints, resume with a continuing step count, TensorBoard tags."""

from __future__ import annotations

import json

import pytest

from harvestplan.errors import PolicyFileError
from harvestplan.learning.policy_io import load_policy_file
from harvestplan.learning.train import train


def test_tiny_run_writes_checkpoints_and_logs(tiny_run):
    """A tiny BC + PPO run leaves last/best/bc checkpoints, eval.csv, config.toml and TensorBoard events."""
    cfg, out, res = tiny_run
    assert res.steps >= cfg.total_steps
    for name in ("last", "best", "bc"):
        assert (out / "checkpoints" / f"{name}.safetensors").exists() and (out / "checkpoints" / f"{name}.json").exists()
    assert (out / "eval.csv").read_text().startswith("step,")
    assert (out / "config.toml").exists()
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    meta = json.loads((out / "checkpoints" / "last.json").read_text())
    assert meta["step"] == res.steps and meta["n_max"] == cfg.n_max and "optimizer" in meta


def test_tensorboard_tags(tiny_run):
    """TensorBoard has charts/ (reward terms, makespan, remaining, episode length) and losses/ tags."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, out, _ = tiny_run
    tags: set[str] = set()
    for ev in (out / "tb").rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(ev))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    for t in ("charts/makespan_s", "charts/remaining", "charts/episode_length", "charts/r_time_aeg",
              "charts/r_exploration", "charts/eval_static_makespan_s", "losses/value_loss", "losses/entropy_loss",
              "bc/accuracy"):
        assert t in tags, (t, sorted(tags))


def test_paper_network_trains(tmp_path, make_config):
    """The paper's network (Fig. 4) trains with pure PPO for a few hundred steps."""
    res = train(make_config("paper", teacher=""), tmp_path, progress=False)
    assert res.steps >= 128
    assert load_policy_file(res.last).meta["network"] == "paper"


def test_interrupted_run_resumes_and_the_step_count_continues(tmp_path, make_config):
    """A run stopped early resumes from its last checkpoint and ends at the planned total."""
    cfg = make_config(teacher="", steps=192)
    first = train(cfg, tmp_path, progress=False, max_wall_s=0.0)
    stopped_at = load_policy_file(first.last).step
    assert 0 < stopped_at < cfg.total_steps
    second = train(cfg, tmp_path, resume=True, progress=False)
    assert second.steps >= cfg.total_steps
    assert load_policy_file(second.last).step == second.steps > stopped_at


def test_resume_refuses_another_capacity(tmp_path, tiny_run, make_config):
    """Resuming with a checkpoint of another n_max raises PolicyFileError."""
    import shutil

    _, out, _ = tiny_run
    shutil.copytree(out / "checkpoints", tmp_path / "checkpoints")
    with pytest.raises(PolicyFileError, match="n_max"):
        train(make_config(n_max=20), tmp_path, resume=True, progress=False)


def test_resume_without_state_is_an_error(tmp_path, make_config):
    """--resume into a folder without checkpoints/last raises PolicyFileError naming what is missing, and writes nothing."""
    with pytest.raises(PolicyFileError, match="no resumable state.*last.json"):
        train(make_config(teacher=""), tmp_path / "typo", resume=True, progress=False)
    assert not (tmp_path / "typo").exists()


def test_best_is_only_replaced_by_a_better_score(tmp_path, tiny_run, make_config):
    """A run into a folder that holds a better best checkpoint leaves best.* untouched."""
    import json
    import shutil

    _, out, _ = tiny_run
    (tmp_path / "checkpoints").mkdir()
    for suffix in (".json", ".safetensors"):
        shutil.copy(out / "checkpoints" / f"best{suffix}", tmp_path / "checkpoints" / f"best{suffix}")
    jp = tmp_path / "checkpoints" / "best.json"
    meta = json.loads(jp.read_text())
    meta["best_score"] = -1e9
    jp.write_text(json.dumps(meta))
    before = {p.name: p.read_bytes() for p in (tmp_path / "checkpoints").iterdir()}
    train(make_config(teacher="", steps=64), tmp_path, progress=False)
    assert {n: (tmp_path / "checkpoints" / n).read_bytes() for n in before} == before


def test_demonstrations_are_recorded_in_chunks_and_reused(tmp_path, monkeypatch, make_config):
    """Teacher episodes are saved chunk by chunk; a rerun loads the chunks instead of recording again."""
    from dataclasses import replace

    import harvestplan.learning.bc as bc_mod
    import harvestplan.learning.train as train_mod
    from harvestplan.robot.io import paper_robot

    cfg = make_config(teacher="greedy")
    cfg = cfg.with_(bc=replace(cfg.bc, episodes=3))
    monkeypatch.setattr(train_mod, "DEMO_CHUNK", 2)
    first = train_mod._record_chunked(paper_robot(), cfg, cfg.stages[-1], tmp_path, 0.05)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["part000.npz", "part001.npz"]

    def no_recording(*args, **kwargs):
        raise AssertionError("recorded again")

    monkeypatch.setattr(bc_mod, "record_teacher", no_recording)
    again = train_mod._record_chunked(paper_robot(), cfg, cfg.stages[-1], tmp_path, 0.05)
    assert len(again) == len(first) and (again.actions == first.actions).all()
