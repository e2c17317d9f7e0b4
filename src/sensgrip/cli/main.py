"""The ``sensgrip`` command: a thin click group.

Each sub-command lives in its own module of :mod:`sensgrip.cli` and is registered in
``_COMMANDS`` (name -> "module:attribute"); modules are imported only when their command
runs, so ``sensgrip --help`` stays fast.  Library errors (:class:`SensgripError`) become a
one-line message and exit code 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import importlib
import sys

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


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the process exit code."""
    try:
        cli.main(args=argv, prog_name="sensgrip", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except SensgripError as exc:
        click.echo(f"error: {exc}", err=True)
        return 2
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
