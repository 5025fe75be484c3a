"""Scene families: named, seeded layouts for the variety of real canopies (issue 11).

Every family is a function ``(robot, num_fruits, rng) -> Scene`` that puts all fruits inside
the robot's workspace box (``robot.workspace_bounds()``), for any count (the benchmarks use
10 to 200). The same seed gives the same scene. Families, by name:

==============  ==========================================================================
name            layout
==============  ==========================================================================
uniform         uniform in the workspace box
clustered       clumps with a mid-canopy height preference and a sparse background
clumps          1-8 clumps of random spread (3-15 cm), no background
overlap         dense where groups and the arms of a beam overlap (the contested zones)
one-side        one end of the row (left or right, drawn) bears most of the fruit
top-heavy       most fruit high in the canopy
bottom-heavy    most fruit low in the canopy
branches        fruit along 2-6 straight branches (lines) with a little jitter
sparse          spread out: a minimum spacing between fruits where the box allows it
dense           packed in one sub-box of about a third of the workspace in x and z
==============  ==========================================================================

:func:`family` maps each name to its generator and a one-line description; the CLI's
``harvestplan scene --kind NAME`` and :func:`harvestplan.scene.generators.make_scene` use it
(``generators`` re-exports ``uniform_scene`` and ``clustered_scene``; this module imports
nothing of it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene

Generator = Callable[[Robot, int, np.random.Generator], Scene]


def _box(robot: Robot) -> np.ndarray:
    return robot.workspace_bounds()


def _finish(robot: Robot, pos: np.ndarray, name: str, rng: np.random.Generator) -> Scene:
    """Clip into the box, shuffle (no family leaks its structure through fruit order)."""
    b = _box(robot)
    pos = np.clip(np.asarray(pos, dtype=np.float64).reshape(-1, 3), b[:, 0], b[:, 1])
    return Scene(pos[rng.permutation(len(pos))], name=f"{name}-{len(pos)}")


def _uniform_y(robot: Robot, n: int, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(robot.y_min_m, robot.y_max_m, n)


def check_count(num_fruits: int) -> None:
    """Refuse a fruit count that is not an integer >= 0 (:class:`SceneError`)."""
    if not isinstance(num_fruits, (int, np.integer)) or num_fruits < 0:
        raise SceneError(f"number of fruits must be an integer >= 0, got {num_fruits!r}")


def uniform_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Fruits uniformly distributed in the robot's workspace box."""
    check_count(num_fruits)
    b = robot.workspace_bounds()
    pos = rng.uniform(b[:, 0], b[:, 1], size=(num_fruits, 3))
    return Scene(pos, name=f"uniform-{num_fruits}")


def clustered_scene(
    robot: Robot,
    num_fruits: int,
    rng: np.random.Generator,
    num_clusters: int | None = None,
    cluster_std_m: float = 0.08,
    background_fraction: float = 0.15,
) -> Scene:
    """An uneven canopy: clumps of fruit, sparse areas, and more fruit at some heights.

    Cluster centres are drawn with a height preference (a Beta(2, 2)-shaped density over the
    workspace height, so the middle of the canopy bears more fruit, as apple canopies do);
    cluster sizes are Dirichlet-distributed, so some clumps are large and some tiny; a
    ``background_fraction`` of fruits are scattered uniformly (the sparse areas).
    Positions are clipped into the workspace box.
    """
    check_count(num_fruits)
    b = robot.workspace_bounds()
    k = num_clusters if num_clusters is not None else max(2, int(round(np.sqrt(max(num_fruits, 1)) / 1.5)))
    n_bg = int(round(background_fraction * num_fruits))
    n_cl = num_fruits - n_bg
    span = b[:, 1] - b[:, 0]
    centres = np.empty((k, 3))
    centres[:, 0] = rng.uniform(b[0, 0], b[0, 1], k)
    centres[:, 1] = rng.uniform(b[1, 0], b[1, 1], k)
    centres[:, 2] = b[2, 0] + span[2] * rng.beta(2.0, 2.0, k)
    weights = rng.dirichlet(np.full(k, 0.8))
    labels = rng.choice(k, size=n_cl, p=weights)
    scale = np.array([cluster_std_m, cluster_std_m * 0.5, cluster_std_m])
    pts = centres[labels] + rng.normal(0.0, 1.0, (n_cl, 3)) * scale
    bg = rng.uniform(b[:, 0], b[:, 1], size=(n_bg, 3))
    pos = np.clip(np.concatenate([pts, bg]), b[:, 0], b[:, 1])
    pos = pos[rng.permutation(num_fruits)]
    return Scene(pos, name=f"clustered-{num_fruits}")


