"""Issue 7 figures: the estimation chain on twin logs, median and worst over seeds, beside the thesis.

Run::

    python benchmarks/estimation_figures.py           # 20 seeds per figure, default + stress twin (~3 min, 2 cores)
    python benchmarks/estimation_figures.py --quick   # 3 seeds
    python benchmarks/estimation_figures.py --first-seed 20   # seeds 20-39 (other rigs)
    python benchmarks/estimation_figures.py --fit-offset yes   # every calibration fits eq 19's offset d (no: never;
                                                               # default auto, the package's: tested per rig)

Every log comes from ``run(protocol, TwinBackend(...), seed=s)``.  Estimates read only the
measured channels through :func:`sensgrip.estimation.analyze` and the functions under it; the
truth (``Log.ground_truth``, the metadata truth (``Log.ground_truth_metadata()``: ``effective_diameter_m``), the devices' parameters)
is read here only, to score them.  Each seed is another rig (amplifier gain pattern, encoder
offsets, disk print error), and each seed calibrates its own stage on its own Experiment 1 log.

Figures (targets from issue 7; thesis figures beside them)
-----------------------------------------------------------
* force: max |residual| of the calibration, each row predicted from the others (kriging), and of the
  thesis's eq 20 fit in-sample (thesis +-0.08 N, III.B); fitted a, b, c, K against
  the twin's VCM and guide (``sensgrip.devices``) in units of their standard errors; coverage of
  the 95 % band of F^ over the true actuator force ``true_f_act_n`` on grasp logs (90 and 94 mm)
  not used for the fit, with the stage dynamics of a chirp of the same rig removed (force on the load)
  and the encoder's periods found in a 92 mm grasp of the same rig
  (:func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`), and the band's run term measured
  from :data:`REPEAT_RUNS` runs of a 92 mm grasp of the same rig
  (:func:`sensgrip.estimation.run_repeatability.run_repeatability_from_runs`, ``--repeatability-from``;
  printed: its median and range over the rigs, and as diagnostic rows the coverage with the thesis's
  III.A 4.6 mN instead); beside it, not judged, the
  same disks in a later run (repetition 1), whose encoder zero differs from the calibration run's (the
  twin's first runs share it, so they never exercise the band's run-repeatability term).
* drive stiffness: noise at 0.2 mm of eq 21 and of the local regression (default: periodic-error
  removal; and plain) on the same log, no-contact clamping path of the 90 mm disk (grid points
  whose 0.2 mm interval lies in X 0 .. first onset - 0.3 mm), and their ratio.  "Noise" is the
  estimator's random error, so each method is scored against *itself* on a noise-free reference
  log of the same grasp: F^ from the same calibration fed the true position (the reading's run
  offset added back, so both share a coordinate) and a current without sensor noise (the
  commanded current is noise-free; a shunt reading is replaced by the true coil current).  The
  difference is what the measurement noise (encoder white noise, quantisation, periodic error;
  the shunt's noise) does to each estimate; the true stiffness's shape, each method's own
  smoothing bias, and F^'s own slope error (the amplifier's gain scatter and its low-gain region
  near 0 V, which the calibration leaves: a systematic force error, up to ~17 N/m near X = 0
  on some seeds, that no stiffness estimator can tell from the gripper's stiffness and that the
  force rows score) cancel.  The local reference is the plain regression, so whatever the
  periodic removal adds on the log counts as noise.  Beside it, printed but not judged: the plain
  regression (``periodic="none"``: what the removal contributes), the total
  error against each method on the true force and position (that F^ slope error added: the
  floor of any estimator), and the former metric, the spread about a quadratic trend over the
  window (limited by the same F^ slope error, not by the true stiffness, whose departure from a
  quadratic is ~0.1 N/m here), with its floor.  The widening of a transition: the 10-90 % rise
  width at the first contact on noise-free truth (true F, true X, 94 mm), local minus eq 21.
* contact onsets: |detected - true| for the half-contact onset (first proximal touch of either
  finger, ``true_f_proximal*_n > 0``) and the full-contact onset (first distal touch) on both
  paths, on the passes from the open gripper (the ones the detector searches), 88 / 90 / 92 /
  94 mm, 1.5 periods, both pose methods, as :func:`analyze` reports them (the breakpoint method's first
  touch of each path on the reading less the encoder's periodic error,
  :mod:`sensgrip.estimation.reading_error`); beside it half and full contact apart (the full contact
  is located on X(F^), :func:`sensgrip.estimation.pose.lock_on_force`), and the full contact on every
  disk of the run (85-95 mm), the disks where a true lock went unseen or a lock was false named (91 mm:
  a lock at the end of the stroke, the slider ~15 um past it, 0.05-0.07 N on the distal phalanx).
* pose: over the 14 repetitions on 94 mm (III.A), detected pose segments whose majority true
  pose differs from their label (true pose: half when a proximal force is > 0, full when a
  distal one is).
* throughput and memory: :func:`analyze` (no design) on a 1e7-sample log (a 2-period grasp log
  tiled, held in a :class:`~sensgrip.io.log.Log` as a log read from a file is), in a subprocess
  that reports its own wall time and peak RSS (``resource.getrusage``); three runs, and one of
  :func:`~sensgrip.estimation.analyze.analyze_arrays` on the caller's writeable arrays (which
  the result copies) beside them.
* diameter: by the model inverse (nylon design: the full-contact onset where the grasp locks, else
  the proximal onset, :func:`sensgrip.estimation.analyze.analyze`; the proximal onset alone beside
  it, the former method) and by a regression fitted on 90-94 mm disks of
  the first seeds, on those disks (calibration) and on 85 / 88 / 95 mm and other seeds (not used),
  against ``effective_diameter_m``, as the thesis's line and on the model's curve
  (``basis="model"``, :mod:`sensgrip.estimation.size`); what each error is made of:
  ``benchmarks/diameter_errors.py``; contact forces at the end of clamping against the truth of
  the finger the estimate stands for (:mod:`sensgrip.estimation.contact_forces`): the finger in
  full contact while the other is not (``true_f_*_n`` or ``true_f_*_l_n``), the two fingers'
  mean once both are locked (how F^ splits between two locked fingers depends on the disk's
  lateral placement, which the drive cannot see) - that is the issue's 2 % figure; beside it the
  same against the right finger alone, and the share within the stated 2 sigma; F^'s error at the
  lock against its error on the clamping free path (whether the log's free path could re-zero F^
  for the contact forces); and the same figure on the same rig with symmetric fingers
  (``finger_onset_spread`` 0, 92 / 93 mm, the rig's own calibration), against the two fingers' mean.

The stress twin doubles the encoder's white noise, moves the periodic-error phases and reads the
current with the shunt sensor; its figures may be twice the targets, but no method may fail.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import json
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from scipy import stats

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.devices.stage import STAGE_STIFFNESS
from sensgrip.devices.vcm import KF_A, KF_B, KF_C
from sensgrip.errors import ObjectSizeError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp, encoder_periods_from_log
from sensgrip.estimation.force import (
    COMMANDED_CURRENT_REL_UNCERTAINTY,
    SHUNT_CURRENT_REL_UNCERTAINTY,
    RUN_REPEATABILITY_STD,
    ForceCalibration,
    estimate_force_with_uncertainty,
)
from sensgrip.estimation.local_stiffness import local_drive_stiffness
from sensgrip.estimation.run_repeatability import run_repeatability_from_runs
from sensgrip.estimation.pose import Path, Pose, label_paths
from sensgrip.estimation.size import (
    diameter_from_model,
    diameter_from_regression,
    fit_size_model,
    regression_touches,
)
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness
from sensgrip.experiments import Calibration, Chirp, Grasp, Repeatability, run, split_runs
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel
from sensgrip.reference import THESIS
from sensgrip.units import MM, UM

INTERVAL = 0.2 * MM  # [m] III.D / 5.5.6
ONSET_DISKS_MM = (88.0, 90.0, 92.0, 94.0)
SIZE_CAL_DISKS_MM = (90.0, 91.0, 92.0, 93.0, 94.0)  # thesis Fig. 15
#: disks never used for calibration [mm]; 85 mm since stop 22 (its touch lies 1.9 mm before the closed end of the
#: stroke, where the first touch's kink is small and the stage's turning point near: a user's grasps there read
#: 'never touched' with a calibration that lacked the stage dynamics)
SIZE_NEW_DISKS_MM = (85.0, 88.0, 95.0)
NEW_DISKS_LABEL = " / ".join(f"{d:g}" for d in SIZE_NEW_DISKS_MM) + " mm"
PERIODS = 1.5  # a clamping pass from the open gripper past every contact (see sensgrip.estimation.pose)
TRUTH = np.array([KF_A, KF_B, KF_C, STAGE_STIFFNESS])  # the devices' defaults (eq 12 fit, guide); see truth_of
#: relative uncertainty of the current reading per twin: commanded current (App. B) / shunt (Table 2)
REL_UNCERTAINTY = {"default": COMMANDED_CURRENT_REL_UNCERTAINTY, "stress": SHUNT_CURRENT_REL_UNCERTAINTY}
#: issue 7's targets; the thesis's own numbers (sensgrip.reference) where the issue takes them over
TARGETS = {"band": THESIS["force_residual_band"].value, "coverage": (0.93, 0.97), "ratio": 3.0, "widen": 0.05 * MM,
           "onset": 0.02 * MM, "diameter": 0.02 * MM, "force_rel": THESIS["contact_force_accuracy"].value,
           "throughput": 1e6, "memory": 2e9}


def backend_for(kind: str) -> TwinBackend:
    if kind == "default":
        return TwinBackend()
    # from the twin's own encoder (no per-run zero, sensgrip.twin.simulate), not EncoderParams(): the
    # stress twin is the issue's three changes, and a 10 um reading zero on top is none of them
    enc = TwinBackend().config.encoder
    stress = dataclasses.replace(enc, noise_rms=2.0 * enc.noise_rms, periodic_phases=(0.9, 2.3, 4.1, 5.4))
    return TwinBackend(current_sensor="shunt", encoder=stress)


def truth_of(backend: TwinBackend) -> np.ndarray:
    """a, b, c, K of the twin the backend runs (its VCM's force constant and its guide): what the fit of
    eq 19 estimates, read from the twin itself rather than from the devices' defaults.  The fit reads the
    commanded current, so its a, b, c also carry the amplifier's gain pattern; that is a random error with
    the kriging prior's law (sensgrip.estimation.gain_error), not a shift of the truth."""
    cfg = backend.config
    return np.array([cfg.vcm.kf_a, cfg.vcm.kf_b, cfg.vcm.kf_c, cfg.stage.stiffness])


# -- per-seed work (runs in worker processes) ----------------------------------------------------

#: eq 19's constant offset d in every calibration (``--fit-offset``: auto, yes, no; calibrate_log's
#: fit_offset): it absorbs a current reading's zero offset (K_f(X) i_0, nearly constant: the shunt's
#: 1 mA on the stress twin) and an error of the X reference; "auto" (the package's default) fits it when
#: the rows reject d = 0 at 1 %; set in main() before the workers fork
FIT_OFFSET = "auto"


#: runs of the rig's repeatability series that measures the band's run term (92 mm, 1.5 periods): one
#: warm-up run (the rested gripper's first run, sensgrip.estimation.run_repeatability) and five counted,
#: what a user would record in a few minutes (III.A ran 14); 4 degrees of freedom
REPEAT_RUNS = 6


def calibrate_rig(kind: str, backend: TwinBackend, seed: int, run_term: str = "measured") -> ForceCalibration:
    """The rig's calibration (Experiment 1) with the stage's moving mass and damping from a chirp of
    the same rig, as ``sensgrip calibrate --frf`` makes it, the encoder's periods from a 92 mm grasp
    of the same rig (``--encoder-periods-from``, which also measures the current reading's per-sample noise;
the force figures are scored on 90 and 94 mm) and,
    with ``run_term="measured"``, the band's run term measured from :data:`REPEAT_RUNS` runs of a 92 mm
    grasp of the same rig (``--repeatability-from``; ``"thesis"``: the III.A default)."""
    cal_log = run(Calibration(), backend, seed=seed)
    first = calibrate_log(cal_log, current_rel_uncertainty=REL_UNCERTAINTY[kind], fit_offset=FIT_OFFSET)
    grasp = run(Grasp(diameter=92.0 * MM, periods=PERIODS), backend, seed=seed)
    periods = encoder_periods_from_log(grasp, first)
    # the current reading's per-sample noise measured on the same grasp (the rows are step averages)
    cal = calibrate_log(cal_log, current_rel_uncertainty=REL_UNCERTAINTY[kind], encoder_periods=periods,
                        fit_offset=FIT_OFFSET, noise_from=grasp)
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), cal.params.k))
    if run_term == "thesis":
        return cal
    reps = split_runs(run(Repeatability(grasp=Grasp(diameter=92.0 * MM, periods=PERIODS), repetitions=REPEAT_RUNS),
                          backend, seed=seed))
    measured = run_repeatability_from_runs(reps, cal)
    return dataclasses.replace(cal, run_repeatability_std=measured.term, run_repeatability_source=measured.source())


