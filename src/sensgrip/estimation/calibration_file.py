"""A stage's actuator-force calibration: fitted from an Experiment 1 log, kept in a TOML file.

:func:`calibrate_log` checks that an Experiment 1 log can calibrate eq 19 at all (at least two
hung loads, enough current steps per load, a current that changes) and fits eq 20 with
:func:`sensgrip.estimation.calibration.fit_calibration_from_log`.  :func:`write_calibration`
writes the result as TOML (SI units throughout, the stage it belongs to, the log it came from
with a SHA-256 of its bytes, the parameters with their covariance, the residual band), whole or
not at all; :func:`read_calibration` reads it back and refuses, in one line, a file with a
missing or malformed field or one that belongs to another stage.

File layout (every number SI; the unit is in the key or the comment)::

    kind = "sensgrip actuator-force calibration"
    format_version = 8
    stage = "stage"
    current_channel = "i_vcm_a"
    n_samples = 24
    residual_std_n = 0.018
    residual_band_n = 0.040
    current_rel_uncertainty = 0.0133
    current_noise_std_a = 0.0005  # white noise of the current reading per log sample (optional: 0 when absent)
    current_noise_origin = "measured on ..."  # where current_noise_std_a came from
    encoder_count_m = 1e-06  # format 8: the position reading's count (the unresolved motion's noise floor)
    encoder_count_origin = "measured: the quantum of x_act_m ..."  # where encoder_count_m came from
    n_raw_samples = 72000   # optional: a raw log's samples the rows were averaged from
    rows_origin = "72000 raw samples reduced to 24 settled rows, ..."   # optional
    notes = ["..."]         # optional: remarks on the fit (e.g. a stage compared with the thesis's)

    [source]
    path = "cal.npz"
    sha256 = "..."

    [params]
    a = 3468.4         # N/(A m^2)
    b = -52.75         # N/(A m)
    c = 4.927          # N/A
    k = 625.5          # N/m
    x0_m = 0.0
    offset_n = 0.0

    [covariance]
    names = ["a", "b", "c", "k"]
    matrix = [[...], ...]

    [offset_choice]              # format 5: how eq 19's offset d was chosen (calibration.OffsetChoice)
    mode = "auto"                # auto | yes | no
    fitted = false
    z = 0.54                     # auto only: d / sigma_d of the fit with d
    p_value = 0.59               # two-sided, under d = 0
    level = 0.01
    reference = "normal"         # or "t(k)" for eq 20

    [gain_error]                 # gain_model = "kriging" (default) only
    rho = 0.02                   # [-]
    length_scale_a = 0.3
    white_std_n = 0.0005
    current_noise_n_per_a = 0.003
    encoder_periods_m = [0.000125]   # format 3; [] = independent rows
    fit_offset = false
    location_passes = [7, 5]     # format 5: passes of each row-location round
    dropped_rounds = []          # format 5: rounds whose located rows did not settle, and why

    [encoder_lines]              # format 6, calibrate_log(periods_from=) only: how encoder_periods_m was chosen
    base_m = [0.000125]          # the lines two strokes of the grasp confirmed (kept untested)
    tested_m = [0.00025, 7.4e-05]   # candidates (one-stroke lines, octaves of the base lines)
    step = [0, 0]                # forward step of each test
    gain = [13.6, -5.1]          # rise of the rows' restricted log-likelihood [log-units]
    threshold = [3.32, 3.32]     # the likelihood-ratio test's at 1 %, Bonferroni over the step's candidates
    accepted = [true, false]

    [run_repeatability]          # format 7: where run_repeatability_std_n came from (force.RunTermSource)
    source = "measured"          # thesis | given | measured | unknown
    path = "rep.npz"             # measured only: the repeatability log, its SHA-256, what was counted
    sha256 = "..."
    n_runs = 5
    n_samples = 9000
    dof = 4
    upper_95_n = 4.1e-05
    resolved = true
    summary = "run repeatability 0.0165 +- 0.0058 mN (1 sigma; ...)"

    [dynamics]                   # calibrate --frf only: the stage's moving mass and damping (force.StageDynamics)
    moving_mass_kg = 0.172
    damping_n_s_per_m = 0.595
    rel_uncertainty = 0.1
    source = "chirp.npz"
    delay_s = 0.001034           # the FRF's pure delay of the position behind the logged current
    delay_std_s = 1.0e-05
    delay_source = "chirp"       # chirp | given | not identified

    [rows]                       # the calibration rows; the parameters are rebuilt from them
    current_a = [...]
    position_m = [...]
    force_n = [...]
    located_position_m = [...]   # format 4, with encoder periods: the rows' located true positions

A log of raw samples
--------------------
An Experiment 1 log as a logger records it (every sample of every dwell) is reduced to one settled row
per (load, current) step by :func:`settled_calibration_rows` (``calibrate_log(raw_samples="auto")``, the
default, when :func:`holds_raw_samples`): eq 19 is static, and fitted sample by sample the ringing after
each step (9.5 Hz, 1/(zeta w) 0.56 s bare, 0.9 s with 100 g) put K 12 % low, 93 sigma, on a twin log.
Each row is the mean of its step's last :data:`SETTLED_AVERAGE` s after :data:`SETTLE_TIME_CONSTANTS`
ringing time constants at the step's load, by the average the twin's own settled rows use
(:func:`sensgrip.estimation.calibration.settled_means`); a step too short for that is refused by name.  The
current reading's per-sample noise is measured on the raw samples before they are averaged.  The
reduction is recorded (``n_raw_samples``, ``rows_origin``; optional keys, so a format-7 reader ignores
them; they do not enter the numbers).

Physical checks (the decision)
------------------------------
A fitted K <= 0 is refused (a guide spring restores: the cause is an encoder that counts the other way,
+X must be the direction a positive current pushes, the one that closes the gripper), as is c <= 0 (a
current of the other sign).  K is compared with the stage preset the calibration names (``stage``, a
name of :func:`sensgrip.design.stage.list_stage_presets`, the thesis's ``"stage"`` by default): outside
:data:`PRESET_STIFFNESS_FACTOR` (2) of the preset's measured stiffness it is **refused**, since the file
then claims a stage its own data contradict; K goes with the leaves' thickness cubed (eqs 2-3), so a rig
built to the preset differs by far less, while a units slip is a factor of 9.81 or 1000.  When K and c are
both about g times the preset's and the thesis VCM's, the message names the newtons-for-kilograms
mix-up.  A stage named as no preset (a rig of another design) is not held to a preset: the same
comparison with the thesis's stage is only a note (``notes``), and a force constant off the thesis VCM's
by more than the factor is always a note only (the stage preset holds the stage, not its motor).

The encoder's count
-------------------
The noise floor of the motion the derivative filters do not resolve is five times the position
reading's quantisation noise (:mod:`sensgrip.estimation.force`, "Motion the filters do not resolve"),
so the count belongs to the rig, not to the code: :func:`calibrate_log` measures it on the first log of
raw samples it has (the calibration log's own, else ``periods_from``, else ``noise_from``) with
:func:`encoder_count_from_log`, and the file keeps it with its source (``encoder_count_m``,
``encoder_count_origin``).  A quantised reading gives its quantum (:func:`position_quantum`: the greatest
step of which 99 % of the nonzero sample-to-sample differences are integer multiples, within 2 % of it;
the twin's reading: 1 um); one that is not quantised, or whose noise exceeds 2/3 of its count, gives the
count of the same noise, ``sqrt(12)`` times its white noise (MAD of fourth differences); a log of step
averages (the twin's settled rows: means, not counts) cannot show it and keeps the thesis's 1 um, its
source saying so, as does a reading with neither steps nor measurable noise.  Read back, the count must lie in :data:`sensgrip.estimation.force.ENCODER_COUNT_RANGE`
(1 nm to 0.1 mm): a 1 m count is a units slip, refused by name.

The encoder's period comes from another log of the same rig (:func:`encoder_periods_from_log` on
a grasp): the rows' own positions cannot tell it (:mod:`sensgrip.estimation.gain_error`,
"Encoder"), and which of its lines the rows' likelihood supports is tested (:func:`encoder_lines_from_log`).
Files of format 1 to 7 are still read (1 to 7 without ``encoder_count_m``: the thesis's 1 um count, the
source saying it is the default; 1 to 6 without [run_repeatability]: the term's source is the
thesis's III.A default when the value is the thesis's, else "unknown"; format 5 also without
[encoder_lines]; 1 to 4 also without [offset_choice] and the location record: ``offset_choice`` None); a
format-2 kriging file was fitted with independent rows and is rebuilt with no period.  A [dynamics]
table without ``delay_s`` (written before the delay was stored, any format) reads tau = 0 with
``delay_source = "not identified"``: the estimate then pairs each position with the current of its
own sample, as it did when the file was written; recalibrate with ``--frf`` to learn the delay.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from sensgrip.errors import InputError, LogFormatError
from sensgrip.estimation.calibration import (
    OFFSET_CHOICES,
    OffsetChoice,
    fit_calibration_from_log,
    hung_weight_force,
    offset_test,
)
from sensgrip.estimation.gain_error import (
    LINE_TEST_LEVEL,
    GainErrorFit,
    LineSelection,
    LineTest,
    fit_gain_error,
    select_encoder_lines,
)
from sensgrip.estimation.force import (
    COMMANDED_CURRENT_REL_UNCERTAINTY,
    DEFAULT_ENCODER_COUNT_SOURCE,
    ENCODER_COUNT,
    ENCODER_COUNT_RANGE,
    OFFSET_NAME,
    PARAMETER_NAMES,
    ActuatorForceParams,
    RUN_REPEATABILITY_STD,
    RUN_TERM_SOURCES,
    ForceCalibration,
    RunTermSource,
    DELAY_SOURCES,
    StageDynamics,
    require_encoder_count,
)
from sensgrip.estimation.periodic_error import MAD_TO_SIGMA
from sensgrip.io._atomic import write_text_atomic
from sensgrip.io.log import Log
from sensgrip.validation import require_choice, require_number

__all__ = [
    "CALIBRATION_KIND",
    "CHANGE_SIGMAS",
    "CHANGE_TOL_MAX",
    "MIN_CALIBRATION_ROWS",
    "MIN_STEPS_PER_LOAD",
    "PERIOD_MIN_STROKE",
    "CalibrationFileError",
    "GAIN_MODELS",
    "PRESET_STIFFNESS_FACTOR",
    "RAW_SAMPLE_CHOICES",
    "SETTLED_AVERAGE",
    "SETTLE_TIME_CONSTANTS",
    "calibrate_log",
    "calibration_steps",
    "encoder_count_from_log",
    "position_quantum",
    "holds_raw_samples",
    "settled_calibration_rows",
    "dynamics_from_chirp",
    "encoder_lines_from_log",
    "encoder_periods_from_log",
    "ENCODER_PERIOD_BAND",
    "PERIOD_RULES",
    "file_sha256",
    "read_calibration",
    "write_calibration",
]

#: value of the ``kind`` key that marks a calibration file
CALIBRATION_KIND = "sensgrip actuator-force calibration"
#: version 2 adds the kriging gain-error model ([gain_error], [rows]) and residual_band_eq20_n;
#: version 3 adds gain_error.encoder_periods_m (required from version 3 on: a version-2 reader would
#: ignore it and rebuild other parameters, so it refuses the file by its version instead).
#: Version 1 and 2 files are still read: a version-2 kriging file was fitted with independent rows,
#: i.e. no encoder periods, and is rebuilt with none (the same numbers as when it was written)
#: version 4 adds rows.located_position_m, the rows' true positions the kriging fit located before it
#: correlated their encoder errors (:mod:`sensgrip.estimation.gain_error`, "Encoder"; written when the
#: fit has encoder periods); a version 3 file has none and is rebuilt on the readings, as it was fitted
#: version 5 adds [offset_choice] (how eq 19's offset d was chosen: OffsetChoice, with the test's z, p-value
#: and level under fit_offset="auto") and gain_error.location_passes / gain_error.dropped_rounds (the
#: row location's record of its search); all optional when read, so every version-4 file reads as before
#: version 6 adds [encoder_lines], how calibrate_log(periods_from=) chose encoder_periods_m (the base lines
#: and each candidate's likelihood test, gain_error.select_encoder_lines); optional when read and not used
#: by the numbers, so every version-5 file reads as before
#: version 7 adds [run_repeatability], the source of run_repeatability_std_n (force.RunTermSource: the thesis's
#: default, given, or measured from a repeatability log with its SHA-256 and what was counted); a file
#: before 7 has none: its source is the thesis's default when the value is the thesis's, else "unknown"
#: version 8 adds encoder_count_m and encoder_count_origin, the position reading's count (measured on the rig's
#: raw samples, encoder_count_from_log) that sets the unresolved motion's noise floor; required from 8 on
#: (a format-7 reader would ignore it and floor a 5 um rig's motion at 1 um's noise); a file before 8 has
#: none and reads the thesis's 1 um (force.ENCODER_COUNT), its source saying so
FORMAT_VERSION = 8
_READABLE_VERSIONS = (1, 2, 3, 4, 5, 6, 7, 8)
#: gain-error models of :func:`calibrate_log`
GAIN_MODELS = ("kriging", "constant")
#: a chirp's fitted delay below 0 by more than this many of its 1-sigma is refused as acausal [-]
#: (3: a 0.3 % false refusal of a stage with no delay, under the Jacobian's normal law)
DELAY_ACAUSAL_SIGMAS = 3.0
#: relative agreement required between a file's parameters and the kriging fit rebuilt from its
#: rows [-]: the rebuild repeats the same arithmetic, so only the 17-digit repr rounding remains
_REBUILD_RTOL = 1e-9
#: distinct current steps needed per load: K_f(X) is quadratic, so three positions per load
MIN_STEPS_PER_LOAD = 3
#: fewest calibration rows: twice the four eq 19 parameters, so the residual variance has >= 4 dof
MIN_CALIBRATION_ROWS = 8
# currents closer than this count as one step [A] (0.1 mA: far below the 0.1 A steps of Table 8,
# above the 61 uA LSB of the shunt ADC, so a measured current's noise does not create steps)
_STEP_TOL = 1.0e-4
# masses closer than this count as one load [kg] (0.1 g)
_LOAD_TOL = 1.0e-4
#: band of encoder periods searched by :func:`encoder_periods_from_log` [m], and the sliding
#: window and grid step of the search: those of the local stiffness at its 0.2 mm interval
#: (sensgrip.estimation.local_stiffness: 0.25 to 2.5 intervals, a 5-interval window, 40 steps
#: per interval), where the same periodic error is found and removed
ENCODER_PERIOD_BAND = (0.05e-3, 0.5e-3)
_PERIOD_WINDOW = 1.0e-3
_PERIOD_STEP = 5.0e-6
#: shortest monotonic stroke searched for the periods [m]: four periods of the longest one
PERIOD_MIN_STROKE = 2.0e-3
#: reversal of the position reading that ends a stroke [m]: 20 counts of the 1 um encoder, far
#: above its read noise (0.2-0.4 um rms) and far below a grasp's millimetre strokes
_PERIOD_HYSTERESIS = 20.0e-6


class CalibrationFileError(InputError):
    """A calibration file is missing a field, malformed, or belongs to another stage."""


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, 64 hex digits."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _levels(values: np.ndarray, tol: float) -> np.ndarray:
    """Distinct levels of ``values``, values closer than ``tol`` merged."""
    v = np.sort(values)
    if v.size == 0:
        return v
    return v[np.r_[True, np.diff(v) > tol]]


def _current_channel(log: Log) -> str:
    names = log.measured_names
    for name in ("i_vcm_a", "i_cmd_a"):
        if name in names:
            return name
    raise LogFormatError(
        f"the log has no current channel: need i_vcm_a (measured) or i_cmd_a (commanded); it holds "
        f"{', '.join(names) or 'no measured channel'}"
    )


#: fewest samples :func:`current_noise_from_log` measures on [-]: the MAD of n second differences has a
#: relative standard error of about 1.1 / sqrt(n) (Gaussian), so 1000 samples leave ~4 % on sigma_I
MIN_NOISE_SAMPLES = 1000
#: where calibrate_log's current noise came from when the current is the commanded one
COMMANDED_NOISE_SOURCE = "commanded current: no sensor noise"


def current_noise_from_log(log: Log, channel: str) -> tuple[float, int]:
    """White noise per sample of a current reading [A], measured on a log of raw samples.

    The second difference ``i[k+1] - 2 i[k] + i[k-1]`` of white noise of 1 sigma ``sigma_I`` has the
    standard deviation ``sqrt(6) sigma_I``, while a settled current step or a grasp's slow ramps give
    almost none (at 1 kHz a 1 A/s^2 change is 1 uA); its median absolute value, scaled to a standard
    deviation, ignores the few samples at each step's edge or a contact's transient.  What it measures is
    the reading's per-sample noise, which the step averages of the calibration rows do not show
    (:mod:`sensgrip.estimation.force`, "Current noise").

    Parameters
    ----------
    log : Log
        Raw samples of the rig (an Experiment 1 log before the step averaging, or a grasp), not the
        settled rows (``metadata["rows"]``: one mean per step).
    channel : str
        The current channel (``i_vcm_a``).

    Returns
    -------
    (float, int)
        ``sigma_I`` [A] and the number of second differences it was measured on.

    Raises
    ------
    InputError
        If the log holds step averages or fewer than :data:`MIN_NOISE_SAMPLES` + 2 samples.
    """
    i = _raw_channel("current_noise_from_log", log, channel, "scatter is the noise divided by the samples averaged",
                     "the noise measurement")
    return _reading_noise(i), int(i.size - 2)


def _raw_channel(owner: str, log: Log, channel: str, rows_hide: str, measurement: str) -> np.ndarray:
    """``channel`` of a log of raw samples, refused by name when the log holds step averages (whose
    ``rows_hide`` what ``measurement`` needs) or fewer than :data:`MIN_NOISE_SAMPLES` + 2 samples."""
    if not isinstance(log, Log):
        raise InputError(f"{owner}: log must be a sensgrip Log, got {type(log).__name__}")
    if log.metadata.get("rows") is not None:
        raise InputError(f"{owner}: the log holds step averages (metadata 'rows': {log.metadata.get('rows')!r}), whose "
                         f"{rows_hide}; give a log of raw samples (a grasp)")
    values = log.channel(channel)
    if values.size < MIN_NOISE_SAMPLES + 2:
        raise InputError(f"{owner}: the log has {values.size} samples of {channel}, fewer than the "
                         f"{MIN_NOISE_SAMPLES + 2} {measurement} needs")
    return values


def _reading_noise(i: np.ndarray) -> float:
    """White noise per sample of a reading [A]: the MAD of its second differences (current_noise_from_log)."""
    d2 = np.abs(i[2:] - 2.0 * i[1:-1] + i[:-2])
    return float(MAD_TO_SIGMA * np.median(d2) / math.sqrt(6.0))


def _measurable(log: Log) -> bool:
    """Whether a log holds raw samples a reading's noise (or count) can be measured on: the twin's and the
    CLI's calibration log holds one settled row per step (metadata "rows"), and a few dozen unmarked rows
    are rows too."""
    return log.metadata.get("rows") is None and log.n_samples >= MIN_NOISE_SAMPLES + 2


def _current_noise(log: Log, channel: str, noise_from: Log | None, periods_from: Log | None) -> tuple[float, str]:
    """calibrate_log's current noise and its source (:func:`calibrate_log`, ``noise_from``)."""
    if channel == "i_cmd_a":
        return 0.0, COMMANDED_NOISE_SOURCE
    for candidate, label in ((noise_from, "the noise_from log"), (log, "the calibration log"),
                             (periods_from, "the periods_from log")):
        # the calibration log and periods_from only when they hold raw samples; a noise_from that cannot be
        # measured on is refused
        if candidate is None or (candidate is not noise_from and not _measurable(candidate)):
            continue
        sigma, n = current_noise_from_log(candidate, channel)
        return sigma, f"measured on {label} ({n} second differences of {channel})"
    return 0.0, "not measured (the calibration log holds step averages; give noise_from a log of raw samples)"


