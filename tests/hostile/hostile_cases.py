"""The hostile corpus: generated bad inputs for the CLI (scenes, robots, plans, options) and the API.

Each CLI case is ``(name, argv, files)``: ``files`` maps a file name to its content (``str``,
``bytes``, or a callable of the base folder returning either), written into a fresh folder
``{d}`` together with the valid base files ``scene.csv``, ``robot.toml`` and ``plan.json``;
``argv`` may use ``{d}``. Every case is bad input: the CLI must exit 2 with one ``error:``
line, no traceback, within the hang limit, and leave the folder exactly as it was.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

Files = dict[str, Any]
Case = tuple[str, list[str], Files]

PLAN = ["plan", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml", "--planner", "nearest", "--out", "{d}/out.json"]


def _plan_with(scene: str | None = None, robot: str | None = None) -> list[str]:
    argv = list(PLAN)
    if scene is not None:
        argv[2] = scene
    if robot is not None:
        argv[4] = robot
    return argv


def scene_cases() -> list[Case]:
    """Bad scene files (CSV and JSON), each planned with ``plan --scene``."""
    csv = {
        "empty": "", "header_only": "x_m,y_m,z_m\n", "comments_only": "# nothing\n\n",
        "comma_decimal_4col": "x_m,y_m,z_m\n0.5,0.1,1,2\n", "comma_decimal_quoted": '"0,5","0,1","1,2"\n',
        "comma_decimal_6col": "0,5,0,1,1,2\n", "semicolons": "x;y;z\n0,5;0,1;1,2\n", "semicolon_dot": "0.5;0.1;1.2\n",
        "nan": "0.5,nan,1.0\n", "inf": "0.5,0.1,inf\n", "neg_inf": "-inf,0.1,1.0\n", "text": "0.5,apple,1.0\n",
        "two_columns": "0.5,0.1\n", "five_columns": "0.5,0.1,1.0,1,3\n", "ragged": "0.5,0.1,1.0\n0.6,0.1,1.0,2\n",
        "unknown_header": "x_m,y_m,height\n0.5,0.1,1.0\n", "duplicate_header": "x_m,x_mm,z_m\n0.5,500,1.0\n",
        "missing_z": "x_m,y_m,attempts\n0.5,0.1,1\n", "attempts_zero": "x_m,y_m,z_m,attempts\n0.5,0.1,1.0,0\n",
        "attempts_fraction": "0.5,0.1,1.0,1.5\n", "attempts_huge": "0.5,0.1,1.0,1e9\n",
        "millimetres": "x_m,y_m,z_m\n500,100,1000\n600,150,1100\n", "all_behind": "-5,0.1,1.0\n-6,0.1,1.0\n",
        "utf16": "x_m,y_m,z_m\n0.5,0.1,1.0\n".encode("utf-16"), "binary": b"\x00\xff\xfe\x00garbage\x89PNG",
        "latin1": "x_m,y_m,z_m # caf\xe9\n0.5,0.1,1.0\n".encode("latin-1"), "bom_then_semicolon": "\ufeffx;y;z\n1;2;3\n",
        "too_many": "x_m,y_m,z_m\n" + "0.5,0.1,1.0\n" * 20_001, "header_twice": "x,y,z\nx,y,z\n0.5,0.1,1.0\n",
    }
    cases = [(f"scene_csv_{k}", _plan_with(scene="{d}/bad.csv"), {"bad.csv": v}) for k, v in csv.items()]
    js = {
        "not_json": "{positions", "list_top": "[[0.5, 0.1, 1.0]]", "no_positions": '{"points": []}',
        "positions_string": '{"positions_m": "0.5,0.1,1.0"}', "string_number": '{"positions_m": [[0.5, "0.1", 1.0]]}',
        "bool_number": '{"positions_m": [[0.5, true, 1.0]]}', "null_number": '{"positions_m": [[0.5, null, 1.0]]}',
        "nan": '{"positions_m": [[0.5, NaN, 1.0]]}', "infinity": '{"positions_m": [[0.5, 0.1, Infinity]]}',
        "width2": '{"positions_m": [[0.5, 0.1]]}', "width4": '{"positions_m": [[0.5, 0.1, 1.0, 2]]}',
        "attempts_len": '{"positions_m": [[0.5, 0.1, 1.0]], "attempts_needed": [1, 2]}',
        "attempts_float": '{"positions_m": [[0.5, 0.1, 1.0]], "attempts_needed": [1.7]}',
        "attempts_zero": '{"positions_m": [[0.5, 0.1, 1.0]], "attempts_needed": [0]}',
        "drop_negative": '{"positions_m": [[0.5, 0.1, 1.0]], "drop_attempt": [-1]}',
        "appear_negative": '{"positions_m": [[0.5, 0.1, 1.0]], "appear_time_s": [-1]}',
        "observed_shape": '{"positions_m": [[0.5, 0.1, 1.0]], "observed_m": [[0.5, 0.1]]}',
        "unknown_key": '{"positions_m": [[0.5, 0.1, 1.0]], "colour": "red"}',
        "other_format": '{"format": "other/1", "positions_m": [[0.5, 0.1, 1.0]]}',
        "name_number": '{"positions_m": [[0.5, 0.1, 1.0]], "name": 5}', "empty": '{"positions_m": []}',
        "deep": "[" * 100_000 + "]" * 100_000, "deep_in_field": '{"positions_m": ' + "[" * 5000 + "]" * 5000 + "}",
        "too_many": json.dumps({"positions_m": [[0.5, 0.1, 1.0]] * 20_001}), "truncated": '{"positions_m": [[0.5, 0.1',
    }
    cases += [(f"scene_json_{k}", _plan_with(scene="{d}/bad.json"), {"bad.json": v}) for k, v in js.items()]
    cases += [
        ("scene_missing", _plan_with(scene="{d}/none.csv"), {}),
        ("scene_is_folder", _plan_with(scene="{d}/folder.csv"), {"folder.csv/keep.txt": "x"}),
        ("scene_wrong_extension", _plan_with(scene="{d}/scene.txt"), {"scene.txt": "0.5,0.1,1.0\n"}),
        ("scene_huge_file", _plan_with(scene="{d}/huge.csv"), {"huge.csv": _sparse(40 * 1024 * 1024)}),
    ]
    return cases


class _Sparse:
    """A file of ``size`` bytes written as a sparse file (instant, no disk used)."""

    def __init__(self, size: int) -> None:
        self.size = size


def _sparse(size: int) -> _Sparse:
    return _Sparse(size)


def robot_cases(paper_toml: str) -> list[Case]:
    """Bad robot descriptions, each used by ``plan --robot``."""
    import tomllib

    import tomli_w

    base = tomllib.loads(paper_toml)

    def edit(path: str, value: Any = None, *, delete: bool = False) -> str:
        d = copy.deepcopy(base)
        node = d
        *head, last = _parts(path)
        for k in head:
            node = node[k]
        if delete:
            del node[last]
        else:
            node[last] = value
        return tomli_w.dumps(d)

    many = 'name = "many"\n[[groups]]\nname = "U"\nz_min_m = 0.0\nz_max_m = 2.0\n' + "".join(
        f'[[groups.arms]]\nname = "A{i}"\nx_min_m = {0.2 * i:.1f}\nx_max_m = {0.2 * i + 1:.1f}\n' for i in range(300))
    bad = {
        "not_toml": "name = \n[[", "empty": "", "binary": b"\xff\xfe\x00\x01", "long_dotted_key": "a" + ".a" * 100_000 + " = 1\n",
        "dotted_table": "[" + ".".join(["x"] * 50_000) + "]\n", "deep_array": "a = " + "[" * 50_000 + "]" * 50_000 + "\n",
        "deep_inline": "a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n",
        "axes_x_string": edit("axes.x", "fast"), "axes_number": edit("axes", 3), "v_max_zero": edit("axes.x.v_max_mps", 0.0),
        "v_max_negative": edit("axes.x.v_max_mps", -1.0), "v_max_string": edit("axes.x.v_max_mps", "0.25"),
        "v_max_bool": edit("axes.x.v_max_mps", True), "v_max_nan": edit("axes.z.v_max_mps", float("nan")),
        "a_max_inf": edit("axes.y.a_max_mps2", float("inf")), "unknown_top": edit("colour", 1),
        "unknown_axis_key": edit("axes.x.jerk", 3.0), "no_groups": edit("groups", delete=True), "groups_number": edit("groups", 3),
        "groups_empty": edit("groups", []), "group_no_arms": edit("groups.0.arms", []), "group_string": edit("groups.0", "U"),
        "arms_string": edit("groups.0.arms", "x"), "arm_string": edit("groups.0.arms.0", "Arm-1"),
        "t_grasp_negative": edit("times.t_grasp_s", -3.0), "t_place_string": edit("times.t_place_s", "2"),
        "d_x_huge": edit("safety.d_x_m", 5.0), "d_z_negative": edit("safety.d_z_m", -0.3), "name_number": edit("name", 5),
        "name_empty": edit("name", ""), "duplicate_arm_names": edit("groups.0.arms.1.name", "Arm-1"),
        "y_reach_empty": edit("reach.y_max_m", 0.01), "energy_string": edit("energy", "lots"),
        "energy_negative": edit("energy.base_power_w", -1.0), "x_reach_reversed": edit("groups.0.arms.0.x_max_m", -1.0),
        "safety_number": edit("safety", 1), "home_outside": edit("groups.0.home_z_m", 5.0),
        "groups_upside_down": tomli_w.dumps({**base, "groups": list(reversed(base["groups"]))}), "many_arms": many,
        "huge_file": _sparse(2 * 1024 * 1024),
    }
    cases = [(f"robot_{k}", _plan_with(robot="{d}/bad.toml"), {"bad.toml": v}) for k, v in bad.items()]
    cases += [
        ("robot_missing", _plan_with(robot="{d}/none.toml"), {}),
        ("robot_folder", _plan_with(robot="{d}/rdir"), {"rdir/x.toml": "x"}),
        ("robot_unknown_builtin", _plan_with(robot="paper2"), {}),
        ("robot_cmd_bad_file", ["robot", "{d}/bad.toml"], {"bad.toml": "v = [1,"}),
    ]
    return cases


def _mutate(fn: Callable[[dict], None]) -> Callable[[Path], str]:
    def make(base: Path) -> str:
        d = json.loads((base / "plan.json").read_text())
        fn(d)
        return json.dumps(d)
    return make


def _set(path: str, value: Any) -> Callable[[dict], None]:
    def fn(d: dict) -> None:
        *head, last = _parts(path)
        for k in head:
            d = d[k]
        d[last] = copy.deepcopy(value)
    return fn


def _parts(path: str) -> list[Any]:
    return [int(p) if p.lstrip("-").isdigit() else p for p in path.split(".")]


def _add(path: str, delta: float) -> Callable[[dict], None]:
    def fn(d: dict) -> None:
        *head, last = _parts(path)
        for k in head:
            d = d[k]
        d[last] = d[last] + delta
    return fn


def _dup_first(d: dict) -> None:
    d["queues"][1].append(dict(d["queues"][1][0]))


def _swap_arm(d: dict) -> None:
    e = d["queues"][0][0]
    e["arm_id"] = 1 - e["arm_id"]


def _drop_waypoint(d: dict) -> None:
    for k in ("t_s", "x_m", "y_m", "z_m"):
        del d["arms"][0]["waypoints"][k][3]


def _reverse_times(d: dict) -> None:
    d["arms"][0]["waypoints"]["t_s"].reverse()


def _collide(d: dict) -> None:
    """Move arm 1's waypoints onto arm 0's (a collision written into the file)."""
    d["arms"][1]["waypoints"]["x_m"] = list(d["arms"][0]["waypoints"]["x_m"][: len(d["arms"][1]["waypoints"]["x_m"])])


def plan_cases() -> list[Case]:
    """Bad or inconsistent plan files, each run with ``simulate`` on its own scene and robot."""
    sim = ["simulate", "--plan", "{d}/bad.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml"]
    raw = {"not_json": "{", "deep": "[" * 100_000, "list_top": "[]", "nan": '{"format": "harvestplan-plan/2", "queues": [], "x": NaN}',
           "empty": "", "binary": b"\x00\x01\x02"}
    cases = [(f"plan_raw_{k}", sim, {"bad.json": v}) for k, v in raw.items()]
    muts: dict[str, Callable[[dict], None]] = {
        "format_other": _set("format", "harvestplan-plan/9"), "format_missing": lambda d: d.pop("format"),
        "queues_missing": lambda d: d.pop("queues"), "queues_dict": _set("queues", {"a": 1}),
        "queue_not_list": _set("queues.0", 5), "id_float": _set("queues.0.0.fruit_id", 1.7),
        "id_float_whole": _set("queues.0.0.fruit_id", 1.0), "id_string": _set("queues.0.0.fruit_id", "1"),
        "id_bool": _set("queues.0.0.arm_id", True), "id_null": _set("queues.0.0.fruit_id", None),
        "entry_extra_key": _set("queues.0.0.speed", 2), "entry_list": _set("queues.0.0", [1, 0]),
        "fruit_negative": _set("queues.0.0.fruit_id", -1), "fruit_out_of_range": _set("queues.0.0.fruit_id", 999),
        "arm_other_group": _set("queues.0.0.arm_id", 3), "arm_out_of_range": _set("queues.0.0.arm_id", 40),
        "arm_swapped": _swap_arm, "fruit_twice": _dup_first, "queues_one_group": lambda d: d["queues"].pop(),
        "queues_extra_group": lambda d: d["queues"].append([]), "makespan_changed": _add("metrics.makespan_s", 1.0),
        "picked_changed": _add("metrics.picked", -1), "metrics_missing": lambda d: d.pop("metrics"),
        "metrics_string": _set("metrics", "fast"), "energy_changed": _add("metrics.energy_wh", 0.5),
        "robot_sha": _set("robot.sha256", "0" * 64), "robot_string": _set("robot", "x"), "scene_sha": _set("scene.sha256", "f" * 64),
        "scene_missing": lambda d: d.pop("scene"), "num_fruits": _add("scene.num_fruits", 1),
        "waypoint_x": _add("arms.0.waypoints.x_m.5", 0.05), "waypoint_z_one_arm": _add("arms.1.waypoints.z_m.7", 0.01),
        "waypoint_time": _add("arms.2.waypoints.t_s.4", 0.01), "waypoint_dropped": _drop_waypoint,
        "waypoints_reversed": _reverse_times, "collision": _collide, "waypoints_string": _set("arms.0.waypoints.x_m.2", "0.5"),
        "move_duration": _add("arms.0.moves.0.duration_s", 0.2), "move_to": _add("arms.3.moves.1.to_m", 0.1),
        "move_axis": _set("arms.0.moves.0.axis", "q"), "motion_vmax": _add("motion.axes.x.v_max_mps", 0.1),
        "motion_dx": _set("motion.safety.d_x_m", 0.01), "motion_profile": _set("motion.profile", "s-curve"),
        "motion_missing": lambda d: d.pop("motion"), "arms_missing": lambda d: d.pop("arms"), "arms_short": lambda d: d["arms"].pop(),
        "stage_time": _add("arms.0.picks.0.stages.1.end_s", 0.3), "pick_success": _set("arms.0.picks.0.success", False),
        "pick_fruit_m": _add("arms.1.picks.0.fruit_m.0", 0.02), "home_changed": _add("arms.0.home_m.0", 0.1),
        "unknown_top": _set("controller", "mine"), "seed_negative": _set("seed", -1), "seed_string": _set("seed", "x"),
        "planner_number": _set("planner", 5),
    }
    cases += [(f"plan_{k}", sim, {"bad.json": _mutate(fn)}) for k, fn in muts.items()]
    cases += [
        ("plan_render_bad", ["render", "--plan", "{d}/bad.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml",
                             "--out", "{d}/a.gif"], {"bad.json": _mutate(_set("queues.0.0.fruit_id", 1.7))}),
        ("plan_missing", ["simulate", "--plan", "{d}/none.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml"], {}),
        ("plan_foreign_scene_default", ["simulate", "--plan", "{d}/plan.json", "--robot", "{d}/robot.toml"], {}),
    ]
    return cases


def option_cases() -> list[Case]:
    """Bad options and output paths (data-loss guards)."""
    plan_b = ["plan", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml", "--planner", "lns", "--out", "{d}/o.json"]
    cases: list[Case] = [(f"opt_time_budget_{v}", plan_b + ["--time-budget", v], {}) for v in ("inf", "1e9", "nan", "-5", "0", "-inf")]
    cases += [(f"opt_seed_{v}", PLAN + ["--seed", v], {}) for v in ("-1", "abc", "1.5", "99999999999999999999999")]
    cases += [(f"opt_bench_seconds_{v}", ["bench", "--size", "5", "--seconds", v], {}) for v in ("0", "-1", "nan", "inf", "1e9")]
    cases += [(f"opt_bench_size_{v}", ["bench", "--size", v, "--seconds", "0.01"], {}) for v in ("0", "-5", "1000000000")]
    cases += [("opt_bench_unknown_planner", ["bench", "--size", "5", "--seconds", "0.01", "--planner", "nope"], {})]
    cases += [(f"opt_num_fruits_{v}", ["scene", "--out", "{d}/n.csv", "--num-fruits", v], {})
              for v in ("0", "-1", "1e11", "100000000000", "abc")]
    cases += [
        ("opt_scene_kind", ["scene", "--out", "{d}/n.csv", "--kind", "spiral"], {}),
        ("opt_scene_ext", ["scene", "--out", "{d}/n.txt"], {}),
        ("opt_scene_seed", ["scene", "--out", "{d}/n.csv", "--seed", "-3"], {}),
        ("opt_render_fps", ["render", "--plan", "{d}/plan.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml",
                            "--out", "{d}/a.gif", "--fps", "0"], {}),
        ("opt_render_speedup", ["render", "--plan", "{d}/plan.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml",
                                "--out", "{d}/a.gif", "--speedup", "nan"], {}),
        ("opt_demo_budget", ["demo", "--planner", "nearest", "--time-budget", "inf", "--out", "{d}/demo"], {}),
        ("opt_demo_num_fruits", ["demo", "--planner", "nearest", "--num-fruits", "0", "--out", "{d}/demo"], {}),
        ("opt_unknown_planner", PLAN[:5] + ["--planner", "nope"] + PLAN[7:], {}),
        ("out_is_folder", PLAN[:-1] + ["{d}/outdir"], {"outdir/keep.txt": "x"}),
        ("out_same_as_gantt", PLAN[:-1] + ["{d}/x.png", "--gantt", "{d}/x.png"], {}),
        ("out_is_scene", PLAN[:-1] + ["{d}/scene.csv", "--force"], {}),
        ("out_is_robot", PLAN[:-1] + ["{d}/robot.toml", "--force"], {}),
        ("out_exists", PLAN[:-1] + ["{d}/plan.json"], {}),
        ("out_under_a_file", PLAN[:-1] + ["{d}/scene.csv/p.json"], {}),
        ("out_unwritable_root", PLAN[:-1] + ["/proc/p.json"], {}),
        ("simulate_out_is_plan", ["simulate", "--plan", "{d}/plan.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml",
                                  "--out", "{d}/plan.json", "--force"], {}),
        ("simulate_gantt_is_scene", ["simulate", "--plan", "{d}/plan.json", "--scene", "{d}/scene.csv", "--robot",
                                     "{d}/robot.toml", "--gantt", "{d}/scene.csv", "--force"], {}),
        ("gantt_not_png", PLAN + ["--gantt", "{d}/g.txt"], {}),
        ("plan_out_csv", PLAN[:-1] + ["{d}/plan.csv"], {}),
        ("render_out_png", ["render", "--plan", "{d}/plan.json", "--scene", "{d}/scene.csv", "--robot", "{d}/robot.toml",
                            "--out", "{d}/a.png"], {}),
        ("robot_out_json", ["robot", "paper", "--out", "{d}/r.json"], {}),
        ("robot_out_exists", ["robot", "paper", "--out", "{d}/robot.toml"], {}),
        ("train_resume_missing", ["train", "--out", "{d}/run", "--resume"], {}),
        ("train_resume_typo", ["train", "--out", "{d}/rn", "--resume"], {"run/checkpoints/last.json": "{}"}),
        ("train_threads", ["train", "--out", "{d}/run", "--threads", "0"], {}),
        ("train_wall", ["train", "--out", "{d}/run", "--max-wall-s", "nan"], {}),
        ("train_config_bad", ["train", "--out", "{d}/run", "--config", "{d}/c.toml"], {"c.toml": "a" + ".a" * 9000 + " = 1"}),
        ("train_config_n_max", ["train", "--out", "{d}/run", "--config", "{d}/c.toml"], {"c.toml": "n_max = 1000000000\n"}),
        ("train_config_n_envs", ["train", "--out", "{d}/run", "--config", "{d}/c.toml"], {"c.toml": "[ppo]\nn_envs = 100000\n"}),
        ("train_config_d_model", ["train", "--out", "{d}/run", "--config", "{d}/c.toml"],
         {"c.toml": "[net]\nd_model = 2048\nnum_layers = 24\n"}),
        ("reproduce_workers", ["reproduce", "--out", "{d}/rep", "--workers", "0"], {}),
        ("reproduce_rerun_unknown", ["reproduce", "--out", "{d}/rep", "--rerun", "no-such-planner"], {}),
        ("unknown_command", ["harvest"], {}),
    ]
    return cases


def all_cli_cases(paper_toml: str) -> list[Case]:
    """Every CLI case of the corpus."""
    return scene_cases() + robot_cases(paper_toml) + plan_cases() + option_cases()
