"""The per-pair table of stop-and-go against continuous motion, written from a row sweep's cache.

``python -m harvestplan.experiments.rows_report OUT [--write DOC]`` reads ``OUT/jobs.jsonl``
(``harvestplan sweep``'s resume cache), pairs every stop-and-go job with its continuous twin
(speed-profile chooser :data:`~harvestplan.experiments.rows.PROFILE_CHOOSER`, and the previous
chooser's record, :data:`PREVIOUS_CHOOSER`, where the cache still holds it), and prints a Markdown table with a summary line; with
``--write`` it replaces the text between ``<!-- pairs:begin -->`` and ``<!-- pairs:end -->``
in ``DOC`` (atomically), and the main table (:func:`main_markdown`: every design, density and
layout, both modes) between ``<!-- main:begin -->`` and ``<!-- main:end -->`` where the page has
them, so the page's tables are the sweep's output, not typed in.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.jobs import _read_cache
from harvestplan.experiments.rows import PROFILE_CHOOSER, mode_comparison
from harvestplan.util.files import atomic_write_text

BEGIN, END = "<!-- pairs:begin -->", "<!-- pairs:end -->"
MAIN_BEGIN, MAIN_END = "<!-- main:begin -->", "<!-- main:end -->"
PREVIOUS_CHOOSER = PROFILE_CHOOSER - 1  # the column beside today's chooser (session 6's chooser 3)
PREVIOUS = f"chooser {PREVIOUS_CHOOSER} (session {PREVIOUS_CHOOSER + 3})"  # chooser k came with session k + 3
AT_1 = "clocked"  # the family whose first candidate the last column shows (rows/clocked_replay.py)
MAIN_HEADER = ("| design | arms | fruit/m | layout | stop-and-go fruit/s | picked (of reachable) | arm util. "
               "| continuous, planned profile: fruit/s | picked (of reachable) | arm util. | mean speed mm/s "
               f"| {PREVIOUS}: fruit/s, of reachable | one speed (session 3): fruit/s, of reachable |")
HEADER = ("| design | fruit/m | layout | stop-and-go fruit/s | share | rule | planned profile | mean mm/s (range) "
          "| at top speed: travel, time | fruit/s | share | planned / stop-and-go | best at that share / stop-and-go "
          f"| {PREVIOUS} at that share | {AT_1} at scale 1: share, over stop-and-go |")


def _pair_key(row: dict[str, Any]) -> tuple[str, float, int]:
    return str(row["design"]), float(row["density_per_m"]), int(row["layout_seed"])


def _chooser(rec: dict[str, Any]) -> int:
    return int(rec["job"].get("profile_chooser", 1))


def pair_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One dict per stop-and-go job with a twin of today's chooser: the comparison row, the twin's profile and the previous chooser's match."""
    sg = [r for r in records if r["job"]["mode"] == "stop-and-go" and "metrics" in r]
    prof = [r for r in records if r["job"]["mode"] == "continuous" and r["job"].get("speed_plan") == "profile" and "metrics" in r]
    prev = [r for r in prof if _chooser(r) == PREVIOUS_CHOOSER]
    today = {_key(r) for r in prof if _chooser(r) == PROFILE_CHOOSER}
    new = [r for r in prof if _chooser(r) == PROFILE_CHOOSER] + [r for r in prev if _key(r) not in today]  # not rerun yet
    old = {_pair_key(m): m for m in mode_comparison(sg + prev)}
    twins = {(r["job"]["design"], float(r["job"]["fruits_per_m"]), int(r["job"]["layout_seed"])): r for r in new}
    sg_rule = {(r["job"]["design"], float(r["job"]["fruits_per_m"]), int(r["job"]["layout_seed"])): r["rule"] for r in sg}
    out = []
    for m in mode_comparison(sg + new):
        k = _pair_key(m)
        out.append({**m, "twin": twins[k], "sg_rule": sg_rule[k], "old": old.get(k)})
    return sorted(out, key=lambda r: (r["num_arms"], r["design"], r["density_per_m"], r["layout_seed"]))


def _ratio(row: dict[str, Any]) -> float | None:
    """The fastest candidate reaching stop-and-go's share over stop-and-go (None: no candidate reaches it)."""
    return None if row.get("matched_over_sg") in ("", None) else float(row["matched_over_sg"])


