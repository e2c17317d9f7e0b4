"""``sensgrip simulate``: a quasi-static sweep of the slider with an optional disk."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.mechanics.contact import Disk, Pose
from sensgrip.mechanics.report import describe_events, format_sweep_csv, link_intrusions, sweep_summary
from sensgrip.mechanics.sweep import EventKind, GripperModel
from sensgrip.units import MM

#: resolution of the --plot and --draw PNG files [dots per inch]
FIGURE_DPI = 120


@click.command()
@click.option("--diameter-mm", type=float, default=None, help="Disk diameter [mm]; omit for a free closing motion.")
@click.option("--design", "design_name", default="nylon", show_default=True,
              help="Preset (nylon, steel) or a design .toml file.")
@click.option("--x-max-mm", type=float, default=8.0, show_default=True, help="Largest slider position [mm].")
@click.option("--steps", type=int, default=401, show_default=True, help="Slider positions from 0 to --x-max-mm.")
@click.option("--object-stiffness", "object_stiffness", type=float, default=None, metavar="N_PER_M",
              help="Object contact stiffness [N/m] (Appendix A penalty law); omit for a rigid object.")
@click.option("--f-max-n", type=float, default=4.0, show_default=True,
              help="Rigid object: once the grasp locks, continue in force up to this actuator force [N] "
                   "(4 N is the thesis's full scale, II.G1).")
@click.option("--center-offset-mm", type=float, default=0.0, show_default=True,
              help="Lateral offset of the disk centre from the centre line [mm] (thesis assumes 0).")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="CSV file, one row per slider position, SI columns.")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="PNG: force and drive stiffness against X, poses shaded.")
@click.option("--draw", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="PNG: the linkage and the disk at the first and last X.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary (events, final state) as JSON.")
def simulate(diameter_mm: float | None, design_name: str, x_max_mm: float, steps: int,
             object_stiffness: float | None, f_max_n: float, center_offset_mm: float, out: Path,
             plot: Path | None, draw: Path | None, as_json: bool) -> None:
    """Solve the gripper's quasi-static equilibrium along the slider stroke."""
    if steps < 2:
        raise InputError(f"--steps must be at least 2, got {steps}")
    if not (np.isfinite(x_max_mm) and x_max_mm > 0):
        raise InputError(f"--x-max-mm must be a positive number of millimetres, got {x_max_mm}")
    design = load_design(design_name)
    disk = None
    if diameter_mm is not None:
        if not (np.isfinite(diameter_mm) and diameter_mm > 0):
            raise InputError(f"--diameter-mm must be a positive number of millimetres, got {diameter_mm}")
        radius = 0.5 * diameter_mm * MM
        disk = Disk(diameter_mm * MM, center=(radius, center_offset_mm * MM), stiffness=object_stiffness)
    elif object_stiffness is not None:
        raise InputError("--object-stiffness needs --diameter-mm (there is no object to be stiff)")
    model = GripperModel(design)
    x = np.linspace(0.0, x_max_mm * MM, steps)
    result = model.sweep(x, disk, f_max=f_max_n if disk is not None and disk.rigid else None)
    out.write_text(format_sweep_csv(result))
    if as_json:
        click.echo(json.dumps(sweep_summary(result), indent=2))
    else:
        click.echo(f"{design.name}: {'no object' if disk is None else disk.describe()}, "
                   f"{result.n} rows -> {out}")
        for line in describe_events(result):
            click.echo("  " + line)
        if result.force_controlled.any():
            click.echo(f"  rigid object: X is locked at {result.x[-1] / MM:.4f} mm; the last "
                       f"{int(result.force_controlled.sum())} rows raise the force to {result.force[-1]:.4g} N")
            if any(e.x == result.x[-1] for e in result.events_of(EventKind.LIFT_OFF)):
                click.echo(f"  the sweep ends at F = {result.force[-1]:.4g} N: a phalanx's contact force reaches zero "
                           "there, so the rigid grasp cannot hold more force (the phalanx lifts off)")
        elif disk is not None and result.x.size < steps:
            lock = next(iter(result.events_of(EventKind.LOCK)), None)
            if lock is not None:
                click.echo(f"  rigid object: the grasp locks at X = {lock.x / MM:.4f} mm with F = {lock.force:.4g} N, "
                           f"above --f-max-n {f_max_n:g} N; the sweep ends there (raise --f-max-n to continue in force)")
        for body, x_first, depth in link_intrusions(result):
            click.echo(f"  warning: link {body} passes through the disk (by up to {depth / MM:.3g} mm, first at "
                       f"X = {x_first / MM:.4g} mm): only the phalanx surfaces are modelled as touching it", err=True)
        if disk is not None and not np.any(result.pose > Pose.NO_CONTACT):
            click.echo(f"  note: the disk is not touched for X <= {x_max_mm:g} mm (too small for this stroke)")
    if plot is not None or draw is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from sensgrip.plots.sweep import draw_linkage, plot_sweep

        if plot is not None:
            fig = plot_sweep(result).figure
            fig.savefig(plot, dpi=FIGURE_DPI)
            plt.close(fig)
        if draw is not None:
            fig = draw_linkage(result).figure
            fig.savefig(draw, dpi=FIGURE_DPI)
            plt.close(fig)
