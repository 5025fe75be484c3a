"""The search and rule planners of this package, registered as one plugin (entry point ``builtin``)."""

from __future__ import annotations

from collections.abc import Callable


def register(register_planner: Callable[..., None]) -> None:
    """Add the rule, greedy, GA, LNS and CP-SAT planners through ``register_planner(name, factory, description)``."""
    from harvestplan.planners import best, cpsat, exact, greedy, lns, replan, rules, sim_ga, tao_ga
    from harvestplan.planners.stop import MaxRuntime

    register_planner("random", rules.RandomPlanner, "uniformly random valid decisions (the paper's random row)")
    register_planner("nearest", rules.NearestPlanner, "nearest available fruit for the arm that can start soonest")
    register_planner("greedy", greedy.GreedyPlanner,
                     "earliest grasp end with one-step lookahead, each candidate timed by the simulator (online)")
    register_planner("greedy-plan", greedy.GreedyOfflinePlanner, "the greedy rule run once; its plan executed as fixed")
    register_planner("tao-ga", tao_ga.TaoGAPlanner,
                     "double-chromosome GA of ref. [32] with MTSP fitness, paper parameters, no replanning")
    register_planner("tao-ga-replan", lambda **kw: replan.ReplanPlanner(tao_ga.TaoGAPlanner(**kw)),
                     "tao-ga, replanning the remaining fruits after failures and new detections",
                     options_of=tao_ga.TaoGAPlanner)
    register_planner("tao-ga-coop", sim_ga.TaoGACoopPlanner,
                     "GA of ref. [32], fitness by its cooperation rules (waits, avoidance) via the simulator kernel")
    register_planner("sim-ga", sim_ga.SimGAPlanner, "the GA of ref. [32] with simulator fitness, seeded with greedy")
    register_planner("sim-ga-replan", lambda **kw: replan.ReplanPlanner(sim_ga.SimGAPlanner(**kw), replan_stop=MaxRuntime(0.5)),
                     "sim-ga, replanning after failures and new detections (0.5 s per replan)",
                     options_of=sim_ga.SimGAPlanner)
    register_planner("lns", lns.LNSPlanner, "greedy start + simulator-in-the-loop local search (default stop: 2 s)")
    register_planner("best", best.BestPlanner, "anytime best-known reference: best of greedy/tao-ga/sim-ga, then LNS (default stop: 4 s)")
    register_planner("best-replan", lambda **kw: replan.ReplanPlanner(best.BestPlanner(**kw), replan_stop=MaxRuntime(0.5)),
                     "best, replanning after failures and new detections (0.5 s per replan)",
                     options_of=best.BestPlanner)
    register_planner("cpsat", cpsat.CPSATPlanner,
                     "CP-SAT on a relaxation (beams as machines): a plan and a proven makespan lower bound "
                     "(default stop: 5 s)", extra="cpsat")
    register_planner("exact", exact.ExactPlanner,
                     "branch and bound over the simulator's decisions: the proven optimum, or best plan + bound "
                     "(default stop: 10 s)")