# -- the position reading's count ------------------------------------------------------------------

#: a sample-to-sample difference of X below this share of the reading's largest |X| is round-off, not a
#: step [-] (float64 keeps a 10 mm position to 2e-18 m, a CSV of ten significant digits to 1e-12 m)
QUANTUM_ROUNDOFF_RTOL = 1.0e-9
#: a difference is an integer multiple of a candidate quantum q when it lies within this share of q of
#: one [-]: a float32 log keeps positions below 16 mm to half of 1e-9 m, so a difference errs by up to
#: 1e-9 m (1e-3 of a 1 um count, 1e-2 of a 0.1 um one), while a continuous reading's difference lands
#: that close to a multiple by chance with probability 0.04
QUANTUM_RTOL = 2.0e-2
#: share of the nonzero differences that must be integer multiples of the quantum [-]: odd samples (a
#: glitch spoils the two differences about it) may make up to 1 % of them; a continuous reading's 0.04
#: chance matches (QUANTUM_RTOL) never reach it
QUANTUM_MATCH_FRACTION = 0.99
#: order of the differences the position reading's white noise is measured on [-]: the slider's own
#: motion reaches the k-th difference as ``(2 pi f dt)^k`` of its amplitude, and the calibration log's
#: 9.5 Hz ringing after each step put 0.040 um into the MAD of the twin's true position's second
#: differences at 500 Hz, 1.3e-10 m into its fourth's (a 0.02 um white noise read 0.057 um on the second,
#: 0.0205 on the fourth); the current's steps are flat and keep the second (current_noise_from_log)
POSITION_NOISE_ORDER = 4
#: the most noise per count [-] at which a quantised reading's count, not its noise, sets the floor
#: (:func:`encoder_count_from_log`): the MAD of a quantised reading's fourth differences takes the values
#: 0.177 m counts (m their median, in counts); the twin's 1 um reading with 0.2 um of white noise reads
#: 0.35-0.53 on its grasps, with the stress twin's doubled noise 0.53 (0.3-0.5 count of white noise on the
#: 92 mm grasp's true position: 0.53), and 0.71 from ~0.6 count of white noise on, where the count's
#: 0.29 is no longer the larger part of the reading's noise
COUNT_NOISE_LIMIT = 2.0 / 3.0
#: fewest nonzero differences a quantum is measured on [-] (with fewer a 1 % share is not one sample)
MIN_QUANTUM_STEPS = 100
#: the quantum divides the reading's smallest regular step (the 2 % quantile of the nonzero differences,
#: above the 1 % that may be odd): the candidates are that step over 1 to this [-]
_QUANTUM_MAX_DIVISOR = 20
#: significant digits the measured quantum is kept to [-]: the least-squares quantum carries the
#: differences' round-off in its last digits (1.0000000000000002e-06 for a 1 um count); six keep the
#: datasheet's number, far finer than the floor it sets (five sigma, one digit)
QUANTUM_DIGITS = 6


