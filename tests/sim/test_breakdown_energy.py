"""Per-pick time split, concurrent RP time and the motion-visible energy model, all read from the trace."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene
from harvestplan.sim.breakdown import concurrent_rp_s, pick_breakdown
from harvestplan.sim.energy import MotionEnergyModel, motion_energy


@pytest.fixture(scope="module")
def run():
    robot = paper_robot()
    scene = make_scene(robot, 25, np.random.default_rng(5))
    return get_planner("greedy").solve(robot, scene, seed=0).result


def test_pick_split_adds_up_to_the_pick_time(run):
    """Motion + gripper + avoid + every wait cause = the attempt's pick time, for every attempt."""
    rows = pick_breakdown(run.trace)
    assert len(rows) == run.attempts
    for r in rows:
        parts = r["motion_s"] + r["gripper_s"] + r["avoid_s"] + sum(v for k, v in r.items() if k.startswith("wait_"))
        assert parts == pytest.approx(r["pick_s"], abs=1e-6)
        assert r["gripper_s"] == pytest.approx(5.0)  # Table 1: t_grasp 3 s + t_place 2 s


def test_move_energy_formula():
    """One move: (m v_peak^2 + F d + m g lift) / efficiency; nothing for no motion, nothing back for lowering."""
    m = MotionEnergyModel()
    v_peak = min(0.3, np.sqrt(1.0 * 0.5))
    up = m.move_j("z", 0.0, 0.5, 0.3, 1.0)
    down = m.move_j("z", 0.5, 0.0, 0.3, 1.0)
    assert up == pytest.approx((m.mass_z_kg * v_peak**2 + m.friction_z_n * 0.5 + m.mass_z_kg * 9.81 * 0.5) / m.efficiency)
    assert up - down == pytest.approx(m.mass_z_kg * 9.81 * 0.5 / m.efficiency)
    assert m.move_j("x", 1.0, 1.0, 0.25, 1.0) == 0.0


def test_motion_energy_parts(run):
    """Axis parts sum to the motion part; static part = standby + holding over the makespan + gripper time."""
    e = motion_energy(run.trace, run.makespan_s)
    assert e["motion"] == pytest.approx(e["x"] + e["y"] + e["z"]) and e["motion"] > 0
    m = MotionEnergyModel()
    static = ((m.standby_power_w + 2 * m.hold_z_power_w) * run.makespan_s + m.gripper_power_w * 5.0 * run.attempts) / 3600
    assert e["static"] == pytest.approx(static)
    assert e["total"] == pytest.approx(e["motion"] + e["static"])


def test_concurrent_rp_is_nonnegative_and_zero_with_one_arm_per_group(run):
    """(RP, RP) time is >= 0, and 0 when each group uses a single arm."""
    assert concurrent_rp_s(run.trace) >= 0.0
    robot = paper_robot()
    scene = make_scene(robot, 8, np.random.default_rng(1))
    from harvestplan.sim.plan import Plan, execute_plan

    reach = robot.reach_matrix(scene.positions_m)
    queues = [[], []]
    for f in range(scene.num_fruits):
        for arm in (0, 2):
            if reach[f, arm]:
                queues[int(robot.arm_group[arm])].append((f, arm))
                break
    res = execute_plan(robot, scene, Plan.from_lists(queues))
    assert concurrent_rp_s(res.trace) == 0.0
