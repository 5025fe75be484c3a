"""The paper's method's training run: its learning curve (Fig. 5), speed and extrapolation.

    python -m harvestplan.experiments.paper_method /work/runs/paper-method docs/results

reads a run folder of ``harvestplan train --preset paper-method`` (``tb/*/progress*.csv``:
training episodes, one row per PPO rollout; ``eval.csv``: greedy decoding on held-out
layouts at every checkpoint) and writes ``paper_method_curve.png`` (episode return and
episode makespan and length against env steps, as Fig. 5; held-out makespan against steps
with the fitted extrapolation), ``paper_method_eval.csv`` and ``paper_method_curve.json``
(steps trained, steps/s, fits and their predictions at the paper's 2e8 steps).

Two fits of the held-out static makespan ``M`` against env steps ``s`` (stage-1 points,
trained on one fixed layout, are included: the paper's curriculum starts there):

* saturating power law ``M = a + b * s**-c`` (``scipy.optimize.curve_fit``);
* log-linear ``M = p + q * log10(s)`` (the optimistic one: it never saturates).
"""

from __future__ import annotations

import csv
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.util.files import atomic_write_text

PAPER_STEPS = 2.01e8  # Sec. 4.1.2: 1e8 + 1e6 + 1e8


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _num(v: str | None) -> float:
    try:
        return float(v) if v not in (None, "") else math.nan
    except ValueError:
        return math.nan


def load_progress(run_dir: Path) -> dict[str, np.ndarray]:
    """Training rows of every run segment (resumes included), sorted by env step, one per step."""
    rows: dict[int, dict[str, str]] = {}
    segments = [seg for seg in (_rows(p) for p in run_dir.glob("tb/*/progress*.csv")) if seg]
    segments.sort(key=lambda seg: _num(seg[0].get("time/total_timesteps")))
    for k, seg in enumerate(segments):
        # a resume restarts from the last checkpoint: rows past it in the earlier segment were lost with it
        end = _num(segments[k + 1][0].get("time/total_timesteps")) if k + 1 < len(segments) else math.inf
        for r in seg:
            if _num(r.get("time/total_timesteps")) < end:
                rows[int(_num(r.get("time/total_timesteps")))] = r
    steps = np.array(sorted(rows), dtype=float)
    keys = ("charts/episode_return", "charts/makespan_s", "charts/episode_length", "charts/steps_per_s", "charts/stage")
    out = {"steps": steps}
    for key in keys:
        out[key.split("/")[1]] = np.array([_num(rows[int(s)].get(key)) for s in steps])
    # wall time: each segment's elapsed seconds, added up
    out["wall_s"] = np.array([sum(max(_num(r.get("time/time_elapsed")) for r in seg if r.get("time/time_elapsed"))
                                  for seg in segments if seg)])
    return out


def segment_rates(run_dir: Path) -> list[dict[str, float]]:
    """Per run segment (one per start or resume, oldest first): its first and last step, its wall steps/s."""
    out = []
    for p in run_dir.glob("tb/*/progress*.csv"):
        seg = [r for r in _rows(p) if r.get("time/total_timesteps")]
        if not seg:
            continue
        first, last = int(_num(seg[0]["time/total_timesteps"])), int(_num(seg[-1]["time/total_timesteps"]))
        out.append({"first_step": first, "last_step": last, "steps_per_s": _num(seg[-1].get("charts/steps_per_s"))})
    return sorted(out, key=lambda d: d["first_step"])


def run_layout(run_dir: Path) -> dict[str, Any]:
    """The run's current env layout from its ``config.toml`` (empty when it has none)."""
    import tomllib

    p = run_dir / "config.toml"
    if not p.is_file():
        return {}
    cfg = tomllib.loads(p.read_text(encoding="utf-8"))
    ppo = cfg.get("ppo", {})
    return {"vec_env": cfg.get("vec_env", ""), "n_envs": ppo.get("n_envs"), "n_steps": ppo.get("n_steps"),
            "batch_size": ppo.get("batch_size"), "n_epochs": ppo.get("n_epochs"),
            "stages": [(st.get("name", ""), int(st.get("steps", 0))) for st in cfg.get("stages", [])]}


def stage_at(layout: dict[str, Any], step: int) -> str:
    """Name of the curriculum stage the run is in at ``step`` (past the last: the last's name)."""
    end = 0
    for name, steps in layout.get("stages", []):
        end += steps
        if step < end:
            return str(name)
    return str(layout["stages"][-1][0]) if layout.get("stages") else ""