def position_quantum(position: np.ndarray) -> tuple[float | None, int, int]:
    """The quantum of a position reading [m]: the greatest step of which its nonzero sample-to-sample
    differences are integer multiples, or None when the reading is not quantised.

    Rule: differences below :data:`QUANTUM_ROUNDOFF_RTOL` of the largest |X| are zero (round-off).  The
    candidates are the 2 % quantile of the nonzero differences (a regular step, above the odd 1 %) over
    n = 1 to 20; the largest candidate of which at least :data:`QUANTUM_MATCH_FRACTION` of the nonzero
    differences are integer multiples within :data:`QUANTUM_RTOL` of it (each candidate refined first by
    least squares over the differences it matches, twice) is refined by least squares over those
    differences (``q = sum(m d) / sum(m^2)``, m their multiples) and kept to
    :data:`QUANTUM_DIGITS` significant digits.  None when the reading has fewer than
    :data:`MIN_QUANTUM_STEPS` nonzero differences, when no candidate passes, or when the passing one lies
    below the finest count (:data:`~sensgrip.estimation.force.ENCODER_COUNT_RANGE`) or where its match
    tolerance would not exceed the round-off.  A reading quantised only by its file's digits (a continuous
    reading written with fewer digits than its noise) has a quantum here; :func:`encoder_count_from_log`
    tells it by its noise.

    Parameters
    ----------
    position : numpy.ndarray
        The reading X per sample [m], raw samples in time order.

    Returns
    -------
    (float or None, int, int)
        The quantum [m] (None: not quantised), the nonzero differences that are its integer multiples,
        and the nonzero differences.
    """
    x = np.asarray(position, dtype=float)
    d = np.abs(np.diff(x))
    roundoff = QUANTUM_ROUNDOFF_RTOL * float(np.max(np.abs(x))) if x.size else 0.0
    steps = d[d > roundoff]
    if steps.size < MIN_QUANTUM_STEPS:
        return None, 0, int(steps.size)
    base = float(np.quantile(steps, 2.0 * (1.0 - QUANTUM_MATCH_FRACTION), method="lower"))
    finest = max(ENCODER_COUNT_RANGE[0], roundoff / QUANTUM_RTOL)  # its match tolerance above the round-off
    for n in range(1, _QUANTUM_MAX_DIVISOR + 1):
        q = base / n
        if q < finest:
            break
        # the step's own round-off grows with the multiple (a float32 log's 1 um step reads 0.99977 um, 100
        # counts 2e-8 m off): the differences it matches refine it by least squares before it is judged
        for _ in range(2):
            m, on = _multiples(steps, q)
            if not on.any():
                break
            q = float(m[on] @ steps[on]) / float(m[on] @ m[on])
        m, on = _multiples(steps, q)
        hits = int(np.count_nonzero(on))
        if hits >= QUANTUM_MATCH_FRACTION * steps.size:
            q = float(m[on] @ steps[on]) / float(m[on] @ m[on])
            return float(f"{q:.{QUANTUM_DIGITS}g}"), hits, int(steps.size)
    return None, 0, int(steps.size)


def _multiples(steps: np.ndarray, q: float) -> tuple[np.ndarray, np.ndarray]:
    """Each step's nearest multiple of ``q`` and whether the step is that multiple (>= 1) within
    :data:`QUANTUM_RTOL` of q (a nonzero step far below q is no multiple of it)."""
    m = np.round(steps / q)
    return m, (m >= 1.0) & (np.abs(steps - m * q) <= QUANTUM_RTOL * q)


def encoder_count_from_log(log: Log) -> tuple[float, str]:
    """The position reading's count [m] and where it came from, measured on a log of raw samples.

    What the count is for: the noise floor of the motion the derivative filters do not resolve,
    five times the quantisation noise ``count / sqrt(12)`` (:mod:`sensgrip.estimation.force`, "Motion
    the filters do not resolve").  So:

    * a quantised reading (:func:`position_quantum`) whose measured noise is at most
      :data:`COUNT_NOISE_LIMIT` of a count: its quantum (the thesis rig's LM13: 1 um; the twin's
      reading, 1 um with 0.2 um of white noise before the rounding, reads 1 um);
    * a reading that is not quantised (an interpolated one), or whose noise exceeds that share of its
      count (a count finer than the noise: the noise, not the count, is what the short window passes;
      and a reading written with fewer digits than its noise shows the file's digit as its "quantum"):
      the count of the same noise, ``sqrt(12) sigma_x``, sigma_x the white noise measured like the
      current's (:func:`current_noise_from_log`) but on fourth differences
      (:data:`POSITION_NOISE_ORDER`: the slider's ringing after each step reaches the second ones), so
      the floor stays five of the reading's own sigma;
    * a reading with neither (no steps, and a white noise whose count would lie below the finest,
      :data:`~sensgrip.estimation.force.ENCODER_COUNT_RANGE`: a noiseless simulation, a reading held
      between updates): the thesis's 1 um (:data:`~sensgrip.estimation.force.ENCODER_COUNT`), the floor
      every calibration had before the count was measured, said so in the source.

    The floor of a quantised reading is its count's alone, ``count / sqrt(12)``, as the thesis's 1 um was
    (the twin's noise reads 0.35-0.53 count on its grasps, its total noise 0.35: the floor was tuned with
    it so); up to the limit the count's noise is the larger part, beyond it the floor takes the measured
    noise, a step of ~2.5x at the limit.

    Parameters
    ----------
    log : Log
        Raw samples of the rig with ``x_act_m`` (an Experiment 1 log before the step averaging, or a
        grasp), not settled rows (their means are not quantised).

    Returns
    -------
    (float, str)
        The count [m] and its source (one line, for the calibration file).

    Raises
    ------
    InputError
        If the log holds step averages, has fewer than :data:`MIN_NOISE_SAMPLES` + 2 samples, or its
        reading's count (or noise) lies above :data:`~sensgrip.estimation.force.ENCODER_COUNT_RANGE`
        (X in other units than metres, most likely).
    """
    owner = "encoder_count_from_log"
    x = _raw_channel(owner, log, "x_act_m", "means are not quantised", "the count's measurement")
    q, hits, n_steps = position_quantum(x)
    sigma = _position_noise(x)
    noise = f"white noise {sigma:.3g} m (MAD of {x.size - POSITION_NOISE_ORDER} fourth differences)"
    if q is not None and sigma <= COUNT_NOISE_LIMIT * q:
        count, source = q, (f"measured: the quantum of x_act_m ({hits} of its {n_steps} nonzero sample-to-sample "
                            f"differences are integer multiples of {q:.6g} m)")
    else:
        reading = ("not quantised" if q is None else
                   f"quantised at {q:.3g} m, finer than its noise (above {COUNT_NOISE_LIMIT:.2g} of a count)")
        count = math.sqrt(12.0) * sigma
        source = f"measured: x_act_m {reading}; sqrt(12) x its {noise}, the count of equal quantisation noise"
    low, high = ENCODER_COUNT_RANGE
    if count > high:
        raise InputError(f"{owner}: x_act_m's count {count:.3g} m (from: {source}) exceeds the coarsest encoder "
                         f"count, {high:g} m; is X in metres?")
    if count < low:
        return ENCODER_COUNT, (f"{DEFAULT_ENCODER_COUNT_SOURCE}: x_act_m is not quantised and its {noise} is below "
                               f"the finest count's ({low:g} m / sqrt(12))")
    return count, source


def _position_noise(x: np.ndarray) -> float:
    """White noise per sample of a position reading [m]: the MAD of its :data:`POSITION_NOISE_ORDER`-th
    differences, whose white-noise variance is ``C(2k, k) sigma^2`` (70 sigma^2 for k = 4)."""
    k = POSITION_NOISE_ORDER
    return float(MAD_TO_SIGMA * np.median(np.abs(np.diff(x, k))) / math.sqrt(math.comb(2 * k, k)))


def _encoder_count(log: Log, periods_from: Log | None, noise_from: Log | None) -> tuple[float, str]:
    """calibrate_log's encoder count and its source: measured on the first raw log of the rig given."""
    for candidate, label in ((log, "the calibration log"), (periods_from, "the periods_from log"),
                             (noise_from, "the noise_from log")):
        if candidate is None or not _measurable(candidate):
            continue
        count, source = encoder_count_from_log(candidate)
        return count, f"{source} (on {label})"
    return ENCODER_COUNT, (f"{DEFAULT_ENCODER_COUNT_SOURCE}: not measured (the calibration log holds step averages, "
                           "whose means are not quantised; give a raw log of the rig)")


# -- a raw Experiment 1 log: one settled row per step ---------------------------------------------

#: how :func:`calibrate_log` treats the log's samples: ``"auto"`` reduces a log of raw samples (its steps hold
#: a median of 2 samples or more, and it is not marked as settled rows) to one settled row per step
#: (:func:`settled_calibration_rows`), ``"reduce"`` always does, ``"fit"`` fits every sample as a row
RAW_SAMPLE_CHOICES = ("auto", "reduce", "fit")
#: ringing time constants 1/(zeta w) waited after a step before its samples count as settled [-]: e^-5 leaves
#: 0.7 % of the step's ringing (a 0.2 A step rings with 1.6 mm: 11 um left, whose mean over the 5 periods
#: averaged at least is below 0.7 um, under the encoder's 1 um count).  Experiment 1's 6 s dwell averaged over
#: its last 1 s waits 5 s, 5.6 time constants with 100 g hung (protocols.Calibration)
SETTLE_TIME_CONSTANTS = 5.0
#: settled end of a dwell averaged into its row [s]: Experiment 1's (sensgrip.experiments.protocols.Calibration
#: average, 1 s; the twin's settled rows are the same means, sensgrip.experiments.runner.settled_rows)
SETTLED_AVERAGE = 1.0
#: ringing periods an averaging window spans at least [-]: what is left of the ringing then averages to less
#: than 1 / (5 pi) = 6 % of its amplitude
MIN_AVERAGE_PERIODS = 5.0
#: a measured current's step starts where two samples differ by more than this many sigma of their
#: difference (sqrt(2) sigma_I) [-]: Gaussian noise crosses 8 sigma once in ~1e15 samples, and the shunt's
#: 0.5 mA per sample (twin) puts the threshold at 6 mA, far below Table 8's 0.1 A steps
CHANGE_SIGMAS = 8.0
#: largest change threshold of a measured current [A]: a fifth of Table 8's smallest step (0.1 A).  On settled
#: rows the second differences are whole steps, not noise; capped, consecutive rows stay separate steps and
#: such a log is never read as raw samples
CHANGE_TOL_MAX = 0.02
# a segment of a measured current shorter than this is the current loop's edge (it settles within
# milliseconds, 5.4), not a dwell: it joins the step it leads into [s]
_EDGE_SEGMENT = 0.01


def _ringing(hung_mass: float) -> tuple[float, float]:
    """The vertical stage's ringing with ``hung_mass`` [kg]: time constant 1/(zeta w) [s] and frequency [Hz].

    From the twin's stage (:class:`sensgrip.devices.stage.StageParams`: 9.5 Hz bare, zeta = 0.03, the
    damping c fixed by the bare stage): ``1/(zeta w) = 2 (m_s + m) / c``, 0.56 s bare and 0.9 s with 100 g
    hung (thesis 5.5.5; protocols.Calibration).
    """
    from sensgrip.devices.stage import StageParams, stage_eigenfrequency

    params = StageParams(hung_mass=max(float(hung_mass), 0.0))
    return 2.0 * params.total_mass / params.damping, stage_eigenfrequency(params)


