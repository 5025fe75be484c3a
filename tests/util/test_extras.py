"""A planner or command whose optional extra is missing says which extra to install."""

from __future__ import annotations

import sys

import pytest

import harvestplan as hp
from harvestplan.cli.main import main
from harvestplan.errors import MissingExtraError
from harvestplan.planners.registry import get_planner, planner_info, usable_planners
from harvestplan.util.extras import import_extra, require_extra


@pytest.fixture()
def no_ortools(monkeypatch):
    """Pretend OR-Tools is not installed (a None entry in sys.modules makes it unimportable)."""
    monkeypatch.setitem(sys.modules, "ortools", None)


@pytest.fixture()
def no_torch(monkeypatch):
    """Pretend PyTorch is not installed."""
    monkeypatch.setitem(sys.modules, "torch", None)


def test_cpsat_without_ortools_names_the_cpsat_extra(no_ortools):
    """get_planner('cpsat') raises MissingExtraError with the pip command for [cpsat]."""
    with pytest.raises(MissingExtraError, match=r"pip install 'harvestplan\[cpsat\]'"):
        get_planner("cpsat")
    assert not planner_info("cpsat").available and "cpsat" not in usable_planners()
    assert "greedy" in usable_planners()


def test_ppo_without_torch_names_the_rl_extra(no_torch, paper, scene25):
    """solve(..., planner='ppo') without torch is a HarvestPlanError naming [rl]."""
    with pytest.raises(hp.HarvestPlanError, match=r"\[rl\] extra"):
        hp.solve(paper, scene25, planner="ppo")


def test_cli_plan_and_train_without_extra_exit_2(no_torch, tmp_path, capsys):
    """The CLI turns a missing extra into one `error:` line and exit code 2, writing nothing."""
    assert main(["plan", "--planner", "ppo", "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "harvestplan[rl]" in err[0]
    assert main(["train", "--out", str(tmp_path / "run")]) == 2
    assert "harvestplan[rl]" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_demo_skips_planners_whose_extra_is_missing(no_ortools, no_torch, tmp_path, capsys):
    """`demo` with no planner named runs what this installation has."""
    import json

    assert main(["demo", "--out", str(tmp_path), "--json", "--time-limit", "0.2"]) == 0
    ran = {r["planner"] for r in json.loads(capsys.readouterr().out)["results"]}
    assert "greedy" in ran and not ran & {"cpsat", "ppo", "ppo-best-of-k"}


def test_planners_listing_says_what_to_install(no_ortools, capsys):
    """`planners` marks a planner whose extra is missing with the pip command, brackets intact."""
    assert main(["planners"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("cpsat"))
    assert "pip install 'harvestplan[cpsat]'" in line


def test_require_and_import_extra(no_ortools):
    """require_extra/import_extra raise MissingExtraError (an ImportError too) for a missing module."""
    with pytest.raises(MissingExtraError):
        require_extra("cpsat", "the thing")
    with pytest.raises(ImportError, match=r"\[cpsat\]"):
        import_extra("ortools", "cpsat", "the thing")
    assert import_extra("json", "cpsat", "the thing").__name__ == "json"
