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


def test_loop_turns_give_decisions_first_then_the_rest_in_order() -> None:
    """On an event loop: events queued together go decisions first, FIFO among equals, one at a time."""
    import asyncio

    from harvestplan.service.scheduling import LoopTurns

    async def main() -> tuple[list[str], int]:
        turns, order, most = LoopTurns({"detect": 10.0, "close": 10.0}), [], 0
        running = 0

        async def event(name: str, kind: str) -> None:
            nonlocal running, most
            await turns.wait(kind)
            running += 1
            most = max(most, running)
            order.append(name)
            await asyncio.sleep(0)  # still its turn: nobody else may run meanwhile
            running -= 1
            turns.done()

        await asyncio.gather(*(event(f"{k}{i}", k) for i, k in enumerate(["detect", "next", "close", "report",
                                                                            "next", "detect"])))
        assert turns.waiting == 0
        return order, most

    order, most = asyncio.run(main())
    assert order == ["next1", "report3", "next4", "detect0", "close2", "detect5"] and most == 1


def test_loop_turns_hand_on_a_cancelled_call() -> None:
    """A call cancelled while it waits for its turn, or after its turn came and before it ran, holds nobody up."""
    import asyncio

    from harvestplan.service.scheduling import LoopTurns

    async def main() -> list[str]:
        turns, order = LoopTurns(), []

        async def event(name: str) -> None:
            await turns.wait("next")
            order.append(name)
            turns.done()

        waiting = asyncio.ensure_future(event("a"))
        await asyncio.sleep(0)  # "a" is queued; its turn comes on the loop's next pass
        waiting.cancel()
        given = asyncio.ensure_future(event("b"))
        while turns.waiting:  # until the turn is handed to "b" (it has not run yet)
            await asyncio.sleep(0)
        given.cancel()
        await asyncio.gather(waiting, given, return_exceptions=True)
        await asyncio.wait_for(event("c"), 5)
        return order

    assert asyncio.run(main()) == ["c"]