def clumps_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """1-8 clumps (count drawn), each with its own spread of 3-15 cm; sizes Dirichlet(1)."""
    b = _box(robot)
    k = int(rng.integers(1, 9))
    centres = rng.uniform(b[:, 0], b[:, 1], (k, 3))
    spread = rng.uniform(0.03, 0.15, k)
    labels = rng.choice(k, size=num_fruits, p=rng.dirichlet(np.ones(k)))
    pos = centres[labels] + rng.normal(0.0, 1.0, (num_fruits, 3)) * spread[labels, None] * np.array([1.0, 0.4, 1.0])
    return _finish(robot, pos, "clumps", rng)


def overlap_zones(robot: Robot) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """``(z bands reached by two neighbouring beams, x bands reached by two neighbouring arms of a beam)``."""
    z = [(max(lo.z_min_m, up.z_min_m), min(lo.z_max_m, up.z_max_m)) for up, lo in zip(robot.groups, robot.groups[1:])]
    x = [(max(a.x_min_m, b.x_min_m), min(a.x_max_m, b.x_max_m)) for g in robot.groups for a, b in zip(g.arms, g.arms[1:])]
    return [s for s in z if s[1] > s[0]], [s for s in x if s[1] > s[0]]


def overlap_scene(robot: Robot, num_fruits: int, rng: np.random.Generator, share: float = 0.75) -> Scene:
    """A ``share`` of fruits in the zones two beams and two arms of a beam both reach, the rest uniform.

    Where a robot has no such zone on an axis, the middle third of the box stands in.
    """
    b = _box(robot)
    zb, xb = overlap_zones(robot)
    mid = lambda k: (b[k, 0] + (b[k, 1] - b[k, 0]) / 3, b[k, 1] - (b[k, 1] - b[k, 0]) / 3)  # noqa: E731
    zb, xb = zb or [mid(2)], xb or [mid(0)]
    pos = rng.uniform(b[:, 0], b[:, 1], (num_fruits, 3))
    hot = rng.random(num_fruits) < share
    m = int(hot.sum())
    zi, xi = rng.integers(0, len(zb), m), rng.integers(0, len(xb), m)
    zl, zh = np.array(zb)[zi].T
    xl, xh = np.array(xb)[xi].T
    # concentrated towards the middle of each zone (triangular), not just uniform inside it
    pos[hot, 0] = rng.triangular(xl, 0.5 * (xl + xh), xh)
    pos[hot, 2] = rng.triangular(zl, 0.5 * (zl + zh), zh)
    return _finish(robot, pos, "overlap", rng)


def one_side_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """One end of the row heavier: x ~ Beta(1, 3) from the heavy end (which end is drawn)."""
    b = _box(robot)
    u = rng.beta(1.0, 3.0, num_fruits)
    if rng.random() < 0.5:
        u = 1.0 - u
    pos = rng.uniform(b[:, 0], b[:, 1], (num_fruits, 3))
    pos[:, 0] = b[0, 0] + u * (b[0, 1] - b[0, 0])
    return _finish(robot, pos, "one-side", rng)


def _height_scene(robot: Robot, num_fruits: int, rng: np.random.Generator, a: float, c: float, name: str) -> Scene:
    b = _box(robot)
    pos = rng.uniform(b[:, 0], b[:, 1], (num_fruits, 3))
    pos[:, 2] = b[2, 0] + rng.beta(a, c, num_fruits) * (b[2, 1] - b[2, 0])
    return _finish(robot, pos, name, rng)


