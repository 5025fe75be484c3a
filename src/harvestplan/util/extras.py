"""Optional dependencies: which extra brings which module, and one error that says what to install.

The core install (``pip install harvestplan``) simulates, plans with the non-learned planners,
writes files and plots. The extras add the rest (pyproject.toml lists them):

* ``cpsat``: OR-Tools, for the ``cpsat`` planner and its proven lower bound;
* ``rl``: PyTorch, Stable-Baselines3, sb3-contrib, TensorBoard, safetensors, for the learned
  planners and ``harvestplan train``;
* ``ray``: Ray, for ``harvestplan reproduce --ray``.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from harvestplan.errors import MissingExtraError

# the modules each extra provides (import names, not distribution names)
EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "cpsat": ("ortools",),
    "rl": ("torch", "stable_baselines3", "sb3_contrib", "safetensors"),
    "ray": ("ray",),
}


def missing_modules(extra: str) -> list[str]:
    """The modules of ``extra`` that are not installed (empty when the extra is complete)."""
    return [m for m in EXTRA_MODULES[extra] if importlib.util.find_spec(m) is None]


def has_extra(extra: str) -> bool:
    """Whether every module of ``extra`` is installed."""
    return not missing_modules(extra)


def install_hint(extra: str) -> str:
    """The pip command that adds ``extra``."""
    return f"pip install 'harvestplan[{extra}]'"


def require_extra(extra: str, feature: str) -> None:
    """Raise :class:`MissingExtraError` naming ``extra`` when one of its modules is missing.

    Args:
        extra: An extra of :data:`EXTRA_MODULES` (``cpsat``, ``rl``, ``ray``).
        feature: What needs it, for the message (``"the cpsat planner"``).
    """
    missing = missing_modules(extra)
    if missing:
        raise MissingExtraError(f"{feature} needs the [{extra}] extra ({', '.join(missing)} not installed): "
                                f"{install_hint(extra)}")


def import_extra(module: str, extra: str, feature: str) -> ModuleType:
    """Import ``module`` of ``extra``, or raise :class:`MissingExtraError` saying what to install."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is None or exc.name.split(".")[0] != module.split(".")[0]:
            raise
        raise MissingExtraError(f"{feature} needs the [{extra}] extra ({exc.name} not installed): "
                                f"{install_hint(extra)}") from None
