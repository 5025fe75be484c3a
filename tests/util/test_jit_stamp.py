"""util/jit_stamp.py: a changed jitted source clears the package's numba caches, so a cached caller sees its new callee."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from harvestplan.util.jit import compiled
from harvestplan.util.jit_stamp import digest, refresh, source_checkout

CALLEE = "from harvestplan.util.jit import njit\n\n\n@njit(cache=True)\ndef f():\n    return {value}\n"
CALLER = "from callee import f\nfrom harvestplan.util.jit import njit\n\n\n@njit(cache=True)\ndef g():\n    return f() + 1\n"
RUN = ("import sys\nfrom pathlib import Path\nfrom harvestplan.util.jit_stamp import refresh\n"
       "pkg = Path(sys.argv[1])\nif sys.argv[2] == '1':\n    refresh(pkg, pkg / '__pycache__' / 'stamp')\n"
       "sys.path.insert(0, str(pkg))\nimport caller\nprint(caller.g())\n")


def _package(tmp_path: Path, value: int) -> Path:
    pkg = tmp_path / "pkg"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "callee.py").write_text(CALLEE.format(value=value))
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "plain.py").write_text("X = 1\n")
    return pkg


def test_refresh_clears_the_caches_only_when_a_jitted_source_changed(tmp_path: Path) -> None:
    """A first refresh and a changed jitted file clear *.nbi/*.nbc; an unchanged tree or a plain module's edit do not."""
    pkg = _package(tmp_path, 1)
    stamp = pkg / "__pycache__" / "stamp"
    cache = pkg / "__pycache__" / "caller.g-5.py311.nbi"
    assert refresh(pkg, stamp) and not refresh(pkg, stamp)
    cache.write_bytes(b"index")
    (pkg / "plain.py").write_text("X = 2\n")
    assert not refresh(pkg, stamp) and cache.exists()
    before = digest(pkg)
    (pkg / "callee.py").write_text(CALLEE.format(value=2))
    assert digest(pkg) != before and refresh(pkg, stamp) and not cache.exists()


def test_a_package_under_src_of_a_git_tree_is_a_source_checkout_and_an_installed_one_is_not(tmp_path: Path) -> None:
    """repo/.git + repo/src/pkg is a developer's checkout; a package without .git above src/ (a wheel) is not."""
    pkg = tmp_path / "repo" / "src" / "pkg"
    pkg.mkdir(parents=True)
    assert not source_checkout(pkg)
    (tmp_path / "repo" / ".git").write_text("gitdir: elsewhere\n")  # a worktree's .git is a file
    assert source_checkout(pkg)
    assert not source_checkout(_package(tmp_path / "site-packages", 1))


@pytest.mark.skipif(not compiled(), reason="needs numba's compiled kernels")
def test_a_cached_caller_sees_its_changed_callee_after_a_refresh(tmp_path: Path) -> None:
    """numba alone keeps the cached caller's old callee (g() = 2 after f changed to 2); with the refresh g() = 3."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}

    def g(refreshed: bool) -> int:
        out = subprocess.run([sys.executable, "-c", RUN, str(pkg), "1" if refreshed else "0"], env=env,
                             capture_output=True, text=True, check=True)
        return int(out.stdout.strip())

    pkg = _package(tmp_path, 1)
    assert g(refreshed=False) == 2  # compiled and cached
    (pkg / "callee.py").write_text(CALLEE.format(value=2))
    assert g(refreshed=False) == 2  # stale: the caller's cache holds f's old code
    assert g(refreshed=True) == 3
