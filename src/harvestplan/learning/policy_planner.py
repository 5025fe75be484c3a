"""The learned planners ``ppo`` (greedy decoding) and ``ppo-best-of-k`` (sampling, simulator keeps the best).

    from harvestplan.planners.registry import get_planner
    get_planner("ppo").solve(robot, scene, seed=0)                 # the shipped policy
    get_planner("ppo-best-of-k", k=16).solve(robot, scene, seed=0)
    get_planner("ppo", policy="runs/x/best.json")                  # any policy file

* ``ppo``: whenever a group waits, the policy scores every available (fruit, arm) and the
  best one is taken (argmax of the masked logits).
* ``ppo-best-of-k``: from the current state, ``k`` rollouts (one greedy, ``k - 1`` sampled
  from the policy) run in a batch on a simulator of the **public** scene (what the robot
  knows: one attempt per fruit); the decisions of the shortest rollout are followed for as
  long as the real run matches its prediction. When it does not (a picking attempt failed,
  a fruit appeared), it replans from the real state the same way.

The network runs with one thread, under ``inference_mode``; the per-fruit network is fed only
the fruits still to pick (picked, invalid and undetected fruits are masked in training, so
dropping them changes nothing).
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harvestplan.errors import ConfigError, PolicyFileError
from harvestplan.learning.fast_net import CompiledFruitNet, compiled_available
from harvestplan.learning.features import FeatureLayout, ObservationEncoder
from harvestplan.learning.policy_files import (
    check_robot,
    load_policy,
    module_from_file,
    policy_provenance,
    shipped_policy_path,
    token_limit,
)
from harvestplan.planners.base import OnlinePlanner, run_online
from harvestplan.planners.warmup import warm_up_problem
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator

if TYPE_CHECKING:  # torch loads only when a learned planner is made (keeps the registry fast)
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    from harvestplan.learning.extractors import FruitAttentionNet
    from harvestplan.learning.policy_io import PolicyFile
    from harvestplan.learning.value_lookahead import Lookahead

log = logging.getLogger(__name__)

class PolicyRunner:
    """Scores decisions with a policy for any simulator state of one robot.

    Args:
        policy: An SB3 MaskableActorCriticPolicy built by :func:`build_policy` (or in training).
        meta: Its metadata (``network``, ``layout``, ``robot_hash``).
        robot: The robot it runs on.
        max_tokens: When a state has more fruits left than this, the per-fruit network sees only
            the most urgent ``max_tokens`` (:meth:`_pruned_logits`): planning time then grows
            about linearly with the scene, and large scenes look like the ones it trained on.
    """

    def __init__(self, policy: MaskableActorCriticPolicy, meta: dict[str, Any], robot: Robot,
                 max_tokens: int | None = None) -> None:
        self.policy, self.meta, self.robot = policy, meta, robot
        self.max_tokens = None if max_tokens is None else int(max_tokens)
        self.network = meta["network"]
        lay = meta["layout"]
        self.n_max = int(lay["n_max"])
        self.M = int(lay["max_arms"])  # arm slots of the policy's layout (a robot may have fewer)
        self._layout = FeatureLayout(self.n_max, int(lay["num_groups"]), int(lay["num_arms"]), self.M)
        self._enc: dict[int, ObservationEncoder] = {}
        self._compiled: tuple[int, CompiledFruitNet] | None = None  # (weights version, compiled copy)
        self._params: list[Any] | None = None

    @classmethod
    def from_file(cls, path: str | Path, robot: Robot) -> PolicyRunner:
        """Load a policy file for ``robot`` (PolicyFileError when it is missing, corrupt or foreign)."""
        from harvestplan.learning.policy_io import load_policy_file

        pf = load_policy_file(path, robot=robot)
        return cls.from_policy_file(pf, robot)

    @classmethod
    def from_policy_file(cls, pf: PolicyFile, robot: Robot) -> PolicyRunner:
        """Build from an already loaded file."""
        return cls(module_from_file(pf, "policy"), pf.meta, robot)

    def encoder(self, num_fruits: int) -> ObservationEncoder:
        """Encoder for a scene of ``num_fruits`` (exact size for the per-fruit net, ``n_max`` for the paper net)."""
        if self.network == "paper":
            if num_fruits > self.n_max:
                raise PolicyFileError(f"the paper network was trained for at most n_max={self.n_max} fruits; "
                                      f"this scene has {num_fruits}")
            num_fruits = self.n_max
        enc = self._enc.get(num_fruits)
        if enc is None:
            enc = self._enc[num_fruits] = ObservationEncoder(self.robot, max(num_fruits, 1), self._layout)
        return enc

    def fruit_net(self) -> FruitAttentionNet:
        """The per-fruit network of a ``fruit_attention`` policy."""
        from harvestplan.learning.extractors import FruitAttentionPolicy

        if not isinstance(self.policy, FruitAttentionPolicy):
            raise PolicyFileError(f"policy network {self.network!r} has no per-fruit network")
        return self.policy.fruit_net

    def _compiled_net(self) -> CompiledFruitNet | None:
        """The compiled forward of the per-fruit net, rebuilt when its weights changed (None: use PyTorch)."""
        if self.network != "fruit_attention" or not compiled_available():
            return None
        if self._params is None:
            self._params = list(self.fruit_net().parameters())
        version = sum([p._version for p in self._params])  # bumped by every in-place update (optimizer, loading)
        if self._compiled is None or self._compiled[0] != version:
            self._compiled = (version, CompiledFruitNet(self.fruit_net()))
        return self._compiled[1]

    def _rows(self, tok: np.ndarray, n: int, G: int) -> np.ndarray:
        """Token rows the network sees: the active fruits, the most urgent ``max_tokens`` of them (:meth:`_pruned_logits`)."""
        rows = np.flatnonzero((tok[:n, 0] > 0.5) & (tok[:n, 1] < 0.5))
        K = self.max_tokens
        if K is None or len(rows) <= K:
            return rows
        t = tok[rows]
        p0 = self._layout.pair_offset
        pair = t[:, p0:p0 + self.M * 5].reshape(len(rows), self.M, 5)
        grasp_end = np.where(pair[..., 0] > 0.5, pair[..., 2], np.inf).min(axis=1)
        appr = np.where(t[:, 8:8 + G] > 0.5, t[:, 8 + G:8 + 2 * G], np.inf).min(axis=1)
        score = np.where(np.isfinite(grasp_end), grasp_end, 1e6 + appr)
        return rows[np.argsort(score, kind="stable")[:K]]

    def _logits_compiled(self, fast: CompiledFruitNet, sims: list[Simulator], observed_m: np.ndarray | None) -> np.ndarray:
        """:meth:`logits` through the compiled forward, one state at a time on its own active tokens."""
        n = sims[0].num_fruits
        enc = self.encoder(n)
        out = np.full((len(sims), n, self.M), -np.inf)
        for i, s in enumerate(sims):
            tok, glob = enc.encode_parts(s, observed_m)
            rows = self._rows(tok, n, enc.layout.num_groups)
            if len(rows):
                out[i, rows] = fast.logits(tok, rows, glob)
            if s.done:
                out[i] = -np.inf
            else:
                m = s.available_mask()
                o = out[i, :, : m.shape[1]]
                o[~m] = -np.inf
                out[i, :, m.shape[1]:] = -np.inf
        return out.reshape(len(sims), n * self.M)

    def logits(self, sims: list[Simulator], observed_m: np.ndarray | None) -> np.ndarray:
        """Masked logits ``[len(sims), n * M]`` (``-inf`` where unavailable) for sims of one scene
        (``observed_m``: the positions the planner sees; None: the simulator's)."""
        import torch as th

        fast = self._compiled_net()
        if fast is not None:
            return self._logits_compiled(fast, sims, observed_m)
        n = sims[0].num_fruits
        enc = self.encoder(n)
        lay = enc.layout
        toks, globs, masks = [], [], []
        for s in sims:
            tok, glob = enc.encode_parts(s, observed_m)
            toks.append(tok.copy())
            globs.append(glob.copy())
            masks.append(enc.action_mask(s))
        mask = np.stack(masks)
        with th.inference_mode():
            if self.network == "fruit_attention":
                tok = np.stack(toks)
                active = (tok[..., 0] > 0.5) & (tok[..., 1] < 0.5)
                if self.max_tokens is not None and int(active.sum(axis=1).max()) > self.max_tokens:
                    out = self._pruned_logits(tok, active, np.stack(globs), lay)
                else:
                    keep = np.flatnonzero(active.any(axis=0))
                    tk = th.as_tensor(tok[:, keep], dtype=th.float32)
                    net = self.fruit_net()
                    x, _, _ = net.encode(tk, th.as_tensor(np.stack(globs), dtype=th.float32))
                    out = np.full((len(sims), lay.n_max, self.M), -np.inf)
                    out[:, keep] = net.pair_logits(x, tk).numpy().reshape(len(sims), len(keep), self.M)
                    out = out.reshape(len(sims), -1)
            else:
                obs = np.concatenate([np.stack(toks).reshape(len(sims), -1), np.stack(globs)], axis=1)
                feats = self.policy.extract_features(th.as_tensor(obs, dtype=th.float32))
                assert isinstance(feats, th.Tensor), "the paper network shares one features extractor"
                out = self.policy.action_net(self.policy.mlp_extractor.forward_actor(feats)).numpy().astype(np.float64)
        out[~mask] = -np.inf
        return out[:, : n * self.M] if self.network == "fruit_attention" else out

    def _pruned_logits(self, tok: np.ndarray, active: np.ndarray, glob: np.ndarray, lay: FeatureLayout) -> np.ndarray:
        """Logits from the ``max_tokens`` most urgent fruits of each state; the others get ``-inf``.

        Urgency: the earliest grasp end over the deciding group's arms for fruits it can take
        now, then (after all of those) the approach time of the nearest group for the rest.
        """
        import torch as th

        assert self.max_tokens is not None, "pruning needs max_tokens"
        B, K = tok.shape[0], self.max_tokens
        p0, P = lay.pair_offset, 5
        pair = tok[..., p0:p0 + self.M * P].reshape(B, tok.shape[1], self.M, P)
        grasp_end = np.where(pair[..., 0] > 0.5, pair[..., 2], np.inf).min(axis=2)
        G = lay.num_groups
        appr = np.where(tok[..., 8:8 + G] > 0.5, tok[..., 8 + G:8 + 2 * G], np.inf).min(axis=2)
        score = np.where(np.isfinite(grasp_end), grasp_end, 1e6 + appr)
        score = np.where(active, score, np.inf)
        sel = np.argsort(score, axis=1, kind="stable")[:, :K]  # [B, K]
        tk_np = np.take_along_axis(tok, sel[..., None], axis=1)
        tk_np[~np.isfinite(np.take_along_axis(score, sel, axis=1))] = 0.0  # fewer than K active: padding
        tk = th.as_tensor(tk_np, dtype=th.float32)
        net = self.fruit_net()
        x, _, _ = net.encode(tk, th.as_tensor(glob, dtype=th.float32))
        lg = net.pair_logits(x, tk).numpy().reshape(B, K, self.M)
        out = np.full((B, lay.n_max, self.M), -np.inf)
        np.put_along_axis(out, sel[..., None], lg, axis=1)
        return out.reshape(B, -1)

    def choose(self, sims: list[Simulator], observed_m: np.ndarray | None, sample: np.ndarray,
               rng: np.random.Generator | None) -> list[tuple[int, int]]:
        """One decision per sim: argmax where ``sample`` is False, a policy sample (from ``rng``) where True."""
        lg = self.logits(sims, observed_m)
        out = []
        for i in range(len(sims)):
            if sample[i]:
                if rng is None:
                    raise ValueError("PolicyRunner.choose samples only with a generator (rng)")
                p = np.exp(lg[i] - lg[i].max())
                a = int(rng.choice(len(p), p=p / p.sum()))
            else:
                a = int(np.argmax(lg[i]))
            out.append(divmod(a, self.M))
        return out


class PPOPlanner(OnlinePlanner):
    """Greedy decoding of a learned policy (registry name ``ppo``).

    The policy file is loaded when the planner is made (so loading is not counted as
    planning time); a missing or broken file raises :class:`PolicyFileError` when the
    planner is first run.

    Args:
        policy: Policy file (stem, .json or .safetensors); default: the shipped policy.
        runner: An already built :class:`PolicyRunner` (training evaluations pass one).
        max_tokens: Fruits the network sees at most per decision (the most urgent ones); None:
            the policy's training capacity ``n_max``; 0: all.
        lookahead: 0 or 1: the policy's argmax. ``k >= 2``: the best of its top ``k`` by the
            simulator's successor time plus a learned value (:mod:`harvestplan.learning.value_lookahead`).
        value: Value file for ``lookahead`` (needed when ``lookahead >= 2``), loaded when first needed.
    """

    name = "ppo"

    def warm_up(self) -> None:
        """Compile the simulator's kernels and the network's (:func:`warm_network`) before the clock starts."""
        super().warm_up()
        warm_network()

    def provenance(self) -> dict[str, Any]:
        """The policy file's identity (:func:`policy_provenance`)."""
        if self._given is not None:
            return policy_provenance(self._given.meta)
        return policy_provenance(None if self._loaded is None else self._loaded[1])

    def __init__(self, policy: str | Path | None = None, runner: PolicyRunner | None = None,
                 max_tokens: int | None = None, lookahead: int = 0, value: str | Path | None = None) -> None:
        if int(lookahead) < 0:
            raise ConfigError(f"ppo option lookahead must be >= 0 (0: the policy's argmax), got {lookahead}")
        self.policy_path, self._given = policy, runner
        self.max_tokens, self.lookahead, self.value_path = max_tokens, int(lookahead), value
        self._look: Lookahead | None = None
        if self.lookahead > 1:
            from harvestplan.learning.value_lookahead import Lookahead

            self._look = Lookahead(self.lookahead, value)
        self._runner: PolicyRunner | None = runner
        self._loaded: tuple[MaskableActorCriticPolicy, dict[str, Any]] | None = None
        self._error: PolicyFileError | None = None
        if runner is None:
            try:
                self._loaded = load_policy(policy)
            except PolicyFileError as exc:
                self._error = exc

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator) -> None:
        if self._error is not None:
            raise self._error
        self._runner_for(robot)
        if self._look is not None:
            self._look.begin(robot, public_scene)

    def prepare(self, robot: Robot) -> None:
        """Build the runner and its compiled network at the session's start (the first decision took 3 ms
        instead of 1 with them built inside it); a policy that failed to load is reported by :meth:`begin`."""
        if self._error is None:
            self._runner_for(robot)._compiled_net()
            if self._look is not None:
                with contextlib.suppress(PolicyFileError):  # begin() reports it
                    self._look.load(robot)

    def _runner_for(self, robot: Robot) -> PolicyRunner:
        import torch as th

        if self._given is not None:
            check_robot(self._given.meta, robot, "the given policy")
            if self._runner is None or self._given.robot is not robot:
                self._runner = PolicyRunner(self._given.policy, self._given.meta, robot)
            return self._runner
        th.set_num_threads(1)  # planning runs on one core (the 50 ms target of issue 5)
        assert self._loaded is not None, "a PPOPlanner without a runner loads its policy when made"
        module, meta = self._loaded
        if self._runner is None or self._runner.robot is not robot:
            check_robot(meta, robot, str(self.policy_path or shipped_policy_path()))
            self._runner = PolicyRunner(module, meta, robot, max_tokens=token_limit(meta, self.max_tokens))
        return self._runner

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        assert self._runner is not None, "begin() was not called"
        if self._look is None:
            return self._runner.choose([sim], public_scene.observed_m, np.zeros(1, bool), rng)[0]
        return self._look.action(self._runner, sim, public_scene.observed_m,
                                 self._runner.logits([sim], public_scene.observed_m)[0])


