"""Training configs: presets, TOML round trip, validation."""

from __future__ import annotations

import pytest

from harvestplan.errors import ConfigError
from harvestplan.learning.config import config_from_dict, config_to_toml, load_config, preset


def test_paper_preset_has_the_papers_step_counts():
    """The paper preset runs 1e8, 1e6 and 1e8 steps in the three curriculum modes (Sec. 4.1.2)."""
    cfg = preset("paper")
    assert [(s.mode, s.steps) for s in cfg.stages] == [("fixed", 10**8), ("counts", 10**6), ("random", 10**8)]
    assert cfg.stages[0].min_fruits == cfg.stages[0].max_fruits == 50


def test_table1_defaults():
    """Gamma 0.95 and learning rate 5e-4 are the defaults of Table 1."""
    cfg = preset("paper")
    assert cfg.ppo.gamma == 0.95 and cfg.ppo.learning_rate == 5e-4


def test_toml_round_trip(tmp_path):
    """A config written as TOML loads back equal."""
    cfg = preset("cpu")
    p = tmp_path / "c.toml"
    p.write_text(config_to_toml(cfg))
    assert load_config(p) == cfg


def test_override_and_stage_lookup():
    """Keys override the preset, and stage_at maps steps to stages."""
    cfg = config_from_dict({"preset": "cpu", "train": {"network": "paper"}, "ppo": {"gamma": 0.9}})
    assert cfg.network == "paper" and cfg.ppo.gamma == 0.9 and cfg.ppo.n_envs == preset("cpu").ppo.n_envs
    assert cfg.stage_at(0)[0] == 0 and cfg.stage_at(cfg.total_steps + 5)[0] == len(cfg.stages) - 1


@pytest.mark.parametrize("bad", [{"nonsense": 1}, {"ppo": {"gamma": 1.5}}, {"network": "mlp"},
                                 {"bc": {"teacher_iterations": -1}}, {"bc": {"teacher_iterations": 1.5}},
                                 {"stages": [{"name": "s", "mode": "weird", "steps": 1}]},
                                 {"n_max": 20, "stages": [{"name": "s", "mode": "random", "steps": 1, "max_fruits": 30}]}])
def test_bad_configs_raise_config_error(bad):
    """Unknown keys, out-of-range values and impossible stages raise ConfigError."""
    with pytest.raises(ConfigError):
        config_from_dict({"preset": "cpu", **bad})


def test_bad_toml_file(tmp_path):
    """A file that is not TOML raises ConfigError."""
    p = tmp_path / "c.toml"
    p.write_text("preset = = 3")
    with pytest.raises(ConfigError):
        load_config(p)


def test_stage_families_are_checked_and_drawn() -> None:
    """A stage's families must be known; a random stage then draws its scenes from them only."""
    import numpy as np

    from harvestplan.errors import ConfigError
    from harvestplan.learning.config import StageConfig, preset
    from harvestplan.learning.curriculum import StageSampler
    from harvestplan.robot.io import paper_robot

    with pytest.raises(ConfigError, match="spiral"):
        StageConfig("s", "random", 10, families=("uniform", "spiral"))
    st = StageConfig("s", "random", 10, min_fruits=10, max_fruits=12, families=("dense", "top-heavy"))
    sampler = StageSampler(paper_robot(), st, 0)
    rng = np.random.default_rng(0)
    names = {sampler.draw(rng).name.rsplit("-", 1)[0] for _ in range(12)}
    assert names == {"dense", "top-heavy"}
    cfg = preset("cpu-expert")
    assert cfg.init_policy == "shipped" and cfg.bc.teacher == "ppo-search"
    assert not {"overlap", "one-side", "bottom-heavy", "dense"} & set(cfg.stages[-1].families)


def test_cpu_preset_teacher_stops_on_iterations_not_the_clock():
    """The cpu preset's LNS teacher has a deterministic stop (100 batches), so its demonstrations repeat."""
    from harvestplan.learning.config import preset

    assert preset("cpu").bc.teacher_iterations == 100
