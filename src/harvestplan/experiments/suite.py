"""The reproduction suite: which jobs make up the paper's tables and the experiments beyond.

``SuiteConfig.full()`` is the committed report (docs/results/); ``SuiteConfig.quick()``
finishes in a few minutes (CI). Planners that are not registered (for example ``ppo`` when
no policy ships) are left out and the report says so.

How the paper's protocol maps to jobs (docs/results/README.md repeats this):

* Table 2 (static), as the paper states it ("each layout was run five times"): for 25 and 50
  fruits, ``table2_layouts`` layout(s) (layout seed 0), every planner ``runs`` times with
  planner seed = run index; max/min/mean/variance over the runs. What varies between runs
  is only the planner's seed: the GA's population and operators, the random planner's
  choices, the sampled policy's actions; deterministic planners repeat themselves.
* Table 2b (static, five layouts): ``runs`` different layouts (layout seed = run index), each
  planner once per layout (the protocol of the earlier reports; the paper's claim that its
  method generalises over layouts).
* Table 3 (dynamic), as the paper states it ("tested three times on each layout"): layout 0
  with the paper's failures (each fruit needs two attempts with probability 0.2), ``rounds``
  tests; what varies between rounds is which fruits need a second attempt (failure draw =
  round index) and the planner's seed; total time, time per attempt, remaining.
* Table 4: the per-pick breakdown of round II at 25 fruits; Table 5: energy per round.
* Fig. 6: end-effector paths of run 1 at 25 and 50 fruits, for [32] and PPO; Gantt charts.
"""

from __future__ import annotations

from dataclasses import dataclass

from harvestplan.experiments.jobs import Job


@dataclass(frozen=True)
class SuiteConfig:
    """Sizes, seeds and planners of a reproduction run."""

    robot: str = "paper"
    kind: str = "uniform"
    paper_sizes: tuple[int, ...] = (25, 50)
    runs: int = 5
    rounds: int = 3
    p_two_attempts: float = 0.2
    table2_layouts: int = 1
    paper_planners: tuple[str, ...] = ("random", "tao-ga", "tao-ga-coop", "ppo-paper", "ppo-paper-sampled", "ppo")
    extra_planners: tuple[str, ...] = ("greedy", "ppo-best-of-k", "tao-ga-replan", "best", "cpsat")
    dynamic_planners: tuple[str, ...] = ("tao-ga", "tao-ga-coop", "ppo-paper", "ppo", "greedy", "ppo-best-of-k",
                                         "tao-ga-replan", "best-replan")
    scale_sizes: tuple[int, ...] = (25, 50, 100, 200)
    scale_layouts: int = 3
    scale_planners: tuple[str, ...] = ("random", "greedy", "tao-ga", "ppo", "best")
    many_arm_robot: str = "apple12"
    many_arm_sizes: tuple[int, ...] = (50, 100)
    many_arm_planners: tuple[str, ...] = ("random", "greedy", "tao-ga", "best")
    fail_rates: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.4)
    fail_size: int = 50
    fail_planners: tuple[str, ...] = ("tao-ga", "tao-ga-replan", "greedy", "ppo")
    noise_sigmas_m: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05)
    noise_size: int = 50
    noise_planners: tuple[str, ...] = ("tao-ga", "greedy", "ppo")
    stop: str = "evaluations=60000"  # the demo's stop: work, not wall time, so the tables do not depend on the machine

    @classmethod
    def full(cls) -> SuiteConfig:
        """The committed report's settings."""
        return cls()

    @classmethod
    def quick(cls) -> SuiteConfig:
        """A few minutes on 2 cores: fewer runs, sizes and budgets."""
        return cls(runs=2, rounds=2, extra_planners=("greedy", "tao-ga-replan", "cpsat"),
                   dynamic_planners=("tao-ga", "ppo-paper", "ppo", "greedy", "tao-ga-replan"), scale_sizes=(25, 50, 100),
                   scale_layouts=1, scale_planners=("random", "greedy", "tao-ga", "ppo"), many_arm_sizes=(50,),
                   many_arm_planners=("greedy", "tao-ga"), fail_rates=(0.0, 0.2, 0.4), fail_size=25,
                   noise_sigmas_m=(0.0, 0.02), noise_size=25, stop="evaluations=12000")


def _jobs(cfg: SuiteConfig, planners, robot, sizes, layouts, setting, registered) -> list[Job]:  # noqa: ANN001
    return [
        Job(robot, n, r, p, r, cfg.kind, setting, cfg.stop)
        for n in sizes for r in range(layouts) for p in planners if p in registered
    ]


def suite_jobs(cfg: SuiteConfig, registered: set[str]) -> dict[str, list[Job]]:
    """The jobs of each report section, keyed by section name."""
    paper = [p for p in cfg.paper_planners + cfg.extra_planners if p in registered]
    sections = {
        "table2": [Job(cfg.robot, n, lay, p, r, cfg.kind, "static", cfg.stop)
                   for n in cfg.paper_sizes for lay in range(cfg.table2_layouts) for r in range(cfg.runs) for p in paper],
        "table2_layouts": _jobs(cfg, paper, cfg.robot, cfg.paper_sizes, cfg.runs, "static", registered),
        "table3": [Job(cfg.robot, n, 0, p, r, cfg.kind, f"retries:{cfg.p_two_attempts}" + (f"#{r}" if r else ""),
                       cfg.stop)
                   for n in cfg.paper_sizes for r in range(cfg.rounds) for p in cfg.dynamic_planners if p in registered],
        "scale": _jobs(cfg, cfg.scale_planners, cfg.robot, cfg.scale_sizes, cfg.scale_layouts, "static", registered),
        "many_arm": _jobs(cfg, cfg.many_arm_planners, cfg.many_arm_robot, cfg.many_arm_sizes, cfg.scale_layouts,
                          "static", registered),
        "failure": [j for p in cfg.fail_rates
                    for j in _jobs(cfg, cfg.fail_planners, cfg.robot, (cfg.fail_size,), cfg.scale_layouts, f"fail:{p}", registered)],
        "noise": [j for s in cfg.noise_sigmas_m
                  for j in _jobs(cfg, cfg.noise_planners, cfg.robot, (cfg.noise_size,), cfg.scale_layouts, f"noise:{s}", registered)],
    }
    return sections


def missing_planners(cfg: SuiteConfig, registered: set[str]) -> list[str]:
    """Planners the suite asks for that are not registered."""
    wanted = set(cfg.paper_planners + cfg.extra_planners + cfg.dynamic_planners + cfg.scale_planners + cfg.many_arm_planners
                 + cfg.fail_planners + cfg.noise_planners)
    return sorted(wanted - registered)
