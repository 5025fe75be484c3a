"""Shared helpers of the simulator tests: random robots and scenes, a random driver, and the
invariant checker that every property test applies to a finished run's trace."""

from __future__ import annotations

import numpy as np

from harvestplan.robot.description import ArmSpec, Axis, GroupSpec, Robot
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import (
    clustered_scene,
    uniform_scene,
    with_drops,
    with_new_detections,
    with_retries,
    with_success_probability,
)
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.trace import STAGES, WAIT_CAUSES

TOL = 1e-6  # metres / seconds; the kernel compares times with EPS = 1e-9


def random_robot(rng: np.random.Generator) -> Robot:
    """A random valid robot: 1-4 groups of 1-3 arms, random limits, spacing and homes."""
    num_groups = int(rng.integers(1, 5))
    d_x = float(rng.uniform(0.05, 0.3))
    d_z = float(rng.uniform(0.05, 0.4))
    groups = []
    z_lo = float(rng.uniform(0.0, 0.3))
    height = float(rng.uniform(0.4, 1.2))
    # bottom-up z ranges, each at least d_z above the one below
    z_ranges = []
    z_min = z_lo
    for _ in range(num_groups):
        z_ranges.append((z_min, z_min + height))
        z_min += float(rng.uniform(d_z, d_z + 0.6))
    z_ranges.reverse()  # groups are listed top to bottom
    home_frac_z = float(rng.uniform(0.0, 1.0)) if rng.random() < 0.5 else None
    arm_no = 0
    for gi, (zmin, zmax) in enumerate(z_ranges):
        num_arms = int(rng.integers(1, 4))
        width = float(rng.uniform(0.3, 1.2))
        x_min = float(rng.uniform(-0.1, 0.2))
        frac = float(rng.uniform(0.0, 1.0)) if rng.random() < 0.5 else None
        arms = []
        for _ in range(num_arms):
            home = None if frac is None else x_min + frac * width
            arms.append(ArmSpec(f"Arm-{arm_no + 1}", x_min, x_min + width, home))
            arm_no += 1
            x_min += float(rng.uniform(d_x, d_x + 0.4))
        home_z = None if home_frac_z is None else zmin + home_frac_z * (zmax - zmin)
        groups.append(GroupSpec(f"G{gi + 1}", zmin, zmax, tuple(arms), home_z))
    y_min = float(rng.uniform(0.0, 0.1))

    def axis() -> Axis:
        return Axis(float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.2, 3.0)))

    return Robot(
        "random", tuple(groups), axis(), axis(), axis(), d_x, d_z, y_min, y_min + float(rng.uniform(0.05, 0.4)),
        float(rng.uniform(0.0, 4.0)), float(rng.uniform(0.0, 3.0)),
    )


def robot_for(kind: str, rng: np.random.Generator) -> Robot:
    """``paper``, ``apple12`` or a ``random`` robot."""
    return random_robot(rng) if kind == "random" else load_robot(kind)


def random_scene(robot: Robot, rng: np.random.Generator, max_fruits: int = 25, dynamic: bool | None = None) -> Scene:
    """A uniform or clustered scene, some fruits out of reach, often with dynamic properties."""
    n = int(rng.integers(0, max_fruits + 1))
    scene = uniform_scene(robot, n, rng) if rng.random() < 0.5 else clustered_scene(robot, n, rng)
    pos = scene.positions_m.copy()
    b = robot.workspace_bounds()
    out = rng.random(n) < 0.1  # a few fruits anywhere in a box larger than the workspace
    pos[out] = rng.uniform(b[:, 0] - 0.3, b[:, 1] + 0.3, size=(int(out.sum()), 3))
    scene = Scene(pos, name=scene.name)
    if dynamic is None:
        dynamic = rng.random() < 0.6
    if dynamic:
        kind = int(rng.integers(4))
        if kind == 0:
            scene = with_retries(scene, rng, 0.3)
        elif kind == 1:
            scene = with_drops(with_success_probability(scene, rng, 0.6, 4), rng, 0.3)
        elif kind == 2:
            scene = with_new_detections(with_retries(scene, rng, 0.2), rng, 0.3, 60.0)
        else:
            scene = with_drops(with_retries(scene, rng, 0.5), rng, 0.5)
    return scene


def drive_random(sim: Simulator, rng: np.random.Generator, p_pass: float = 0.15, p_finish: float = 0.0) -> None:
    """Random decisions to the end: mostly random valid ones, some arbitrary (often passes)."""
    while not sim.done:
        g = sim.deciding_group
        u = rng.random()
        if u < p_finish:
            sim.finish_group()
            continue
        if u < p_finish + p_pass:
            sim.decide(int(rng.integers(sim.num_fruits)), int(rng.integers(len(sim.group_arms(g)))))
            continue
        choices = np.argwhere(sim.available_mask())
        assert len(choices) > 0, "a deciding group always has an available decision"
        f, a = choices[rng.integers(len(choices))]
        sim.decide(int(f), int(a))


