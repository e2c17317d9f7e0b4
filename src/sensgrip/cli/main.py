"""The ``sensgrip`` command: a thin click group.

Each sub-command lives in its own module of :mod:`sensgrip.cli` and is registered in
``_COMMANDS`` (name -> "module:attribute"); modules are imported only when their command
runs, so ``sensgrip --help`` stays fast.  Library errors (:class:`SensgripError`) become a
one-line message and exit code 2; anything else is a bug and keeps its traceback.  SIGTERM
and SIGINT unwind as exceptions (exit 143 / 130), so every output being written is discarded
and the previous file stays (:mod:`sensgrip.io._atomic`).
"""

from __future__ import annotations

import importlib
import signal
import sys
import threading

import click

from sensgrip import __version__
from sensgrip.errors import SensgripError

#: sub-command name -> "module:attribute" of a click command or group
_COMMANDS: dict[str, str] = {
    "design": "sensgrip.cli.design_cmd:design",
    "simulate": "sensgrip.cli.simulate_cmd:simulate",
    "twin": "sensgrip.cli.twin_cmd:twin",
    "frf": "sensgrip.cli.twin_cmd:frf",
    "crosscheck": "sensgrip.cli.crosscheck_cmd:crosscheck",
    "calibrate": "sensgrip.cli.estimate_cmd:calibrate",
    "analyze": "sensgrip.cli.estimate_cmd:analyze_cmd",
    "fit-size": "sensgrip.cli.estimate_cmd:fit_size",
    "grasp": "sensgrip.cli.online_cmd:grasp",
    "serve": "sensgrip.cli.serve_cmd:serve",
    "demo": "sensgrip.cli.demo_cmd:demo",
    "report": "sensgrip.cli.demo_cmd:report",
    "tolerance": "sensgrip.cli.tolerance_cmd:tolerance",
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(_COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = _COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attr = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:  # command not built yet
                return None
            raise
        return getattr(module, attr)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sensgrip")
def cli() -> None:
    """sensgrip: gripper state from coil current and slider displacement."""


class Terminated(BaseException):
    """SIGTERM arrived: unwinds like KeyboardInterrupt, so output writers remove their temp files."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def _install_sigterm() -> object:
    """Turn SIGTERM into :class:`Terminated` while the command runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _on_sigterm)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the process exit code."""
    previous = _install_sigterm()
    try:
        return _run(argv)
    except Terminated:
        click.echo("terminated (SIGTERM); no output was left half-written", err=True)
        return 143
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)  # type: ignore[arg-type]


def _run(argv: list[str] | None) -> int:
    try:
        # a command that raises click's Exit(code) (``sensgrip grasp``: no object, timed out) has that
        # code returned here in non-standalone mode; every other command returns None
        code = cli.main(args=argv, prog_name="sensgrip", standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        click.echo("aborted", err=True)
        return 130
    except MemoryError:
        # the run-size limits (sensgrip.cli._common) should prevent this; a last, one-line net
        click.echo("error: not enough memory for this run; make it smaller (shorter, lower rate, fewer steps)",
                   err=True)
        return 2
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except SensgripError as exc:
        click.echo(f"error: {exc}", err=True)
        return 2
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return code if isinstance(code, int) and not isinstance(code, bool) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