def calibration_steps(log: Log, channel: str) -> tuple[np.ndarray, np.ndarray, str]:
    """The (load, current) steps of an Experiment 1 log of raw samples.

    A step is a run of constant commanded current (``i_cmd_a``, within 0.1 mA; used whenever the log has it,
    whichever current ``channel`` the fit reads) and constant ``load_mass_kg`` (within 0.1 g).  A measured
    current (``i_vcm_a`` only) is noisy: a step starts where two
    samples differ by more than :data:`CHANGE_SIGMAS` sigma of their difference (the reading's noise measured
    on the log itself, :func:`current_noise_from_log`'s estimate; at most :data:`CHANGE_TOL_MAX`) or the load
    changes; a segment shorter than
    10 ms (the current loop's edge) joins the step it leads into, and neighbouring segments at the same
    current and load (split by a spike) are one step.

    Parameters
    ----------
    log : Log
        The raw Experiment 1 log.
    channel : str
        The current channel the fit reads (``i_cmd_a`` or ``i_vcm_a``).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, str)
        Each step's first sample, its stop (one past its last sample), and how the steps were found.
    """
    if "i_cmd_a" in log.measured_names:
        channel = "i_cmd_a"  # the command steps exactly, whichever current the fit reads
    i, m = log.channel(channel), log.channel("load_mass_kg")
    n = i.size
    load_edge = np.abs(np.diff(m)) > _LOAD_TOL
    if channel == "i_cmd_a":
        edges = np.flatnonzero((np.abs(np.diff(i)) > _STEP_TOL) | load_edge) + 1
        bounds = np.r_[0, edges, n]
        how = f"runs of constant {channel} and load_mass_kg"
        return bounds[:-1], bounds[1:], how
    sigma = _reading_noise(i) if n >= 3 else 0.0
    tol = max(_STEP_TOL, min(CHANGE_SIGMAS * math.sqrt(2.0) * sigma, CHANGE_TOL_MAX))
    edges = np.flatnonzero((np.abs(np.diff(i)) > tol) | load_edge) + 1
    bounds = np.r_[0, edges, n]
    dt = float(np.median(np.diff(log.time))) if n > 1 else 0.0
    segments: list[list[int]] = []
    pending: int | None = None
    for start, stop in zip(bounds[:-1], bounds[1:]):
        if (stop - start) * dt < _EDGE_SEGMENT and stop < n:
            pending = start if pending is None else pending  # the edge joins the step it leads into
            continue
        segments.append([int(start if pending is None else pending), int(stop)])
        pending = None
    merged: list[list[int]] = []
    for seg in segments:
        if merged:
            prev = merged[-1]
            same_load = abs(float(m[seg[0]]) - float(m[prev[0]])) <= _LOAD_TOL
            if same_load and abs(float(np.median(i[seg[0]:seg[1]])) - float(np.median(i[prev[0]:prev[1]]))) <= tol:
                prev[1] = seg[1]
                continue
        merged.append(seg)
    how = (f"change detection on {channel}: a jump above {tol * 1e3:.3g} mA ({CHANGE_SIGMAS:g} sigma of a two-sample "
           f"difference, at most {CHANGE_TOL_MAX * 1e3:g} mA; {sigma * 1e3:.3g} mA per sample measured on the log) or "
           "a change of load_mass_kg")
    starts = np.array([s_ for s_, _ in merged], dtype=int)
    stops = np.array([e for _, e in merged], dtype=int)
    return starts, stops, how


def holds_raw_samples(log: Log, channel: str) -> bool:
    """Whether an Experiment 1 log holds raw samples (many per step) rather than one settled row per step.

    Not when it says it holds rows (``metadata["rows"]``, the twin's settled rows); else when its steps
    (:func:`calibration_steps`) hold a median of two samples or more: a settled-row log has one row per step
    (Table 8), a logger's record thousands.
    """
    if log.metadata.get("rows") is not None:
        return False
    starts, stops, _ = calibration_steps(log, channel)
    return bool(np.median(stops - starts) >= 2)


def settled_calibration_rows(log: Log, channel: str) -> tuple[Log, str]:
    """Reduce a raw Experiment 1 log to one settled row per (load, current) step.

    Eq 19 is static (:mod:`sensgrip.estimation.calibration`, "Quasi-static"): the ringing after each step
    (9.5 Hz bare, 1/(zeta w) = 0.56 s bare, 0.9 s with 100 g hung; :func:`_ringing`) would be fitted as
    if the stage stood still and the scatter of X in it biases K low (12 % on a raw twin log).  Each step
    (:func:`calibration_steps`) becomes the mean of its settled end, by the twin's own average
    (:func:`sensgrip.estimation.calibration.settled_means`): its last :data:`SETTLED_AVERAGE` s, but none
    of the first :data:`SETTLE_TIME_CONSTANTS` ringing time constants after the step began (at the step's
    hung load).  A step whose settled end spans fewer than :data:`MIN_AVERAGE_PERIODS` ringing periods is
    refused.

    Parameters
    ----------
    log : Log
        Raw samples of Experiment 1 (``x_act_m``, ``load_mass_kg`` and ``channel``).
    channel : str
        The current channel.

    Returns
    -------
    (Log, str)
        The rows (``metadata["rows"]`` says how they were made) and the same as one line.

    Raises
    ------
    InputError
        If a step dwells too short to settle (the message names the first such step and counts the others).
    """
    from sensgrip.estimation.calibration import settled_means

    owner = "calibrate_log"
    starts, stops, how = calibration_steps(log, channel)
    t, m, i = log.time, log.channel("load_mass_kg"), log.channel(channel)
    dt = float(np.median(np.diff(t)))
    n_avg = max(round(SETTLED_AVERAGE / dt), 1)
    windows: list[tuple[int, int]] = []
    short: list[str] = []
    waits = []
    for k, (start, stop) in enumerate(zip(starts, stops)):
        tau, freq = _ringing(float(m[start]))
        wait = SETTLE_TIME_CONSTANTS * tau
        need = MIN_AVERAGE_PERIODS / freq
        first = max(int(stop) - n_avg, int(np.searchsorted(t, t[start] + wait, side="left")))
        span = (int(stop) - first) * dt
        if int(stop) - first < 2 or span < need - 0.5 * dt:
            if not short:
                dwell = (int(stop) - int(start)) * dt
                short.append(
                    f"step {k + 1} of {starts.size} ({float(m[start]) * 1e3:.4g} g, {channel} = "
                    f"{float(np.median(i[start:stop])):.4g} A, t = {t[start]:.3f} to {t[stop - 1]:.3f} s) dwells "
                    f"{dwell:.3g} s, too short to settle: eq 19 is static, and with that load the stage rings at "
                    f"{freq:.2g} Hz decaying with 1/(zeta w) = {tau:.2g} s (thesis 5.5.5), so a step needs "
                    f"{SETTLE_TIME_CONSTANTS:g} time constants ({wait:.3g} s) to settle and {MIN_AVERAGE_PERIODS:g} "
                    f"ringing periods ({need:.2g} s) to average: a dwell of {wait + need:.3g} s")
            else:
                short.append("")
            continue
        windows.append((first, int(stop)))
        waits.append(wait)
    if short:
        others = f" ({len(short) - 1} other step(s) too)" if len(short) > 1 else ""
        raise InputError(f"{owner}: the log holds raw samples, reduced to one settled row per (load, current) step "
                         f"({how}); {short[0]}{others}. Hold each step longer (Experiment 1: 6 s) or give one "
                         "settled row per step")
    times, rows = settled_means(t, dict(log.channels), windows)
    summary = (f"{log.n_samples} raw samples reduced to {len(windows)} settled rows, one per (load, current) step "
               f"({how}): each the mean of its step's last {SETTLED_AVERAGE:g} s after {SETTLE_TIME_CONSTANTS:g} "
               f"ringing time constants ({min(waits):.2g} to {max(waits):.2g} s by the hung load)")
    meta = log.metadata.with_truth()  # a deep copy, as the twin's settled rows keep their runs' truth
    meta["rows"] = summary
    return Log(times, rows, dict(log.units), meta), summary


#: a fitted guide stiffness within this factor of the stage preset's counts as that stage [-]: K goes with the
#: leaves' thickness cubed and length to the -3 (eq 2-3), so a 10 % thicker leaf alone gives x1.33 and a
#: clamp 3 mm shorter x1.16: a rig built to the preset differs by well under 2, a units slip (g, 1000) by more
PRESET_STIFFNESS_FACTOR = 2.0
# both K and c within this factor of g times the reference's: the prescribed forces are g times too large
_G_PATTERN_FACTOR = 1.3


def _physical_checks(owner: str, params: ActuatorForceParams, stage: str) -> tuple[str, ...]:
    """Refuse a non-physical calibration; compare K with the stage preset ``stage`` names (module notes)."""
    from sensgrip.design.stage import list_stage_presets, load_stage
    from sensgrip.estimation.force import THESIS_ACTUATOR_FORCE
    from sensgrip.units import G0

    k, c = params.k, params.c
    if k <= 0.0:
        both = (" and the force constant c = {c:.4g} N/A is not positive either: both X and the current count the "
                "other way; negate both" if c <= 0.0 else "; negate x_act_m (X -> -X) and calibrate again")
        raise InputError(
            f"{owner}: the fitted guide stiffness K = {k:.4g} N/m is not positive, and a guide spring pulls the stage "
            f"back to its rest (K > 0): the likely cause is an encoder that counts the other way: +X must be the "
            f"direction a positive current pushes, the one that closes the gripper{both.format(c=c)}")
    if c <= 0.0:
        raise InputError(
            f"{owner}: the fitted force constant at X = 0, c = {c:.4g} N/A, is not positive, and a positive current "
            "pushes the stage towards +X (K_f > 0, eq 19): the likely cause is a current logged with the other sign; "
            "negate the current channel and calibrate again")
    named = stage in list_stage_presets()
    preset = stage if named else "stage"
    ref = load_stage(preset).guide.measured_stiffness
    r_k, r_c = k / ref, c / THESIS_ACTUATOR_FORCE.c
    band = PRESET_STIFFNESS_FACTOR
    g_like = all(abs(math.log(r / G0)) <= math.log(_G_PATTERN_FACTOR) for r in (r_k, r_c))
    notes = []
    if not 1.0 / band <= r_c <= band and not g_like:
        # the preset is the stage, not its motor: a force constant off the thesis's VCM is only noted
        notes.append(f"the force constant c = {c:.4g} N/A is {r_c:.3g} x the thesis VCM's {THESIS_ACTUATOR_FORCE.c:.4g} "
                     f"N/A (sensgrip.devices.vcm), outside a factor {band:g}")
    if 1.0 / band <= r_k <= band:
        return tuple(notes)
    cause = (f"K and c are both about g = 9.81 times the preset's and the thesis VCM's (x{r_k:.3g}, x{r_c:.3g}): the "
             "prescribed forces are g times too large, i.e. load_mass_kg holds the weights' force in newtons, not their "
             "mass in kg; divide it by 9.81" if g_like else
             "check the units of x_act_m (metres) and load_mass_kg (kilograms)")
    text = (f"the fitted guide stiffness K = {k:.4g} N/m is {r_k:.3g} x the {ref:.4g} N/m of the stage preset "
            f"{preset!r} (sensgrip.design.stage), outside the factor {band:g} a rig of that design differs by; {cause}")
    if named:
        raise InputError(f"{owner}: {text}. A stage of another design: calibrate it under its own name (--stage NAME, "
                         "no preset), which is then not held to a preset")
    return (*notes, f"stage {stage!r} is no preset, so it was compared with the thesis's: {text}")


