"""ppo's lookahead option: the learned value of successor states, its file and its fit (issue 11, session 12)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th

from harvestplan.errors import ConfigError, PolicyFileError
from harvestplan.learning.policy_files import load_policy, shipped_policy_path
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
from harvestplan.learning.value_fit import ValueData, fit_value, lookahead_regret, predict, value_episode
from harvestplan.learning.value_lookahead import candidates, lookahead_action, predicted_makespans
from harvestplan.learning.value_net import ValueNet, load_value, save_value, value_meta
from harvestplan.planners.base import run_online
from harvestplan.scene.generators import make_scene
from harvestplan.sim.simulator import Simulator


def _value_file(tmp_path, flat: bool = False):  # noqa: ANN001, ANN202
    """A value file from the shipped policy's network (``flat``: V constant, so the choice is the myopic t(s'))."""
    module, meta = load_policy(None)
    model = ValueNet(module.fruit_net)
    if not flat:
        with th.no_grad():
            model.head.weight.normal_(0.0, 0.1, generator=th.Generator().manual_seed(0))
    else:
        with th.no_grad():
            model.head.bias.zero_()
    return save_value(tmp_path / "value", model, value_meta(meta, {"test": True})), model


def test_lookahead_0_and_1_plan_as_the_default(paper, scene25) -> None:
    """lookahead 0 (the default) and 1 give the default ppo plan, decision for decision."""
    base = run_online(PPOPlanner(), paper, scene25, seed=0)
    for k in (0, 1):
        other = run_online(PPOPlanner(lookahead=k), paper, scene25, seed=0)
        assert other.result.makespan_s == base.result.makespan_s
        assert other.plan == base.plan


def test_lookahead_takes_the_successor_with_the_least_predicted_makespan(tmp_path, paper) -> None:
    """With a constant value the choice is the candidate whose successor decides first; always one of the top k."""
    stem, _ = _value_file(tmp_path, flat=True)
    value, _ = load_value(stem, paper)
    module, meta = load_policy(None)
    run = PolicyRunner(module, meta, paper, max_tokens=50)
    scene = make_scene(paper, 20, np.random.default_rng(3), "uniform")
    sim, pub, checked = Simulator(paper, scene, record_trace=False), scene.public(), 0
    while not sim.done:
        lg = run.logits([sim], pub.observed_m)[0]
        cands = candidates(lg, 3)
        act = lookahead_action(run, value, sim, pub.observed_m, lg, 3)
        assert act in cands and cands[0] == int(np.argmax(lg))
        if len(cands) > 1:
            after = []
            for a in cands:
                s = sim.copy(record_trace=False)
                s.decide(*divmod(a, run.M))
                after.append(s)
            spans = predicted_makespans(run, value, after, pub.observed_m)
            assert act == cands[int(np.argmin(spans))]
            nows = np.array([s.makespan_s if s.done else s.now_s for s in after])
            assert np.argmin(nows) == np.argmin(spans)  # V is the same constant for every live successor
            checked += 1
        sim.decide(*divmod(act, run.M))
    assert checked > 5


def test_lookahead_plans_with_a_value_file(tmp_path, paper, scene25) -> None:
    """ppo with lookahead 3 and a value file harvests every fruit of a 25-fruit scene."""
    stem, _ = _value_file(tmp_path)
    res = run_online(PPOPlanner(lookahead=3, value=stem), paper, scene25, seed=0).result
    assert res.remaining == 0 and res.makespan_s > 0


def test_lookahead_in_a_dynamic_scene_rolls_on_the_public_scene(tmp_path, paper, dyn_scene25) -> None:
    """In a dynamic scene the successors are the public scene's (one attempt each) and every fruit is still picked."""
    from harvestplan.learning.value_lookahead import public_state

    stem, _ = _value_file(tmp_path)
    res = run_online(PPOPlanner(lookahead=2, value=stem), paper, dyn_scene25, seed=0).result
    assert res.remaining == 0
    sim = Simulator(paper, dyn_scene25, record_trace=True)
    pub = public_state(sim, Simulator(paper, dyn_scene25.public(), record_trace=False))
    assert pub.trace is None and sim.trace is not None and pub.now_s == sim.now_s
    assert int(pub.state.need.max()) == 1 < int(sim.state.need.max())  # the hidden second attempts stay hidden