def evals_by_stage(layout: dict[str, Any], ev: dict[str, np.ndarray], last: int = 5) -> dict[str, dict[str, float]]:
    """Per curriculum stage: its checkpoints' count and the mean held-out static makespan of its last ``last``."""
    out, lo = {}, 0
    for name, steps in layout.get("stages", []):
        hi = lo + steps
        m = ev["eval_static_makespan_s"][(ev["steps"] > lo) & (ev["steps"] <= hi)]
        if len(m):
            out[str(name)] = {"checkpoints": int(len(m)), "last_mean_s": float(np.mean(m[-last:])),
                              "last_n": int(min(last, len(m)))}
        lo = hi
    return out


def load_evals(run_dir: Path) -> dict[str, np.ndarray]:
    """``eval.csv`` as arrays (the last row per step wins)."""
    by = {int(_num(r["step"])): r for r in _rows(run_dir / "eval.csv")}
    steps = np.array(sorted(by), dtype=float)
    return {"steps": steps, **{k: np.array([_num(by[int(s)][k]) for s in steps])
                               for k in ("eval_static_makespan_s", "eval_dynamic_makespan_s", "eval_dynamic_remaining")}}


def fit_curves(steps: np.ndarray, makespan: np.ndarray, at: tuple[float, ...] = (1e7, PAPER_STEPS)) -> dict[str, Any]:
    """The two fits (module docstring) and their predictions at ``at`` steps."""
    from scipy.optimize import OptimizeWarning, curve_fit

    ok = (steps > 0) & np.isfinite(makespan)
    s, m = steps[ok], makespan[ok]
    out: dict[str, Any] = {"points": int(ok.sum())}
    if ok.sum() < 3:
        return out
    q, p = np.polyfit(np.log10(s), m, 1)
    out["loglinear"] = {"p": float(p), "q_per_decade": float(q), **{f"at_{a:.3g}": float(p + q * np.log10(a)) for a in at}}
    try:
        with warnings.catch_warnings():  # a flat curve leaves the covariance undefined; the fit itself is fine
            warnings.simplefilter("ignore", OptimizeWarning)
            (a, b, c), _ = curve_fit(lambda x, a, b, c: a + b * (x / 1e6) ** -c, s, m, p0=(m.min() * 0.9, m.max() - m.min() + 1, 0.5),
                                     bounds=([0, 0, 0], [np.inf, np.inf, 3]), maxfev=20_000)
        out["power"] = {"a_s": float(a), "b_s": float(b), "c": float(c),
                        **{f"at_{x:.3g}": float(a + b * (x / 1e6) ** -c) for x in at}}
    except (RuntimeError, ValueError) as exc:
        out["power"] = {"error": str(exc)}
    return out


def reference_makespans(eval_seed: int = 900_000, per_size: int = 8) -> dict[str, float]:
    """Mean static makespan of tao-ga and greedy on the run's held-out evaluation scenes (the same seeds)."""
    from harvestplan.learning.curriculum import held_out_scenes
    from harvestplan.planners.registry import get_planner
    from harvestplan.robot.io import paper_robot

    robot = paper_robot()
    scenes = [sc for n in (25, 50) for sc in held_out_scenes(robot, n, per_size, first_seed=eval_seed)]
    return {p: float(np.mean([get_planner(p).solve(robot, sc, seed=0).result.makespan_s for sc in scenes]))
            for p in ("tao-ga", "greedy")}


def steps_to_reach(fits: dict[str, Any], target_s: float) -> float | None:
    """Env steps at which the log-linear fit reaches ``target_s`` (None when it never does)."""
    ll = fits.get("loglinear")
    if not ll or ll["q_per_decade"] >= 0:
        return None
    return float(10 ** ((target_s - ll["p"]) / ll["q_per_decade"]))


