"""``sensgrip crosscheck``: sensgrip's sweep against MuJoCo's statics of the same design."""

from __future__ import annotations

import json
import math

import click

from sensgrip.cli._common import FORCE_LARGE, MAX_SWEEP_STEPS, require_run_size
from sensgrip.crosscheck.compare import DEFAULT_STEPS, format_agreement
from sensgrip.crosscheck.compare import crosscheck as run_crosscheck
from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.units import MM, UM


@click.command()
@click.option("--design", "design_name", default="nylon", show_default=True,
              help="Preset (nylon, steel) or a design .toml file.")
@click.option("--diameter-mm", type=float, default=92.0, show_default=True,
              help="Diameter of the centred rigid disk [mm].")
@click.option("--x-max-mm", type=float, default=None, help="Last slider position [mm]; default: the stroke.")
@click.option("--steps", type=int, default=DEFAULT_STEPS, show_default=True,
              help="Slider positions from 0 to --x-max-mm.")
@click.option("--json", "as_json", is_flag=True, help="Print the agreement figures as JSON (SI units).")
@FORCE_LARGE
def crosscheck(design_name: str, diameter_mm: float, x_max_mm: float | None, steps: int, as_json: bool,
               force_large: bool) -> None:
    """Compare force, drive stiffness, contact onsets and contact forces with MuJoCo (needs sensgrip[mujoco])."""
    if not (math.isfinite(diameter_mm) and diameter_mm > 0):
        raise InputError(f"--diameter-mm must be a positive number of millimetres, got {diameter_mm}")
    if x_max_mm is not None and not (math.isfinite(x_max_mm) and x_max_mm > 0):
        raise InputError(f"--x-max-mm must be a positive number of millimetres, got {x_max_mm}")
    if steps < 2:
        raise InputError(f"--steps must be at least 2, got {steps}")
    require_run_size("crosscheck", float(steps), MAX_SWEEP_STEPS, force_large, unit="slider positions (--steps)",
                     quiet=True)
    result = run_crosscheck(load_design(design_name), diameter_mm * MM,
                            x_max=None if x_max_mm is None else x_max_mm * MM, steps=steps)
    if as_json:
        click.echo(json.dumps(result.as_dict(), indent=2))
        return
    for line in format_agreement([result]):
        click.echo(line)
    for o in result.onsets:
        click.echo(f"  {o.kind:<8} {o.contact:<9} finger {o.finger}: sensgrip X = {o.x_sensgrip / MM:.9f} mm, "
                   f"MuJoCo X = {o.x_mujoco / MM:.9f} mm (|dX| = {o.difference / UM:.3g} um)")
    if result.locked_rows:
        click.echo(f"  locked grasp: {result.locked_rows} rows with the actuator force raised to twice the lock force, "
                   f"contact forces within {result.locked_contact_force_diff:.2e} N")
    click.echo(f"  MuJoCo {result.mujoco_version} statics {result.mujoco_seconds:.3g} s, sensgrip sweep "
               f"{result.sensgrip_seconds:.3g} s; rows up to X = {result.x_end / MM:.4f} mm")
