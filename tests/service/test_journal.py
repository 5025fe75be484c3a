"""The SQLite session journal: events round-trip, checkpoints run off the request path."""

from __future__ import annotations

import time

from harvestplan.service.journal import Journal


def test_events_survive_reopen_and_checkpoints_run_in_the_background(tmp_path):
    """Events committed are read back after a reopen; the log is checkpointed by the journal's thread, not by commits."""
    path = tmp_path / "j.sqlite"
    j = Journal(path, checkpoint_s=0.05)
    assert j._db.execute("PRAGMA wal_autocheckpoint").fetchone()[0] == 0  # no checkpoint inside a commit
    j.create("s1", {"planner": "greedy"})
    for seq in range(1, 201):
        j.append("s1", seq, "next", b"req%d" % seq, b"rep", {"rng": seq} if seq % 2 else None)
    deadline = time.monotonic() + 30
    while path.stat().st_size <= 8192 and time.monotonic() < deadline:  # the commits went to the log only
        time.sleep(0.05)
    assert path.stat().st_size > 8192  # the events reached the main file: a checkpoint ran
    j.close()
    assert not j._checkpointer.is_alive()
    j2 = Journal(path, checkpoint_s=0)
    events = list(j2.events("s1"))
    assert [e[0] for e in events] == list(range(1, 201))
    assert events[0][2] == b"req1" and events[0][4] == {"rng": 1} and events[1][4] is None
    j2.close()
