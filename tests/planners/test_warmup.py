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
