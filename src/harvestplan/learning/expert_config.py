"""Settings of rollout-based expert iteration (``[expert]`` of a training config, issue 11).

Kept apart from :mod:`harvestplan.learning.config` (which embeds it) so that module stays
small; see :mod:`harvestplan.learning.expert` for the method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harvestplan.errors import ConfigError

COMPLETIONS = ("student", "greedy", "both", "mean")
TARGETS = ("label", "soft")
DRIVERS = ("student", "teacher")


@dataclass(frozen=True)
class ExpertConfig:
    """Expert iteration by one-step rollout lookahead (the pilot method) with DAgger aggregation.

    Attributes:
        rounds: Rounds of (student drives, rollouts label, refit on every label so far); 0: off.
        episodes: Episodes recorded per round.
        chunk: Episodes per saved chunk (an interrupted round reuses the chunks already saved).
        top_k: Candidate decisions per labelled state: the student's ``top_k`` best, plus greedy's choice.
        min_fruits, max_fruits: Fruit counts of the scenes, drawn log-uniformly in this range.
        paper_share, apple12_share: Shares of episodes on the paper's robot and on ``apple12``; the
            rest use a random robot of 2-6 beams with 1-2 arms each.
        label_states: At most about this many labelled states per episode (each state is labelled
            with probability ``min(1, label_states / fruits)``); the student drives every state.
        tie_s: A candidate must beat the student's own choice by more than this to become the label.
        driver: Who executes a labelled state's decision: ``student`` (its own argmax, DAgger: the
            labels are for the states the student reaches) or ``teacher`` (the label: the episode
            follows the improved plan, so the labels are those of the teacher's own trajectory;
            unlabelled states still follow the student).
        completion: How a candidate is completed: ``student`` (the student's greedy decoding: the
            label is then a policy-improvement step of the student itself), ``greedy`` (the greedy
            rule), ``both`` (the shorter of the two) or ``mean`` (the mean of the student's greedy
            decoding, the greedy rule and ``samples`` sampled student completions: a less noisy value).
        samples, sample_temp: With ``completion = "mean"``, the sampled student completions per
            candidate and their temperature (softmax of logits / ``sample_temp``); seeded by the round.
        epochs, learning_rate, batch_size: The refit after each round (cross-entropy on the labels).
        target: What the refit fits (:mod:`harvestplan.learning.expert_fit`): ``label`` (the best
            candidate, the student's own choice kept within ``tie_s``) or ``soft`` (a distribution
            over the candidates, ``exp(-(makespan - best) / soft_temp_s)``).
        soft_temp_s: Temperature of the ``soft`` target, seconds of makespan.
        weight_scale_s: When > 0, each state weighs ``min(1, spread / weight_scale_s)``, spread =
            the candidates' makespan range (near-ties weigh little); 0: all states weigh 1.
        holdout_share: Share of the labelled states held out of the refit (seeded); the epoch with
            the lowest held-out loss is kept (early stopping); 0: none, the last epoch is kept.
        kl_coef: Weight of ``KL(start || policy)`` in the refit, the starting policy (round 0) as an
            anchor on the labelled states; 0: none.
        val_scenes: Validation scenes per (family, size) on the training families (seeds 5,000,000 + i):
            the round with the lowest mean ``ppo / greedy`` is the run's result.
        val_max_fruits: Largest validation size (of 25, 50, 100, 200; apple12: 50, 100).
    """

    rounds: int = 0
    episodes: int = 60
    chunk: int = 6
    top_k: int = 3
    min_fruits: int = 10
    max_fruits: int = 200
    paper_share: float = 0.6
    apple12_share: float = 0.15
    label_states: int = 40
    tie_s: float = 0.01
    completion: str = "student"
    driver: str = "student"
    samples: int = 0
    sample_temp: float = 1.0
    epochs: int = 3
    learning_rate: float = 1e-4
    batch_size: int = 256
    kl_coef: float = 0.0
    target: str = "label"
    soft_temp_s: float = 1.0
    weight_scale_s: float = 0.0
    holdout_share: float = 0.0
    val_scenes: int = 1
    val_max_fruits: int = 200

    def __post_init__(self) -> None:
        for k in ("rounds", "episodes", "chunk", "top_k", "min_fruits", "max_fruits", "label_states", "epochs",
                  "batch_size", "val_scenes", "val_max_fruits"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "rounds" else 1):
                raise ConfigError(f"expert.{k} must be a whole number >= {0 if k == 'rounds' else 1}, got {v!r}")
        if self.min_fruits > self.max_fruits or self.max_fruits > 4096:
            raise ConfigError(f"expert: need 1 <= min_fruits <= max_fruits <= 4096, got {self.min_fruits}, "
                              f"{self.max_fruits}")
        if self.completion not in COMPLETIONS:
            raise ConfigError(f"expert.completion {self.completion!r} unknown; choose one of {list(COMPLETIONS)}")
        if self.driver not in DRIVERS:
            raise ConfigError(f"expert.driver {self.driver!r} unknown; choose one of {list(DRIVERS)}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 0:
            raise ConfigError(f"expert.samples must be a whole number >= 0, got {self.samples!r}")
        if not (math.isfinite(self.sample_temp) and self.sample_temp > 0):
            raise ConfigError(f"expert.sample_temp must be > 0, got {self.sample_temp!r}")
        if self.target not in TARGETS:
            raise ConfigError(f"expert.target {self.target!r} unknown; choose one of {list(TARGETS)}")
        if not (math.isfinite(self.soft_temp_s) and self.soft_temp_s > 0 and math.isfinite(self.weight_scale_s)
                and self.weight_scale_s >= 0 and 0 <= self.holdout_share < 1):
            raise ConfigError("expert: need soft_temp_s > 0, weight_scale_s >= 0 and 0 <= holdout_share < 1, got "
                              f"{self.soft_temp_s}, {self.weight_scale_s}, {self.holdout_share}")
        shares = (self.paper_share, self.apple12_share)
        if any(not math.isfinite(s) or s < 0 for s in shares) or sum(shares) > 1.0 + 1e-9:
            raise ConfigError(f"expert: paper_share and apple12_share must be >= 0 with a sum <= 1, got {shares}")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0 and math.isfinite(self.tie_s)
                and self.tie_s >= 0 and math.isfinite(self.kl_coef) and self.kl_coef >= 0):
            raise ConfigError("expert: learning_rate must be > 0, tie_s and kl_coef >= 0")
