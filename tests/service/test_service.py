"""The gRPC service over loopback: agreement with in-process runs, sequence numbers, errors, auth, limits."""

from __future__ import annotations

import grpc
import numpy as np
import pytest

from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import OnlineSession
from harvestplan.service.client import ServiceClient, ServiceError
from harvestplan.service.proto import harvestplan_pb2 as pb
from harvestplan.service.server import Limits

from .conftest import TOKEN, Served, free_port


def test_generated_code_is_current():
    """The committed *_pb2*.py are what grpcio-tools makes of the shipped .proto."""
    pytest.importorskip("grpc_tools", reason="regenerating needs grpcio-tools (the [dev] extra)")
    from harvestplan.service.codegen import stale

    assert stale() == []


@pytest.mark.parametrize("planner", ["greedy", "ppo"])
def test_service_and_in_process_agree(served, paper, live_scene, planner):
    """The same scene and seed through the service and in process: the same makespan and picks."""
    local = play(LocalClient(OnlineSession(paper, planner, seed=2)), paper, live_scene)
    client = ServiceClient(served.address, f"agree-{planner}", token=TOKEN)
    client.create(planner=planner, seed=2)
    remote = play(client, paper, live_scene)
    client.close()
    assert remote.result.makespan_s == local.result.makespan_s
    assert remote.picks == local.picks and remote.result.picked == local.result.picked
    assert [a.to_dict() for a in remote.assignments] == [a.to_dict() for a in local.assignments]
    assert served.service.hosted[f"agree-{planner}"].closed


def _stub(served: Served):
    ch = grpc.insecure_channel(served.address)
    from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc

    return ch, pb_grpc.PlannerStub(ch), (("authorization", f"Bearer {TOKEN}"),)


def test_duplicates_and_out_of_order_are_harmless(served):
    """A repeated seq gets the first reply and changes nothing; a future seq is refused."""
    ch, stub, md = _stub(served)
    stub.CreateSession(pb.CreateSessionRequest(session_id="dup"), metadata=md)
    det = pb.DetectRequest(session_id="dup", seq=1, time_s=0.0, positions=[pb.Point(x=0.3, y=0.1, z=1.5)])
    first = stub.Detect(det, metadata=md)
    again = stub.Detect(det, metadata=md)
    assert list(first.fruit_ids) == list(again.fruit_ids) == [0]
    nxt = pb.NextRequest(session_id="dup", seq=2, group=0, time_s=0.0)
    a1, a2 = stub.Next(nxt, metadata=md), stub.Next(nxt, metadata=md)
    assert a1 == a2 and a1.kind == pb.PICK
    with pytest.raises(grpc.RpcError) as e:
        stub.Detect(pb.DetectRequest(session_id="dup", seq=5, time_s=1.0, positions=[pb.Point(x=0.5, y=0.1, z=1.4)]),
                    metadata=md)
    assert e.value.code() == grpc.StatusCode.FAILED_PRECONDITION and "expected seq 3" in e.value.details()
    st = stub.GetState(pb.StateRequest(session_id="dup"), metadata=md)
    assert st.last_seq == 2 and st.fruits == 1
    ch.close()


def test_malformed_messages_get_errors_and_change_nothing(served):
    """Bad events are INVALID_ARGUMENT (or NOT_FOUND) and the session goes on as before."""
    ch, stub, md = _stub(served)
    stub.CreateSession(pb.CreateSessionRequest(session_id="bad", max_fruits=2), metadata=md)
    bad = [
        ("Detect", pb.DetectRequest(session_id="bad", seq=1, positions=[pb.Point(x=float("nan"), y=0.1, z=1.0)])),
        ("Detect", pb.DetectRequest(session_id="bad", seq=1, positions=[pb.Point(x=0.3, y=0.1, z=1.0)] * 3)),
        ("Detect", pb.DetectRequest(session_id="bad", seq=1, time_s=-2.0, positions=[pb.Point(x=0.3, y=0.1, z=1.0)])),
        ("Report", pb.ReportRequest(session_id="bad", seq=1, fruit_id=0, arm_id=0, outcome=pb.PICKED)),
        ("Report", pb.ReportRequest(session_id="bad", seq=1, fruit_id=0, arm_id=0)),
        ("Next", pb.NextRequest(session_id="bad", seq=1, group=9)),
    ]
    for method, req in bad:
        with pytest.raises(grpc.RpcError) as e:
            getattr(stub, method)(req, metadata=md)
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT, (method, e.value.details())
    with pytest.raises(grpc.RpcError) as e:
        stub.Next(pb.NextRequest(session_id="nobody", seq=1), metadata=md)
    assert e.value.code() == grpc.StatusCode.NOT_FOUND
    with pytest.raises(grpc.RpcError) as e:
        stub.CreateSession(pb.CreateSessionRequest(session_id="../etc", robot="paper"), metadata=md)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    st = stub.GetState(pb.StateRequest(session_id="bad"), metadata=md)
    assert st.last_seq == 0 and st.fruits == 0
    ok = stub.Detect(pb.DetectRequest(session_id="bad", seq=1, positions=[pb.Point(x=0.3, y=0.1, z=1.0)]), metadata=md)
    assert list(ok.fruit_ids) == [0]
    ch.close()


