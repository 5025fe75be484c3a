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
each event. :class:`EventSlots` serves the ``sync`` server's threads; :class:`LoopTurns` the same
order to the coroutines of the ``aio`` server's event loop.
"""

from __future__ import annotations

import asyncio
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


class LoopTurns:
    """:class:`EventSlots` for one asyncio event loop (the ``aio`` server): one event at a time, earliest deadline
    first, with the same slack per kind.

    An event coroutine ``await``\\ s :meth:`wait` on arrival and calls :meth:`done` when its handler has run (inline,
    without awaiting in between). Turns are handed out by a callback the loop runs after every callback that is
    ready now (``call_soon``), so every call that has arrived by then is queued and the earliest deadline among them
    goes first; with nothing queued the event goes at once (one loop pass later).

    Args:
        slack_s: Seconds an event of each kind may wait behind later decisions (kinds not named: 0).
    """

    def __init__(self, slack_s: Mapping[str, float] | None = None) -> None:
        self.slack_s = dict(slack_s or {})
        self._waiting: list[tuple[float, int, asyncio.Future[None]]] = []
        self._order = itertools.count()
        self._busy = False
        self._handing = False  # a hand-over callback is scheduled

    async def wait(self, kind: str) -> None:
        """Until this event's turn (earliest deadline first among the waiting)."""
        loop = asyncio.get_running_loop()
        gate: asyncio.Future[None] = loop.create_future()
        heapq.heappush(self._waiting, (time.perf_counter() + self.slack_s.get(kind, 0.0), next(self._order), gate))
        self._schedule(loop)
        try:
            await gate
        except asyncio.CancelledError:  # cancelled after its turn came: hand the turn on
            if gate.done() and not gate.cancelled():
                self.done()
            raise

    def done(self) -> None:
        """The event that had the turn is over: the next one's turn comes after the callbacks ready now."""
        self._busy = False
        if self._waiting:
            self._schedule(asyncio.get_running_loop())

    def _schedule(self, loop: asyncio.AbstractEventLoop) -> None:
        if not self._busy and not self._handing:
            self._handing = True
            loop.call_soon(self._hand_over)

    def _hand_over(self) -> None:
        self._handing = False
        while self._waiting and not self._busy:
            gate = heapq.heappop(self._waiting)[2]
            if not gate.done():  # a cancelled call's gate is skipped
                self._busy = True
                gate.set_result(None)

    @property
    def waiting(self) -> int:
        """Events queued for their turn now."""
        return len(self._waiting)