def _dash(rec: dict[str, Any]) -> str:
    """Share of the run's travel and time at the top speed (the dashes of a dwell or release profile)."""
    prof, j = rec["rule"].get("profile"), rec["job"]
    if not prof:
        return "-"
    total_s = float(rec["metrics"]["total_time_s"])
    t, v = np.asarray(prof["start_s"]), np.asarray(prof["speeds_mps"])
    dur = np.clip(np.diff(np.append(t, max(total_s, t[-1]))), 0.0, None)
    top = v >= 0.999 * min(0.95 * j["v_x_mps"], j["platform_v_mps"])
    travel = dur * v
    return f"{100 * travel[top].sum() / max(travel.sum(), 1e-12):.0f} %, {100 * dur[top].sum() / max(dur.sum(), 1e-12):.1f} %"


def _fmt(x: float | None, missing: str) -> str:
    return missing if x is None else (f"**{x:.3f}**" if x < 1.0 else f"{x:.3f}")


def _line(r: dict[str, Any]) -> str:
    tw, rule = r["twin"], r["twin"]["rule"]
    prof = f"{rule['family']}" + (f", creep {rule['crawl_fraction']:g} step" if rule["family"] == "dwell" else "")
    prof += f", scale {rule['scale']:.3f}" + ("" if _chooser(tw) == PROFILE_CHOOSER else f" (chooser {_chooser(tw)}: not rerun)")
    step, cap = r["sg_rule"]["step_fraction"], r["sg_rule"]["dwell_cap_s"]
    sgr = f"step {step:g}, " + ("no cap" if cap == float("inf") else f"cap {cap:.0f} s")
    planned = None if r.get("c_over_sg") in ("", None) else float(r["c_over_sg"])
    old = r["old"]
    olds = _fmt(float(old["matched_over_sg"]), "") if old and old["matched_over_sg"] != "" else ("none reaches it" if old else "-")
    m = tw["metrics"]
    return (f"| {r['design']} | {r['density_per_m']:g} | {r['layout_seed']} | {r['sg_fruit_per_s']:.3f} | "
            f"{100 * r['sg_share_of_reachable']:.1f} % | {sgr} | {prof} | {1000 * rule['speed_mps']:.2f} "
            f"({1000 * rule['profile_min_mps']:.3g}-{1000 * rule['profile_max_mps']:.3g}) | {_dash(tw)} | "
            f"{m['fruit_per_s']:.3f} | {100 * m['share_of_reachable']:.1f} % | {_fmt(planned, 'share below')} | "
            f"{_fmt(_ratio(r), 'none reaches it')} | {olds} | {_first_of(r)} |")


def _first_of(r: dict[str, Any], family: str = AT_1) -> str:
    """The first candidate (scale 1) of ``family``: for the clocked family stop-and-go's plan replayed on its clock,
    leaving each stop at its last grasp, before any round of holding stops longer: share, fruit/s ratio."""
    at1 = [c for c in r["twin"].get("candidates", []) if c.get("family") == family and abs(c.get("scale", 0.0) - 1.0) < 1e-9]
    if not at1:
        return "-"
    c = at1[0]
    return f"{100 * c['share_of_reachable']:.1f} %, {c['fruit_per_s'] / r['sg_fruit_per_s']:.3f}"


def pairs_markdown(records: list[dict[str, Any]]) -> str:
    """The table (:data:`HEADER`) and a summary line of the ratios."""
    rows = pair_rows(records)
    lines = [HEADER, "|" + "---|" * (HEADER.count("|") - 1)]
    lines += [_line(r) for r in rows]
    ratios = np.array([x for x in (_ratio(r) for r in rows) if x is not None])
    high = np.array([x for r in rows if (x := _ratio(r)) is not None and r["sg_share_of_reachable"] >= 0.95])
    unmatched = sum(1 for r in rows if _ratio(r) is None)
    n_today = sum(1 for r in rows if _chooser(r["twin"]) == PROFILE_CHOOSER)
    if ratios.size:
        lines += ["", f"{len(rows)} pairs ({n_today} with chooser {PROFILE_CHOOSER}, {len(rows) - n_today} with chooser "
                      f"{PREVIOUS_CHOOSER}'s runs, not rerun yet); continuous over stop-and-go at stop-and-go's share: mean {ratios.mean():.3f}, "
                      f"{ratios.min():.3f}-{ratios.max():.3f}, {int((ratios >= 1.0).sum())} of {ratios.size} at least 1.0"
                      + (f"; where stop-and-go picks at least 95 %: mean {high.mean():.3f} over {high.size} pairs, "
                         f"min {high.min():.3f}" if high.size else "") + f"; {unmatched} pairs with no candidate at that share."]
    return "\n".join(lines)