def test_value_file_round_trip(tmp_path, paper) -> None:
    """A saved value file loads back to the same predictions, with its student and head recorded."""
    stem, model = _value_file(tmp_path)
    loaded, meta = load_value(stem, paper)
    tok, glob = th.rand(2, 7, model.net.F), th.rand(2, model.net.U)
    model.eval()
    with th.inference_mode():
        assert th.equal(loaded(tok, glob), model(tok, glob))
    assert meta["head"] == "value" and meta["student_sha256"] == load_policy(None)[1]["weights_sha256"]


def test_value_file_errors(tmp_path, paper, scene25) -> None:
    """No value file, a missing one, a policy file and an edited one each fail with a one-line reason."""
    with pytest.raises(PolicyFileError, match="needs a value file"):
        run_online(PPOPlanner(lookahead=2), paper, scene25, seed=0)
    with pytest.raises(PolicyFileError, match="need both"):
        load_value(tmp_path / "nothing", paper)
    with pytest.raises(PolicyFileError, match="not a value file"):
        load_value(shipped_policy_path(), paper)
    stem, _ = _value_file(tmp_path)
    js = stem.with_suffix(".json")
    meta = json.loads(js.read_text())
    meta["head"] = "policy"
    js.write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError, match="checksum"):
        load_value(stem, paper)
    with pytest.raises(ConfigError, match="lookahead must be >= 0"):
        PPOPlanner(lookahead=-1)


def test_value_episode_targets_are_exact_and_the_fit_is_seeded(paper) -> None:
    """On-policy targets are the remaining makespan; siblings carry their completions; the fit repeats by seed."""
    module, meta = load_policy(None)
    run = PolicyRunner(module, meta, paper, max_tokens=50)
    scene = make_scene(paper, 12, np.random.default_rng(5), "clumps")
    data = ValueData()
    groups = value_episode(run, paper, scene, np.random.default_rng(0), data, 0, label_states=6, on_states=6)
    span = run_online(PPOPlanner(runner=run), paper, scene, seed=0).result.makespan_s
    grp, target, now, q = (data.column(c) for c in ("group", "target", "now_s", "q_s"))
    on = grp < 0
    assert on.any() and groups > 0
    assert np.allclose(target[on], (span - now[on]) / 10.0)
    assert np.allclose(target[~on], (q[~on] - now[~on]) / 10.0)
    assert set(lookahead_regret(data, data.column("rank"))) == {12}
    again = ValueData.from_arrays([data.to_arrays()])
    assert np.array_equal(again.column("q_s"), q) and all(np.array_equal(a, b) for a, b in zip(again.tokens, data.tokens))
    preds = []
    for _ in range(2):
        model = ValueNet(module.fruit_net)
        stats = fit_value(model, data, epochs=1, seed=7, on_batch=4, group_batch=2)
        assert np.isfinite(stats[0]["huber"]) and np.isfinite(stats[0]["pair"])
        preds.append(predict(model, data, np.arange(len(data.rows))))
    assert np.array_equal(preds[0], preds[1])


def test_cli_lookahead_errors_exit_2(tmp_path, capsys) -> None:
    """plan with lookahead and no value file, a negative lookahead or max_tokens, or best-of-k k=0: one line, exit 2."""
    from harvestplan.cli.main import main

    cases = [("ppo", "lookahead=2", "lookahead"), ("ppo", "lookahead=-1", "lookahead"),
             ("ppo", "max_tokens=-1", "max_tokens"), ("ppo-best-of-k", "k=0", "k must be")]
    for planner, opt, word in cases:
        assert main(["plan", "--planner", planner, "-o", opt, "--out", str(tmp_path / "p.json")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0]
    assert not (tmp_path / "p.json").exists()
