"""Optional dependencies: which extra brings which module, and one error that says what to install.

The core install (``pip install harvestplan``) simulates, plans with the non-learned planners,
writes files and plots. The extras add the rest (pyproject.toml lists them):

* ``cpsat``: OR-Tools, for the ``cpsat`` planner and its proven lower bound;
* ``rl``: PyTorch, Stable-Baselines3, sb3-contrib, TensorBoard, safetensors, for the learned
  planners and ``harvestplan train``;
* ``ray``: Ray, for ``harvestplan reproduce --ray``;
* ``fast``: numba, which compiles the simulator's and planners' kernels; without it the same
  kernels run as plain Python (``harvestplan.util.jit``), with the same results, 10-70x
  slower. ``[all]`` and ``[dev]`` include it, and so does the README's install line.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from types import ModuleType

from harvestplan.errors import MissingExtraError

# the modules each extra provides (import names, not distribution names)
EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "cpsat": ("ortools",),
    "rl": ("torch", "stable_baselines3", "sb3_contrib", "safetensors"),
    "ray": ("ray",),
    "fast": ("numba",),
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


def kernel_status() -> str:
    """One line for ``--version`` and ``planners``: whether the kernels are compiled, and by which numba.

    Cheap: numba is not imported for it. Once a kernel module has loaded
    (``harvestplan.util.jit``), the answer is that module's; before, it is read from what is
    installed and from ``NUMBA_DISABLE_JIT``.
    """
    jit = sys.modules.get("harvestplan.util.jit")
    if jit is not None:
        compiled, why = jit.compiled(), jit.WHY_INTERPRETED
    elif importlib.util.find_spec("numba") is None:
        compiled, why = False, "numba is not installed"
    else:
        disabled = os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0")
        compiled, why = not disabled, "NUMBA_DISABLE_JIT is set"
    if compiled:
        return f"kernels compiled with numba {_dist_version('numba')}"
    return f"kernels interpreted ({why}; {install_hint('fast')} compiles them)"


def _dist_version(name: str) -> str:
    """The installed version of distribution ``name`` ("?" when its metadata is missing)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "?"
