"""Atomic writes keep the umask's permissions (a controller running as another user can read them)."""

from __future__ import annotations

import os
import stat

import pytest

from harvestplan.util.files import atomic_write_text


@pytest.fixture()
def umask():
    """Set the process umask for one test and restore it."""
    old = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def test_new_file_gets_0644_under_umask_022(tmp_path, umask):
    """Under umask 022 a new file is rw-r--r--, not mkstemp's 0600."""
    umask(0o022)
    p = tmp_path / "plan.json"
    atomic_write_text(p, "{}")
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_new_file_follows_a_stricter_umask(tmp_path, umask):
    """Under umask 077 a new file stays private (0600)."""
    umask(0o077)
    p = tmp_path / "secret.json"
    atomic_write_text(p, "{}")
    assert stat.S_IMODE(p.stat().st_mode) == 0o600


def test_replacing_a_file_keeps_its_mode(tmp_path, umask):
    """Overwriting keeps the mode the user gave the file, and the new content is complete."""
    umask(0o022)
    p = tmp_path / "scene.csv"
    p.write_text("old")
    os.chmod(p, 0o640)
    atomic_write_text(p, "new")
    assert stat.S_IMODE(p.stat().st_mode) == 0o640 and p.read_text() == "new"
    assert [q.name for q in tmp_path.iterdir()] == ["scene.csv"]  # no temporary file left behind
