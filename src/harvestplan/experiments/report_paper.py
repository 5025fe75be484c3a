"""Report sections on the paper itself: its method's training, and every departure and contradiction.

Each departure from the paper and each place where the paper contradicts itself is listed
with its effect measured from this run's jobs where that is possible (issue 12).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harvestplan.experiments import paper
from harvestplan.experiments.report import Rec, Report, _mk, method_label, paper_method_steps

PAPER_STEPS = 2.01e8


def _mean(recs: list[Rec], n: int, planner: str) -> float | None:
    m = [_mk(r) for r in recs if r["job"]["num_fruits"] == n and r["job"]["planner"] == planner]
    return float(np.mean(m)) if m else None


def _pct(a: float | None, b: float | None) -> str:
    return f"{100.0 * (a / b - 1.0):+.1f} %" if a is not None and b else "n/a"


def paper_method_section(rep: Report, folder: Path) -> None:
    """The training run of the paper's method: curve, speed, extrapolation; four layouts vs varied."""
    js = folder / "paper_method_curve.json"
    rep.text("## The paper's method: training (Fig. 5) and its extrapolation to 2e8 steps")
    if not js.exists():
        rep.text("No `paper_method_curve.json` in this folder: run `python -m harvestplan.experiments.paper_method "
                 "RUN_DIR docs/results` on a `harvestplan train --preset paper-method` run first.")
        return
    s = json.loads(js.read_text(encoding="utf-8"))
    f = s.get("fits", {})
    ll, pw = f.get("loglinear", {}), f.get("power", {})
    shipped = paper_method_steps()
    lay = s.get("layout") or {}
    envs = (f"{lay['n_envs']} env copies {'in subprocesses' if lay.get('vec_env') == 'subproc' else 'in one process'}"
            if lay.get("n_envs") else "its env copies")
    hours = s.get("hours_to_1e7_at_last_rate")
    goal = ("reached" if s["steps"] >= 1e7 else "**not reached**; at the last segment's rate 1e7 steps are "
            + (f"{hours:.1f} h away" if hours is not None else "not projected"))
    stages = ", ".join(f"{name} {steps:,}" for name, steps in lay.get("stages", []))
    rep.text(
        f"Run `{s['run_dir']}`: {s['steps']:,} env steps ({100.0 * s['steps'] / PAPER_STEPS:.2f} % of the paper's "
        f"2.01e8; this project's goal of 1e7 {goal}) in {s['wall_s'] / 3600:.2f} h of training segments, "
        f"{s['steps_per_s']:.0f} steps/s on average, {s.get('last_segment_steps_per_s', float('nan')):.0f} steps/s in "
        f"its last segment ({envs}; a 2-core machine shared with other jobs: measured under load; docs/benchmarks.md "
        "gives the rate per CPU second). "
        + (f"Curriculum (steps per stage): {stages}; the run is in stage `{s.get('stage', '?')}`. " if stages else "")
        + (f"The policy shipped as `ppo-paper` for Tables 2-5 (`learning/policies/paper_method.*`) is its checkpoint "
           f"at step {shipped:,}" + _eval_at(folder, shipped) + ". " if shipped else ""))
    rep.text(
        "Held-out evaluation at every checkpoint (greedy decoding; 8 + 8 layouts of 25 and 50 fruits, seeds "
        "900,000 + i, never trained on): static makespan "
        f"{s['last_eval'].get('eval_static_makespan_s', float('nan')):.1f} s at the last checkpoint, best "
        f"{s.get('best_eval_static_makespan_s') or float('nan'):.1f} s. Fits of held-out makespan against steps "
        f"({f.get('points', 0)} points): log-linear {ll.get('q_per_decade', float('nan')):+.1f} s per decade, "
        f"predicting {ll.get('at_2.01e+08', float('nan')):.1f} s at 2.01e8 steps; saturating power law predicting "
        f"{pw.get('at_2.01e+08', float('nan')):.1f} s ("
        + (f"exponent {pw.get('c', float('nan')):.3f}: it degenerates into the log-linear, no asymptote in sight"
           if pw.get("c", 1.0) < 0.05 else f"asymptote {pw.get('a_s', float('nan')):.1f} s")
        + f"). Both are extrapolations over {np.log10(PAPER_STEPS / max(s['steps'], 1)):.1f} decades: read them as a "
        "range, not a forecast. " + _by_stage(s.get("held_out_by_stage", {})))
    refs, reach = s.get("reference_makespan_s", {}), s.get("steps_to_reach_loglinear", {})
    tf = s.get("training_episode_fits", {}).get("loglinear", {})
    rep.text(
        "On the same held-out scenes tao-ga averages " + ", greedy ".join(f"{v:.1f} s" for v in refs.values())
        + "; the log-linear fit reaches tao-ga's level at "
        + (f"{reach['tao-ga']:.3g} steps" if reach.get("tao-ga") else "no step count (it does not fall)")
        + ". Stage 1's training episodes (its one fixed 50-fruit layout, the layout the policy is trained on) "
        f"fall {-tf.get('q_per_decade', float('nan')):.1f} s per decade of steps (log-linear fit over its rollouts), "
        f"which would give {tf.get('at_2.01e+08', float('nan')):.1f} s at 2.01e8; held-out layouts move "
        f"{ll.get('q_per_decade', float('nan')):+.1f} s per decade over the whole run.")
    if (folder / "paper_method_curve.png").exists():
        rep.parts.append("![training of the paper's method](paper_method_curve.png)\n\n*Training of the paper's "
                         "method: episode return, episode makespan and length (Fig. 5), held-out makespan and fits*\n")
    fl = folder / "four_layouts.json"
    if fl.exists():
        d = json.loads(fl.read_text(encoding="utf-8"))
        rows = [[k, v["steps"], v["static_makespan_s"], v["dynamic_makespan_s"], v["dynamic_remaining"]]
                for k, v in d["runs"].items()]
        rep.text("### Four layouts against varied layouts (the paper's claim, Sec. 4.1.2)\n\n" + d["note"])
        rep.table("four_layouts", ["training scenes", "steps", "held-out static s", "held-out dynamic s",
                                   "held-out dynamic remaining"], rows, 1)
        by = s.get("held_out_by_stage", {})
        if len(by) >= 2:
            (a, va), (b, vb) = list(by.items())[0], list(by.items())[-1]
            rep.text(f"The main run gives a longer but uncontrolled view (its last stage follows {a}'s steps): its "
                     f"held-out static makespan is {va['last_mean_s']:.1f} s at the end of `{a}` and "
                     f"{vb['last_mean_s']:.1f} s over the last {vb['last_n']} checkpoints of `{b}` "
                     f"({vb['checkpoints']} so far).")


