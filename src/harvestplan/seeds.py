"""Every random stream of the package, named in one place.

A run's randomness comes from a few user seeds (``--seed``, a training config's ``seed`` and
``eval_seed``, an experiment's ``layout_seed``); each consumer derives its own stream from
them here, so two consumers never share a stream by accident and a new one is added where
the others are. Streams keyed by a list (``default_rng([seed, salt])``) are independent of
``default_rng(seed)``; the integer offsets keep older runs reproducible.

==========================  ==================================  ================================
stream                      derived from                        used for
==========================  ==================================  ================================
:func:`layout_rng`          ``seed``                            a generated scene's layout (CLI)
:func:`retries_rng`         ``[seed, 1]``                       the retries of a dynamic scene
:func:`held_out_rng`        ``first_seed + i``                  held-out evaluation scene ``i``
:func:`fixed_layout_rng`    ``[seed, 7]``                       the curriculum's fixed layout
:func:`curriculum_rng`      ``[layout_seed, env_seed, 11]``     one env copy's curriculum scenes
:func:`teacher_rng`         ``[seed, 23]``                      a teacher's choices (demos)
:func:`student_rng`         ``[seed, 99]``                      the student's samples (DAgger)
:func:`demo_seed`           ``seed + 77``                       the first demonstrations
:func:`dagger_demo_seed`    ``seed + 100 + round``              a DAgger round's demonstrations
:func:`env_copy_seed`       ``env_seed * 1000 + copy``          a vectorised env copy
:func:`ppo_seed`            ``seed + env_seed``                 SB3's own seed of a stage model
:func:`job_layout_rng`      ``[layout_seed, num_fruits]``       an experiment job's layout (and bench_quality's)
:func:`job_retries_rng`     ``[layout_seed, num_fruits, 1]``    bench_quality's retries of that layout
:func:`job_dynamics_rng`    ``[layout_seed, num_fruits, 99]``   that job's retries / detections
:func:`job_draw_rng`        ``[layout_seed, num_fruits, 99, d]``  that job's failure draw ``d``
:func:`detections_rng`      ``[seed, 2]``                       a robot scene's late detections
:func:`noise_rng`           ``[seed, 3]``                       a robot scene's position noise
:func:`expert_rng`          ``[seed, 31, round, chunk]``        an expert-iteration chunk's tasks
:func:`validation_rng`      ``[5_000_000 + i, n, 31]``          expert iteration's validation scenes
==========================  ==================================  ================================

Planners and the game take their generator from the caller (``solve(seed=...)``,
``env.reset(seed=...)``); numba searches seed their own generator from it.
"""

from __future__ import annotations

import numpy as np

RETRIES_SALT = 1
DETECTIONS_SALT = 2
NOISE_SALT = 3
FIXED_LAYOUT_SALT = 7
CURRICULUM_SALT = 11
TEACHER_SALT = 23
STUDENT_SALT = 99
JOB_DYNAMICS_SALT = 99
DEMO_OFFSET = 77
DAGGER_DEMO_OFFSET = 100
ENV_COPY_STRIDE = 1000
EXPERT_SALT = 31
VALIDATION_FIRST_SEED = 5_000_000


def layout_rng(seed: int) -> np.random.Generator:
    """A generated scene's layout."""
    return np.random.default_rng(seed)


def retries_rng(seed: int) -> np.random.Generator:
    """The retries of a dynamic scene whose layout came from ``seed``."""
    return np.random.default_rng([seed, RETRIES_SALT])


def held_out_rng(first_seed: int, i: int) -> np.random.Generator:
    """Held-out evaluation scene ``i`` of a range starting at ``first_seed``."""
    return np.random.default_rng(first_seed + i)


def fixed_layout_rng(seed: int) -> np.random.Generator:
    """The curriculum's fixed layout (stages ``fixed`` and ``counts``)."""
    return np.random.default_rng([seed, FIXED_LAYOUT_SALT])


def curriculum_rng(layout_seed: int, env_seed: int) -> np.random.Generator:
    """The curriculum scenes of one env copy."""
    return np.random.default_rng([layout_seed, env_seed, CURRICULUM_SALT])


def teacher_rng(seed: int) -> np.random.Generator:
    """A teacher's choices while demonstrations are recorded."""
    return np.random.default_rng([seed, TEACHER_SALT])


def student_rng(seed: int) -> np.random.Generator:
    """The student's sampled decisions in DAgger rounds."""
    return np.random.default_rng([seed, STUDENT_SALT])


def demo_seed(seed: int) -> int:
    """Seed of the first demonstrations of a training run."""
    return seed + DEMO_OFFSET


def dagger_demo_seed(seed: int, round_no: int) -> int:
    """Seed of DAgger round ``round_no``'s demonstrations."""
    return seed + DAGGER_DEMO_OFFSET + round_no


def env_copy_seed(env_seed: int, copy: int) -> int:
    """Seed of vectorised env copy ``copy`` of a stage."""
    return env_seed * ENV_COPY_STRIDE + copy


def ppo_seed(seed: int, env_seed: int) -> int:
    """SB3's seed of the model built for a stage."""
    return seed + env_seed


def job_layout_rng(layout_seed: int, num_fruits: int) -> np.random.Generator:
    """An experiment job's layout (shared by every planner and setting of that seed)."""
    return np.random.default_rng([layout_seed, num_fruits])


def job_retries_rng(layout_seed: int, num_fruits: int) -> np.random.Generator:
    """Retries of a ``(layout_seed, num_fruits)`` layout (``benchmarks/bench_quality.py``'s dynamic scenes)."""
    return np.random.default_rng([layout_seed, num_fruits, RETRIES_SALT])


def job_dynamics_rng(layout_seed: int, num_fruits: int) -> np.random.Generator:
    """An experiment job's retries and late detections."""
    return np.random.default_rng([layout_seed, num_fruits, JOB_DYNAMICS_SALT])


def job_draw_rng(layout_seed: int, num_fruits: int, draw: int) -> np.random.Generator:
    """Failure draw ``draw`` of an experiment job (the same layout, Table 3's rounds: ``retries:0.2#1``)."""
    return np.random.default_rng([layout_seed, num_fruits, JOB_DYNAMICS_SALT, draw])


def detections_rng(seed: int) -> np.random.Generator:
    """The late detections of an online robot's scene (:func:`harvestplan.online.robot.robot_scene`)."""
    return np.random.default_rng([seed, DETECTIONS_SALT])


def noise_rng(seed: int) -> np.random.Generator:
    """The position noise of an online robot's scene."""
    return np.random.default_rng([seed, NOISE_SALT])


def expert_rng(seed: int, round_no: int, chunk: int) -> np.random.Generator:
    """Robots, scenes and labelled states of one expert-iteration chunk (:mod:`harvestplan.learning.expert`)."""
    return np.random.default_rng([seed, EXPERT_SALT, round_no, chunk])


def validation_rng(i: int, num_fruits: int) -> np.random.Generator:
    """Expert iteration's validation scene ``i`` of ``num_fruits`` (disjoint from training and bench seeds)."""
    return np.random.default_rng([VALIDATION_FIRST_SEED + i, num_fruits, EXPERT_SALT])
