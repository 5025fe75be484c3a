"""Read and write robot descriptions as TOML (the file people edit).

Schema (all lengths in metres, times in seconds, powers in watts)::

    name = "xie2025-4arm"
    [axes.x]            # also [axes.y], [axes.z]
    v_max_mps = 0.25
    a_max_mps2 = 1.0
    [safety]
    d_x_m = 0.20
    d_z_m = 0.30
    [reach]
    y_min_m = 0.05
    y_max_m = 0.30
    [times]
    t_grasp_s = 3.0
    t_place_s = 2.0
    [energy]
    base_power_w = 1600.0   # and axis_x_power_w, axis_y_power_w, axis_z_power_w, gripper_power_w
    [platform]          # optional: the vehicle along the row (row runs; defaults if absent)
    axis = "x"
    v_max_mps = 0.5
    a_max_mps2 = 0.5
    [[groups]]          # top beam first
    name = "U"
    z_min_m = 0.8
    z_max_m = 2.0
    [[groups.arms]]     # left arm first
    name = "Arm-1"
    x_min_m = 0.0
    x_max_m = 1.0
"""

from __future__ import annotations

import tomllib
from dataclasses import asdict, fields
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.description import ArmSpec, Axis, EnergyModel, GroupSpec, Robot
from harvestplan.robot.platform import Platform

BUILTIN_ROBOTS = ("paper", "apple12")


def _table(value: object, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise RobotDescriptionError(f"{where} must be a TOML table, got {value!r}; see `harvestplan robot paper --out robot.toml`")
    return value


def _take(table: dict[str, Any], cls: type, where: str) -> Any:
    table = _table(table, where)
    allowed = {f.name for f in fields(cls)}
    unknown = set(table) - allowed
    if unknown:
        raise RobotDescriptionError(f"unknown key(s) {sorted(unknown)} in {where}; allowed: {sorted(allowed)}")
    try:
        return cls(**table)
    except TypeError as exc:
        raise RobotDescriptionError(f"{where}: {exc}") from None


def robot_from_dict(data: dict[str, Any]) -> Robot:
    """Build a validated :class:`Robot` from the TOML schema above (already parsed)."""
    if not isinstance(data, dict):
        raise RobotDescriptionError("a robot description must be a TOML table")
    known = {"name", "axes", "safety", "reach", "times", "energy", "platform", "groups"}
    unknown = set(data) - known
    if unknown:
        raise RobotDescriptionError(f"unknown top-level key(s) {sorted(unknown)}; allowed: {sorted(known)}")
    if "groups" not in data or not isinstance(data["groups"], list):
        raise RobotDescriptionError("robot description needs a [[groups]] array (top beam first)")
    kwargs: dict[str, Any] = {"name": data.get("name", "robot")}
    axes = _table(data.get("axes", {}), "[axes]")
    for ax in ("x", "y", "z"):
        if ax in axes:
            kwargs[f"axis_{ax}"] = _take(axes[ax], Axis, f"[axes.{ax}]")
    for section, keys in (("safety", ("d_x_m", "d_z_m")), ("reach", ("y_min_m", "y_max_m")), ("times", ("t_grasp_s", "t_place_s"))):
        table = dict(_table(data.get(section, {}), f"[{section}]"))
        unknown = set(table) - set(keys)
        if unknown:
            raise RobotDescriptionError(f"unknown key(s) {sorted(unknown)} in [{section}]; allowed: {list(keys)}")
        kwargs.update(table)
    if "energy" in data:
        kwargs["energy"] = _take(data["energy"], EnergyModel, "[energy]")
    if "platform" in data:
        if not isinstance(data["platform"], dict):
            raise RobotDescriptionError("[platform] must be a table (axis, v_max_mps, a_max_mps2)")
        kwargs["platform"] = _take(dict(data["platform"]), Platform, "[platform]")
    groups = []
    for i, g in enumerate(data["groups"]):
        g = dict(_table(g, f"groups[{i}]"))
        arms_raw = g.pop("arms", None)
        if not isinstance(arms_raw, list):
            raise RobotDescriptionError(f"groups[{i}] needs a [[groups.arms]] array (left arm first)")
        arms = tuple(_take(a, ArmSpec, f"groups[{i}].arms[{j}]") for j, a in enumerate(arms_raw))
        groups.append(_take({**g, "arms": arms}, GroupSpec, f"groups[{i}]"))
    kwargs["groups"] = tuple(groups)
    try:
        return Robot(**kwargs)
    except TypeError as exc:
        raise RobotDescriptionError(f"robot description: {exc}") from None


def robot_to_dict(robot: Robot) -> dict[str, Any]:
    """The TOML schema of ``robot`` (inverse of :func:`robot_from_dict`)."""

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in d.items() if v is not None}

    d: dict[str, Any] = {
        "name": robot.name,
        "axes": {ax: asdict(getattr(robot, f"axis_{ax}")) for ax in ("x", "y", "z")},
        "safety": {"d_x_m": robot.d_x_m, "d_z_m": robot.d_z_m},
        "reach": {"y_min_m": robot.y_min_m, "y_max_m": robot.y_max_m},
        "times": {"t_grasp_s": robot.t_grasp_s, "t_place_s": robot.t_place_s},
        "energy": asdict(robot.energy),
        "groups": [
            {
                **clean({"name": g.name, "z_min_m": g.z_min_m, "z_max_m": g.z_max_m, "home_z_m": g.home_z_m}),
                "arms": [clean(asdict(a)) for a in g.arms],
            }
            for g in robot.groups
        ],
    }
    if robot.platform is not None:
        d["platform"] = asdict(robot.platform)
    return d


def load_robot(path: str | Path) -> Robot:
    """Load a robot description from a TOML file, or a built-in one by name (``paper``, ``apple12``)."""
    if str(path) in BUILTIN_ROBOTS:
        return load_builtin_robot(str(path))
    from harvestplan.util.validate import MAX_CONFIG_BYTES, loads_toml_bounded, read_text_bounded

    p = Path(path)
    if not p.is_file():
        raise RobotDescriptionError(f"robot file {p} not found; give a TOML path or one of {list(BUILTIN_ROBOTS)}")
    text = read_text_bounded(p, "robot file", RobotDescriptionError, MAX_CONFIG_BYTES)
    return robot_from_dict(loads_toml_bounded(text, f"robot file {p}", RobotDescriptionError))


def load_builtin_robot(name: str) -> Robot:
    """One of the robot descriptions shipped with the package."""
    if name not in BUILTIN_ROBOTS:
        raise RobotDescriptionError(f"no built-in robot {name!r}; choose one of {list(BUILTIN_ROBOTS)}")
    text = resources.files("harvestplan.robot").joinpath("data", f"{name}.toml").read_text(encoding="utf-8")
    return robot_from_dict(tomllib.loads(text))


def paper_robot() -> Robot:
    """The paper's 4-arm robot (Sec. 2.1, Table 1; reach and safety distances from MODEL.md sec. 3)."""
    return load_builtin_robot("paper")


def save_robot(robot: Robot, path: str | Path) -> None:
    """Write ``robot`` as TOML (atomically)."""
    from harvestplan.util.files import atomic_write_text

    atomic_write_text(Path(path), tomli_w.dumps(robot_to_dict(robot)))
