"""``sensgrip grasp --twin ...``: the grasp controller in closed loop on the twin, and its report.

::

    sensgrip grasp --twin --diameter-mm 92 --force-n 2 [--speed-mm-s 2] [--seed N] [--design nylon]
        [--disk-stiffness-n-per-m K] [--calibration FILE] [--log OUT] [--json]

Without ``--calibration`` the stage is first calibrated on the same twin (Experiment 1, about
2 s), as a rig would be.  ``--log`` writes the closed-loop run (measured channels and the twin's
ground truth) in any log format.  Only the twin is available as a plant here; a hardware target
is issue 10, section 3.

The monitor's contact level is the design's (:func:`sensgrip.estimation.levels.design_contact_levels`:
400 N/m for the nylon gripper, the thesis's; ~985 N/m for the steel preset) and is printed.  A
run that times out says why (``stop_reason``: the current at its limit since when and where, the
end of travel, or the timeout), and a run that never held its target prints what F^ was last
estimated instead of a force.

Exit codes (:data:`EXIT_CODES`): 0 an object was detected (its report printed; a target force the
current limit could not reach says "NOT reached" in it), :data:`EXIT_NO_OBJECT` = 3 no object was
confirmed (the grasp closed to the current limit or its end and released, or every onset was
retracted by the controller's contact check; also a grasp that closed to the current limit with
nothing confirmed and then timed out, ``stop_reason`` ``current_limit``: that no object was found
is what the run found), :data:`EXIT_TIMED_OUT` = 4 the run timed out otherwise (``stop_reason``
says where); 2 bad input, as every command.  The report is printed in every case,
so a robot script reads the code and the JSON.  Before, every run exited 0 (user report F12).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import click
import numpy as np

from sensgrip.cli._common import OUTPUT_PATH, check_outputs
from sensgrip.errors import InputError
from sensgrip.io.formats import WRITERS
from sensgrip.units import MM

__all__ = ["EXIT_CODES", "EXIT_NO_OBJECT", "EXIT_TIMED_OUT", "grasp"]

#: exit code of a run that confirmed no object (module notes)
EXIT_NO_OBJECT = 3
#: exit code of a run that timed out (module notes)
EXIT_TIMED_OUT = 4
#: what each exit code of ``sensgrip grasp`` means
EXIT_CODES = {0: "object detected", 2: "bad input", EXIT_NO_OBJECT: "no object confirmed",
              EXIT_TIMED_OUT: "timed out"}


def _exit_code(report: Any) -> int:
    """The run's exit code (module notes)."""
    if not report.detected and report.stop_reason == "current_limit":
        # closed to the current limit with nothing confirmed: no object, whether the release finished in time or
        # not (a robot script acts on "no object"; timed_out and the notes say the rest)
        return EXIT_NO_OBJECT
    if report.timed_out:
        return EXIT_TIMED_OUT
    return 0 if report.detected else EXIT_NO_OBJECT

def _mm(value: float | None) -> str:
    return "-" if value is None else f"{value / MM:.3f} mm"


def _force_line(report: Any) -> str:
    """The report's force line; never a NaN: a grasp that did not reach its hold says why and what was last estimated."""
    target = f"target {report.force_target:.3f} N"
    if report.force is not None:
        sigma = "" if report.force_sigma is None else f" +- {report.force_sigma:.3f} N"
        return (f"force           : {report.force:.3f} N{sigma} "
                f"({target}{'' if report.force_reached else ', NOT reached'})")
    why = "no contact confirmed" if not report.detected else "the hold was not reached"
    if report.last_force is None:
        last = "no force estimated"
    else:
        sigma = "" if report.last_force_sigma is None else f" +- {report.last_force_sigma:.3f} N"
        # a grasp released at the current limit ends open: its last F^ is the open rest's, and the
        # note gives what the limit held
        after = ", after the release at the current limit" if (report.stop_reason == "current_limit"
                                                                and not report.timed_out) else ""
        last = f"last estimate {report.last_force:.3f} N{sigma}{after}"
    return f"force           : not regulated: {why} ({last}; {target}, NOT reached)"


