"""Calling a kernel that takes a :class:`~harvestplan.sim.state.KernelState` from Python, fast and cached.

:mod:`harvestplan.sim.state` re-exports :func:`call` (``state.call(kernel, s, *args)``); this
module imports nothing of the simulator (the state's type comes with the state).

numba types a ``NamedTuple`` argument on its slow path (several microseconds a call) but loose
arrays on its fast one; so Python callers of a kernel in a hot loop go through :func:`call`,
which passes the state's fields loose to a compiled twin of the kernel (its *entry*) that
rebuilds the state. Inside compiled code, call kernels directly.

Each entry is a copy of one template function whose globals name its kernel, saved with the
kernel's own source file and a name of its own (``<kernel>__entry``). So numba's on-disk cache
finds it in a later process (a closure over the kernel would not: numba keys a cached closure
by a pickle of its cells, and a pickled dispatcher carries a new random id in every process,
so every process compiled the entries again and added cache files), and an edit of the
kernel's module invalidates it as it invalidates the kernel.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

from harvestplan.util.jit import njit


def _template(*args):  # noqa: ANN002, ANN202 - the state's fields, then the kernel's other arguments
    return _kernel(_State(*args[:_NUM_FIELDS]), *args[_NUM_FIELDS:])  # noqa: F821 - globals of each copy


def _entry_for(kernel: Callable[..., Any], state_type: type, num_fields: int) -> Callable[..., Any]:
    """A compiled twin of ``kernel(s, *args)`` taking ``(*s, *args)``, cached next to the kernel.

    ``s`` is a ``state_type`` (a named tuple) of ``num_fields`` fields.
    """
    py = getattr(kernel, "py_func", kernel)
    name = f"{py.__name__}__entry"
    code = _template.__code__.replace(co_filename=py.__code__.co_filename, co_name=name, co_qualname=name,
                                      co_firstlineno=py.__code__.co_firstlineno)
    env = {"__name__": py.__module__, "__builtins__": __builtins__, "_kernel": kernel, "_State": state_type,
           "_NUM_FIELDS": num_fields}
    fn = types.FunctionType(code, env, name)
    fn.__qualname__ = name
    fn.__module__ = py.__module__
    return njit(cache=True)(fn)


_ENTRIES: dict[Callable[..., Any], Callable[..., Any]] = {}


def call(kernel: Callable[..., Any], s: tuple, *args: Any) -> Any:  # noqa: ANN401 - whatever the kernel returns
    """``kernel(s, *args)`` from Python, through the kernel's cached entry (see the module docstring)."""
    entry = _ENTRIES.get(kernel)
    if entry is None:
        entry = _ENTRIES[kernel] = _entry_for(kernel, type(s), len(s))
    return entry(*s, *args)
