"""A fruit scene: where the fruits are, and what the planners must not know about them.

A :class:`Scene` holds the true fruit positions (``[n, 3]`` metres, base frame: x along the
row, y depth toward the canopy, z height) plus the hidden facts of dynamic runs
(MODEL.md sec. 6): how many attempts each fruit needs, whether a failed attempt drops it,
when it appears (new detections), and the noisy positions planners see.

Planners get :meth:`Scene.public`, which hides all of that; the simulator runs the true scene.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from harvestplan.errors import SceneError


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False, init=False)
class Scene:
    """Fruit positions and their hidden properties.

    Every array field is set (and frozen) by the constructor, so a built scene has no ``None``
    fields; the constructor's optional arguments default to a static scene.

    Attributes:
        positions_m: True fruit positions, shape ``[n, 3]``.
        attempts_needed: Attempts each fruit needs before a pick succeeds, shape ``[n]``, >= 1.
        drop_attempt: Attempt number at which a failed attempt drops the fruit (it becomes
            invalid), 0 for never; shape ``[n]``.
        appear_time_s: When each fruit is detected, 0 for "from the start"; ``inf`` means
            never (a planner's view of a fruit it has not seen yet); shape ``[n]``.
        observed_m: Positions the planners see (noisy), shape ``[n, 3]``; equals
            ``positions_m`` when there is no noise.
        name: Free-form label (generator and seed, file name).
    """

    positions_m: np.ndarray
    attempts_needed: np.ndarray
    drop_attempt: np.ndarray
    appear_time_s: np.ndarray
    observed_m: np.ndarray
    name: str

    def __init__(self, positions_m: ArrayLike, attempts_needed: ArrayLike | None = None,
                 drop_attempt: ArrayLike | None = None, appear_time_s: ArrayLike | None = None,
                 observed_m: ArrayLike | None = None, name: str = "") -> None:
        """Check and freeze the arrays; ``None`` means one attempt, no drop, seen from the start, no noise."""
        pos = np.asarray(positions_m, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise SceneError(f"fruit positions must have shape [n, 3] (x, y, z in metres), got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            bad = int(np.argwhere(~np.isfinite(pos))[0, 0])
            raise SceneError(f"fruit {bad} has a NaN or infinite coordinate; remove it or fix the detection")
        n = len(pos)
        att = np.ones(n, dtype=np.int64) if attempts_needed is None else np.asarray(attempts_needed)
        if att.shape != (n,) or not np.all(np.isfinite(att)) or np.any(att < 1) or np.any(att != np.round(att)):
            raise SceneError("attempts_needed must be one integer >= 1 per fruit")
        drop = np.zeros(n, dtype=np.int64) if drop_attempt is None else np.asarray(drop_attempt)
        if drop.shape != (n,) or np.any(drop < 0):
            raise SceneError("drop_attempt must be one integer >= 0 per fruit")
        appear = np.zeros(n) if appear_time_s is None else np.asarray(appear_time_s, dtype=np.float64)
        if appear.shape != (n,) or np.any(np.isnan(appear)) or np.any(appear < 0):
            raise SceneError("appear_time_s must be one time >= 0 per fruit")
        obs = pos if observed_m is None else np.asarray(observed_m, dtype=np.float64)
        if obs.shape != pos.shape or not np.all(np.isfinite(obs)):
            raise SceneError("observed positions must be finite and have the same shape as the true ones")
        object.__setattr__(self, "positions_m", _frozen(pos))
        object.__setattr__(self, "attempts_needed", _frozen(att.astype(np.int64)))
        object.__setattr__(self, "drop_attempt", _frozen(drop.astype(np.int64)))
        object.__setattr__(self, "appear_time_s", _frozen(appear))
        object.__setattr__(self, "observed_m", _frozen(obs))
        object.__setattr__(self, "name", str(name))

    @property
    def num_fruits(self) -> int:
        """Number of fruits ``n`` (including ones that are unreachable or not yet detected)."""
        return int(self.positions_m.shape[0])

    @property
    def is_dynamic(self) -> bool:
        """True when some fruit needs retries, may drop, appears late, or is seen with noise."""
        return bool(
            np.any(self.attempts_needed > 1)
            or np.any(self.drop_attempt > 0)
            or np.any(self.appear_time_s > 0)
            or not np.array_equal(self.observed_m, self.positions_m)
        )

    def public(self) -> Scene:
        """What a planner may know: observed positions, one attempt each, late fruits unseen."""
        appear = np.where(self.appear_time_s > 0, np.inf, 0.0)
        return Scene(self.observed_m, None, None, appear, None, name=self.name)

    def with_(self, **changes: Any) -> Scene:
        """A copy with some fields replaced (``dataclasses.replace``)."""
        return replace(self, **changes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scene):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f), getattr(other, f))
            for f in ("positions_m", "attempts_needed", "drop_attempt", "appear_time_s", "observed_m")
        )

    __hash__ = None  # type: ignore[assignment]
