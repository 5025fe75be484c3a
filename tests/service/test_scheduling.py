"""Tests of the event slots (earliest deadline first, bounded, no starvation)."""

from __future__ import annotations

import threading
import time

from harvestplan.service.scheduling import EventSlots


def _queue_up(slots: EventSlots, kinds: list[str], order: list[str]) -> list[threading.Thread]:
    """Start one thread per kind, each queued for a slot before the next starts; each notes its kind on its turn."""
    threads = []
    for k, kind in enumerate(kinds):
        def run(kind: str = kind, k: int = k) -> None:
            with slots.turn(kind):
                order.append(f"{kind}{k}")
        before = slots.waiting
        t = threading.Thread(target=run)
        t.start()
        threads.append(t)
        deadline = time.monotonic() + 5
        while slots.waiting <= before and time.monotonic() < deadline:
            time.sleep(0.001)
    return threads


def test_decisions_overtake_detections_within_their_slack() -> None:
    """A Next and a Report that arrive after a queued Detect get the slot first; FIFO among equals."""
    slots, order = EventSlots(1, {"detect": 10.0}), []
    slots.acquire("next")  # the slot is busy
    threads = _queue_up(slots, ["detect", "next", "report", "next"], order)
    assert slots.waiting == 4
    slots.release()
    for t in threads:
        t.join(5)
    assert order == ["next1", "report2", "next3", "detect0"]
    assert slots.waiting == 0


def test_detection_past_its_slack_goes_first() -> None:
    """A Detect that has waited its whole slack is not overtaken by a later Next (no starvation)."""
    slots, order = EventSlots(1, {"detect": 0.01}), []
    slots.acquire("next")
    threads = _queue_up(slots, ["detect"], order)
    time.sleep(0.05)  # the Detect's deadline passes while the slot is held
    threads += _queue_up(slots, ["next"], order)
    slots.release()
    for t in threads:
        t.join(5)
    assert order == ["detect0", "next0"]


def test_slots_bound_the_events_at_once() -> None:
    """With two slots, never more than two events run at once, and every event runs."""
    slots, lock, state = EventSlots(2), threading.Lock(), {"now": 0, "most": 0, "done": 0}

    def event() -> None:
        with slots.turn("next"):
            with lock:
                state["now"] += 1
                state["most"] = max(state["most"], state["now"])
            time.sleep(0.002)
            with lock:
                state["now"] -= 1
                state["done"] += 1

    threads = [threading.Thread(target=event) for _ in range(12)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert state == {"now": 0, "most": 2, "done": 12}


def test_no_bound_never_queues() -> None:
    """n = 0: acquire and release do nothing."""
    slots = EventSlots(0)
    for _ in range(3):
        slots.acquire("detect")
    slots.release()
    assert slots.waiting == 0