def searched_passes(x: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """Per sample, whether its pass comes from the open gripper (its smallest X within :data:`INTERVAL` of
    the log's): the passes the detector searches (:func:`sensgrip.estimation.pose.detect_contact_onsets`)."""
    searched = np.zeros(codes.size, dtype=bool)
    cut = np.flatnonzero(np.diff(codes)) + 1
    for a, e in zip(np.r_[0, cut], np.r_[cut, codes.size]):
        searched[a:e] = float(x[a:e].min()) <= float(x.min()) + INTERVAL
    return searched


def _true_onsets(log: Log, codes: np.ndarray, reading: bool = False) -> dict[tuple[Pose, Path], float | None]:
    """First true touch per (pose, path) on the passes that come from the open gripper.

    ``reading=False``: the true slider position there; ``True``: the encoder's reading at that
    sample (the rig's own coordinate: the reading's run-to-run zero, III.A, then cancels, and
    what is left is the detector's error).

    Those are the passes the detector searches (:func:`sensgrip.estimation.pose.detect_contact_onsets`);
    a pass that starts part-way, at the log's start, touches elsewhere: the hinge creep starts from
    rest there (90 mm: 0.05 mm earlier than on the following passes).
    """
    xt = log.ground_truth("true_x_act_m")
    x = log.channel("x_act_m")
    prox = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    dist = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
    searched = searched_passes(x, codes)
    out = {}
    for code, path in ((1, Path.CLAMPING), (-1, Path.RELEASING)):
        for pose, touch in ((Pose.HALF_CONTACT, prox), (Pose.FULL_CONTACT, dist)):
            m = (codes == code) & touch & searched
            if pose == Pose.FULL_CONTACT and not m.any():
                m = (codes == code) & touch  # the full contact is also sought on part-way passes
            if not m.any():
                out[(pose, path)] = None
                continue
            k = np.flatnonzero(m)[int(np.argmin(xt[m]))]
            out[(pose, path)] = float(x[k] if reading else xt[k])
    return out


def _noise(x: np.ndarray, k: np.ndarray) -> float:
    return float(np.std(k - np.polyval(np.polyfit(x, k, 2), x)))


def _rise_width(x: np.ndarray, k: np.ndarray, x_on: float) -> float:
    """10-90 % rise width of k around x_on (levels from +-0.3 mm)."""
    before = np.median(k[(x > x_on - 0.35 * MM) & (x < x_on - 0.25 * MM)])
    after = np.median(k[(x > x_on + 0.25 * MM) & (x < x_on + 0.35 * MM)])
    near = (x > x_on - 0.3 * MM) & (x < x_on + 0.3 * MM)
    xs, ks = x[near], k[near]
    lo, hi = before + 0.1 * (after - before), before + 0.9 * (after - before)
    return float(xs[np.argmax(ks > hi)] - xs[np.argmax(ks > lo)])


def seed_figures(args: tuple[str, int]) -> dict[str, Any]:
    kind, seed = args
    b = backend_for(kind)
    out: dict[str, Any] = {"seed": seed, "failures": []}
    cal = calibrate_rig(kind, b, seed)
    values = np.array([cal.params.a, cal.params.b, cal.params.c, cal.params.k])
    out["band"] = cal.residual_band  # kriging: each calibration row predicted from the others
    out["band_eq20"] = cal.residual_band_eq20  # the thesis's eq 20, in-sample, same rows
    out["z"] = ((values - truth_of(b)) / cal.standard_errors[:4]).tolist()
    out["run_term"] = cal.run_repeatability_std  # measured from the rig's own repeatability runs
    out["run_term_resolved"] = cal.run_repeatability_origin.resolved
    # the same calibration with the thesis's III.A run term: diagnostic rows
    thesis_cal = dataclasses.replace(cal, run_repeatability_std=RUN_REPEATABILITY_STD, run_repeatability_source=None)
    covered, covered_thesis, total = 0, 0, 0
    logs: dict[float, Log] = {}
    for d in sorted(set(ONSET_DISKS_MM) | set(SIZE_CAL_DISKS_MM) | set(SIZE_NEW_DISKS_MM)):
        logs[d] = run(Grasp(diameter=d * MM, periods=PERIODS), b, seed=seed)
    held_out_err: list[float] = []
    for d in (90.0, 94.0):
        log = logs[d]
        fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), log.channel("x_act_m"), log.time)
        lo, hi = fe.band()
        tf = log.ground_truth("true_f_act_n")
        covered += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
        total += tf.size
        held_out_err.append(float(np.max(np.abs(fe.force - tf))))
        lo, hi = estimate_force_with_uncertainty(thesis_cal, log.channel(cal.current_channel), log.channel("x_act_m"),
                                                 log.time).band()
        covered_thesis += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
    out["coverage"] = covered / total
    out["coverage_thesis_term"] = covered_thesis / total
    out["held_out_err"] = max(held_out_err)
    # the same disks in a later run (repetition 1: the disk mounted again, the creep and the coil
    # temperature the first run left; a rig's encoder zero would differ too, which the twin's
    # default encoder does not draw; the band's run-repeatability term is for these): informational
    covered, covered_thesis, total = 0, 0, 0
    for d in (90.0, 94.0):
        log = split_runs(run(Repeatability(grasp=Grasp(diameter=d * MM, periods=PERIODS), repetitions=2), b,
                             seed=seed))[1]
        fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), log.channel("x_act_m"), log.time)
        lo, hi = fe.band()
        tf = log.ground_truth("true_f_act_n")
        covered += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
        total += tf.size
        lo, hi = estimate_force_with_uncertainty(thesis_cal, log.channel(cal.current_channel), log.channel("x_act_m"),
                                                 log.time).band()
        covered_thesis += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
    out["coverage_later_run"] = covered / total
    out["coverage_later_run_thesis_term"] = covered_thesis / total
    # stiffness noise and widening
    log = logs[90.0]
    x, i = log.channel("x_act_m"), log.channel(cal.current_channel)
    fe = estimate_force_with_uncertainty(cal, i, x, log.time)
    codes = label_paths(x)
    onsets = _true_onsets(log, codes)
    cut = np.flatnonzero(np.diff(codes)) + 1
    runs = [(a, e) for a, e in zip(np.r_[0, cut], np.r_[cut, codes.size]) if codes[a] == 1]
    a, e = max(runs, key=lambda r: float(np.ptp(x[r[0]:r[1]])))
    x_end = (onsets[(Pose.HALF_CONTACT, Path.CLAMPING)] or float(x[a:e].max())) - 0.3 * MM
    eq = drive_stiffness(fe.force[a:e], x[a:e], INTERVAL, direction=BranchDirection.CLAMPING)
    loc = local_drive_stiffness(fe.force[a:e], x[a:e], INTERVAL)
    loc0 = local_drive_stiffness(fe.force[a:e], x[a:e], INTERVAL, periodic="none")
    m1 = (eq.x[:] >= 0.0) & (x[a:e][eq.index_b] <= x_end) & (x[a:e][eq.index_a] >= 0.0)

    def inside(r: Any) -> np.ndarray:  # grid points whose eq 21 interval lies in the window
        return (r.x - INTERVAL / 2 >= 0.0) & (r.x + INTERVAL / 2 <= x_end)

    m2, m0 = inside(loc), inside(loc0)
    # the judged noise (docstring): each method on the log against the same method on the
    # noise-free reference log of the same grasp, F^ from the same calibration fed the true
    # position and a current without sensor noise (the commanded current is noise-free; the
    # shunt's reading is replaced by the true coil current), in the reading's coordinate
    # (the true X moved by the run's encoder offset).  The local reference is the plain
    # regression: a noise-free position has nothing periodic to remove, so whatever the
    # removal adds on the log counts as noise.
    xt90 = log.ground_truth("true_x_act_m")
    i_ref = log.ground_truth("true_i_vcm_a") if b.config.current_sensor != "perfect" else i
    fr = estimate_force_with_uncertainty(cal, i_ref, xt90, log.time).force
    xr = xt90[a:e] + float(np.median(x[a:e] - xt90[a:e]))
    eqr = drive_stiffness(fr[a:e], xr, INTERVAL, direction=BranchDirection.CLAMPING)
    locr = local_drive_stiffness(fr[a:e], xr, INTERVAL, periodic="none")
    out["noise_eq21"] = float(np.std(eq.k[m1] - np.interp(eq.x_centre[m1], eqr.x_centre, eqr.k)))
    out["noise_local"] = float(np.std(loc.k[m2] - locr.at(loc.x[m2])))
    out["noise_local_plain"] = float(np.std(loc0.k[m0] - locr.at(loc0.x[m0])))
    # total error against the same method on the true force and position: adds F^'s own slope
    # error (the amplifier's gain scatter and low-gain region left by the calibration), common to
    # every stiffness estimator; printed, not judged
    ft90 = log.ground_truth("true_f_act_n")
    eqt90 = drive_stiffness(ft90[a:e], xr, INTERVAL, direction=BranchDirection.CLAMPING)
    loct90 = local_drive_stiffness(ft90[a:e], xr, INTERVAL, periodic="none")
    out["true_eq21"] = float(np.std(eq.k[m1] - np.interp(eq.x_centre[m1], eqt90.x_centre, eqt90.k)))
    out["true_local"] = float(np.std(loc.k[m2] - loct90.at(loc.x[m2])))
    # the former figure, kept for continuity: spread about a quadratic trend over the window, and that
    # metric's floor (the local regression on the reference log: F^'s own slope pattern)
    out["quad_eq21"], out["quad_local"] = _noise(eq.x_centre[m1], eq.k[m1]), _noise(loc.x[m2], loc.k[m2])
    out["quad_floor"] = _noise(locr.x[inside(locr)], locr.k[inside(locr)])
    log94 = logs[94.0]
    xt, ft = log94.ground_truth("true_x_act_m"), log94.ground_truth("true_f_act_n")
    c94 = label_paths(xt, hysteresis=1 * UM)
    on94 = _true_onsets(log94, c94)[(Pose.HALF_CONTACT, Path.CLAMPING)]
    cut = np.flatnonzero(np.diff(c94)) + 1
    runs = [(a, e) for a, e in zip(np.r_[0, cut], np.r_[cut, c94.size]) if c94[a] == 1]
    a, e = max(runs, key=lambda r: float(np.ptp(xt[r[0]:r[1]])))
    eqt = drive_stiffness(ft[a:e], xt[a:e], INTERVAL, direction=BranchDirection.CLAMPING)
    loct = local_drive_stiffness(ft[a:e], xt[a:e], INTERVAL)
    out["widen"] = _rise_width(loct.x, loct.k, on94) - _rise_width(eqt.x_centre, eqt.k, on94)
    # onsets
    errs: dict[str, list[float]] = {"breakpoint": [], "threshold": []}
    errs_reading: dict[str, list[float]] = {"breakpoint": [], "threshold": []}
    errs_pose: dict[str, dict[str, list[float]]] = {m: {"half": [], "full": []} for m in errs}  # against the reading
    missed: dict[str, int] = {"breakpoint": 0, "threshold": 0}
    # |detected - true| <= 2 stated sigma, per path (the stated sigma's honesty)
    covered: dict[str, dict[str, list[bool]]] = {m: {p.value: [] for p in Path} for m in errs}
    poses: dict[tuple[str, float], Any] = {}

    def pose_of(method: str, d: float) -> Any:
        """The onsets as analyze reports them (no design: the pose reads none; the breakpoint method's first
        touches on the reading less the encoder's periodic error), once per method and disk; None on a failure,
        which is counted."""
        if (method, d) not in poses:
            try:
                poses[(method, d)] = analyze(logs[d], cal, method=method, interval=INTERVAL).pose
            except Exception as exc:  # noqa: BLE001 - a benchmark counts failures, it does not hide them
                out["failures"].append(f"{method} {d} mm: {exc}")
                poses[(method, d)] = None
        return poses[(method, d)]

    for d in ONSET_DISKS_MM:
        log = logs[d]
        codes = label_paths(log.channel("x_act_m"))
        truth = _true_onsets(log, codes)
        truth_reading = _true_onsets(log, codes, reading=True)
        for method in errs:
            res = pose_of(method, d)
            if res is None:
                continue
            for key, tv in truth.items():
                o = res.onset(*key)
                if tv is None and o is None:
                    continue
                if tv is None or o is None:
                    missed[method] += 1
                    continue
                errs[method].append(abs(o.x - tv))
                covered[method][key[1].value].append(abs(o.x - tv) <= 2.0 * o.uncertainty)
                errs_reading[method].append(abs(o.x - truth_reading[key]))
                errs_pose[method]["half" if key[0] == Pose.HALF_CONTACT else "full"].append(
                    abs(o.x - truth_reading[key]))
    out["onset_err"], out["onset_err_reading"], out["onset_missed"] = errs, errs_reading, missed
    # the full-contact onsets (the locks, located on X(F^)) on every disk, breakpoint method, against the
    # reading: (disk, |error| or None where one of detected and true is missing, within 2 sigma)
    locks: list[tuple[float, float | None, bool]] = []
    for d, log in logs.items():
        res = pose_of("breakpoint", d)
        if res is None:
            continue
        truth_reading = _true_onsets(log, res.path, reading=True)
        for path in Path:
            o, tv = res.onset(Pose.FULL_CONTACT, path), truth_reading[(Pose.FULL_CONTACT, path)]
            if o is not None or tv is not None:
                err = None if o is None or tv is None else abs(o.x - tv)
                locks.append((d, err, err is not None and err <= 2.0 * o.uncertainty))
    out["locks"] = locks
    out["onset_err_pose"] = errs_pose
    out["onset_covered"] = covered
    # diameter (model) and contact forces, on every disk
    model = GripperModel(load_design("nylon"))
    diam: dict[float, dict[str, Any]] = {}
    for d, log in logs.items():
        try:
            res = analyze(log, cal, design=model)
        except Exception as exc:  # noqa: BLE001
            out["failures"].append(f"analyze {d} mm: {exc}")
            continue
        eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
        onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
        entry: dict[str, Any] = {"effective": eff, "onset": None if onset is None else (onset.x, onset.uncertainty),
                                 "second": regression_touches(res.pose)[1],
                                 "model": None if res.diameter is None else res.diameter.diameter,
                                 "model_sigma": None if res.diameter is None else res.diameter.uncertainty,
                                 "model_label": None if res.diameter is None else res.diameter.label,
                                 "model_proximal": None if res.diameter_proximal is None
                                 else res.diameter_proximal.diameter}
        if onset is not None:
            # the model's inverse without the relaxation correction, and the correction against the
            # twin's own creep offset at the onset sample (truth: the benchmark's, never the estimator's)
            try:
                entry["model_plain"] = diameter_from_model(onset.x, onset.uncertainty, model).diameter
            except ObjectSizeError:  # the uncorrected onset outside the model's range: counted in its row
                entry["model_plain"] = None
            if res.relaxation_at_onset is not None:
                entry["relax"] = (*res.relaxation_at_onset, float(log.ground_truth("true_creep_m")[onset.index]))
        entry.update(_force_entry(res, log))
        diam[d] = entry
    out["diameter"] = diam
    # the same rig with symmetric fingers (no finger tolerance: both lock together, the estimate is
    # their mean); the rig's own calibration serves, the finger print does not change Experiment 1's stage
    sym = symmetric_backend(b)
    out["symmetric"] = {}
    for d in SYMMETRIC_DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=PERIODS), sym, seed=seed)
        try:
            res = analyze(log, cal, design=model)
        except Exception as exc:  # noqa: BLE001
            out["failures"].append(f"analyze symmetric {d} mm: {exc}")
            continue
        out["symmetric"][d] = _force_entry(res, log)
    return out


