"""`harvestplan robot-sim` and `harvestplan serve` through the entry function."""

from __future__ import annotations

import json

import pytest

from harvestplan.cli.main import main


def test_robot_sim_in_process_writes_the_run(tmp_path, capsys):
    """`robot-sim --in-process` plays a generated dynamic scene and writes its run as JSON."""
    out = tmp_path / "run.json"
    code = main(["robot-sim", "--in-process", "--num-fruits", "12", "--dynamic", "--late", "0.3", "--noise", "0.005",
                 "--seed", "3", "--out", str(out), "--json"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads(out.read_text())
    assert printed["picks"] == saved["picks"] and saved["num_fruits"] == 12 and saved["decisions"] > 0
    assert saved["picked"] == sum(1 for p in saved["picks"] if p[3])


@pytest.mark.parametrize("args, words", [
    (["robot-sim", "--num-fruits", "5"], "--server"),
    (["robot-sim", "--in-process", "--server", "127.0.0.1:1", "--num-fruits", "5"], "--server"),
    (["robot-sim", "--in-process", "--planner", "tao-ga", "--num-fruits", "5"], "cannot follow a robot"),
    (["robot-sim", "--server", "127.0.0.1:1", "--connect-timeout", "0", "--num-fruits", "5"], "--connect-timeout"),
    (["serve", "--tls-cert", "x.pem"], "--tls-key"),
    (["serve", "--journal", "/nonexistent/dir/j.sqlite"], "journal"),
    (["serve", "--warm", "greedy,nosuch"], "--warm"),
    (["serve", "--detect-slack-ms", "-1"], "--detect-slack-ms"),
    (["serve", "--threads", "-2"], "--threads"),
    (["serve", "--workers", "0"], "--workers"),
    (["serve", "--server", "twisted"], "--server"),
    (["serve", "--workers", "2", "--address", "0.0.0.0:0", "--token", "t"], "--advertise-host"),
    (["serve", "--workers", "2", "--address", "nonsense"], "--address"),
])
def test_bad_input_is_one_line_and_exit_2(args, words, capsys):
    """Bad options: exit 2 and one `error:` line naming the problem."""
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and words in err[0]


def test_robot_sim_without_a_server_says_so(capsys):
    """robot-sim against a port nothing listens on: exit 2 after --connect-timeout, one line naming the address."""
    pytest.importorskip("grpc", reason="the service needs the [service] extra")
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    assert main(["robot-sim", "--server", f"127.0.0.1:{port}", "--num-fruits", "3", "--connect-timeout", "0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"cannot reach the planning service at 127.0.0.1:{port} within 0.5 s" in err[0]
