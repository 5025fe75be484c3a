"""Stopping rules from text (the CLI's ``--stop``) and questions about a rule.

Grammar: one or more ``key=value`` terms separated by commas (or given as several
``--stop`` options); the search stops when any term is met::

    iterations=2000            MaxIterations(2000)
    evaluations=100000         MaxEvaluations(100000)
    runtime=5                  MaxRuntime(5.0)   (seconds; also runtime=5s)
    no-improvement=200         NoImprovement(200)
    iterations=2000,runtime=30 MultipleCriteria([...]): whichever comes first
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop.criterion import StoppingCriterion
from harvestplan.planners.stop.max_evaluations import MaxEvaluations
from harvestplan.planners.stop.max_iterations import MaxIterations
from harvestplan.planners.stop.max_runtime import MaxRuntime
from harvestplan.planners.stop.multiple_criteria import MultipleCriteria
from harvestplan.planners.stop.no_improvement import NoImprovement

KEYS = ("iterations", "evaluations", "runtime", "no-improvement")


class StopSpecError(HarvestPlanError, ValueError):
    """A ``--stop`` term is malformed."""


def _count(key: str, text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise StopSpecError(f"--stop {key}={text}: {text!r} is not a number; give a whole number >= 0") from None
    if not math.isfinite(value) or value < 0 or value != int(value):
        raise StopSpecError(f"--stop {key}={text}: give a finite whole number >= 0")
    return int(value)


def _seconds(text: str) -> float:
    raw = text[:-1] if text.endswith("s") else text
    try:
        value = float(raw)
    except ValueError:
        raise StopSpecError(f"--stop runtime={text}: {text!r} is not a number of seconds") from None
    if not math.isfinite(value) or value < 0:
        raise StopSpecError(f"--stop runtime={text}: give a finite number of seconds >= 0")
    return value


def _term(term: str) -> StoppingCriterion:
    key, sep, value = term.partition("=")
    key, value = key.strip().lower().replace("_", "-"), value.strip()
    if not sep or not value:
        raise StopSpecError(f"--stop {term!r}: write KEY=VALUE with KEY one of {', '.join(KEYS)}")
    if key == "iterations":
        return MaxIterations(_count(key, value))
    if key == "evaluations":
        return MaxEvaluations(_count(key, value))
    if key == "runtime":
        return MaxRuntime(_seconds(value))
    if key == "no-improvement":
        return NoImprovement(_count(key, value))
    raise StopSpecError(f"--stop {term!r}: unknown key {key!r}; use one of {', '.join(KEYS)}")


def parse_stop(specs: str | Iterable[str]) -> StoppingCriterion:
    """A stopping rule from ``key=value[,key=value...]`` text (several texts combine with "any")."""
    texts = [specs] if isinstance(specs, str) else list(specs)
    terms = [t for text in texts for t in text.split(",") if t.strip()]
    if not terms:
        raise StopSpecError(f"--stop needs KEY=VALUE with KEY one of {', '.join(KEYS)}")
    rules = [_term(t) for t in terms]
    return rules[0] if len(rules) == 1 else MultipleCriteria(rules)


def _leaves(stop: StoppingCriterion) -> list[StoppingCriterion]:
    if isinstance(stop, MultipleCriteria):
        return [leaf for c in stop.criteria for leaf in _leaves(c)]
    return [stop]


def time_left_s(stop: StoppingCriterion) -> float | None:
    """Seconds a runtime term of ``stop`` still allows (None when it has none)."""
    left = [c.time_left_s() for c in _leaves(stop) if isinstance(c, MaxRuntime)]
    return min(left) if left else None


def iterations_left(stop: StoppingCriterion) -> int | None:
    """Iterations an iteration term of ``stop`` still allows (None when it has none)."""
    left = [max(0, c.max_iterations - c.calls) for c in _leaves(stop) if isinstance(c, MaxIterations)]
    return min(left) if left else None


def evaluations_left(stop: StoppingCriterion) -> int | None:
    """Evaluations an evaluation term of ``stop`` still allows (None when it has none)."""
    left = [max(0, c.max_evaluations - c.evaluations) for c in _leaves(stop) if isinstance(c, MaxEvaluations)]
    return min(left) if left else None


def is_deterministic(stop: StoppingCriterion) -> bool:
    """True when no term of ``stop`` depends on the clock (same seed, same result anywhere)."""
    return not any(isinstance(c, MaxRuntime) for c in _leaves(stop))