#: disks of the symmetric-finger rows [mm]: 92 mm (proximal ~0.75 N) and 93 mm (~0.57 N, the distal
#: phalanx unloading the proximal one)
SYMMETRIC_DISKS_MM = (92.0, 93.0)


def symmetric_backend(b: TwinBackend) -> TwinBackend:
    """``b`` with both fingers printed alike (``finger_onset_spread`` 0), everything else kept."""
    imp = dataclasses.replace(b.config.imperfections, finger_onset_spread=0.0)
    return TwinBackend.from_config(dataclasses.replace(b.config, imperfections=imp))


def _force_entry(res: Any, log: Log) -> dict[str, Any]:
    """The contact forces at the end of clamping beside the truth, and F^'s error where they use it.

    ``forces``: (proximal, distal, the four true forces, proximal and distal 1-sigma), only in full
    contact (the issue's figure: there the hinge factor is measured at the lock).  ``force_err``:
    F^ - F averaged over the clamping samples within 0.1 mm of X at the full-contact onset (the lock,
    where the hinge factor is read), over the clamping free path, and over its last 1 mm before the
    touch - whether the free path could re-zero F^ for the contact forces (the in-situ zeroing tried
    for sensgrip.estimation.contact_forces: only if the free path's error predicts the lock's).
    """
    forces = res.contact_forces_at_end_of_clamping()
    k = res.end_of_clamping
    if forces is not None and k is not None and res.pose.pose[k] == Pose.HALF_CONTACT:
        # a grasp that does not lock: the leading finger's proximal force, its hinge factor the free
        # path's (no lock to read it at); the leading finger is the one the truth touches first
        right, left = log.ground_truth("true_f_proximal_n"), log.ground_truth("true_f_proximal_l_n")
        first = [int(np.argmax(f > 0)) if np.any(f > 0) else math.inf for f in (right, left)]
        lead = right if first[0] <= first[1] else left
        return {"forces_half": (forces["proximal"], float(lead[k]), forces["proximal_sigma"])}
    if forces is None or k is None or res.pose.pose[k] != Pose.FULL_CONTACT:
        return {}
    truth = [float(log.ground_truth(n)[k]) for n in ("true_f_proximal_n", "true_f_distal_n",
                                                     "true_f_proximal_l_n", "true_f_distal_l_n")]
    out: dict[str, Any] = {"forces": (forces["proximal"], forces["distal"], *truth, forces["proximal_sigma"],
                                      forces["distal_sigma"])}
    full = res.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    x, clamping = res.position, res.pose.path > 0
    free = clamping & (res.pose.pose == Pose.NO_CONTACT)
    if full is not None and np.any(free):
        err = res.force.force - log.ground_truth("true_f_act_n")
        lock = clamping & (np.abs(x - x[full.index]) < 0.1 * MM)
        near = free & (x > float(x[free].max()) - 1.0 * MM)
        out["force_err"] = (float(err[lock].mean()), float(err[free].mean()), float(err[near].mean()))
    return out