def test_token_is_required(served):
    """Without the token every call is UNAUTHENTICATED."""
    client = ServiceClient(served.address, "intruder", token="wrong", retry_s=0)
    with pytest.raises(ServiceError, match="UNAUTHENTICATED"):
        client.create()
    assert "intruder" not in served.service.hosted


def test_tls(tmp_path, paper, server_kind):
    """With a certificate the service speaks TLS; a client trusting it plays a session."""
    pytest.importorskip("cryptography", reason="making a test certificate needs cryptography")
    cert, key = _self_signed()
    s = Served(tmp_path / "tls.sqlite", tls=(cert, key), server=server_kind)
    try:
        client = ServiceClient(f"localhost:{s.port}", "tls", token=TOKEN, tls_ca=cert)
        client.create()
        assert client.detect(np.array([[0.3, 0.1, 1.5]]), 0.0) == [0]
        assert client.next(0, 0.0).kind == "pick"
    finally:
        s.stop()


def test_limits_bound_each_session(tmp_path, server_kind):
    """Fruits, events, rate and sessions are bounded (RESOURCE_EXHAUSTED / INVALID_ARGUMENT)."""
    s = Served(tmp_path / "lim.sqlite", limits=Limits(max_sessions=1, max_fruits=5, max_events=3, rate_per_s=1e-3,
                                                      burst=2), server=server_kind)
    try:
        c = ServiceClient(s.address, "lim", token=TOKEN, retry_s=0)
        with pytest.raises(ServiceError, match="limit 5"):
            c.create(max_fruits=10)
        c.create(max_fruits=5)
        c.detect(np.array([[0.3, 0.1, 1.5]]), 0.0)
        c.detect(np.array([[0.4, 0.1, 1.5]]), 0.0)
        with pytest.raises(ServiceError, match="events/s"):
            c.call("Detect", pb.DetectRequest(session_id="lim", seq=3, positions=[pb.Point(x=0.5, y=0.1, z=1.5)]))
        with pytest.raises(ServiceError, match="RESOURCE_EXHAUSTED"):
            ServiceClient(s.address, "second", token=TOKEN, retry_s=0).create()
    finally:
        s.stop()
    s = Served(tmp_path / "lim2.sqlite", limits=Limits(max_events=2), server=server_kind)
    try:
        c = ServiceClient(s.address, "events", token=TOKEN, retry_s=0)
        c.create()
        c.detect(np.array([[0.3, 0.1, 1.5]]), 0.0)
        c.detect(np.array([[0.4, 0.1, 1.5]]), 0.0)
        with pytest.raises(ServiceError, match="reached 2 events"):
            c.detect(np.array([[0.5, 0.1, 1.5]]), 0.0)
    finally:
        s.stop()


@pytest.mark.parametrize("planner", ["greedy", "random"])
def test_restart_resumes_open_sessions(tmp_path, paper, live_scene, planner, server_kind):
    """A server stopped mid-session and started again on its journal resumes it; the run is unchanged."""
    local = play(LocalClient(OnlineSession(paper, planner, seed=4)), paper, live_scene)
    port = free_port()
    s = Served(tmp_path / "r.sqlite", port=port, server=server_kind)
    client = ServiceClient(f"127.0.0.1:{port}", "resume", token=TOKEN, retry_s=30)
    client.create(planner=planner, seed=4)
    calls = {"n": 0}
    orig = client.call

    def restarting_call(method, request):
        calls["n"] += 1
        if calls["n"] == 40:
            nonlocal s
            s.stop()
            s = Served(tmp_path / "r.sqlite", port=port, server=server_kind)
        return orig(method, request)

    client.call = restarting_call
    remote = play(client, paper, live_scene)
    s.stop()
    assert remote.picks == local.picks and remote.result.makespan_s == local.result.makespan_s


def _self_signed() -> tuple[bytes, bytes]:
    import datetime

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "localhost")])
    now = datetime.datetime.now(datetime.timezone.utc)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=1))
            .not_valid_after(now + datetime.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([x509.DNSName("localhost")]), critical=False)
            .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
            .sign(key, hashes.SHA256()))
    return (cert.public_bytes(serialization.Encoding.PEM),
            key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                              serialization.NoEncryption()))


def test_create_session_warms_a_cold_planner_first(served):
    """CreateSession of a planner not warmed yet warms it (once) before the session's first decision."""
    assert "nearest" not in served.service.warmed
    c = ServiceClient(served.address, "warm-nearest", token=TOKEN)
    c.create(planner="nearest")
    assert "nearest" in served.service.warmed
    took = served.service.warmed["nearest"]
    ServiceClient(served.address, "warm-nearest-2", token=TOKEN).create(planner="nearest")
    assert served.service.warmed["nearest"] == took  # not warmed twice
    assert c.next(0, 0.0).kind == "wait"  # no fruit yet; the session works