def _key(rec: dict[str, Any]) -> tuple[str, float, int]:
    j = rec["job"]
    return str(j["design"]), float(j["fruits_per_m"]), int(j["layout_seed"])


def _share(m: dict[str, Any]) -> str:
    return f"{100 * m['share_picked']:.1f} % ({100 * m['share_of_reachable']:.1f} %)"


def main_markdown(records: list[dict[str, Any]]) -> str:
    """Every design, density and layout of the main sweep: both modes, and the older continuous runs beside them."""
    done = [r for r in records if "metrics" in r and r["job"]["v_x_mps"] == 0.25 and r["job"]["v_y_mps"] == 0.1]
    sg = {_key(r): r for r in done if r["job"]["mode"] == "stop-and-go"}
    cont = [r for r in done if r["job"]["mode"] == "continuous"]
    old = {_key(r): r for r in cont if r["job"].get("speed_plan") == "profile" and _chooser(r) == PREVIOUS_CHOOSER}
    new = {**old, **{_key(r): r for r in cont if r["job"].get("speed_plan") == "profile" and _chooser(r) == PROFILE_CHOOSER}}
    one = {_key(r): r for r in cont if r["job"].get("speed_plan", "constant") == "constant"}
    lines = [MAIN_HEADER, "|" + "---|" * (MAIN_HEADER.count("|") - 1)]
    for k in sorted(sg, key=lambda k: (sg[k]["num_arms"], k)):
        m, c = sg[k]["metrics"], new.get(k)
        mark = "" if c is None or _chooser(c) == PROFILE_CHOOSER else f" (chooser {_chooser(c)})"
        cs = (f"{c['metrics']['fruit_per_s']:.3f}{mark} | {_share(c['metrics'])} | {100 * c['metrics']['arm_utilisation']:.0f} % | "
              f"{1000 * c['rule']['speed_mps']:.2f}") if c else "not run | - | - | -"

        def short(r: dict[str, Any] | None) -> str:
            return f"{r['metrics']['fruit_per_s']:.3f}, {100 * r['metrics']['share_of_reachable']:.1f} %" if r else "-"

        lines.append(f"| {k[0]} | {sg[k]['num_arms']} | {k[1]:g} | {k[2]} | {m['fruit_per_s']:.3f} | {_share(m)} | "
                     f"{100 * m['arm_utilisation']:.0f} % | {cs} | {short(old.get(k))} | {short(one.get(k))} |")
    return "\n".join(lines)


def write_between_markers(doc: Path, text: str, begin: str = BEGIN, end: str = END) -> None:
    """Replace what lies between ``begin`` and ``end`` in ``doc`` with ``text`` (atomically)."""
    old = doc.read_text()
    if begin not in old or end not in old:
        raise HarvestPlanError(f"{doc} has no {begin} ... {end} markers; add them where the table goes")
    new = re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: f"{begin}\n{text}\n{end}", old, count=1, flags=re.S)
    atomic_write_text(doc, new)


def main(argv: list[str] | None = None) -> str:
    """Command line: print the table of ``OUT/jobs.jsonl`` (and write it into ``--write DOC``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the sweep's folder (with jobs.jsonl)")
    ap.add_argument("--write", type=Path, default=None, help="a Markdown page with the table's markers")
    a = ap.parse_args(argv)
    cache = a.out / "jobs.jsonl"
    if not cache.exists():
        raise SystemExit(f"error: {cache} does not exist; run harvestplan sweep --out {a.out} first")
    records = list(_read_cache(cache).values())
    text = pairs_markdown(records)
    if a.write is not None:
        write_between_markers(a.write, text)
        if MAIN_BEGIN in a.write.read_text():
            write_between_markers(a.write, main_markdown(records), MAIN_BEGIN, MAIN_END)
    return text


if __name__ == "__main__":
    print(main())  # noqa: T201 - a script's output
