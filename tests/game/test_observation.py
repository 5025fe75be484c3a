"""The state S_k: layout, coordinates, statuses, group features and the optional extras."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.game import MultiArmHarvestEnv, ObsLayout
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.generators import uniform_scene
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks


def test_layout_sizes_for_paper_robot(paper):
    """Faithful F = 4 + 10, U = 4; extras add 2A+1 fruit and 2+2M group features."""
    lay = ObsLayout.for_robot(paper, 50, False)
    assert (lay.fruit_feat, lay.group_feat, lay.num_groups, lay.size) == (14, 4, 2, 50 * 14 + 2 * 4 + 2)
    ext = ObsLayout.for_robot(paper, 50, True)
    assert (ext.fruit_feat, ext.group_feat) == (23, 10)
    assert len(ext.fruit_names) == ext.fruit_feat and len(ext.group_names) == ext.group_feat


def test_layout_slices_reshape_batched():
    """fruits()/groups()/deciding() split a batch of flat observations fruit-major."""
    lay = ObsLayout(3, 2, 2, 2, 4, 2, False, ("a", "b"), ("c", "d"))
    obs = np.arange(2 * lay.size, dtype=np.float32).reshape(2, lay.size)
    assert np.array_equal(lay.fruits(obs)[1, 2], obs[1, 4:6])
    assert np.array_equal(lay.groups(obs)[0, 1], obs[0, 8:10])
    assert np.array_equal(lay.deciding(obs), obs[:, 10:12])


def test_initial_state_features(paper, scene25):
    """Coordinates are normalised, statuses match the simulator, the upper group decides."""
    env = MultiArmHarvestEnv(scene=scene25, n_max=30)
    obs, _ = env.reset(seed=0)
    lay = env.obs_layout
    fr = lay.fruits(obs)
    b = paper.workspace_bounds()
    expected = (scene25.positions_m - b[:, 0]) / (b[:, 1] - b[:, 0])
    assert np.allclose(fr[:25, :3], expected, atol=1e-6)
    assert np.all(fr[:25, lay.fruit_index("status_is_0")] == 1.0)
    assert np.array_equal(lay.deciding(obs), [1.0, 0.0])
    assert np.all(lay.groups(obs) == 0.0)


def test_status_and_group_features_follow_decisions(scene25):
    """After decisions, w_k one-hots equal the simulator's statuses and u^j records the last pick."""
    env = MultiArmHarvestEnv(scene=scene25, n_max=25)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    lay = env.obs_layout
    for _ in range(12):
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, _, term, _, info = env.step(a)
        status = env.simulator.status
        onehot = lay.fruits(obs)[:, 4:4 + ks.invalid_status(env.robot.num_arms) + 1]
        assert np.array_equal(onehot.argmax(axis=1), status)
        gr = lay.groups(obs)[info["group"]]
        assert gr[0] == pytest.approx((info["fruit_id"] + 1) / 25)
        assert gr[1 + info["arm_local"]] == 1.0
        if term:
            break


def test_eta_feature_uses_axis_time(paper, scene25):
    """The extra time-to-reach feature is wait + max(t_x, t_z) from each arm's resting pose."""
    env = MultiArmHarvestEnv(scene=scene25, n_max=25, extra_features=True)
    env.reset(seed=0)
    obs, *_ = env.step(int(np.flatnonzero(env.action_masks())[0]))
    sim, lay = env.simulator, env.obs_layout
    t_ref = __import__("harvestplan.game.observation", fromlist=["x"]).reference_time_s(paper)
    a, f = 1, 7
    x0, z0 = ks.arm_xs(sim.state)[a], ks.beam_zs(sim.state)[sim.arm_group[a]]
    p = scene25.positions_m[f]
    eta = max(ks.arm_avails_s(sim.state)[a] - sim.now_s, 0.0) + max(
        axis_time(p[0] - x0, paper.axis_x.v_max_mps, paper.axis_x.a_max_mps2),
        axis_time(p[2] - z0, paper.axis_z.v_max_mps, paper.axis_z.a_max_mps2))
    fr = lay.fruits(obs)
    assert fr[f, lay.fruit_index(f"eta_arm{a}")] == pytest.approx(eta / t_ref, rel=1e-5)
    assert np.array_equal(fr[:25, lay.fruit_index("reach_arm0")], sim.reach[:, 0])
    assert fr[:25, lay.fruit_index("in_flight")].sum() == sim.in_flight.sum()


def test_undetected_fruit_is_hidden(paper):
    """A fruit that appears later is shown as invalid with zero coordinates until detected."""
    pos = uniform_scene(paper, 4, np.random.default_rng(0)).positions_m
    scene = Scene(pos, appear_time_s=np.array([0.0, 0.0, 0.0, 1e6]))
    env = MultiArmHarvestEnv(scene=scene, n_max=4)
    obs, _ = env.reset(seed=0)
    fr = env.obs_layout.fruits(obs)
    assert fr[3, 4 + ks.invalid_status(paper.num_arms)] == 1.0 and np.all(fr[3, :3] == 0.0)
    assert not env.joint_action_masks().reshape(4, -1)[3].any()
