"""The session journal: every accepted event of every session, in SQLite (stdlib ``sqlite3``).

A session is its creation parameters plus its events in sequence order; replaying them
rebuilds it exactly (decisions are replayed as journalled, with the planner's random state),
so a server restarted after a crash resumes every open session. Each event is committed
before its reply is sent.

Durability and cost: WAL mode with ``synchronous=NORMAL``. A commit appends the event's pages
to the write-ahead log with ``write()`` and returns without ``fsync``: a killed process
(SIGKILL, a crash) loses nothing it has answered, since the log is in the operating system's
page cache; only a power loss or kernel crash can lose the events since the log was last
synced (at most ``checkpoint_s`` of them; a server that must survive those too needs
``synchronous=FULL``, an ``fsync`` per event, a few milliseconds each on common disks). The log is copied
into the database (a checkpoint, which syncs) by a background thread every
``checkpoint_s``, never by a request (SQLite's automatic checkpoint would run inside the
commit that crosses 1000 pages, a latency spike of one request). ``events`` is a
``WITHOUT ROWID`` table: one B-tree, so a commit writes one leaf page instead of two.

Tables::

    sessions(id TEXT PRIMARY KEY, config TEXT, created_s REAL, closed INTEGER)
    events(session TEXT, seq INTEGER, kind TEXT, request BLOB, reply BLOB, extra TEXT,
           PRIMARY KEY (session, seq)) WITHOUT ROWID
"""

from __future__ import annotations

import json
import logging
import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, config TEXT NOT NULL, created_s REAL NOT NULL,
                                     closed INTEGER NOT NULL DEFAULT 0);
CREATE TABLE IF NOT EXISTS events (session TEXT NOT NULL, seq INTEGER NOT NULL, kind TEXT NOT NULL,
                                   request BLOB NOT NULL, reply BLOB NOT NULL, extra TEXT,
                                   PRIMARY KEY (session, seq)) WITHOUT ROWID;
"""


class Journal:
    """One SQLite file shared by all sessions of a server (thread-safe).

    Args:
        path: Database file (created when missing); ``":memory:"`` for tests.
        checkpoint_s: Seconds between background checkpoints (0: SQLite's own, in the commits).
    """

    def __init__(self, path: str | Path, *, checkpoint_s: float = 1.0) -> None:
        self.path = str(path)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)
        self._stop = threading.Event()
        self._checkpointer: threading.Thread | None = None
        if checkpoint_s > 0 and self.path != ":memory:":
            self._db.execute("PRAGMA wal_autocheckpoint=0")
            self._checkpointer = threading.Thread(target=self._checkpoints, args=(float(checkpoint_s),),
                                                  name="journal-checkpoint", daemon=True)
            self._checkpointer.start()

    def _checkpoints(self, every_s: float) -> None:
        """Copy the log into the database now and then, on a connection of its own (never blocks writers)."""
        db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        try:
            while not self._stop.wait(every_s):
                try:
                    db.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchall()
                except sqlite3.OperationalError as exc:  # busy: the next round copies it
                    log.debug("journal checkpoint skipped: %s", exc)
        finally:
            db.close()

    def close(self) -> None:
        """Stop the checkpoints and close the database (its log is checkpointed on close)."""
        self._stop.set()
        if self._checkpointer is not None:
            self._checkpointer.join()
        with self._lock:
            self._db.close()

    def create(self, session_id: str, config: dict[str, Any]) -> None:
        """Record a new session."""
        with self._lock:
            self._db.execute("INSERT INTO sessions (id, config, created_s) VALUES (?, ?, ?)",
                             (session_id, json.dumps(config, sort_keys=True), time.time()))

    def append(self, session_id: str, seq: int, kind: str, request: bytes, reply: bytes,
               extra: dict[str, Any] | None = None) -> None:
        """Record one event (committed when this returns)."""
        with self._lock:
            self._db.execute("INSERT INTO events VALUES (?, ?, ?, ?, ?, ?)",
                             (session_id, seq, kind, request, reply, None if extra is None else json.dumps(extra)))

    def mark_closed(self, session_id: str) -> None:
        """The session is over (not resumed on restart; kept for the record)."""
        with self._lock:
            self._db.execute("UPDATE sessions SET closed = 1 WHERE id = ?", (session_id,))

    def sessions(self, *, open_only: bool = True) -> list[tuple[str, dict[str, Any], bool]]:
        """``(id, config, closed)`` of every (open) session, oldest first."""
        q = "SELECT id, config, closed FROM sessions" + (" WHERE closed = 0" if open_only else "") + " ORDER BY created_s"
        with self._lock:
            rows = self._db.execute(q).fetchall()
        return [(r[0], json.loads(r[1]), bool(r[2])) for r in rows]

    def events(self, session_id: str) -> Iterator[tuple[int, str, bytes, bytes, dict[str, Any] | None]]:
        """``(seq, kind, request, reply, extra)`` of a session, in sequence order."""
        with self._lock:
            rows = self._db.execute("SELECT seq, kind, request, reply, extra FROM events WHERE session = ? ORDER BY seq",
                                    (session_id,)).fetchall()
        for seq, kind, req, rep, extra in rows:
            yield int(seq), kind, bytes(req), bytes(rep), None if extra is None else json.loads(extra)

    def reply(self, session_id: str, seq: int) -> tuple[str, bytes] | None:
        """``(kind, reply)`` of an event already applied, or None."""
        with self._lock:
            row = self._db.execute("SELECT kind, reply FROM events WHERE session = ? AND seq = ?",
                                   (session_id, seq)).fetchone()
        return None if row is None else (row[0], bytes(row[1]))
