"""The training presets (``harvestplan train --preset NAME``) as plain dicts that
:func:`harvestplan.learning.config.config_from_dict` completes and checks.

Each preset says what it is for, what budget it was sized to and which run it reproduces;
docs/learning.md gives the whole recipe of the shipped policy.
"""

from __future__ import annotations

from typing import Any

from harvestplan.errors import ConfigError

PRESETS = ("cpu", "paper", "cpu-expert", "cpu-pilot", "paper-method")
TRAIN_FAMILIES = ("uniform", "clustered", "clumps", "top-heavy", "branches", "sparse")
"""Families the ``cpu-expert`` preset trains on; the others (overlap, one-side, bottom-heavy, dense)
are held out for ``benchmarks/bench_quality.py``."""


def preset_dict(name: str) -> dict[str, Any]:
    """The preset ``name`` as a dict of config keys (raises ConfigError for an unknown name)."""
    if name == "paper-method":
        return _paper_method_dict()
    if name == "paper":
        # Sec. 4.1.2: 1e8 steps on a fixed 50-fruit layout, 1e6 with varying counts, 1e8 random.
        return {"preset": "paper", "eval_every_steps": 1_000_000, "checkpoint_every_steps": 1_000_000,
                "eval_scenes": 20, "ppo": {"n_envs": 16, "n_steps": 1024, "batch_size": 2048, "n_epochs": 10},
                "stages": [
                    {"name": "fixed-50", "mode": "fixed", "steps": 100_000_000, "min_fruits": 50, "max_fruits": 50},
                    {"name": "varying-counts", "mode": "counts", "steps": 1_000_000, "min_fruits": 20, "max_fruits": 50},
                    {"name": "random", "mode": "random", "steps": 100_000_000, "min_fruits": 20, "max_fruits": 50},
                ]}
    if name == "cpu":
        # <= 90 min on 2 cores: behaviour cloning of the LNS search's plans (about 15 min to record
        # 900 plans at 1 s each, 5-10 min to fit), then PPO fine-tuning through a short curriculum. The
        # shipped policy is step 180 k (the best evaluation) of this recipe run with a 600 k-step last stage,
        # whose later evaluations only got worse (127.0 at 620 k against 125.5): the last stage stops at 200 k.
        return {"preset": "cpu", "eval_every_steps": 20_000, "checkpoint_every_steps": 20_000, "eval_scenes": 16,
                # gamma 1: the undiscounted return is -0.1 * makespan (+ bonuses), the objective itself; with
                # Table 1's 0.95 the fine-tuning drifted from the cloned plans toward myopic (greedy-like) choices
                "ppo": {"n_envs": 8, "n_steps": 128, "batch_size": 256, "n_epochs": 4, "learning_rate": 5e-5,
                        "gamma": 1.0, "clip_range": 0.1, "ent_coef": 0.0, "target_kl": 0.02},
                # 100 LNS batches (10,000 moves) per plan: what 1 s of an idle core bought the shipped run, made a
                # deterministic stop (session 4) so the same seed records the same demonstrations under any load
                "bc": {"teacher": "lns", "episodes": 900, "teacher_iterations": 100, "epochs": 8},
                "stages": [
                    {"name": "fixed-50", "mode": "fixed", "steps": 10_000, "min_fruits": 50, "max_fruits": 50},
                    {"name": "varying-counts", "mode": "counts", "steps": 10_000, "min_fruits": 20, "max_fruits": 50},
                    {"name": "random", "mode": "random", "steps": 180_000, "min_fruits": 20, "max_fruits": 50,
                     "scene_kind": "mixed", "p_two_attempts": 0.1},
                ]}
    if name == "cpu-expert":
        # issue 11, one round of expert iteration (about 25 min on 2 cores): the shipped policy's own plans,
        # improved by ppo-search (policy sampling + local search, 1 s each), on the training families and
        # 10-50 fruits become the cloning targets of the same network; then PPO (gamma 1) on those families.
        return {"preset": "cpu-expert", "init_policy": "shipped", "eval_every_steps": 20_000,
                "checkpoint_every_steps": 20_000, "eval_scenes": 16,
                "ppo": {"n_envs": 8, "n_steps": 128, "batch_size": 256, "n_epochs": 4, "learning_rate": 3e-5,
                        "gamma": 1.0, "clip_range": 0.1, "ent_coef": 0.0, "target_kl": 0.02},
                "bc": {"teacher": "ppo-search", "episodes": 360, "teacher_budget_s": 1.0, "epochs": 4,
                       "learning_rate": 1e-4},
                "stages": [
                    {"name": "families", "mode": "random", "steps": 60_000, "min_fruits": 10, "max_fruits": 50,
                     "families": list(TRAIN_FAMILIES), "p_two_attempts": 0.1},
                ]}
    if name == "cpu-pilot":
        return _cpu_pilot_dict()
    raise ConfigError(f"unknown preset {name!r}; choose one of {list(PRESETS)}")


