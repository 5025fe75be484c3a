"""The platform in the robot description, and generated GxK layouts."""

from __future__ import annotations

import tomllib

import pytest

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.io import load_robot, robot_from_dict, robot_to_dict, save_robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.robot.layouts import cartesian_layout
from harvestplan.robot.platform import DEFAULT_PLATFORM, Platform


def test_platform_absent_leaves_the_description_unchanged(paper):
    """The paper robot has no [platform]; its dictionary has none; rows use the default."""
    assert paper.platform is None and "platform" not in robot_to_dict(paper)
    assert paper.platform_or_default == DEFAULT_PLATFORM


def test_platform_round_trips_through_toml(tmp_path, paper):
    """A [platform] table is read, validated and written back."""
    d = robot_to_dict(paper)
    d["platform"] = {"axis": "x", "v_max_mps": 0.8, "a_max_mps2": 0.4}
    robot = robot_from_dict(d)
    assert robot.platform == Platform("x", 0.8, 0.4)
    save_robot(robot, tmp_path / "r.toml")
    assert load_robot(tmp_path / "r.toml").platform == robot.platform
    assert tomllib.loads((tmp_path / "r.toml").read_text())["platform"]["v_max_mps"] == 0.8


def test_bad_platform_is_refused(paper):
    """Unknown keys, another axis or a zero speed: one clear error."""
    d = robot_to_dict(paper)
    for bad, msg in (({"speed": 1.0}, "unknown key"), ({"axis": "y"}, "axis"), ({"v_max_mps": 0.0}, "v_max_mps")):
        d["platform"] = bad
        with pytest.raises(RobotDescriptionError, match=msg):
            robot_from_dict(d)


def test_platform_moves_on_the_axis_time_model():
    """An advance takes the corrected eq. 3 time of the platform's own limits."""
    p = Platform(v_max_mps=0.5, a_max_mps2=0.5)
    assert p.move_time_s(1.2) == axis_time(1.2, 0.5, 0.5) == pytest.approx(0.5 / 0.5 + 1.2 / 0.5)


@pytest.mark.parametrize("groups,arms", [(2, 2), (4, 2), (2, 4), (6, 2), (3, 4), (4, 3), (1, 1)])
def test_layouts_are_valid_robots(groups, arms):
    """GxK layouts validate, have G*K arms, and cover the canopy band along one shared window."""
    r = cartesian_layout(groups, arms)
    assert r.num_groups == groups and r.num_arms == groups * arms
    assert min(g.z_min_m for g in r.groups) == 0.0 and max(g.z_max_m for g in r.groups) == 2.6
    assert max(a.x_max_m for a in r.arms) == pytest.approx(max(1.0, 0.6 * arms))


def test_two_by_two_has_the_paper_arms(paper):
    """The 2x2 layout's arms reach along x exactly as the paper robot's."""
    r = cartesian_layout(2, 2)
    assert [(a.x_min_m, a.x_max_m) for a in r.arms] == [(a.x_min_m, a.x_max_m) for a in paper.arms]


def test_impossible_layouts_are_refused():
    """Too many beams or arms for the safety distances: a clear error."""
    with pytest.raises(RobotDescriptionError, match="beams"):
        cartesian_layout(9, 2)
    with pytest.raises(RobotDescriptionError, match="arms"):
        cartesian_layout(2, 2, d_x_m=0.3)
