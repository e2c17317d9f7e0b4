"""``sensgrip design``: inspect and check gripper designs.

``sensgrip design check [--design nylon|steel|FILE] [--stage stage|FILE] [--json]`` prints the
static design check of :mod:`sensgrip.report.design_check` as aligned tables or as one JSON
object (rendered by :mod:`sensgrip.report.design_render`).
A hinge that fails its stress check is reported (FAIL), not an error: the exit code stays 0.
Unknown presets and malformed files raise :mod:`sensgrip.errors` exceptions, which
:func:`sensgrip.cli.main.main` turns into a one-line message and exit code 2.
"""

from __future__ import annotations

import json

import click

from sensgrip.report.design_check import run_design_check
from sensgrip.report.design_render import check_to_dict, format_check

__all__ = ["design", "check", "check_to_dict", "format_check"]


@click.group()
def design() -> None:
    """Inspect and check gripper designs."""


@design.command()
@click.option("--design", "design_name", default="nylon", show_default=True, metavar="NAME|FILE",
              help="Design preset (nylon, steel) or path to a design .toml file.")
@click.option("--stage", "stage_name", default="stage", show_default=True, metavar="NAME|FILE",
              help="Stage preset (stage) or path to a stage .toml file.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
def check(design_name: str, stage_name: str, as_json: bool) -> None:
    """Check hinge stiffness and stress, the wire flexure and the guide against the thesis."""
    result = run_design_check(design_name, stage_name)
    if as_json:
        click.echo(json.dumps(check_to_dict(result), indent=2))
    else:
        click.echo(format_check(result))
