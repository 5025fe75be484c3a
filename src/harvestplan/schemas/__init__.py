"""JSON Schemas of the files harvestplan reads and writes, and the one place they are checked.

* ``scene.schema.json``: JSON scenes (``harvestplan-scene/1``);
* ``plan.schema.json``: plan files (``harvestplan-plan/2``; format 1 files are read without a schema);
* ``result.schema.json``: planning results (``harvestplan.plan-result/1``, ``plan --json``).

docs/formats.md documents each field. :func:`validate` is what the readers call: it turns the
first schema violation into one line naming the file, the place in it and the rule broken.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from harvestplan._version import __version__
from harvestplan.errors import HarvestPlanError

SCHEMAS = {"scene": "scene.schema.json", "plan": "plan.schema.json", "result": "result.schema.json"}


@cache
def load_schema(name: str) -> dict[str, Any]:
    """The JSON Schema ``name`` (``scene``, ``plan`` or ``result``) shipped in the package."""
    if name not in SCHEMAS:
        raise KeyError(f"no schema {name!r}; choose one of {sorted(SCHEMAS)}")
    text = resources.files("harvestplan.schemas").joinpath(SCHEMAS[name]).read_text(encoding="utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


@cache
def _validator(name: str) -> Any:
    from jsonschema import Draft202012Validator

    return Draft202012Validator(load_schema(name))


def schema_errors(data: object, name: str) -> list[str]:
    """Every violation of schema ``name`` in ``data``, as ``"at <path>: <message>"`` lines (empty when valid)."""
    out = []
    for err in sorted(_validator(name).iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        where = "/".join(str(p) for p in err.absolute_path) or "top level"
        msg = err.message if len(err.message) <= 160 else err.message[:157] + "..."
        out.append(f"at {where}: {msg}")
    return out


def validate(data: object, name: str, where: str, error: type[HarvestPlanError] = HarvestPlanError) -> None:
    """Raise ``error`` with the first violation of schema ``name`` (``where`` names the file)."""
    errors = schema_errors(data, name)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise error(f"{where} does not match the {load_schema(name)['$id']} schema {errors[0]}{more}; "
                    "see docs/formats.md")


def check_format(data: object, expected: str, where: str, error: type[HarvestPlanError] = HarvestPlanError) -> None:
    """Refuse a document of another format or version, naming the version this release reads.

    ``expected`` is ``"<family>/<version>"`` (``harvestplan-plan/1``). A document without a
    ``format`` field passes here (the schema says whether one is required).
    """
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt is None or fmt == expected:
        return
    family = expected.rpartition("/")[0]
    if isinstance(fmt, str) and fmt.startswith(family + "/"):
        raise error(f"{where} is {fmt}, but harvestplan {__version__} reads {expected} only; write it again with "
                    f"this release (or open it with the harvestplan release that wrote it)")
    raise error(f"{where} has format {fmt!r}; expected {expected}")