class PPOBestOfKPlanner(PPOPlanner):
    """Best of ``k`` policy rollouts on the public scene, replanned when reality departs (``ppo-best-of-k``)."""

    name = "ppo-best-of-k"

    def __init__(self, k: int = 8, policy: str | Path | None = None, runner: PolicyRunner | None = None,
                 max_tokens: int | None = None) -> None:
        super().__init__(policy, runner, max_tokens)
        if int(k) < 1:
            raise ConfigError(f"ppo-best-of-k option k must be >= 1, got {k}")
        self.k = int(k)
        self._plan: list[tuple[int, int, float, np.ndarray, tuple[int, int]]] = []
        self._ptr = 0
        self._public_sim: Simulator | None = None

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator) -> None:
        super().begin(robot, public_scene, rng)
        self._public_sim = Simulator(robot, public_scene, record_trace=False)
        self._plan, self._ptr = [], 0

    def _matches(self, sim: Simulator) -> bool:
        if self._ptr >= len(self._plan):
            return False
        g, _, now, status, (f, a) = self._plan[self._ptr]
        return (g == sim.deciding_group and abs(now - sim.now_s) < 1e-9 and np.array_equal(status, sim.status)
                and bool(sim.available_mask()[f, a]))

    def _replan(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> None:
        base, runner = self._public_sim, self._runner
        assert base is not None and runner is not None, "begin() was not called"
        base.restore(sim.snapshot())
        base.trace = None
        sims = [base.copy(record_trace=False) for _ in range(self.k)]
        logs: list[list[tuple[int, int, float, np.ndarray, tuple[int, int]]]] = [[] for _ in range(self.k)]
        sample = np.arange(self.k) > 0
        live = list(range(self.k))
        while live:
            choices = runner.choose([sims[i] for i in live], public_scene.observed_m, sample[live], rng)
            for i, (f, a) in zip(live, choices):
                s = sims[i]
                logs[i].append((s.deciding_group, 0, s.now_s, s.status, (f, a)))
                s.decide(f, a)
            live = [i for i in live if not sims[i].done]
        best = min(range(self.k), key=lambda i: (sims[i].result().remaining, sims[i].makespan_s, i))
        self._plan, self._ptr = logs[best], 0

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        if not self._matches(sim):
            self._replan(sim, public_scene, rng)
        step = self._plan[self._ptr]
        self._ptr += 1
        return step[4]



_NETWORK_WARM = False  # the per-fruit forward and the feature kernels are compiled in this process


def warm_network() -> None:
    """Compile the network's forward and the feature kernels: one ``ppo`` run on the warm-up scene.

    Called by the learned planners' ``warm_up`` (before their clock starts), not registered with
    :mod:`harvestplan.planners.warmup`, so planners that warm every registered kernel (best, the
    GAs, exact) do not load a policy. numba compiles per argument types, not weights, so one run
    serves every per-fruit policy file (ppo, ppo-best-of-k, ppo-search).
    """
    global _NETWORK_WARM
    if _NETWORK_WARM or not compiled_available():
        return
    _NETWORK_WARM = True  # set first: the warm-up run calls warm_up() again
    robot, scene = warm_up_problem()
    try:
        run_online(PPOPlanner(), robot, scene)
    except PolicyFileError as exc:  # no usable shipped policy: nothing to compile for it
        log.debug("ppo warm-up skipped: %s", exc)