def _round_of(r: Rec) -> int:
    _, _, draw = r["job"]["setting"].partition("#")
    return int(draw) if draw else 0


def _split(r: Rec) -> dict[str, float]:
    """Per-pick means of one run's breakdown: motion, interference (avoid + waits), picks over 10 s."""
    b = r.get("pick_breakdown") or []
    waits = [sum(v for k, v in x.items() if k.startswith("wait_")) + x["avoid_s"] for x in b]
    long = [x for x in b if x["pick_s"] > 10.0]
    return {"picks": len(b), "long": len(long), "motion_s": float(np.mean([x["motion_s"] for x in b])) if b else np.nan,
            "interference_s": float(np.mean(waits)) if b else np.nan,
            "long_motion_s": float(np.mean([x["motion_s"] for x in long])) if long else np.nan,
            "long_interference_s": float(np.mean([sum(v for k, v in x.items() if k.startswith("wait_")) + x["avoid_s"]
                                                  for x in long])) if long else np.nan}


def _mechanism_stats(rs: list[Rec]) -> dict[str, float]:
    """One planner's Table 3 runs: long-pick share, motion and interference per pick, energies, makespan."""
    sp = [_split(r) for r in rs]
    em = [r.get("energy_motion_wh") or {} for r in rs]
    return {"long": 100.0 * float(np.mean([x["long"] / max(x["picks"], 1) for x in sp])),
            "motion_s": float(np.mean([x["motion_s"] for x in sp])),
            "interference_s": float(np.mean([x["interference_s"] for x in sp])),
            "long_motion_s": float(np.nanmean([x["long_motion_s"] for x in sp])),
            "long_interference_s": float(np.nanmean([x["long_interference_s"] for x in sp])),
            "makespan_s": float(np.mean([_mk(r) for r in rs])),
            "remaining": float(np.mean([r["metrics"]["remaining"] for r in rs])),
            "base_wh": float(np.mean([r["metrics"]["energy_wh"] for r in rs])),
            "motion_wh": float(np.mean([e.get("motion", np.nan) for e in em])),
            "motion_wh_per_pick": float(np.mean([e.get("motion", np.nan) / max(x["picks"], 1) for e, x in zip(em, sp)]))}