def pose_repetitions(kind: str, seed: int) -> dict[str, Any]:
    b = backend_for(kind)
    cal = calibrate_rig(kind, b, seed)
    reps = split_runs(run(Repeatability(), b, seed=seed))
    bad, segments = 0, 0
    for log in reps:
        res = analyze(log, cal)
        truth = np.zeros(log.n_samples, dtype=np.int64)
        prox = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
        dist = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
        truth[prox] = Pose.HALF_CONTACT
        truth[dist] = Pose.FULL_CONTACT
        pose = res.pose.pose
        cut = np.flatnonzero(np.diff(pose) != 0) + 1
        for a, e in zip(np.r_[0, cut], np.r_[cut, pose.size]):
            segments += 1
            majority = np.bincount(truth[a:e], minlength=3).argmax()
            bad += int(majority != pose[a])
    return {"bad": bad, "segments": segments, "reps": len(reps)}


# -- throughput (subprocess) ---------------------------------------------------------------------

_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[2])  # benchmarks/: the log is built by analyze_profile.throughput_log
from analyze_profile import throughput_log
from sensgrip.estimation.analyze import analyze, analyze_arrays
from sensgrip.io.log import Log
cal, t, i, x = throughput_log(int(sys.argv[1]))  # the default calibration (kriging) with the stage dynamics
if sys.argv[3] == "log":
    # as a user's log reaches it (sensgrip analyze, or analyze(read_log(...))): a Log's channels are
    # frozen copies made when it was read, so the result keeps them instead of copying
    log = Log(t, {"i_vcm_a": i, "x_act_m": x})
    del t, i, x
    t0 = time.perf_counter()
    res = analyze(log, cal)
