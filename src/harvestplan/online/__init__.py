"""The planner in the robot's loop: an online session fed by detections and pick reports.

    from harvestplan.online import OnlineSession
    s = OnlineSession(robot, "greedy", seed=0)
    ids = s.detect([[0.4, 0.1, 1.3]], time_s=0.0)
    a = s.next(0, time_s=0.0)                      # an Assignment with timed targets
    s.report(a.fruit_id, a.arm_id, "picked", start_s=..., end_s=...)

``harvestplan serve`` (:mod:`harvestplan.service`) puts sessions behind gRPC.
"""

from __future__ import annotations

from harvestplan.online.session import Assignment, CameraExtrinsics, OnlineSession

__all__ = ["Assignment", "CameraExtrinsics", "OnlineSession"]