def _cpu_pilot_dict() -> dict[str, Any]:
    """Rollout expert iteration with DAgger from a policy (issue 11, session 5; docs/learning.md).

    From ``lns`` (the package's previous policy, ``policies/fruit_attention_lns``: LNS cloning and
    180 k PPO steps, what ``--preset cpu`` makes) the student drives scenes of the training
    families (10-200 fruits; the paper robot and apple12); states are labelled by a one-step lookahead whose
    candidates (the student's top 3 and greedy's choice) are completed by the student itself (one
    step of policy improvement; a label must gain 0.25 s); the labels of all rounds refit the network. No PPO (it never improved on a cloned policy here, docs/learning.md).
    """
    return {"preset": "cpu-pilot", "init_policy": "lns", "eval_scenes": 16,
            # the shipped policy's run (session 5, /work/runs/learn-pilot5c): 3 rounds of 60 episodes, the paper
            # robot and apple12 only, a KL anchor to the starting policy (runs with random robots and no anchor
            # did not beat the starting policy on the held-out benchmark, docs/learning.md)
            "expert": {"rounds": 3, "episodes": 60, "chunk": 6, "top_k": 3, "label_states": 40, "tie_s": 0.25,
                       "completion": "student", "paper_share": 0.85, "apple12_share": 0.15, "kl_coef": 1.0,
                       "epochs": 4, "learning_rate": 1e-4, "val_scenes": 2},
            "stages": [{"name": "families", "mode": "random", "steps": 0, "min_fruits": 10, "max_fruits": 50,
                        "families": list(TRAIN_FAMILIES)}]}


def _paper_method_dict() -> dict[str, Any]:
    """The paper's method as written (issue 12), at a budget one machine reaches across sessions.

    Fig. 4 network on the game env's S_k, pure PPO, Table 1's gamma 0.95 and lr 5e-4, eq. 12's
    value clipping with the policy's epsilon, the three stages of Sec. 4.1.2 in the paper's
    order (fixed 50-fruit layout, varying counts, random layouts of 20-50 fruits). The paper's
    1e8 / 1e6 / 1e8 steps are cut to 5e6 / 1e5 / 1.49e7 (2e7 in all); rollout sizes, batch,
    epochs and entropy are not in the paper (SB3-style values). A rollout is 2048 transitions
    (16 env copies x 128 steps, in this process: on a 2-core CPU the policy forward per step
    costs more than the simulator, so one batched forward over 16 envs beats one process per
    env; until step 850k of /work/runs/paper-method it was 2 processes x 1024, the same 2048);
    each update is 5 epochs of minibatches of 512.
    """
    return {"preset": "paper-method", "network": "paper", "observation": "game", "vec_env": "dummy",
            "device": "auto", "eval_every_steps": 100_000, "checkpoint_every_steps": 100_000,
            "snapshot_every_steps": 500_000, "eval_scenes": 16,
            "ppo": {"n_envs": 16, "n_steps": 128, "batch_size": 512, "n_epochs": 5, "learning_rate": 5e-4,
                    "gamma": 0.95, "clip_range": 0.2, "clip_range_vf": 0.2},
            "stages": [
                {"name": "fixed-50", "mode": "fixed", "steps": 5_000_000, "min_fruits": 50, "max_fruits": 50},
                {"name": "varying-counts", "mode": "counts", "steps": 100_000, "min_fruits": 20, "max_fruits": 50},
                {"name": "random", "mode": "random", "steps": 14_900_000, "min_fruits": 20, "max_fruits": 50},
            ]}
