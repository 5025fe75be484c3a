"""The learned planners' observation: one token per fruit plus a global vector, from the simulator.

Both networks of :mod:`harvestplan.learning.extractors` read the same flat ``float32`` vector
(the paper's "state flattened into a vector", Sec. 4.1.1)::

    obs = [ fruit tokens  [n_max, F] (row-major) | global features [U] ]
    F = FRUIT_BASE + 2 * num_groups + max_arms * PAIR_FEAT
    U = 5 * num_groups + 2 * num_arms + GLOBAL_BASE

Per fruit ``i`` (a padding row, ``i >= n``, is all zeros):

====================  ===================================================================
column                meaning
====================  ===================================================================
0 present             1 for a detected fruit, 0 for padding or a fruit not yet detected
1 done                picked or invalid (status 1..A or 2A+1)
2 in_flight           an attempt on it is under way (outcome not yet known)
3 retry               it was attempted and failed (status A+1..2A): a second attempt is due
4 available           the deciding group may assign it now (some arm of the group)
5-7 x, y, z           observed position, scaled to [0, 1] by the workspace box
8.. reach_by_group    per group ``h``: some arm of ``h`` reaches it and it is not done
.. approach_by_group  per group ``h``: eq. 4 approach time from ``h``'s nearest resting arm
                      (x) and beam (z), / 10 s
.. pair[a]            per arm slot ``a`` of the deciding group, ``PAIR_FEAT`` columns:
                      mask (the joint action mask), start - now, grasp end - now,
                      placement end - now, wait caused by other arms or beams (all / 10 s)
====================  ===================================================================

The pair timings are **exact**: for every available (fruit, arm) the simulator's own kernel
(:func:`harvestplan.sim.core.commit`) is run on a scratch copy of the state, so waits,
avoidance pushes and beam conflicts (MODEL.md sec. 4) are the simulator's, never a
re-implementation. Global features: deciding-group one-hot; per group its beam height, time
until it is free and until its beam is released, finished flag; per arm its resting x and
time until it may start; and ``now / 300 s``, the remaining fraction and ``remaining / 50``.

The action is the env's flat joint index ``fruit * max_arms + arm_local`` (fruit-major), so
``obs`` row ``i`` and actions ``i * max_arms ... i * max_arms + max_arms - 1`` belong together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core
from harvestplan.sim.simulator import Simulator

FRUIT_BASE = 8
PAIR_FEAT = 5
GLOBAL_BASE = 3
TIME_SCALE_S = 10.0
NOW_SCALE_S = 300.0


@dataclass(frozen=True)
class ObsLayout:
    """Shape of the flat observation (see the module docstring).

    Attributes:
        n_max: Fruit slots (scenes with fewer fruits are zero-padded).
        num_groups: Groups of the robot.
        num_arms: Arms of the robot.
        max_arms: Arm slots per group (``robot.max_arms_per_group``).
    """

    n_max: int
    num_groups: int
    num_arms: int
    max_arms: int

    def __post_init__(self) -> None:
        if self.n_max < 1 or self.num_groups < 1 or self.max_arms < 1:
            raise ValueError(f"ObsLayout needs n_max, num_groups, max_arms >= 1, got {self}")

    @classmethod
    def for_robot(cls, robot: Robot, n_max: int) -> ObsLayout:
        """Layout for ``robot`` with ``n_max`` fruit slots."""
        return cls(int(n_max), robot.num_groups, robot.num_arms, robot.max_arms_per_group)

    @property
    def fruit_feat(self) -> int:
        """Columns per fruit token ``F``."""
        return FRUIT_BASE + 2 * self.num_groups + self.max_arms * PAIR_FEAT

    @property
    def pair_offset(self) -> int:
        """First pair column inside a token."""
        return FRUIT_BASE + 2 * self.num_groups

    @property
    def global_feat(self) -> int:
        """Length of the global vector ``U``."""
        return 5 * self.num_groups + 2 * self.num_arms + GLOBAL_BASE

    @property
    def obs_dim(self) -> int:
        """Length of the flat observation."""
        return self.n_max * self.fruit_feat + self.global_feat

    @property
    def num_actions(self) -> int:
        """Size of the joint action space ``n_max * max_arms``."""
        return self.n_max * self.max_arms

    def to_dict(self) -> dict[str, int]:
        """JSON-ready form (stored in policy files)."""
        return {"n_max": self.n_max, "num_groups": self.num_groups, "num_arms": self.num_arms,
                "max_arms": self.max_arms, "fruit_feat": self.fruit_feat, "global_feat": self.global_feat,
                "pair_feat": PAIR_FEAT, "pair_offset": self.pair_offset}


@njit(cache=True)
def _encode(g: int, t: float, n_rows: int, rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray,
            grp_i: np.ndarray, fruit_i: np.ndarray, pos: np.ndarray, obs_pos: np.ndarray, reach: np.ndarray,
            appear: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, misc: np.ndarray, lo_b: np.ndarray,
            span_b: np.ndarray, max_arms: int, out: np.ndarray, glob: np.ndarray) -> None:
    n = fruit_i.shape[0]
    G = grp_f.shape[0]
    A = arm_f.shape[0]
    F = out.shape[1]
    pair0 = 8 + 2 * G
    vx, vz, ax, az = rp[core.RP_VX], rp[core.RP_VZ], rp[core.RP_AX], rp[core.RP_AZ]
    out[:, :] = 0.0
    # scratch state for the probes
    a_f = arm_f.copy()
    g_f = grp_f.copy()
    g_i = grp_i.copy()
    m = misc.copy()
    buf = np.zeros(core.OUT_PUSH0 + core.PUSH_STRIDE * (A + G))
    lo, hi = grp_off[g], grp_off[g + 1]
    remaining = 0
    for f in range(min(n, n_rows)):
        if appear[f] > t + core.EPS:
            continue  # not detected yet: shown as padding
        st = fruit_i[f, core.FI_STATUS]
        done = core.is_terminal_status(st, A)
        avail = core.is_available(f, t, fruit_i, appear, A)
        out[f, 0] = 1.0
        out[f, 1] = 1.0 if done else 0.0
        out[f, 2] = 1.0 if fruit_i[f, core.FI_INFLIGHT] == 1 else 0.0
        out[f, 3] = 1.0 if (A + 1 <= st <= 2 * A) else 0.0
        if not done:
            remaining += 1
        for k in range(3):
            out[f, 5 + k] = (obs_pos[f, k] - lo_b[k]) / span_b[k]
        any_arm = False
        for h in range(G):
            best = np.inf
            for b in range(grp_off[h], grp_off[h + 1]):
                if reach[f, b]:
                    tt = max(axis_time(obs_pos[f, 0] - arm_f[b, core.AF_X], vx, ax),
                             axis_time(obs_pos[f, 2] - grp_f[h, core.GF_Z], vz, az))
                    best = min(best, tt)
            if best < np.inf and not done:
                out[f, 8 + h] = 1.0
                out[f, 8 + G + h] = best / 10.0
        if avail and g >= 0:
            for b in range(lo, hi):
                if not reach[f, b]:
                    continue
                any_arm = True
                a_f[:, :] = arm_f
                g_f[:, :] = grp_f
                g_i[:, :] = grp_i
                m[:] = misc
                core.commit(g, f, b, t, rp, a_f, g_f, g_i, fruit_i, obs_pos, grp_off, m, buf)
                fruit_i[f, core.FI_INFLIGHT] = 0  # commit marks it in flight; undo on the shared array
                c = pair0 + (b - lo) * 5
                out[f, c] = 1.0
                out[f, c + 1] = (buf[core.OUT_START] - t) / 10.0
                out[f, c + 2] = (buf[core.OUT_GRASP_END] - t) / 10.0
                out[f, c + 3] = (buf[core.OUT_PLACE_END] - t) / 10.0
                out[f, c + 4] = (buf[core.OUT_START] - max(t, arm_f[b, core.AF_AVAIL])) / 10.0
        out[f, 4] = 1.0 if any_arm else 0.0
    glob[:] = 0.0
    if g >= 0:
        glob[g] = 1.0
    for h in range(G):
        glob[G + 4 * h] = (grp_f[h, core.GF_Z] - lo_b[2]) / span_b[2]
        glob[G + 4 * h + 1] = max(grp_f[h, core.GF_FREE] - t, 0.0) / 10.0 if grp_i[h, core.GI_DONE] == 0 else 0.0
        glob[G + 4 * h + 2] = max(grp_f[h, core.GF_HELD] - t, 0.0) / 10.0
        glob[G + 4 * h + 3] = 1.0 if grp_i[h, core.GI_DONE] == 1 else 0.0
    for b in range(A):
        glob[5 * G + 2 * b] = (arm_f[b, core.AF_X] - lo_b[0]) / span_b[0]
        glob[5 * G + 2 * b + 1] = max(arm_f[b, core.AF_AVAIL] - t, 0.0) / 10.0
    k = 5 * G + 2 * A
    glob[k] = t / 300.0
    glob[k + 1] = remaining / max(n, 1)
    glob[k + 2] = remaining / 50.0


class ObservationEncoder:
    """Turns a :class:`Simulator` state into the flat observation of :class:`ObsLayout`.

    Args:
        robot: The robot (fixes groups and arm slots).
        n_max: Fruit slots; a scene with more fruits raises ``ValueError``.

    Example:
        >>> enc = ObservationEncoder(robot, n_max=50)
        >>> obs = enc.encode(sim, public_scene.observed_m)   # float32 [enc.layout.obs_dim]
    """

    def __init__(self, robot: Robot, n_max: int) -> None:
        self.robot = robot
        self.layout = ObsLayout.for_robot(robot, n_max)
        b = robot.workspace_bounds()
        self._lo = np.ascontiguousarray(b[:, 0], dtype=np.float64)
        self._span = np.ascontiguousarray(np.maximum(b[:, 1] - b[:, 0], 1e-6), dtype=np.float64)
        self._tokens = np.zeros((self.layout.n_max, self.layout.fruit_feat), dtype=np.float64)
        self._glob = np.zeros(self.layout.global_feat, dtype=np.float64)

    def encode_parts(self, sim: Simulator, observed_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(tokens [n_max, F], global [U])`` as float64 views of internal buffers (copy to keep).

        Args:
            sim: Simulator at a decision point (or done).
            observed_m: Positions the planner sees, ``[n, 3]``; default ``sim.pos``.
        """
        n = sim.num_fruits
        if n > self.layout.n_max:
            raise ValueError(f"scene has {n} fruits but the encoder has n_max={self.layout.n_max} slots")
        pos = sim.pos if observed_m is None else np.ascontiguousarray(observed_m, dtype=np.float64)
        g = sim.deciding_group
        _encode(g, sim.now_s, self.layout.n_max, sim.rp, sim.arm_f, sim.grp_f, sim.grp_i, sim.fruit_i, sim.pos,
                pos, sim.reach, sim.appear, sim.grp_off, sim.arm_group, sim.misc, self._lo, self._span,
                self.layout.max_arms, self._tokens, self._glob)
        return self._tokens, self._glob

    def encode(self, sim: Simulator, observed_m: np.ndarray | None = None) -> np.ndarray:
        """The flat ``float32`` observation, shape ``[layout.obs_dim]`` (a new array)."""
        tok, glob = self.encode_parts(sim, observed_m)
        return np.concatenate([tok.ravel(), glob]).astype(np.float32)

    def action_mask(self, sim: Simulator) -> np.ndarray:
        """Joint action mask ``[n_max * max_arms]`` (fruit-major), True where a decision is available."""
        mask = np.zeros((self.layout.n_max, self.layout.max_arms), dtype=bool)
        if not sim.done:
            m = sim.available_mask()
            mask[: m.shape[0], : m.shape[1]] = m
        return mask.ravel()
