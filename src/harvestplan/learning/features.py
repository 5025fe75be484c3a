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

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core
from harvestplan.sim import state as ks
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import njit

FRUIT_BASE = 8
PAIR_FEAT = 5
GLOBAL_BASE = 3
TIME_SCALE_S = 10.0
NOW_SCALE_S = 300.0


@dataclass(frozen=True)
class FeatureLayout:
    """Shape of the learned planners' feature vector (see the module docstring; the game's is :class:`harvestplan.game.ObsLayout`).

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
            raise ValueError(f"FeatureLayout needs n_max, num_groups, max_arms >= 1, got {self}")

    @classmethod
    def for_robot(cls, robot: Robot, n_max: int) -> FeatureLayout:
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
def _encode(s: KernelState, g: int, t: float, n_rows: int, obs_pos: np.ndarray, lo_b: np.ndarray,
            span_b: np.ndarray, view: np.ndarray, identity: bool, max_arms: int, out: np.ndarray,
            glob: np.ndarray) -> None:
    """Fill ``out [n_max, F]`` and ``glob [U]`` for group ``g`` deciding at ``t`` (``obs_pos [n, 3]`` seen).

    Group slot ``h`` shows robot group ``view[h]`` (-1: none). On the robot a layout was made
    for, ``view`` is the identity; on another robot it holds the deciding group and its
    neighbour beam (:meth:`ObservationEncoder.view_for`), and fruits that no group of the view
    reaches are shown as padding.
    """
    n = ks.num_fruits(s)
    Gv = view.shape[0]
    A = ks.num_arms(s)
    pair0 = 8 + 2 * Gv
    vx, _, vz = ks.speeds_mps(s.rp)
    ax, _, az = ks.accels_mps2(s.rp)
    grp_off, reach, fruit_i, appear = s.grp_off, s.reach, s.fruit_i, s.appear
    status, flying = ks.statuses(s), ks.in_flight_flags(s)
    arm_x, arm_avail, beam_z = ks.arm_xs(s), ks.arm_avails_s(s), ks.beam_zs(s)
    out[:, :] = 0.0
    # scratch state for the probes (shares fruit_i; probed positions are the observed ones)
    probe = ks.scratch_at(s, obs_pos)
    buf = np.zeros(core.out_size(A, ks.num_groups(s)))
    lo, hi = grp_off[g], grp_off[g + 1]
    remaining = 0
    visible = 0
    for f in range(min(n, n_rows)):
        if not ks.is_detected(appear[f], t):
            continue  # not detected yet: shown as padding
        st = status[f]
        done = ks.is_finished(st, A)
        seen = False
        for h in range(Gv):
            if view[h] >= 0:
                for b in range(grp_off[view[h]], grp_off[view[h] + 1]):
                    seen = seen or reach[f, b]
        if not done and not seen:
            continue  # only groups outside the view reach it: padding for this view
        visible += 1
        avail = ks.fruit_available(fruit_i, appear, A, f, t)
        out[f, 0] = 1.0
        out[f, 1] = 1.0 if done else 0.0
        out[f, 2] = 1.0 if flying[f] == 1 else 0.0
        out[f, 3] = 1.0 if ks.is_retry(st, A) else 0.0
        if not done:
            remaining += 1
        for k in range(3):
            out[f, 5 + k] = (obs_pos[f, k] - lo_b[k]) / span_b[k]
        any_arm = False
        for h in range(Gv):
            gh = view[h]
            if gh < 0:
                continue
            best = np.inf
            for b in range(grp_off[gh], grp_off[gh + 1]):
                if reach[f, b]:
                    tt = max(axis_time(obs_pos[f, 0] - arm_x[b], vx, ax),
                             axis_time(obs_pos[f, 2] - beam_z[gh], vz, az))
                    best = min(best, tt)
            if best < np.inf and not done:
                out[f, 8 + h] = 1.0
                out[f, 8 + Gv + h] = best / 10.0
        if avail and g >= 0:
            for b in range(lo, hi):
                if not reach[f, b]:
                    continue
                any_arm = True
                ks.load_into(probe, s)
                core.commit(probe, g, f, b, t, buf)
                ks.set_fruit_in_flight(s, f, 0)  # commit marks it in flight; undo on the shared array
                c = pair0 + (b - lo) * 5
                out[f, c] = 1.0
                out[f, c + 1] = (core.out_start_s(buf) - t) / 10.0
                out[f, c + 2] = (core.out_grasp_end_s(buf) - t) / 10.0
                out[f, c + 3] = (core.out_place_end_s(buf) - t) / 10.0
                out[f, c + 4] = (core.out_start_s(buf) - max(t, arm_avail[b])) / 10.0
        out[f, 4] = 1.0 if any_arm else 0.0
    glob[:] = 0.0
    for h in range(Gv):
        gh = view[h]
        if gh < 0:
            continue
        if gh == g:
            glob[h] = 1.0
        finished = ks.group_finished(s, gh)
        glob[Gv + 4 * h] = (ks.beam_z(s, gh) - lo_b[2]) / span_b[2]
        glob[Gv + 4 * h + 1] = max(ks.group_free_s(s, gh) - t, 0.0) / 10.0 if not finished else 0.0
        glob[Gv + 4 * h + 2] = max(ks.group_held_s(s, gh) - t, 0.0) / 10.0
        glob[Gv + 4 * h + 3] = 1.0 if finished else 0.0
        for b in range(grp_off[gh], grp_off[gh + 1]):
            slot = b if identity else h * max_arms + (b - grp_off[gh])
            glob[5 * Gv + 2 * slot] = (ks.arm_x(s, b) - lo_b[0]) / span_b[0]
            glob[5 * Gv + 2 * slot + 1] = max(ks.arm_avail_s(s, b) - t, 0.0) / 10.0
    k = glob.shape[0] - 3
    glob[k] = t / 300.0
    glob[k + 1] = remaining / max(n, 1) if identity else remaining / max(visible, 1)
    glob[k + 2] = remaining / 50.0


def transfer_problem(layout: FeatureLayout, robot: Robot) -> str | None:
    """Why a policy of ``layout`` cannot run on ``robot`` through group views, or None when it can.

    A policy sees ``layout.num_groups`` beams with up to ``layout.max_arms`` arms each; on a
    robot with more beams, each decision shows the deciding beam and its neighbours
    (:meth:`ObservationEncoder.view_for`). A beam with more arms than the layout's slots has no
    view.
    """
    if (layout.num_groups, layout.num_arms, layout.max_arms) == (robot.num_groups, robot.num_arms,
                                                                  robot.max_arms_per_group):
        return None
    if layout.num_arms != layout.num_groups * layout.max_arms:
        return f"it was trained for a robot with unequal beams ({layout.num_arms} arms on {layout.num_groups} beams)"
    if robot.max_arms_per_group > layout.max_arms:
        return (f"it has {layout.max_arms} arm slots per beam and robot {robot.name!r} has a beam with "
                f"{robot.max_arms_per_group} arms")
    return None


class ObservationEncoder:
    """Turns a :class:`Simulator` state into the flat observation of :class:`FeatureLayout`.

    Args:
        robot: The robot the simulator runs.
        n_max: Fruit slots; a scene with more fruits raises ``ValueError``.
        layout: The layout a policy was trained with, when it differs from ``robot``'s
            (another number of beams, fewer arms on a beam): each observation then shows the
            deciding beam and its neighbours (:meth:`view_for`). Default: ``robot``'s own.

    Example:
        >>> enc = ObservationEncoder(robot, n_max=50)
        >>> obs = enc.encode(sim, public_scene.observed_m)   # float32 [enc.layout.obs_dim]
    """

    def __init__(self, robot: Robot, n_max: int, layout: FeatureLayout | None = None) -> None:
        self.robot = robot
        own = FeatureLayout.for_robot(robot, n_max)
        self.layout = own if layout is None else FeatureLayout(int(n_max), layout.num_groups, layout.num_arms,
                                                           layout.max_arms)
        self.identity = (self.layout.num_groups, self.layout.num_arms, self.layout.max_arms) == (
            own.num_groups, own.num_arms, own.max_arms)
        if not self.identity:
            why = transfer_problem(self.layout, robot)
            if why is not None:
                raise ValueError(f"this observation layout cannot show robot {robot.name!r}: {why}")
        self._views = [self._make_view(g) for g in range(robot.num_groups)]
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
        pos = sim.pos if observed_m is None else np.array(observed_m, dtype=np.float64, order="C")
        g = sim.deciding_group
        ks.call(_encode, sim.state, g, sim.now_s, self.layout.n_max, pos, self._lo, self._span, self.view_for(g),
                self.identity, self.layout.max_arms, self._tokens, self._glob)
        return self._tokens, self._glob

    def _make_view(self, g: int) -> np.ndarray:
        G, Gv = self.robot.num_groups, self.layout.num_groups
        if self.identity:
            return np.arange(G, dtype=np.int64)
        start = max(0, min(g, G - Gv))
        return np.array([h if h < G else -1 for h in range(start, start + Gv)], dtype=np.int64)

    def view_for(self, g: int) -> np.ndarray:
        """Robot groups shown in the layout's group slots when group ``g`` decides, ``[layout.num_groups]``.

        The identity on the layout's own robot. Otherwise a window of neighbouring beams that
        holds ``g``, ``g`` as high in it as the robot allows (the upper slot when ``g`` has a
        beam below); -1 marks an empty slot (a robot with fewer beams than the layout).
        """
        return self._views[g] if g >= 0 else self._views[0]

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