def _check_reachable(settings: Any, calibration: Any, stroke: float) -> None:
    """Refuse a speed or force the stage cannot produce, rather than run and report a miss.

    Speed: the controller ramps to the closing speed over ``accel_time``; a speed at which the
    ramp alone crosses the stroke (``stroke / accel_time``, 20 mm/s for 10 mm and 0.5 s) never
    closes at that speed.  Force: the calibration's F^ at the current limit ``max_current``,
    the largest over the stroke (eq 19), is the most the actuator gives.
    """
    from sensgrip.estimation.force import estimate_actuator_force

    top_speed = stroke / settings.accel_time if settings.accel_time > 0 else math.inf
    if settings.speed > top_speed:
        raise InputError(f"--speed-mm-s {settings.speed / MM:g}: above {top_speed / MM:g} mm/s, where the "
                         f"{settings.accel_time:g} s speed ramp alone would cross the {stroke / MM:g} mm stroke")
    x = np.linspace(0.0, stroke, 101)
    top_force = float(np.max(estimate_actuator_force(calibration.params, np.full_like(x, settings.max_current), x)))
    if settings.force > top_force:
        raise InputError(f"--force-n {settings.force:g}: above {top_force:.3g} N, the most the calibrated actuator "
                         f"gives at its {settings.max_current:g} A current limit over the stroke")


def _calibration_rig_note(calibration: Any, calibration_path: Path, seed: int) -> str | None:
    """A note when ``--calibration`` was made on another twin rig than the one this grasp runs on.

    The calibration file names its source log and that log's SHA-256; when that very file is found
    (its path as recorded, then beside the calibration file) and is a twin log, its metadata's seed is
    the rig the calibration belongs to.  Another seed's rig has other stage gains and guide stiffness,
    and its F^ on this rig can read a contact mid-air (user7 report 3).  Nothing is said when the
    source cannot be found or verified: a lab calibration has no twin seed.
    """
    from sensgrip.errors import SensgripError
    from sensgrip.estimation.calibration_file import file_sha256
    from sensgrip.io import read_log

    recorded, digest = calibration.source_path, calibration.source_sha256
    if not recorded or not digest:
        return None
    source = Path(recorded)
    for path in ([source] if source.is_absolute() else [source, calibration_path.parent / source]):
        try:
            if path.is_file() and file_sha256(path) == digest:
                made = read_log(path).metadata.get("seed")
                break
        except (OSError, SensgripError):
            return None
    else:
        return None
    if isinstance(made, bool) or not isinstance(made, int) or made == seed:
        return None
    return (f"--calibration {calibration_path} was made on {path}, a log of twin seed {made}, and this grasp runs "
            f"twin seed {seed}: another rig's calibration (give --seed {made}, or calibrate on this twin)")


@click.command("grasp")
@click.option("--twin", is_flag=True, help="Run on the digital twin (the only plant available here).")
@click.option("--diameter-mm", "diameter_mm", default=92.0, show_default=True, type=float,
              help="Disk diameter [mm] (the twin's object).")
@click.option("--force-n", "force_n", required=True, type=float, help="Target actuator force [N].")
@click.option("--speed-mm-s", "speed_mm_s", default=2.0, show_default=True, type=float,
              help="Closing speed [mm/s].")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Seed of the twin.")
@click.option("--design", default="nylon", show_default=True, metavar="NAME|FILE", help="Gripper design.")
@click.option("--disk-stiffness-n-per-m", "disk_stiffness", default=None, type=float,
              help="Contact stiffness of the disk [N/m] (a compliant object; default the twin's 3e4 N/m).")
@click.option("--calibration", "calibration_path", default=None, type=click.Path(exists=True, dir_okay=False,
              path_type=Path), help="Force calibration file (default: calibrate on the twin first).")
