"""The per-pair table of stop-and-go against continuous motion, written from a row sweep's cache.

``python -m harvestplan.experiments.rows_report OUT [--write DOC]`` reads ``OUT/jobs.jsonl``
(``harvestplan sweep``'s resume cache), pairs every stop-and-go job with its continuous twin
(speed-profile chooser :data:`~harvestplan.experiments.rows.PROFILE_CHOOSER`, and chooser 1's
record where the cache still holds it), and prints a Markdown table with a summary line; with
``--write`` it replaces the text between ``<!-- pairs:begin -->`` and ``<!-- pairs:end -->``
in ``DOC`` (atomically), so the page's table is the sweep's output, not typed in.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.jobs import _read_cache
from harvestplan.experiments.rows import PROFILE_CHOOSER, SLOW_MPS, mode_comparison
from harvestplan.util.files import atomic_write_text

BEGIN, END = "<!-- pairs:begin -->", "<!-- pairs:end -->"
HEADER = ("| design | fruit/m | layout | stop-and-go fruit/s | share | rule | continuous: profile | mean mm/s (range) "
          "| time creeping | fruit/s | share | over stop-and-go | chooser 1 (session 4) at that share |")


def _pair_key(row: dict[str, Any]) -> tuple[str, float, int]:
    return str(row["design"]), float(row["density_per_m"]), int(row["layout_seed"])


def _chooser(rec: dict[str, Any]) -> int:
    return int(rec["job"].get("profile_chooser", 1))


def pair_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One dict per stop-and-go job with a chooser-2 twin: the comparison row plus the twin's profile and chooser 1's match."""
    sg = [r for r in records if r["job"]["mode"] == "stop-and-go" and "metrics" in r]
    prof = [r for r in records if r["job"]["mode"] == "continuous" and r["job"].get("speed_plan") == "profile" and "metrics" in r]
    new = [r for r in prof if _chooser(r) == PROFILE_CHOOSER]
    old = {_pair_key(m): m for m in mode_comparison(sg + [r for r in prof if _chooser(r) == 1])}
    twins = {(r["job"]["design"], float(r["job"]["fruits_per_m"]), int(r["job"]["layout_seed"])): r for r in new}
    sg_rule = {(r["job"]["design"], float(r["job"]["fruits_per_m"]), int(r["job"]["layout_seed"])): r["rule"] for r in sg}
    out = []
    for m in mode_comparison(sg + new):
        k = _pair_key(m)
        out.append({**m, "twin": twins[k], "sg_rule": sg_rule[k], "old": old.get(k)})
    return sorted(out, key=lambda r: (r["num_arms"], r["design"], r["density_per_m"], r["layout_seed"]))


def _ratio(row: dict[str, Any]) -> float | None:
    """The planned run over stop-and-go at stop-and-go's share (else the matched candidate's; None: no match)."""
    for key in ("c_over_sg", "matched_over_sg"):
        if row.get(key) not in ("", None):
            return float(row[key])
    return None


def _line(r: dict[str, Any]) -> str:
    tw, rule = r["twin"], r["twin"]["rule"]
    prof = f"{rule['family']}" + (f", creep {rule['crawl_fraction']:g} step" if rule["family"] == "dwell" else "")
    prof += f", scale {rule['scale']:.3f}"
    step, cap = r["sg_rule"]["step_fraction"], r["sg_rule"]["dwell_cap_s"]
    sgr = f"step {step:g}, " + ("no cap" if cap == float("inf") else f"cap {cap:.0f} s")
    ratio = _ratio(r)
    how = "" if r.get("c_over_sg") not in ("", None) else " (candidate)"
    old = r["old"]
    olds = f"{float(old['matched_over_sg']):.3f}" if old and old["matched_over_sg"] != "" else ("none reaches it" if old else "-")
    m = tw["metrics"]
    return (f"| {r['design']} | {r['density_per_m']:g} | {r['layout_seed']} | {r['sg_fruit_per_s']:.3f} | "
            f"{100 * r['sg_share_of_reachable']:.1f} % | {sgr} | {prof} | {1000 * rule['speed_mps']:.2f} "
            f"({1000 * rule['profile_min_mps']:.3g}-{1000 * rule['profile_max_mps']:.3g}) | "
            f"{100 * rule['slow_time_share']:.0f} % | {m['fruit_per_s']:.3f} | {100 * m['share_of_reachable']:.1f} % | "
            + (f"**{ratio:.3f}**{how}" if ratio is not None and ratio < 1 else f"{ratio:.3f}{how}" if ratio is not None
               else "none reaches it") + f" | {olds} |")


def pairs_markdown(records: list[dict[str, Any]]) -> str:
    """The table (:data:`HEADER`) and a summary line of the ratios."""
    rows = pair_rows(records)
    lines = [HEADER, "|" + "---|" * (HEADER.count("|") - 1)]
    lines += [_line(r) for r in rows]
    ratios = np.array([x for x in (_ratio(r) for r in rows) if x is not None])
    high = np.array([x for r in rows if (x := _ratio(r)) is not None and r["sg_share_of_reachable"] >= 0.95])
    unmatched = sum(1 for r in rows if _ratio(r) is None)
    if ratios.size:
        lines += ["", f"{len(rows)} pairs; continuous over stop-and-go at stop-and-go's share: mean {ratios.mean():.3f}, "
                      f"{ratios.min():.3f}-{ratios.max():.3f}, {int((ratios >= 1.0).sum())} of {ratios.size} at least 1.0"
                      + (f"; where stop-and-go picks at least 95 %: mean {high.mean():.3f} over {high.size} pairs, "
                         f"min {high.min():.3f}" if high.size else "") + f"; {unmatched} pairs with no candidate at that share. "
                      f"Time creeping: below {1000 * SLOW_MPS:g} mm/s."]
    return "\n".join(lines)


def write_between_markers(doc: Path, text: str) -> None:
    """Replace what lies between :data:`BEGIN` and :data:`END` in ``doc`` with ``text`` (atomically)."""
    old = doc.read_text()
    if BEGIN not in old or END not in old:
        raise HarvestPlanError(f"{doc} has no {BEGIN} ... {END} markers; add them where the table goes")
    new = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: f"{BEGIN}\n{text}\n{END}", old, count=1, flags=re.S)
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
    text = pairs_markdown(list(_read_cache(cache).values()))
    if a.write is not None:
        write_between_markers(a.write, text)
    return text


if __name__ == "__main__":
    print(main())  # noqa: T201 - a script's output
