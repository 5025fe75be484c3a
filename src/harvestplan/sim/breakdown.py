"""Per-pick time split (Table 4, issue 12): motion, gripper, avoidance and waits by cause, from the trace.

A pick's time (``Attempt.pick_time_s``) runs from when its arm was ready for it to the end
of its placement. Within that window every segment of the arm's timeline is one of:
motion (approach, extend, retract), gripper (grasp, place), avoid (pushed aside by another
arm or beam) or a wait with its cause (:data:`harvestplan.sim.trace.WAIT_CAUSES`).
"""

from __future__ import annotations

from typing import Any

from harvestplan.sim.trace import WAIT_CAUSES, Trace

MOTION = ("approach", "extend", "retract")
GRIPPER = ("grasp", "place")


def pick_breakdown(trace: Trace) -> list[dict[str, Any]]:
    """One row per attempt, in start order: arm, fruit, attempt no, pick time and its split (s)."""
    by_arm: dict[int, list] = {}
    for s in trace.segments:
        by_arm.setdefault(s.arm_id, []).append(s)
    rows = []
    for at in sorted(trace.attempts, key=lambda a: a.start_s):
        lo, hi = at.start_s - at.wait_s, at.place_end_s
        row: dict[str, Any] = {"arm_id": at.arm_id, "fruit_id": at.fruit_id, "attempt_no": at.attempt_no,
                               "pick_s": at.pick_time_s, "motion_s": 0.0, "gripper_s": 0.0, "avoid_s": 0.0}
        row.update({f"wait_{c}_s": 0.0 for c in WAIT_CAUSES if c})
        for s in by_arm.get(at.arm_id, []):
            d = min(s.end_s, hi) - max(s.start_s, lo)
            if d <= 0:
                continue
            if s.kind in MOTION:
                row["motion_s"] += d
            elif s.kind in GRIPPER:
                row["gripper_s"] += d
            elif s.kind == "avoid":
                row["avoid_s"] += d
            elif s.kind == "wait" and s.cause:
                row[f"wait_{s.cause}_s"] += d
        rows.append(row)
    return rows


def concurrent_rp_s(trace: Trace) -> float:
    """Time two arms of one group spend in RP (retract or place) at once: Fig. 3's (RP, RP), summed over groups."""
    rp: dict[int, list[tuple[float, float]]] = {}
    for s in trace.segments:
        if s.kind in ("retract", "place"):
            rp.setdefault(s.arm_id, []).append((s.start_s, s.end_s))
    total = 0.0
    arms = sorted(rp)
    for i, a in enumerate(arms):
        for b in arms[i + 1:]:
            if trace.arm_group[a] != trace.arm_group[b]:
                continue
            for s0, e0 in rp[a]:
                for s1, e1 in rp[b]:
                    total += max(0.0, min(e0, e1) - max(s0, s1))
    return total