@click.option("--log", "log_path", default=None, type=OUTPUT_PATH,
              help="Write the closed-loop run to this log file (.csv, .mat, .npz, .mcap).")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def grasp(twin: bool, diameter_mm: float, force_n: float, speed_mm_s: float, seed: int, design: str,
          disk_stiffness: float | None, calibration_path: Path | None, log_path: Path | None, as_json: bool) -> None:
    """Close at a set speed until contact, hold a force, release; print what was grasped."""
    if not twin:
        raise click.UsageError("only --twin is available: a hardware plant is not built yet (issue 10, section 3)")
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.calibration_file import calibrate_log, read_calibration
    from sensgrip.experiments import Calibration, run
    from sensgrip.io import write_log
    from sensgrip.mechanics import GripperModel
    from sensgrip.online import Monitor
    from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
    from sensgrip.twin.imperfections import Imperfections
    from sensgrip.twin.stepper import StepTwin

    check_outputs({"--log": (log_path, WRITERS)}, inputs={"--calibration": calibration_path, "--design": design})
    if not (math.isfinite(diameter_mm) and diameter_mm > 0):
        raise InputError(f"--diameter-mm must be a positive number of millimetres, got {diameter_mm!r}")
    imperfections = Imperfections()
    if disk_stiffness is not None:
        imperfections = dataclasses.replace(imperfections, disk_stiffness=disk_stiffness)
    # the settings' own checks name their fields (GraspSettings: force): the CLI names its options
    for option, value in (("--force-n", force_n), ("--speed-mm-s", speed_mm_s)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{option} must be a positive number, got {value!r}")
    settings = GraspSettings(force=force_n, speed=speed_mm_s * MM)
    backend = TwinBackend(design=design, imperfections=imperfections)
    if calibration_path is None:
        calibration = calibrate_log(run(Calibration(), backend, seed=seed))
    else:
        calibration = read_calibration(calibration_path)
    config = backend.config
    _check_reachable(settings, calibration, config.design.slider.stroke)
    plant = StepTwin(config, diameter_mm * MM, seed=seed, initial_current=settings.open_current)
    monitor = Monitor(grasp_monitor_config(calibration, GripperModel(config.design)))
    report = run_grasp(plant, monitor, settings)
    note = None if calibration_path is None else _calibration_rig_note(calibration, calibration_path, seed)
    if note is not None:
        report = dataclasses.replace(report, notes=(note, *report.notes))
    if log_path is not None:
        write_log(plant.log(), log_path)
    if as_json:
        click.echo(json.dumps(report.to_dict(), indent=2))
        raise click.exceptions.Exit(_exit_code(report))
    lines = [
        f"object detected : {'yes' if report.detected else 'no'}",
        f"diameter        : {_mm(report.diameter)} +- {_mm(report.diameter_sigma)} (1 sigma)",
        f"pose at hold    : {report.pose}",
        _force_line(report),
    ]
    cf = report.contact_forces
    if cf:
        lines.append(f"contact forces  : proximal {cf['proximal']:.3f} +- {cf['proximal_sigma']:.3f} N, "
                     f"distal {cf['distal']:.3f} +- {cf['distal_sigma']:.3f} N (one finger of the symmetric "
                     f"model: each finger F^ / 2, a rigid disk; the sigma holds F^ and the diameter only, not "
                     f"a finger asymmetry or the object's compliance)")
    if report.onset_t is not None:
        lines.append(f"contact onset   : t = {report.onset_t:.3f} s at X = {_mm(report.onset_x)}, "
                     f"confirmed at t = {report.confirm_t:.3f} s")
    lines += [f"slip            : t = {e.t:.3f} s at X = {_mm(e.x)}: {e.detail}" for e in report.slips]
    if report.lift_off_t is not None:
        lines.append(f"lift-off        : t = {report.lift_off_t:.3f} s")
    if report.contact_level is not None:
        lines.append(f"contact level   : {report.contact_level:.0f} N/m (drive stiffness; the design's)")
    stop = (f" (TIMED OUT: {report.stop_reason.replace('_', ' ')})" if report.timed_out else
            " (STOPPED: current limit, released)" if report.stop_reason == "current_limit" else "")
    lines.append(f"samples         : {report.samples}{stop}")
    lines += [f"fault           : {e.kind.value} at t = {e.t:.3f} s: {e.detail}" for e in report.faults]
    lines += [f"note            : {n}" for n in report.notes]
    click.echo("\n".join(lines))
    raise click.exceptions.Exit(_exit_code(report))
