"""``sensgrip simulate``: a quasi-static sweep of the slider with an optional disk."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from sensgrip.cli._common import (
    FORCE_LARGE,
    MAX_SWEEP_STEPS,
    OUTPUT_PATH,
    check_outputs,
    commit_outputs,
    figure_png,
    require_run_size,
)
from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.mechanics.contact import Disk, Pose
from sensgrip.mechanics.report import (
    EVENT_ROW_ATOL,
    FINGER_NAMES,
    describe_events,
    fingers_differ,
    force_limit_excess,
    format_sweep_csv,
    link_intrusions,
    negative_stiffness,
    reported_events,
    sweep_summary,
    unshown_events,
)
from sensgrip.mechanics.result import ALL_CONTACTS
from sensgrip.mechanics.sweep import EventKind, GripperModel, SweepResult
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
                   "(4 N is the thesis's full scale, II.G1). If a phalanx lifts off first, the sweep follows X "
                   "again and warns where the force exceeds this.")
@click.option("--center-offset-mm", type=float, default=0.0, show_default=True,
              help="Lateral offset of the disk centre from the centre line [mm] (thesis assumes 0).")
@click.option("--out", "out", type=OUTPUT_PATH, required=True,
              help="CSV file (.csv), one row per slider position, SI columns.")
@click.option("--plot", type=OUTPUT_PATH, default=None,
              help="PNG: force and drive stiffness against X, poses shaded.")
@click.option("--draw", type=OUTPUT_PATH, default=None,
              help="PNG: the linkage and the disk at the first and last X.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary (events, final state) as JSON.")
@FORCE_LARGE
def simulate(diameter_mm: float | None, design_name: str, x_max_mm: float, steps: int,
             object_stiffness: float | None, f_max_n: float, center_offset_mm: float, out: Path,
             plot: Path | None, draw: Path | None, as_json: bool, force_large: bool) -> None:
    """Solve the gripper's quasi-static equilibrium along the slider stroke."""
    # outputs first: a bad --plot must fail before anything runs or any file is touched
    check_outputs({"--out": (out, {".csv"}), "--plot": (plot, {".png"}), "--draw": (draw, {".png"})},
                  inputs={"--design": design_name})
    if steps < 2:
        raise InputError(f"--steps must be at least 2, got {steps}")
    require_run_size("simulate", float(steps), MAX_SWEEP_STEPS, force_large, unit="slider positions (--steps)",
                     quiet=as_json)
    if not (np.isfinite(x_max_mm) and x_max_mm > 0):
        raise InputError(f"--x-max-mm must be a positive number of millimetres, got {x_max_mm}")
    if object_stiffness is not None and not (np.isfinite(object_stiffness) and object_stiffness > 0):
        raise InputError(f"--object-stiffness must be a positive contact stiffness [N/m] (omit it for a rigid object), "
                         f"got {object_stiffness:g}")
    if not (np.isfinite(f_max_n) and f_max_n > 0):
        raise InputError(f"--f-max-n must be a positive actuator force [N], got {f_max_n:g}")
    design = load_design(design_name)
    disk = None
    if diameter_mm is not None:
        if not (np.isfinite(diameter_mm) and diameter_mm > 0):
            raise InputError(f"--diameter-mm must be a positive number of millimetres, got {diameter_mm}")
        radius = 0.5 * diameter_mm * MM
        if not np.isfinite(center_offset_mm):
            raise InputError(f"--center-offset-mm must be a finite number of millimetres, got {center_offset_mm}")
        reach = max(abs(y) for _, y in design.points.values())  # farthest point from the centre line
        if abs(center_offset_mm * MM) - radius > reach:
            raise InputError(f"--center-offset-mm {center_offset_mm:g}: the {diameter_mm:g} mm disk lies entirely "
                             f"beside the gripper, whose points reach {reach / MM:.4g} mm from the centre line")
        disk = Disk(diameter_mm * MM, center=(radius, center_offset_mm * MM), stiffness=object_stiffness)
    elif object_stiffness is not None:
        raise InputError("--object-stiffness needs --diameter-mm (there is no object to be stiff)")
    model = GripperModel(design)
    x = np.linspace(0.0, x_max_mm * MM, steps)
    f_max = f_max_n if disk is not None and disk.rigid else None
    # keep_partial: a compliant disk's sweep that reaches a toggle keeps its rows up to it (a warning says so)
    result = model.sweep(x, disk, f_max=f_max, keep_partial=True)
    outputs: dict[Path, bytes] = {out: format_sweep_csv(result).encode("utf-8")}
    if plot is not None or draw is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from sensgrip.plots.sweep import draw_linkage, plot_sweep

        for path, draw_fn in ((plot, plot_sweep), (draw, draw_linkage)):
            if path is not None:
                fig = draw_fn(result).figure
                outputs[path] = figure_png(fig, dpi=FIGURE_DPI)
                plt.close(fig)
    commit_outputs(outputs)
    notes, warnings = sweep_messages(result, steps=steps, x_max_mm=x_max_mm, f_max=f_max)
    if as_json:
        summary = sweep_summary(result, f_max=f_max)
        summary["notes"] = notes
        summary["warnings"] = warnings
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(f"{design.name}: {'no object' if disk is None else disk.describe()}, "
                   f"{result.n} rows -> {out}")
        for line in describe_events(result):
            click.echo("  " + line)
        for note in notes:
            click.echo("  " + note)
    for warning in warnings:  # on stderr in both modes: a JSON reader still sees them
        click.echo(f"  warning: {warning}", err=True)