def plot_curve(prog: dict[str, np.ndarray], ev: dict[str, np.ndarray], fits: dict[str, Any], out_png: Path,
               refs: dict[str, float] | None = None) -> Path:
    """Fig. 5's two curves and the held-out makespan with the fits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    s = prog["steps"]
    ax[0].plot(s, prog["episode_return"], lw=0.8)
    ax[0].set(title="training episodes: return (Fig. 5 rewards)", xlabel="env steps", ylabel="episode return")
    ax[1].plot(s, prog["makespan_s"], lw=0.8, label="makespan s")
    ax[1].plot(s, prog["episode_length"], lw=0.8, label="steps per episode")
    ax[1].set(title="training episodes: makespan, length (Fig. 5 steps)", xlabel="env steps")
    ax[1].legend(fontsize=8)
    for stage_end in np.flatnonzero(np.diff(prog["stage"]) > 0):
        for a in ax[:2]:
            a.axvline(s[stage_end], color="grey", ls=":", lw=0.8)
    es = ev["steps"]
    ax[2].semilogx(es, ev["eval_static_makespan_s"], "o", ms=3, label="held-out static makespan")
    grid = np.logspace(np.log10(max(es.min(), 1e4)), np.log10(PAPER_STEPS), 100)
    if "loglinear" in fits:
        f = fits["loglinear"]
        ax[2].semilogx(grid, f["p"] + f["q_per_decade"] * np.log10(grid), "--", label="log-linear fit")
    if "power" in fits and "a_s" in fits["power"]:
        f = fits["power"]
        ax[2].semilogx(grid, f["a_s"] + f["b_s"] * (grid / 1e6) ** -f["c"], "-.", label="power-law fit")
    for (name, val), col in zip((refs or {}).items(), ("tab:red", "tab:green")):
        ax[2].axhline(val, color=col, lw=0.8, ls=":", label=f"{name} on the same scenes")
    ax[2].axvline(1e7, color="grey", lw=0.8, ls="--", label="1e7 steps (this project's goal)")
    ax[2].axvline(PAPER_STEPS, color="k", lw=0.8, label="2.01e8 steps (the paper's)")
    ax[2].set(title="held-out makespan vs steps, extrapolated to 2e8", xlabel="env steps (log)", ylabel="s")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def summarise(run_dir: str | Path, out_dir: str | Path) -> dict[str, Any]:
    """Write the curve PNG, the evaluations CSV and the summary JSON; return the summary."""
    run = Path(run_dir)
    prog, ev = load_progress(run), load_evals(run)
    fits = fit_curves(ev["steps"], ev["eval_static_makespan_s"])
    first = prog["stage"] == np.nanmin(prog["stage"]) if len(prog["stage"]) else np.zeros(0, bool)
    train_fit = fit_curves(prog["steps"][first], prog["makespan_s"][first])  # stage 1's episodes: its one fixed layout
    out = Path(out_dir)
    old = out / "paper_method_curve.json"
    refs = json.loads(old.read_text())["reference_makespan_s"] if old.exists() else reference_makespans()
    wall = float(prog["wall_s"].sum())
    summary: dict[str, Any] = {"run_dir": str(run), "steps": int(prog["steps"].max()) if len(prog["steps"]) else 0,
               "wall_s": wall, "steps_per_s": float(prog["steps"].max() / wall) if wall > 0 else None,
               "last_eval": {k: float(v[-1]) for k, v in ev.items()} if len(ev["steps"]) else {},
               "best_eval_static_makespan_s": float(np.nanmin(ev["eval_static_makespan_s"])) if len(ev["steps"]) else None,
               "fits": fits, "training_episode_fits": train_fit, "reference_makespan_s": refs,
               "steps_to_reach_loglinear": {k: steps_to_reach(fits, v) for k, v in refs.items()}}
    segs = segment_rates(run)
    rate = segs[-1]["steps_per_s"] if segs else math.nan
    if segs:  # where the run stands: its newest segment's last row (an earlier segment may have run past it)
        summary["steps"] = int(segs[-1]["last_step"])
    layout = run_layout(run)
    summary.update(segments=segs, layout=layout, stage=stage_at(layout, summary["steps"]), last_segment_steps_per_s=rate,
                   held_out_by_stage=evals_by_stage(layout, ev),
                   hours_to_1e7_at_last_rate=max(1e7 - summary["steps"], 0) / rate / 3600 if rate and rate > 0 else None)
    out.mkdir(parents=True, exist_ok=True)
    plot_curve(prog, ev, fits, out / "paper_method_curve.png", refs)
    lines = ["step,eval_static_makespan_s,eval_dynamic_makespan_s,eval_dynamic_remaining"]
    lines += [f"{int(s)},{a:.2f},{b:.2f},{c:.3f}" for s, a, b, c in zip(ev["steps"], ev["eval_static_makespan_s"],
                                                                         ev["eval_dynamic_makespan_s"], ev["eval_dynamic_remaining"])]
    atomic_write_text(out / "paper_method_eval.csv", "\n".join(lines) + "\n")
    atomic_write_text(out / "paper_method_curve.json", json.dumps(summary, indent=1) + "\n")
    return summary


def _copy_checkpoint(run_dir: Path, which: str, tmp: Path) -> Path:
    """Copy a checkpoint of a (possibly running) run to ``tmp``: ``last``, ``best`` or an env step."""
    import shutil

    from harvestplan.errors import PolicyFileError
    from harvestplan.learning.policy_io import load_policy_file

    ck = run_dir / "checkpoints"
    src = ck / which if which in ("last", "best") else ck / f"step_{int(which):010d}"
    for _ in range(5):  # the trainer may replace ``last`` between the two copies: the checksums tell
        for suf in (".json", ".safetensors"):
            if not src.with_suffix(suf).is_file():
                have = sorted(p.stem for p in ck.glob("step_*.json"))
                raise PolicyFileError(f"no checkpoint {src.name} in {ck}; use last, best or one of "
                                      f"{', '.join(str(int(h[5:])) for h in have) or 'none'}")
            shutil.copyfile(src.with_suffix(suf), (tmp / "ck").with_suffix(suf))
        try:
            load_policy_file(tmp / "ck")
            return tmp / "ck"
        except PolicyFileError:
            continue
    raise PolicyFileError(f"{src} kept changing while it was copied; try again or name a step snapshot")


def ship_checkpoint(run_dir: str | Path, which: str = "last", dst_stem: str | Path | None = None) -> tuple[Path, int]:
    """Ship a checkpoint of the run, weights only, as the ``ppo-paper`` policy; returns (stem, env steps).

    ``which``: ``last``, ``best`` or an env step with a snapshot (``step_<N>`` in the run's
    checkpoints). The run's own files are only read (copied first), so a running training is
    not disturbed.
    """
    import tempfile

    from harvestplan.learning.game_obs import paper_method_policy_path
    from harvestplan.learning.policy_files import build_policy
    from harvestplan.learning.policy_io import load_policy_file, load_state_into, save_policy

    with tempfile.TemporaryDirectory() as tmp:
        pf = load_policy_file(_copy_checkpoint(Path(run_dir), which, Path(tmp)))
    module = build_policy(pf.meta)
    load_state_into(module, pf)
    meta = {k: v for k, v in pf.meta.items() if k != "optimizer"}
    stem = save_policy(paper_method_policy_path() if dst_stem is None else dst_stem, module, meta, None)
    return stem, int(pf.step)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command line: everything in the report that depends on the run, in one command.

    ``python -m harvestplan.experiments.paper_method RUN REPORT [--ship STEP] [--reproduce]``: the
    curve, its CSV and JSON; with ``--ship`` the chosen checkpoint becomes the ``ppo-paper``
    policy; with ``--reproduce`` the report is re-rendered (``harvestplan reproduce``'s suite,
    running again only the ``ppo-paper`` jobs when a checkpoint was shipped, every other job
    from the folder's cache).
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m harvestplan.experiments.paper_method", description=(main.__doc__ or "").splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="folder of a `harvestplan train --preset paper-method` run")
    ap.add_argument("report_dir", type=Path, help="report folder (docs/results)")
    ap.add_argument("--ship", metavar="STEP", help="ship this checkpoint as ppo-paper: last, best or an env step with a snapshot")
    ap.add_argument("--reproduce", action="store_true", help="re-render report.md (reruns ppo-paper jobs after --ship)")
    ap.add_argument("--workers", type=int, default=None, help="parallel processes for --reproduce (default: all cores)")
    a = ap.parse_args(argv)
    if not (a.run_dir / "eval.csv").is_file():
        ap.error(f"{a.run_dir} has no eval.csv: give the folder of a `harvestplan train --preset paper-method` run")
    out: dict[str, Any] = {"summary": summarise(a.run_dir, a.report_dir)}
    if a.ship:
        stem, step = ship_checkpoint(a.run_dir, a.ship)
        out["shipped"] = {"policy": str(stem), "step": step}
    if a.reproduce:
        from harvestplan.experiments.reproduce import reproduce
        from harvestplan.experiments.suite import SuiteConfig

        cmd = "python -m harvestplan.experiments.paper_method " + " ".join(argv if argv is not None else sys.argv[1:])
        rerun = ("ppo-paper", "ppo-paper-sampled") if a.ship else ()
        out["report"] = str(reproduce(a.report_dir, SuiteConfig.full(), workers=a.workers, command=cmd, rerun=rerun))
    return out


if __name__ == "__main__":
    try:
        print(json.dumps(main(), indent=1))
    except (OSError, ValueError) as exc:  # project errors are ValueErrors: one line, exit 2
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
