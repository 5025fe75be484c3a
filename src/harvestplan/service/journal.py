"""The session journal: every accepted event of every session, in SQLite (stdlib ``sqlite3``).

A session is its creation parameters plus its events in sequence order; replaying them
rebuilds it exactly (decisions are replayed as journalled, with the planner's random state),
so a server restarted after a crash resumes every open session. Each event is committed
before its reply is sent (WAL mode: a killed process loses nothing it has answered).

Tables::

    sessions(id TEXT PRIMARY KEY, config TEXT, created_s REAL, closed INTEGER)
    events(session TEXT, seq INTEGER, kind TEXT, request BLOB, reply BLOB, extra TEXT,
           PRIMARY KEY (session, seq))
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, config TEXT NOT NULL, created_s REAL NOT NULL,
                                     closed INTEGER NOT NULL DEFAULT 0);
CREATE TABLE IF NOT EXISTS events (session TEXT NOT NULL, seq INTEGER NOT NULL, kind TEXT NOT NULL,
                                   request BLOB NOT NULL, reply BLOB NOT NULL, extra TEXT,
                                   PRIMARY KEY (session, seq));
"""


class Journal:
    """One SQLite file shared by all sessions of a server (thread-safe).

    Args:
        path: Database file (created when missing); ``":memory:"`` for tests.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)

    def close(self) -> None:
        """Close the database."""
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
