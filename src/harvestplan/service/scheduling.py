"""Whose event runs next: a bounded number of event slots, handed out earliest deadline first.

The server applies and journals at most ``n`` events (of all sessions) at a time (Python runs
one thread at a time anyway; see :mod:`harvestplan.service.server`). When events queue, the
slot goes to the one with the earliest *deadline*: its arrival time plus the slack of its
kind. A decision (``next``) and an outcome (``report``, which the robot sends just before
asking that group's next decision) have no slack: an arm waits for them. A detection or a
close may wait its slack (the server's default: 200 ms, ``serve --detect-slack-ms``) behind
decisions that arrive after it, never longer: once its deadline is the earliest, it goes
first, so nothing starves. Without a queue (the usual case: a server far from saturated)
every event goes at once, in arrival order.

Hand-written (a heap of per-waiter gates): the standard library's semaphores wake waiters in no
defined order, and a condition variable's ``notify_all`` would wake every queued thread for
each event.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

DECISION_KINDS = ("next", "report")
"""Events an arm waits for: no slack."""


class EventSlots:
    """At most ``n`` events at once; waiting events in order of deadline (arrival + slack of their kind).

    Args:
        n: Events at once (0: no bound, no queue).
        slack_s: Seconds an event of each kind may wait behind later decisions (kinds not named: 0).
    """

    def __init__(self, n: int, slack_s: Mapping[str, float] | None = None) -> None:
        self.n = int(n)
        self.slack_s = dict(slack_s or {})
        self._mutex = threading.Lock()
        self._busy = 0
        self._waiting: list[tuple[float, int, threading.Lock]] = []
        self._order = itertools.count()

    def acquire(self, kind: str) -> None:
        """Wait for a slot (earliest deadline first among the waiting)."""
        if self.n <= 0:
            return
        with self._mutex:
            if self._busy < self.n:  # a free slot means nobody waits: a slot is handed on, never freed, while any does
                self._busy += 1
                return
            gate = threading.Lock()
            gate.acquire()
            deadline_s = time.perf_counter() + self.slack_s.get(kind, 0.0)
            heapq.heappush(self._waiting, (deadline_s, next(self._order), gate))
        gate.acquire()  # released by the event whose slot this one takes over

    def release(self) -> None:
        """Give the slot to the waiting event with the earliest deadline, or free it."""
        if self.n <= 0:
            return
        with self._mutex:
            if self._waiting:
                heapq.heappop(self._waiting)[2].release()
            else:
                self._busy -= 1

    @contextmanager
    def turn(self, kind: str) -> Iterator[None]:
        """``with slots.turn("next"): ...`` holds a slot for the block."""
        self.acquire(kind)
        try:
            yield
        finally:
            self.release()

    @property
    def waiting(self) -> int:
        """Events queued for a slot now."""
        with self._mutex:
            return len(self._waiting)