def sweep_messages(result: SweepResult, *, steps: int, x_max_mm: float, f_max: float | None
                   ) -> tuple[list[str], list[str]]:
    """The notes (what the sweep did) and warnings (where its rows are not what the gripper does)
    of a ``simulate`` run, as sentences naming the CLI's options."""
    disk, design = result.disk, result.design
    notes: list[str] = []
    warnings: list[str] = []
    if fingers_differ(result):
        final = ", ".join(f"{FINGER_NAMES[f]} {Pose(int(result.finger_pose[-1, i])).label}"
                          for i, f in enumerate(result.FINGER_AXIS))
        notes.append(f"the fingers differ: final pose {final}; the CSV's pose is the gripper's (the lesser), "
                     "pose_right and pose_left each finger's")
    # the lock the rows end before: the sweep stops at a lock whose force is above --f-max-n (the rows are grid
    # positions, so the last one lies before the lock; on a coarse grid, far before it)
    locks = result.events_of(EventKind.LOCK)
    ended = locks[-1] if locks and result.x[-1] < locks[-1].x - EVENT_ROW_ATOL else None
    if result.force_controlled.any():
        locked = np.flatnonzero(result.force_controlled)
        top = float(result.force[locked[-1]])
        notes.append(f"rigid object: X is locked at {result.x[locked[0]] / MM:.4f} mm; {locked.size} rows raise "
                     f"the force to {top:.4g} N")
        lift = next((e for e in result.events_of(EventKind.LIFT_OFF) if e.x == result.x[locked[-1]]), None)
        if lift is not None:
            # a phalanx unloaded by the other: the rigid grasp holds no more force in this pose
            if ended is not None and ended.x > lift.x:
                after = "the sweep then follows X again in the pose that is left, until it locks again (below)"
            elif locked[-1] == result.n - 1:
                after = "the sweep ends there"
            else:
                after = f"the sweep then follows X again in the pose that is left, to X = {result.x[-1] / MM:.4f} mm"
            notes.append(f"at F = {top:.4g} N the {lift.contact} phalanx's contact force reaches zero and it lifts "
                         f"off; {after}")
    if ended is not None and f_max is not None:
        notes.append(f"rigid object: the grasp locks at X = {ended.x / MM:.4f} mm with F = {ended.force:.4g} N, "
                     f"above --f-max-n {f_max:g} N; the sweep ends there, before its rows reach it: the last row is at X = "
                     f"{result.x[-1] / MM:.4f} mm (raise --f-max-n to continue in force)")
    # the events at and after that lock have no rows whatever the grid (said above); those before it may
    hidden = [e for e in unshown_events(result) if ended is None or e.x < ended.x - EVENT_ROW_ATOL]
    if hidden:
        both = fingers_differ(result)
        words = {EventKind.TOUCH: "touch", EventKind.LIFT_OFF: "lift-off", EventKind.LOCK: "lock"}
        what = []
        for e in hidden:
            part = "" if e.contact == ALL_CONTACTS else f"{e.contact} "
            who = f"{FINGER_NAMES[e.finger]} finger's " if both else ""
            text = f"the {who}{part}{words[e.kind]} at X = {e.x / MM:.4f} mm"
            if (both or e.finger == "r") and text not in what:
                what.append(text)
        listed = what[0] if len(what) == 1 else ", ".join(what[:-1]) + " or " + what[-1]
        notes.append(f"the grid is too coarse to show every event: no row shows the state after {listed} "
                     f"(the rows are {x_max_mm / (steps - 1):.4g} mm "
                     f"apart{', and end before the lock' if ended is not None else ''}), so the CSV does not show "
                     f"{'that pose' if len(what) == 1 else 'those poses'}; raise --steps to see "
                     f"{'it' if len(what) == 1 else 'them'}")
    touched = (np.any(result.finger_pose > Pose.NO_CONTACT)
               or any(e.kind == EventKind.TOUCH for e, _ in reported_events(result)))
    if disk is not None and not touched:
        stroke_mm = design.slider.stroke / MM
        why = (f"raise --x-max-mm, up to the {stroke_mm:g} mm stroke" if x_max_mm < stroke_mm
               else "too small for this stroke")
        notes.append(f"the disk is not touched for X <= {x_max_mm:g} mm ({why})")
    if f_max is not None:
        excess = force_limit_excess(result, f_max)
        if excess is not None and not (result.x.size < steps and excess.x >= result.x[-1]):
            # (a sweep that ended at a lock above --f-max-n has said so in its note)
            why = ("" if excess.after_lift_off is None else
                   f" after the {excess.after_lift_off.contact} phalanx lifts off")
            warnings.append(
                f"the actuator force exceeds --f-max-n {f_max:g} N{why} from X = {excess.x / MM:.4f} mm, up to "
                f"{excess.peak_force:.4g} N at X = {excess.peak_x / MM:.4f} mm: an actuator limited to {f_max:g} N "
                f"stops at X = {excess.x / MM:.4f} mm; the rows beyond need more force (the sweep is solved in X)")
    if result.stopped:
        warnings.append(f"the sweep stops at X = {result.x[-1] / MM:.4f} mm, before --x-max-mm {x_max_mm:g}: "
                        f"{result.stopped}; the CSV holds the rows up to there")
    neg = negative_stiffness(result)
    if neg is not None:
        spans = ", ".join(f"{a / MM:.4f} to {b / MM:.4f} mm" for a, b in neg.x_ranges)
        warnings.append(
            f"the drive stiffness dF/dX is negative for X = {spans} (down to {neg.min_stiffness:.4g} N/m): a "
            f"force-controlled (current-driven) actuator cannot hold the gripper there; raising the force past "
            f"{neg.fold_force:.4g} N at X = {neg.fold_x / MM:.4f} mm it snaps through (the object may be ejected); "
            f"those rows hold only under position control")
    for body, x_first, depth in link_intrusions(result):
        warnings.append(f"link {body} passes through the disk (by up to {depth / MM:.3g} mm, first at "
                        f"X = {x_first / MM:.4g} mm): only the phalanx surfaces are modelled as touching it")
    return notes, warnings