else:
    # the caller's own writeable arrays: the result copies them (240 MB of new memory at 1e7)
    t0 = time.perf_counter()
    res = analyze_arrays(t, i, x, cal)
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"n": int(res.t.size), "wall_s": wall, "peak_bytes": peak, "onsets": len(res.onsets)}))
"""


def throughput(n: int, entry: str = "log") -> dict[str, Any]:
    """One run of the analysis in a fresh process; ``entry`` "log" (:func:`analyze` on a Log) or
    "arrays" (:func:`analyze_arrays` on the caller's writeable arrays)."""
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(n), str(FilePath(__file__).resolve().parent), entry],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


# -- report ----------------------------------------------------------------------------------------

def _mw(values: list[float], fmt: str, scale: float = 1.0, worst: str = "max") -> str:
    if not values:
        return "-"
    w = max(values) if worst == "max" else min(values)
    return f"{format(statistics.median(values) * scale, fmt)} (worst {format(w * scale, fmt)})"


def _finger_mean_rows(per_seed: list[dict[str, Any]], n_fit: int, target: float,
                      row: Callable[[str, str, str, str, bool | None], None]) -> None:
    """The regression on both fingers' touches (``predictor="finger_mean"``, sensgrip.estimation.size
    module notes (a'')), both bases, fitted on the same seeds' calibration disks as the rows above
    (those showing both touches); read on every disk, a missing second touch through the lag line."""
    firsts, seconds, ds = [], [], []
    for s in per_seed[:n_fit]:
        for dmm in SIZE_CAL_DISKS_MM:
            e = s["diameter"].get(dmm)
            if e and e["onset"] and e["second"]:
                firsts.append(e["onset"])
                seconds.append(e["second"])
                ds.append(e["effective"])
    if len(ds) < 4:
        row("diameter by regression on both fingers' touches", "-", f"only {len(ds)} calibration disks show both",
            "-", None)
        return
    gripper = GripperModel(load_design("nylon"))
    for basis, label in (("polynomial", "line"), ("model", "model's curve")):
        fit = fit_size_model([x for x, _ in firsts], ds, [v for _, v in firsts], design="nylon", basis=basis,
                             gripper=gripper if basis == "model" else None, predictor="finger_mean",
                             second_x=[x for x, _ in seconds], second_sigma=[v for _, v in seconds])
        err: dict[str, list[float]] = {"cal": [], "new": [], "new_lag": []}
        cover = []
        for j, s in enumerate(per_seed):
            for dmm, e in s["diameter"].items():
                if not e["onset"]:
                    continue
                from_lag = e["second"] is None
                try:
                    est = diameter_from_regression(*e["onset"], fit, second=e["second"])
                except ObjectSizeError:  # the model basis: a reading beyond the model's range
                    continue
                used = j < n_fit and dmm in SIZE_CAL_DISKS_MM and e["second"] is not None
                err["cal" if used else "new_lag" if from_lag else "new"].append(abs(est.diameter - e["effective"]))
                if not used:
                    cover.append(abs(est.diameter - e["effective"]) <= 2.0 * est.uncertainty)
        row(f"diameter by regression on both fingers' touches ({label}), calibration disks", "-",
            _mw(err["cal"], ".3f", 1 / MM) + " mm", f"<= {target / MM:.2f} mm",
            bool(err["cal"]) and max(err["cal"]) <= target)
        new = err["new"] + err["new_lag"]
        row("  the same, disks / seeds not used", "-", _mw(new, ".3f", 1 / MM)
            + f" mm; both touches seen {_mw(err['new'], '.3f', 1 / MM)} mm, {len(err['new_lag'])} of {len(new)} read "
            f"on the lag line (no second touch) {_mw(err['new_lag'], '.3f', 1 / MM)} mm; within 2 sigma "
            f"{statistics.mean(cover):.0%}", f"<= {target / MM:.2f} mm", bool(new) and max(new) <= target)


def force_reference(tp: Any, td: Any, tpl: Any, tdl: Any) -> tuple[np.ndarray, np.ndarray]:
    """What a contact-force estimate stands for (sensgrip.estimation.contact_forces), from the twin's
    true proximal / distal forces of the right (``tp``, ``td``) and left finger [N], per sample: the
    finger in full contact while the other is not, the two fingers' mean when both are locked or
    neither is.  Returns the reference proximal and distal forces [N]."""
    tp, td, tpl, tdl = (np.asarray(v, dtype=float) for v in (tp, td, tpl, tdl))
    mean = (td > 0) == (tdl > 0)
    right = td > 0
    rp = np.where(mean, 0.5 * (tp + tpl), np.where(right, tp, tpl))
    rd = np.where(mean, 0.5 * (td + tdl), np.where(right, td, tdl))
    return rp, rd


def _score_forces(forces: tuple[float, ...], err: list[float], cover: list[bool],
                  by_phalanx: dict[str, list[tuple[float, bool, float]]], err_right: list[float]) -> int:
    """Score one end-of-clamping reading (``_force_entry``'s ``forces``) against the estimate's own
    reference (sensgrip.estimation.contact_forces): the finger in full contact while the other is
    not, the two fingers' mean once both are locked; readings > 0.2 N.  Appends to the lists;
    returns 1 when both fingers were locked."""
    p, dd, tp, td, tpl, tdl, sp, sd = forces
    rp, rd = (float(v) for v in force_reference(tp, td, tpl, tdl))
    for name, est, ref, right, sig in (("proximal", p, rp, tp, sp), ("distal", dd, rd, td, sd)):
        if ref > 0.2:
            err.append(abs(est - ref) / ref)
            cover.append(abs(est - ref) <= 2.0 * sig)
            by_phalanx[name].append((abs(est - ref) / ref, abs(est - ref) <= 2.0 * sig, sig / ref))
        if right > 0.2:
            err_right.append(abs(est - right) / right)
    return int(td > 0 and tdl > 0)


