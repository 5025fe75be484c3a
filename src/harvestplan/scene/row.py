"""An orchard row: trees along the row, thousands of fruits, in the row's world frame.

A :class:`Row` is a :class:`~harvestplan.scene.scene.Scene` whose x runs along the whole row
(metres from the row's start, ``0 <= x <= length_m``), with y the depth toward the canopy
from the plane the platform drives along and z the height, plus the trees' positions. The
platform carries the robot's base frame along x; :mod:`harvestplan.rows.windows` cuts the
fruits within reach at one platform position into an ordinary (stationary) scene.

:func:`orchard_row` generates rows tree by tree: each tree bears a Poisson number of fruits
in a few clumps (Dirichlet-sized, like :func:`harvestplan.scene.generators.clustered_scene`),
with the clump heights drawn from a canopy density by height (a Beta profile over the canopy's
height band) and a share of fruits scattered over the tree's canopy. The defaults describe a
trellised high-density apple orchard (a thin fruiting wall, trees every 1 m); they are
assumptions, listed in :class:`Canopy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.scene.scene import Scene


@dataclass(frozen=True)
class Canopy:
    """Where a tree bears its fruit (assumed defaults: a trellised fruiting wall).

    Attributes:
        z_min_m, z_max_m: Height band of the canopy.
        height_beta: ``(a, b)`` of the Beta density of clump heights over the band
            (``(2.0, 2.5)``: most fruit a little below the middle, as in apple canopies).
        y_min_m, y_max_m: Depth of the fruiting wall from the platform's gripper plane.
        half_width_m: Half the along-row extent of one tree's canopy (fruit within
            ``tree_x +- half_width_m``).
        clumps_per_tree: Mean number of clumps on a tree (at least one).
        clump_std_m: Spread of a clump (x and z; half of it in y).
        background_fraction: Share of a tree's fruit scattered uniformly over its canopy.
    """

    z_min_m: float = 0.3
    z_max_m: float = 2.5
    height_beta: tuple[float, float] = (2.0, 2.5)
    y_min_m: float = 0.05
    y_max_m: float = 0.30
    half_width_m: float = 0.5
    clumps_per_tree: float = 5.0
    clump_std_m: float = 0.08
    background_fraction: float = 0.2

    def __post_init__(self) -> None:
        if not (self.z_min_m < self.z_max_m and self.y_min_m < self.y_max_m):
            raise SceneError("canopy: z_min_m < z_max_m and y_min_m < y_max_m are required")
        if min(self.height_beta) <= 0 or self.half_width_m <= 0 or self.clump_std_m < 0:
            raise SceneError("canopy: height_beta > 0, half_width_m > 0 and clump_std_m >= 0 are required")
        if self.clumps_per_tree < 1 or not 0.0 <= self.background_fraction <= 1.0:
            raise SceneError("canopy: clumps_per_tree >= 1 and background_fraction in [0, 1] are required")


@dataclass(frozen=True, eq=False)
class Row:
    """Fruit along a row, in the row's world frame.

    Attributes:
        scene: Fruit positions ``[n, 3]`` (x from the row's start) and hidden properties.
        length_m: Length of the row; every fruit has ``0 <= x <= length_m``.
        tree_x_m: Positions of the trees along the row, shape ``[T]`` (may be empty).
        name: Free-form label.
    """

    scene: Scene
    length_m: float
    tree_x_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.length_m, (int, float)) or not math.isfinite(self.length_m) or self.length_m <= 0:
            raise SceneError(f"row length_m must be a finite number > 0, got {self.length_m!r}")
        x = self.scene.positions_m[:, 0]
        if len(x) and (x.min() < -1e-9 or x.max() > self.length_m + 1e-9):
            raise SceneError(f"fruit x must lie in [0, length_m={self.length_m}] (metres from the row's start); "
                             f"found {x.min():.3f}..{x.max():.3f}")
        if np.any(self.scene.appear_time_s > 0):
            raise SceneError("rows do not support late detections (appear_time_s); fruit is seen as the platform arrives")
        trees = np.asarray(self.tree_x_m, dtype=np.float64).reshape(-1)
        trees.setflags(write=False)
        object.__setattr__(self, "tree_x_m", trees)
        object.__setattr__(self, "length_m", float(self.length_m))

    @property
    def num_fruits(self) -> int:
        """Fruits on the row."""
        return self.scene.num_fruits

    @property
    def density_per_m(self) -> float:
        """Fruits per metre of row."""
        return self.num_fruits / self.length_m

    def public(self) -> Row:
        """What a planner may know (see :meth:`Scene.public`)."""
        return Row(self.scene.public(), self.length_m, self.tree_x_m, self.name)


def _tree_fruits(rng: np.random.Generator, tree_x: float, num: int, canopy: Canopy) -> np.ndarray:
    """``num`` fruit positions ``[num, 3]`` of one tree at ``tree_x``."""
    c = canopy
    k = 1 + int(rng.poisson(c.clumps_per_tree - 1.0))
    n_bg = int(rng.binomial(num, c.background_fraction))
    n_cl = num - n_bg
    band = c.z_max_m - c.z_min_m
    centres = np.column_stack([
        tree_x + rng.uniform(-0.8, 0.8, k) * c.half_width_m,
        rng.uniform(c.y_min_m, c.y_max_m, k),
        c.z_min_m + band * rng.beta(c.height_beta[0], c.height_beta[1], k),
    ])
    labels = rng.choice(k, size=n_cl, p=rng.dirichlet(np.full(k, 0.8)))
    scale = np.array([c.clump_std_m, 0.5 * c.clump_std_m, c.clump_std_m])
    clumps = centres[labels] + rng.normal(0.0, 1.0, (n_cl, 3)) * scale
    bg = np.column_stack([
        tree_x + rng.uniform(-1.0, 1.0, n_bg) * c.half_width_m,
        rng.uniform(c.y_min_m, c.y_max_m, n_bg),
        c.z_min_m + band * rng.beta(c.height_beta[0], c.height_beta[1], n_bg),
    ])
    pts = np.concatenate([clumps, bg])
    lo = np.array([tree_x - c.half_width_m, c.y_min_m, c.z_min_m])
    hi = np.array([tree_x + c.half_width_m, c.y_max_m, c.z_max_m])
    return np.clip(pts, lo, hi)


def _family_tree(rng: np.random.Generator, tree_x: float, num: int, canopy: Canopy, family: str) -> np.ndarray:
    """``num`` fruits of one tree from a scene family (issue 11), in the tree's canopy box."""
    from harvestplan.robot.description import ArmSpec, GroupSpec, Robot
    from harvestplan.scene.families import FAMILY_NAMES
    from harvestplan.scene.families import family as get_family

    if family not in FAMILY_NAMES:
        raise SceneError(f"unknown tree family {family!r}; choose one of {list(FAMILY_NAMES)}")
    c = canopy
    box = Robot("tree-box", (GroupSpec("canopy", c.z_min_m, c.z_max_m,
                                   (ArmSpec("tree", tree_x - c.half_width_m, tree_x + c.half_width_m),)),),
                y_min_m=c.y_min_m, y_max_m=c.y_max_m)
    return np.array(get_family(family)[0](box, num, rng).positions_m).reshape(-1, 3)


def orchard_row(rng: np.random.Generator, *, length_m: float = 50.0, fruits_per_m: float = 100.0,
                tree_spacing_m: float = 1.0, canopy: Canopy | None = None, tree_family: str | None = None,
                name: str = "") -> Row:
    """A generated row: a tree every ``tree_spacing_m``, ``fruits_per_m`` on average.

    Args:
        rng: The only source of randomness (same seed, same row).
        length_m: Row length.
        fruits_per_m: Mean fruits per metre of row (each tree bears a Poisson number with
            mean ``fruits_per_m * tree_spacing_m``).
        tree_spacing_m: Distance between neighbouring trees (the first at half a spacing).
        canopy: Canopy shape (default :class:`Canopy`).
        tree_family: Lay out each tree's fruit with this scene family
            (:mod:`harvestplan.scene.families`, in the tree's canopy box) instead of the
            default clumps with the canopy's height profile.
        name: Label (default describes the generator).
    """
    c = Canopy() if canopy is None else canopy
    if not (math.isfinite(length_m) and length_m > 0 and tree_spacing_m > 0 and fruits_per_m >= 0):
        raise SceneError("orchard_row: length_m > 0, tree_spacing_m > 0 and fruits_per_m >= 0 are required")
    trees = np.arange(0.5 * tree_spacing_m, length_m, tree_spacing_m)
    parts = []
    for t in trees:
        num = int(rng.poisson(fruits_per_m * tree_spacing_m))
        parts.append(_tree_fruits(rng, float(t), num, c) if tree_family is None
                     else _family_tree(rng, float(t), num, c, tree_family))
    pos = np.concatenate(parts) if parts else np.zeros((0, 3))
    pos[:, 0] = np.clip(pos[:, 0], 0.0, length_m)
    pos = pos[np.argsort(pos[:, 0], kind="stable")]
    label = name or f"row-{length_m:g}m-{fruits_per_m:g}perm" + (f"-{tree_family}" if tree_family else "")
    return Row(Scene(pos, name=label), float(length_m), trees, label)
