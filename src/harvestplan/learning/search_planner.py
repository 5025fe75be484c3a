"""``ppo-search``: an anytime search guided by the learned policy (issue 11).

From any planning state (the start of a run, or the middle of one when it replans):

1. **Policy sampling** (POMO-style multiple starts): rollouts of the policy in batches on
   a simulator of the public scene: the first is greedy decoding, the others sample the
   policy's softmax at temperatures cycling through ``temperatures``. When the state is the
   robot's ready pose and the robot is mirror-symmetric along x, every other batch runs on
   the **mirrored** scene (``x -> x_min + x_max - x``, arms of a beam swapped), a symmetry
   augmentation that shows the policy a different but equivalent problem; its plan is mapped
   back and scored on the real one.
2. **Local search** (:func:`harvestplan.planners.lns.improve`) from the best rollout for the
   rest of the budget; with ``starts > 1`` from each of the best distinct rollouts, the budget
   split evenly or, with ``race_share``, raced: the starts share that part of the budget and the
   one that got furthest continues with the rest (the allocation measured in docs/benchmarks.md,
   "Session 6 (issue 11, learn)").
3. **Kicks** (``kicks``, off by default): the policy as the repair of an iterated local search
   (:mod:`harvestplan.learning.policy_kicks`): the best plan's first decisions are kept, its tail
   is resampled by ``batch`` policy rollouts, and the shortest completion gets ``kick_moves``
   local-search moves; it replaces the best plan when shorter (docs/benchmarks.md, "Session 9
   (issue 11, learn)").

With ``greedy_starts`` (off by default) the shortest distinct greedy plans over ``best``'s seven
lookaheads (:func:`harvestplan.planners.greedy.greedy_starts`, the starts ``best`` races on
scenes above 60 fruits) join the rollouts as candidate starts of step 2.

When the budget cannot hold even one greedy rollout (measured on the planner's previous
call: a short replan of a large scene), the local search starts from the greedy rule's plan.

Every candidate is timed by the one simulator kernel. Stopping: the time budget
(``budget_s``, or the runtime term of the caller's ``stop``: ``sample_share`` of it for sampling, at
least the greedy rollouts; a sampled batch predicted to overrun the share is not started) or, for runs that repeat exactly across machines, work:
``sample_batches`` sampled batches and ``max_evaluations`` local-search moves (then ``kicks`` kicks of
``kick_moves`` moves each; under a time budget the kicks get ``kick_share`` of it).

The planner is a :class:`harvestplan.planners.state.StatePlanner`, so ``ppo-search-replan``
(:class:`harvestplan.planners.replan.ReplanPlanner`) replans with it after failures.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harvestplan.errors import ConfigError
from harvestplan.learning.policy_files import check_robot, load_policy, policy_provenance, shipped_policy_path, token_limit
from harvestplan.learning.policy_kicks import KernelPlan, disagreements, kick
from harvestplan.learning.policy_planner import PolicyRunner, warm_network
from harvestplan.planners.best import BEST_LOOKAHEADS
from harvestplan.planners.greedy import greedy_plan, greedy_starts
from harvestplan.planners.lns import LNSParams, improve
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import (
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    StoppingCriterion,
    is_deterministic,
    time_left_s,
)
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim import state as ks
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import invalid_status

if TYPE_CHECKING:  # torch loads only when a policy is loaded
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy


def simulator_at(state: PlanningState) -> Simulator:
    """A trace-free simulator of the planner's view in the state ``state`` (what rollouts run on)."""
    k = state.kernel
    scene = Scene(state.pos, attempts_needed=k.need, appear_time_s=k.appear)
    sim = Simulator(state.robot, scene, k_max=state.k_max, record_trace=False)
    sim.reach = k.reach
    sim.state = ks.with_dynamic_copies(k)
    sim._deciding = int(ks.call(core.advance, sim.state))  # the state was taken at a decision point: whose?
    return sim


def mirror_symmetric(robot: Robot) -> bool:
    """True when mirroring x (and the arm order of each beam) maps the robot onto itself."""
    b = robot.workspace_bounds()
    s = b[0, 0] + b[0, 1]
    for g in robot.groups:
        for a, m in zip(g.arms, reversed(g.arms)):
            if abs(a.x_min_m - (s - m.x_max_m)) > 1e-9 or abs(a.home_x - (s - m.home_x)) > 1e-9:
                return False
    return True


