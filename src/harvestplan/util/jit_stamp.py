"""Stale numba caches in a developer's tree: a digest of the jitted sources, checked before the first compile.

numba's on-disk cache (``__pycache__/*.nbi`` index, ``*.nbc`` code) is keyed per source file by
that file's modification time and size. A cached caller in an unchanged file keeps the compiled
copy of its callees (and the values of the globals it froze) from when it was cached, so after an
edit to a callee in another file the caller runs the old code until its cache is removed
(docs/benchmarks.md, issue 10, session 10). :func:`refresh` keeps a stamp with a digest of every
jitted source of the package (the ``.py`` files that import :mod:`harvestplan.util.jit` or numba);
when the digest differs, it deletes the package's ``*.nbi`` and ``*.nbc`` files first, so every
kernel recompiles once.

:mod:`harvestplan.util.jit` calls it at import only in a source checkout (the package lies in
``src/`` of a tree with ``.git``) with numba compiling; ``HARVESTPLAN_JIT_STAMP=0`` turns it off.
An installed wheel (pip, site-packages) is left as it is: its sources do not change under its caches.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from harvestplan.util.files import atomic_write_text

STAMP_NAME = "numba-sources.sha1"
MARKERS = (b"harvestplan.util.jit", b"import numba", b"from numba")


def jitted_sources(package: Path) -> dict[str, bytes]:
    """The ``.py`` files under ``package`` that import the jit switch or numba: relative path -> bytes."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if any(m in text for m in MARKERS):
            out[path.relative_to(package).as_posix()] = text
    return out


def digest(package: Path) -> str:
    """SHA-1 over the relative path and the bytes of every jitted source of ``package``."""
    h = hashlib.sha1()
    for name, text in jitted_sources(package).items():
        h.update(name.encode() + b"\0" + text + b"\0")
    return h.hexdigest()


def clear_caches(package: Path) -> int:
    """Delete numba's cache files (``*.nbi``, ``*.nbc``) under ``package``; the number deleted."""
    removed = 0
    for path in [*package.rglob("*.nbi"), *package.rglob("*.nbc")]:
        try:
            path.unlink()
            removed += 1
        except FileNotFoundError:  # another process removed it first
            pass
    return removed


def refresh(package: Path, stamp: Path) -> bool:
    """Clear ``package``'s numba caches when its jitted sources changed since ``stamp``; whether it did.

    The stamp is written after the caches are gone, so an interrupted refresh clears again next time.
    """
    now = digest(package)
    try:
        if stamp.read_text().strip() == now:
            return False
    except OSError:  # no stamp yet
        pass
    clear_caches(package)
    try:
        atomic_write_text(stamp, now + "\n")
    except OSError:  # a read-only tree: numba caches elsewhere then, nothing to keep
        pass
    return True


def source_checkout(package: Path) -> bool:
    """Whether ``package`` is the ``src/<name>`` of a git tree (a developer's checkout, editable install)."""
    root = package.parent.parent
    return package.parent.name == "src" and (root / ".git").exists()


def refresh_if_developing(package: Path) -> bool:
    """:func:`refresh` with the stamp in ``package/__pycache__``, in a source checkout unless turned off."""
    if os.environ.get("HARVESTPLAN_JIT_STAMP", "1") == "0" or not source_checkout(package):
        return False
    return refresh(package, package / "__pycache__" / STAMP_NAME)