def sample_times(trace_events: np.ndarray, makespan_s: float, num_uniform: int = 200) -> np.ndarray:
    """Every event, the quarter points between consecutive events, and a uniform grid."""
    ev = np.unique(np.concatenate([[0.0, makespan_s], trace_events]))
    pts = [ev]
    if len(ev) > 1:
        for q in (0.25, 0.5, 0.75):
            pts.append(ev[:-1] + q * np.diff(ev))
    pts.append(np.linspace(0.0, makespan_s + 1.0, num_uniform))
    return np.unique(np.concatenate(pts))


def check_accounting(sim: Simulator, res: SimResult, *, driven: bool) -> None:
    """picked + remaining + invalid = n, status codes agree with the attempts."""
    A = sim.num_arms
    st = sim.status
    picked = int(np.sum((st >= 1) & (st <= A)))
    invalid = int(np.sum(st == 2 * A + 1))
    remaining = int(np.sum((st == 0) | ((st >= A + 1) & (st <= 2 * A))))
    assert picked + remaining + invalid == sim.num_fruits
    assert (res.picked, res.remaining, res.invalid) == (picked, remaining, invalid)
    assert res.unreachable == int(sim.unreachable.sum())
    assert np.all(st[sim.unreachable] == 2 * A + 1)
    assert np.all((st >= 0) & (st <= 2 * A + 1))
    if driven and sim.terminated:
        assert remaining == 0, "a run driven to termination leaves no reachable fruit"
    tr = res.trace
    if tr is None:
        return
    by_fruit: dict[int, list] = {}
    for at in tr.attempts:
        by_fruit.setdefault(at.fruit_id, []).append(at)
    for f in range(sim.num_fruits):
        ats = sorted(by_fruit.get(f, []), key=lambda a: a.attempt_no)
        assert [a.attempt_no for a in ats] == list(range(1, len(ats) + 1))
        if sim.unreachable[f]:
            assert not ats
        if not ats:
            assert st[f] in (0, 2 * A + 1)
            continue
        last = ats[-1]
        assert all(not a.success for a in ats[:-1])
        if sim.in_flight[f]:
            continue
        if last.success:
            assert st[f] == 1 + last.arm_id
        elif last.dropped:
            assert st[f] == 2 * A + 1
        else:
            assert st[f] == 1 + A + last.arm_id
    assert res.picked == sum(1 for a in tr.attempts if a.success and not sim.in_flight[a.fruit_id])