def sigma_calibration(z: np.ndarray, level: float = 0.01) -> tuple[bool, str]:
    """Is a stated 1-sigma honest over the rigs?  ``z`` (n rigs x 4 parameters) of (estimate - truth) / sigma.

    A calibrated sigma leaves |z| > 2 out with probability 2 (1 - Phi(2)) = 4.55 %, so over 20 rigs
    "within 2 sigma on every rig" happens with probability 0.954^20 = 39 % per parameter and 2 % for all
    four: the strict reading fails an honest sigma most of the time.  What a calibrated sigma does
    promise, and what this tests: the count of misses is a binomial(n, 4.55 %) draw (upper tail:
    too many misses means too small a sigma), and the mean z is N(0, 1/n) (a bias the sigma does not
    hold).  Each at ``level``, Bonferroni over the 4 parameters and the 2 tests."""
    n = z.shape[0]
    p_miss = 2.0 * stats.norm.sf(2.0)
    alpha = level / (2 * z.shape[1])
    ok, parts = True, []
    for name, col in zip("abcK", z.T):
        misses = int(np.sum(np.abs(col) > 2.0))
        p_count = float(stats.binom.sf(misses - 1, n, p_miss))  # P(at least this many misses)
        p_bias = float(2.0 * stats.norm.sf(abs(col.mean()) * math.sqrt(n)))
        ok &= p_count >= alpha and p_bias >= alpha
        parts.append(f"{name} {misses} of {n} (p {p_count:.2g}), mean z {col.mean():+.2f} (p {p_bias:.2g})")
    return bool(ok), "; ".join(parts)


