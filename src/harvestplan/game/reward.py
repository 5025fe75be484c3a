"""The reward of eq. 6-7 (Sec. 3.2.4), every term a parameter of :class:`RewardConfig`.

Per decision step k (eq. 7)::

    r_k = r_time + r_exp + r_conf (+ r_pass)          every step
        + harvested_bonus                             when the episode ends with every target
                                                      harvested (no reachable fruit left)
        + truncation_penalty                          when k reaches k_max

**Time reward (eq. 6).** The paper charges each transition the time of its interval by
type (AEG, RP, idle) but gives no scale. We charge the *increase of the simulated makespan*
that the decision causes, ``dM = M_{k+1} - M_k`` (``M`` = end of the last scheduled
placement or motion, from the simulator), split by what fills the new stretch
``[M_k, M_{k+1}]`` of the clock: the new pick's AEG stage (approach, extend, grasp), its RP
stage (retract, place), and the rest (its wait before starting, avoidance motions), which is
idle time::

    r_time = -(aeg_per_s * aeg_s + rp_per_s * rp_s + idle_per_s * idle_s)

With the three rates equal (the default, 0.1 per second) the time rewards of an episode sum
to exactly ``-0.1 * makespan_s``: maximising the return is minimising the paper's objective,
and no decision is charged for time that overlaps work already scheduled (the overlap of one
arm's RP with its sibling's AEG, Fig. 2e, is free, as it should be).

**Scale, and why.** 0.1 per second puts the time part of a return at about -15 to -55 for 25
to 50 fruits (makespans of 150 to 550 s), the same order as the paper's fixed terms (+100,
-50), so neither dominates; per-step rewards are about -0.5 to -1.5, a range PPO's value
network fits without reward normalisation; and the paper's exploration reward 0.05 is then
worth half a second of makespan, a nudge rather than an incentive to spread attempts.

**Conflict term.** Time one agent waits on another (wait causes ``other_group_aeg``,
``other_group_moving``, ``beam_held``), charged at ``conflict_per_s`` = 0.05 per second:
half the time rate, so that it shapes toward fewer inter-group waits but cannot buy more
makespan than it saves (waiting time usually also shows in ``dM``). Set it to 0 (or use
:meth:`RewardConfig.makespan_only`) for a return that is exactly the objective.

**Terminal terms.** Eq. 7 reads as if the +100 / -50 *replace* the step's reward; we add
them (``terminal_replaces_step=False``), so the last pick's time is not lost from the
return. Set ``terminal_replaces_step=True`` for the literal reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from harvestplan.errors import ConfigError
from harvestplan.sim.simulator import StepOutcome
from harvestplan.sim.trace import WAIT_CAUSES

TERM_NAMES = ("r_time_aeg", "r_time_rp", "r_time_idle", "r_exploration", "r_conflict", "r_pass",
              "r_harvested", "r_truncation")


@dataclass(frozen=True)
class RewardConfig:
    """Every coefficient of the reward (module docstring gives the reasons for the defaults).

    Attributes:
        aeg_per_s: Time-reward rate for makespan growth filled by the new pick's AEG (per s).
        rp_per_s: Rate for growth filled by its RP stage (retract, place).
        idle_per_s: Rate for the rest of the growth (waits, avoidance motions).
        exploration: Reward for attempting a fruit for the first time (paper: 0.05).
        conflict_per_s: Penalty rate for time the chosen arm waits on another group.
        conflict_causes: Wait causes that count as conflicts between agents.
        pass_penalty: Reward of a pass (an unavailable action); 0 in the paper.
        harvested_bonus: Added when the episode ends with every target harvested (paper: 100).
        truncation_penalty: Added when the step count reaches k_max (paper: -50).
        terminal_replaces_step: Literal eq. 7: the terminal value replaces the step's reward.
    """

    aeg_per_s: float = 0.1
    rp_per_s: float = 0.1
    idle_per_s: float = 0.1
    exploration: float = 0.05
    conflict_per_s: float = 0.05
    conflict_causes: tuple[str, ...] = ("other_group_aeg", "other_group_moving", "beam_held")
    pass_penalty: float = 0.0
    harvested_bonus: float = 100.0
    truncation_penalty: float = -50.0
    terminal_replaces_step: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "conflict_causes", tuple(self.conflict_causes))
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("conflict_causes", "terminal_replaces_step"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"reward.{f.name} must be a finite number, got {v!r}")
        for name in ("aeg_per_s", "rp_per_s", "idle_per_s", "conflict_per_s"):
            if getattr(self, name) < 0:
                raise ConfigError(f"reward.{name} is a rate of a penalty and must be >= 0, got {getattr(self, name)}")
        bad = [c for c in self.conflict_causes if c not in WAIT_CAUSES[1:]]
        if bad:
            raise ConfigError(f"unknown wait causes {bad} in reward.conflict_causes; choose from {list(WAIT_CAUSES[1:])}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RewardConfig:
        """Build from a mapping (a TOML table); unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown reward keys {unknown}; known keys are {sorted(known)}")
        return cls(**data)

    @classmethod
    def makespan_only(cls) -> RewardConfig:
        """Return = -0.1 * makespan_s (+ terminal terms): no exploration or conflict shaping."""
        return cls(exploration=0.0, conflict_per_s=0.0)


def _overlap(a0: float, a1: float, b0: float, b1: float) -> float:
    return max(0.0, min(a1, b1) - max(a0, b0))


def split_makespan_increase(m0_s: float, m1_s: float, out: StepOutcome) -> tuple[float, float, float]:
    """Split ``[m0_s, m1_s]`` into the new pick's AEG, RP and the rest (idle), in seconds."""
    grow = m1_s - m0_s
    if grow <= 0.0 or out.passed:
        return 0.0, 0.0, 0.0
    aeg = _overlap(m0_s, m1_s, out.start_s, out.grasp_end_s)
    rp = _overlap(m0_s, m1_s, out.grasp_end_s, out.place_end_s)
    return aeg, rp, max(0.0, grow - aeg - rp)


def step_reward(cfg: RewardConfig, out: StepOutcome | None, m0_s: float, m1_s: float, *,
                harvested: bool, truncated: bool) -> tuple[float, dict[str, float]]:
    """The reward of one decision and its terms (keys :data:`TERM_NAMES`).

    Args:
        cfg: Coefficients.
        out: The simulator's outcome of the decision; ``None`` for a pass the environment
            recorded itself (padding row or missing arm slot).
        m0_s, m1_s: The simulator's makespan before and after the decision.
        harvested: The episode ended with every target harvested.
        truncated: The step count reached k_max.
    """
    terms = dict.fromkeys(TERM_NAMES, 0.0)
    if out is None or out.passed:
        terms["r_pass"] = cfg.pass_penalty
    else:
        aeg, rp, idle = split_makespan_increase(m0_s, m1_s, out)
        terms["r_time_aeg"] = -cfg.aeg_per_s * aeg
        terms["r_time_rp"] = -cfg.rp_per_s * rp
        terms["r_time_idle"] = -cfg.idle_per_s * idle
        terms["r_exploration"] = cfg.exploration if out.new_fruit else 0.0
        if out.wait_cause in cfg.conflict_causes:
            terms["r_conflict"] = -cfg.conflict_per_s * out.wait_s
    if (harvested or truncated) and cfg.terminal_replaces_step:
        terms = dict.fromkeys(TERM_NAMES, 0.0)
    if harvested:
        terms["r_harvested"] = cfg.harvested_bonus
    elif truncated:
        terms["r_truncation"] = cfg.truncation_penalty
    return float(sum(terms.values())), terms
