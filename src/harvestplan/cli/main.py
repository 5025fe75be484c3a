"""The ``harvestplan`` command line.

Every command has ``--help`` and ``--json``. Bad input prints one line (``error: ...``) and
exits with code 2, with no traceback; output files are written atomically, with the umask's
permissions, and never overwritten without ``--force``.
"""

from __future__ import annotations

import logging
import sys
from typing import Annotated

import typer

from harvestplan.errors import HarvestPlanError

app = typer.Typer(
    name="harvestplan",
    help="Plan which fruit each arm of a multi-arm harvesting robot picks, and in what order.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _show_version(value: bool) -> None:
    if value:
        from harvestplan import __version__
        from harvestplan.util.extras import kernel_status

        print(f"harvestplan {__version__}\n{kernel_status()}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_show_version, is_eager=True,
                                          help="Print the version (and whether the kernels are compiled) and exit.")] = False,
) -> None:
    """Plan which fruit each arm of a multi-arm harvesting robot picks, and in what order."""


def _configure_logging() -> None:
    """The CLI's log format, set before the commands (and the kernels, whose start-up may log) are imported."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")


def _register() -> None:
    from harvestplan.cli import data_cmds, demo, plan_cmds

    for module in (demo, plan_cmds, data_cmds):
        module.register(app)
    for name in ("train_cmd", "reproduce_cmd", "render_cmd", "bench_cmd", "service_cmds", "row_cmd"):
        try:
            module = __import__(f"harvestplan.cli.{name}", fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name != f"harvestplan.cli.{name}":
                raise
            continue
        module.register(app)


_configure_logging()  # first: a kernel module may log while the commands import it (numba missing)
_register()


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input, 1 unexpected failure)."""
    _configure_logging()  # no-op when already set (a caller's own configuration stays)
    try:
        rc = app(args=argv, standalone_mode=False)
    except HarvestPlanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a disk or permission problem met while writing (inputs and outputs are checked first)
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"error: {exc.strerror or exc}{where}; check the path and free space", file=sys.stderr)
        return 2
    except typer.Exit as exc:
        return int(getattr(exc, "exit_code", 0) or 0)
    except (typer.Abort, KeyboardInterrupt):
        print("interrupted", file=sys.stderr)
        return 130
    except typer.TyperException as exc:  # usage errors and bad parameters (Typer's vendored click)
        message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        print(f"error: {' '.join(str(message).split())}", file=sys.stderr)
        return 2
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
