"""``sensgrip calibrate``, ``sensgrip analyze``, ``sensgrip fit-size``: the estimation chain from a log.

Thin: parse, call :mod:`sensgrip.estimation`, print.  Every output path is checked before the
log is read, and every output file is written whole or not at all (:mod:`sensgrip.io._atomic`)
and only after the analysis succeeded, so a failed run leaves no file behind.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import dataclasses
from typing import Any

import click

from sensgrip.cli._common import OUTPUT_PATH, check_outputs, commit_outputs, figure_png
from sensgrip.cli._common import CHANNELS, read_log, use_channels  # read_log applies --channels
from sensgrip.cli._common import diameters_mm as parse_diameters_mm
from sensgrip.errors import InputError, LogFormatError
from sensgrip.estimation.analyze import AnalysisResult, analyze
from sensgrip.estimation.calibration import OFFSET_CHOICES
from sensgrip.estimation.calibration_file import (
    GAIN_MODELS,
    PERIOD_MIN_STROKE,
    RAW_SAMPLE_CHOICES,
    calibrate_log,
    current_noise_from_log,
    dynamics_from_chirp,
    file_sha256,
    read_calibration,
    write_calibration,
)
from sensgrip.estimation.force import ENCODER_COUNT_RANGE, GIVEN_RUN_TERM, PARAMETER_NAMES, ForceCalibration
from sensgrip.estimation.gain_error import GainErrorFit
from sensgrip.estimation.pose import Pose
from sensgrip.estimation.session import OPEN_MARGIN, GraspAnalysis
from sensgrip.io.log import Log
from sensgrip.units import MM, UM

__all__ = ["analyze_cmd", "calibrate", "fit_size", "analysis_summary", "calibration_summary", "session_summary"]

_UNITS = {"a": "N/(A m^2)", "b": "N/(A m)", "c": "N/A", "k": "N/m", "x0": "m"}


def _num(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def calibration_summary(cal: ForceCalibration) -> dict[str, Any]:
    """JSON-ready summary of a calibration: ``params`` (SI values and std devs of a, b, c, K, X0) etc."""
    se = dict(zip(cal.parameter_names, cal.standard_errors, strict=True))
    p = cal.params
    params = {name: {"value": float(getattr(p, name)), "std": float(se[name]), "unit": _UNITS[name]}
              for name in PARAMETER_NAMES}
    params["K"] = params.pop("k")
    # X0 is set, not fitted (5.5.5: X0 = 0 in the unloaded vertical rest): its std is 0
    params["X0"] = {"value": float(p.x0), "std": 0.0, "unit": "m", "fitted": False}
    if cal.fit_offset:
        params["offset"] = {"value": float(p.offset), "std": float(se["offset"]), "unit": "N"}
    return {
        "stage": cal.stage,
        "source": {"path": cal.source_path, "sha256": cal.source_sha256},
        "current_channel": cal.current_channel,
        "n_samples": cal.n_samples,
        "params": params,
        "residual_std_n": cal.residual_std,
        "residual_band_n": cal.residual_band,
        "residual_band_kind": "leave-one-row-out" if cal.gain_error is not None else "in-sample",
        "residual_band_eq20_n": _num(cal.residual_band_eq20),
        "current_rel_uncertainty": cal.current_rel_uncertainty,
        "run_repeatability_std_n": cal.run_repeatability_std,
        "run_repeatability_source": _run_source_summary(cal),
        # the current reading's per-sample noise in the band (0 for a commanded current or not measured)
        "current_noise_std_a": cal.current_noise_std,
        "current_noise_source": cal.current_noise_source,
        # the position reading's count: its quantisation noise sets the unresolved motion's noise floor
        "encoder_count_m": cal.encoder_count,
        "encoder_count_source": cal.encoder_count_source,
        "gain_model": cal.gain_model,
        "gain_error": None if cal.gain_error is None else {
            "rho": cal.gain_error.rho, "length_scale_a": cal.gain_error.length_scale,
            "white_std_n": cal.gain_error.white_std, "current_noise_n_per_a": cal.gain_error.current_noise,
            "location_passes": list(cal.gain_error.location_passes),
            "dropped_rounds": list(cal.gain_error.dropped_rounds),
            "encoder_periods_m": list(cal.gain_error.encoder_periods),
            # how --encoder-periods-from chose them (empty when the periods were given): the lines two strokes
            # confirmed, then each candidate's likelihood test (gain null: its fit failed)
            "encoder_lines": {
                "base_m": list(cal.gain_error.line_base),
                "tests": [{"period_m": t.period, "step": t.step, "gain": _num(t.gain), "threshold": t.threshold,
                           "accepted": t.accepted} for t in cal.gain_error.line_tests],
            },
        },
        "offset_choice": None if cal.offset_choice is None else {
            "mode": cal.offset_choice.mode, "fitted": cal.offset_choice.fitted, "z": cal.offset_choice.z,
            "p_value": cal.offset_choice.p_value, "level": cal.offset_choice.level,
            "reference": cal.offset_choice.reference or None,
        },
        "dynamics": None if cal.dynamics is None else {
            "moving_mass_kg": cal.dynamics.moving_mass, "damping_n_s_per_m": cal.dynamics.damping,
            "rel_uncertainty": cal.dynamics.rel_uncertainty, "source": cal.dynamics.source,
            "delay_s": cal.dynamics.delay, "delay_std_s": cal.dynamics.delay_std,
            "delay_source": cal.dynamics.delay_source,
        },
    }


def _run_source_summary(cal: ForceCalibration) -> dict[str, Any]:
    """JSON-ready origin of the run-repeatability term (format 7's [run_repeatability])."""
    rs = cal.run_repeatability_origin
    out: dict[str, Any] = {"kind": rs.kind, "label": rs.label}
    if rs.kind == "measured":
        out.update(path=rs.path, sha256=rs.sha256, n_runs=rs.n_runs, n_samples=rs.n_samples, dof=rs.dof,
                   upper_95_n=rs.upper_95, resolved=rs.resolved, summary=rs.summary)
    return out


def _measured_run_term(path: Path, cal: ForceCalibration) -> ForceCalibration:
    """The calibration with its run-repeatability term measured from the repeatability log at ``path``."""
    from sensgrip.experiments import split_runs  # the CLI may reach the experiments layer
    from sensgrip.errors import LogFormatError
    from sensgrip.estimation.run_repeatability import run_repeatability_from_runs, runs_from_pauses

    log = read_log(path)
    try:
        runs = split_runs(log)
    except LogFormatError:
        # a lab log has no metadata 'runs': its runs are the stretches between the pauses
        try:
            runs = runs_from_pauses(log)
        except InputError as exc:
            raise InputError(f"--repeatability-from {path}: not a repeatability log (no metadata 'runs' listing each "
                             f"run's start, as `sensgrip twin repeatability` writes): {exc}") from None
    try:
        measured = run_repeatability_from_runs(runs, cal)
    except InputError as exc:
        raise InputError(f"--repeatability-from {path}: {exc}") from None
    return dataclasses.replace(cal, run_repeatability_std=measured.term,
                               run_repeatability_source=measured.source(str(path), file_sha256(path)))


def _encoder_lines_line(g: GainErrorFit) -> str:
    """One line: the encoder periods the kriging fit correlates, and why each was taken."""
    accepted = {t.period: t for t in g.line_tests if t.accepted}

    def why(period: float) -> str:
        if period in accepted:
            t = accepted[period]
            return f" (rows' likelihood +{t.gain:.1f} > {t.threshold:.2f})"
        return " (two strokes)" if period in g.line_base else ""

    refused = sum(not t.accepted for t in g.line_tests)
    tail = f"; {refused} candidate test{'s' if refused != 1 else ''} refused" if g.line_tests else ""
    return "encoder lines: " + ", ".join(f"{p / MM:.4g} mm{why(p)}" for p in g.encoder_periods) + tail


def analysis_summary(result: AnalysisResult) -> dict[str, Any]:
    """JSON-ready summary of an analysis (the keys of ``sensgrip analyze --json``)."""
    # passes / spread_m: how many passes of the path the onset combines, and their onsets' range
    onsets = [{"pose": o.pose.label, "path": o.path.value, "x_act_m": o.x, "t_s": o.t, "uncertainty_m": o.uncertainty,
               "method": o.method, "passes": o.passes, "spread_m": o.spread} for o in result.onsets]
    # width_uncertainty_m: both ends' sigma in quadrature (PoseResult.transition_width), what the forces use
    regions = [{"pose": r.pose.label, "path": r.path.value, "x_start_m": r.x_start, "x_end_m": r.x_end,
                "x_end_uncertainty_m": r.end_uncertainty, "width_m": r.width,
                "width_uncertainty_m": result.pose.transition_width(r.pose, r.path)[1]}
               for r in result.pose.transition_regions]
    d = result.diameter
    forces = result.contact_forces_at_end_of_clamping()
    if forces is not None:
        # whose forces: the leading finger's (first to touch), or the two fingers' mean once both are locked
        forces = {**forces, "finger": "leading"}
    return {
        "contact_detected": bool(result.onsets),
        "contact_onsets": onsets,
        "transition_regions": regions,
        "object_diameter_m": None if d is None else _num(d.diameter),
        "object_diameter_uncertainty_m": None if d is None or d.diameter is None else _num(d.uncertainty),
        "object_diameter_method": None if d is None or d.diameter is None else d.label,
        # the regression's reading beyond its calibration disks (0 inside them; the notes word it); null for the model
        "object_diameter_beyond_calibration_m": None if d is None or d.diameter is None or d.method != "regression"
        else d.beyond_calibration,
        "drive_stiffness_n_per_m": {p.label: _num(v) for p, v in result.stiffness_median.items()},
        "contact_forces_n": forces,
        "relaxation": None if result.relaxation is None else {
            **result.relaxation.to_dict(),
            "offset_at_onset_m": None if result.relaxation_at_onset is None else result.relaxation_at_onset[0],
            "offset_at_onset_uncertainty_m": None if result.relaxation_at_onset is None
            else result.relaxation_at_onset[1]},
        "pose_method": result.pose.method,
        # a stuck encoder found in the log (its stale X filled; sensgrip.estimation.encoder_faults)
        # and readings that jumped away and back (kind "glitch", their mean offset)
        "frozen_readings": [{"kind": f.kind, "t_start_s": f.t_start, "t_stop_s": f.t_stop, "x_act_m": f.position,
                             "jump_m": f.jump, "offset_m": f.offset, "stale_samples": f.frozen_samples,
                             "current_change_a": f.current_change}
                            for f in result.frozen_readings],
        "interval_m": result.interval,
        "n_samples": int(result.t.size),
        "notes": list(result.notes),
    }


@click.command()
@click.argument("log_path", metavar="LOG", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=OUTPUT_PATH, required=True,
              help="Calibration file to write (TOML, SI; .toml).")
@click.option("--stage", default="stage", show_default=True,
              help="Name of the stage the calibration belongs to.  A stage preset's name (the thesis's 'stage') "
                   "holds the fitted K within a factor 2 of the preset's; another name is compared with the "
                   "thesis's stage in a note only.")
@click.option("--current-uncertainty", "rho", type=float, default=None, metavar="REL",
              help="Relative uncertainty of the current reading [-] (default 2/150, the amplifier's gain "
                   "scatter, thesis App. B, for a commanded current; a shunt: 0.005, Table 2).")
@click.option("--gain-model", type=click.Choice(GAIN_MODELS), default="kriging", show_default=True,
              help="kriging: the current reading's gain error as a smooth function of the current, learnt from "
                   "the rows (band: each row predicted from the others); constant: the thesis's eq 20.")
@click.option("--frf", "frf_path", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              metavar="CHIRP_LOG", help="A chirp log of the same stage (`sensgrip twin chirp`): its moving mass and "
                                        "damping are stored, so force estimates become the force on the load.")
@click.option("--encoder-periods-from", "periods_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None, metavar="GRASP_LOG",
              help="A grasp log of the same rig: the encoder's periodic error is found in it and the kriging "
                   "fit correlates the rows' reading errors by their positions (recommended); its raw samples also "
                   "give the encoder's count when LOG holds step averages.")
@click.option("--noise-from", "noise_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None, metavar="RAW_LOG",
              help="A log of raw samples of the same rig's measured current (e.g. a grasp log): the current "
                   "reading's per-sample noise is measured on it and added to the band.  Default: the "
                   "calibration log when it holds raw samples, else --encoder-periods-from's log.  The encoder's "
                   "count is measured on the same raw samples (LOG's, else --encoder-periods-from's, else this one's).")
@click.option("--encoder-count-um", "count_um", type=float, default=None, metavar="UM",
              help="The position reading's count [um] (the encoder's resolution, from its datasheet), stored instead "
                   "of the one measured on raw samples: for a rig whose logs hold step averages only (which keep "
                   "the thesis's 1 um otherwise).  A measured count that differs by more than 10 % is noted.")
@click.option("--run-repeatability-n", "repeat", type=float, default=None, metavar="N",
              help="Run-to-run repeatability of the force at a fixed current, 1 sigma [N], added to every "
                   "estimate's band (default 0.0046 N from the thesis's III.A: +-0.0079 N over 14 runs).")
@click.option("--repeatability-from", "repeat_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None, metavar="REP_LOG",
              help="A repeatability log of the same rig (Experiment 2 repeated, III.A; 1.5 periods, a few runs): the "
                   "run-repeatability term is measured from its runs' contact-free paths (the first run is a "
                   "warm-up) instead of the thesis's default.  Not with --run-repeatability-n.")
@click.option("--fit-offset", "fit_offset", type=click.Choice(OFFSET_CHOICES), default="auto", show_default=True,
              help="Eq 19's constant offset d (a current sensor's zero offset, an X reference other than the "
                   "unloaded rest): auto fits it when the rows reject d = 0 at the 1 % level (the test's z and p "
                   "are recorded); yes always; no never (the thesis's model).")
@click.option("--raw-samples", "raw_samples", type=click.Choice(RAW_SAMPLE_CHOICES), default="auto", show_default=True,
              help="A log of raw samples (every sample of every dwell, as a logger records it): auto reduces it to "
                   "one settled row per (load, current) step when its steps hold many samples (each the mean of the "
                   "step's settled end; a step too short to settle is refused); reduce always; fit fits every "
                   "sample as a row.")
@click.option("--json", "as_json", is_flag=True, help="Print the calibration as JSON.")
@CHANNELS
def calibrate(log_path: Path, out: Path, stage: str, rho: float | None, gain_model: str, frf_path: Path | None,
              periods_path: Path | None, noise_path: Path | None, count_um: float | None, repeat: float | None,
              repeat_path: Path | None, fit_offset: str, raw_samples: str, as_json: bool, channel_map: Any) -> None:
    """Fit the actuator-force model (eq 19/20) to an Experiment 1 log and write the calibration."""
    use_channels(channel_map, log_path, needs="calibrate")  # --channels: every log read below
    low, high = ENCODER_COUNT_RANGE
    if count_um is not None and not (math.isfinite(count_um) and low <= count_um * UM <= high):
        raise InputError(f"--encoder-count-um must be a position reading's count of {low / UM:g} to {high / UM:g} um, "
                         f"got {count_um!r}")
    if repeat is not None and repeat_path is not None:
        raise InputError(f"--run-repeatability-n {repeat!r} and --repeatability-from {repeat_path} both set the "
                         "run-repeatability term; give one")
    check_outputs({"--out": (out, {".toml"})}, inputs={"LOG": log_path, "--frf": frf_path, "--encoder-periods-from": periods_path,
                                                   "--repeatability-from": repeat_path, "--noise-from": noise_path})
    log = read_log(log_path)
    noise_log = None if noise_path is None else _noise_log(noise_path, log)
    kwargs = {} if rho is None else {"current_rel_uncertainty": rho}
    cal = calibrate_log(log, stage=stage, source_path=str(log_path), source_sha256=file_sha256(log_path),
                        gain_model=gain_model, periods_from=None if periods_path is None else read_log(periods_path),
                        fit_offset=fit_offset, noise_from=noise_log, raw_samples=raw_samples, **kwargs)
    if periods_path is not None and not cal.gain_error.encoder_periods:
        # not an error (a rig whose encoder shows no periodic error), but never silent: a wrong log gives this too
        click.echo(f"note: --encoder-periods-from {periods_path}: no periodic reading error found (it needs a stroke "
                   f"of at least {PERIOD_MIN_STROKE / MM:g} mm, e.g. a grasp log of this rig); the rows' errors are "
                   "taken as independent", err=True)
    if frf_path is not None:
        # the chirp read on the current the calibration was fitted on: the delay is that reading's (1 ms commanded)
        dyn = dynamics_from_chirp(read_log(frf_path), cal.params.k, source=str(frf_path), input_channel=cal.current_channel)
        cal = dataclasses.replace(cal, dynamics=dyn)
    if count_um is not None:
        given = count_um * UM
        if cal.encoder_count_source.startswith("measured") and abs(cal.encoder_count / given - 1.0) > 0.1:
            # not refused (a datasheet may know better than a short log), but never silent
            click.echo(f"note: --encoder-count-um {count_um:g}: the reading's count measured on the raw samples is "
                       f"{cal.encoder_count / UM:.4g} um ({cal.encoder_count_source}); the given one is stored", err=True)
        cal = dataclasses.replace(cal, encoder_count=given,
                                  encoder_count_source=f"given: --encoder-count-um {count_um:g} (the encoder's datasheet)")
    if repeat is not None:
        cal = dataclasses.replace(cal, run_repeatability_std=repeat,  # validated by ForceCalibration
                                  run_repeatability_source=GIVEN_RUN_TERM)
    if repeat_path is not None:
        cal = _measured_run_term(repeat_path, cal)  # after --frf: F^ is the band's, dynamics removed
    write_calibration(out, cal)
    summary = calibration_summary(cal)
    # how the rows came from the log (a raw log's reduction) and the fit's remarks
    summary.update(n_raw_samples=cal.n_raw_samples, rows_origin=cal.rows_origin or None, notes=list(cal.notes))
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    p = summary["params"]
    click.echo(f"wrote {out}: stage {stage!r}, {cal.n_samples} rows of {log_path}")
    if cal.rows_origin:
        click.echo(f"  rows: {cal.rows_origin}")
    for note in cal.notes:
        click.echo(f"note: {note}", err=True)
    for name in ("a", "b", "c", "K") + (("offset",) if cal.fit_offset else ()):
        click.echo(f"  {name} = {p[name]['value']:.6g} +- {p[name]['std']:.2g} {p[name]['unit']}")
    if cal.offset_choice is not None:
        click.echo(f"  {cal.offset_choice.summary}")
    if cal.encoder_periods:
        click.echo(f"  {_encoder_lines_line(cal.gain_error)}")
    for note in () if cal.gain_error is None else cal.gain_error.dropped_rounds:
        click.echo(f"note: {note}", err=True)
    kind = summary["residual_band_kind"]
    click.echo(f"  residual: std {cal.residual_std:.4f} N, band +-{cal.residual_band:.4f} N ({kind})")
    click.echo(f"  current noise: {cal.current_noise_std * 1e3:.3g} mA per sample ({cal.current_noise_source})")
    click.echo(f"  encoder count: {cal.encoder_count / UM:.4g} um ({cal.encoder_count_source})")
    origin = cal.run_repeatability_origin
    click.echo(f"  run repeatability: {cal.run_repeatability_std * 1e3:.3g} mN ({origin.label})")
    if origin.kind == "measured":
        click.echo(f"    {origin.summary}")
    if cal.residual_band_eq20 is not None and cal.gain_error is not None:
        click.echo(f"  thesis eq 20 on the same rows: band +-{cal.residual_band_eq20:.4f} N (in-sample)")


#: analyze's text line for each DiameterEstimate.label (the JSON's object_diameter_method keeps the label)
_DIAMETER_READS = {
    "regression": "regression on the calibration disks' touches (the size model's predictor and frame)",
    "model:proximal": "kinetostatic model, at the half-contact onset",
    "model:distal": "kinetostatic model, at the full-contact onset",
}


def _noise_log(path: Path, log: Log) -> Log | None:
    """``--noise-from``'s log, checked here so that its errors name the option (None: not used)."""
    noise_log = read_log(path)
    if "i_vcm_a" not in log.measured_names:
        # a commanded current has no reading noise (calibrate_log's COMMANDED_NOISE_SOURCE): never silent
        click.echo(f"note: --noise-from {path} is not used: LOG's current is the commanded one (i_cmd_a), which "
                   "carries no reading noise", err=True)
        return None
    try:
        current_noise_from_log(noise_log, "i_vcm_a")
    except (InputError, LogFormatError) as exc:
        raise InputError(f"--noise-from {path}: {exc}") from None
    return noise_log


def _load_design(name: str | None) -> Any:
    if name is None:
        return None
    from sensgrip.design.loader import load_design
    from sensgrip.mechanics import GripperModel

    return GripperModel(load_design(name))


@click.command("analyze")
@click.argument("log_path", metavar="LOG", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--calibration", "cal_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              required=True, help="Calibration file from `sensgrip calibrate`.")
@click.option("--stage", default=None, help="Refuse a calibration file of another stage.")
@click.option("--design", "design_name", default=None, metavar="NAME|FILE",
              help="Gripper design (nylon, steel or a .toml): model-based diameter and contact forces.")
@click.option("--size-model", "size_path", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Diameter regression from `sensgrip fit-size` (preferred over the model).")
@click.option("--interval-mm", type=float, default=0.2, show_default=True, help="Drive-stiffness interval [mm].")
@click.option("--method", type=click.Choice(["breakpoint", "threshold"]), default="breakpoint", show_default=True,
              help="Pose method: breakpoints of F(X) (no level) or the thesis's 400 N/m.")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.option("--plot", type=OUTPUT_PATH, default=None,
              help="PNG: F^(X) with the estimated poses, the drive stiffness (eq 21 and local regression) "
                   "with the onsets, and the contact forces when estimated; with --per-grasp, the session: X and "
                   "F^ over time with each grasp and its diameter.")
@click.option("--report", "report", type=OUTPUT_PATH, default=None,
              help="HTML: one self-contained page of the results with their 1-sigma, the onsets, the notes, the "
                   "figure and where every input came from (SHA-256 of the log and the calibration).")
@click.option("--per-grasp", "per_grasp", is_flag=True,
              help="Cut the log into grasps (a clamping pass from the open gripper to the next) and analyse each on "
                   "its own: a robot's session log of different objects.  Without it, the passes are read as "
                   "repeated grasps of one object.")
@click.option("--open-margin-mm", "open_margin_mm", type=float, default=None,
              help=f"With --per-grasp: a grasp starts where the slider turns to close within this of the log's "
                   f"most open X [mm] (default {OPEN_MARGIN / MM:g}); a smaller reversal (a re-grasp in contact) "
                   "stays inside its grasp.")
@CHANNELS
def analyze_cmd(log_path: Path, cal_path: Path, stage: str | None, design_name: str | None, size_path: Path | None,
                interval_mm: float, method: str, as_json: bool, plot: Path | None, report: Path | None,
                per_grasp: bool, open_margin_mm: float | None, channel_map: Any) -> None:
    """Force, drive stiffness, pose, contact onsets, diameter and contact forces of a log."""
    use_channels(channel_map, log_path)  # --channels: every log read below
    check_outputs({"--plot": (plot, {".png"}), "--report": (report, {".html"})},
                  inputs={"LOG": log_path, "--calibration": cal_path, "--size-model": size_path, "--design": design_name})
    if not (math.isfinite(interval_mm) and interval_mm > 0):
        raise InputError(f"--interval-mm must be a positive number of millimetres, got {interval_mm}")
    if open_margin_mm is None:
        open_margin_mm = OPEN_MARGIN / MM
    elif not per_grasp:
        raise InputError("--open-margin-mm is used only with --per-grasp (where a session log is cut into grasps)")
    if not (math.isfinite(open_margin_mm) and open_margin_mm > 0):
        raise InputError(f"--open-margin-mm must be a positive number of millimetres, got {open_margin_mm}")
    cal = read_calibration(cal_path, stage=stage)
    size_model = None
    if size_path is not None:
        from sensgrip.estimation.size import read_size_model

        size_model = read_size_model(size_path)
    # the inputs' SHA-256 only for a report: hashing a long log costs seconds that a plain analysis need not pay
    provenance = None if report is None else _provenance(log_path, cal_path, cal, design_name, size_path, interval_mm,
                                                         method, open_margin_mm if per_grasp else None)
    if per_grasp:
        _analyze_grasps(read_log(log_path), log_path.name, cal, _load_design(design_name), size_model,
                        interval_mm * MM, method, open_margin_mm * MM, as_json, plot, report, provenance)
        return
    result = analyze(read_log(log_path), cal, design=_load_design(design_name), size_model=size_model,
                     interval=interval_mm * MM, method=method)
    summary = analysis_summary(result)
    outputs: dict[Path, bytes] = {}
    page = None
    if plot is not None or report is not None:
        from sensgrip.plots.estimation import plot_analysis

        page = figure_png(plot_analysis(result, title=log_path.name)["figure"], dpi=110)
    if plot is not None:
        outputs[plot] = page
    if report is not None:
        from sensgrip.report.analysis import ANALYSIS_FIGURE_CAPTION, analysis_report
        from sensgrip.report.html import EmbeddedFigure

        fig = EmbeddedFigure("analysis", page, f"{log_path.name}: {ANALYSIS_FIGURE_CAPTION}", "analysis figure")
        outputs[report] = analysis_report(summary, title=f"sensgrip analyze: {log_path.name}", figure=fig,
                                          provenance=provenance).encode()
    if outputs:
        commit_outputs(outputs)  # every output written only now, whole, together
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    _echo_analysis(result, summary)


def _provenance(log_path: Path, cal_path: Path, cal: ForceCalibration, design_name: str | None,
                size_path: Path | None, interval_mm: float, method: str, open_margin_mm: float | None) -> dict[str, Any]:
    """Where a report's numbers came from: the inputs with their SHA-256 and the options."""
    import datetime

    from sensgrip import __version__

    out: dict[str, Any] = {
        "log": f"{log_path} (SHA-256 {file_sha256(log_path)})",
        "calibration": f"{cal_path} (SHA-256 {file_sha256(cal_path)}): stage {cal.stage!r}, fitted on "
                       f"{cal.current_channel}, {'with' if cal.dynamics is not None else 'without'} stage dynamics",
        "design": design_name or "none (no model-based diameter or contact forces)",
        "size model": "none" if size_path is None else f"{size_path} (SHA-256 {file_sha256(size_path)})",
        "stiffness interval": f"{interval_mm:g} mm",
        "pose method": method,
    }
    if open_margin_mm is not None:
        out["grasps cut at"] = f"turns within {open_margin_mm:g} mm of the open end (--per-grasp)"
    out["sensgrip"] = __version__
    out["written"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return out


def _echo_analysis(result: AnalysisResult, summary: dict[str, Any], indent: str = "") -> None:
    """``analyze``'s text output of one analysis, each line after ``indent``."""
    def echo(line: str) -> None:
        click.echo(indent + line)

    if not result.onsets:
        echo("no contact detected")
    for o in result.onsets:
        echo(f"{o.path.value:9s} {o.pose.label:12s} X = {o.x / MM:.4f} +- {o.uncertainty / MM:.4f} mm "
             f"at t = {o.t:.3f} s")
    for r in result.pose.transition_regions:
        region = "I" if r.pose == Pose.HALF_CONTACT else "II"
        echo(f"transition region {region} ({r.path.value}): {r.x_start / MM:.3f} to {r.x_end / MM:.3f} mm "
             f"({r.width / MM:.3f} mm)")
    stiff = ", ".join(f"{p.label} {v:.0f}" for p, v in result.stiffness_median.items() if v is not None)
    echo(f"drive stiffness (median): {stiff} N/m" if stiff else
         "drive stiffness: not estimated (no monotonic pass spans two intervals)")
    d = result.diameter
    if d is not None and d.diameter is not None:
        read = _DIAMETER_READS.get(d.label, d.label)
        echo(f"object diameter: {d.diameter / MM:.3f} +- {(d.uncertainty or 0.0) / MM:.3f} mm ({read})")
        if result.relaxation is not None and result.relaxation_at_onset is not None:
            s, s_sigma = result.relaxation_at_onset
            # the full-contact onset carries only the locked frame's share of this offset (analyze's notes)
            # a regression reads it only in the relaxed frame (analyze computes it for no other size model)
            removed = ("removed first" if d.label in ("model:proximal", "regression") else
                       "(the full-contact onset is corrected by the share of it the locked grasp follows)")
            echo(f"  hinge relaxation at the half-contact onset: {s / MM:+.3f} +- {s_sigma / MM:.3f} mm "
                 f"{removed}; beta {result.relaxation.fraction:.3f}, tau {result.relaxation.time_constant:.2g} "
                 "s, fitted to the free path")
    forces = summary["contact_forces_n"]
    if forces is not None:
        # one finger's: the leading one (first to touch; the other lags by transition region I), or the two
        # fingers' mean once both are locked (sensgrip.estimation.contact_forces module notes)
        echo(f"contact forces at the end of clamping, leading finger: proximal {forces['proximal']:.3f} +- "
             f"{forces['proximal_sigma']:.3f} N, distal {forces['distal']:.3f} +- {forces['distal_sigma']:.3f} N")
    for note in result.notes:
        echo(f"note: {note}")


def session_summary(grasps: tuple[GraspAnalysis, ...], notes: tuple[str, ...], open_margin: float) -> dict[str, Any]:
    """JSON-ready summary of a session's grasps (``sensgrip analyze --per-grasp --json``): each grasp's span
    and either ``analyze --json``'s keys or its ``error``."""
    out = []
    for g in grasps:
        span = g.span
        entry: dict[str, Any] = {"grasp": span.index, "t_start_s": span.t_start, "t_stop_s": span.t_stop,
                                 "first_sample": span.start, "opens_from_m": span.opens_from, "error": g.error}
        if g.result is not None:
            entry.update(analysis_summary(g.result))
        else:
            entry["n_samples"] = span.n_samples
        out.append(entry)
    return {"per_grasp": True, "n_grasps": len(out), "open_margin_m": open_margin, "session_notes": list(notes),
            "grasps": out}


def _analyze_grasps(log: Log, name: str, cal: ForceCalibration, design: Any, size_model: Any, interval: float,
                    method: str, open_margin: float, as_json: bool, plot: Path | None, report: Path | None,
                    provenance: dict[str, Any] | None) -> None:
    """``analyze --per-grasp``: each grasp of a session log on its own (sensgrip.estimation.session)."""
    import sys

    from sensgrip.cli._common import stderr_is_terminal
    from sensgrip.estimation.session import analyze_grasps

    bar: Any = None

    def progress(done: int, total: int) -> None:
        # a long session (a robot's day) takes seconds per grasp: a bar counting grasps, once their number is known
        nonlocal bar
        if bar is None:
            bar = click.progressbar(length=total, label="analyze grasps", file=sys.stderr)
            bar.__enter__()
        bar.update(done - bar.pos)

    try:
        grasps, notes = analyze_grasps(log, cal, design=design, size_model=size_model, interval=interval,
                                       method=method, open_margin=open_margin,
                                       progress=progress if stderr_is_terminal() else None)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    summary = session_summary(grasps, notes, open_margin)
    outputs: dict[Path, bytes] = {}
    overview = None
    if plot is not None or report is not None:
        from sensgrip.plots.estimation import plot_session

        overview = figure_png(plot_session(grasps, title=name)["figure"], dpi=110)
    if plot is not None:
        outputs[plot] = overview
    if report is not None:
        from sensgrip.plots.estimation import plot_analysis
        from sensgrip.report.analysis import ANALYSIS_FIGURE_CAPTION, MAX_GRASP_FIGURES, session_report
        from sensgrip.report.html import EmbeddedFigure

        pages = {g.span.index: EmbeddedFigure(f"grasp-{g.span.index}",
                                              figure_png(plot_analysis(g.result, title=f"{name}, grasp {g.span.index}")
                                                         ["figure"], dpi=90),
                                              f"grasp {g.span.index}: {ANALYSIS_FIGURE_CAPTION}", f"grasp {g.span.index} figure")
                 for g in grasps[:MAX_GRASP_FIGURES] if g.result is not None}
        outputs[report] = session_report(summary, title=f"sensgrip analyze --per-grasp: {name}",
                                         overview=EmbeddedFigure("session", overview, f"{name}: X and F\u0302 over time, "
                                                                 "each grasp and its diameter", "session figure"),
                                         grasp_figures=pages, provenance=provenance).encode()
    if outputs:
        commit_outputs(outputs)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(f"{len(grasps)} grasp(s) in {name}")
    for note in notes:
        click.echo(f"note: {note}")
    for g, entry in zip(grasps, summary["grasps"]):
        span = g.span
        click.echo(f"grasp {span.index}: t = {span.t_start:.3f} to {span.t_stop:.3f} s ({span.n_samples} samples)")
        if g.result is None:
            click.echo(f"  not analysed: {g.error}")
        else:
            _echo_analysis(g.result, entry, indent="  ")


@click.command("fit-size")
@click.argument("log_paths", metavar="LOG...", nargs=-1, required=True,
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--diameters-mm", required=True, help="Comma-separated disk diameters [mm], one per LOG.")
@click.option("--calibration", "cal_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              required=True, help="Calibration file from `sensgrip calibrate`.")
@click.option("--out", type=OUTPUT_PATH, required=True, help="Size file (TOML, SI; .toml).")
@click.option("--design", "design_name", default="nylon", show_default=True, help="Design the disks were gripped by.")
@click.option("--basis", type=click.Choice(["polynomial", "model"]), default="polynomial", show_default=True,
              help="polynomial: the thesis's straight line in the onset; model: the design's inverse at an "
                   "affine map of the onset, d = D_model(a0 + a1 X), which follows the model's curve beyond "
                   "the calibration disks.")
@click.option("--predictor", type=click.Choice(["first-onset", "finger-mean"]), default="first-onset",
              show_default=True,
              help="first-onset: the first finger's touch (the thesis's); finger-mean: the mean of both fingers' "
                   "touches (transition region I's start and end), which cancels the disk's lateral placement "
                   "(every LOG must then show both touches).")
@click.option("--frame", type=click.Choice(["reading", "relaxed"]), default="reading", show_default=True,
              help="reading: the touches as the encoder read them (the thesis's); relaxed: each touch less the "
                   "hinges' relaxation offset the free path's fit on --design gives there, so that grasps made "
                   "otherwise than the calibration disks' (another speed, rest or history) read the same disk "
                   "alike; analyze then needs --design, and the streaming monitor cannot read it.")
@click.option("--json", "as_json", is_flag=True,
              help="Print the fit as JSON: what the size file holds (coefficients with their units, covariance, "
                   "residual and intrinsic std; per disk diameter_m and the predictor value fitted, predictor_x_m "
                   "and predictor_sigma_m) and per disk the touches read (first_touch_x_m, second_touch_x_m).")
@CHANNELS
def fit_size(log_paths: tuple[Path, ...], diameters_mm: str, cal_path: Path, out: Path, design_name: str,
             basis: str, predictor: str, frame: str, as_json: bool, channel_map: Any) -> None:
    """Regression of disk diameter on the clamping proximal onset over calibration disks (III.E, Fig. 15)."""
    use_channels(channel_map, log_paths)  # --channels: every log read below
    from sensgrip.estimation.analyze import relaxed_touches
    from sensgrip.estimation.size import fit_size_model, regression_touches, size_model_summary, write_size_model

    check_outputs({"--out": (out, {".toml"})}, inputs={"LOG": list(log_paths), "--calibration": cal_path,
                                                  "--design": design_name})
    diameters = list(parse_diameters_mm("--diameters-mm", diameters_mm))
    if len(diameters) != len(log_paths):
        raise InputError(f"--diameters-mm gives {len(diameters)} diameter(s) for {len(log_paths)} log(s); give one per log")
    cal = read_calibration(cal_path)
    finger = predictor == "finger-mean"
    relaxed = frame == "relaxed"
    gripper = _load_design(design_name) if basis == "model" or relaxed else None
    firsts, seconds = [], []
    for path in log_paths:
        if relaxed:  # the design's free-path relaxation fit, as analyze reads a relaxed model's touches
            first, second = relaxed_touches(analyze(read_log(path), cal, design=gripper))
        else:
            first, second = regression_touches(analyze(read_log(path), cal).pose)
        if first is None:
            raise InputError(f"{path}: no clamping half-contact onset detected; the regression needs one per disk "
                             "(record a clamping pass from the open gripper past the contact, e.g. 1.5 periods)")
        if finger and second is None:
            raise InputError(f"{path}: the second finger's touch (the end of transition region I on the clamping "
                             "path) was not detected; --predictor finger-mean needs both touches on every calibration "
                             "disk (leave this disk out, or use --predictor first-onset)")
        firsts.append(first)
        seconds.append(second)
    xs, sigmas = [x for x, _ in firsts], [s for _, s in firsts]
    model = fit_size_model(xs, diameters, sigmas, design=design_name, source=", ".join(str(p) for p in log_paths),
                           basis=basis, gripper=gripper if basis == "model" else None,
                           predictor=predictor.replace("-", "_"),
                           second_x=[x for x, _ in seconds] if finger else None,
                           second_sigma=[s for _, s in seconds] if finger else None, frame=frame)
    write_size_model(out, model)
    # the JSON holds what the size file holds (size_model_summary: the fit, and per disk the predictor value
    # it was fitted on), and per disk the touches it came from, each under its own name: with finger-mean
    # the fitted predictor is the mean of the two touches, not the first touch ("onset_x_m" named both)
    summary = size_model_summary(model)
    rows = [{"log": str(p), **fitted, "first_touch_x_m": x, "first_touch_uncertainty_m": s,
             **({"second_touch_x_m": sec[0], "second_touch_uncertainty_m": sec[1]} if finger else {})}
            for p, fitted, x, s, sec in zip(log_paths, summary.pop("disks"), xs, sigmas, seconds, strict=True)]
    if as_json:
        click.echo(json.dumps({"out": str(out), **summary, "predictor": predictor, "disks": rows}, indent=2))
        return
    click.echo(f"wrote {out}: {len(rows)} disks ({basis} basis, {predictor} predictor, {frame} frame)")
    for r in rows:
        second_text = (f", second finger {r['second_touch_x_m'] / MM:.4f} +- {r['second_touch_uncertainty_m'] / MM:.4f}"
                       f" mm, fitted on their mean {r['predictor_x_m'] / MM:.4f} mm" if finger else "")
        click.echo(f"  {r['diameter_m'] / MM:.3f} mm: first touch {r['first_touch_x_m'] / MM:.4f} +- "
                   f"{r['first_touch_uncertainty_m'] / MM:.4f} mm{second_text}")
