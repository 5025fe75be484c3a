"""Between protobuf messages and the library's objects: detections and assignments convert without loss."""

from __future__ import annotations

import numpy as np

from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import OnlineSession
from harvestplan.service.convert import assignment_from_pb, assignment_to_pb, detect_points
from harvestplan.service.proto import harvestplan_pb2 as pb


def test_detect_points_keep_order_and_values():
    """A Detect's points come out as one [k, 3] row per point, in order, zeros (omitted on the wire) included."""
    pts = np.array([[0.1, 0.2, 0.3], [0.0, -1.5, 2.25], [7.0, 0.0, 0.0]])
    req = pb.DetectRequest.FromString(pb.DetectRequest(
        session_id="s", seq=1, positions=[pb.Point(x=x, y=y, z=z) for x, y, z in pts]).SerializeToString())
    out = detect_points(req)
    assert out.shape == (3, 3) and out.dtype == np.float64
    assert np.array_equal(out, pts)
    assert detect_points(pb.DetectRequest(session_id="s", seq=1)).shape == (0, 3)


def test_assignments_round_trip_through_their_message(paper, live_scene):
    """Every assignment of a played scene (picks with timed targets, waits) survives to_pb, the wire and from_pb."""
    seen = []

    class Keep(LocalClient):
        def next(self, group, time_s):  # noqa: ANN001, ANN201
            a = super().next(group, time_s)
            seen.append(a)
            return a

    play(Keep(OnlineSession(paper, "greedy", seed=1)), paper, live_scene)
    assert any(a.kind == "pick" and a.targets for a in seen)
    for a in seen:
        wire = assignment_to_pb(a).SerializeToString()
        assert assignment_from_pb(pb.Assignment.FromString(wire)) == a