def calibrate_log(log: Log, *, stage: str = "stage", source_path: str = "", source_sha256: str = "",
                  current_rel_uncertainty: float = COMMANDED_CURRENT_REL_UNCERTAINTY,
                  fit_offset: bool | str = "auto", gain_model: str = "kriging",
                  dynamics: StageDynamics | None = None,
                  encoder_periods: tuple[float, ...] = (), periods_from: Log | None = None,
                  noise_from: Log | None = None, raw_samples: str = "auto") -> ForceCalibration:
    """Calibrate eq 19 from an Experiment 1 log (``i_vcm_a`` or ``i_cmd_a``, ``x_act_m``, ``load_mass_kg``).

    Parameters
    ----------
    log : Log
        Experiment 1 log: one row per settled (load, current) step as ``sensgrip twin calibration``
        writes it (and Table 8 logged), or every sample of every dwell as a logger records it, which is
        reduced to one settled row per step first (``raw_samples``).
    stage : str
        Name of the stage the calibration belongs to.  When it names a stage preset
        (:func:`sensgrip.design.stage.list_stage_presets`, the thesis's ``"stage"`` by default) the fitted K
        must lie within :data:`PRESET_STIFFNESS_FACTOR` of the preset's measured stiffness; another name is
        compared with the thesis's stage only as a note (``notes``).
    source_path, source_sha256 : str
        Where the log came from and the hash of its bytes, recorded in the file.
    current_rel_uncertainty : float
        rho of :mod:`sensgrip.estimation.force` [-]; default the App. B gain scatter of a
        commanded current.
    fit_offset : {"auto", "yes", "no"} or bool
        Eq 19's constant offset d (see :func:`~sensgrip.estimation.calibration.fit_calibration`):
        ``"auto"`` (default) fits it when the rows reject d = 0 at
        :data:`~sensgrip.estimation.calibration.OFFSET_TEST_LEVEL` (the test and its statistic are
        :class:`~sensgrip.estimation.calibration.OffsetChoice`, recorded as ``offset_choice``); ``"yes"``
        / True always, ``"no"`` / False never.  A current reading's zero offset (a shunt sensor's, 1 mA on
        the twin's) and an X reference other than the unloaded rest both enter eq 19 as d; a commanded
        current has no zero offset by construction (II.F), but the X reference can still give one, so
        the default tests rather than assumes (module notes of :mod:`sensgrip.estimation.calibration`).
    gain_model : {"kriging", "constant"}
        ``"kriging"`` (default): eq 19 with the current reading's gain error as a smooth unknown
        function of the current, fitted by universal kriging (:mod:`sensgrip.estimation.gain_error`);
        ``residual_band`` is then the largest *leave-one-row-out* residual.  ``"constant"``: the
        thesis's eq 20 least squares with a constant gain uncertainty ``rho``; ``residual_band`` is
        its in-sample band.  Both record the plain eq 20 in-sample band as ``residual_band_eq20``.
    dynamics : StageDynamics, optional
        The stage's moving mass and damping (e.g. from :func:`dynamics_from_chirp`), stored with the
        calibration so that force estimates on a log with time become the force on the load.
    encoder_periods : tuple of float
        Periods in position of the encoder's reading error [m], e.g. :func:`encoder_periods_from_log`
        on a grasp log of the same rig; the kriging fit then correlates the rows' reading errors by
        their positions (:mod:`sensgrip.estimation.gain_error`, "Encoder").  Empty (default): the
        rows' errors are independent.  Ignored by ``gain_model="constant"``.
    periods_from : Log, optional
        A log of the same rig with the stage moving over millimetres (a grasp): the encoder's
        period is found in it (:func:`encoder_periods_from_log` on a first fit without periods)
        and used as ``encoder_periods`` (give one or the other).  The recommended calibration
        (``sensgrip calibrate --encoder-periods-from GRASP_LOG``).
    noise_from : Log, optional
        A log of raw samples of the same rig on which the measured current's per-sample noise is
        measured (:func:`current_noise_from_log`; stored as ``current_noise_std``).  Default: the
        calibration log itself when it holds raw samples, else ``periods_from``; a commanded current
        (``i_cmd_a``) has none.  Not measured (0, said so in ``current_noise_source``) when neither is there.
        Measured on the raw samples, before they are averaged into rows.
    raw_samples : {"auto", "reduce", "fit"}
        ``"auto"`` (default): a log of raw samples (:func:`holds_raw_samples`) is reduced to one settled row
        per step (:func:`settled_calibration_rows`; recorded as ``n_raw_samples`` and ``rows_origin``);
        ``"reduce"`` always reduces; ``"fit"`` fits every sample as a row (the transients then bias K, and
        the standard errors shrink with the samples per step: :mod:`sensgrip.estimation.calibration`).

    Raises
    ------
    LogFormatError
        If a needed channel is missing (the message lists what the log holds).
    InputError
        On degenerate data: one load only (thesis Table 8), fewer than
        :data:`MIN_STEPS_PER_LOAD` current steps on a load, fewer than
        :data:`MIN_CALIBRATION_ROWS` rows, a current that never changes; a raw step too short to
        settle; a fit that is not physical (K <= 0: X counts the other way; c <= 0: the current does)
        or whose K lies outside :data:`PRESET_STIFFNESS_FACTOR` of the preset ``stage`` names.
    """
    owner = "calibrate_log"
    if not isinstance(log, Log):
        raise InputError(f"{owner}: log must be a sensgrip Log, got {type(log).__name__}")
    current_name = _current_channel(log)
    log.require("x_act_m", "load_mass_kg")
    require_choice(owner, "raw_samples", raw_samples, RAW_SAMPLE_CHOICES)
    if noise_from is not None and not isinstance(noise_from, Log):
        raise InputError(f"{owner}: noise_from must be a sensgrip Log, got {type(noise_from).__name__}")
    # the reading's per-sample noise is measured on the raw samples, which the rows' means no longer show
    noise = _current_noise(log, current_name, noise_from, periods_from)
    rows, n_raw, origin = log, None, ""
    _check_span(owner, log.channel(current_name), log.channel("load_mass_kg"))  # before steps are looked for
    if raw_samples == "reduce" or (raw_samples == "auto" and holds_raw_samples(log, current_name)):
        rows, origin = settled_calibration_rows(log, current_name)
        n_raw = log.n_samples
    cal = _calibrate_rows(rows, current_name, noise, stage=stage, source_path=source_path,
                          source_sha256=source_sha256, current_rel_uncertainty=current_rel_uncertainty,
                          fit_offset=fit_offset, gain_model=gain_model, dynamics=dynamics,
                          encoder_periods=encoder_periods, periods_from=periods_from)
    notes = _physical_checks(owner, cal.params, stage)
    # the position reading's count, for the unresolved motion's noise floor (force, "Motion the filters do
    # not resolve"): on raw samples, which the rows' means no longer show
    count, count_source = _encoder_count(log, periods_from, noise_from)
    return dataclasses.replace(cal, n_raw_samples=n_raw, rows_origin=origin, notes=notes, encoder_count=count,
                               encoder_count_source=count_source)