def top_heavy_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Most fruit high: z ~ Beta(3, 1) over the workspace height."""
    return _height_scene(robot, num_fruits, rng, 3.0, 1.0, "top-heavy")


def bottom_heavy_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Most fruit low: z ~ Beta(1, 3) over the workspace height."""
    return _height_scene(robot, num_fruits, rng, 1.0, 3.0, "bottom-heavy")


def branches_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Fruit along 2-6 straight branches (segments in x-z, 0.4-1.2 m long), 2 cm jitter."""
    b = _box(robot)
    k = int(rng.integers(2, 7))
    start = rng.uniform(b[:, 0], b[:, 1], (k, 3))
    angle = rng.uniform(-0.6 * np.pi, 0.6 * np.pi, k)  # mostly sideways and upward, as branches grow
    length = rng.uniform(0.4, 1.2, k)
    end = start + np.stack([np.cos(angle), rng.uniform(-0.2, 0.2, k), np.abs(np.sin(angle))], axis=1) * length[:, None]
    end = np.clip(end, b[:, 0], b[:, 1])  # the box is convex: the whole branch stays inside
    lab = rng.integers(0, k, num_fruits)
    t = rng.random(num_fruits)[:, None]
    pos = start[lab] + t * (end[lab] - start[lab]) + rng.normal(0.0, 0.02, (num_fruits, 3))
    return _finish(robot, pos, "branches", rng)


def sparse_scene(robot: Robot, num_fruits: int, rng: np.random.Generator, tries: int = 30) -> Scene:
    """Spread out: each fruit the best of ``tries`` uniform candidates (farthest from those placed)."""
    b = _box(robot)
    pos = np.empty((num_fruits, 3))
    for i in range(num_fruits):
        cand = rng.uniform(b[:, 0], b[:, 1], (tries, 3))
        if i:
            d = np.min(np.linalg.norm(cand[:, None, [0, 2]] - pos[None, :i, [0, 2]], axis=2), axis=1)
            cand = cand[[int(np.argmax(d))]]
        pos[i] = cand[0]
    return _finish(robot, pos, "sparse", rng)


def dense_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Packed into one sub-box a third of the workspace wide in x and z (placed at random)."""
    b = _box(robot)
    span = b[:, 1] - b[:, 0]
    size = span * np.array([1 / 3, 1.0, 1 / 3])
    lo = b[:, 0] + rng.random(3) * (span - size)
    pos = rng.uniform(lo, lo + size, (num_fruits, 3))
    return _finish(robot, pos, "dense", rng)


def _registry() -> dict[str, tuple[Generator, str]]:
    return {
        "uniform": (uniform_scene, "uniform in the workspace box"),
        "clustered": (clustered_scene, "clumps, more fruit mid-canopy, sparse background"),
        "clumps": (clumps_scene, "1-8 clumps of random spread (3-15 cm)"),
        "overlap": (overlap_scene, "dense where beams and the arms of a beam overlap"),
        "one-side": (one_side_scene, "one end of the row heavier"),
        "top-heavy": (top_heavy_scene, "most fruit high in the canopy"),
        "bottom-heavy": (bottom_heavy_scene, "most fruit low in the canopy"),
        "branches": (branches_scene, "fruit along 2-6 straight branches"),
        "sparse": (sparse_scene, "spread out, a minimum spacing where possible"),
        "dense": (dense_scene, "packed in a sub-box a third of the workspace"),
    }


FAMILY_NAMES: tuple[str, ...] = ("uniform", "clustered", "clumps", "overlap", "one-side", "top-heavy",
                                 "bottom-heavy", "branches", "sparse", "dense")


def family(name: str) -> tuple[Generator, str]:
    """``(generator, description)`` of a family (``KeyError`` for an unknown name)."""
    return _registry()[name]


def describe_families() -> str:
    """One line listing every family, for ``--help`` texts."""
    return ", ".join(FAMILY_NAMES)