def _at_start(state: PlanningState) -> bool:
    st = ks.statuses(state.kernel)
    return state.now_s == 0.0 and not np.any((st >= 1) & (st < invalid_status(state.robot.num_arms)))


class PPOSearchPlanner(StatePlanner):
    """Policy sampling (multiple starts, temperatures, mirror augmentation), then local search.

    Args:
        budget_s: Planning time when the caller gives none.
        max_evaluations: Stop on work instead of time: ``sample_batches`` sampled batches, then
            this many local-search moves (each one simulator evaluation); None: the time budget.
        batch: Rollouts per sampled batch.
        sample_share: Share of the time budget for policy sampling (at least the greedy rollouts run).
        sample_batches: Sampled batches when ``max_evaluations`` is set.
        temperatures: Softmax temperatures of the sampled rollouts, cycled.
        mirror: Use the x-mirror augmentation when it applies.
        policy: Policy file (default: the shipped policy).
        runner: An already built :class:`PolicyRunner`.
        max_tokens: As for ``ppo`` (None: the policy's ``n_max``; 0: all fruits).
        starts: Local searches, each from one of the best rollouts (distinct makespans), the
            budget split evenly (or raced, ``race_share``); the best result is returned.
        race_share: With ``starts > 1``: the share of the budget the starts get together in a
            race; the leader then continues with the rest (0: an even split, no race).
        lns_cycle, lns_t0_frac: The local search's annealing schedule (:class:`LNSParams`:
            batches of 100 moves per cycle, start temperature as a share of the makespan).
        kicks: Policy repairs of the best plan after the local search (0: none); under a time
            budget at most this many, in the last ``kick_share`` of it.
        kick_moves: Local-search moves after each kick (a multiple of the 100-move batch).
        kick_cut: A kick keeps the plan's first k decisions, k uniform in the first ``kick_cut`` of them.
        kick_share: Under a time budget, the share of it the kicks get.
        kick_window: A kick's policy makes this many decisions after the cut and the plan's own queues
            follow (0: the policy completes the plan; :func:`policy_kicks.kick`).
        kick_disagree: Cut only where the best plan's decision differs from the policy's greedy choice
            (:func:`policy_kicks.disagreements`, recomputed when the best plan changes).
        greedy_starts: This many shortest distinct greedy plans (``best``'s lookaheads) join the
            rollouts as candidate starts (0: none); they run before the rollouts and count against
            the sampling share (under a time budget the lookaheads after the first stop at half of it).
    """

    name = "ppo-search"

    def warm_up(self) -> None:
        """Compile the kernels this planner runs, the policy network's included, before the clock starts."""
        super().warm_up()
        warm_network()

    def provenance(self) -> dict[str, Any]:
        """The policy file's identity (:func:`policy_provenance`)."""
        return policy_provenance(self._source()[1])

    def __init__(self, budget_s: float = 1.0, max_evaluations: int | None = None, batch: int = 8,
                 sample_share: float = 0.15, sample_batches: int = 2, temperatures: tuple[float, ...] = (1.0, 0.5, 1.5),
                 mirror: bool = True, policy: str | Path | None = None, runner: PolicyRunner | None = None,
                 max_tokens: int | None = None, starts: int = 1, lns_cycle: int = 100,
                 lns_t0_frac: float = 0.005, race_share: float = 0.0, kicks: int = 0, kick_moves: int = 2000,
                 kick_cut: float = 0.8, kick_share: float = 0.3, greedy_starts: int = 0,
                 kick_window: int = 0, kick_disagree: bool = False) -> None:
        if int(greedy_starts) < 0:
            raise ConfigError(f"ppo-search needs greedy_starts >= 0 (greedy plans among the starts), got {greedy_starts}")
        self.greedy_starts = int(greedy_starts)
        if int(starts) < 1:
            raise ConfigError(f"ppo-search needs starts >= 1 (rollouts polished by the local search), got {starts}")
        self.starts = int(starts)
        if not 0.0 <= float(race_share) < 1.0:
            raise ConfigError(f"ppo-search needs 0 <= race_share < 1 (the starts' share of a race), got {race_share}")
        self.race_share = float(race_share)
        if int(kicks) < 0 or int(kick_moves) < 100 or not 0.0 < float(kick_cut) <= 1.0 or not 0.0 < float(kick_share) < 1.0:
            raise ConfigError("ppo-search needs kicks >= 0, kick_moves >= 100, 0 < kick_cut <= 1 and 0 < kick_share < 1, "
                              f"got {kicks}, {kick_moves}, {kick_cut}, {kick_share}")
        self.kicks, self.kick_moves, self.kick_cut, self.kick_share = int(kicks), int(kick_moves), float(kick_cut), float(kick_share)
        if int(kick_window) < 0:
            raise ConfigError(f"ppo-search needs kick_window >= 0 (the policy's decisions in a kick; 0: the whole tail), got {kick_window}")
        self.kick_window, self.kick_disagree = int(kick_window), bool(kick_disagree)
        self.lns_params = LNSParams(t0_frac=float(lns_t0_frac), batch=100, cycle=int(lns_cycle))
        if not budget_s > 0 or int(batch) < 1 or not 0.0 <= sample_share <= 1.0 or not temperatures:
            raise ConfigError("ppo-search needs budget_s > 0, batch >= 1, 0 <= sample_share <= 1 and temperatures")
        if max_evaluations is not None and int(max_evaluations) < 0 or int(sample_batches) < 0:
            raise ConfigError(f"max_evaluations and sample_batches must be >= 0, got {max_evaluations}, {sample_batches}")
        self.sample_batches = int(sample_batches)
        self.budget_s, self.batch, self.sample_share = float(budget_s), int(batch), float(sample_share)
        self.max_evaluations = None if max_evaluations is None else int(max_evaluations)
        self.temperatures, self.mirror = tuple(float(t) for t in temperatures), bool(mirror)
        self.policy_path, self._runner, self.max_tokens = policy, runner, max_tokens
        self._s_per_pick: float | None = None  # measured wall time of a greedy rollout per open fruit
        self._loaded = None if runner is not None else load_policy(policy)

    def _source(self) -> tuple[MaskableActorCriticPolicy, dict[str, Any]]:
        """The policy module and metadata: the loaded file's, or the given runner's."""
        if self._loaded is not None:
            return self._loaded
        assert self._runner is not None, "a PPOSearchPlanner holds a loaded policy or a runner"
        return self._runner.policy, self._runner.meta

    def _runner_for(self, robot: Robot) -> PolicyRunner:
        import torch as th

        th.set_num_threads(1)
        if self._runner is None or self._runner.robot is not robot:
            module, meta = self._source()
            check_robot(meta, robot, str(self.policy_path or shipped_policy_path()))
            self._runner = PolicyRunner(module, meta, robot, max_tokens=token_limit(meta, self.max_tokens))
        return self._runner

    def _rollouts(self, runner: PolicyRunner, base: Simulator, pos: np.ndarray, temps: np.ndarray,
                  rng: np.random.Generator, flip: bool, max_steps: int | None = None) -> list[KernelPlan]:
        """Roll out ``len(temps)`` policies (temperature 0 = greedy), each for at most ``max_steps`` decisions
        (None: to the end of the run); plans in kernel form (global arm ids)."""
        sims = [base.copy(record_trace=False) for _ in temps]
        queues: list[list[list[tuple[int, int]]]] = [[[] for _ in range(base.num_groups)] for _ in temps]
        off = base.grp_off
        live, steps = list(range(len(temps))), 0
        while live and (max_steps is None or steps < max_steps):
            steps += 1
            lg = runner.logits([sims[i] for i in live], pos)
            for row, i in enumerate(live):
                s, t = sims[i], temps[i]
                if t <= 0:
                    a = int(np.argmax(lg[row]))
                else:
                    z = lg[row] / t
                    p = np.exp(z - z.max())
                    a = int(rng.choice(len(p), p=p / p.sum()))
                f, arm = divmod(a, runner.M)
                g = s.deciding_group
                n_arms = int(off[g + 1] - off[g])
                queues[i][g].append((f, int(off[g]) + (n_arms - 1 - arm if flip else arm)))
                s.decide(f, arm)
            live = [i for i in live if not sims[i].done]
        return [Plan.from_lists(q).to_arrays() for q in queues]

    def _sample(self, runner: PolicyRunner, state: PlanningState, rng: np.random.Generator, t0: float, budget: float,
                fixed_work: bool) -> tuple[list[tuple[float, KernelPlan]], int]:
        """Policy rollouts (greedy, mirrored, then sampled batches); returns (makespan, plan) pairs and the count."""
        base, pos = simulator_at(state), state.pos
        sims = [(base, pos, False)]
        if self.mirror and _at_start(state) and mirror_symmetric(state.robot):
            b = state.robot.workspace_bounds()
            mpos = pos.copy()
            mpos[:, 0] = b[0, 0] + b[0, 1] - mpos[:, 0]
            sims.append((simulator_at(PlanningState.from_scene(state.robot, Scene(mpos, appear_time_s=state.kernel.appear),
                                                               k_max=state.k_max)), mpos, True))
        num_open = len(state.open_fruits())
        if not fixed_work and self._s_per_pick is not None and num_open * self._s_per_pick > budget:
            # not even one policy rollout fits the budget (a short replan of a large scene): the search starts
            # from the greedy rule's plan instead
            q = greedy_plan(state)[:3]
            return [(state.makespan(*q), q)], 0
        found: list[tuple[float, KernelPlan]] = []
        k = 0
        while True:
            # batch 0 (and 1 when mirrored): greedy decoding; then sampled batches at cycling temperatures
            sim0, p0, flip = sims[k % len(sims)]
            temps = np.zeros(1) if k < len(sims) else np.array(
                [self.temperatures[(j + k) % len(self.temperatures)] for j in range(self.batch)])
            if not fixed_work and k >= len(sims) and self._s_per_pick is not None and (
                    time.perf_counter() - t0 + len(temps) * num_open * self._s_per_pick > self.sample_share * budget):
                # the next batch would overrun the sampling share: a batch of b rollouts costs about b greedy
                # ones (measured: 7.3-7.4 at 50 and 100 fruits for b = 8), so it is not started
                return found, len(found)
            t_batch = time.perf_counter()
            for q in self._rollouts(runner, sim0, p0, temps, rng, flip):
                if k == 0:
                    self._s_per_pick = (time.perf_counter() - t_batch) / max(num_open, 1)
                found.append((state.makespan(*q), q))
            k += 1
            if (k >= len(sims) + self.sample_batches) if fixed_work else (
                    time.perf_counter() - t0 >= self.sample_share * budget):
                return found, len(found)

    def _starts(self, found: list[tuple[float, KernelPlan]]) -> list[tuple[float, KernelPlan]]:
        """The ``starts`` best rollouts with distinct makespans, best first."""
        out: list[tuple[float, KernelPlan]] = []
        for ms, q in sorted(found, key=lambda c: c[0]):
            if not out or ms > out[-1][0] + 1e-9:
                out.append((ms, q))
            if len(out) == self.starts:
                break
        return out

    def _polish(self, state: PlanningState, starts: list[tuple[float, KernelPlan]], rng: np.random.Generator,
                stop: StoppingCriterion | None, caller_s: float | None, left: float) -> tuple[KernelPlan, float, int, int]:
        """Local search from the starts; the best result, the moves and searches made.

        With ``race_share = 0`` the budget is split evenly between the starts. Otherwise a race:
        each start first gets ``race_share / starts`` of the budget, then the start that has reached
        the shortest makespan continues with the rest (its search resumes from its plan).
        """
        best, best_ms = starts[0][1], starts[0][0]
        if self.max_evaluations == 0 or left <= 0:
            return best, best_ms, 0, 0
        if stop is not None and caller_s is None and self.max_evaluations is None:
            starts = starts[:1]  # the caller's deterministic stop bounds one search
        shares = [1.0 / len(starts)] * len(starts)
        if self.race_share > 0 and len(starts) > 1:
            shares = [self.race_share / len(starts)] * len(starts) + [1.0 - self.race_share]
        moves, t0, done = 0, time.perf_counter(), 0.0
        results: list[tuple[float, KernelPlan]] = []
        for i, share in enumerate(shares):
            q = starts[i][1] if i < len(starts) else min(results, key=lambda c: c[0])[1]
            if self.max_evaluations is not None:
                lns_stop: StoppingCriterion = MaxIterations(max(1, math.ceil(self.max_evaluations * share / 100 - 1e-9)))
            elif stop is not None and caller_s is None:
                lns_stop = stop
            else:
                lns_stop = MaxRuntime(max(0.0, (left - (time.perf_counter() - t0)) * share / (1.0 - done)))
            qf, qa, ql, ms, m = improve(state, *q, rng, lns_stop, self.lns_params)
            done += share
            moves += m
            results.append((ms, (qf, qa, ql)))
            if ms < best_ms - 1e-9:
                best, best_ms = (qf, qa, ql), ms
        return best, best_ms, moves, len(starts)

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        caller_s = None if stop is None else time_left_s(stop)
        budget = self.budget_s if caller_s is None else float(caller_s)
        t0 = time.perf_counter()
        runner = self._runner_for(state.robot)
        if len(state.open_fruits()) == 0:
            return Plan.from_lists([[] for _ in range(state.num_groups)]), {"rollouts": 0, "moves": 0}
        # a work stop (max_evaluations, or a caller's stop without a clock term): sample_batches batches
        fixed_work = self.max_evaluations is not None or (stop is not None and is_deterministic(stop))
        greedy = [] if self.greedy_starts == 0 else greedy_starts(
            state, BEST_LOOKAHEADS, None if fixed_work else t0 + 0.5 * self.sample_share * budget, self.greedy_starts)
        found, rollouts = self._sample(runner, state, rng, t0, budget, fixed_work)
        starts = self._starts(found + [(state.makespan(*p[:3]), p[:3]) for p in greedy])
        left = np.inf if fixed_work else budget - (time.perf_counter() - t0)
        kicking = self.kicks > 0 and (self.max_evaluations is not None or caller_s is not None or stop is None)
        share = 1.0 - self.kick_share if kicking and not fixed_work else 1.0
        best, best_ms, moves, searches = self._polish(state, starts, rng, stop, caller_s, left * share)
        kicked = 0
        if kicking:
            best, best_ms, m, kicked = self._kick(runner, state, best, best_ms, rng,
                                                  None if fixed_work else t0 + budget)
            moves += m
        return plan_from_arrays(*best), {"start_makespan_s": starts[0][0], "predicted_makespan_s": best_ms,
                                          "rollouts": rollouts, "greedy_starts": len(greedy), "moves": moves,
                                          "starts": searches, "kicks": kicked}

    def _kick(self, runner: PolicyRunner, state: PlanningState, best: KernelPlan, best_ms: float, rng: np.random.Generator,
              deadline: float | None) -> tuple[KernelPlan, float, int, int]:
        """Up to ``kicks`` policy repairs of the best plan (:func:`policy_kicks.kick`), each polished by ``kick_moves`` moves."""
        base, moves, done = simulator_at(state), 0, 0
        temps = np.array([self.temperatures[j % len(self.temperatures)] for j in range(self.batch)])

        def complete(sim: Simulator, pos: np.ndarray, steps: int | None) -> list[KernelPlan]:
            return self._rollouts(runner, sim, pos, temps, rng, False, steps)

        def greedy_choice(sim: Simulator) -> tuple[int, int]:
            f, arm = divmod(int(np.argmax(runner.logits([sim], state.pos)[0])), runner.M)
            return f, int(sim.grp_off[sim.deciding_group]) + arm

        cuts, cuts_of = None, None
        while done < self.kicks and (deadline is None or time.perf_counter() < deadline):
            if self.kick_disagree and cuts_of is not best:
                cuts, cuts_of = disagreements(base, best, greedy_choice), best
            _, q = kick(base, best, complete, state.pos, rng, self.kick_cut, state.makespan, self.kick_window, cuts)
            lns_stop: StoppingCriterion = MaxIterations(max(1, self.kick_moves // 100))
            if deadline is not None:
                lns_stop = MultipleCriteria([lns_stop, MaxRuntime(max(0.0, deadline - time.perf_counter()))])
            qf, qa, ql, ms, m = improve(state, *q, rng, lns_stop, self.lns_params)
            moves, done = moves + m, done + 1
            if ms < best_ms - 1e-9:
                best, best_ms = (qf, qa, ql), ms
        return best, best_ms, moves, done
