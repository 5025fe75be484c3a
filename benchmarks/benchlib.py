"""What the policy benchmarks (bench_policy.py, bench_quality.py) share: the docs section and the policy file.

Not a benchmark itself: the scripts import it (``python benchmarks/bench_x.py`` puts this folder
on ``sys.path``).

* :func:`measured_header`: the "Measured <date> on <machine> ..." and "Command: ..." lines every
  recorded section starts with.
* :func:`write_section`: replace (or append) one ``## ...`` section of docs/benchmarks.md, keeping
  every other section as it is.
* :func:`policy_meta`: the policy stem a ``--policy`` option names (default: the shipped policy)
  and its metadata.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import sys
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


def measured_header(note: str = "shared") -> list[str]:
    """The two header lines of a recorded section: date, machine (with ``note``) and Python; the command."""
    now = dt.datetime.now(dt.timezone.utc)
    return [f"Measured {now:%Y-%m-%d %H:%M} UTC on {platform.node()} ({platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} CPUs, {note}), Python {platform.python_version()}.",
            "Command: `python " + " ".join(sys.argv) + "`."]


def write_section(section: str, text: str, path: Path = DOCS, *, keep_subsections: bool = False) -> None:
    """Replace the section headed ``section`` of ``path`` with ``text`` in place (append it when absent), others kept.

    ``keep_subsections``: replace only the text before the section's first ``###`` heading (the
    sessions' notes that follow a generated table stay).
    """
    old = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n"
    if section in old:  # in place: the sections keep their order
        head, _, rest = old.partition(section)
        nxt = rest.find("\n## ")
        sub = rest.find("\n### ")
        if keep_subsections and sub >= 0 and (nxt < 0 or sub < nxt):
            nxt = sub
        tail = rest[nxt + 1:] if nxt >= 0 else ""
        new = head.rstrip("\n") + "\n\n" + text.rstrip("\n") + "\n" + ("\n" + tail if tail else "")
    else:
        new = old.rstrip("\n") + "\n\n" + text
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(new, encoding="utf-8")
    tmp.replace(path)  # atomic: an interrupted write leaves the old file


def policy_meta(policy: str | None) -> tuple[Path, dict[str, Any]]:
    """The stem ``--policy`` names (None: the shipped policy) and its metadata."""
    from harvestplan.learning.policy_files import shipped_policy_path
    from harvestplan.learning.policy_io import load_policy_file

    stem = Path(policy) if policy else shipped_policy_path()
    return stem, load_policy_file(stem).meta
