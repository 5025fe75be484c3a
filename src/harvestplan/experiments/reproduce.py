"""``reproduce``: run the suite and write the report folder (Markdown + CSV + PNG).

    from harvestplan.experiments.reproduce import reproduce
    reproduce(Path("docs/results"), SuiteConfig.full())

Jobs are cached in ``jobs.jsonl`` inside the folder: run the same command again after an
interruption and it continues where it stopped. A cached record whose planner's learned policy
has changed since (its ``made_by``) runs again; the report's header names the commits and
policies that made its records.
"""

from __future__ import annotations

import platform
import time
from collections import Counter
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from harvestplan.errors import ConfigError
from harvestplan.experiments import beyond, report, report_paper
from harvestplan.experiments.jobs import run_jobs, stale
from harvestplan.experiments.suite import SuiteConfig, missing_planners, suite_jobs


def _cached_keys(path: Path) -> set[str]:
    from harvestplan.experiments.jobs import _read_cache

    return set(_read_cache(path))


def _all_planner_names(cfg: SuiteConfig) -> tuple[str, ...]:
    return (cfg.paper_planners + cfg.extra_planners + cfg.dynamic_planners + cfg.scale_planners + cfg.many_arm_planners
            + cfg.fail_planners + cfg.noise_planners)


def _provenance(names: set[str]) -> dict[str, dict[str, Any]]:
    """Today's :meth:`provenance` of each planner (its policy's identity; {} for most)."""
    from harvestplan.planners.registry import get_planner

    return {name: get_planner(name).provenance() for name in sorted(names)}


def _made_by_line(results: list[dict[str, Any]]) -> str:
    """Which code made the report's records: commits with their record counts, policies per planner."""
    made = [r["made_by"] for r in results if r.get("made_by")]
    commits = Counter(f"commit {m['commit']}" if "commit" in m else f"version {m.get('harvestplan', '?')}" for m in made)
    old = len(results) - len(made)
    parts = [", ".join(f"{c} ({n} records)" for c, n in sorted(commits.items()))] if commits else []
    if old:
        parts.append(f"{old} records from before records named their commit")
    pol = sorted({(r["job"]["planner"], r["made_by"]["policy_weights_sha256"]) for r in results
                  if (r.get("made_by") or {}).get("policy_weights_sha256")})
    if pol:
        parts.append("policies (weights' SHA-256): " + ", ".join(f"{p} {h[:12]}" for p, h in pol))
    return "; ".join(parts) or "-"


def reproduce(folder: Path, cfg: SuiteConfig, *, workers: int | None = None, ray_address: str | None = None,
              progress: Callable[[int, int], None] | None = None, command: str = "",
              rerun: tuple[str, ...] = ()) -> Path:
    """Run every job of ``cfg`` (resuming from the folder's cache) and write ``report.md``.

    ``rerun``: planners whose cached jobs are dropped first, so they run again (their code or
    their shipped policy changed; the cache key names the job, not the planner's version).
    """
    from harvestplan.experiments.jobs import rewrite_cache
    from harvestplan.planners.registry import usable_planners

    wanted = set(_all_planner_names(cfg))
    unknown = sorted(set(rerun) - wanted)
    if unknown:
        raise ConfigError(f"--rerun {', '.join(unknown)}: not a planner of this suite; use one of {', '.join(sorted(wanted))}")
    folder.mkdir(parents=True, exist_ok=True)
    registered = set(usable_planners())
    current = _provenance(wanted & registered)
    dropped = 0
    if (folder / "jobs.jsonl").exists():  # today's key format (an old cache is migrated in place), minus ``rerun``
        _, dropped = rewrite_cache(folder / "jobs.jsonl",
                                      lambda r: r["job"]["planner"] in rerun or stale(r, current))
    sections = suite_jobs(cfg, registered)
    all_jobs = [j for js in sections.values() for j in js]
    cached = _cached_keys(folder / "jobs.jsonl")
    ran = len({j.key for j in all_jobs} - cached)
    t0 = time.perf_counter()
    results = run_jobs(all_jobs, workers=workers, cache=folder / "jobs.jsonl", ray_address=ray_address, progress=progress)
    wall = time.perf_counter() - t0
    by_key = {r["key"]: r for r in results}
    recs = {name: [by_key[j.key] for j in js] for name, js in sections.items()}
    rep = report.Report(folder)
    missing = missing_planners(cfg, registered)
    if missing:
        rep.text(f"Not run (planner not registered, or its extra not installed, on this installation): "
                 f"{', '.join(missing)}.")
    report.table2(rep, recs["table2"], cfg)
    report.table2_layouts(rep, recs["table2_layouts"], cfg)
    report.table3(rep, recs["table3"], cfg)
    report.table4(rep, recs["table3"], cfg)
    report_paper.mechanism(rep, recs["table3"])
    report_paper.paper_method_section(rep, folder)
    report_paper.departures(rep, recs)
    report.figures(rep, [r for r in recs["table2"]])
    beyond.scale(rep, recs["scale"])
    beyond.many_arm(rep, recs["many_arm"])
    beyond.failure(rep, recs["failure"])
    beyond.noise(rep, recs["noise"])
    header = (
        "# harvestplan: the paper's experiments reproduced\n\n"
        "Xie et al., Horticulturae 2025 (Tables 2-5, Fig. 6) on harvestplan's simulator, with the paper's numbers "
        "beside ours. Our robot geometry, accelerations and fruit layouts are assumptions (docs/model.md), so absolute "
        "seconds differ from the paper's; the order of the methods, their ratios and the per-pick magnitudes are what "
        "compare.\n\n"
        f"- command: `{command or 'harvestplan reproduce'}`\n"
        f"- date: {datetime.now(timezone.utc).isoformat(timespec='seconds')}\n"
        f"- machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}\n"
        f"- jobs: {len(results)} unique ({len(all_jobs)} across sections, which share some), of which "
        f"{ran} ran in this invocation ({wall:.0f} s wall); the rest came from the folder's jobs.jsonl cache "
        f"({dropped} cached records were dropped first: their planner's policy changed, or `--rerun`). "
        "Calc times were measured with jobs running in parallel on all cores.\n"
        f"- made by: {_made_by_line(results)}\n"
    )
    return rep.write(header)
