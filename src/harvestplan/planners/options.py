"""Planner options: what a planner accepts, checked before it is built, and parsed from ``key=value`` text.

A planner's options are the keyword parameters of its factory (``TaoGAPlanner(population=50,
...)``). :func:`check_options` refuses a name the planner does not take, with the list of
those it does; :func:`parse_option_strings` turns the CLI's ``--option key=value`` into typed
values using each option's default (int, float, bool or text).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable
from typing import Any

from harvestplan.errors import HarvestPlanError

_ANY = object()  # marks a factory that takes **kwargs (every name is accepted)
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


def factory_options(factory: Callable[..., Any]) -> dict[str, Any]:
    """Keyword options of ``factory`` and their defaults (``inspect.Parameter.empty`` when required).

    A factory with ``**kwargs`` gets the key ``"**"`` (any name is then accepted).
    """
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # builtins without a signature
        return {"**": _ANY}
    out: dict[str, Any] = {}
    for p in params:
        if p.kind is p.VAR_KEYWORD:
            out["**"] = _ANY
        elif p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and not p.name.startswith("_"):
            out[p.name] = p.default
    return out


def check_options(planner: str, known: dict[str, Any], given: dict[str, Any]) -> None:
    """Raise :class:`HarvestPlanError` when ``given`` names an option ``planner`` does not take."""
    if "**" in known:
        return
    unknown = sorted(set(given) - set(known))
    if unknown:
        names = ", ".join(sorted(known)) or "none"
        raise HarvestPlanError(f"planner {planner!r} has no option {', '.join(map(repr, unknown))}; its options: {names}")


def _convert(planner: str, key: str, text: str, default: Any) -> Any:
    kind = type(default)
    try:
        if kind is bool:
            low = text.strip().lower()
            if low not in _TRUE | _FALSE:
                raise ValueError(text)
            return low in _TRUE
        if kind is int:
            return int(text)
        if kind is float:
            return float(text)
    except ValueError:
        raise HarvestPlanError(f"option {key} of planner {planner!r} must be {kind.__name__}, got {text!r} "
                               f"(default {default!r})") from None
    if default is None or default is inspect.Parameter.empty:
        for conv in (int, float):
            try:
                return conv(text)
            except ValueError:
                continue
    return text


def parse_option_strings(planner: str, known: dict[str, Any], items: Iterable[str]) -> dict[str, Any]:
    """``["k=16", "budget_s=2"]`` -> ``{"k": 16, "budget_s": 2.0}``, typed by each option's default.

    Raises:
        HarvestPlanError: an item without ``=``, an option the planner does not take, or a value
            of the wrong type.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise HarvestPlanError(f"--option {item!r}: write it as key=value (e.g. --option population=80)")
        check_options(planner, known, {key: value})
        out[key] = _convert(planner, key, value.strip(), known.get(key))
    return out