def _mechanism_text(by: dict[str, dict[str, float]]) -> str:
    """What the table says about the paper's explanation, worded from the numbers."""
    pm, ga = by["ppo-paper"], by["tao-ga"]
    more = pm["long"] > ga["long"]
    d_motion, d_int = pm["motion_s"] - ga["motion_s"], pm["interference_s"] - ga["interference_s"]
    cause = "motion" if abs(d_motion) > abs(d_int) else "interference"
    text = (f"Here the paper's method has {'more' if more else 'fewer'} long picks than tao-ga ({pm['long']:.0f} % "
            f"against {ga['long']:.0f} %: the paper's Table 4 claim is {'reversed' if more else 'borne out'}) and the "
            f"difference per pick is mostly {cause}: {d_motion:+.2f} s of motion against {d_int:+.2f} s of "
            "interference" + (" (its picks travel farther; they do not wait longer)" if cause == "motion" and d_int <= 0
                              else "")
            + f". In the motion-visible energy model its motion energy per pick is "
            f"{_pct(pm['motion_wh_per_pick'], ga['motion_wh_per_pick'])} against tao-ga's (per run "
            f"{_pct(pm['motion_wh'], ga['motion_wh'])}; base model per run {_pct(pm['base_wh'], ga['base_wh'])}, which "
            "follows the makespan). ")
    if "tao-ga-coop" in by:
        gc = by["tao-ga-coop"]
        both = gc["interference_s"] < ga["interference_s"] and gc["motion_wh_per_pick"] < ga["motion_wh_per_pick"]
        text += (f"tao-ga-coop, whose fitness counts the interference that tao-ga's ignores, has "
                 f"{gc['interference_s']:.2f} s of interference per pick against {ga['interference_s']:.2f} s and motion "
                 f"energy per pick {_pct(gc['motion_wh_per_pick'], ga['motion_wh_per_pick'])} against tao-ga's: "
                 + ("planning around interference lowers both, so the paper's mechanism exists in this model. " if both
                    else "less interference here does not come with less motion energy. "))
    return text + "Energy in both models is an assumption (docs/model.md); the paper measured its robot."


def mechanism(rep: Report, t3: list[Rec]) -> None:
    """Table 4 and 5 examined: is the paper's mechanism (less mutual avoidance) what makes the difference here?"""
    planners = [p for p in ("tao-ga", "tao-ga-coop", "ppo-paper", "ppo")
                if any(r["job"]["planner"] == p and r.get("pick_breakdown") for r in t3)]
    if not planners:
        return
    by = {p: _mechanism_stats([r for r in t3 if r["job"]["planner"] == p and r.get("pick_breakdown")]) for p in planners}
    runs = {p: sum(r["job"]["planner"] == p for r in t3) for p in planners}
    keys = ("long", "motion_s", "interference_s", "long_motion_s", "long_interference_s", "makespan_s", "remaining",
            "base_wh", "motion_wh")
    rows = [[p, runs[p], *(b[k] for k in keys), 1000.0 * b["motion_wh_per_pick"]] for p, b in by.items()]
    rep.text("### Table 4 and 5 examined: motion against interference, over every Table 3 run\n\n"
             "The paper explains its fewer long picks (Table 4) and its lower energy (Table 5) by less mutual "
             "avoidance. Per pick, over all rounds and both sizes of Table 3 (means of the runs' per-pick means; "
             "interference = pushed aside + every wait cause, from the simulator's trace); energy per run from the "
             "two models of Table 5, and motion energy per pick (tao-ga and tao-ga-coop plan once and leave the "
             "fruits that need a second attempt, so their runs have fewer picks).")
    rep.table("table45_mechanism", ["planner", "runs", "% picks > 10 s", "motion s per pick", "interference s per pick",
                                    "motion s per pick > 10 s", "interference s per pick > 10 s", "mean total s",
                                    "mean remaining", "base model Wh", "motion Wh (motion-visible model)",
                                    "motion mWh per pick"], rows, 2)
    if "ppo-paper" in by and "tao-ga" in by:
        rep.text(_mechanism_text(by))


def _by_stage(by: dict[str, dict[str, float]]) -> str:
    """``"By curriculum stage, ... : fixed-50 X s, ..."`` (the held-out makespan as the curriculum moves on)."""
    if not by:
        return ""
    return ("Held-out static makespan by curriculum stage (mean of the stage's last checkpoints, of those so far): "
            + "; ".join(f"`{k}` {v['last_mean_s']:.1f} s (last {v['last_n']} of {v['checkpoints']})" for k, v in by.items())
            + ".")


