"""The release number, in one place (``pyproject.toml`` reads it; every floor may import it)."""

from __future__ import annotations

__version__ = "0.1.0"
