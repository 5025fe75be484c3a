"""The paper's own numbers (Xie et al., Horticulturae 2025), for side-by-side tables.

Every constant cites its table. ``[32]`` is the double-chromosome GA of Tao et al.; "ours"
is the paper's PPO. Values are copied from the paper's text
(``shared/seed/000_00bfd851700f6340.txt``).
"""

from __future__ import annotations

from typing import TypedDict


class Table2Row(TypedDict):
    """One planner's row of Table 2 (s); ``calc`` is ``None`` where the paper gives none."""

    max: float
    min: float
    mean: float
    var: float
    calc: float | None


# Table 2: static environment, 5 runs per layout size (s); Calc. = calculation time (s).
TABLE2: dict[int, dict[str, Table2Row]] = {
    25: {
        "random": {"max": 320.6, "min": 220.0, "mean": 265.2, "var": 581.6, "calc": None},
        "tao-ga": {"max": 173.60, "min": 159.3, "mean": 165.3, "var": 36.7, "calc": 6.3},
        "ppo": {"max": 164.5, "min": 150.8, "mean": 156.7, "var": 33.5, "calc": 1.0},
    },
    50: {
        "random": {"max": 591.1, "min": 449.1, "mean": 535.1, "var": 1536.5, "calc": None},
        "tao-ga": {"max": 303.6, "min": 284.9, "mean": 296.0, "var": 64.5, "calc": 13.1},
        "ppo": {"max": 291.2, "min": 279.8, "mean": 286.2, "var": 22.7, "calc": 1.16},
    },
}

# Table 3: dynamic environment (fruits may need two attempts), 3 rounds per size.
# (total time s, average time per attempt s, remaining fruits)
TABLE3: dict[int, dict[str, list[tuple[float, float, int]]]] = {
    25: {
        "tao-ga": [(153.4, 6.1, 4), (181.2, 7.2, 4), (166.7, 6.7, 4)],
        "ppo": [(189.3, 6.5, 0), (185.2, 6.4, 0), (193.9, 6.7, 0)],
    },
    50: {
        "tao-ga": [(283.3, 5.7, 9), (294.4, 5.9, 9), (304.9, 6.1, 9)],
        "ppo": [(335.8, 5.7, 1), (299.5, 5.1, 2), (318.8, 5.4, 2)],
    },
}

# Table 4: round II of 25 fruits: per pick (arm, picking time s); repeats listed after.
TABLE4: dict[str, list[tuple[int, float]]] = {
    "tao-ga": [(1, 8.2), (3, 8.6), (2, 7.4), (4, 8.1), (1, 7.6), (2, 7.9), (2, 8.7), (3, 14.6), (1, 14.7),
               (4, 12.8), (2, 15.3), (1, 16.4), (3, 15.2), (1, 13.8), (2, 17.1), (4, 10.8), (2, 8.6),
               (1, 8.2), (3, 15.3), (2, 14.2), (1, 7.6), (3, 18.4), (4, 8.3), (3, 8.1), (2, 9.2)],
    "ppo": [(2, 8.4), (3, 12.7), (1, 7.2), (4, 8.8), (2, 8.0), (2, 8.3), (1, 8.1), (3, 16.2), (2, 8.5),
            (1, 8.4), (4, 17.1), (2, 16.3), (3, 10.8), (4, 8.9), (1, 8.7), (3, 16.9), (2, 8.7), (1, 7.6),
            (2, 7.8), (1, 6.9), (2, 7.2), (1, 7.5), (4, 20.7), (1, 9.3), (2, 8.1),
            (1, 7.8), (2, 7.4), (4, 8.5), (2, 7.9)],
}

# Table 5: energy on the real robot (Wh) per round.
TABLE5: dict[int, dict[str, list[float]]] = {
    25: {"tao-ga": [76.7, 88.9, 80.3], "ppo": [78.9, 86.4, 80.1]},
    50: {"tao-ga": [146.3, 143.4, 161.2], "ppo": [142.6, 133.1, 142.0]},
}