def _eval_at(folder: Path, step: int) -> str:
    """``" (held-out static makespan X s ...)"`` from the report's copy of the run's evaluations, or nothing."""
    import csv

    p = folder / "paper_method_eval.csv"
    if not p.is_file():
        return ""
    with p.open(newline="") as fh:
        rows = {int(float(r["step"])): r for r in csv.DictReader(fh)}
    r = rows.get(step)
    return (f" (held-out static makespan {float(r['eval_static_makespan_s']):.1f} s, dynamic "
            f"{float(r['eval_dynamic_makespan_s']):.1f} s at that checkpoint)") if r else ""


def _rp_rp(recs: list[Rec]) -> tuple[int, int, float]:
    runs = [r for r in recs if r.get("rp_rp_s") is not None]
    hit = [r for r in runs if r["rp_rp_s"] > 1e-9]
    return len(hit), len(runs), float(np.mean([r["rp_rp_s"] for r in hit])) if hit else 0.0


def departures(rep: Report, recs: dict[str, list[Rec]]) -> None:
    """Every departure from the paper and every contradiction in it, with measured effects."""
    t2, t3 = recs["table2"], recs["table3"]
    items: list[str] = []
    for n in (25, 50):
        pm, po, ga, gc = (_mean(t2, n, p) for p in ("ppo-paper", "ppo", "tao-ga", "tao-ga-coop"))
        items.append(f"**{n} fruits, Table 2:** paper's method vs tao-ga {_pct(pm, ga)} (paper: "
                     f"{_pct(paper.TABLE2[n]['ppo']['mean'], paper.TABLE2[n]['tao-ga']['mean'])}); harvestplan's "
                     f"policy vs paper's method {_pct(po, pm)}; tao-ga-coop vs tao-ga {_pct(gc, ga)}.")
    gaps = [100.0 * (_mk(r) / r["fitness_s"] - 1.0) for r in t2 if r["job"]["planner"] == "tao-ga"
            and r["job"]["num_fruits"] == 50 and r.get("fitness_s")]
    calc = {(n, p): np.median([r["metrics"]["planning_time_s"] for r in t2 if r["job"]["num_fruits"] == n
                             and r["job"]["planner"] == p] or [np.nan]) for n in (25, 50) for p in ("tao-ga", "tao-ga-coop")}
    hit, tot, mean_rp = _rp_rp(t2 + t3)
    dep = [
        "**The `ppo` row is not the paper's method.** " + method_label("ppo") + ". The paper's method is the "
        "`ppo-paper` row (" + method_label("ppo-paper") + "); its effect is the row difference above.",
        f"**Training budget.** The paper trains 1e8 + 1e6 + 1e8 steps; `ppo-paper` was trained "
        f"{paper_method_steps() or 0:,} steps so far on a shared 2-core machine (curriculum cut to 5e6 / 1e5 / "
        "1.49e7, resumable). Effect: the learning curve and extrapolation above. Table 2's protocol uses one layout "
        "per size; the training section's held-out mean covers 16 layouts never trained on.",
        "**PPO settings the paper does not give** (rollout 2048 transitions per update: 2 env processes x 1024 steps "
        "for the run's first 1.1e6 steps, 16 env copies in one process x 128 since, for speed; batch 512, 5 epochs, "
        "entropy 0.01, reward "
        "scaled by 0.05 before PPO, eq. 12's value clip = the policy's epsilon 0.2 in those scaled units). Not "
        "measured.",
        "**Reward scale.** Eq. 6 has no scale; we charge 0.1 per second of makespan growth, add (not replace) the "
        "+100 / -50 terminal terms (game/reward.py). Not measured.",
        f"**tao-ga's fitness.** Our reading of [32]'s MTSP fitness ignores sibling avoidance and beam pushing: at "
        f"50 fruits its plans run {np.mean(gaps) if gaps else float('nan'):+.1f} % over the fitness it predicts. "
        "`tao-ga-coop` scores plans by [32]'s cooperation rules through the simulator kernel; the rows above give "
        "the effect.",
        f"**Calc times.** Numba GA here, Python on a Ryzen 2600 in the paper. Median tao-ga calc grows "
        f"{calc[(50, 'tao-ga')] / calc[(25, 'tao-ga')]:.2f}x from 25 to 50 fruits, tao-ga-coop "
        f"{calc[(50, 'tao-ga-coop')] / calc[(25, 'tao-ga-coop')]:.2f}x (it always runs [32]'s 500 iterations, "
        "and its simulator fitness costs more per fruit; tao-ga finishes its 500 well inside a second); the paper's "
        "13.1 / 6.3 = 2.08x. Measured with two jobs in parallel on a machine shared with other jobs.",
        "**Decoding.** The paper does not say whether its tests sample the policy's actions; `ppo-paper` takes "
        "the argmax (deterministic, so its five runs repeat: variance 0), `ppo-paper-sampled` samples (seed = run). "
        f"Effect on Table 2's mean, sampled vs argmax: {_pct(_mean(t2, 25, 'ppo-paper-sampled'), _mean(t2, 25, 'ppo-paper'))}"
        f" (25 fruits), {_pct(_mean(t2, 50, 'ppo-paper-sampled'), _mean(t2, 50, 'ppo-paper'))} (50).",
        "**Anytime planners stop on work.** best, cpsat and best-replan (ours, not the paper's) stop at the suite's "
        "evaluation budget (the demo's), so their rows are the same on any machine and under any load; their calc "
        "times are what that work took on the machine of the run.",
        "**Robot and scenes.** Geometry, accelerations and the fruit generator are assumptions (docs/model.md); "
        "absolute seconds differ (ours are 40-50 % shorter), so compare ratios.",
        "**Energy.** Both models are assumptions; the paper measured its robot (Table 5 above).",
        f"**Fig. 3's (RP, RP).** The paper says two arms of a group never retract/place at once. In our simulator "
        f"it occurs in {hit} of {tot} Table 2/3 runs (mean {mean_rp:.1f} s per run where it occurs): one arm's RP "
        "needs only its own y axis and the gripper, so nothing in the kinematics forbids it (docs/model.md).",
    ]
    p25 = paper.TABLE2[25]
    p50 = paper.TABLE2[50]
    long = {p: sum(t[1] > 10 for t in paper.TABLE4[p]) for p in ("tao-ga", "ppo")}
    contra = [
        f"**Abstract vs Table 2.** The abstract (and Sec. 4.2.1's text) says PPO cut execution time by 10.7 % and "
        f"3.1 %; Table 2's means give {100 * (1 - p25['ppo']['mean'] / p25['tao-ga']['mean']):.1f} % and "
        f"{100 * (1 - p50['ppo']['mean'] / p50['tao-ga']['mean']):.1f} % (25, 50 fruits).",
        f"**Table 4 text vs table.** The text counts 13 ([32]) and 6 (ours) picks over 10 s; the table lists "
        f"{long['tao-ga']} and {long['ppo']}. The text says ours cut the total time by 48.2 s; Table 3's round II "
        f"has ours {paper.TABLE3[25]['ppo'][1][0] - paper.TABLE3[25]['tao-ga'][1][0]:+.1f} s longer, and Sec. "
        "4.2.3 says ours 'generally requires a longer working time'.",
        f"**Table 4's attempts.** The text says ours 'increased attempts to pick fruits by two'; the table "
        f"lists {len(paper.TABLE4['ppo']) - len(paper.TABLE4['tao-ga'])} repeats ({len(paper.TABLE4['ppo'])} "
        f"attempts against {len(paper.TABLE4['tao-ga'])}), which Table 3's round II average (185.2 s / 29 = 6.4 s) "
        "confirms.",
        "**Table 3 caption vs text.** The caption says 'different layouts', the text 'tested three times on each "
        "layout'. We follow the text (one layout, three failure draws).",
        "**Random rows' variance.** Five runs with Table 2's max, min and mean have a population variance of at "
        f"least {_min_var(p25['random']):.0f} (25) and {_min_var(p50['random']):.0f} (50); the paper gives 581.6 and "
        "1536.5, so those rows used more runs or another statistic. The other rows fit either variance.",
        "**Table 4's caption** says 'real-world environment test', the text 'second round of 25 targets' of the "
        "simulated Table 3.",
    ]
    rep.text("## Departures from the paper, and where the paper contradicts itself\n\n### Effects measured here\n\n"
             + "\n".join(f"- {i}" for i in items) + "\n\n### Departures\n\n" + "\n".join(f"- {d}" for d in dep)
             + "\n\n### The paper's contradictions\n\n" + "\n".join(f"- {c}" for c in contra))


def _min_var(row: paper.Table2Row) -> float:
    """Smallest population variance five values with ``row``'s max, min and mean can have."""
    mx, mn, mean = row["max"], row["min"], row["mean"]
    mid = (5 * mean - mx - mn) / 3
    return ((mx - mean) ** 2 + (mn - mean) ** 2 + 3 * (mid - mean) ** 2) / 5
