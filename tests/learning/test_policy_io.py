"""Policy files: safetensors + JSON only, checksums, and clear errors for corrupt or foreign files."""

from __future__ import annotations

import json
import pickle

import pytest
import torch

from harvestplan.errors import PolicyFileError
from harvestplan.learning.policy_io import load_policy_file, robot_hash
from harvestplan.learning.policy_planner import PolicyRunner
from harvestplan.robot.io import load_robot


def _copy(src, dst):
    for suf in (".json", ".safetensors"):
        dst.with_suffix(suf).write_bytes(src.with_suffix(suf).read_bytes())
    return dst


def test_loading_never_unpickles(tiny_run, monkeypatch, paper):
    """Loading a policy works with pickle and torch.load disabled: the files are JSON and safetensors."""
    _, out, _ = tiny_run

    def boom(*a, **k):
        raise AssertionError("unpickling attempted")

    monkeypatch.setattr(pickle, "loads", boom)
    monkeypatch.setattr(pickle, "load", boom)
    monkeypatch.setattr(torch, "load", boom)
    stem = out / "checkpoints" / "best"
    json.loads(stem.with_suffix(".json").read_text())
    header_len = int.from_bytes(stem.with_suffix(".safetensors").read_bytes()[:8], "little")
    json.loads(stem.with_suffix(".safetensors").read_bytes()[8:8 + header_len])  # safetensors header is JSON
    PolicyRunner.from_file(stem, paper)


def test_corrupt_weights(tiny_run, tmp_path):
    """A flipped byte in the weights fails the checksum with PolicyFileError."""
    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")
    blob = bytearray(stem.with_suffix(".safetensors").read_bytes())
    blob[-3] ^= 0xFF
    stem.with_suffix(".safetensors").write_bytes(bytes(blob))
    with pytest.raises(PolicyFileError, match="corrupt"):
        load_policy_file(stem)


@pytest.mark.parametrize("content", ["{not json", '{"format": "something-else"}', ""])
def test_corrupt_or_foreign_metadata(tiny_run, tmp_path, content):
    """Broken or foreign JSON metadata raises PolicyFileError."""
    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")
    stem.with_suffix(".json").write_text(content)
    with pytest.raises(PolicyFileError):
        load_policy_file(stem)


def test_missing_file(tmp_path):
    """A missing policy raises PolicyFileError naming both files."""
    with pytest.raises(PolicyFileError, match="safetensors"):
        load_policy_file(tmp_path / "nothing")


def test_mismatched_robot_and_capacity(tiny_run, paper):
    """A policy of another robot or another n_max is refused with PolicyFileError."""
    cfg, out, _ = tiny_run
    stem = out / "checkpoints" / "best"
    other = load_robot("apple12")
    assert robot_hash(other) != robot_hash(paper)
    with pytest.raises(PolicyFileError, match="robot"):
        load_policy_file(stem, robot=other)
    with pytest.raises(PolicyFileError, match="n_max"):
        load_policy_file(stem, n_max=cfg.n_max + 1)
    load_policy_file(stem, robot=paper, n_max=cfg.n_max)


def test_weights_of_another_network(tiny_run, tmp_path, paper):
    """Metadata that names another network than the weights hold raises PolicyFileError."""
    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")
    meta = json.loads(stem.with_suffix(".json").read_text())
    meta["network"] = "paper"
    stem.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError):
        PolicyRunner.from_file(stem, paper)


def _edit(stem, change):
    jp = stem.with_suffix(".json")
    meta = json.loads(jp.read_text())
    change(meta)
    jp.write_text(json.dumps(meta))


def test_edited_settings_fail_the_checksum(tiny_run, tmp_path):
    """An edited observation layout (weights untouched) is refused by the JSON checksum."""
    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")
    _edit(stem, lambda m: m["layout"].update(global_feat=m["layout"]["global_feat"] + 1))
    with pytest.raises(PolicyFileError, match="meta_sha256"):
        load_policy_file(stem)


def test_oversized_network_refused_before_allocation(tiny_run, tmp_path, monkeypatch):
    """A file asking for d_model 2048 x 24 layers is refused before any network is built, even with a valid checksum."""
    from harvestplan.learning import policy_files, policy_io

    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")

    def big(m):
        m["net"].update(d_model=2048, num_layers=24)
        m["meta_sha256"] = policy_io.meta_digest(m)

    _edit(stem, big)
    monkeypatch.setattr(policy_files, "build_policy", lambda meta: (_ for _ in ()).throw(AssertionError("built")))
    with pytest.raises(PolicyFileError, match="d_model = 2048 is out of bounds"):
        load_policy_file(stem)


def test_format_1_files_are_refused_clearly(tiny_run, tmp_path):
    """A version-1 file (settings not covered by a checksum) is refused with the reason."""
    _, out, _ = tiny_run
    stem = _copy(out / "checkpoints" / "best", tmp_path / "p")
    _edit(stem, lambda m: (m.update(format_version=1), m.pop("meta_sha256")))
    with pytest.raises(PolicyFileError, match="version 1 files do not cover their settings"):
        load_policy_file(stem)
