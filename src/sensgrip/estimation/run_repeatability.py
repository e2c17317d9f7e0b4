"""The band's run-repeatability term measured from the rig's own repeated runs.

Why
---
A calibration is fitted on one run of the stage; every later run's F^ may differ from it by an
error common to that run's samples (a re-zeroed encoder, a coil or amplifier that warmed, a
re-seated wire).  :func:`~sensgrip.estimation.force.estimate_force_with_uncertainty` adds that
error's variance, :attr:`ForceCalibration.run_repeatability_std`, to every sample.  Its default
(:data:`~sensgrip.estimation.force.RUN_REPEATABILITY_STD`, 4.6 mN) is the thesis's III.A spread of
X at 0.4 A in contact on 94 mm converted to force through eq 19: it mixes true differences of the
gripper between runs (another contact moment: the true X differs, so the true force differs
too, and F^ follows it) with errors of the reading, and only the latter is an error of F^.  So it
is a guess for any rig.  This module measures the term on the rig, from measured channels only
(``t_s``, the calibration's current channel, ``x_act_m``).

Method (:func:`run_repeatability_from_runs`)
---------------------------------------------
1. **Equal phase.**  The runs are repetitions of one command (Experiment 2 repeated, III.A), so
   sample k of every run is the same phase of the drive.  They are compared sample by sample on
   their common length; their time axes, measured from each run's start, must agree to within
   :data:`~sensgrip.estimation.force.SAMPLING_JITTER_RTOL` of a step, and their currents must be
   the same drive (median difference below :data:`DRIVE_RTOL` of the current's range).
2. **Where the truth repeats.**  In contact the truth differs from run to run (the disk is
   mounted again: its placement moves the contact moments, so the true force at a phase differs
   and F^ follows it).  With no contact the gripper's free path is the same linkage in every run,
   so there the true force at equal phase repeats, and what differs in F^ is an error of F^.  The
   free path of each run is found with the package's pose detector on F^ and X
   (:func:`~sensgrip.estimation.pose.detect_contact_onsets`, breakpoint method), less a guard of
   ``guard`` (0.2 mm, the detector's slope window) before each path's first onset; the samples
   free in every counted run are compared.
3. **What else differs between runs, and what is left out.**

   * *The first run's start state* (``warmup_runs``, default 1): the printed hinges creep (III.H)
     and a run inherits the creep the previous run left; the first run of a series starts from a
     rested gripper, every later one from the state a run like it left (with a relaxation time of
     seconds and runs of tens of seconds, the later runs' start states agree to e^(-T/tau)).  The
     first run's free path therefore truly differs from the others' (on the twin by ~4 mN, which F^
     follows exactly: its error differs by 0.01 mN) and is left out of the term; its mean
     deviation is reported (:attr:`RunRepeatability.warmup_offsets`).  The creep differences that
     remain between later runs are counted: conservative (a true difference read as an error).
   * *Per-sample noise* (encoder read noise and quantisation, a measured current's noise): it
     differs between runs too, but it is not a run-to-run error: it changes from sample to sample,
     and it is not what this term stands for (a shift shared by a run's samples; the modes of
     :func:`~sensgrip.estimation.force.force_error_modes` hold it as a column of ones).  Counting
     it would double-count whatever of it the band's other terms carry.  So each run's deviation
     from the runs' mean at equal phase is averaged over blocks of ``window`` (0.5 s: 10x the
     stage-dynamics derivative window and 5x the stage's 9.5 Hz period, well below the creep's
     seconds and the ~10 s free stretch of a 1.5-period grasp), and the white noise's share of a
     block mean, ``sigma_w^2 / n_block``, is subtracted.  ``sigma_w`` is measured on the same
     deviations from their first differences (``var(d[k+1] - d[k]) = 2 sigma_w^2`` for white
     noise; a slow difference cancels in them) and reported (:attr:`RunRepeatability.white_std`).
   * *Errors common to all runs* (the calibration's parameter errors, the amplifier's gain pattern,
     the encoder's periodic error at the same X) cancel in the deviations from the runs' mean:
     they are the band's other terms.

4. **The estimate.**  With ``m[r, b]`` the block means of run r's deviation, ``R`` counted runs and
   ``B`` blocks, ``V = mean_b sum_r m[r, b]^2 / (R - 1) - sigma_w^2 / n_block`` is unbiased for the
   run-to-run variance of the slowly varying error at a phase (a shift common to a run's samples,
   and any slow change within the run), averaged over the free path.  ``std = sqrt(V)``.
   Its uncertainty is counted conservatively with ``R - 1`` degrees of freedom (the blocks of one
   run share its shift, so they are not independent draws of it): ``std / sqrt(2 (R - 1))`` and the
   one-sided 95 % upper bound ``sqrt(V (R - 1) / chi2_0.05(R - 1))``.
5. **Resolution.**  With no run-to-run error, ``V + sigma_w^2 / n_block`` is the noise share times
   ``chi2(nu) / nu``, ``nu = B (R - 1)``; its 95 % point above the share is what the data cannot
   tell from zero, :attr:`RunRepeatability.resolution`.  A ``V`` at or below it (or negative) is
   *not resolved*: the result says so (``resolved`` False, ``std`` the non-negative point value)
   and :attr:`RunRepeatability.term`, the value for the calibration, is the resolution, an upper
   reading, never a negative or NaN.

Figures (``python benchmarks/estimation_figures.py``, each rig measured on its own 6-run 92 mm series,
1.5 periods): on the default twin 0.022 mN median (0.010-0.036 mN over seeds 0-19; 0.019 mN,
0.010-0.034 mN over seeds 20-39), against the
twin's run-to-run difference of F^ - F on the free path of ~0.01-0.03 mN per run
(``python benchmarks/band_repeatability.py``) and the thesis's 4.6 mN; the warm-up run stood
+4.2 mN off the others on every rig (creep), which F^ followed.  On the stress twin (shunt current,
0.5 mA per-sample noise: ``white_std`` 2.5 mN) the term is below its resolution (0.06 mN) on 19 of
20 rigs.  What a band with the measured term then lacks is stated there: the thesis's number had
been standing in for errors no other term of the band states (a commanded current's one-sample hold,
~1 N s/m of F^ - F per slider velocity; a shunt's per-sample noise), which a run-to-run term should
not hold.

Runs of a lab log (:func:`runs_from_pauses`)
---------------------------------------------
The twin's repeatability log lists each run's start in ``metadata["runs"]``
(:func:`sensgrip.experiments.split_runs`); a lab log (.mat, .csv) has no such metadata.  Its runs are found
from the pauses between them, which the protocol has anyway (each run starts from rest: the rig pauses
between runs, III.A): a gap in the time axis (the logger stopped: an interval longer than
:data:`RUN_GAP_FACTOR` times the median one) or a stretch of at least :data:`MIN_PAUSE` over which the
commanded current ``i_cmd_a`` stays constant (the drive held; a grasp's sine is never constant for a
single sample interval).  A measured current alone is noisy: its pauses are not searched, only the gaps.
The runs found are then held to the same checks as any (equal sampling, the same drive), so a wrong cut
is refused, not used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import InputError, LogFormatError
from sensgrip.estimation.force import (
    SAMPLING_JITTER_RTOL,
    ForceCalibration,
    RunTermSource,
    estimate_force_with_uncertainty,
)
from sensgrip.estimation.pose import CONTACT_THRESHOLD, METHODS, Path, detect_contact_onsets
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Pose
from sensgrip.units import MM
from sensgrip.validation import require_choice, require_integer, require_non_negative, require_positive

__all__ = [
    "DEFAULT_GUARD",
    "DEFAULT_WINDOW",
    "DRIVE_RTOL",
    "RunRepeatability",
    "MIN_PAUSE",
    "RUN_GAP_FACTOR",
    "run_repeatability_from_runs",
    "runs_from_pauses",
]

#: averaging block of the runs' deviations [s] (module notes, 3): 10x the 51 ms derivative window
#: of the stage-dynamics correction, 5x the stage's 9.5 Hz period, well below the hinges' creep time
#: (seconds) and the ~10 s contact-free stretch of a 1.5-period Experiment 2 grasp
DEFAULT_WINDOW = 0.5
#: travel left out before each path's first detected onset [m]: the pose detector's slope window
#: (the thesis's 0.2 mm interval), beyond the onsets' stated uncertainty (microns) and the disk
#: placement's shift of the touch from run to run
DEFAULT_GUARD = 0.2 * MM
#: largest median difference between a run's current and the first counted run's, as a share of
#: the current's range [-]: repetitions of one command agree to the reading's noise (a shunt's
#: 0.5 mA on a ~1 A range); another command is not a repetition
DRIVE_RTOL = 0.01
#: one-sided level of the upper bound and of the resolution [-]
_LEVEL = 0.05


@dataclass(frozen=True, slots=True)
class RunRepeatability:
    """The run-repeatability term measured from repeated runs (module notes).

    Parameters
    ----------
    std : float
        Point estimate of the run-to-run 1-sigma of F^'s slowly varying error at a phase [N], >= 0
        (0 when the variance came out negative).
    std_uncertainty : float
        Its standard uncertainty, ``std / sqrt(2 dof)`` [N].
    dof : int
        Degrees of freedom of the variance: the counted runs less one.
    upper_95 : float
        One-sided 95 % upper confidence bound of the term [N].
    resolution : float
        The smallest term the data can tell from zero at 95 % [N] (module notes, 5).
    resolved : bool
        Whether ``std`` stands above ``resolution``.
    white_std : float
        Per-sample noise of F^ that differs between runs, 1 sigma [N]: measured, not counted.
    run_offsets : tuple of float
        Each counted run's mean deviation from the runs' mean over the compared samples [N].
    warmup_offsets : tuple of float
        The same for each warm-up run left out, against the counted runs' mean [N] (NaN where a
        warm-up run is in contact at every compared sample).
    n_runs : int
        Runs counted (warm-up runs excluded), >= 2.
    n_warmup : int
        Leading runs left out.
    n_samples : int
        Contact-free samples per run compared (the blocks' samples).
    n_blocks : int
        Averaging blocks per run.
    window : float
        Averaging block [s].
    region_x : tuple of float
        Range of the slider position over the compared samples [m].
    region : str
        Which region was compared, in words.
    """

    std: float
    std_uncertainty: float
    dof: int
    upper_95: float
    resolution: float
    resolved: bool
    white_std: float
    run_offsets: tuple[float, ...]
    warmup_offsets: tuple[float, ...]
    n_runs: int
    n_warmup: int
    n_samples: int
    n_blocks: int
    window: float
    region_x: tuple[float, float]
    region: str

    def __post_init__(self) -> None:
        owner = "RunRepeatability"
        for name in ("std", "std_uncertainty", "upper_95", "resolution", "white_std", "window"):
            v = getattr(self, name)
            if not (isinstance(v, float) and math.isfinite(v) and v >= 0.0):
                raise InputError(f"{owner}: {name} must be a finite float >= 0, got {v!r}")
        require_integer(owner, "n_runs", self.n_runs, low=2)
        require_integer(owner, "dof", self.dof, low=1)
        for name in ("n_warmup", "n_samples", "n_blocks"):
            require_integer(owner, name, getattr(self, name), low=0)
        if len(self.run_offsets) != self.n_runs or len(self.warmup_offsets) != self.n_warmup:
            raise InputError(f"{owner}: run_offsets must hold n_runs values and warmup_offsets n_warmup, got "
                             f"{len(self.run_offsets)} and {len(self.warmup_offsets)}")

    @property
    def term(self) -> float:
        """The value for :attr:`ForceCalibration.run_repeatability_std` [N]: ``std`` when resolved, else
        ``resolution`` (an upper reading of a term the data cannot tell from zero)."""
        return self.std if self.resolved else self.resolution

    @property
    def summary(self) -> str:
        """One line: the term, its uncertainty, the runs and the region it came from."""
        mn = 1e3
        if self.resolved:
            head = (f"run repeatability {self.std * mn:.3g} +- {self.std_uncertainty * mn:.2g} mN (1 sigma; 95 % upper "
                    f"{self.upper_95 * mn:.3g} mN, {self.dof} dof)")
        else:
            head = (f"run repeatability below the resolution {self.resolution * mn:.2g} mN (point {self.std * mn:.2g} mN; "
                    f"95 % upper {self.upper_95 * mn:.3g} mN, {self.dof} dof)")
        warm = ""
        if self.n_warmup:
            offs = ", ".join("n/a" if not math.isfinite(v) else f"{v * mn:+.2g}" for v in self.warmup_offsets)
            warm = f" after {self.n_warmup} warm-up run{'s' if self.n_warmup > 1 else ''} (offset {offs} mN, not counted)"
        return (f"{head} from {self.n_runs} runs{warm}, {self.n_samples} contact-free samples each at X "
                f"{self.region_x[0] / MM:.2f} to {self.region_x[1] / MM:.2f} mm; per-sample noise {self.white_std * mn:.2g} mN "
                "not counted")

    def source(self, path: str = "", sha256: str = "") -> RunTermSource:
        """The calibration's record of this measurement (format 7's ``[run_repeatability]``)."""
        return RunTermSource(kind="measured", path=path, sha256=sha256, n_runs=self.n_runs, n_samples=self.n_samples,
                             dof=self.dof, upper_95=self.upper_95, resolved=self.resolved, summary=self.summary)


def _free_mask(owner: str, k: int, t: np.ndarray, force: np.ndarray, x: np.ndarray, method: str,
               guard: float) -> np.ndarray:
    """Samples of one run with no contact, ``guard`` before each path's first onset left out.

    A run in which the detector finds no onset is either free throughout or in contact throughout
    (an onset is a change of slope); the second is told by its drive stiffness, the slope of F^ on X,
    above the thesis's contact level :data:`~sensgrip.estimation.pose.CONTACT_THRESHOLD`.
    """
    result = detect_contact_onsets(t, force, x, method=method)
    if not result.onsets and float(np.ptp(x)) > 0.0:
        slope = float(np.polyfit(x, force, 1)[0])
        if slope > CONTACT_THRESHOLD:
            raise InputError(f"{owner}: runs[{k}] shows no contact onset but a drive stiffness of {slope:.4g} N/m over "
                             f"its whole stroke, above the {CONTACT_THRESHOLD:g} N/m contact level (III.E): it seems "
                             "never to leave contact; the term is measured where the gripper is free: record grasps "
                             "that open the gripper (e.g. Experiment 2 over 1.5 periods)")
    free = np.asarray(result.pose) == int(Pose.NO_CONTACT)
    path = np.asarray(result.path)
    for code, p in ((1, Path.CLAMPING), (-1, Path.RELEASING)):
        xs = [o.x for o in result.onsets if o.path == p]
        if xs:
            free &= ~((path == code) & (x > min(xs) - guard))
    return free


def _chi2_ppf(q: float, dof: float) -> float:
    from scipy.stats import chi2  # slow to import; only this measurement needs it

    return float(chi2.ppf(q, dof))


def run_repeatability_from_runs(runs: Sequence[Log], calibration: ForceCalibration, *, warmup_runs: int = 1,
                                window: float = DEFAULT_WINDOW, guard: float = DEFAULT_GUARD,
                                method: str = "breakpoint") -> RunRepeatability:
    """Measure the band's run-repeatability term from repeated runs of one command (module notes).

    Pure: reads only ``t_s``, the calibration's current channel and ``x_act_m`` of each run.

    Parameters
    ----------
    runs : sequence of Log
        The runs of a repeatability series in the order they were run (e.g.
        ``sensgrip.experiments.split_runs`` of an Experiment 2 repeated, III.A), each from the
        command's start, with contact-free stretches (a grasp that opens the gripper, 1.5 periods).
    calibration : ForceCalibration
        The stage's calibration: F^ is computed with it as the band would (its current channel, and
        its stage dynamics when it holds them).
    warmup_runs : int
        Leading runs left out (module notes, 3: the first run starts from a rested gripper), >= 0.
    window : float
        Averaging block of the runs' deviations [s], > 0.
    guard : float
        Travel left out before each path's first onset [m], >= 0.
    method : {"breakpoint", "threshold"}
        Pose method that finds the contact-free samples.

    Returns
    -------
    RunRepeatability
        ``term`` is the value for the calibration; ``summary`` says what it came from.

    Raises
    ------
    InputError
        Fewer than ``warmup_runs + 2`` runs; runs not sampled alike or not driven alike; runs that
        share no contact-free stretch of two blocks.
    LogFormatError
        If a run lacks ``x_act_m`` or the calibration's current channel (the message lists what it holds).
    """
    owner = "run_repeatability_from_runs"
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    if isinstance(runs, Log) or not isinstance(runs, Sequence):
        raise InputError(f"{owner}: runs must be a sequence of Logs, one per run (split a repeatability log with "
                         f"sensgrip.experiments.split_runs), got {type(runs).__name__}")
    warm = require_integer(owner, "warmup_runs", warmup_runs, low=0)
    window = require_positive(owner, "window", window, "s")
    guard = require_non_negative(owner, "guard", guard, "m")
    method = require_choice(owner, "method", method, METHODS)
    if len(runs) < warm + 2:
        raise InputError(f"{owner}: runs holds {len(runs)} run(s); the spread between runs needs at least "
                         f"{warm + 2} ({warm} warm-up run{'s' if warm != 1 else ''} left out + 2 counted)")
    for k, r in enumerate(runs):
        if not isinstance(r, Log):
            raise InputError(f"{owner}: runs[{k}] must be a sensgrip Log, got {type(r).__name__}")
        try:
            r.require(calibration.current_channel, "x_act_m")
        except LogFormatError as exc:
            raise LogFormatError(f"{owner}: runs[{k}]: {exc} (the calibration reads {calibration.current_channel})"
                                 ) from None
    n = min(r.n_samples for r in runs)
    if n < 3:
        raise InputError(f"{owner}: the shortest run has {n} sample(s); runs of one grasp hold thousands")
    t_rel = [r.time[:n] - r.time[0] for r in runs]
    dt = float(t_rel[0][-1]) / (n - 1)
    if not dt > 0.0:
        raise InputError(f"{owner}: runs[0]'s time does not advance (t_s from {float(runs[0].time[0])!r} s)")
    for k in range(1, len(runs)):
        worst = float(np.max(np.abs(t_rel[k] - t_rel[0])))
        if worst > SAMPLING_JITTER_RTOL * dt:
            raise InputError(f"{owner}: runs[{k}] is not sampled as runs[0]: its times from its start differ by up to "
                             f"{worst!r} s (more than {SAMPLING_JITTER_RTOL:.0%} of the {dt!r} s step); equal phase needs "
                             "runs of one command at one rate")
    currents = np.array([r.channel(calibration.current_channel)[:n] for r in runs])
    ref = currents[warm]
    span = float(np.ptp(ref))
    for k in range(len(runs)):
        diff = float(np.median(np.abs(currents[k] - ref)))
        if diff > DRIVE_RTOL * max(span, 1e-12):
            raise InputError(f"{owner}: runs[{k}] is not driven as runs[{warm}]: its {calibration.current_channel} "
                             f"differs by {diff:.3g} A (median) on a {span:.3g} A range (more than "
                             f"{DRIVE_RTOL:.0%}); give repetitions of one command")
    forces, free, xs = [], [], []
    for k, r in enumerate(runs):
        x = r.channel("x_act_m")[:n]
        t = r.time[:n]
        f = np.array(estimate_force_with_uncertainty(calibration, currents[k], x, t).force)
        forces.append(f)
        xs.append(x)
        free.append(_free_mask(owner, k, t, f, x, method, guard))
    fc = np.array(forces[warm:])
    common = np.logical_and.reduce(free[warm:])
    nw = max(2, int(round(window / dt)))
    blocks = []
    for seg in np.split(np.flatnonzero(common), np.flatnonzero(np.diff(np.flatnonzero(common)) > 1) + 1):
        for a in range(0, seg.size - nw + 1, nw):
            blocks.append(seg[a:a + nw])
    if len(blocks) < 2:
        raise InputError(f"{owner}: the runs share {int(common.sum())} contact-free sample(s) "
                         f"({int(common.sum()) * dt:.3g} s), fewer than two {window:g} s blocks; the term is measured "
                         "where the gripper is free (no contact) in every run: record grasps that open the gripper "
                         "(e.g. Experiment 2 over 1.5 periods)")
    r_count = fc.shape[0]
    dev = fc - fc.mean(axis=0)  # each run against the runs' mean at equal phase
    idx = np.concatenate(blocks)
    means = np.array([[float(np.mean(dev[j, b])) for b in blocks] for j in range(r_count)])
    between = float(np.mean(np.sum(means ** 2, axis=0) / (r_count - 1)))
    # white noise from first differences inside the blocks (a slow difference cancels in them)
    diffs = np.concatenate([np.diff(dev[:, b], axis=1) for b in blocks], axis=1)
    white_var = float(np.sum(diffs ** 2)) / (2.0 * (r_count - 1) * diffs.shape[1])
    share = white_var / nw
    var = between - share
    nu = len(blocks) * (r_count - 1)
    res_var = share * (_chi2_ppf(1.0 - _LEVEL, nu) / nu - 1.0)
    dof = r_count - 1
    std = math.sqrt(max(var, 0.0))
    resolved = var > res_var
    upper = math.sqrt(max(var, res_var) * dof / _chi2_ppf(_LEVEL, dof))
    mean_all = fc.mean(axis=0)
    warm_offsets = []
    for k in range(warm):
        sel = idx[free[k][idx]]
        warm_offsets.append(float(np.mean(forces[k][sel] - mean_all[sel])) if sel.size else float("nan"))
    x_mean = np.mean(np.array(xs[warm:]), axis=0)[idx]
    region = (f"no contact ({method} pose detector on F^ and X, {guard / MM:g} mm before each path's first onset "
              f"left out) in every counted run: {len(blocks)} blocks of {nw * dt:g} s")
    return RunRepeatability(
        std=std, std_uncertainty=std / math.sqrt(2.0 * dof), dof=dof, upper_95=upper, resolution=math.sqrt(res_var),
        resolved=bool(resolved), white_std=math.sqrt(white_var),
        run_offsets=tuple(float(np.mean(dev[j, idx])) for j in range(r_count)),
        warmup_offsets=tuple(warm_offsets), n_runs=r_count, n_warmup=warm, n_samples=int(idx.size),
        n_blocks=len(blocks), window=float(nw * dt), region_x=(float(x_mean.min()), float(x_mean.max())), region=region)


#: a sample interval longer than this many times the log's median interval is a pause between runs [-]
#: (the logger stopped; the twin's repeatability log skips its 1 s pauses: 1000 intervals at 1 kHz)
RUN_GAP_FACTOR = 10.0
#: a stretch of constant commanded current at least this long is a pause between runs [s]: 5 periods of
#: the stage's 9.5 Hz ringing, far longer than any constant stretch of a grasp's sine (none), far shorter than
#: the twin's 1 s pause (protocols.Repeatability.pause)
MIN_PAUSE = 0.5


def runs_from_pauses(log: Log) -> list[Log]:
    """Cut a repeatability series logged on one time axis into its runs at the pauses between them.

    A pause is a gap in the time axis (an interval above :data:`RUN_GAP_FACTOR` times the median) or, when
    the log has the commanded current ``i_cmd_a``, a stretch of at least :data:`MIN_PAUSE` over which it
    stays constant (module notes, "Runs of a lab log"); the pause's samples belong to no run.

    Parameters
    ----------
    log : Log
        The series, e.g. Experiment 2 repeated (III.A) as a logger records it.

    Returns
    -------
    list of Log
        The runs in time order, each with ``metadata["repetition"]`` its index (at least two).

    Raises
    ------
    InputError
        If the log shows fewer than two runs: the message says how a lab log marks its runs.
    """
    owner = "runs_from_pauses"
    if not isinstance(log, Log):
        raise InputError(f"{owner}: log must be a sensgrip Log, got {type(log).__name__}")
    t = log.time
    n = t.size
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    # boundaries between runs: [stop of a run, start of the next) in samples
    cuts = [(int(k) + 1, int(k) + 1) for k in np.flatnonzero(np.diff(t) > RUN_GAP_FACTOR * dt)]
    if "i_cmd_a" in log.measured_names and n > 1:
        i = log.channel("i_cmd_a")
        moving = np.r_[True, i[1:] != i[:-1]]  # a sample whose command differs from the one before
        starts = np.flatnonzero(moving)
        stops = np.r_[starts[1:], n]  # runs of one value: [start, stop)
        for a, b in zip(starts, stops):
            if (t[b - 1] - t[a]) >= MIN_PAUSE and 0 < a and b < n:  # a pause lies between two runs
                cuts.append((int(a) + 1, int(b)))  # the first sample of the hold still ends the run
    cuts.sort()
    runs: list[Log] = []
    begin = 0
    meta = dict(log.metadata)
    meta.pop("runs", None)
    for stop, nxt in [*cuts, (n, n)]:
        if stop - begin >= 2:
            part = slice(begin, stop)
            runs.append(Log(t[part], {k: v[part] for k, v in log.channels.items()}, dict(log.units),
                            {**meta, "repetition": len(runs)}))
        begin = max(begin, nxt)
    if len(runs) < 2:
        raise InputError(
            f"{owner}: the log shows {len(runs)} run(s): a lab log marks its runs by pausing between them, either "
            f"stopping the logger (a gap in t_s above {RUN_GAP_FACTOR:g} sample intervals) or holding the commanded "
            f"current i_cmd_a constant for at least {MIN_PAUSE:g} s between runs (or split it with "
            "sensgrip.experiments.split_runs on a log whose metadata 'runs' lists each run's start)")
    return runs
