"""`harvestplan row` and `harvestplan sweep` through the entry function."""

from __future__ import annotations

import csv
import json

from harvestplan.cli.main import main


def test_row_writes_result_stops_and_plot(tmp_path, capsys):
    """`row` runs a generated row and writes its result, per-stop table, plot and the row."""
    out = tmp_path / "r"
    code = main(["row", "--length-m", "3", "--density", "15", "--planner", "nearest", "--out", str(out),
                 "--save-row", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["mode"] == "stop-and-go" and 0 < data["share_picked"] <= 1 and data["fruit_per_s"] > 0
    for name in ("row_result.json", "stops.csv", "row.png", "row.json"):
        assert (out / name).stat().st_size > 0
    assert main(["row", "--row", str(out / "row.json"), "--planner", "nearest", "--out", str(tmp_path / "again"),
                 "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["picked"] == data["picked"]


def test_row_continuous(tmp_path, capsys):
    """`row --mode continuous` drives the row at the given speed and reports it."""
    out = tmp_path / "c"
    assert main(["row", "--length-m", "2", "--density", "10", "--mode", "continuous", "--speed", "0.01",
                 "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["mode"] == "continuous" and data["rule"]["speed_mps"] == 0.01 and data["picked"] > 0
    assert (out / "row.png").stat().st_size > 0


def test_row_refuses_overwrite_and_bad_input(tmp_path, capsys):
    """Existing outputs need --force; a bad step is one error line; both exit 2."""
    out = tmp_path / "r"
    out.mkdir()
    (out / "row.png").write_text("keep")
    assert main(["row", "--length-m", "2", "--density", "5", "--out", str(out)]) == 2
    assert (out / "row.png").read_text() == "keep"
    assert main(["row", "--length-m", "2", "--density", "5", "--step", "2", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("error:") for line in err)


def test_sweep_writes_table_and_resumes(tmp_path, capsys):
    """`sweep` writes the table, plot and robot files; a second run reuses the cache; ppo runs or gives a reason."""
    out = tmp_path / "s"
    args = ["sweep", "--out", str(out), "--designs", "2x2,1x2", "--densities", "8", "--length-m", "2.4",
            "--planners", "nearest,ppo", "--workers", "1", "--json"]
    assert main(args) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert len(rows) == 4
    done = [r for r in rows if not r["skipped"]]
    assert {r["design"] for r in done if r["planner"] == "nearest"} == {"2x2", "1x2"}
    assert all(r["skipped"] == "" or "does not support" in r["skipped"] for r in rows)  # ppo: runs or says why not
    assert (out / "throughput_vs_arms.png").stat().st_size > 0 and (out / "robots" / "2x2__vx0.25__vy0.1__dx0.2__dz0.3.toml").exists()
    lines = (out / "jobs.jsonl").read_text().splitlines()
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)["rows"]
    assert (out / "jobs.jsonl").read_text().splitlines() == lines
    assert [r["fruit_per_s"] for r in again] == [r["fruit_per_s"] for r in rows]
    with open(out / "sweep.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 4


def test_row_and_sweep_with_a_speed_profile(tmp_path, capsys):
    """`--speed-plan profile` chooses a speed that varies along the row; `--finished-only` runs nothing new."""
    assert main(["row", "--length-m", "2", "--density", "10", "--mode", "continuous", "--planner", "nearest",
                 "--speed-plan", "profile", "--target-share", "0.8", "--out", str(tmp_path / "p"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rule"]["profile_min_mps"] <= data["rule"]["speed_mps"] <= data["rule"]["profile_max_mps"]
    choice = data["profile_choice"]
    assert choice["family"] in ("pace", "dwell", "release", "clocked") and choice["floor_share"] > 0
    (chosen,) = [c for c in data["tuning"] if (c["family"], c["crawl_fraction"], c["scale"]) ==
                 (choice["family"], choice["crawl_fraction"], choice["scale"])]
    assert data["fruit_per_s"] == chosen["fruit_per_s"]  # the row is its own model: the row's run is the chosen candidate's
    assert main(["row", "--length-m", "2", "--density", "10", "--speed-plan", "profile", "--out", str(tmp_path / "q")]) == 2
    assert capsys.readouterr().err.startswith("error: --speed-plan profile")
    out = tmp_path / "s"
    base = ["sweep", "--out", str(out), "--designs", "2x2", "--densities", "8", "--length-m", "2.4", "--planners", "nearest",
            "--workers", "1", "--json"]
    assert main(base) == 0
    capsys.readouterr()
    assert main([*base, "--modes", "stop-and-go,continuous", "--speed-plan", "profile", "--finished-only"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["mode"] for r in rows] == ["stop-and-go"]  # the continuous job was not run
