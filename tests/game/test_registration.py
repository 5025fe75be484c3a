"""Standard registration: the Gymnasium id after `import harvestplan`, PettingZoo's factories and API tests."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from pettingzoo.test import api_test, parallel_api_test

from harvestplan.envs import ENV_ID, MAX_EPISODE_STEPS
from harvestplan.game import multiarm_harvest_v0
from harvestplan.sim.simulator import K_MAX


def test_gym_make_after_import_harvestplan_only():
    """The README one-liner works in a fresh interpreter and loads neither torch nor SB3."""
    code = ("import sys, gymnasium as gym, harvestplan; e = gym.make('harvestplan/MultiArmHarvest-v0', num_fruits=6, n_max=8); "
            "e.reset(seed=0); print(e.spec.max_episode_steps, 'torch' in sys.modules, 'stable_baselines3' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == [str(K_MAX), "False", "False"]


def test_import_harvestplan_registers_without_loading_the_game():
    """`import harvestplan` registers the id but leaves the env module (and numba) unloaded."""
    code = "import sys, gymnasium, harvestplan; print(harvestplan.ENV_ID in gymnasium.registry, 'harvestplan.game.env' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "False"]


def test_max_episode_steps_is_the_paper_k_max():
    """The spec's max_episode_steps is the simulator's k_max (2000)."""
    assert MAX_EPISODE_STEPS == K_MAX
    import gymnasium

    assert gymnasium.spec(ENV_ID).max_episode_steps == K_MAX


def test_pettingzoo_env_factory_passes_api_test():
    """multiarm_harvest_v0.env() (wrapped AEC) passes pettingzoo's api_test."""
    api_test(multiarm_harvest_v0.env(num_fruits=10, n_max=12), num_cycles=200)


def test_pettingzoo_parallel_env_passes_parallel_api_test():
    """multiarm_harvest_v0.parallel_env() passes pettingzoo's parallel_api_test."""
    parallel_api_test(multiarm_harvest_v0.parallel_env(num_fruits=10, n_max=12), num_cycles=400)


def test_parallel_env_matches_aec_env():
    """Same seed, same decisions: the parallel and the AEC env give the same rewards and end."""
    aec, par = multiarm_harvest_v0.raw_env(num_fruits=8, n_max=10), multiarm_harvest_v0.parallel_env(num_fruits=8, n_max=10)
    aec.reset(seed=3)
    obs, _ = par.reset(seed=3)
    rng = np.random.default_rng(0)
    aec_total = dict.fromkeys(aec.possible_agents, 0.0)
    par_total = dict.fromkeys(par.possible_agents, 0.0)
    while par.agents:
        agent = par.acting_agent
        assert aec.agent_selection == agent
        action = int(rng.choice(np.flatnonzero(obs[agent]["action_mask"])))
        aec.step(action)
        for a, r in aec.rewards.items():
            aec_total[a] += r
        obs, rew, _, _, _ = par.step(dict.fromkeys(par.agents, 0) | {agent: action})
        for a, r in rew.items():
            par_total[a] += r
    assert all(aec.terminations.values()) or all(aec.truncations.values())
    assert np.allclose([aec_total[a] for a in aec.possible_agents], [par_total[a] for a in par.possible_agents])
