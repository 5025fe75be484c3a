"""The one switch between the numba-compiled kernels and the same source run as plain Python.

Every kernel module imports :func:`njit` (and :func:`register_jitable`) from here, never from
numba. With the ``[fast]`` extra installed (numba) they are numba's own decorators and the
kernels compile on first use (or load from numba's on-disk cache). Without it, the core install,
they return the function unchanged, so the same kernel source runs interpreted: same results,
bit for bit (tests/util/test_jit.py), 10-70x slower (benchmarks/bench_jit.py). This is what
numba itself does under ``NUMBA_DISABLE_JIT=1``, so a kernel that runs one way runs the other.

Why the results agree: the kernels use only what both paths compute alike. Integer and float
arithmetic is IEEE double either way (numba does not use fast-math here); sorts that could meet
ties are stable (``kind="mergesort"``); and kernels draw random numbers through :data:`krandom`
(``krandom.seed``, ``randint``, ``random``). Compiled, ``krandom`` is ``numpy.random``, which numba
replaces by its own Mersenne Twister, one per thread; interpreted, it is one legacy
``numpy.random.RandomState`` per thread (never NumPy's global one, which a user's script may
own). numba seeds and draws as NumPy's legacy generator does (``init_genrand``, the low bits of
each 32-bit output, ``genrand_res53``), so the same seed gives the same numbers either way.

In a source checkout the package's numba caches are cleared at this module's import when a
jitted source changed since the last import (:mod:`harvestplan.util.jit_stamp`): numba's cache
does not notice a changed callee in another file.

Without numba the first kernel module to load logs one warning (logger ``harvestplan.util.jit``)
saying so and what to install.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from harvestplan.util.extras import install_hint

_log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

INSTALL_HINT = install_hint("fast")


def _import_numba() -> tuple[Any, str]:
    """numba (None without it) and, when the kernels will not compile, why."""
    try:
        import numba
    except ImportError as exc:  # the core install (no [fast] extra), or a numba that cannot load
        missing = isinstance(exc, ModuleNotFoundError) and exc.name == "numba"
        return None, "numba is not installed" if missing else f"numba could not be imported ({exc})"
    disabled = bool(getattr(numba.config, "DISABLE_JIT", False))
    return numba, "NUMBA_DISABLE_JIT is set" if disabled else ""


_numba, WHY_INTERPRETED = _import_numba()

if _numba is not None and not _numba.config.DISABLE_JIT:
    from pathlib import Path

    from harvestplan.util.jit_stamp import refresh_if_developing

    # in a source checkout: clear the package's numba caches when a jitted source changed (util/jit_stamp.py)
    refresh_if_developing(Path(__file__).resolve().parents[1])

_warned = False


def _warn_interpreted() -> None:
    """Log, once per process, that the kernels run interpreted and how to compile them."""
    global _warned
    if _warned:
        return
    _warned = True
    _log.warning("%s: harvestplan's simulator and planners run as plain Python (same results, tens of times slower); "
                 "for the compiled kernels: %s", WHY_INTERPRETED, INSTALL_HINT)


def njit(*args: Any, **options: Any) -> Any:  # noqa: ANN401 - a decorator, or what it decorates
    """numba's ``njit`` when numba is installed, else a decorator that returns the function unchanged.

    Both forms work either way: ``@njit`` and ``@njit(cache=True, inline="always")``; without
    numba the options are ignored.
    """
    if _numba is not None:
        return _numba.njit(*args, **options)
    _warn_interpreted()
    if len(args) == 1 and callable(args[0]) and not options:
        return args[0]
    return _unchanged


def register_jitable(*args: Any, **options: Any) -> Any:  # noqa: ANN401 - a decorator, or what it decorates
    """numba's ``register_jitable`` (a helper callable from compiled code and from Python), or nothing.

    Without numba a plain function already is both, so it is returned unchanged.
    """
    if _numba is not None:
        from numba.extending import register_jitable as _register_jitable

        return _register_jitable(*args, **options)
    if len(args) == 1 and callable(args[0]) and not options:
        return args[0]
    return _unchanged


def _unchanged(fn: F) -> F:
    """The decorator :func:`njit` returns without numba: the function itself."""
    return fn


def compiled() -> bool:
    """Whether the kernels compile (numba importable and ``NUMBA_DISABLE_JIT`` not set)."""
    return _numba is not None and not _numba.config.DISABLE_JIT


def borrow(a: np.ndarray) -> np.ndarray:
    """A view of C-contiguous array ``a`` that numba does not reference-count (interpreted: ``a`` itself).

    Compiled, every array variable a kernel binds (an argument, an inlined helper's parameter)
    costs an atomic increment and decrement of its owner's count; in the plan executor's loop
    that was about 90 % of the time (docs/benchmarks.md, issue 10, session 9). The view has no
    owner (numba's ``carray`` on the data pointer), so those operations skip the atomic: same
    data, same results, bit for bit. The caller must keep ``a`` alive while the view is in use:
    borrow only inside the call that received ``a``, never return or store the view. Arrays of
    another layout are returned unchanged.
    """
    return a


def borrow_flat(a: np.ndarray) -> np.ndarray:
    """:func:`borrow` as a 1-D view of all of ``a``'s elements in C order (interpreted: ``a.reshape(-1)``).

    For flat copy loops: numba's ``reshape`` calls a C helper each time, which cost more than
    the copies it served (docs/benchmarks.md, issue 10, session 10). ``a`` must be C-contiguous;
    the same lifetime rule as :func:`borrow`.
    """
    return a.reshape(-1)


if compiled():
    from numba import carray, types
    from numba.core import cgutils
    from numba.extending import intrinsic, overload

    @intrinsic
    def _voidptr(typingctx: Any, addr: Any) -> Any:  # noqa: ANN401 - numba's typing protocol
        """The integer address ``addr`` as a ``void *`` (what ``carray`` takes)."""
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:  # noqa: ANN401
            return builder.inttoptr(args[0], cgutils.voidptr_t)
        return types.voidptr(addr), codegen

    @overload(borrow, inline="always")
    def _borrow_compiled(a: Any) -> Any:  # noqa: ANN401 - numba's overload protocol
        """Compiled :func:`borrow`: an unowned view of a C-contiguous array, anything else unchanged."""
        def view(a: Any) -> Any:  # noqa: ANN401 - the parameters must match the typing function's
            return carray(_voidptr(a.ctypes.data), a.shape, a.dtype)  # type: ignore[call-arg]  # the intrinsic binds typingctx

        def same(a: Any) -> Any:  # noqa: ANN401
            return a

        return view if isinstance(a, types.Array) and a.layout == "C" else same

    @overload(borrow_flat, inline="always")
    def _borrow_flat_compiled(a: Any) -> Any:  # noqa: ANN401 - numba's overload protocol
        """Compiled :func:`borrow_flat`: an unowned flat view of a C-contiguous array."""
        if not (isinstance(a, types.Array) and a.layout == "C"):
            return None

        def view(a: Any) -> Any:  # noqa: ANN401
            return carray(_voidptr(a.ctypes.data), (a.size,), a.dtype)  # type: ignore[call-arg]  # the intrinsic binds typingctx

        return view


class _PerThreadRandom:
    """``numpy.random``'s legacy ``seed``/``randint``/``random`` on one ``RandomState`` per thread.

    What :data:`krandom` is when the kernels are interpreted: like numba's generator, each thread
    has its own state, and NumPy's global generator is left alone.
    """

    def __init__(self) -> None:
        self._local = threading.local()

    def _state(self) -> np.random.RandomState:
        state = getattr(self._local, "state", None)
        if state is None:
            state = self._local.state = np.random.RandomState()
        return state

    def seed(self, seed: int) -> None:
        """Seed this thread's generator (``init_genrand``, as ``numpy.random.seed`` and numba)."""
        self._state().seed(seed)

    def randint(self, low: int, high: int | None = None) -> Any:  # noqa: ANN401 - what numpy returns
        """An integer in ``[0, low)`` or ``[low, high)``, as ``numpy.random.randint``."""
        return self._state().randint(low, high)

    def random(self) -> float:
        """A float in ``[0, 1)``, as ``numpy.random.random``."""
        return self._state().random_sample()


# the kernels' random numbers (see the module docstring): numba's per-thread generator when compiled
krandom: Any = np.random if compiled() else _PerThreadRandom()