def _check_span(owner: str, current: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Refuse a log whose current never changes or that hangs one load only; return the loads [kg]."""
    steps = _levels(current, _STEP_TOL)
    if steps.size == 1:
        raise InputError(
            f"{owner}: the current never changes ({float(steps[0]):.6g} A in every row): eq 19 cannot separate "
            "the force constant from the guide stiffness; step the current (Experiment 1: 0.1 to 1.4 A)"
        )
    loads = _levels(mass, _LOAD_TOL)
    if loads.size < 2:
        raise InputError(
            f"{owner}: one load only ({float(loads[0]) * 1e3:.6g} g in every row, like thesis Table 8): a single "
            "prescribed force does not calibrate eq 19; hang at least two weights (Experiment 1: 0, 50, 100 g)"
        )
    return loads


def _calibrate_rows(log: Log, current_name: str, noise: tuple[float, str], *, stage: str, source_path: str,
                    source_sha256: str, current_rel_uncertainty: float, fit_offset: bool | str, gain_model: str,
                    dynamics: StageDynamics | None, encoder_periods: tuple[float, ...],
                    periods_from: Log | None) -> ForceCalibration:
    """:func:`calibrate_log` on its rows (``log``: one row per step), with the current noise already measured."""
    owner = "calibrate_log"
    rho = require_number(owner, "current_rel_uncertainty", current_rel_uncertainty, "-", low=0.0, high=1.0)
    require_choice(owner, "gain_model", gain_model, GAIN_MODELS)
    if gain_model == "kriging" and rho == 0.0:
        raise InputError(f"{owner}: gain_model='kriging' needs current_rel_uncertainty > 0 (the RMS gain error of "
                         "the current reading, the prior's size); got 0. Use gain_model='constant' for an exact reading")
    current = log.channel(current_name)
    mass = log.channel("load_mass_kg")
    if log.n_samples < MIN_CALIBRATION_ROWS:
        raise InputError(
            f"{owner}: too few steps: {log.n_samples} row(s); eq 19 needs at least {MIN_CALIBRATION_ROWS} settled "
            "(load, current) steps (Experiment 1: 8 currents x 3 loads)"
        )
    loads = _check_span(owner, current, mass)
    for m in loads:
        n_steps = _levels(current[np.abs(mass - m) <= _LOAD_TOL], _STEP_TOL).size
        if n_steps < MIN_STEPS_PER_LOAD:
            raise InputError(
                f"{owner}: too few steps: the {float(m) * 1e3:.6g} g load has {n_steps} current step(s), at least "
                f"{MIN_STEPS_PER_LOAD} are needed (K_f(X) is quadratic in X)"
            )
    if periods_from is not None and gain_model == "constant":
        raise InputError(f"{owner}: periods_from correlates the kriging fit's rows; gain_model='constant' (eq 20) "
                         "has no such term: use gain_model='kriging' or leave periods_from out")
    mode = _offset_mode(owner, fit_offset)
    with_offset = mode != "no"  # "auto" fits with d first and tests it (OffsetChoice)
    noise, noise_source = noise
    fit = fit_calibration_from_log(log, current_channel=current_name, fit_offset=with_offset)
    common = dict(current_rel_uncertainty=rho, n_samples=fit.n_samples, stage=stage, source_path=source_path,
                  source_sha256=source_sha256, current_channel=current_name, dynamics=dynamics,
                  current_noise_std=noise, current_noise_source=noise_source)
    if gain_model == "constant":
        if mode == "auto":
            choice = offset_test(fit.params.offset / fit.standard_error(OFFSET_NAME), fit.degrees_of_freedom)
            if not choice.fitted:
                fit = fit_calibration_from_log(log, current_channel=current_name, fit_offset=False)
        else:
            choice = OffsetChoice(mode=mode, fitted=with_offset)
        return ForceCalibration(params=fit.params, parameter_names=fit.parameter_names, covariance=fit.covariance,
                                residual_std=fit.residual_std, residual_band=fit.max_abs_residual,
                                residual_band_eq20=fit.max_abs_residual, offset_choice=choice, **common)
    if periods_from is not None:
        if encoder_periods:
            raise InputError(f"{owner}: give encoder_periods or periods_from, not both (got {encoder_periods!r} "
                             "and a log)")
        if not isinstance(periods_from, Log):
            raise InputError(f"{owner}: periods_from must be a sensgrip Log, got {type(periods_from).__name__}")
        # the first fit, without periods, reads the grasp's ripple (which its offset does not move) and its rows
        # test the candidate lines, in the mean model the offset choice makes of them: tested without eq 19's
        # offset, the shunt's 1 mA zero offset hid the 0.25 mm line on 8 of 20 stress-twin rigs (the rows took
        # it on 17 of 20 with it; benchmarks/calibration_convergence.py, encoder_line_selection.py)
        first = _calibrate_rows(log, current_name, (noise, noise_source), stage=stage, source_path="", source_sha256="",
                                current_rel_uncertainty=rho, fit_offset=mode, gain_model="kriging", dynamics=dynamics,
                                encoder_periods=(), periods_from=None)
        selection = _selected_lines("calibrate_log", periods_from, first, LINE_TEST_LEVEL)
        encoder_periods = selection.periods
        # how the periods were chosen, kept with the fit (format 6: [encoder_lines])
        record = dict(line_base=selection.base, line_tests=selection.tests)
    else:
        record = {}
    gain = fit_gain_error(current, log.channel("x_act_m"), hung_weight_force(mass), rho=rho,
                          x0=fit.params.x0, fit_offset=with_offset, encoder_periods=encoder_periods)
    if mode == "auto":
        # the kriging covariance is scaled for the estimated hyperparameters (gain_error, "Covariance"), so
        # its z is referred to the standard normal
        choice = offset_test(float(gain.theta[4]) / math.sqrt(float(gain.covariance[4, 4])), None)
        if not choice.fitted:
            gain = fit_gain_error(current, log.channel("x_act_m"), hung_weight_force(mass), rho=rho,
                                  x0=fit.params.x0, fit_offset=False, encoder_periods=encoder_periods)
    else:
        choice = OffsetChoice(mode=mode, fitted=with_offset)
    if record:
        gain = dataclasses.replace(gain, **record)
    # the thesis's eq 20 band on the same rows, with the offset as the kriging fit has it
    band20 = (fit if choice.fitted == with_offset else
              fit_calibration_from_log(log, current_channel=current_name, fit_offset=choice.fitted)).max_abs_residual
    return _kriging_calibration(gain, residual_band_eq20=band20, offset_choice=choice, **common)


def _offset_mode(owner: str, fit_offset: object) -> str:
    """``fit_offset`` as one of :data:`OFFSET_CHOICES` (True / False are "yes" / "no")."""
    if isinstance(fit_offset, (bool, np.bool_)):
        return "yes" if fit_offset else "no"
    return require_choice(owner, "fit_offset", fit_offset, OFFSET_CHOICES)


#: rules of :func:`encoder_periods_from_log`
PERIOD_RULES = ("likelihood", "confirmed")
#: harmonics tried beside each base line, as multiples of its period [-]: an error tied to a scale pitch
#: repeats with it, and the twin's and the thesis's lines are 0.125 and 0.25 mm, one octave apart
_HARMONICS = (2.0, 0.5)


def encoder_periods_from_log(log: Log, calibration: ForceCalibration, *, rule: str = "likelihood"
                             ) -> tuple[float, ...]:
    """The periods of the encoder's position-periodic reading error, found in a log of the same rig.

    The rig's encoder reads X with an error that repeats with position (thesis 5.5.4, 5.5.6;
    :mod:`sensgrip.estimation.periodic_error`): along a monotonic stroke F^(X) carries it as a
    ripple of those periods.  Each stroke of at least :data:`PERIOD_MIN_STROKE` is searched with
    :func:`~sensgrip.estimation.periodic_error.find_periods` (band :data:`ENCODER_PERIOD_BAND`,
    the local stiffness's settings).  The *base* lines are every line that two strokes or more show
    (:func:`~sensgrip.estimation.periodic_error.confirmed_lines`), most strokes first; when no line is
    confirmed (one stroke only, or strokes that disagree), the median of the strokes' strongest
    lines; ``()`` when no stroke shows one.

    ``rule="likelihood"`` (default, with a kriging calibration): the base lines, then the candidates that
    the calibration's own rows support (:func:`encoder_lines_from_log`: the lines one stroke alone found,
    and the octaves of the base lines, tested by the rows' restricted likelihood at a stated level).
    ``rule="confirmed"``: the base lines only (the rule before; also what a ``gain_model="constant"``
    calibration, which has no rows' likelihood, gets).

    Every confirmed line, not only the strongest: the twin's 0.25 mm harmonic (2 um/A beside the
    0.125 mm line's 7 um/A) is 3.2 periods of the 0.8 mm row spacing of Experiment 1, so its errors
    are correlated across the rows as well, and left out of the kriging fit's correlation they bent
    a and b by up to 6.7 standard errors on the twin's calibration rows read with the true current
    (the encoder's error alone; within 0.7 with the line, the fit locating the rows on their true
    positions, :mod:`sensgrip.estimation.gain_error`, "Encoder").  The kriging fit
    gives each period the same share of the error's variance; a weaker or spurious confirmed line
    then costs a little precision, not coverage (a 0.0625 mm line, the 0.125 mm line's distortion by
    its own phase swing, is confirmed on most twin grasps and moved no z by more than 0.4).

    Parameters
    ----------
    log : Log
        A log with the stage moving over millimetres (a grasp, Experiment 2): ``x_act_m`` and the
        calibration's current channel.
    calibration : ForceCalibration
        Any calibration of the stage (e.g. a first :func:`calibrate_log` without periods): the ripple's
        period is read through it, which the calibration's smooth errors do not move, and under
        ``rule="likelihood"`` its rows (``calibration.gain_error``) test the candidate lines.
    rule : {"likelihood", "confirmed"}
        Which lines beyond the confirmed ones are kept (above).

    Returns
    -------
    tuple of float
        The periods [m]: the base lines (most strokes first), then the accepted candidates, or ``()``.

    Raises
    ------
    LogFormatError
        If a channel is missing.
    """
    owner = "encoder_periods_from_log"
    require_choice(owner, "rule", rule, PERIOD_RULES)
    if rule == "confirmed":
        return _stroke_lines(owner, log, calibration)[0]
    return _selected_lines(owner, log, calibration, LINE_TEST_LEVEL).periods


def encoder_lines_from_log(log: Log, calibration: ForceCalibration, *,
                           level: float = LINE_TEST_LEVEL) -> LineSelection:
    """The encoder lines of :func:`encoder_periods_from_log` (``rule="likelihood"``), with the tests made.

    The base lines (confirmed by two strokes) are kept.  The candidates are the lines that only one
    stroke found and the octaves (``2 p``, ``p / 2``, within :data:`ENCODER_PERIOD_BAND`) of each base
    line; each is tested on the calibration's rows by :func:`~sensgrip.estimation.gain_error.select_encoder_lines`
    (forward selection by the rows' restricted likelihood; the threshold is the likelihood-ratio test's
    at the family-wise ``level``, Bonferroni over the candidates of a step: module notes of
    :mod:`sensgrip.estimation.gain_error`, "Which lines").  Nothing is tuned on the twin: the level is
    eq 19's offset test's.  The rows are tested in the calibration's own mean model (with eq 19's offset
    if it has one), so give the calibration whose offset its rows chose (:func:`calibrate_log`'s default
    ``fit_offset="auto"``): tested without it, a shunt's 1 mA zero offset hid the 0.25 mm line on 8 of 20
    stress-twin rigs that took it with it (17 of 20).

    Parameters
    ----------
    log, calibration
        As :func:`encoder_periods_from_log`.
    level : float
        Family-wise level of each forward step [-] (:data:`~sensgrip.estimation.gain_error.LINE_TEST_LEVEL`).

    Returns
    -------
    LineSelection
        ``periods`` the lines kept [m]; a calibration without rows (``gain_model="constant"``) gets the
        base lines, no test and ``fit`` None.
    """
    return _selected_lines("encoder_lines_from_log", log, calibration, level)


def _selected_lines(owner: str, log: Log, calibration: ForceCalibration, level: float) -> LineSelection:
    """:func:`encoder_lines_from_log` with the caller's name in its messages."""
    base, per_stroke = _stroke_lines(owner, log, calibration)
    gain = calibration.gain_error
    if gain is None:
        return LineSelection(periods=base, base=base, tests=(), fit=None)
    lo, hi = ENCODER_PERIOD_BAND
    octaves = [p * h for p in base for h in _HARMONICS if lo <= p * h <= hi]
    singles = [float(p) for found in per_stroke for p in found]
    return select_encoder_lines(gain.current, gain.position, gain.force, rho=calibration.current_rel_uncertainty,
                                base=base, candidates=tuple(octaves + singles), x0=gain.x0,
                                fit_offset=gain.fit_offset, level=level)


def _stroke_lines(owner: str, log: Log, calibration: ForceCalibration
                  ) -> tuple[tuple[float, ...], list[np.ndarray]]:
    """The base lines of :func:`encoder_periods_from_log` [m] and the lines each stroke found [m]."""
    from sensgrip.estimation.force import estimate_force_with_uncertainty
    from sensgrip.estimation.periodic_error import bin_on_grid, confirmed_lines, find_periods
    from sensgrip.estimation.stiffness import split_branches

    if not isinstance(log, Log):
        raise InputError(f"{owner}: log must be a sensgrip Log, got {type(log).__name__}")
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got "
                         f"{type(calibration).__name__}")
    x = log.channel("x_act_m")
    force = estimate_force_with_uncertainty(calibration, log.channel(calibration.current_channel), x).force
    lines = []
    for branch in split_branches(x, _PERIOD_HYSTERESIS):
        xs, fs = x[branch.start:branch.stop], force[branch.start:branch.stop]
        if float(np.ptp(xs)) < PERIOD_MIN_STROKE:
            continue
        w, sx, sf, _ = bin_on_grid(xs, fs, _PERIOD_STEP)
        centres = (np.arange(w.size) + 0.5) * _PERIOD_STEP
        mean_x = np.divide(sx, w, out=np.zeros_like(sx), where=w > 0)
        mean_f = np.divide(sf, w, out=np.zeros_like(sf), where=w > 0)
        found = find_periods(centres, mean_f, w > 0, _PERIOD_STEP, min_period=ENCODER_PERIOD_BAND[0],
                             max_period=ENCODER_PERIOD_BAND[1], window=_PERIOD_WINDOW, mean_x=mean_x)
        if found.size:
            lines.append(found)
    confirmed = confirmed_lines(lines)
    if confirmed.size:
        return tuple(float(p) for p in confirmed), lines
    return ((float(np.median([float(found[0]) for found in lines])),) if lines else ()), lines


def dynamics_from_chirp(log: Log, stiffness: float, *, source: str = "",
                        input_channel: str | None = None) -> StageDynamics:
    """The stage's moving mass and damping from a chirp log (:func:`sensgrip.estimation.frf.identify_stage`).

    Parameters
    ----------
    log : Log
        A chirp (FRF) log of the stage: current in, slider position out.
    stiffness : float
        The calibrated guide stiffness K [N/m] (``calibration.params.k``).
    source : str
        Where the log came from, recorded with the dynamics.
    input_channel : str, optional
        Current channel; default ``i_vcm_a`` when present, else ``i_cmd_a``.

    Returns
    -------
    StageDynamics
        m and c from f_n and zeta, and the FRF's pure delay tau (phase ``-w tau``, fitted with them)
        with its 1-sigma from the fit's Jacobian (:attr:`sensgrip.estimation.frf.SecondOrderFit.delay_std`).
        On the twin's 40 s chirp: 1.033 ms +- 0.010 ms from the commanded current (the drive holds
        each command over the next sample and its current loop lags), 0.026 +- 0.011 ms from a shunt
        reading of the coil's current (benchmarks/band_repeatability.py's rigs, seeds 0-2).  A
        fitted delay below 0 within :data:`DELAY_ACAUSAL_SIGMAS` of its 1-sigma is stored as 0 with
        a 1-sigma of at least the fitted magnitude.

    Raises
    ------
    InputError
        If the fit fails (:func:`sensgrip.estimation.frf.fit_second_order`) or puts the position
        ahead of the current by more than :data:`DELAY_ACAUSAL_SIGMAS` sigma.
    """
    from sensgrip.estimation.frf import identify_stage  # only a calibration with --frf needs it

    channel = input_channel or _current_channel(log)
    fit = identify_stage(log, channel, "x_act_m")
    delay, delay_std = fit.delay, fit.delay_std
    if delay < 0.0:
        # a position that leads its current is acausal: within the fit's spread of 0 it is 0 (kept
        # with the spread that covers the fitted value), beyond it the channels are not what they claim
        if delay < -DELAY_ACAUSAL_SIGMAS * delay_std:
            raise InputError(
                f"dynamics_from_chirp: the chirp's FRF ({channel} -> x_act_m) puts the position {-delay * 1e3:.4g} ms "
                f"ahead of the current (+- {delay_std * 1e3:.3g} ms, 1 sigma): acausal; are the channels or the time "
                "axis shifted?")
        delay, delay_std = 0.0, max(delay_std, -delay)
    return StageDynamics.from_second_order(fit.eigenfrequency_hz, fit.damping_ratio, stiffness, source=source,
                                           delay=delay, delay_std=delay_std, delay_source="chirp")


