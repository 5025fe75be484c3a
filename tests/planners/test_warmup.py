"""Kernel warm-ups: registered by the modules that own kernels, each run once before a planner's clock."""

from __future__ import annotations

import pytest

from harvestplan.planners import warmup
from harvestplan.util import jit


def test_each_registered_warm_up_runs_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """warm_up() runs what was registered since the last call, once; a warm-up calling warm_up() inside is not re-entered."""
    monkeypatch.setattr(warmup, "_PENDING", [])
    monkeypatch.setattr(jit, "compiled", lambda: True)
    calls: list[object] = []

    @warmup.register_warm_up
    def nested(robot, scene) -> None:
        calls.append("nested")
        warmup.warm_up()  # as a warm-up that runs a planner does

    warmup.register_warm_up(lambda robot, scene: calls.append(scene.num_fruits))
    warmup.warm_up()
    warmup.warm_up()
    assert calls == ["nested", 3] and warmup._PENDING == []
    warmup.register_warm_up(lambda robot, scene: calls.append(robot.num_arms))
    warmup.warm_up()
    assert calls == ["nested", 3, 4]


def test_warm_up_of_named_modules_leaves_the_others(monkeypatch: pytest.MonkeyPatch) -> None:
    """warm_up(module) runs that module's warm-ups and the simulator's (ALWAYS), and leaves the rest pending."""
    monkeypatch.setattr(warmup, "_PENDING", [])
    monkeypatch.setattr(jit, "compiled", lambda: True)
    calls: list[str] = []
    for module in (warmup.ALWAYS, "pkg.greedy", "pkg.lns"):
        fn = (lambda m: lambda robot, scene: calls.append(m))(module)
        fn.__module__ = module
        warmup.register_warm_up(fn)
    warmup.warm_up("pkg.greedy")
    assert calls == [warmup.ALWAYS, "pkg.greedy"] and [m for m, _ in warmup._PENDING] == ["pkg.lns"]
    warmup.warm_up()
    assert calls[-1] == "pkg.lns" and warmup._PENDING == []


def test_greedy_names_only_its_own_kernels() -> None:
    """The greedy planners warm greedy's kernels (and the simulator's), not the GA, LNS or exact ones."""
    from harvestplan.planners.registry import get_planner

    for name in ("greedy", "greedy-plan"):
        assert get_planner(name).warm_ups == ("harvestplan.planners.greedy",)
    assert get_planner("best").warm_ups is None  # runs every kind of kernel
