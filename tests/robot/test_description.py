"""Robot descriptions: the paper's robot, the 12-arm robot, TOML round trips, and bad input."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.errors import HarvestPlanError, RobotDescriptionError
from harvestplan.robot.description import ArmSpec, Axis, GroupSpec, Robot
from harvestplan.robot.io import load_robot, paper_robot, robot_from_dict, robot_to_dict, save_robot

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
from sim_invariants import random_robot  # noqa: E402


def _two_arm_group(d_x: float = 0.2, **robot_kw: object) -> Robot:
    arms = (ArmSpec("L", 0.0, 1.0), ArmSpec("R", 0.2, 1.2))
    return Robot("t", (GroupSpec("U", 0.8, 2.0, arms),), d_x_m=d_x, **robot_kw)


def test_paper_robot_matches_table1_and_model() -> None:
    """The built-in robot has Table 1's speeds and times and MODEL.md's reach and safety figures."""
    r = paper_robot()
    assert (r.axis_x.v_max_mps, r.axis_y.v_max_mps, r.axis_z.v_max_mps) == (0.25, 0.10, 0.30)
    assert (r.axis_x.a_max_mps2, r.axis_y.a_max_mps2, r.axis_z.a_max_mps2) == (1.0, 1.0, 1.0)
    assert (r.t_grasp_s, r.t_place_s, r.d_x_m, r.d_z_m) == (3.0, 2.0, 0.20, 0.30)
    assert (r.num_groups, r.num_arms) == (2, 4)
    assert [a.name for a in r.arms] == ["Arm-1", "Arm-2", "Arm-3", "Arm-4"]
    assert r.arm_group.tolist() == [0, 0, 1, 1]
    assert r.group_arm_offsets.tolist() == [0, 2, 4]
    assert [(g.z_min_m, g.z_max_m) for g in r.groups] == [(0.8, 2.0), (0.0, 1.2)]
    assert [(a.x_min_m, a.x_max_m) for a in r.arms] == [(0.0, 1.0), (0.2, 1.2)] * 2
    assert np.allclose(r.workspace_bounds(), [[0.0, 1.2], [0.05, 0.30], [0.0, 2.0]])


def test_middle_band_reachable_by_both_groups() -> None:
    """A fruit at z = 1.0 m (the overlapping zone) is reachable by all four arms; z = 1.5 only by U."""
    r = paper_robot()
    m = r.reach_matrix(np.array([[0.6, 0.1, 1.0], [0.6, 0.1, 1.5], [0.1, 0.1, 0.3], [0.6, 0.4, 1.0]]))
    assert m.tolist() == [[True] * 4, [True, True, False, False], [False, False, True, False], [False] * 4]


def test_apple12_has_twelve_arms() -> None:
    """The shipped 12-arm description loads: 6 beams of 2 arms, invalid status 25."""
    r = load_robot("apple12")
    assert (r.num_groups, r.num_arms, r.max_arms_per_group) == (6, 12, 2)
    assert r.arm_group.tolist() == [g for g in range(6) for _ in range(2)]


def test_descriptions_are_frozen() -> None:
    """A robot description cannot be changed after construction."""
    r = paper_robot()
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.d_x_m = 0.1  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.axis_x.v_max_mps = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("name", ["paper", "apple12"])
def test_builtin_toml_round_trip(name: str, tmp_path: Path) -> None:
    """Saving a built-in robot to TOML and loading it back gives an equal description."""
    r = load_robot(name)
    save_robot(r, tmp_path / "r.toml")
    assert load_robot(tmp_path / "r.toml") == r


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_robot_round_trip(seed: int) -> None:
    """Random valid descriptions (1-4 groups, 1-3 arms each) survive the TOML schema unchanged."""
    r = random_robot(np.random.default_rng(seed))
    assert robot_from_dict(robot_to_dict(r)) == r
    assert 1 <= r.num_groups <= 4 and all(1 <= len(g.arms) <= 3 for g in r.groups)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Axis(-0.25), "v_max_mps must be a finite number > 0"),
        (lambda: Axis(0.25, 0.0), "a_max_mps2 must be a finite number > 0"),
        (lambda: Axis(float("nan")), "v_max_mps must be a finite number > 0"),
        (lambda: Axis(float("inf")), "v_max_mps must be a finite number > 0"),
        (lambda: ArmSpec("A", 0.5, 0.5), "empty horizontal reach"),
        (lambda: ArmSpec("A", 1.0, 0.0), "empty horizontal reach"),
        (lambda: ArmSpec("A", 0.0, float("nan")), "must be a finite number"),
        (lambda: ArmSpec("A", 0.0, 1.0, 1.5), "home_x_m 1.5 is outside its reach"),
        (lambda: GroupSpec("U", 2.0, 0.8, (ArmSpec("A", 0, 1),)), "empty vertical reach"),
        (lambda: GroupSpec("U", 0.8, 2.0, ()), "has no arms"),
        (lambda: GroupSpec("U", 0.8, 2.0, (ArmSpec("A", 0, 1),), 3.0), "outside its reach"),
        (lambda: Robot("t", ()), "robot has no groups"),
        (lambda: _two_arm_group(y_min_m=0.3, y_max_m=0.1), "empty depth reach"),
        (lambda: _two_arm_group(d_x=-0.1), "d_x_m must be a finite number >= 0"),
        (lambda: _two_arm_group(t_grasp_s=-1.0), "t_grasp_s must be a finite number >= 0"),
        # the same reach for both arms: they cannot keep d_x apart over the whole range
        (lambda: Robot("t", (GroupSpec("U", 0.8, 2.0, (ArmSpec("L", 0, 1), ArmSpec("R", 0, 1))),)),
         "cannot keep the safety distance"),
        # a safety distance wider than the workspace
        (lambda: _two_arm_group(d_x=5.0), "cannot keep the safety distance d_x_m=5.0"),
        (lambda: Robot("t", (GroupSpec("U", 0.8, 2.0, (ArmSpec("A", 0, 1),)),
                             GroupSpec("D", 0.0, 1.2, (ArmSpec("B", 0, 1),))), d_z_m=3.0),
         "cannot keep the vertical safety distance d_z_m=3.0"),
        # beams listed bottom first overlap the wrong way
        (lambda: Robot("t", (GroupSpec("D", 0.0, 1.2, (ArmSpec("B", 0, 1),)),
                             GroupSpec("U", 0.8, 2.0, (ArmSpec("A", 0, 1),)))),
         "list groups top to bottom"),
        (lambda: Robot("t", (GroupSpec("U", 0.8, 2.0, (ArmSpec("A", 0, 1), ArmSpec("A", 0.2, 1.2))),)),
         "names must be unique"),
    ],
)
def test_bad_descriptions_raise(build, match: str) -> None:  # noqa: ANN001
    """Each physically impossible or malformed description raises RobotDescriptionError saying why."""
    with pytest.raises(RobotDescriptionError, match=match) as info:
        build()
    assert isinstance(info.value, HarvestPlanError) and isinstance(info.value, ValueError)


def _paper_toml_text() -> str:
    from importlib import resources

    return resources.files("harvestplan.robot").joinpath("data", "paper.toml").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("name = \"x\"\n[[groups]\nname=", "is not valid TOML"),
        ("name = \"x\"\n", "needs a \\[\\[groups\\]\\] array"),
        ("colour = 1\n[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n", "unknown top-level key"),
        ("[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n", "needs a \\[\\[groups.arms\\]\\] array"),
        ("[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n[[groups.arms]]\nname='A'\nx_min_m=0\n",
         "groups\\[0\\].arms\\[0\\]"),
        ("[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\nwidth=2\n[[groups.arms]]\nname='A'\nx_min_m=0\nx_max_m=1\n",
         "unknown key"),
        ("[safety]\nd_y_m=1\n[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n[[groups.arms]]\nname='A'\nx_min_m=0\nx_max_m=1\n",
         "unknown key\\(s\\) \\['d_y_m'\\] in \\[safety\\]"),
        ("[axes.x]\nv_max_mps=-1\n[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n[[groups.arms]]\nname='A'\nx_min_m=0\nx_max_m=1\n",
         "v_max_mps must be a finite number > 0"),
        ("[[groups]]\nname='U'\nz_min_m=0\nz_max_m=1\n[[groups.arms]]\nname='A'\nx_min_m='zero'\nx_max_m=1\n",
         "must be a finite number"),
    ],
)
def test_malformed_toml_raises(text: str, match: str, tmp_path: Path) -> None:
    """Malformed or incomplete TOML files raise RobotDescriptionError naming the problem."""
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(RobotDescriptionError, match=match):
        load_robot(p)


def test_missing_file_and_unknown_builtin() -> None:
    """A missing robot file and an unknown built-in name raise RobotDescriptionError."""
    with pytest.raises(RobotDescriptionError, match="not found"):
        load_robot("/nonexistent/robot.toml")
    from harvestplan.robot.io import load_builtin_robot

    with pytest.raises(RobotDescriptionError, match="no built-in robot"):
        load_builtin_robot("robot24")


def test_edited_toml_changes_the_robot(tmp_path: Path) -> None:
    """A robot is data: editing the shipped TOML's speed changes the loaded description."""
    p = tmp_path / "fast.toml"
    p.write_text(_paper_toml_text().replace("v_max_mps = 0.25", "v_max_mps = 0.5"), encoding="utf-8")
    assert load_robot(p).axis_x.v_max_mps == 0.5
