"""state.call's compiled entries: the kernel's result, and loaded from numba's cache by a later process."""

from __future__ import annotations

import importlib.util
import inspect
import os
import subprocess
import sys

import numpy as np
import pytest

from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim import state as ks
from harvestplan.sim.entry import _entry_for
from harvestplan.sim.simulator import Simulator

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="needs numba ([fast] extra)")

# one call through an entry; prints the entry's cache hits and misses in this process
_CALL = """
import numpy as np
from harvestplan.robot.io import paper_robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core, entry, state as ks
from harvestplan.sim.simulator import Simulator
sim = Simulator(paper_robot(), Scene(np.array([[0.3, 0.1, 0.4], [0.8, 0.15, 1.6]])))
ks.call(core.group_has_work, sim.state, 0, 0.0)
st = entry._ENTRIES[core.group_has_work].stats
print(sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def test_call_matches_the_kernel(paper):
    """state.call(kernel, s, ...) returns what the kernel returns on the state."""
    sim = Simulator(paper, Scene(np.array([[0.3, 0.1, 0.4], [0.8, 0.15, 1.6]])))
    mask = ks.call(ks.available_mask, sim.state, 0, 0.0)
    np.testing.assert_array_equal(mask, ks.available_mask(sim.state, 0, 0.0))
    assert bool(ks.call(core.group_has_work, sim.state, 1, 0.0)) == bool(core.group_has_work(sim.state, 1, 0.0))


def test_entry_is_cacheable_next_to_its_kernel():
    """An entry is a plain function (no closure) named after its kernel, in the kernel's source file."""
    n = len(ks.KernelState._fields)
    fn = getattr(_entry_for(core.advance, ks.KernelState, n), "py_func", None) or _entry_for(core.advance, ks.KernelState, n)
    assert fn.__closure__ is None and fn.__qualname__ == "advance__entry"
    assert inspect.getfile(fn) == inspect.getfile(core.advance.py_func if hasattr(core.advance, "py_func") else
                                                  core.advance)


@needs_numba
def test_second_process_loads_the_entry_from_cache():
    """A second process finds the entry in numba's on-disk cache (no new compilation)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="0")
    runs = [subprocess.run([sys.executable, "-c", _CALL], capture_output=True, text=True, env=env, timeout=600)
            for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    hits, misses = (int(v) for v in runs[1].stdout.split())
    assert hits == 1 and misses == 0
