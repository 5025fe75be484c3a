"""What a row run reports: fruit per second, share picked, arm utilisation, per stop."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class StopRecord:
    """One stop of the platform (stop-and-go): the window the arms worked.

    Attributes:
        platform_x_m: World x of the robot's base frame at this stop.
        arrive_s: Row clock when the platform came to rest here.
        dwell_s: Time the arms worked here (the window's makespan: last placement end).
        move_s: Time of the advance to this stop from the previous one (0 for the first).
        num_fruits: Open fruits in the window when the platform arrived.
        picked: Fruits picked at this stop.
        attempts: Pick attempts made here.
        grasp_end_s: When the window's last grasp ended, from the arrival (-1: no attempt; the
            fruit is off the tree then, and only retraction and placement are left).
        picks: The window's attempts in the order decided, ``(row fruit id, global arm id)``
            (what continuous motion replays, rows/replay.py; not in :meth:`RowResult.to_dict`).
        pick_decided_s: When each of ``picks`` was decided, from the arrival (the window plan's
            clock, which a clocked replay keeps; not in :meth:`RowResult.to_dict`).
        pick_grasp_end_s: When each of ``picks`` ended its grasp, from the arrival (likewise).
    """

    platform_x_m: float
    arrive_s: float
    dwell_s: float
    move_s: float
    num_fruits: int
    picked: int
    attempts: int
    grasp_end_s: float = -1.0
    picks: tuple[tuple[int, int], ...] = field(default=(), repr=False)
    pick_decided_s: tuple[float, ...] = field(default=(), repr=False)
    pick_grasp_end_s: tuple[float, ...] = field(default=(), repr=False)


@dataclass(frozen=True)
class RowResult:
    """Outcome of one row run.

    Attributes:
        mode: ``stop-and-go`` or ``continuous``.
        planner: Registry name of the planner that planned every window (or decided online).
        rule: Stop-and-go: the advance rule (``step_fraction``, ``dwell_cap_s``); continuous:
            ``speed_mps`` and the platform's position at time 0, ``start_x_m``.
        num_fruits: Fruits on the row.
        reachable: Fruits some arm can reach at some platform position (y and z within reach).
        picked: Fruits picked.
        dropped: Fruits dropped by failed attempts.
        attempts: Pick attempts.
        total_time_s: From the first stop's arrival to the last placement.
        moving_s: Time the platform spent driving.
        arm_busy_s: Per arm, time in a pick stage (approach ... place).
        planning_time_s: Planner calculation time over all windows.
        stops: Per stop, :class:`StopRecord` (none under continuous motion).
        picked_x_m: World x of every picked fruit (for the plot along the row).
        platform_path: Continuous motion: the platform's world x over time, ``[P, 2]`` rows of
            ``(t_s, x_m)`` at every speed change and at the end (linear between them); empty
            for stop-and-go (its path is the stops).
    """

    mode: str
    planner: str
    rule: dict[str, float]
    num_fruits: int
    reachable: int
    picked: int
    dropped: int
    attempts: int
    total_time_s: float
    moving_s: float
    arm_busy_s: tuple[float, ...]
    planning_time_s: float
    stops: tuple[StopRecord, ...] = ()
    picked_x_m: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    platform_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)

    @property
    def fruit_per_s(self) -> float:
        """Throughput: fruits picked per second of row time."""
        return self.picked / self.total_time_s if self.total_time_s > 0 else 0.0

    @property
    def share_picked(self) -> float:
        """Picked / all fruits on the row."""
        return self.picked / self.num_fruits if self.num_fruits else 1.0

    @property
    def share_of_reachable(self) -> float:
        """Picked / fruits the design can reach (what the advance rule trades against speed)."""
        return self.picked / self.reachable if self.reachable else 1.0

    @property
    def arm_utilisation(self) -> float:
        """Mean over arms of the share of row time spent in a pick stage."""
        if not self.arm_busy_s or self.total_time_s <= 0:
            return 0.0
        return float(np.mean(self.arm_busy_s)) / self.total_time_s

    def summary(self) -> str:
        """A few human-readable lines."""
        return (f"{self.mode} with {self.planner}: {self.fruit_per_s:.3f} fruit/s, picked {self.picked}/{self.num_fruits} "
                f"({100 * self.share_picked:.1f} %, {100 * self.share_of_reachable:.1f} % of reachable), "
                f"{self.total_time_s:.0f} s ({self.moving_s:.0f} s driving, {len(self.stops)} stops), "
                f"arm utilisation {100 * self.arm_utilisation:.0f} %")

    def to_dict(self, *, with_stops: bool = True) -> dict[str, Any]:
        """JSON-ready metrics (derived figures included)."""
        d = {k: v for k, v in asdict(self).items() if k not in ("stops", "picked_x_m", "platform_path")}
        d.update(fruit_per_s=self.fruit_per_s, share_picked=self.share_picked,
                 share_of_reachable=self.share_of_reachable, arm_utilisation=self.arm_utilisation,
                 num_stops=len(self.stops))
        if with_stops:
            d["stops"] = [{k: v for k, v in asdict(s).items() if k not in ("picks", "pick_decided_s", "pick_grasp_end_s")} for s in self.stops]
        return d