def _kriging_calibration(gain: GainErrorFit, **common: Any) -> ForceCalibration:
    """A ForceCalibration whose parameters and covariance are those of a kriging fit."""
    theta = [float(v) for v in gain.theta]
    params = ActuatorForceParams(a=theta[0], b=theta[1], c=theta[2], k=theta[3], x0=gain.x0,
                                 offset=theta[4] if gain.fit_offset else 0.0)
    names = (*PARAMETER_NAMES, OFFSET_NAME) if gain.fit_offset else PARAMETER_NAMES
    return ForceCalibration(params=params, parameter_names=names, covariance=gain.covariance,
                            residual_std=gain.white_std, residual_band=float(np.max(np.abs(gain.loo_residuals))),
                            gain_error=gain, **common)


# -- TOML ----------------------------------------------------------------------------------------

def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _toml_float(v: float) -> str:
    text = repr(float(v))
    return text if any(ch in text for ch in ".en") else text + ".0"


def _toml_array(values: Any) -> str:
    return "[" + ", ".join(_toml_float(v) for v in values) + "]"


def format_calibration(cal: ForceCalibration) -> str:
    """The TOML text of a calibration (see the module notes for the layout)."""
    p = cal.params
    rows = ",\n    ".join(_toml_array(row) for row in cal.covariance)
    names = ", ".join(_toml_str(n) for n in cal.parameter_names)
    lines = [
        "# actuator-force calibration, eq 19: F = (a X^2 + b X + c) I - k (X - x0) + offset; SI units",
        f"kind = {_toml_str(CALIBRATION_KIND)}",
        f"format_version = {FORMAT_VERSION}",
        f"stage = {_toml_str(cal.stage)}",
        f"current_channel = {_toml_str(cal.current_channel)}",
        f"n_samples = {cal.n_samples}",
        f"residual_std_n = {_toml_float(cal.residual_std)}",
        f"residual_band_n = {_toml_float(cal.residual_band)}  # max |F - F^| over the rows"
        + (", each predicted from the others" if cal.gain_error is not None else ""),
        f"gain_model = {_toml_str(cal.gain_model)}",
        *([] if cal.residual_band_eq20 is None else
          [f"residual_band_eq20_n = {_toml_float(cal.residual_band_eq20)}  # thesis eq 20, in-sample"]),
        f"current_rel_uncertainty = {_toml_float(cal.current_rel_uncertainty)}  # [-]",
        f"run_repeatability_std_n = {_toml_float(cal.run_repeatability_std)}  # 1 sigma between runs ([run_repeatability])",
        f"current_noise_std_a = {_toml_float(cal.current_noise_std)}  # white noise per log sample, 1 sigma",
        f"current_noise_origin = {_toml_str(cal.current_noise_source)}",
        f"encoder_count_m = {_toml_float(cal.encoder_count)}  # the position reading's count (the motion noise floor)",
        f"encoder_count_origin = {_toml_str(cal.encoder_count_source)}",
        # a raw log's reduction to one settled row per step, and remarks (optional keys: not used by the numbers)
        *([] if cal.n_raw_samples is None else [f"n_raw_samples = {cal.n_raw_samples}  # the rows' raw samples"]),
        *([] if not cal.rows_origin else [f"rows_origin = {_toml_str(cal.rows_origin)}"]),
        *([] if not cal.notes else [f"notes = [{', '.join(_toml_str(n) for n in cal.notes)}]"]),
        "",
        "[source]",
        f"path = {_toml_str(cal.source_path)}",
        f"sha256 = {_toml_str(cal.source_sha256)}",
        "",
        "[params]",
        f"a = {_toml_float(p.a)}  # N/(A m^2)",
        f"b = {_toml_float(p.b)}  # N/(A m)",
        f"c = {_toml_float(p.c)}  # N/A",
        f"k = {_toml_float(p.k)}  # N/m",
        f"x0_m = {_toml_float(p.x0)}",
        f"offset_n = {_toml_float(p.offset)}",
        "",
        "[covariance]",
        f"names = [{names}]",
        f"matrix = [\n    {rows},\n]",
        "",
    ]
    oc = cal.offset_choice
    if oc is not None:
        lines += [
            "# how eq 19's offset d was chosen (sensgrip.estimation.calibration.OffsetChoice)",
            "[offset_choice]",
            f"mode = {_toml_str(oc.mode)}",
            f"fitted = {'true' if oc.fitted else 'false'}",
            *([] if oc.z is None else [
                f"z = {_toml_float(oc.z)}  # d / sigma_d of the fit with d",
                f"p_value = {_toml_float(oc.p_value)}  # two-sided, under d = 0",
                f"level = {_toml_float(oc.level)}",
                f"reference = {_toml_str(oc.reference)}",
            ]),
            "",
        ]
    rs = cal.run_repeatability_origin
    lines += [
        "# where run_repeatability_std_n came from (format 7; sensgrip.estimation.force.RunTermSource)",
        "[run_repeatability]",
        f"source = {_toml_str(rs.kind)}  # {' | '.join(RUN_TERM_SOURCES)}",
    ]
    if rs.kind == "measured":
        lines += [
            f"path = {_toml_str(rs.path)}",
            f"sha256 = {_toml_str(rs.sha256)}",
            f"n_runs = {rs.n_runs}",
            f"n_samples = {rs.n_samples}  # contact-free samples per run compared",
            f"dof = {rs.dof}",
            f"upper_95_n = {_toml_float(rs.upper_95)}  # one-sided 95 % upper bound",
            f"resolved = {'true' if rs.resolved else 'false'}  # false: the value is the resolution, an upper reading",
            f"summary = {_toml_str(rs.summary)}",
        ]
    lines.append("")
    d = cal.dynamics
    if d is not None:
        lines += [
            "# the stage's moving mass and damping: force on the load = eq 19 - m x'' - c x'",
            "[dynamics]",
            f"moving_mass_kg = {_toml_float(d.moving_mass)}",
            f"damping_n_s_per_m = {_toml_float(d.damping)}",
            f"rel_uncertainty = {_toml_float(d.rel_uncertainty)}  # [-] of both",
            f"source = {_toml_str(d.source)}",
            f"delay_s = {_toml_float(d.delay)}  # the position behind the logged current (FRF phase -w tau)",
            f"delay_std_s = {_toml_float(d.delay_std)}",
            f"delay_source = {_toml_str(d.delay_source)}  # {' | '.join(DELAY_SOURCES)}",
            "",
        ]
    g = cal.gain_error
    if g is not None:
        lines += [
            "# current-dependent gain error of the current reading (sensgrip.estimation.gain_error); the",
            "# parameters above are rebuilt from these rows and hyperparameters when the file is read",
            "[gain_error]",
            f"rho = {_toml_float(g.rho)}  # [-] RMS relative gain error",
            f"length_scale_a = {_toml_float(g.length_scale)}",
            f"white_std_n = {_toml_float(g.white_std)}",
            f"current_noise_n_per_a = {_toml_float(g.current_noise)}  # row scatter proportional to the current",
            f"encoder_periods_m = {_toml_array(g.encoder_periods)}  # the reading error's periods in X",
            f"fit_offset = {'true' if g.fit_offset else 'false'}",
            f"location_passes = [{', '.join(str(n) for n in g.location_passes)}]  # per location round (format 5)",
            f"dropped_rounds = [{', '.join(_toml_str(t) for t in g.dropped_rounds)}]  # rounds whose rows did not settle",
            "",
        ]
        if g.line_base or g.line_tests:
            t = g.line_tests
            lines += [
                "# how encoder_periods_m was chosen (format 6; gain_error.select_encoder_lines): the base lines two",
                "# strokes of the grasp confirmed, then each candidate's likelihood test",
                "[encoder_lines]",
                f"base_m = {_toml_array(g.line_base)}",
                f"tested_m = {_toml_array([x.period for x in t])}",
                f"step = [{', '.join(str(x.step) for x in t)}]",
                f"gain = {_toml_array([x.gain for x in t])}  # rise of the rows' log-likelihood",
                f"threshold = {_toml_array([x.threshold for x in t])}",
                f"accepted = [{', '.join('true' if x.accepted else 'false' for x in t)}]",
                "",
            ]
        lines += [
            "[rows]",
            f"current_a = {_toml_array(g.current)}",
            f"position_m = {_toml_array(g.position)}",
            f"force_n = {_toml_array(g.force)}",
            *([] if g.row_positions is None else
              [f"located_position_m = {_toml_array(g.row_positions)}  # true positions the fit located (format 4)"]),
            "",
        ]
    return "\n".join(lines)


def write_calibration(path: str | Path, calibration: ForceCalibration) -> None:
    """Write a calibration as TOML, atomically (module notes)."""
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"write_calibration: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    write_text_atomic(path, format_calibration(calibration))