def report(kind: str, per_seed: list[dict[str, Any]], reps: dict[str, Any], factor: float) -> list[str]:
    t = {k: (v * factor if isinstance(v, float) and k not in ("coverage",) else v) for k, v in TARGETS.items()}
    rows = [f"\n## {kind} twin ({len(per_seed)} seeds){'; targets x2' if factor > 1 else ''}\n",
            "| figure | thesis | measured: median (worst) | target | reached |", "|---|---|---|---|---|"]

    def row(name: str, thesis: str, measured: str, target: str, ok: bool | None) -> None:
        rows.append(f"| {name} | {thesis} | {measured} | {target} | {'-' if ok is None else ('yes' if ok else 'NO')} |")

    band = [s["band"] for s in per_seed]
    row("force: calibration residual max |r|, each row predicted from the others (kriging, leave-one-out)",
        "+-0.08 N (III.B)", _mw(band, ".3f") + " N", f"<= {t['band']:.2f} N", max(band) <= t["band"])
    band20 = [s["band_eq20"] for s in per_seed]
    row("  the same rows by the thesis's eq 20 least squares (in-sample)", "+-0.08 N (III.B)",
        _mw(band20, ".3f") + " N", f"<= {t['band']:.2f} N", max(band20) <= t["band"])
    held = [s["held_out_err"] for s in per_seed]
    row("force: max |F^ - true F| on held-out grasp logs (90 + 94 mm, every sample, dynamics removed)", "-",
        _mw(held, ".3f") + " N", f"<= {t['band']:.2f} N", max(held) <= t["band"])
    z_signed = np.array([s["z"] for s in per_seed])
    z = np.abs(z_signed)
    within = np.mean(z <= 2.0, axis=0)
    row("force: a, b, c, K within 2 sigma of the twin (share of seeds)", "-",
        ", ".join(f"{n} {w:.0%}" for n, w in zip("abcK", within)), "all (strict reading)", bool(np.all(z <= 2.0)))
    calibrated, text = sigma_calibration(z_signed)
    row("  the same as a test of the stated sigma: misses of 2 sigma against a calibrated sigma's 4.55 % (binomial "
        "tail) and the mean z against 0 (its sd 1/sqrt(n)); each at 1 %, Bonferroni over 4 parameters x 2 tests",
        "-", text, "p >= 0.00125 both", calibrated)
    row("force: |z| of a, b, c, K (median)", "-", ", ".join(f"{v:.1f}" for v in np.median(z, axis=0)), "<= 2", None)
    cov = [s["coverage"] for s in per_seed]
    lo, hi = TARGETS["coverage"]
    half = 0.5 * (hi - lo) * factor  # +-2 points around 95 %, doubled on the stress twin
    lo_t, hi_t = 0.95 - half, 0.95 + half
    pooled = statistics.mean(cov)  # every log has the same number of samples: the share of all samples

    def cover_text(values: list[float]) -> str:
        return (f"pooled {statistics.mean(values):.3f}; per seed median {statistics.median(values):.3f}, range "
                f"{min(values):.3f}-{max(values):.3f}")
    terms = [s["run_term"] for s in per_seed]
    unresolved = sum(not s["run_term_resolved"] for s in per_seed)
    row("force: the band's run term measured from the rig's own repeatability runs (92 mm, "
        f"{REPEAT_RUNS} runs, 1 warm-up; sensgrip.estimation.run_repeatability)", "0.0046 N (III.A, 14 runs)",
        f"median {statistics.median(terms) * 1e3:.3g} mN, range {min(terms) * 1e3:.3g}-{max(terms) * 1e3:.3g} mN"
        + (f" ({unresolved} rigs below resolution: the resolution)" if unresolved else ""), "-", None)
    row("force: 95 % band coverage of true F (90 + 94 mm grasps), measured run term; judged on all samples pooled",
        "- (2 % claimed)", cover_text(cov), f"{lo_t:.2f}-{hi_t:.2f}", lo_t <= pooled <= hi_t)
    later = [s["coverage_later_run"] for s in per_seed]
    row("  the same disks in a later run of the rig (repetition 1: own mounting, creep, coil temperature), pooled",
        "-", cover_text(later), f"{lo_t:.2f}-{hi_t:.2f}", None)
    row("  diagnostic: the same with the thesis's III.A run term (4.6 mN) instead", "-",
        cover_text([s["coverage_thesis_term"] for s in per_seed]), "-", None)
    row("  diagnostic: the later run with the thesis's run term", "-",
        cover_text([s["coverage_later_run_thesis_term"] for s in per_seed]), "-", None)

    def ratio_row(name: str, num: str, den: str, judged: bool) -> None:
        r = [s[num] / s[den] for s in per_seed]
        target = TARGETS["ratio"] / factor
        row(name, "-", f"{_mw(r, '.2f', worst='min')} ({_mw([s[num] for s in per_seed], '.2f')} vs "
            f"{_mw([s[den] for s in per_seed], '.2f')} N/m)", f">= {target:.1f}x" if judged else "-",
            min(r) >= target if judged else None)

    ratio_row("stiffness noise at 0.2 mm, each method on the log against itself on the noise-free reference log "
              "(true X, noise-free current): eq 21 / local regression with periodic-error removal",
              "noise_eq21", "noise_local", True)
    ratio_row("  the same, plain local regression (periodic='none'; what the removal contributes)", "noise_eq21",
              "noise_local_plain", False)
    ratio_row("  total error against each method on the true force and position (adds F^'s own slope error, "
              "common to both)", "true_eq21", "true_local", False)
    ratio_row("  former metric: spread about a quadratic trend over the window", "quad_eq21", "quad_local", False)
    row("  floor of that metric: the local regression on the reference log about its quadratic trend", "-",
        _mw([s["quad_floor"] for s in per_seed], ".2f") + " N/m", "-", None)
    widen = [s["widen"] for s in per_seed]
    row("stiffness: transition widening vs eq 21 (10-90 %, truth, 94 mm)", "-", _mw(widen, "+.3f", 1 / MM) + " mm",
        f"<= {t['widen'] / MM:.2f} mm", max(widen) <= t["widen"])
    for method in ("breakpoint", "threshold"):
        e = [v for s in per_seed for v in s["onset_err"][method]]
        miss = sum(s["onset_missed"][method] for s in per_seed)
        share = float(np.mean(np.array(e) <= t["onset"])) if e else 0.0
        row(f"contact onset |detected - true| ({method}; 88-94 mm, both paths, half + full)",
            "region I 0.78 mm (Table 5)", _mw(e, ".4f", 1 / MM) + f" mm; {share:.0%} within target; {miss} missed / false",
            f"<= {t['onset'] / MM:.2f} mm", bool(e) and max(e) <= t["onset"] and miss == 0)
        cover = {p: [c for s in per_seed for c in s["onset_covered"][method][p]] for p in ("clamping", "releasing")}
        row("  within the stated 2 sigma of the true X (clamping; releasing)", "-",
            "; ".join(f"{np.mean(c):.0%} of {len(c)}" if c else "-" for c in cover.values()), "about 95 %", None)
        er = [v for s in per_seed for v in s["onset_err_reading"][method]]
        share = float(np.mean(np.array(er) <= t["onset"])) if er else 0.0
        row(f"  the same against the encoder's reading at the true touch (the reading's run-to-run zero cancels)",
            "-", _mw(er, ".4f", 1 / MM) + f" mm; {share:.0%} within target", f"<= {t['onset'] / MM:.2f} mm",
            bool(er) and max(er) <= t["onset"] and miss == 0)
        for pz, name in (("half", "half contact"), ("full", "full contact (located on X(F^))")):
            ep = [v for s in per_seed for v in s["onset_err_pose"][method][pz]]
            row(f"    {name} alone, against the reading", "-", _mw(ep, ".4f", 1 / MM) + " mm" if ep else "-",
                f"<= {t['onset'] / MM:.2f} mm", bool(ep) and max(ep) <= t["onset"])
        if method != "breakpoint":
            continue
        locks = [v for s in per_seed for v in s["locks"]]
        found = [e for _, e, _ in locks if e is not None]
        unseen = sorted({d for d, e, _ in locks if e is None})
        row("    full contact (located on X(F^)) on every disk (85-95 mm), against the reading; within 2 sigma; "
            "locks detected / true", "-",
            (_mw(found, ".4f", 1 / MM) + f" mm; {np.mean([c for _, e, c in locks if e is not None]):.0%}; "
             f"{len(found)} of {len(locks)} (missed or false on {', '.join(f'{d:g}' for d in unseen) or 'none'} mm)")
            if found else "-", f"<= {t['onset'] / MM:.2f} mm", bool(found) and max(found) <= t["onset"])
    if reps:
        row(f"pose: misclassified segments over {reps['reps']} repetitions (94 mm)", "-",
            f"{reps['bad']} of {reps['segments']}", "0", reps["bad"] == 0)
    # diameter: model on every disk; regression fitted on the first seeds' calibration disks
    n_fit = max(1, len(per_seed) // 4)
    xs, ds, ss = [], [], []
    for s in per_seed[:n_fit]:
        for dmm in SIZE_CAL_DISKS_MM:
            e = s["diameter"].get(dmm)
            if e and e["onset"]:
                xs.append(e["onset"][0])
                ss.append(e["onset"][1])
                ds.append(e["effective"])
    fit = fit_size_model(xs, ds, ss, design="nylon") if len(xs) >= 3 else None
    # the same calibration disks on the model's curve (sensgrip.estimation.size, module notes (a'))
    fit_m = (fit_size_model(xs, ds, ss, design="nylon", basis="model", gripper=GripperModel(load_design("nylon")))
             if len(xs) >= 3 else None)
    err_regm_cal: list[float] = []
    err_regm_new: list[float] = []
    reg_cover: dict[str, list[bool]] = {"polynomial": [], "model": []}
    err_model_cal, err_model_new, err_reg_cal, err_reg_new, f_err, missing = [], [], [], [], [], 0
    f_err_right: list[float] = []
    f_cover: list[bool] = []
    by_phalanx: dict[str, list[tuple[float, bool, float]]] = {"proximal": [], "distal": []}
    both_locked = 0
    for j, s in enumerate(per_seed):
        for dmm, e in s["diameter"].items():
            if e["model"] is None:
                missing += 1
                continue
            (err_model_cal if dmm in SIZE_CAL_DISKS_MM else err_model_new).append(abs(e["model"] - e["effective"]))
            if fit is not None and e["onset"] is not None:
                used = j < n_fit and dmm in SIZE_CAL_DISKS_MM
                for f_s, cal_l, new_l in ((fit, err_reg_cal, err_reg_new), (fit_m, err_regm_cal, err_regm_new)):
                    est = diameter_from_regression(e["onset"][0], e["onset"][1], f_s)
                    (cal_l if used else new_l).append(abs(est.diameter - e["effective"]))
                    if not used:
                        reg_cover[f_s.basis].append(abs(est.diameter - e["effective"]) <= 2.0 * est.uncertainty)
            if "forces" in e:
                both_locked += _score_forces(e["forces"], f_err, f_cover, by_phalanx, f_err_right)
    entries = [e for s in per_seed for e in s["diameter"].values() if e["model"] is not None]
    row("diameter by the model, 90-94 mm (the full-contact onset where the grasp locks, the proximal onset "
        "elsewhere)", "0.13 mm (III.E, regression)",
        _mw(err_model_cal, ".3f", 1 / MM) + " mm",
        f"<= {t['diameter'] / MM:.2f} mm", bool(err_model_cal) and max(err_model_cal) <= t["diameter"])
    row(f"diameter by the model, {NEW_DISKS_LABEL}", "-", _mw(err_model_new, ".3f", 1 / MM) + f" mm; {missing} not detected",
        f"<= {t['diameter'] / MM:.2f} mm", bool(err_model_new) and max(err_model_new) <= t["diameter"])
    # diagnostic: the former method, the proximal onset alone, on the same logs (benchmarks/diameter_full_contact.py)
    for name, disks in (("90-94 mm", SIZE_CAL_DISKS_MM), (NEW_DISKS_LABEL, SIZE_NEW_DISKS_MM)):
        prox = [abs(e["model_proximal"] - e["effective"]) for s in per_seed for d, e in s["diameter"].items()
                if d in disks and e.get("model_proximal") is not None]
        row(f"  the same by the proximal onset alone (the former method), {name}", "-",
            _mw(prox, ".3f", 1 / MM) + " mm", f"<= {t['diameter'] / MM:.2f} mm", bool(prox) and max(prox) <= t["diameter"])
    locked = [abs(e["model"] - e["effective"]) for e in entries if e.get("model_label") == "model:distal"]
    row(f"  the model diameter on the {len(locked)} of {len(entries)} logs that lock (the full-contact onset), "
        "every disk", "-",
        _mw(locked, ".3f", 1 / MM) + " mm", f"<= {t['diameter'] / MM:.2f} mm", bool(locked) and max(locked) <= t["diameter"])
    plain = [abs(e["model_plain"] - e["effective"]) for s in per_seed for e in s["diameter"].values()
             if e.get("model_plain") is not None]
    n_out = sum(1 for s in per_seed for e in s["diameter"].values() if "model_plain" in e and e["model_plain"] is None)
    row("  the same by the model without the relaxation correction, every disk", "-",
        _mw(plain, ".3f", 1 / MM) + f" mm; {n_out} outside the model's range",
        f"<= {t['diameter'] / MM:.2f} mm", bool(plain) and max(plain) <= t["diameter"])
    z = [abs(e["model"] - e["effective"]) / e["model_sigma"] for s in per_seed for e in s["diameter"].values()
         if e["model"] is not None and e["model_sigma"]]
    row("  model diameters within their stated 2 sigma", "-", f"{np.mean(np.array(z) <= 2.0):.0%} of {len(z)}" if z else "-",
        "~95 %", None)
    rel = [e["relax"] for s in per_seed for e in s["diameter"].values() if "relax" in e]
    row("  relaxation offset at the onset against the twin's creep (free-path fit, every disk)", "-",
        _mw([abs(a - c) for a, _, c in rel], ".1f", 1e6) + f" um; |offset| {_mw([abs(c) for *_, c in rel], '.0f', 1e6)} um; "
        f"within 2 sigma {np.mean([abs(a - c) <= 2 * b for a, b, c in rel]):.0%}" if rel else "-", "-", None)
    # the two regression bases, each on its calibration disks and on disks / seeds not used
    for basis, cal_name, cal_thesis, new_name, err_cal, err_new in (
            ("polynomial", f"diameter by regression, calibration disks ({n_fit} seeds)", "0.13 mm (III.E)",
             "diameter by regression, disks / seeds not used", err_reg_cal, err_reg_new),
            ("model", f"diameter by regression on the model's curve (basis='model'), calibration disks ({n_fit} seeds)",
             "-", "  the same, disks / seeds not used", err_regm_cal, err_regm_new)):
        row(cal_name, cal_thesis, _mw(err_cal, ".3f", 1 / MM) + " mm", f"<= {t['diameter'] / MM:.2f} mm",
            bool(err_cal) and max(err_cal) <= t["diameter"])
        row(new_name, "-", _mw(err_new, ".3f", 1 / MM) + " mm"
            + (f"; within 2 sigma {statistics.mean(reg_cover[basis]):.0%}" if reg_cover[basis] else ""),
            f"<= {t['diameter'] / MM:.2f} mm", bool(err_new) and max(err_new) <= t["diameter"])
    _finger_mean_rows(per_seed, n_fit, t["diameter"], row)
    row(f"contact forces at the end of clamping in full contact, against the estimate's reference (the locked "
        f"finger while the other is not, the two fingers' mean once both are: {both_locked} grasps; > 0.2 N; "
        f"{len(f_err)} readings)", "2 % (III.F, not validated)", _mw(f_err, ".1%"), f"<= {t['force_rel']:.0%}",
        bool(f_err) and max(f_err) <= t["force_rel"])
    row(f"  the same against the right finger alone (> 0.2 N; {len(f_err_right)} readings)", "-",
        _mw(f_err_right, ".1%"), f"<= {t['force_rel']:.0%}", bool(f_err_right) and max(f_err_right) <= t["force_rel"])
    row("  stated 1-sigma: share of those readings within 2 sigma of the reference", "-",
        f"{statistics.mean(f_cover):.0%}" if f_cover else "-", ">= 95 %",
        bool(f_cover) and statistics.mean(f_cover) >= 0.95)
    for name, v in by_phalanx.items():
        # the proximal force on 93 mm is the small rest (0.25-0.36 N) of a phalanx the distal one unloads:
        # its stated sigma, not only its error, is then several % of the reading
        row(f"  the same, {name} readings alone ({len(v)}): error; within 2 sigma; stated sigma / reading", "-",
            (_mw([e for e, _, _ in v], ".1%") + f"; {statistics.mean(c for _, c, _ in v):.0%}; median "
             f"{statistics.median(r for *_, r in v):.1%}") if v else "-", f"<= {t['force_rel']:.0%}",
            bool(v) and max(e for e, _, _ in v) <= t["force_rel"])
    half = [e["forces_half"] for s in per_seed for e in s["diameter"].values()
            if "forces_half" in e and e["forces_half"][1] > 0.2]
    h_err = [abs(p - r) / r for p, r, _ in half]
    row(f"contact forces at the end of clamping in half contact (grasps that do not lock), the leading finger's "
        f"proximal reading against its truth (> 0.2 N; {len(half)} readings; hinge factor from the free path); "
        f"within 2 sigma", "-", (_mw(h_err, ".1%") + f"; {statistics.mean(abs(p - r) <= 2 * sg for p, r, sg in half):.0%}")
        if half else "-", "-", None)
    # F^'s error where the contact forces use it, against the free path's (_force_entry)
    fe = np.array([e["force_err"] for s in per_seed for e in s["diameter"].values() if "force_err" in e])
    if fe.size:
        rms = np.sqrt(np.mean(fe ** 2, axis=0)) * 1e3
        row(f"  F^ - F at the lock (+-0.1 mm) against the clamping free path's mean and its last 1 mm ({len(fe)} "
            "logs; could the free path re-zero F^?): rms; correlation with the lock's", "-",
            f"{rms[0]:.1f} / {rms[1]:.1f} / {rms[2]:.1f} mN; r = {np.corrcoef(fe[:, 0], fe[:, 1])[0, 1]:+.2f} / "
            f"{np.corrcoef(fe[:, 0], fe[:, 2])[0, 1]:+.2f}", "-", None)
    # the same rig with symmetric fingers: both lock together, the estimate is their mean
    s_err: list[float] = []
    s_cover: list[bool] = []
    s_phal: dict[str, list[tuple[float, bool, float]]] = {"proximal": [], "distal": []}
    for s in per_seed:
        for e in s.get("symmetric", {}).values():
            if "forces" in e:
                _score_forces(e["forces"], s_err, s_cover, s_phal, [])
    row(f"contact forces, symmetric fingers ({', '.join(f'{d:.0f}' for d in SYMMETRIC_DISKS_MM)} mm; against the "
        f"two fingers' mean; > 0.2 N; {len(s_err)} readings): error; within 2 sigma", "2 % (III.F, not validated)",
        (_mw(s_err, ".1%") + f"; {statistics.mean(s_cover):.0%}") if s_err else "-", f"<= {t['force_rel']:.0%}",
        bool(s_err) and max(s_err) <= t["force_rel"])
    for name, v in s_phal.items():
        row(f"  the same, {name} readings alone ({len(v)}): error; within 2 sigma; stated sigma / reading", "-",
            (_mw([e for e, _, _ in v], ".1%") + f"; {statistics.mean(c for _, c, _ in v):.0%}; median "
             f"{statistics.median(r for *_, r in v):.1%}") if v else "-", f"<= {t['force_rel']:.0%}",
            bool(v) and max(e for e, _, _ in v) <= t["force_rel"])
    fails = [f for s in per_seed for f in s["failures"]]
    row("methods that failed outright", "-", str(len(fails)) + (f" ({fails[0]})" if fails else ""), "0", not fails)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 seeds per figure, a 2e6-sample throughput log")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per figure (default 20, --quick 3)")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="first seed of the range (default 0; e.g. 20 for seeds 20-39, which no figure was tuned on)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--fit-offset", choices=("auto", "yes", "no"), default="auto",
                    help="eq 19's constant offset d in every calibration (FIT_OFFSET; default the package's auto)")
    args = ap.parse_args(argv)
    global FIT_OFFSET
    FIT_OFFSET = args.fit_offset
    n_seeds = args.seeds or (3 if args.quick else 20)
    t_start = time.perf_counter()
    if args.first_seed < 0:
        ap.error(f"--first-seed must be >= 0, got {args.first_seed}")
    seeds = range(args.first_seed, args.first_seed + n_seeds)
    out = [f"# estimation figures (issue 7), eq 19's offset d: --fit-offset {FIT_OFFSET}; seeds {seeds.start}-{seeds.stop - 1}"]
    tasks = [(kind, s) for kind in ("default", "stress") for s in seeds]
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = pool.map(seed_figures, tasks, chunksize=1)
        reps_async = {kind: pool.apply_async(pose_repetitions, (kind, seeds.start)) for kind in ("default", "stress")}
        reps = {kind: r.get() for kind, r in reps_async.items()}
    for kind, factor in (("default", 1.0), ("stress", 2.0)):
        per_seed = [r for (k, _), r in zip(tasks, results) if k == kind]
        out.extend(report(kind, per_seed, reps[kind], factor))
    n = 2_000_000 if args.quick else 10_000_000
    out.append("\n## throughput and memory (default twin, analyze without design, subprocess; the machine may be "
               "shared)\n")
    # analyze(Log), the path of `sensgrip analyze` and of a log read from a file, is the figure (3 runs:
    # the first touch of new memory on this VM varies from run to run); analyze_arrays on the
    # caller's writeable arrays, which the result copies, is shown beside it
    for entry, runs in (("log", 3), ("arrays", 1)):
        for _ in range(runs):
            tp = throughput(n, entry)
            if "error" in tp:
                out.append(f"failed ({entry}): {tp['error']}")
                continue
            rate = tp["n"] / tp["wall_s"]
            label = "analyze(Log)" if entry == "log" else "analyze_arrays (copies the caller's arrays), informational"
            out.append(f"* {label}: {tp['n']:.3g} samples in {tp['wall_s']:.2f} s: {rate:.3g} samples/s (target >= 1e6: "
                       f"{'yes' if rate >= 1e6 else 'NO'}); peak RSS {tp['peak_bytes'] / 1e9:.2f} GB (target <= 2 GB: "
                       f"{'yes' if tp['peak_bytes'] <= 2e9 else 'NO'})")
    out.append(f"\n(total {time.perf_counter() - t_start:.0f} s)")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
