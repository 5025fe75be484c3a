"""Regenerate the gRPC modules from the shipped .proto (``python -m harvestplan.service.codegen``).

The generated ``harvestplan_pb2.py``, its type stub ``harvestplan_pb2.pyi`` (protoc's ``--pyi_out``:
the messages' fields for mypy and editors) and ``harvestplan_pb2_grpc.py`` are committed (a server
needs only grpcio and protobuf); this module rebuilds them with grpcio-tools and, with
``--check``, fails when the committed ones are not what the .proto gives (a test runs it).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

PROTO_DIR = Path(__file__).resolve().parent / "proto"
PROTO = "harvestplan.proto"
GENERATED = ("harvestplan_pb2.py", "harvestplan_pb2_grpc.py", "harvestplan_pb2.pyi")


def generate(out_dir: Path) -> list[Path]:
    """Run protoc (grpcio-tools) on the .proto into ``out_dir``; returns the written files.

    protoc runs in a child process: its bundled C++ protobuf must not meet OR-Tools' in one
    process (they crash each other).
    """
    spec = importlib.util.find_spec("grpc_tools")  # the [dev] extra; not needed to serve
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("regenerating the gRPC code needs grpcio-tools: pip install -e '.[dev]'")
    include = Path(list(spec.submodule_search_locations)[0]) / "_proto"
    cmd = [sys.executable, "-m", "grpc_tools.protoc", f"-I{PROTO_DIR}", f"-I{include}", f"--python_out={out_dir}",
           f"--grpc_python_out={out_dir}", f"--pyi_out={out_dir}", str(PROTO_DIR / PROTO)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"protoc failed ({done.returncode}): {done.stderr.strip()}")
    files = [out_dir / name for name in GENERATED]
    grpc_file = files[1]  # protoc writes an absolute import; the package needs a relative one
    grpc_file.write_text(grpc_file.read_text().replace("import harvestplan_pb2 as", "from . import harvestplan_pb2 as"))
    return files


def stale() -> list[str]:
    """Names of committed generated files that differ from a fresh generation (empty when current)."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = generate(Path(tmp))
        return [f.name for f in fresh if not (PROTO_DIR / f.name).is_file()
                or (PROTO_DIR / f.name).read_text() != f.read_text()]


def main(argv: list[str] | None = None) -> int:
    """Regenerate in place, or ``--check`` that the committed files are current."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="only check; exit 1 when stale")
    args = ap.parse_args(argv)
    if args.check:
        bad = stale()
        if bad:
            print(f"stale generated files: {', '.join(bad)}; run python -m harvestplan.service.codegen", file=sys.stderr)
            return 1
        return 0
    for f in generate(PROTO_DIR):
        print(f"wrote {f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