def _get(raw: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    node: Any = raw
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise CalibrationFileError(f"calibration file {where}: missing field '{key}'")
        node = node[part]
    if (isinstance(node, bool) and kind is not bool) or not isinstance(node, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise CalibrationFileError(f"calibration file {where}: field '{key}' must be a {names}, got {node!r}")
    return node


def parse_calibration(text: str, *, source: str = "<calibration>", stage: str | None = None) -> ForceCalibration:
    """Parse the TOML text of a calibration; see :func:`read_calibration`."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationFileError(f"calibration file {source}: not valid TOML ({exc})") from None
    kind = raw.get("kind")
    if kind != CALIBRATION_KIND:
        raise CalibrationFileError(
            f"calibration file {source}: kind is {kind!r}, expected {CALIBRATION_KIND!r} (is this a calibration "
            "written by `sensgrip calibrate`?)"
        )
    version = _get(raw, "format_version", int, source)
    if version not in _READABLE_VERSIONS:
        raise CalibrationFileError(f"calibration file {source}: format_version {version} is not supported "
                                   f"(this sensgrip reads {', '.join(map(str, _READABLE_VERSIONS))})")
    file_stage = _get(raw, "stage", str, source)
    if stage is not None and file_stage != stage:
        raise CalibrationFileError(
            f"calibration file {source} belongs to stage {file_stage!r}, not to stage {stage!r}; calibrate this "
            "stage with `sensgrip calibrate`"
        )
    num = (int, float)
    values = {n: float(_get(raw, f"params.{n}", num, source)) for n in PARAMETER_NAMES}
    x0 = float(_get(raw, "params.x0_m", num, source))
    offset = float(_get(raw, "params.offset_n", num, source))
    names = tuple(_get(raw, "covariance.names", list, source))
    matrix = _get(raw, "covariance.matrix", list, source)
    try:
        cov = np.array(matrix, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationFileError(f"calibration file {source}: covariance.matrix must be a square table of "
                                   "numbers") from None
    for name in ("residual_std_n", "residual_band_n", "current_rel_uncertainty"):
        value = float(_get(raw, name, num, source))
        if not (math.isfinite(value) and value >= 0.0):
            raise CalibrationFileError(f"calibration file {source}: {name} must be a finite number >= 0, got {value!r}")
    if names not in (PARAMETER_NAMES, (*PARAMETER_NAMES, OFFSET_NAME)):
        raise CalibrationFileError(f"calibration file {source}: covariance.names must be {list(PARAMETER_NAMES)} "
                                   f"(+ {OFFSET_NAME!r}), got {list(names)}")
    gain_model = _get(raw, "gain_model", str, source) if version >= 2 else "constant"
    if gain_model not in GAIN_MODELS:
        raise CalibrationFileError(f"calibration file {source}: gain_model must be one of {list(GAIN_MODELS)}, "
                                   f"got {gain_model!r}")
    band_eq20 = float(_get(raw, "residual_band_eq20_n", num, source)) if "residual_band_eq20_n" in raw else None
    repeat = (float(_get(raw, "run_repeatability_std_n", num, source)) if version >= 2
              else RUN_REPEATABILITY_STD)  # v1 files predate the field: the thesis's III.A value
    run_source = _parse_run_source(raw, source, version, repeat)
    # optional: a file written before the field was added has no record (0: not measured)
    noise = float(_get(raw, "current_noise_std_a", num, source)) if "current_noise_std_a" in raw else 0.0
    if not (math.isfinite(noise) and noise >= 0.0):
        raise CalibrationFileError(f"calibration file {source}: current_noise_std_a must be a finite number >= 0 [A], "
                                   f"got {noise!r}")
    noise_source = (_get(raw, "current_noise_origin", str, source) if "current_noise_origin" in raw
                    else "not measured (file without current_noise_std_a)")
    if version >= 8:
        count = require_encoder_count(f"calibration file {source}", _get(raw, "encoder_count_m", num, source),
                                      "encoder_count_m", CalibrationFileError)
        count_source = _get(raw, "encoder_count_origin", str, source)
        if not count_source:
            raise CalibrationFileError(f"calibration file {source}: encoder_count_origin must say where encoder_count_m "
                                       "came from, got ''")
    else:  # the field came with format 8: the thesis's count, as every estimate before it used
        count = ENCODER_COUNT
        count_source = f"{DEFAULT_ENCODER_COUNT_SOURCE}: a format-{version} file records no count"
    raw_n = _get(raw, "n_raw_samples", int, source) if "n_raw_samples" in raw else None
    notes = _get(raw, "notes", list, source) if "notes" in raw else []
    if not all(isinstance(n, str) for n in notes):
        raise CalibrationFileError(f"calibration file {source}: notes must be a list of strings, got {notes!r}")
    try:
        common = dict(
            n_raw_samples=raw_n,
            rows_origin=_get(raw, "rows_origin", str, source) if "rows_origin" in raw else "",
            notes=tuple(notes),
            current_rel_uncertainty=float(raw["current_rel_uncertainty"]),
            n_samples=_get(raw, "n_samples", int, source),
            stage=file_stage,
            source_path=_get(raw, "source.path", str, source),
            source_sha256=_get(raw, "source.sha256", str, source),
            current_channel=_get(raw, "current_channel", str, source),
            residual_band_eq20=band_eq20,
            run_repeatability_std=repeat,
            run_repeatability_source=run_source,
            current_noise_std=noise,
            current_noise_source=noise_source,
            encoder_count=count,
            encoder_count_source=count_source,
            dynamics=None if "dynamics" not in raw else _parse_dynamics(raw, source),
        )
        if version >= 5 and "offset_choice" in raw:
            tested = "z" in raw["offset_choice"]
            common["offset_choice"] = OffsetChoice(
                mode=_get(raw, "offset_choice.mode", str, source),
                fitted=_get(raw, "offset_choice.fitted", bool, source),
                z=float(_get(raw, "offset_choice.z", num, source)) if tested else None,
                p_value=float(_get(raw, "offset_choice.p_value", num, source)) if tested else None,
                level=float(_get(raw, "offset_choice.level", num, source)) if tested else None,
                reference=_get(raw, "offset_choice.reference", str, source) if tested else "")
        if gain_model == "kriging":
            return _parse_kriging(raw, source, names, values, x0, offset, common, version)
        return ForceCalibration(
            params=ActuatorForceParams(**values, x0=x0, offset=offset),
            parameter_names=names,
            covariance=cov,
            residual_std=float(raw["residual_std_n"]),
            residual_band=float(raw["residual_band_n"]),
            **common,
        )
    except CalibrationFileError:
        raise
    except InputError as exc:
        raise CalibrationFileError(f"calibration file {source}: {exc}") from None


def _parse_kriging(raw: dict[str, Any], source: str, names: tuple[str, ...], values: dict[str, float], x0: float,
                   offset: float, common: dict[str, Any], version: int) -> ForceCalibration:
    """Rebuild a kriging calibration from its rows and check it against the file's parameters.

    Raises InputError for a row set the fit refuses (the caller names the file).
    """
    num = (int, float)
    periods: tuple[float, ...] = ()
    if version >= 3:  # version 2 files were fitted with independent rows (module notes of FORMAT_VERSION)
        listed = _get(raw, "gain_error.encoder_periods_m", list, source)
        if not all(isinstance(v, num) and not isinstance(v, bool) for v in listed):
            raise CalibrationFileError(f"calibration file {source}: gain_error.encoder_periods_m must be a list of "
                                       f"numbers [m], got {listed!r}")
        periods = tuple(float(v) for v in listed)
    rows = {}
    for key in ("current_a", "position_m", "force_n"):
        column = _get(raw, f"rows.{key}", list, source)
        if not column or not all(isinstance(v, num) and not isinstance(v, bool) for v in column):
            raise CalibrationFileError(f"calibration file {source}: rows.{key} must be a non-empty list of numbers")
        rows[key] = np.array(column, dtype=float)
    located = None
    if version >= 4 and "located_position_m" in raw.get("rows", {}):
        column = _get(raw, "rows.located_position_m", list, source)
        if not all(isinstance(v, num) and not isinstance(v, bool) for v in column):
            raise CalibrationFileError(f"calibration file {source}: rows.located_position_m must be a list of "
                                       "numbers [m]")
        located = np.array(column, dtype=float)
    record: dict[str, Any] = {}
    if version >= 5:
        for key, kind in (("location_passes", int), ("dropped_rounds", str)):
            if key in raw.get("gain_error", {}):
                listed = _get(raw, f"gain_error.{key}", list, source)
                if not all(isinstance(v, kind) and not isinstance(v, bool) for v in listed):
                    raise CalibrationFileError(f"calibration file {source}: gain_error.{key} must be a list of "
                                               f"{kind.__name__}s, got {listed!r}")
                record[key] = tuple(listed)
    if version >= 6 and "encoder_lines" in raw:
        record.update(_parse_encoder_lines(raw, source))
    gain = GainErrorFit(
        current=rows["current_a"], position=rows["position_m"], force=rows["force_n"], x0=x0,
        fit_offset=bool(_get(raw, "gain_error.fit_offset", bool, source)),
        rho=float(_get(raw, "gain_error.rho", num, source)),
        length_scale=float(_get(raw, "gain_error.length_scale_a", num, source)),
        white_std=float(_get(raw, "gain_error.white_std_n", num, source)),
        current_noise=float(_get(raw, "gain_error.current_noise_n_per_a", num, source)),
        encoder_periods=periods,
        row_positions=located,
        **record,
    )
    stored = np.array([values[n] for n in PARAMETER_NAMES] + ([offset] if OFFSET_NAME in names else []))
    if gain.n_parameters != len(names) or not np.allclose(gain.theta, stored, rtol=_REBUILD_RTOL, atol=0.0):
        raise CalibrationFileError(
            f"calibration file {source}: the parameters in [params] do not follow from [rows] and [gain_error] "
            f"(rebuilt {np.array2string(gain.theta, precision=6)}, file {np.array2string(stored, precision=6)}); "
            "the file was edited or is damaged: calibrate again with `sensgrip calibrate`"
        )
    return _kriging_calibration(gain, **common)


def _parse_dynamics(raw: dict[str, Any], source: str) -> StageDynamics:
    """The [dynamics] table; one without ``delay_s`` (written before the delay was stored) has
    tau = 0, recorded as "not identified"."""
    num = (int, float)
    delay = {}
    if "delay_s" in raw["dynamics"]:
        delay = dict(delay=float(_get(raw, "dynamics.delay_s", num, source)),
                     delay_std=float(_get(raw, "dynamics.delay_std_s", num, source)),
                     delay_source=_get(raw, "dynamics.delay_source", str, source))
    else:
        for key in ("delay_std_s", "delay_source"):
            if key in raw["dynamics"]:
                raise CalibrationFileError(f"calibration file {source}: dynamics.{key} without dynamics.delay_s")
    return StageDynamics(moving_mass=float(_get(raw, "dynamics.moving_mass_kg", num, source)),
                         damping=float(_get(raw, "dynamics.damping_n_s_per_m", num, source)),
                         rel_uncertainty=float(_get(raw, "dynamics.rel_uncertainty", num, source)),
                         source=_get(raw, "dynamics.source", str, source), **delay)


def _parse_run_source(raw: dict[str, Any], source: str, version: int, value: float) -> RunTermSource:
    """The [run_repeatability] record (format 7), or for an older file the thesis's default / "unknown"."""
    if version < 7:
        return RunTermSource(kind="thesis" if value == RUN_REPEATABILITY_STD else "unknown")
    kind = _get(raw, "run_repeatability.source", str, source)
    if kind not in RUN_TERM_SOURCES:
        raise CalibrationFileError(f"calibration file {source}: run_repeatability.source must be one of "
                                   f"{list(RUN_TERM_SOURCES)}, got {kind!r}")
    if kind == "thesis" and value != RUN_REPEATABILITY_STD:
        raise CalibrationFileError(f"calibration file {source}: run_repeatability.source is 'thesis' but "
                                   f"run_repeatability_std_n is {value!r} N, not the thesis's {RUN_REPEATABILITY_STD!r} N")
    if kind != "measured":
        return RunTermSource(kind=kind)
    num = (int, float)
    try:
        return RunTermSource(
            kind=kind, path=_get(raw, "run_repeatability.path", str, source),
            sha256=_get(raw, "run_repeatability.sha256", str, source),
            n_runs=_get(raw, "run_repeatability.n_runs", int, source),
            n_samples=_get(raw, "run_repeatability.n_samples", int, source),
            dof=_get(raw, "run_repeatability.dof", int, source),
            upper_95=float(_get(raw, "run_repeatability.upper_95_n", num, source)),
            resolved=_get(raw, "run_repeatability.resolved", bool, source),
            summary=_get(raw, "run_repeatability.summary", str, source))
    except CalibrationFileError:
        raise
    except InputError as exc:
        raise CalibrationFileError(f"calibration file {source}: [run_repeatability]: {exc}") from None


def _parse_encoder_lines(raw: dict[str, Any], source: str) -> dict[str, Any]:
    """The [encoder_lines] record (format 6) as GainErrorFit's line_base and line_tests."""
    num = (int, float)
    columns = {}
    for key, kind in (("base_m", num), ("tested_m", num), ("step", int), ("gain", num), ("threshold", num),
                      ("accepted", bool)):
        listed = _get(raw, f"encoder_lines.{key}", list, source)
        if not all(isinstance(v, kind) and (kind is bool or not isinstance(v, bool)) for v in listed):
            raise CalibrationFileError(f"calibration file {source}: encoder_lines.{key} must be a list of "
                                       f"{'booleans' if kind is bool else 'numbers'}, got {listed!r}")
        columns[key] = listed
    n = len(columns["tested_m"])
    for key in ("step", "gain", "threshold", "accepted"):
        if len(columns[key]) != n:
            raise CalibrationFileError(f"calibration file {source}: encoder_lines.{key} must hold one entry per "
                                       f"tested line ({n}), got {len(columns[key])}")
    tests = tuple(LineTest(period=float(p), step=int(k), gain=float(g), threshold=float(t), accepted=bool(a))
                  for p, k, g, t, a in zip(columns["tested_m"], columns["step"], columns["gain"],
                                           columns["threshold"], columns["accepted"], strict=True))
    return {"line_base": tuple(float(v) for v in columns["base_m"]), "line_tests": tests}


def read_calibration(path: str | Path, *, stage: str | None = None) -> ForceCalibration:
    """Read and validate a calibration file.

    Parameters
    ----------
    path : str or Path
        The TOML file written by :func:`write_calibration`.
    stage : str, optional
        The stage the caller works with; a file of another stage is refused.

    Raises
    ------
    CalibrationFileError
        One line naming the file and the missing or malformed field, or the stage mismatch.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise CalibrationFileError(f"calibration file {p}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise CalibrationFileError(f"calibration file {p}: not a UTF-8 text (TOML) file") from None
    return parse_calibration(text, source=str(p), stage=stage)
