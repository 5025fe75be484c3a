"""The trace of one committed pick: its stages, axis moves, pushes and the attempt (from the kernel's output row).

Split out of :class:`harvestplan.sim.simulator.Simulator`, which calls :func:`record_pick` after
each committed decision when it records a trace. Nothing here computes a time: every figure is
read from the kernel's output row ``out`` (``core.OUT_*``), and the moves' durations from the one
axis-time model (:func:`harvestplan.robot.kinematics.axis_time`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core
from harvestplan.sim.state import EPS
from harvestplan.sim.trace import WAIT_CAUSES, Attempt, Move, Segment

_axis_time = getattr(axis_time, "py_func", axis_time)  # from Python: the plain function (same floats, no dispatch)


def record_pick(sim: Any, g: int, f: int, arm: int, t: float, out: np.ndarray, attempt_no: int) -> None:
    """Append the committed pick in ``out`` to the trace: its stages, its moves and its pushes, and the attempt.

    ``sim`` is the :class:`~harvestplan.sim.simulator.Simulator` that committed it (typed ``Any``: this
    module must not import the simulator, which imports it).
    """
    tr = sim.trace
    assert tr is not None
    o = out.tolist()  # Python floats at once (indexing the array costs a NumPy scalar per read)
    s, wf, app, ext = o[core.OUT_START], o[core.OUT_WAIT_FROM], o[core.OUT_APP_END], o[core.OUT_EXT_END]
    grasp, ret, place = o[core.OUT_GRASP_END], o[core.OUT_RET_END], o[core.OUT_PLACE_END]
    cause = WAIT_CAUSES[int(o[core.OUT_CAUSE])]
    seg, mov = tr.segments.append, tr.moves.append
    if s > wf + EPS:
        seg(Segment(arm, "wait", wf, s, f, cause))
    seg(Segment(arm, "approach", s, app, f))
    seg(Segment(arm, "extend", app, ext, f))
    seg(Segment(arm, "grasp", ext, grasp, f))
    seg(Segment(arm, "retract", grasp, ret, f))
    seg(Segment(arm, "place", ret, place, f))
    _, fy, fz = sim.pos[f].tolist()
    fx, x_rest, x0, z0 = o[core.OUT_X_INT], o[core.OUT_X_REST], o[core.OUT_X0], o[core.OUT_Z0]
    vx, ax, vz, az = sim._xz_limits
    if abs(fx - x0) > 0:
        mov(Move("x", arm, s, _axis_time(fx - x0, vx, ax), x0, fx))
    if abs(fz - z0) > 0:
        mov(Move("z", g, s, _axis_time(fz - z0, vz, az), z0, fz))
    if x_rest != fx:  # continuous motion: the arm tracks the fruit through extension and grasp
        mov(Move("x", arm, app, grasp - app, fx, x_rest, linear=True))
    mov(Move("y", arm, app, ext - app, 0.0, fy))
    mov(Move("y", arm, grasp, ret - grasp, fy, 0.0))
    for i in range(int(o[core.OUT_NPUSH])):
        k = core.OUT_PUSH0 + core.PUSH_STRIDE * i
        ent, p0, p1, dur = int(o[k + 1]), o[k + 2], o[k + 3], o[k + 4]
        if o[k] == core.PUSH_ARM_X:
            mov(Move("x", ent, s, dur, p0, p1))
            seg(Segment(ent, "avoid", s, s + dur, -1, "sibling"))
        else:
            mov(Move("z", ent, s, dur, p0, p1))
            for b in sim.group_arms(ent):
                seg(Segment(b, "avoid", s, s + dur, -1, "other_group"))
    success = attempt_no >= sim.need[f]
    dropped = (not success) and sim.drop[f] == attempt_no
    tr.attempts.append(Attempt(f, arm, attempt_no, t, s, grasp, place, bool(success), bool(dropped), s - wf, cause))
