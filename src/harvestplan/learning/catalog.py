"""The learned planners of this package, registered as one plugin (entry point ``learned``).

Its own module (as ``planners/catalog.py`` is for the search planners) so that the planner
modules need not know each other: ``search_planner`` builds on ``policy_planner``, and only
this catalog imports both.
"""

from __future__ import annotations

from collections.abc import Callable


def register(register_planner: Callable[..., None]) -> None:
    """Add ``ppo``, ``ppo-best-of-k`` and ``ppo-search(-replan)`` through ``register_planner``.

    The planner plugin entry point ``learned``; the policy file loads when a planner is made.
    """
    from harvestplan.learning.policy_planner import PPOBestOfKPlanner, PPOPlanner
    from harvestplan.learning.search_planner import PPOSearchPlanner
    from harvestplan.planners.replan import ReplanPlanner
    from harvestplan.planners.stop import MaxRuntime

    register_planner("ppo", PPOPlanner, "learned policy (PPO, per-fruit attention; shipped policy), greedy decoding",
                     extra="rl")
    register_planner("ppo-best-of-k", PPOBestOfKPlanner,
                     "learned policy, best of k sampled rollouts on the public scene (option k, default 8)", extra="rl")
    register_planner("ppo-search", PPOSearchPlanner,
                     "anytime search guided by the policy: sampled and mirrored rollouts, then local search (1 s)", extra="rl")
    register_planner("ppo-search-replan",
                     lambda **kw: ReplanPlanner(PPOSearchPlanner(**kw), replan_stop=MaxRuntime(0.3),
                                                name="ppo-search-replan"),
                     "ppo-search, replanning after failures and new detections (0.3 s per replan)", extra="rl",
                     options_of=PPOSearchPlanner)
