"""The Play stream: the robot loop on one bidirectional stream, with the unary calls' rules."""

from __future__ import annotations

import queue
import time

import grpc
import numpy as np
import pytest

from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import OnlineSession
from harvestplan.service.client import ServiceClient, ServiceError
from harvestplan.service.proto import harvestplan_pb2 as pb
from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc

from .conftest import TOKEN

MD = (("authorization", f"Bearer {TOKEN}"),)


def test_stream_and_in_process_agree(served, paper, live_scene):
    """A robot on a Play stream gets exactly the in-process run: makespan, picks and every assignment."""
    local = play(LocalClient(OnlineSession(paper, "greedy", seed=2)), paper, live_scene)
    client = ServiceClient(served.address, "stream-agree", token=TOKEN, stream=True)
    client.create(seed=2)
    remote = play(client, paper, live_scene)
    client.close()
    client.close_channel()
    assert remote.result.makespan_s == local.result.makespan_s and remote.picks == local.picks
    assert [a.to_dict() for a in remote.assignments] == [a.to_dict() for a in local.assignments]
    deadline = time.monotonic() + 10
    while served.service._streams and time.monotonic() < deadline:  # the server sees the stream end a moment later
        time.sleep(0.01)
    assert served.service.hosted["stream-agree"].closed and served.service._streams == 0


def test_refused_event_ends_the_stream_and_the_session_goes_on(served):
    """A malformed event ends the stream with INVALID_ARGUMENT, changes nothing; the next event opens a new stream."""
    client = ServiceClient(served.address, "stream-bad", token=TOKEN, stream=True, retry_s=0)
    client.create(max_fruits=2)
    with pytest.raises(ServiceError, match="INVALID_ARGUMENT"):
        client.detect(np.array([[float("nan"), 0.1, 1.0]]), 0.0)
    client.seq = 0  # the refused event was not applied: its number is free again
    assert client.detect(np.array([[0.3, 0.1, 1.5]]), 0.0) == [0]
    assert client.next(0, 0.0).kind == "pick" and client.state().last_seq == 2
    client.close_channel()


def test_stream_repeats_are_harmless_and_need_the_token(served):
    """A repeated seq on the stream gets the journalled reply; an empty Event or a wrong token is refused."""
    ch = grpc.insecure_channel(served.address)
    stub = pb_grpc.PlannerStub(ch)
    stub.CreateSession(pb.CreateSessionRequest(session_id="stream-dup"), metadata=MD)
    outbox: queue.SimpleQueue = queue.SimpleQueue()
    replies = stub.Play(iter(outbox.get, None), metadata=MD)
    det = pb.DetectRequest(session_id="stream-dup", seq=1, positions=[pb.Point(x=0.3, y=0.1, z=1.5)])
    for _ in range(2):
        outbox.put(pb.Event(detect=det))
        assert list(next(replies).detect.fruit_ids) == [0]
    outbox.put(pb.Event())
    with pytest.raises(grpc.RpcError) as e:
        next(replies)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    intruder = stub.Play(iter([pb.Event(detect=det)]), metadata=(("authorization", "Bearer wrong"),))
    with pytest.raises(grpc.RpcError) as e:
        next(intruder)
    assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED
    assert stub.GetState(pb.StateRequest(session_id="stream-dup"), metadata=MD).last_seq == 1
    ch.close()


def test_robot_sim_on_a_stream_plays_the_in_process_run(served, tmp_path):
    """`robot-sim --stream` against the server gives the picks of `robot-sim --in-process` on the same scene."""
    import json

    from harvestplan.cli.main import main

    common = ["--num-fruits", "12", "--dynamic", "--late", "0.3", "--seed", "4"]
    assert main(["robot-sim", "--in-process", *common, "--out", str(tmp_path / "local.json")]) == 0
    assert main(["robot-sim", "--server", served.address, "--token", TOKEN, "--stream", *common,
                 "--out", str(tmp_path / "remote.json")]) == 0
    local, remote = (json.loads((tmp_path / f"{k}.json").read_text()) for k in ("local", "remote"))
    assert remote["picks"] == local["picks"] and remote["makespan_s"] == local["makespan_s"]


def test_open_streams_are_bounded(tmp_path, server_kind):
    """A server keeps at most max_sessions streams open: one more is RESOURCE_EXHAUSTED, the open one goes on."""
    from harvestplan.service.server import Limits

    from .conftest import Served

    s = Served(tmp_path / "streams.sqlite", limits=Limits(max_sessions=1), server=server_kind)
    ch = grpc.insecure_channel(s.address)
    try:
        stub = pb_grpc.PlannerStub(ch)
        stub.CreateSession(pb.CreateSessionRequest(session_id="one"), metadata=MD)
        outbox: queue.SimpleQueue = queue.SimpleQueue()
        first = stub.Play(iter(outbox.get, None), metadata=MD)
        det = pb.DetectRequest(session_id="one", seq=1, positions=[pb.Point(x=0.3, y=0.1, z=1.5)])
        outbox.put(pb.Event(detect=det))
        assert list(next(first).detect.fruit_ids) == [0]  # the first stream is open on the server
        with pytest.raises(grpc.RpcError) as e:
            next(stub.Play(iter([pb.Event(detect=det)]), metadata=MD))
        assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
        outbox.put(pb.Event(next=pb.NextRequest(session_id="one", seq=2, group=0)))
        assert next(first).next.kind == pb.PICK
        outbox.put(None)
    finally:
        ch.close()
        s.stop()