def check_trace(robot: Robot, scene: Scene, res: SimResult, *, grid: bool = True) -> None:
    """Every kinematic and coupling invariant of MODEL.md sec. 3-4 on a recorded trace."""
    tr = res.trace
    assert tr is not None
    A, G = robot.num_arms, robot.num_groups
    arm_group = robot.arm_group
    off = robot.group_arm_offsets
    # AEG intervals of one group never overlap; an arm's stages never overlap
    for g in range(G):
        ats = sorted((a for a in tr.attempts if arm_group[a.arm_id] == g), key=lambda a: a.start_s)
        for p, q in zip(ats, ats[1:]):
            assert q.start_s >= p.grasp_end_s - TOL, (p, q)
            assert q.decided_s >= p.grasp_end_s - TOL, (p, q)  # the next decision comes at the grasp end
        # the beam is held from decision to grasp end: a push decided later starts after the grasp
        # (a push starts with its pusher's approach; the pusher's decision time orders the commits)
        zs = [m for m in tr.moves if m.axis == "z" and m.entity == g]
        for at in ats:
            for m in zs:
                if abs(m.start_s - at.start_s) <= TOL and m.duration_s > 0:
                    continue  # the attempt's own approach
                assert m.end_s <= at.start_s + TOL or m.start_s >= at.grasp_end_s - TOL, ("beam moved in AEG", at, m)
                pushers = [p for p in tr.attempts if arm_group[p.arm_id] != g and abs(p.start_s - m.start_s) <= TOL]
                if pushers and min(p.decided_s for p in pushers) > at.decided_s + TOL:
                    assert m.start_s >= at.grasp_end_s - TOL, ("beam pushed while held", at, m)
    for a in range(A):
        segs = sorted((s for s in tr.segments if s.arm_id == a and s.kind in STAGES), key=lambda s: s.start_s)
        for p, q in zip(segs, segs[1:]):
            assert q.start_s >= p.end_s - TOL, (p, q)
    for s in tr.segments:
        assert s.end_s >= s.start_s - TOL
        if s.kind == "wait":
            assert s.cause in WAIT_CAUSES[1:]
    for at in tr.attempts:
        assert at.wait_s >= -TOL and at.wait_cause in WAIT_CAUSES
        assert at.decided_s <= at.start_s + TOL
    # moves of one axis never overlap and chain continuously (no jumps)
    keys = {(m.axis, m.entity) for m in tr.moves}
    for axis, ent in keys:
        ms = sorted((m for m in tr.moves if m.axis == axis and m.entity == ent), key=lambda m: m.start_s)
        if axis == "x":
            cur = tr.home_x_m[ent]
        elif axis == "y":
            cur = 0.0
        else:
            cur = tr.home_z_m[ent]
        prev_end = -np.inf
        for m in ms:
            assert m.start_s >= prev_end - TOL, f"overlapping {axis} moves of {ent}"
            assert abs(m.from_m - cur) <= TOL, f"{axis} of {ent} jumps from {cur} to {m.from_m}"
            cur, prev_end = m.to_m, m.end_s
    # an arm never moves along x while extended
    for a in range(A):
        ys = sorted((m for m in tr.moves if m.axis == "y" and m.entity == a), key=lambda m: m.start_s)
        out_iv = [(o.start_s, b.end_s) for o, b in zip(ys[::2], ys[1::2])]
        assert all(o.to_m > 0 and b.to_m == 0.0 for o, b in zip(ys[::2], ys[1::2]))
        for m in tr.moves:
            if m.axis == "x" and m.entity == a and m.duration_s > 0:
                for lo, hi in out_iv:
                    assert m.end_s <= lo + TOL or m.start_s >= hi - TOL, f"arm {a} moves in x while extended"
    # the makespan is the end of the last stage or motion
    ends = [s.end_s for s in tr.segments] + [m.end_s for m in tr.moves]
    assert abs(res.makespan_s - max(ends, default=0.0)) <= 1e-9
    # at mid-grasp, the end effector is at the fruit
    for at in tr.attempts:
        t_mid = np.array([at.grasp_end_s - 1e-7 if robot.t_grasp_s == 0 else at.grasp_end_s - 0.5 * robot.t_grasp_s])
        p = tr.ee_position(at.arm_id, t_mid)[0]
        assert np.allclose(p, scene.positions_m[at.fruit_id], atol=1e-6), (p, scene.positions_m[at.fruit_id])
    if not grid:
        return
    ts = sample_times(tr.event_times(), res.makespan_s)
    xs = np.stack([tr.axis_position("x", a, ts) for a in range(A)])
    ys = np.stack([tr.axis_position("y", a, ts) for a in range(A)])
    zs = np.stack([tr.axis_position("z", g, ts) for g in range(G)])
    for a, arm in enumerate(robot.arms):
        assert np.all(xs[a] >= arm.x_min_m - TOL) and np.all(xs[a] <= arm.x_max_m + TOL), f"arm {a} leaves its reach"
        assert np.all(ys[a] >= -TOL) and np.all(ys[a] <= robot.y_max_m + TOL)
    for g, grp in enumerate(robot.groups):
        assert np.all(zs[g] >= grp.z_min_m - TOL) and np.all(zs[g] <= grp.z_max_m + TOL), f"beam {g} leaves its reach"
        for a in range(int(off[g]), int(off[g + 1]) - 1):
            gap = xs[a + 1] - xs[a]
            assert gap.min() >= robot.d_x_m - TOL, f"d_x violated between arms {a} and {a + 1}: {gap.min()}"
    for g in range(G - 1):
        gap = zs[g] - zs[g + 1]
        assert gap.min() >= robot.d_z_m - TOL, f"d_z violated between beams {g} and {g + 1}: {gap.min()} at {ts[gap.argmin()]}"


def random_plan(robot: Robot, scene: Scene, rng: np.random.Generator):  # noqa: ANN201 - Plan
    """A random fixed plan: each fruit (some twice, for retries) given to an arm, in random order.

    Mostly an arm that reaches the fruit; sometimes any arm (execution skips such entries).
    """
    from harvestplan.sim.plan import Plan

    n = scene.num_fruits
    reach = robot.reach_matrix(scene.positions_m)
    fruits = [int(f) for f in rng.permutation(n)] + [int(f) for f in rng.choice(max(n, 1), size=n // 3)] if n else []
    seqs: list[list[int]] = [[] for _ in range(robot.num_arms)]
    for f in fruits:
        arms = np.flatnonzero(reach[f])
        if len(arms) and rng.random() < 0.9:
            seqs[int(rng.choice(arms))].append(f)
        else:
            seqs[int(rng.integers(robot.num_arms))].append(f)
    if rng.random() < 0.5:
        return Plan.from_arm_sequences(robot, seqs)
    queues: list[list[tuple[int, int]]] = [[] for _ in range(robot.num_groups)]
    for a, seq in enumerate(seqs):
        for f in seq:
            queues[int(robot.arm_group[a])].append((f, a))
    for q in queues:
        rng.shuffle(q)
    return Plan.from_lists(queues)
