"""Training configuration: frozen dataclasses loaded from TOML over a preset (see learning/presets.py).

A config file looks like this (every key optional; the preset named by ``preset`` fills the
rest)::

    preset = "cpu"                  # any name of learning/presets.py: cpu, paper, cpu-pilot, ...
    [train]
    network = "fruit_attention"     # or "paper" (Fig. 4)
    n_max = 50
    [ppo]
    learning_rate = 5e-4            # Table 1
    gamma = 0.95                    # Table 1
    [bc]
    teacher = "greedy"              # "" for pure PPO
    [[stages]]                      # the curriculum of Sec. 4.1.2, in order
    name = "fixed-50"
    mode = "fixed"                  # one layout for the whole stage
    steps = 20000
    min_fruits = 50
    max_fruits = 50

Curriculum modes (Sec. 4.1.2): ``fixed`` (stage 1: one 50-fruit layout at every reset),
``counts`` (stage 2: the same layout's fruits, a random subset of a random count at every
reset), ``random`` (stage 3: a new random layout and count at every reset), ``layouts``
(``num_layouts`` fixed layouts, counts spread over ``[min_fruits, max_fruits]``, one of them at
every reset: the paper's "method that uses only four layouts"). A list of
stages replaces the preset's list as a whole.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from harvestplan.errors import ConfigError
from harvestplan.learning.expert_config import ExpertConfig
from harvestplan.learning.presets import preset_dict

STAGE_MODES = ("fixed", "counts", "random", "layouts")
OBSERVATIONS = ("features", "game")  # learning/features.py's encoder, or the game env's S_k (Sec. 3.2.1)
VEC_ENVS = ("dummy", "subproc")


def _take(cls: type, data: dict[str, Any], where: str) -> Any:
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"unknown keys {unknown} in [{where}]; known keys are {sorted(known)}")
    return cls(**data)


# upper bounds of sizes, so a config cannot ask for an allocation the machine cannot make
_UPPER = {"n_max": 4096, "n_envs": 256, "n_steps": 1_000_000, "batch_size": 1_000_000, "n_epochs": 1000,
          "d_model": 512, "num_layers": 8, "num_heads": 32, "num_tokens": 256, "token_dim": 512, "features_dim": 4096,
          "eval_scenes": 10_000, "episodes": 1_000_000, "epochs": 10_000, "dagger_episodes": 1_000_000}


def _positive(where: str, **values: float) -> None:
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ConfigError(f"{where}.{k} must be a positive number, got {v!r}")
        if k in _UPPER and v > _UPPER[k]:
            raise ConfigError(f"{where}.{k} is {v!r}; the limit is {_UPPER[k]}")


@dataclass(frozen=True)
class StageConfig:
    """One curriculum stage.

    Attributes:
        name: Label (TensorBoard and logs).
        mode: ``fixed``, ``counts`` or ``random`` (module docstring).
        steps: Environment steps of PPO in this stage.
        min_fruits, max_fruits: Fruit count range of the scenes (inclusive).
        scene_kind: Scene family (:data:`harvestplan.scene.families.FAMILY_NAMES`); ``mixed``
            alternates uniform and clustered.
        p_two_attempts: Probability that a fruit needs two attempts (dynamic scenes, Sec. 4.2.2).
        num_layouts: Layouts of a ``layouts`` stage.
        families: When not empty, each scene's family is drawn uniformly from these (instead
            of ``scene_kind``); the families a policy trained on are recorded in its file, so
            benchmarks can hold others out.
    """

    name: str
    mode: str
    steps: int
    min_fruits: int = 20
    max_fruits: int = 50
    scene_kind: str = "uniform"
    p_two_attempts: float = 0.0
    num_layouts: int = 4
    families: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        from harvestplan.scene.families import FAMILY_NAMES

        object.__setattr__(self, "families", tuple(self.families))
        if self.mode not in STAGE_MODES:
            raise ConfigError(f"stage {self.name!r}: mode {self.mode!r} unknown; choose one of {list(STAGE_MODES)}")
        object.__setattr__(self, "steps", int(self.steps))
        if self.steps < 0:
            raise ConfigError(f"stage {self.name!r}: steps must be >= 0")
        if not 1 <= self.min_fruits <= self.max_fruits:
            raise ConfigError(f"stage {self.name!r}: need 1 <= min_fruits <= max_fruits, got {self.min_fruits}, {self.max_fruits}")
        for kind in (self.scene_kind, *self.families):
            if kind not in (*FAMILY_NAMES, "mixed"):
                raise ConfigError(f"stage {self.name!r}: scene family {kind!r} unknown; choose one of "
                                  f"{[*FAMILY_NAMES, 'mixed']}")
        if not 0.0 <= self.p_two_attempts <= 1.0:
            raise ConfigError(f"stage {self.name!r}: p_two_attempts must be in [0, 1]")


@dataclass(frozen=True)
class PPOConfig:
    """MaskablePPO hyper-parameters (gamma and learning rate from Table 1).

    ``reward_scale`` multiplies the env's reward before PPO sees it (the +100 harvest bonus
    would otherwise give value losses in the thousands, which swamp the shared extractor);
    it changes no optimum. TensorBoard's ``charts/`` show the unscaled terms.
    """

    learning_rate: float = 5e-4
    gamma: float = 0.95
    n_envs: int = 8
    n_steps: int = 256
    batch_size: int = 512
    n_epochs: int = 4
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float = 0.0
    reward_scale: float = 0.05
    clip_range_vf: float = 0.0  # eq. 12's value clipping when > 0 (in units of the scaled return)

    def __post_init__(self) -> None:
        _positive("ppo", learning_rate=self.learning_rate, n_envs=self.n_envs, n_steps=self.n_steps,
                  batch_size=self.batch_size, n_epochs=self.n_epochs, clip_range=self.clip_range)
        if not 0.0 < self.gamma <= 1.0 or not 0.0 < self.gae_lambda <= 1.0:
            raise ConfigError("ppo.gamma and ppo.gae_lambda must be in (0, 1]")


@dataclass(frozen=True)
class NetConfig:
    """Network sizes. ``fruit_attention``: d_model, num_layers, num_heads; ``paper``: T, d, width."""

    d_model: int = 64
    num_layers: int = 2
    num_heads: int = 4
    num_tokens: int = 16
    token_dim: int = 16
    features_dim: int = 256

    def __post_init__(self) -> None:
        _positive("net", **asdict(self))
        if self.d_model % self.num_heads:
            raise ConfigError(f"net.d_model ({self.d_model}) must be divisible by net.num_heads ({self.num_heads})")


@dataclass(frozen=True)
class BCConfig:
    """Behaviour-cloning warm start from a registered planner's decisions (off when teacher is "").

    Attributes:
        teacher: Registry name of the teacher, or "" for pure PPO. An online planner
            (``greedy``) labels every state it visits; an offline one (``lns``) plans each
            scene once on the public scene and its plan is replayed (greedy decides where
            the plan has nothing available, e.g. retries in dynamic scenes).
        episodes: Teacher episodes recorded (scenes drawn like the last stage's).
        teacher_budget_s: Planning time per scene of an offline teacher (wall clock: the
            plans, and so the run, then depend on the machine's load). Used only when
            ``teacher_iterations`` is 0.
        teacher_iterations: Deterministic stop of an offline teacher: this many iterations
            of its stopping rule per scene (for ``lns``: batches of 100 moves), so the same
            seed records the same demonstrations on any machine under any load; 0: use
            ``teacher_budget_s``.
        demos_cache: Optional ``.npz`` path: loaded instead of recording when it exists,
            written after recording otherwise (recording the LNS teacher is the slow part).
        epochs: Passes over the recorded decisions.
        learning_rate: Adam learning rate of the cloning phase.
        batch_size: Decisions per gradient step.
        value_coef: Weight of the value regression on the teacher's discounted returns.
        dagger_rounds: DAgger rounds after the first fit (online teachers only): the student
            drives, the teacher labels the states it visits, the policy is refit on all samples.
        dagger_episodes: Episodes recorded per DAgger round.
        dagger_epochs: Passes over the aggregated samples per DAgger round.
    """

    teacher: str = ""
    episodes: int = 200
    teacher_budget_s: float = 1.0
    teacher_iterations: int = 0
    demos_cache: str = ""
    epochs: int = 8
    learning_rate: float = 1e-3
    batch_size: int = 256
    value_coef: float = 0.5
    dagger_rounds: int = 0
    dagger_episodes: int = 100
    dagger_epochs: int = 4

    def __post_init__(self) -> None:
        _positive("bc", episodes=self.episodes, epochs=self.epochs, learning_rate=self.learning_rate,
                  batch_size=self.batch_size, teacher_budget_s=self.teacher_budget_s)
        if isinstance(self.teacher_iterations, bool) or not isinstance(self.teacher_iterations, int) \
                or self.teacher_iterations < 0:
            raise ConfigError(f"bc.teacher_iterations must be a whole number >= 0 (0: use teacher_budget_s), "
                              f"got {self.teacher_iterations!r}")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs; ``run_name`` is ``preset__network__seed``.

    Attributes:
        preset: The preset this config started from.
        network: ``fruit_attention`` (default) or ``paper``.
        observation: ``features`` (learning/features.py, exact simulator timings) or ``game``
            (the game env's own faithful S_k, the paper's state; needs ``network = "paper"``).
        vec_env: ``dummy`` (env copies in this process) or ``subproc`` (one process per copy).
        device: Torch device for PPO, ``cpu`` or ``auto`` (the GPU when present).
        snapshot_every_steps: Also keep a weights-only checkpoint ``step_<N>`` this often (0: never).
        robot: Built-in robot name or a robot TOML path.
        n_max: Fruit capacity of the observation and action spaces.
        seed: Master seed (training scenes; evaluation scenes use their own seed range).
        eval_every_steps: Evaluate on held-out scenes every this many env steps.
        eval_scenes: Held-out scenes per evaluation (fruit counts 25 and 50, alternating).
        eval_seed: First seed of the held-out evaluation scenes.
        checkpoint_every_steps: Write a checkpoint every this many env steps.
        init_policy: Start from this policy file's weights ("shipped": the package's policy; "lns": its previous one)
            instead of a fresh network; cloning and PPO then fine-tune it.
        ppo, net, bc, expert: Sub-configs (``expert.rounds > 0``: rollout expert iteration,
            :mod:`harvestplan.learning.expert`, instead of behaviour cloning).
        stages: The curriculum, in order.
    """

    preset: str = "cpu"
    network: str = "fruit_attention"
    observation: str = "features"
    vec_env: str = "dummy"
    device: str = "cpu"
    snapshot_every_steps: int = 0
    robot: str = "paper"
    n_max: int = 50
    seed: int = 0
    eval_every_steps: int = 20_000
    eval_scenes: int = 8
    eval_seed: int = 900_000
    checkpoint_every_steps: int = 20_000
    init_policy: str = ""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    net: NetConfig = field(default_factory=NetConfig)
    bc: BCConfig = field(default_factory=BCConfig)
    expert: ExpertConfig = field(default_factory=ExpertConfig)
    stages: tuple[StageConfig, ...] = ()

    def __post_init__(self) -> None:
        from harvestplan.learning.extractors import NETWORKS

        if self.network not in NETWORKS:
            raise ConfigError(f"train.network {self.network!r} unknown; choose one of {list(NETWORKS)}")
        if self.observation not in OBSERVATIONS:
            raise ConfigError(f"train.observation {self.observation!r} unknown; choose one of {list(OBSERVATIONS)}")
        if self.observation == "game" and self.network != "paper":
            raise ConfigError("train.observation = 'game' needs train.network = 'paper' (the flat Fig. 4 network)")
        if self.vec_env not in VEC_ENVS:
            raise ConfigError(f"train.vec_env {self.vec_env!r} unknown; choose one of {list(VEC_ENVS)}")
        if self.device not in ("cpu", "auto", "cuda"):
            raise ConfigError(f"train.device {self.device!r} unknown; choose cpu, auto or cuda")
        object.__setattr__(self, "stages", tuple(self.stages))
        if not self.stages:
            raise ConfigError("a training config needs at least one [[stages]] entry")
        _positive("train", n_max=self.n_max, eval_every_steps=self.eval_every_steps,
                  checkpoint_every_steps=self.checkpoint_every_steps, eval_scenes=self.eval_scenes)
        for s in self.stages:
            if s.max_fruits > self.n_max:
                raise ConfigError(f"stage {s.name!r}: max_fruits {s.max_fruits} exceeds n_max {self.n_max}")

    @property
    def total_steps(self) -> int:
        """PPO env steps over all stages."""
        return sum(s.steps for s in self.stages)

    @property
    def run_name(self) -> str:
        """``preset__network__seed`` (CleanRL-style run names)."""
        return f"{self.preset}__{self.network}__{self.seed}"

    def stage_at(self, step: int) -> tuple[int, StageConfig]:
        """Index and stage that env step ``step`` falls into (the last stage past the end)."""
        acc = 0
        for i, s in enumerate(self.stages):
            acc += s.steps
            if step < acc:
                return i, s
        return len(self.stages) - 1, self.stages[-1]

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON/TOML-ready), the inverse of :func:`config_from_dict`."""
        d = asdict(self)
        d["stages"] = [asdict(s) for s in self.stages]
        return d

    def with_(self, **changes: Any) -> TrainConfig:
        """A copy with some top-level fields replaced."""
        return replace(self, **changes)


def config_from_dict(data: dict[str, Any]) -> TrainConfig:
    """Build a config: the preset named by ``data["preset"]`` (default ``cpu``), overridden by ``data``.

    Accepts both the flat form of :meth:`TrainConfig.to_dict` and TOML files with a
    ``[train]`` table.
    """
    data = dict(data)
    train = dict(data.pop("train", {}))
    preset = str(data.get("preset", train.get("preset", "cpu")))
    base = preset_dict(preset)
    subs = ("ppo", "net", "bc", "expert", "stages")
    merged: dict[str, Any] = {k: v for k, v in base.items() if k not in subs}
    merged.update({k: v for k, v in data.items() if k not in subs})
    merged.update(train)
    top = {f.name for f in fields(TrainConfig)} - set(subs)
    unknown = sorted(set(merged) - top)
    if unknown:
        raise ConfigError(f"unknown training keys {unknown}; known keys are {sorted(top)}")
    try:
        ppo = _take(PPOConfig, {**base.get("ppo", {}), **data.get("ppo", {})}, "ppo")
        net = _take(NetConfig, {**base.get("net", {}), **data.get("net", {})}, "net")
        bc = _take(BCConfig, {**base.get("bc", {}), **data.get("bc", {})}, "bc")
        expert = _take(ExpertConfig, {**base.get("expert", {}), **data.get("expert", {})}, "expert")
        stages = tuple(_take(StageConfig, dict(s), "stages") for s in data.get("stages", base["stages"]))
        return TrainConfig(**merged, ppo=ppo, net=net, bc=bc, expert=expert, stages=stages)
    except TypeError as exc:
        raise ConfigError(f"bad training config: {exc}") from exc


def preset(name: str, **overrides: Any) -> TrainConfig:
    """A preset (``cpu``, ``paper`` or ``paper-method``) with optional top-level overrides."""
    return config_from_dict({"preset": name, **overrides})


def load_config(path: str | Path) -> TrainConfig:
    """Load a training config from a TOML file (see the module docstring)."""
    from harvestplan.util.validate import MAX_CONFIG_BYTES, loads_toml_bounded, read_text_bounded

    p = Path(path)
    text = read_text_bounded(p, "training config", ConfigError, MAX_CONFIG_BYTES)
    return config_from_dict(loads_toml_bounded(text, f"training config {p}", ConfigError))


def config_to_toml(cfg: TrainConfig) -> str:
    """TOML text that :func:`load_config` reads back to ``cfg``."""
    import tomli_w

    d = cfg.to_dict()
    return tomli_w.dumps(d)
