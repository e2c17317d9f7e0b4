"""Actuator-force model eq 19 and its uncertainty (paper II.E, thesis 5.5.5).

``F_act = (a X^2 + b X + c) I - K (X - X0)  [+ d]`` from the coil current I and the slider
position X.  This module holds the model and its evaluation; the least-squares fit of eq 20 that
produces the parameters lives in :mod:`sensgrip.estimation.calibration`, the calibration file in
:mod:`sensgrip.estimation.calibration_file`.

Uncertainty of the force estimate (:func:`estimate_force_with_uncertainty`)
-------------------------------------------------------------------------
Per sample, three independent parts add in variance::

    sigma_F^2 = g^T C g  +  s^2  +  (rho K_f(X) I)^2  =  g^T (C + rho^2 v v^T) g  +  s^2

(plus, below, the run-to-run term, the current's noise and, with stage dynamics, the terms of the
moving mass, damping, delay and the motion the derivative filters do not resolve).

* ``g^T C g``: the parameter covariance C of the eq 20 fit propagated through the row
  ``g = [X^2 I, X I, I, X0 - X (, 1)]`` (eq 19 is linear in the parameters, so this is exact);
  it grows where the log leaves the (I, X) region the calibration covered.
* ``s^2``: the residual variance of the fit (the scatter eq 19 leaves at the calibration points).
* ``(rho K_f I)^2``: a relative uncertainty ``rho`` of the current reading.  On the thesis rig the
  reading is the *commanded* current ('perfect source', II.F); the drive's static gain scatters
  by about 2 mA/V on 150 mA/V (thesis App. B: ``rho = 2/150 = 1.3 %``), and that error is
  systematic per amplifier and current, so the residual scatter at the calibration points does not
  show it at other (I, X) pairs.  ``rho`` is stored in the calibration file; 0 switches it off.
  Because a gain error scales a, b and c together, the term is the covariance ``rho^2 v v^T``
  with ``v = (a, b, c, 0)`` added to C (:attr:`ForceCalibration.total_covariance`); the
  parameters' reported standard errors include it.

The errors of neighbouring samples are strongly correlated (the amplifier's gain pattern and the
encoder's periodic error repeat with current and position), so the band is a per-sample band,
not a bound on an average over samples.

Every estimate also carries the stage's run-to-run repeatability (stored in the calibration as
``run_repeatability_std``, its origin as ``run_repeatability_source``): a calibration is one run, and
each later run differs from it by that much whatever the fit's residuals say.  The default is the
thesis's III.A number, a guess for any rig (it mixes the gripper's true run-to-run differences with
the reading's); measure it on the rig with
:func:`sensgrip.estimation.run_repeatability.run_repeatability_from_runs`
(``sensgrip calibrate --repeatability-from REP_LOG``).

Current noise
~~~~~~~~~~~~~
A measured current (a shunt) carries white noise per log sample, ``sigma_I`` [A]
(:attr:`ForceCalibration.current_noise_std`), which reaches F^ as ``(K_f(X) sigma_I)^2`` (eq 19's
dF/dI) and is added to every sample's variance.  None of the other terms holds it: the calibration
rows are averages over each settled step, so their scatter (``s^2``, the kriging's ``sigma`` and
``sigma_I |I|``, which are the *rows'* errors) shows the noise divided by the square root of the
samples averaged, and the run-to-run term is measured on run means of many samples.  On the stress
twin's shunt (0.5 mA, ``sensgrip.devices.current_sensor``) it is ~2.5 mN, more than the rest of a
free-path sample's band.  A commanded current has none (0, the default).

Motion the filters do not resolve
~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
With stage dynamics, F^ removes ``m x'' + c x'`` (:class:`StageDynamics`), and x' and x'' come from
Savitzky-Golay filters of the encoder's X.  No single window serves a grasp at a robot's speed
(the twin's Experiment 2 current at 1 and 3 rad/s, benchmarks/force_at_speed.py):

* In the lock the stage rings at its contact mode (40-70 Hz, 15 um, ~0.2 N of ``m x''`` at 1 rad/s,
  0.8 N at 3 rad/s, decaying over ~1 s).  The 51 ms window (:data:`DYNAMICS_WINDOW`) does not pass
  it at all: F^ carried the whole inertia force as error (rms 32 mN at 1 rad/s, 20 rigs).
* In motion the encoder's position-periodic error (thesis 5.5.4/5.5.6, ~10 um at 0.125 mm) reads as
  a vibration at ``v / p``: 25-40 Hz at 3-5 mm/s, with a fake ``x''`` of ``e (2 pi v / p)^2``, up to
  0.4 m/s^2 (70 mN).  The long window rejects it; a short one reads it as motion (a 15 ms window
  everywhere: 19 mN rms at 1 rad/s, against 12 with the true derivatives).

So the derivatives are the short window's (:data:`DYNAMICS_SHORT_WINDOW`, a quartic over 25 ms,
chosen for its gain at the ringing per unit of noise; its x'' corrected for the ringing's mean
reading gain, below) where the slider is at rest *and* the motion the long window does not follow
stands out, the long window's elsewhere (:func:`resolved_motion`).
That motion is ``u = |x''_short - x''_long|`` less a noise floor, :data:`UNRESOLVED_NOISE_FLOOR`
times the reading's count's quantisation noise ``count / sqrt(12)`` through the short taps (0.044
m/s^2, 7.6 mN through 0.17 kg for the thesis's 1 um count).  The count is the calibration's
(:attr:`ForceCalibration.encoder_count`), measured on the rig's own reading by ``sensgrip calibrate``
(:func:`sensgrip.estimation.calibration_file.encoder_count_from_log`): a 0.1 um or 5 um encoder moves
the floor with its noise, and a reading that is not quantised (an interpolated one) takes the count
of the same noise, ``sqrt(12)`` times its measured white noise, so the floor stays five of the
reading's own sigma; the thesis's 1 um (:data:`ENCODER_COUNT`) only where the calibration could not
measure it (a log of step averages, a file of format <= 7).  The blend is linear in the long
window's speed ``|x'_long|`` between the two :data:`RESOLVED_SPEEDS` (1 and 3 mm/s, where the
periodic error's vibration moves from below both windows' cut-offs to above the long one's) and in
``m u / sigma`` from 1 to 2, sigma the sample's quasi-static one.  The floor and the level keep the short window's noise (1.8 mN rms per sample,
20x the long one's) out of F^ and out of its band where nothing needs resolving: with the speed
alone, the thesis's 0.3 rad/s grasp moves below 1 mm/s nearly everywhere, eq 21's stiffness noise
at 0.2 mm rose from 2.6 to 8.9 N/m, the local regression's from 0.28 to 0.35 N/m and the held-out
band coverage from 0.947 to 0.973 (benchmarks/estimation_figures.py, 4 seeds); with them the
stiffness figures are unchanged and only the ringing samples move (2-3 % of that grasp).  Both
filters reach a half long window either side of a sample, as before, so a sample's F^ needs no
more samples.

What neither resolves is banded per sample by ``(m u)^2 E[(rho - G w)^2]``
(:func:`unresolved_variance_factor`), u = |d| with ``d = x''_short - x''_long`` where |d| exceeds
the noise floor (0 below it), w the short window's weight in the blend and rho the true unresolved
x'' per unit of d.  Derivation, at rest: a ringing of x'' amplitude A at f passes the long window
at ~0 (-0.03 at 40-50 Hz) and the short one at g(f) (0.80 at 50 Hz: ``1 -``
:data:`SHORT_WINDOW_ATTENUATION`); the encoder reads the small displacement (2-5 um against the
error's 125 um period) with its own gain ``1 + e'``, e' the slope of its position-periodic error,
``e' = s sin(phi)`` with ``s = 2 pi e / p`` = 0.50 (:data:`READING_SLOPE_PEAK`, e = 10 um and
p = 0.125 mm: the thesis's accuracy and period) and phi the error's phase at the lock, unknown and
uniform from rig to rig, disk to disk and along a lock (X creeps by tens of um while the current
rises).  So ``d = g (1 + e') A`` and ``A = rho d`` with

    rho = 1 / (g (1 + s sin(phi)))

in phase with d (a symmetric filter has a real gain, the reading's gain is in phase), hence per
sample and with no envelope.  rho is skewed: 0.83 at ``e' = s`` but 2.5 at ``e' = -s`` (the reading
halves the ringing there).  The last stop's first-order ``rho - 1 ~ -(e' + 1 - g)``, rms 0.41,
missed that tail: where ``e' < -0.3`` the error is 0.8-1.5 u against a 95 % band of 0.8 u.  On
the twin, rho fitted per 40 ms of ring-down (20 rigs, 1 rad/s) follows ``1 / (0.84 (1 + e'(X)))``
of its encoder model with correlation 0.997 and spans 0.79-2.3.  Over a uniform phase (a scale-free
prior on A leaves phi uniform given d) the exact moments are ``E[rho] = 1 / (g sqrt(1 - s^2))`` =
1.45 and ``E[rho^2] = 1 / (g^2 (1 - s^2)^(3/2))`` = 2.42 (:data:`RING_GAIN_MEAN`,
:data:`RING_GAIN_MEAN_SQUARE`).  F^ removes ``G w d`` more than the long window's x'', with
``G = E[1 + e'] / (g E[(1 + e')^2]) = 1 / (g (1 + s^2 / 2))`` = 1.11 (:data:`RING_GAIN_CORRECTION`):
the least-squares gain of A on d (the read amplitude grows with ``1 + e'``, so the rms of F^ - F
over the samples is least there, not at E[rho]: 14.5 mN at 1 rad/s, against 15.2 with G = 1 and
17.1 with G = E[rho]).  Its error ``m d (rho - G w)`` has the variance ``(m u)^2 (E[rho^2] -
2 G w E[rho] + (G w)^2)``, 0.66^2 (m u)^2 at rest.  In motion (above the RESOLVED_SPEEDS, w = 0)
the motion the long window misses is in the short window's pass band (on the twin at 3 rad/s the
stage's 13 Hz mode, which the 51 ms window passes at ~0.73) and read over many of the error's
periods, whose slope then averages out: rho = 1 there, and between the speeds the mixture of the
two readings in the speed's share (``at_rest`` of :func:`resolved_motion`).  In motion d also holds
the periodic error's own vibration at v / p, no error of F^ at all, which the band counts as motion:
it cannot be told from the real one by its size (the thesis's 10 um bounds it at 0.6 m/s^2 at
5 mm/s, 0.8 at 10 mm/s, more than the 3 rad/s grasp's real 13 Hz remainder; taking the bound as
noise left 0.79 of that grasp's samples within the band).
Above the floor all of |d| is motion (the count's noise moves it by ~floor / 5): the last stop
subtracted the floor, 0.044 m/s^2, from |d| in the band, which halved the band of a ringing at
twice the floor and left the 1 rad/s ring-down at 0.857 of its samples within the band (median
over 20 rigs) even with the exact moments; the blend's weight keeps ``|d| - floor`` (continuous).
Measured over 20 rigs (benchmarks/force_at_speed.py), within the 95 % band, median (worst):
1 rad/s 0.984 (0.890; before 0.902 / 0.830), of it the ring-down (the lock at rest) 0.969 (before
0.754) and the lock's impacts (-5..+30 ms of each distal touch) 0.916 (0.820); 3 rad/s 0.960
(0.935; before 0.854 / 0.759), in motion 0.956 (before 0.874), impacts 0.914 (0.752); 0.3 rad/s 0.995 (0.726;
before 0.982 / 0.710).  The 1 rad/s excess is outside the ring-down: in motion 0.994 (the periodic
error's vibration counted as motion: the median sigma 6.4 -> 14.6 mN there) and at rest out of the
lock 0.988 (the quasi-static band, ~50 mN where the current turns at -0.4 A; 0.973 before).  The
impacts' misses are where d crosses zero while the true x'' does not (a step is no sinusoid in
phase with d); an envelope of u (its maximum over +-2 samples) covers them but widens every
ringing's band at its zero crossings, where the in-phase error is nil (0.99 at 1 and 3 rad/s).  The
rigs below 0.9 in the ring-down carry a steady 10-25 mN offset of eq 19 in the lock against a
quasi-static sigma of ~7 mN (the calibration's, as at 0.3 rad/s).  rms of F^ - F 10.5 / 14.5 /
43.8 mN (before 10.5 / 15.2 / 47.0; 11.2 / 31.9 / 137 with the 51 ms window alone).  The held-out
band coverage at the thesis's speed (benchmarks/estimation_figures.py's row, 20 seeds) moved from
0.960 (seeds 0.932-0.983) to 0.969 (0.946-0.988): the ringing samples of those grasps now banded.
The noise floor stays: without it the term counted the short window's noise as motion on every
sample and pushed that coverage to 0.976.

A calibration fitted with a current-dependent gain error (:mod:`sensgrip.estimation.gain_error`,
the default of :func:`sensgrip.estimation.calibrate_log`) replaces the last two terms by the
kriging variance of that error and adds the correction it learnt to F^.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.devices.stage import STAGE_STIFFNESS
from sensgrip.devices.vcm import KF_A, KF_B, KF_C, force_constant
from sensgrip.errors import InputError
# SAMPLING_JITTER_RTOL is re-exported: the monitor and the repeatability runs read it from here
from sensgrip.estimation.clock import SAMPLING_JITTER_RTOL, LogClock, fit_log_clock  # noqa: F401
from sensgrip.reference import THESIS
from sensgrip.validation import (
    as_finite_array,
    as_signal,
    readonly,
    readonly_owned,
    require_bool,
    require_choice,
    require_finite,
    require_integer,
    require_non_negative,
    require_number,
    require_positive,
    require_same_length,
)
from sensgrip.units import MM, N_PER_MM

if TYPE_CHECKING:
    from sensgrip.estimation.calibration import OffsetChoice
    from sensgrip.estimation.gain_error import GainErrorFit

FloatOrArray = float | np.ndarray

#: names of the eq 19 parameters in the order of eq 20's columns (and of the covariance)
PARAMETER_NAMES: tuple[str, ...] = ("a", "b", "c", "k")
#: name of the optional constant-offset parameter, appended last when fitted
OFFSET_NAME = "offset"
#: units of the parameters, for messages and reports
PARAMETER_UNITS: Mapping[str, str] = MappingProxyType({
    "a": "N/(A m^2)", "b": "N/(A m)", "c": "N/A", "k": "N/m", OFFSET_NAME: "N",
})

@dataclass(frozen=True, slots=True)
class ActuatorForceParams:
    """Parameters of the actuator-force model, eq 19, in SI.

    ``F_act = (a X^2 + b X + c) I - k (X - x0) + offset``.

    Parameters
    ----------
    a : float
        Quadratic coefficient of K_f(X) [N/(A m^2)].
    b : float
        Linear coefficient of K_f(X) [N/(A m)].
    c : float
        Force constant at X = 0 [N/A].
    k : float
        Guide stiffness K [N/m].
    x0 : float
        Position at which the guide exerts no net force in the orientation of use [m] (see the
        module notes "Moving mass").
    offset : float
        Constant force d [N]; 0 in the thesis model, fitted with ``fit_offset=True``.

    Raises
    ------
    InputError
        If any parameter is not a finite number.
    """

    a: float  # [N/(A m^2)]
    b: float  # [N/(A m)]
    c: float  # [N/A]
    k: float  # [N/m]
    x0: float = 0.0  # [m]
    offset: float = 0.0  # [N]

    def __post_init__(self) -> None:
        for name, unit in (("a", "N/(A m^2)"), ("b", "N/(A m)"), ("c", "N/A"), ("k", "N/m"),
                           ("x0", "m"), ("offset", "N")):
            object.__setattr__(self, name, require_finite("ActuatorForceParams", name, getattr(self, name), unit))

    @classmethod
    def from_thesis_units(cls, a: float, b: float, c: float, k: float, x0_mm: float = 0.0,
                          offset: float = 0.0) -> ActuatorForceParams:
        """Build from the units of thesis 5.5.5 (X in mm, F in N, I in A).

        Parameters
        ----------
        a : float
            [N/(A mm^2)], e.g. 0.0017.
        b : float
            [N/(A mm)], e.g. -0.0484.
        c : float
            [N/A], e.g. 4.9598.
        k : float
            [N/mm], e.g. 0.6162.
        x0_mm : float
            [mm].
        offset : float
            [N].
        """
        return cls(a=a / MM**2, b=b / MM, c=c, k=k * N_PER_MM, x0=x0_mm * MM, offset=offset)

    def to_thesis_units(self) -> dict[str, float]:
        """Return ``{"a": N/(A mm^2), "b": N/(A mm), "c": N/A, "k": N/mm, "x0_mm": mm, "offset": N}``."""
        return {"a": self.a * MM**2, "b": self.b * MM, "c": self.c, "k": self.k / N_PER_MM,
                "x0_mm": self.x0 / MM, "offset": self.offset}

    @property
    def equivalent_x0(self) -> float:
        """The X0 that gives the same forces with ``offset = 0``: ``x0 + offset / k`` [m].

        Raises
        ------
        InputError
            If ``k`` is 0 (an offset cannot then be expressed as a shift of X0).
        """
        if self.k == 0.0:
            raise InputError(
                f"ActuatorForceParams.equivalent_x0: k is 0 N/m, so offset = {self.offset!r} N cannot be "
                "expressed as a shift of x0"
            )
        return self.x0 + self.offset / self.k


#: eq 19 with the published 5.5.5 fit (a = 0.0017 N/(A mm^2), b = -0.0484 N/(A mm), c = 4.9598 N/A,
#: K = 0.6162 N/mm, X0 = 0), converted to SI where sensgrip defines them once:
#: :data:`sensgrip.devices.vcm.KF_A`/``KF_B``/``KF_C`` and :data:`sensgrip.devices.stage.STAGE_STIFFNESS`.
THESIS_ACTUATOR_FORCE = ActuatorForceParams(a=KF_A, b=KF_B, c=KF_C, k=STAGE_STIFFNESS, x0=0.0)


def estimate_actuator_force(params: ActuatorForceParams, current: ArrayLike, position: ArrayLike) -> FloatOrArray:
    """Actuator force from coil current and slider position, eq 19 [N].

    ``F_act = K_f(X) I - k (X - x0) + offset`` with ``K_f`` from
    :func:`sensgrip.devices.vcm.force_constant`.  Pure and stateless: one sample (floats) or a
    whole log (arrays) per call.

    Parameters
    ----------
    params : ActuatorForceParams
        Calibrated parameters (e.g. :attr:`CalibrationResult.params` or
        :data:`THESIS_ACTUATOR_FORCE`).
    current : float or array
        Coil current I [A].
    position : float or array
        Slider position X, same shape as ``current`` [m].

    Returns
    -------
    float or array
        Force delivered to the load along +x [N] (float for float inputs).

    Raises
    ------
    InputError
        If ``params`` is not :class:`ActuatorForceParams`, the shapes differ, or an input is not
        finite.
    """
    owner = "estimate_actuator_force"
    if not isinstance(params, ActuatorForceParams):
        raise InputError(f"{owner}: params must be ActuatorForceParams, got {type(params).__name__}")
    if isinstance(current, float) and isinstance(position, float):
        # scalar fast path for a 1 kHz loop
        if not (math.isfinite(current) and math.isfinite(position)):
            raise InputError(f"{owner}: current and position must be finite, got {current!r} A, {position!r} m")
    else:
        current = as_finite_array(owner, "current", current, "A")
        position = as_finite_array(owner, "position", position, "m")
        if current.shape != position.shape:
            raise InputError(
                f"{owner}: current has shape {current.shape} but position has shape {position.shape}; "
                "give one position per current sample"
            )
    kf = force_constant(position, params.a, params.b, params.c)
    force = kf * current - params.k * (position - params.x0) + params.offset
    if isinstance(force, np.ndarray) and force.ndim == 0:
        return float(force)
    return force


def calibration_rows(owner: str, current: ArrayLike, position: ArrayLike,
                     force: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated calibration rows (I [A], X [m], F [N]): finite 1-D signals of one length."""
    i = as_signal(owner, "current", current, "A")
    x = as_signal(owner, "position", position, "m")
    f = as_signal(owner, "force", force, "N")
    require_same_length(owner, current=i, position=x, force=f)
    return i, x, f


def calibration_design_matrix(current: ArrayLike, position: ArrayLike, x0: float = 0.0,
                              fit_offset: bool = False) -> np.ndarray:
    """Design matrix of eq 20: rows ``[X^2 I, X I, I, X0 - X]`` (and ``1`` with ``fit_offset``).

    The first three columns are ``dK_f/d(a, b, c) * I``, built with
    :func:`sensgrip.devices.vcm.force_constant` so the polynomial stays written once.

    Parameters
    ----------
    current : array
        Coil current I, 1-D [A].
    position : array
        Slider position X, same length [m].
    x0 : float
        Guide rest position X0 [m].
    fit_offset : bool
        Append a column of ones for the constant offset d.

    Returns
    -------
    numpy.ndarray
        Shape (n, 4) or (n, 5); columns in the units [A m^2, A m, A, m, 1] so that the
        parameters come out in [N/(A m^2), N/(A m), N/A, N/m, N].
    """
    owner = "calibration_design_matrix"
    i = as_signal(owner, "current", current, "A")
    x = as_signal(owner, "position", position, "m")
    require_same_length(owner, current=i, position=x)
    x0 = require_finite(owner, "x0", x0, "m")
    columns = [
        force_constant(x, 1.0, 0.0, 0.0) * i,  # dF/da = X^2 I
        force_constant(x, 0.0, 1.0, 0.0) * i,  # dF/db = X I
        force_constant(x, 0.0, 0.0, 1.0) * i,  # dF/dc = I
        x0 - x,                                # dF/dK = X0 - X
    ]
    if fit_offset:
        columns.append(np.ones_like(x))        # dF/dd = 1
    return np.column_stack(columns)




#: relative uncertainty of a commanded-current reading [-]: the TA105's static gain scatters by
#: about 2 mA/V around 150 mA/V (thesis App. B), so 2 / 150.  Used when the calibration reads the
#: commanded current ('perfect source', II.F); see the module notes.
COMMANDED_CURRENT_REL_UNCERTAINTY = 2.0 / 150.0
#: relative uncertainty of a measured (shunt) current [-]: thesis Table 2, "accuracy < 0.5 %"
SHUNT_CURRENT_REL_UNCERTAINTY = 0.005
#: expected range of 14 independent standard-normal draws [-] (order statistics; III.A has 14 runs)
EXPECTED_RANGE_OF_14 = 3.4068
#: run-to-run repeatability of the actuator force at a fixed current, 1 sigma [N]: thesis III.A
#: measured +-0.0079 N (half-range over 14 repetitions) at 0.4 A, so sigma = 0.0079 / (3.41 / 2).
#: A calibration is fitted on one run; every later run of the stage differs from it by this much
#: (re-zeroed encoder, disk placement, coil temperature), which no residual of the fit can show
RUN_REPEATABILITY_STD = THESIS["repeat_spread_force_04"].value / (EXPECTED_RANGE_OF_14 / 2.0)
#: two-sided 95 % quantile of the standard normal, for the stated coverage band [-]
Z_95 = 1.959963984540054
#: where a calibration's ``run_repeatability_std`` came from (:class:`RunTermSource`): the thesis's
#: III.A number (:data:`RUN_REPEATABILITY_STD`), a value the user gave, one measured from the rig's
#: own repeated runs (:func:`sensgrip.estimation.run_repeatability.run_repeatability_from_runs`), or
#: not recorded (a calibration file before format 7 with a value other than the thesis's)
RUN_TERM_SOURCES = ("thesis", "given", "measured", "unknown")
_RUN_TERM_LABELS = {"thesis": "thesis III.A default", "given": "given", "measured": "measured", "unknown": "unknown"}


#: Savitzky-Golay window for the slider's velocity and acceleration while it moves [s]: 51 samples
#: at the rig's 1 kHz, a quadratic fit.  The grasp's motion has its content below ~2 Hz, which the
#: window passes unattenuated (its -3 dB point for a quadratic fit is near 1.1 / window = 22 Hz),
#: while the 1 um encoder quantisation reaches the acceleration as ~2e-4 m/s^2 rms, 3e-5 N through
#: the moving mass.  It also rejects the fake acceleration a position-periodic reading error makes
#: at speed (module notes, "Motion the filters do not resolve"); it cannot follow the lock's ringing
DYNAMICS_WINDOW = 0.051
#: Savitzky-Golay window [s] and polynomial order [-] for the slider's derivatives while it is at rest
#: (in the lock, where the stage rings at its contact mode, 40-70 Hz: benchmarks/twin_lock_ringdown.py,
#: benchmarks/force_at_speed.py).  Chosen for the gain of x'' at the ringing at a given white-noise
#: gain (root-sum-square of the x'' taps at 1 kHz): the quartic over 25 samples passes 48 Hz at 0.83
#: and 60 Hz at 0.66 with a noise gain of 3.05e4 s^-2 (0.35 um of encoder noise and quantisation ->
#: 1.8 mN through 0.17 kg), the quadratic over 15 samples passes 0.69 / 0.55 with the same noise
#: (3.1e4 s^-2), the quadratic over 11 samples 0.82 / 0.74 with 2.2x the noise (6.8e4 s^-2).  Shorter
#: windows drown the twin's 1 rad/s grasp in noise (7 samples: 13 mN rms from the encoder alone)
DYNAMICS_SHORT_WINDOW = 0.025
DYNAMICS_SHORT_ORDER = 4
#: slider speeds [m/s] between which the derivatives pass from the short window (below the first) to
#: the long one (above the second), linearly in |x'| of the long window.  A reading error that repeats
#: with position (the encoder's, period p = 0.125 mm: thesis Fig. 13, sensgrip.devices.encoder's notes)
#: reads at speed v as a vibration at v / p: 8 Hz at 1 mm/s, which both windows pass (gain of x'' 1.0
#: and 0.89), 24 Hz at 3 mm/s, which the short window passes at 0.99 and the long one at 0.29.  Below
#: 1 mm/s the short window costs nothing there; above 3 mm/s it would read the error as motion
RESOLVED_SPEEDS = (1.0e-3, 3.0e-3)
#: amplitude e [m] and period p [m] of the reading's position-periodic error: the thesis's 5.6
#: accuracy (10 um) and the period of its finest line (0.125 mm, Fig. 13; sensgrip.devices.encoder's notes)
READING_ERROR_AMPLITUDE = 10.0e-6
READING_ERROR_PERIOD = 0.125e-3
#: peak slope of that error, ``s = 2 pi e / p`` [-].  A small displacement dx (the lock's ringing)
#: reads as ``(1 + e') dx`` with ``e' = s sin(phi)``, phi the error's phase at the lock (module
#: notes, "Motion the filters do not resolve")
READING_SLOPE_PEAK = 2.0 * math.pi * READING_ERROR_AMPLITUDE / READING_ERROR_PERIOD
#: 1 - gain of the short window's x'' at the ringing it must follow, 50 Hz [-] (0.80 for the quartic
#: over 25 samples; tests/estimation/test_force_speed.py computes it from the taps)
SHORT_WINDOW_ATTENUATION = 0.20
#: moments over the reading error's phase of ``rho = 1 / (g (1 + s sin phi))``, the true x'' of the
#: ringing per unit read by the short window (g = 1 - SHORT_WINDOW_ATTENUATION, s = READING_SLOPE_PEAK):
#: ``E[rho] = 1 / (g sqrt(1 - s^2))`` and ``E[rho^2] = 1 / (g^2 (1 - s^2)^(3/2))`` [-] (the mean of
#: ``1 / (1 + s sin phi)`` and of its square over a uniform phase; module notes)
RING_GAIN_MEAN = 1.0 / ((1.0 - SHORT_WINDOW_ATTENUATION) * math.sqrt(1.0 - READING_SLOPE_PEAK ** 2))
RING_GAIN_MEAN_SQUARE = 1.0 / ((1.0 - SHORT_WINDOW_ATTENUATION) ** 2 * (1.0 - READING_SLOPE_PEAK ** 2) ** 1.5)
#: the multiple of the short window's unresolved x'' that F^ removes at rest [-]: the least-squares
#: gain of the true ringing on the read one over the phase, ``E[(1 + e')] / (g E[(1 + e')^2])
#: = 1 / (g (1 + s^2 / 2))`` (the read amplitude grows with 1 + e', so the rms error of F^ is least at
#: this gain, not at E[rho]; module notes)
RING_GAIN_CORRECTION = 1.0 / ((1.0 - SHORT_WINDOW_ATTENUATION) * (1.0 + 0.5 * READING_SLOPE_PEAK ** 2))
#: the encoder's count [m] (thesis II.D: the LM13's 1 um resolution): the default of
#: :attr:`ForceCalibration.encoder_count`, which a calibration measures on its rig's reading
#: (:func:`sensgrip.estimation.calibration_file.encoder_count_from_log`; files of format <= 7 read it)
ENCODER_COUNT = 1.0e-6
#: where :data:`ENCODER_COUNT` came from, as a calibration records it when it did not measure the count
DEFAULT_ENCODER_COUNT_SOURCE = "thesis II.D default (the LM13's 1 um count)"
#: counts a calibration accepts [m]: from 1 nm (the finest interpolated linear encoders' datasheet
#: resolution, e.g. Renishaw RESOLUTE's) to 0.1 mm (half eq 21's 0.2 mm interval: a coarser count leaves
#: the stiffness interval fewer than two counts); outside it a number is a units slip (a 1 um count
#: written as 1, i.e. 1 m), not an encoder
ENCODER_COUNT_RANGE = (1.0e-9, 1.0e-4)
#: the multiple of the count's quantisation noise through the short window's x'' taps
#: (``count / sqrt(12) * rss(taps)`` = 8.8e-3 m/s^2 for 1 um, 1.5 mN through 0.17 kg) below which
#: |x''_short - x''_long| counts as noise, not as motion [-]:
#: 5 sigma of a Gaussian is passed by 6e-7 of the samples, the twin's doubled encoder noise (0.4 um
#: white on the count's 0.29 um) by 2e-3.  Without it the band counted the short window's noise as
#: unresolved motion on every sample (benchmarks/estimation_figures.py's held-out coverage 0.947 ->
#: 0.976, 4 seeds)
UNRESOLVED_NOISE_FLOOR = 5.0
#: samples per block of the dynamics correction [-]: 512 kB
#: per temporary, reused from block to block (2 MB blocks faulted fresh pages in for each one;
#: benchmarks/analyze_profile.py)
_STEP_BLOCK = 1 << 16
#: default relative uncertainty of the identified moving mass and damping [-] (assumed: the FRF's
#: second-order fit on the twin's chirp recovers f_n to ~0.1 % and zeta to ~5-10 %)
DYNAMICS_REL_UNCERTAINTY = 0.10


def require_encoder_count(owner: str, value: object, name: str = "encoder_count",
                          error: type[InputError] = InputError) -> float:
    """``value`` as a position reading's count [m], or ``error`` unless it lies in :data:`ENCODER_COUNT_RANGE`
    (the one check of :class:`ForceCalibration`, :func:`resolved_motion` and the calibration file)."""
    low, high = ENCODER_COUNT_RANGE
    return require_number(owner, name, value, "m", low=low, high=high, error=error,
                          why="a position reading's count, 1 nm to 0.1 mm")


#: where a :class:`StageDynamics`'s delay came from: fitted to the chirp's FRF with m and c
#: (:func:`sensgrip.estimation.calibration_file.dynamics_from_chirp`), a value the user gave, or not
#: identified (a calibration file written before the delay was stored: tau = 0, the reading's lead
#: over the position is then not corrected)
DELAY_SOURCES = ("chirp", "given", "not identified")


@dataclass(frozen=True, slots=True)
class StageDynamics:
    """The stage's moving mass, damping and input delay, to turn eq 19's quasi-static force into the force on the load.

    Eq 19 balances the Lorentz force against the guide spring only (paper Fig. 7, quasi-static).
    While the slider accelerates, the load (the gripper's wire) receives
    ``F_load = F_eq19 - m x'' - c x'``; on a 1.5-period grasp the inertia term reaches ~0.04 N, half
    the thesis's +-0.08 N band.  ``m`` and ``c`` follow from the stage identification
    (:func:`sensgrip.estimation.frf.identify_stage`): ``m = K / (2 pi f_n)^2``, ``c = 2 zeta sqrt(K m)``.

    The same fit gives the pure delay ``tau`` between the logged current and the position it
    produces (the FRF's phase ``-w tau``): a logged *command* is applied over the sample after it
    (the DAQ's output updates on the sample clock that latches the encoder) and the drive's current
    loop lags it, so the position at ``t_k`` belongs to the current of ``t_k - tau``.  Uncorrected,
    ``F^ - F ~ K_f dI/dt tau ~ (K + K_gripper) x' tau``: on the default twin (commanded current,
    tau = 1.03 ms) an error that follows the slider's velocity at ~1 N s/m
    (benchmarks/band_repeatability.py).  :func:`estimate_force_with_uncertainty` pairs each position
    with the current ``tau`` earlier.

    Parameters
    ----------
    moving_mass : float
        Effective moving mass m [kg], > 0.
    damping : float
        Viscous damping c [N s/m], >= 0.
    rel_uncertainty : float
        Relative 1-sigma uncertainty of m and of c [-], >= 0.
    source : str
        Where m and c came from (e.g. the chirp log's path).
    delay : float
        Pure delay tau of the position behind the logged current [s], >= 0.
    delay_std : float
        1-sigma uncertainty of ``delay`` [s], >= 0.
    delay_source : str
        One of :data:`DELAY_SOURCES`; ``""`` (default) means ``"not identified"`` for a zero delay
        with no uncertainty and ``"given"`` otherwise.

    Raises
    ------
    InputError
        On a non-positive mass, a negative damping, delay or uncertainty, an unknown delay source,
        or a delay other than 0 that claims to be "not identified".
    """

    moving_mass: float
    damping: float
    rel_uncertainty: float = DYNAMICS_REL_UNCERTAINTY
    source: str = ""
    delay: float = 0.0
    delay_std: float = 0.0
    delay_source: str = ""

    def __post_init__(self) -> None:
        owner = "StageDynamics"
        object.__setattr__(self, "moving_mass", require_positive(owner, "moving_mass", self.moving_mass, "kg"))
        object.__setattr__(self, "damping", require_non_negative(owner, "damping", self.damping, "N s/m"))
        object.__setattr__(self, "rel_uncertainty",
                           require_non_negative(owner, "rel_uncertainty", self.rel_uncertainty, "-"))
        if not isinstance(self.source, str):
            raise InputError(f"{owner}: source must be a string, got {self.source!r}")
        object.__setattr__(self, "delay", require_non_negative(owner, "delay", self.delay, "s"))
        object.__setattr__(self, "delay_std", require_non_negative(owner, "delay_std", self.delay_std, "s"))
        if self.delay_source == "":
            unset = self.delay == 0.0 and self.delay_std == 0.0
            object.__setattr__(self, "delay_source", "not identified" if unset else "given")
        require_choice(owner, "delay_source", self.delay_source, DELAY_SOURCES)
        if self.delay_source == "not identified" and (self.delay != 0.0 or self.delay_std != 0.0):
            raise InputError(f"{owner}: a delay that was not identified is 0 s with no uncertainty, got delay "
                             f"{self.delay!r} s +- {self.delay_std!r} s; give delay_source='given' or 'chirp'")

    @classmethod
    def from_second_order(cls, eigenfrequency_hz: float, damping_ratio: float, stiffness: float, *,
                          rel_uncertainty: float = DYNAMICS_REL_UNCERTAINTY, source: str = "",
                          delay: float = 0.0, delay_std: float = 0.0, delay_source: str = "") -> StageDynamics:
        """m and c from a fitted f_n [Hz], zeta [-] and the calibrated guide stiffness K [N/m]; the
        fit's delay tau [s] and its 1-sigma [s] are carried as they are."""
        owner = "StageDynamics.from_second_order"
        fn = require_positive(owner, "eigenfrequency_hz", eigenfrequency_hz, "Hz")
        stiffness = require_positive(owner, "stiffness", stiffness, "N/m")
        m = stiffness / (2.0 * math.pi * fn) ** 2
        return cls(moving_mass=m, damping=2.0 * damping_ratio * math.sqrt(stiffness * m),
                   rel_uncertainty=rel_uncertainty, source=source, delay=delay, delay_std=delay_std,
                   delay_source=delay_source)


class _MotionFilter(NamedTuple):
    """The Savitzky-Golay derivative filter of one uniform block of a log (:func:`slider_motion`):
    the half-window [samples], the reversed taps of x' and x'', and the derivatives over the first
    and last half-windows from the polynomials fitted to the end windows.  A block shorter than the
    window has a half-window of its whole length, and its end derivatives (both the same) are the
    polynomial's fitted to the whole block."""

    half: int
    taps_v: np.ndarray
    taps_a: np.ndarray
    v_first: np.ndarray
    a_first: np.ndarray
    v_last: np.ndarray
    a_last: np.ndarray


class _Motion(NamedTuple):
    """The derivative filter of a whole log: ``(start, stop, filter)`` per uniform block between its
    gaps (:class:`sensgrip.estimation.clock.LogClock`); one block for a log without gaps."""

    blocks: tuple[tuple[int, int, _MotionFilter], ...]


#: what the sampling check names when the log's time is no uniform sampling
_DYNAMICS_NEED = "the stage-dynamics correction (a calibration made with --frf) differentiates X and"


def _fit_derivatives(tau: np.ndarray, samples: np.ndarray, order: int,
                     where: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x' and x'' at times ``where`` of the polynomial of ``order`` fitted to ``samples`` at times ``tau``."""
    c = np.polyfit(tau, samples, order) if order > 0 else np.zeros(1)
    d1 = np.polyder(c) if order > 0 else np.zeros(1)
    d2 = np.polyder(d1) if order > 1 else np.zeros(1)
    return np.polyval(d1, where), np.polyval(d2, where)  # polyval broadcasts a constant over `where`


def _motion_filter(time: np.ndarray, position: np.ndarray, window: float, clock: LogClock | None = None,
                   order: int = 2) -> _Motion:
    """Check the sampling and set up the derivative filter per uniform block (:func:`slider_motion`'s checks).

    A gap (missing samples) ends a block: nothing is interpolated across it.  The samples within a
    half-window of a gap take the derivatives of the polynomial fitted to the block's end window,
    the rule that holds at the log's own ends (``savgol_filter``'s mode="interp").
    """
    owner = "slider_motion"
    clock = fit_log_clock(time) if clock is None else clock
    clock.require_uniform(_DYNAMICS_NEED)
    dt = clock.step
    n = int(round(window / dt)) | 1
    n = max(n, order + 3)
    if position.size < n:
        raise InputError(f"{owner}: the log has {position.size} samples, fewer than the {n}-sample derivative window")
    # Savitzky-Golay as two direct convolutions (np.convolve: ~7x faster than savgol_filter's
    # ndimage path on a 1e7-sample log) and, for the half-window at each end, the derivatives of
    # the polynomial fitted to the end window (savgol_filter's mode="interp", the same numbers).
    # The centre derivatives of a least-squares polynomial over k = -h..h are rows of the fit's
    # pseudo-inverse: x' = p_1 x / dt, x'' = 2 p_2 x / dt^2 (scipy.signal.savgol_coeffs gives the
    # same taps; importing scipy.signal costs ~1.5 s, more than the filter); reversed for np.convolve
    half = n // 2
    k = np.arange(-half, half + 1, dtype=float)
    rows = np.linalg.pinv(np.vander(k, order + 1, increasing=True))
    taps_v, taps_a = (rows[1] / dt)[::-1], (2.0 * rows[2] / (dt * dt))[::-1]
    tau = k * dt
    blocks = []
    for a, b in clock.blocks():
        seg = position[a:b]
        if seg.size >= n:
            ends = []
            for window_samples, where in ((slice(0, n), tau[:half]), (slice(seg.size - n, seg.size), tau[half + 1:])):
                ends += _fit_derivatives(tau, seg[window_samples], order, where)
            blocks.append((a, b, _MotionFilter(half, taps_v, taps_a, *ends)))
            continue
        # a block between two close gaps, shorter than the window: its own polynomial (a line for
        # two samples, no motion for one), every sample read as an end sample
        tb = np.arange(seg.size) * dt
        v, acc = _fit_derivatives(tb, seg, min(order, seg.size - 1), tb)
        blocks.append((a, b, _MotionFilter(seg.size, taps_v, taps_a, v, acc, v, acc)))
    return _Motion(tuple(blocks))


def _block_motion(position: np.ndarray, flt: _MotionFilter, a: int, b: int, velocity: bool = True,
                  acceleration: bool = True) -> tuple[np.ndarray | None, np.ndarray | None]:
    """x' [m/s] and x'' [m/s^2] at samples a..b-1 of one uniform block (``position`` that block's
    samples): the filter on the samples and its half-windows either side ('valid' convolution:
    every value the same dot product of the same samples as on the whole block), the end
    polynomials within a half-window of the block's ends.  Without ``velocity`` (``acceleration``)
    x' (x'') is None: each convolution costs about the same whatever its taps (a call per sample),
    and a fifth of the force estimate's time went to one that was not needed."""
    size, h = position.size, flt.half
    out = [np.empty(b - a) if want else None for want in (velocity, acceleration)]
    parts = [(d, taps, first, last) for d, taps, first, last in
             zip(out, (flt.taps_v, flt.taps_a), (flt.v_first, flt.a_first), (flt.v_last, flt.a_last), strict=True)
             if d is not None]
    lo, hi = max(a, h), min(b, size - h)  # samples with a whole window
    for d, taps, first, last in parts:
        if hi > lo:
            d[lo - a:hi - a] = np.convolve(position[lo - h:hi + h], taps, mode="valid")
        if a < h:
            d[:min(b, h) - a] = first[a:min(b, h)]
        if b > size - h:
            start = max(a, size - h)
            d[start - a:] = last[start - (size - h):b - (size - h)]
    return out[0], out[1]


def _motion_block(position: np.ndarray, motion: _Motion, a: int, b: int, velocity: bool = True,
                  acceleration: bool = True) -> tuple[np.ndarray | None, np.ndarray | None]:
    """x' [m/s] and x'' [m/s^2] (each None when not asked for) at samples a..b-1 of the log, each
    uniform block's filter on its own samples."""
    if len(motion.blocks) == 1:  # no gap: the block is the log
        return _block_motion(position, motion.blocks[0][2], a, b, velocity, acceleration)
    out = [np.empty(b - a) if want else None for want in (velocity, acceleration)]
    for s, e, flt in motion.blocks:
        lo, hi = max(a, s), min(b, e)
        if hi > lo:
            for d, part in zip(out, _block_motion(position[s:e], flt, lo - s, hi - s, velocity, acceleration),
                               strict=True):
                if d is not None:
                    d[lo - a:hi - a] = part
    return out[0], out[1]


#: share of a block's samples above which :func:`_resolved_block` forms the short window's x' by its
#: convolution over the whole block rather than window by window [-]: a window's dot product costs
#: ~4x a convolution's output (~70 against ~17 ns per sample on this project's machines)
_DENSE_BLEND = 0.2
#: windows per chunk of :func:`_velocity_at` [-]: 512 of the short filter's 25 samples are 100 kB, below
#: the allocator's fresh-pages threshold (1.6 MB chunks cost 5x more, nearly all of it page faults)
_WINDOW_CHUNK = 1 << 9


def _velocity_at(position: np.ndarray, motion: _Motion, samples: np.ndarray) -> np.ndarray:
    """x' [m/s] at the log's ``samples`` (increasing indices) as :func:`_motion_block` gives it: each
    sample's window dotted with the taps, the end polynomials within a half-window of a block's ends
    (the same dot products to round-off, for the few samples that need them)."""
    v = np.empty(samples.size)
    for s, e, flt in motion.blocks:
        j0, j1 = np.searchsorted(samples, (s, e))
        if j1 == j0:
            continue
        k = samples[j0:j1] - s  # within the block
        size, h = e - s, flt.half
        vb = v[j0:j1]
        first, last = k < h, k >= size - h
        vb[first] = flt.v_first[k[first]]
        vb[last] = flt.v_last[k[last] - (size - h)]
        inner = np.flatnonzero(~(first | last))
        offsets = np.arange(-h, h + 1)
        taps = flt.taps_v[::-1]  # the filter's own order (the taps are reversed for np.convolve)
        for c in range(0, inner.size, _WINDOW_CHUNK):
            rows = inner[c:c + _WINDOW_CHUNK]
            vb[rows] = position[s + k[rows][:, None] + offsets] @ taps
    return v


class _DynamicsFilters(NamedTuple):
    """The long and the short derivative filters of one log and the noise floor of their x''
    difference [m/s^2] (:func:`resolved_motion`)."""

    long: _Motion
    short: _Motion
    floor: float


def _dynamics_filters(time: np.ndarray, position: np.ndarray, clock: LogClock | None = None,
                      encoder_count: float = ENCODER_COUNT) -> _DynamicsFilters:
    """Both derivative filters of the stage-dynamics correction, the sampling checked once; the noise
    floor from the reading's ``encoder_count`` [m] (:attr:`ForceCalibration.encoder_count`)."""
    clock = fit_log_clock(time) if clock is None else clock
    short = _motion_filter(time, position, DYNAMICS_SHORT_WINDOW, clock, DYNAMICS_SHORT_ORDER)
    taps = short.blocks[0][2].taps_a
    floor = UNRESOLVED_NOISE_FLOOR * encoder_count / math.sqrt(12.0) * float(np.sqrt(taps @ taps))
    return _DynamicsFilters(_motion_filter(time, position, DYNAMICS_WINDOW, clock), short, floor)


class ResolvedMotion(NamedTuple):
    """The slider's motion as the stage-dynamics correction reads it (:func:`resolved_motion`).

    Attributes
    ----------
    velocity : numpy.ndarray
        x' that F^ removes through the damping [m/s].
    acceleration : numpy.ndarray
        x'' that F^ removes through the moving mass [m/s^2].
    unresolved : numpy.ndarray
        ``u = |x''_short - x''_long|`` where it exceeds its noise floor, 0 elsewhere [m/s^2].
    weight : numpy.ndarray
        The short window's share w in [0, 1] (1 at rest where u stands above the level, 0 in motion).
    at_rest : numpy.ndarray
        The speed's part of ``weight`` in [0, 1]: 1 below the first of :data:`RESOLVED_SPEEDS`, 0 above
        the second (what :func:`unresolved_variance_factor` mixes the ringing's reading by).
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    unresolved: np.ndarray
    weight: np.ndarray
    at_rest: np.ndarray


def _resolved_block(position: np.ndarray, filters: _DynamicsFilters, a: int, b: int,
                    level: np.ndarray | float | None = None) -> ResolvedMotion:
    """:class:`ResolvedMotion` at samples a..b-1 (module notes, "Motion the filters do not resolve"):
    at rest, where the unresolved motion less its noise floor stands above ``level`` [m/s^2] (per
    sample or one value; None: any), x' is the short window's and x'' the long one's plus
    :data:`RING_GAIN_CORRECTION` times the difference; the long window's in motion or below the
    level, blended linearly in the long window's speed over :data:`RESOLVED_SPEEDS` and in
    ``(u - floor) / level`` from 1 to 2 (continuous in u).  The buffers are the long filter's,
    overwritten in place."""
    v, acc = _motion_block(position, filters.long, a, b)
    acc_s = _motion_block(position, filters.short, a, b, velocity=False)[1]
    lo, hi = RESOLVED_SPEEDS
    weight = np.abs(v)  # of the short window: 1 at rest, 0 in motion
    weight -= hi
    weight *= -1.0 / (hi - lo)
    np.clip(weight, 0.0, 1.0, out=weight)
    at_rest = weight.copy()
    acc_s -= acc
    unresolved = np.abs(acc_s)
    if level is not None:  # (|d| - floor - level) / level in [0, 1]: continuous in d; a zero level takes
        # any unresolved motion above the floor
        scale = np.maximum(level, np.finfo(float).tiny)
        excess = unresolved - filters.floor
        excess -= level
        excess /= scale
        weight *= np.clip(excess, 0.0, 1.0, out=excess)
    # above the quantisation's noise floor the difference is motion, all of it (the noise shifts it by
    # ~floor / 5); below it, the count's noise
    np.copyto(unresolved, 0.0, where=unresolved <= filters.floor)
    # x' blended to the short window's by the weight: where the weight is 0 (in motion, or the
    # unresolved motion below the level: ~98 % of a grasp at the thesis's speed) x' stays the long
    # window's, so the short window's x' is formed only where it is blended in (by its
    # convolution when that is most of the block)
    blend = np.flatnonzero(weight)
    if blend.size > _DENSE_BLEND * weight.size:
        v_s = _motion_block(position, filters.short, a, b, acceleration=False)[0]
        v_s -= v
        v_s *= weight
        v += v_s
    elif blend.size:
        v_s = _velocity_at(position, filters.short, a + blend)
        v_s -= v[blend]
        v_s *= weight[blend]
        v[blend] += v_s
    # the ringing read through the short window's gain and the reading's slope, corrected on average
    acc_s *= weight
    acc_s *= RING_GAIN_CORRECTION
    acc += acc_s
    return ResolvedMotion(v, acc, unresolved, weight, at_rest)


def unresolved_variance_factor(weight: np.ndarray, at_rest: np.ndarray) -> np.ndarray:
    """``E[(rho - G w)^2]`` [-]: the variance of x''s error per unit of the unresolved motion squared,
    at the short window's weight w and the speed's share ``at_rest`` (:func:`resolved_motion`); in
    place on ``weight``.

    ``rho`` is the true unresolved x'' per unit read: at rest the ringing's, through the short
    window's gain and the reading's slope (moments :data:`RING_GAIN_MEAN`, :data:`RING_GAIN_MEAN_SQUARE`
    over the reading error's phase), in motion 1 (the motion the long window misses is in the short
    window's pass band, and the reading's slope averages out over its periods); between them the
    mixture of the two in the speed's share.  ``G w`` is the share F^ removes
    (:data:`RING_GAIN_CORRECTION`): ``E[rho^2] - 2 G w E[rho] + (G w)^2`` (module notes).
    """
    weight *= RING_GAIN_CORRECTION
    out = weight * weight  # (G w)^2
    mean = at_rest * (RING_GAIN_MEAN - 1.0)
    mean += 1.0
    mean *= weight
    mean *= -2.0
    out += mean  # - 2 G w E[rho]
    mean = at_rest * (RING_GAIN_MEAN_SQUARE - 1.0)
    out += mean
    out += 1.0  # E[rho^2]
    return out


def resolved_motion(time: ArrayLike, position: ArrayLike, level: ArrayLike | None = None, *,
                    encoder_count: float = ENCODER_COUNT) -> ResolvedMotion:
    """The slider's velocity [m/s], acceleration [m/s^2], unresolved acceleration [m/s^2] (u where it
    exceeds the noise floor, 0 elsewhere) and the short window's weights [-] that
    :func:`estimate_force_with_uncertainty` removes and bands (module notes, "Motion the filters do
    not resolve").

    The derivatives take the short window (:data:`DYNAMICS_SHORT_WINDOW`, which follows the lock's
    ringing) where the slider is at rest and the motion the long window does not resolve,
    ``u = |x''_short - x''_long|`` less its noise floor (:data:`UNRESOLVED_NOISE_FLOOR`), stands above
    ``level``: x' the short window's, x'' the long window's plus :data:`RING_GAIN_CORRECTION` times
    the difference (the ringing as read is on average smaller than the true one); elsewhere the long
    window's (:data:`DYNAMICS_WINDOW`, which rejects the reading's position-periodic error in motion
    and adds no noise).  Blended linearly over :data:`RESOLVED_SPEEDS` of the long window's speed and
    over ``u`` from ``level`` to twice it.

    Parameters
    ----------
    time, position : array
        Sample times [s] (a uniform sampling, as :func:`slider_motion`) and slider position X [m].
    level : float or array, optional
        Unresolved acceleration below which the long window is kept [m/s^2], one value or one per
        sample (the force estimate passes its quasi-static sigma over the moving mass); None (default):
        the short window at rest whatever u.
    encoder_count : float, optional
        The position reading's count [m], whose quantisation noise sets the noise floor
        (:attr:`ForceCalibration.encoder_count`; default :data:`ENCODER_COUNT`, the thesis's 1 um).

    Returns
    -------
    ResolvedMotion

    Raises
    ------
    InputError
        As :func:`slider_motion`, on a negative or non-finite level, or on a count outside
        :data:`ENCODER_COUNT_RANGE`.
    """
    owner = "resolved_motion"
    encoder_count = require_encoder_count(owner, encoder_count)
    t = as_signal(owner, "time", time, "s")
    x = as_signal(owner, "position", position, "m")
    require_same_length(owner, time=t, position=x)
    if level is not None:
        level = as_finite_array(owner, "level", level, "m/s^2")
        if level.ndim > 1 or (level.ndim == 1 and level.size != x.size) or np.any(level < 0.0):
            raise InputError(f"{owner}: level must be one value or one per sample, >= 0 [m/s^2], got shape "
                             f"{level.shape} with minimum {float(np.min(level)) if level.size else float('nan')!r}")
    return _resolved_block(x, _dynamics_filters(t, x, encoder_count=encoder_count), 0, x.size, level)


def slider_motion(time: np.ndarray, position: np.ndarray, window: float = DYNAMICS_WINDOW
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Velocity [m/s] and acceleration [m/s^2] of the slider from its sampled position (Savitzky-Golay).

    One window (default :data:`DYNAMICS_WINDOW`, a quadratic fit); the stage-dynamics correction of
    :func:`estimate_force_with_uncertainty` uses :func:`resolved_motion`, which blends it with the
    short window at rest.

    ``time`` may have jittered or float32 stamps (the fitted uniform clock's step is used) and gaps
    (each uniform block between them is filtered on its own: :func:`_motion_filter`).

    Raises
    ------
    InputError
        If the time is no uniform sampling (with or without missing samples:
        :func:`sensgrip.estimation.clock.fit_log_clock`) or the log is shorter than the window.
    """
    return _motion_block(position, _motion_filter(time, position, window), 0, position.size)


@dataclass(frozen=True, slots=True)
class RunTermSource:
    """Where a calibration's run-repeatability term came from (calibration file format 7).

    Parameters
    ----------
    kind : {"thesis", "given", "measured", "unknown"}
        :data:`RUN_TERM_SOURCES`: the thesis's III.A default, a value given by the user, measured
        from the rig's repeated runs, or not recorded (files before format 7).
    path, sha256 : str
        The repeatability log it was measured from and the SHA-256 of its bytes ("" unless measured
        from a file).
    n_runs : int
        Runs the measurement counted (0 unless measured).
    n_samples : int
        Contact-free samples per run it compared (0 unless measured).
    dof : int
        Degrees of freedom of the measured variance (0 unless measured).
    upper_95 : float
        One-sided 95 % upper confidence bound of the measured term [N] (0 unless measured).
    resolved : bool
        Whether the measured term stood above what the data can resolve (True unless measured;
        when False the term stored is that resolution, an upper reading).
    summary : str
        One line of the measurement (:attr:`sensgrip.estimation.run_repeatability.RunRepeatability.summary`).
    """

    kind: str
    path: str = ""
    sha256: str = ""
    n_runs: int = 0
    n_samples: int = 0
    dof: int = 0
    upper_95: float = 0.0
    resolved: bool = True
    summary: str = ""

    def __post_init__(self) -> None:
        owner = "RunTermSource"
        require_choice(owner, "kind", self.kind, RUN_TERM_SOURCES)
        for name in ("path", "sha256", "summary"):
            if not isinstance(getattr(self, name), str):
                raise InputError(f"{owner}: {name} must be a string, got {getattr(self, name)!r}")
        for name in ("n_runs", "n_samples", "dof"):
            object.__setattr__(self, name, require_integer(owner, name, getattr(self, name), low=0))
        object.__setattr__(self, "upper_95", require_non_negative(owner, "upper_95", self.upper_95, "N"))
        object.__setattr__(self, "resolved", require_bool(owner, "resolved", self.resolved))
        if self.kind == "measured" and self.n_runs < 2:
            raise InputError(f"{owner}: a measured term needs n_runs >= 2, got {self.n_runs!r}")

    @property
    def label(self) -> str:
        """Human-readable origin, e.g. ``"measured from rep.npz (5 runs)"`` or ``"thesis III.A default"``."""
        if self.kind != "measured":
            return _RUN_TERM_LABELS[self.kind]
        where = f" from {self.path}" if self.path else ""
        return f"measured{where} ({self.n_runs} runs{'' if self.resolved else ', below resolution'})"


#: the source of :data:`RUN_REPEATABILITY_STD`
THESIS_RUN_TERM = RunTermSource(kind="thesis")
#: the source of a value given by hand (``sensgrip calibrate --run-repeatability-n``)
GIVEN_RUN_TERM = RunTermSource(kind="given")


@dataclass(frozen=True, slots=True, eq=False)
class ForceCalibration:
    """A stage's actuator-force calibration: what a calibration file holds.

    Parameters
    ----------
    params : ActuatorForceParams
        Fitted eq 19 parameters [SI].
    parameter_names : tuple of str
        Fitted parameters in the order of ``covariance``: ``("a", "b", "c", "k")`` (+ ``"offset"``).
    covariance : numpy.ndarray
        Parameter covariance, shape (p, p) [products of the parameter units].
    residual_std : float
        Residual standard deviation of the fit, ``sqrt(RSS / (n - p))`` [N].
    residual_band : float
        Largest absolute residual of the fit, the thesis's "+-0.08 N" number [N].
    current_rel_uncertainty : float
        Relative uncertainty rho of the current reading, >= 0 [-] (module notes).
    n_samples : int
        Calibration rows (settled steps) used, > p.
    stage : str
        Name of the stage the calibration belongs to.
    source_path : str
        The log it was fitted on (as given).
    source_sha256 : str
        SHA-256 of that log file's bytes (64 hex digits), or "" when fitted in memory.
    current_channel : str
        Current channel the fit read (``i_vcm_a`` or ``i_cmd_a``).
    gain_error : GainErrorFit or None
        The fit with a current-dependent gain error (:mod:`sensgrip.estimation.gain_error`), or None
        for the thesis's eq 20 with a constant gain uncertainty ``rho``.  When given, ``params`` and
        ``covariance`` are its GLS parameters and covariance, the force estimate adds the gain
        correction it learnt, and its kriging variance replaces ``rho^2 v v^T`` and ``s^2``.
    dynamics : StageDynamics or None
        The stage's moving mass and damping; when given (and the log's time is passed),
        the force estimate is the force on the load, ``F_eq19 - m x'' - c x'``.
    run_repeatability_std : float
        Run-to-run repeatability of the force at a fixed current, 1 sigma [N], >= 0 (default
        :data:`RUN_REPEATABILITY_STD`, thesis III.A); added to every later estimate's band.
        Measure it on the rig: :func:`sensgrip.estimation.run_repeatability.run_repeatability_from_runs`.
    run_repeatability_source : RunTermSource or None
        Where ``run_repeatability_std`` came from; None (default): not recorded, read as the thesis's
        default when the value is :data:`RUN_REPEATABILITY_STD` and as given otherwise
        (:attr:`run_repeatability_origin`), so ``dataclasses.replace`` of the value alone stays
        consistent.  A ``"thesis"`` source requires the thesis's value.
    residual_band_eq20 : float or None
        Largest in-sample residual of the thesis's plain eq 20 fit on the same rows [N] (the number
        the thesis quotes), kept beside the held-out ``residual_band`` of a kriging fit.
    current_noise_std : float
        White noise of the current reading per log sample, 1 sigma [A], >= 0 (module notes,
        "Current noise"): measured on a log of the rig
        (:func:`sensgrip.estimation.calibration_file.current_noise_from_log`); 0 (default) for a commanded
        current, which carries no sensor noise, or when not measured (calibration files that do not record it).
    current_noise_source : str
        Where ``current_noise_std`` came from (e.g. the log it was measured on), "" when not recorded.
    offset_choice : OffsetChoice or None
        How the offset d was chosen and the test's statistic
        (:class:`sensgrip.estimation.calibration.OffsetChoice`); None when not recorded (files before
        format 5, or a calibration built by hand).
    n_raw_samples : int or None
        Raw samples of the log the calibration rows were averaged from, when the log held raw samples
        (:func:`sensgrip.estimation.calibration_file.settled_calibration_rows`); None when the log's rows
        were fitted as they are (settled rows, one per step).
    rows_origin : str
        How the rows came from the log (one line; "" when fitted as they are).
    notes : tuple of str
        Remarks on the fit a user must see (e.g. a stiffness far from the stage preset's), "" none.
    encoder_count : float
        The position reading's count [m], in :data:`ENCODER_COUNT_RANGE`: its quantisation noise sets the
        noise floor of the motion the derivative filters do not resolve (module notes).  Measured on the
        rig's reading (:func:`sensgrip.estimation.calibration_file.encoder_count_from_log`: the quantum
        of X, or for a reading that is not quantised the count of equal noise, ``sqrt(12)`` times its white
        noise); default :data:`ENCODER_COUNT`, the thesis's 1 um.
    encoder_count_source : str
        Where ``encoder_count`` came from (default :data:`DEFAULT_ENCODER_COUNT_SOURCE`), not empty.

    Raises
    ------
    InputError
        On a wrong type, shape or a negative/non-finite number.
    """

    params: ActuatorForceParams
    parameter_names: tuple[str, ...]
    covariance: np.ndarray
    residual_std: float
    residual_band: float
    current_rel_uncertainty: float
    n_samples: int
    stage: str = "stage"
    source_path: str = ""
    source_sha256: str = ""
    current_channel: str = "i_vcm_a"
    gain_error: GainErrorFit | None = None
    residual_band_eq20: float | None = None
    dynamics: StageDynamics | None = None
    run_repeatability_std: float = RUN_REPEATABILITY_STD
    offset_choice: OffsetChoice | None = None
    run_repeatability_source: RunTermSource | None = None
    current_noise_std: float = 0.0
    current_noise_source: str = ""
    n_raw_samples: int | None = None
    rows_origin: str = ""
    notes: tuple[str, ...] = ()
    encoder_count: float = ENCODER_COUNT
    encoder_count_source: str = DEFAULT_ENCODER_COUNT_SOURCE

    def __post_init__(self) -> None:
        owner = "ForceCalibration"
        if not isinstance(self.params, ActuatorForceParams):
            raise InputError(f"{owner}: params must be ActuatorForceParams, got {type(self.params).__name__}")
        names = tuple(self.parameter_names)
        if names not in (PARAMETER_NAMES, (*PARAMETER_NAMES, OFFSET_NAME)):
            raise InputError(f"{owner}: parameter_names must be {PARAMETER_NAMES} (+ {OFFSET_NAME!r}), got {names}")
        cov = readonly(self.covariance)
        p = len(names)
        if cov.shape != (p, p) or not np.all(np.isfinite(cov)):
            raise InputError(f"{owner}: covariance must be a finite {p} x {p} matrix for {names}, got shape {cov.shape}")
        if np.any(np.diag(cov) < 0.0):
            raise InputError(f"{owner}: covariance has a negative variance on its diagonal: {np.diag(cov)!r}")
        object.__setattr__(self, "parameter_names", names)
        object.__setattr__(self, "covariance", cov)
        for name in ("residual_std", "residual_band", "current_rel_uncertainty", "run_repeatability_std"):
            value = getattr(self, name)
            unit = "-" if name == "current_rel_uncertainty" else "N"
            value = require_finite(owner, name, value, unit)
            if value < 0.0:
                raise InputError(f"{owner}: {name} must be >= 0 [{unit}], got {value!r}")
            object.__setattr__(self, name, value)
        if isinstance(self.n_samples, bool) or not isinstance(self.n_samples, (int, np.integer)) or self.n_samples <= p:
            raise InputError(f"{owner}: n_samples must be an integer > {p} (the parameters), got {self.n_samples!r}")
        object.__setattr__(self, "n_samples", int(self.n_samples))
        for name in ("stage", "source_path", "source_sha256", "current_channel"):
            if not isinstance(getattr(self, name), str):
                raise InputError(f"{owner}: {name} must be a string, got {getattr(self, name)!r}")
        if not self.stage:
            raise InputError(f"{owner}: stage must name the stage the calibration belongs to, got ''")
        if self.gain_error is not None:
            from sensgrip.estimation.gain_error import GainErrorFit  # same package; module-level would cycle

            if not isinstance(self.gain_error, GainErrorFit):
                raise InputError(f"{owner}: gain_error must be a GainErrorFit or None, got {type(self.gain_error).__name__}")
            if self.gain_error.n_parameters != p:
                raise InputError(f"{owner}: gain_error fits {self.gain_error.n_parameters} parameters, "
                                 f"parameter_names has {p}")
        if self.offset_choice is not None:
            from sensgrip.estimation.calibration import OffsetChoice  # same package; module-level would cycle

            if not isinstance(self.offset_choice, OffsetChoice):
                raise InputError(f"{owner}: offset_choice must be an OffsetChoice or None, got "
                                 f"{type(self.offset_choice).__name__}")
            if self.offset_choice.fitted != (OFFSET_NAME in names):
                raise InputError(f"{owner}: offset_choice says the offset was {'' if self.offset_choice.fitted else 'not '}"
                                 f"fitted, parameter_names {names} say otherwise")
        src = self.run_repeatability_source
        if src is not None:
            if not isinstance(src, RunTermSource):
                raise InputError(f"{owner}: run_repeatability_source must be a RunTermSource or None, got "
                                 f"{type(src).__name__}")
            if src.kind == "thesis" and self.run_repeatability_std != RUN_REPEATABILITY_STD:
                raise InputError(f"{owner}: run_repeatability_source says the thesis III.A default "
                                 f"({RUN_REPEATABILITY_STD!r} N), run_repeatability_std is {self.run_repeatability_std!r} N; "
                                 "give the source of the value (RunTermSource) or None")
        if self.dynamics is not None and not isinstance(self.dynamics, StageDynamics):
            raise InputError(f"{owner}: dynamics must be a StageDynamics or None, got {type(self.dynamics).__name__}")
        object.__setattr__(self, "current_noise_std",
                           require_non_negative(owner, "current_noise_std", self.current_noise_std, "A"))
        if not isinstance(self.current_noise_source, str):
            raise InputError(f"{owner}: current_noise_source must be a string, got {self.current_noise_source!r}")
        raw = self.n_raw_samples
        if raw is not None and (isinstance(raw, bool) or not isinstance(raw, (int, np.integer)) or raw < self.n_samples):
            raise InputError(f"{owner}: n_raw_samples must be None or an integer >= n_samples ({self.n_samples}), "
                             f"got {raw!r}")
        object.__setattr__(self, "n_raw_samples", None if raw is None else int(raw))
        if not isinstance(self.rows_origin, str):
            raise InputError(f"{owner}: rows_origin must be a string, got {self.rows_origin!r}")
        notes = tuple(self.notes)
        if not all(isinstance(n, str) for n in notes):
            raise InputError(f"{owner}: notes must be strings, got {notes!r}")
        object.__setattr__(self, "notes", notes)
        if self.residual_band_eq20 is not None:
            object.__setattr__(self, "residual_band_eq20",
                               require_non_negative(owner, "residual_band_eq20", self.residual_band_eq20, "N"))
        object.__setattr__(self, "encoder_count", require_encoder_count(owner, self.encoder_count))
        if not isinstance(self.encoder_count_source, str) or not self.encoder_count_source:
            raise InputError(f"{owner}: encoder_count_source must say where the count came from (a non-empty "
                             f"string), got {self.encoder_count_source!r}")

    @property
    def run_repeatability_origin(self) -> RunTermSource:
        """:attr:`run_repeatability_source`, or when not recorded the thesis's default (the thesis's value) or given."""
        if self.run_repeatability_source is not None:
            return self.run_repeatability_source
        return THESIS_RUN_TERM if self.run_repeatability_std == RUN_REPEATABILITY_STD else GIVEN_RUN_TERM

    @property
    def gain_model(self) -> str:
        """``"kriging"`` with a current-dependent gain error, ``"constant"`` for the thesis's eq 20."""
        return "constant" if self.gain_error is None else "kriging"

    @property
    def encoder_periods(self) -> tuple[float, ...]:
        """The encoder scale's lines the calibration holds [m] (``gain_error.encoder_periods``); () without
        a gain error or when none were found."""
        return () if self.gain_error is None else self.gain_error.encoder_periods

    @property
    def total_covariance(self) -> np.ndarray:
        """Fit covariance plus the current reading's gain uncertainty: ``C + rho^2 v v^T``, ``v = (a, b, c, 0 (, 0))``.

        A relative error of the current reading scales ``K_f`` as a whole, so it moves a, b and c
        together; the fit cannot see it (module notes).  ``g^T (rho^2 v v^T) g = (rho K_f I)^2``.
        A kriging fit's covariance already holds the gain error's share and is returned as is.
        """
        if self.gain_error is not None:
            return self.covariance
        v = np.zeros(len(self.parameter_names))
        v[:3] = (self.params.a, self.params.b, self.params.c)
        return self.covariance + self.current_rel_uncertainty**2 * np.outer(v, v)

    @property
    def standard_errors(self) -> np.ndarray:
        """Standard errors from :attr:`total_covariance`, in the order of :attr:`parameter_names`."""
        return np.sqrt(np.diag(self.total_covariance))

    @property
    def fit_standard_errors(self) -> np.ndarray:
        """Standard errors of the least-squares fit alone (``covariance``)."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def fit_offset(self) -> bool:
        """Whether the constant offset d was fitted."""
        return OFFSET_NAME in self.parameter_names


@dataclass(frozen=True, slots=True, eq=False)
class ForceEstimate:
    """Eq 19 force per sample with its 1-sigma uncertainty.

    Parameters
    ----------
    force : numpy.ndarray
        Estimated actuator force F^ [N], shape (n,).
    sigma : numpy.ndarray
        1-sigma uncertainty per sample [N], same shape (module notes).
    """

    force: np.ndarray
    sigma: np.ndarray

    def __post_init__(self) -> None:
        # arrays estimate_force_with_uncertainty made and froze are kept (no copies of a long log)
        f, s = readonly_owned(self.force), readonly_owned(self.sigma)
        if f.ndim != 1 or f.shape != s.shape:
            raise InputError(f"ForceEstimate: force and sigma must be 1-D of equal length, got {f.shape} and {s.shape}")
        object.__setattr__(self, "force", f)
        object.__setattr__(self, "sigma", s)

    def band(self, z: float = Z_95) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper band ``force -+ z sigma`` [N] (default: the 95 % band)."""
        return self.force - z * self.sigma, self.force + z * self.sigma


def estimate_force_with_uncertainty(calibration: ForceCalibration, current: ArrayLike,
                                    position: ArrayLike, time: ArrayLike | None = None, *,
                                    previous_current: ArrayLike | None = None) -> ForceEstimate:
    """Eq 19 force and its 1-sigma uncertainty per sample (module notes, "Uncertainty").

    Pure and stateless, so a monitor may call it on one window at a time.

    Parameters
    ----------
    calibration : ForceCalibration
        The stage's calibration (e.g. from :func:`sensgrip.estimation.read_calibration`).
    current : array
        Coil current I per sample [A].
    position : array
        Slider position X per sample [m].
    time : array, optional
        Sample times [s] of a uniform sampling: jittered or single-precision stamps are read on
        their fitted uniform clock, and missing samples (gaps) cut the log into uniform blocks that
        are filtered one by one, nothing interpolated across a gap (:mod:`sensgrip.estimation.clock`).
        With a calibration that holds the stage's
        :class:`StageDynamics`, the estimate becomes the force on the load (inertia and damping
        removed with the derivatives of :func:`resolved_motion`, their uncertainty and that of the
        motion the filters do not resolve added: module notes); without it (or without dynamics)
        eq 19 is quasi-static.
        With a dynamics ``delay`` tau > 0 each position is paired with the current tau earlier
        (linear interpolation between the samples of the uniform clock), and the delay's
        uncertainty adds ``(K_f(X) dI/dt delay_std)^2`` (``dI/dt`` by the long Savitzky-Golay window of
        the slider's derivatives, :data:`DYNAMICS_WINDOW`).
    previous_current : array, optional
        Only with ``time`` and a delay: the current samples [A] that precede ``current`` on the same
        clock (the last ones are used), for a caller that estimates one window at a time.  Without
        them the first ``ceil(tau / dt)`` samples have no current tau earlier: they use the window's
        first current and add ``(K_f(X) dI/dt tau)^2`` to their variance (the whole delay's effect
        as uncertainty; ``|t_k - tau - t_0| <= tau`` bounds the hold's error to first order).

    Returns
    -------
    ForceEstimate

    Raises
    ------
    InputError
        On a wrong calibration type, unequal lengths or non-finite samples; with stage dynamics, on a
        time that is no uniform sampling (the message names the log's problem).
    """
    return _estimate("estimate_force_with_uncertainty", calibration, current, position, time, previous_current)[0]


def estimate_force_and_motion(calibration: ForceCalibration, current: ArrayLike, position: ArrayLike,
                              time: ArrayLike | None = None, *, previous_current: ArrayLike | None = None
                              ) -> tuple[ForceEstimate, tuple[np.ndarray, np.ndarray] | None]:
    """:func:`estimate_force_with_uncertainty` and, from the same pass, the motion it removed.

    For a caller that needs both F^ and :func:`stage_motion` (``analyze``'s relaxation fit models
    F^'s mass and damping errors on that motion): one estimate instead of two over the whole log.

    Returns
    -------
    (ForceEstimate, (numpy.ndarray, numpy.ndarray) or None)
        The estimate, and x' [m/s] and x'' [m/s^2] per sample (None without stage dynamics or time).
    """
    return _estimate("estimate_force_and_motion", calibration, current, position, time, previous_current,
                     keep_motion=True)


def stage_motion(calibration: ForceCalibration, current: ArrayLike, position: ArrayLike,
                 time: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The slider's velocity [m/s] and acceleration [m/s^2] that
    :func:`estimate_force_with_uncertainty` removes through the stage's damping and moving mass.

    The derivatives of :func:`resolved_motion` at the estimate's own level (its quasi-static sigma
    over the moving mass), computed by the estimate itself: a caller that models F^'s errors in
    ``m`` and ``c`` (:func:`force_error_modes`) takes the motion F^ removed, not another filter's.

    Parameters
    ----------
    calibration : ForceCalibration
        The stage's calibration, with :class:`StageDynamics`.
    current, position, time : array
        As :func:`estimate_force_with_uncertainty` [A], [m], [s].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        x' [m/s] and x'' [m/s^2] per sample.

    Raises
    ------
    InputError
        As :func:`estimate_force_with_uncertainty`, or on a calibration without stage dynamics.
    """
    owner = "stage_motion"
    if isinstance(calibration, ForceCalibration) and calibration.dynamics is None:
        raise InputError(f"{owner}: the calibration holds no stage dynamics (calibrate with --frf): F^ removes no motion")
    if time is None:
        raise InputError(f"{owner}: time is None; the motion is differentiated on the log's sample times [s]")
    motion = _estimate(owner, calibration, current, position, time, None, keep_motion=True)[1]
    if motion is None:  # unreachable: dynamics and time given (the check above names the cause)
        raise InputError(f"{owner}: no motion was removed")
    return motion


def _estimate(owner: str, calibration: ForceCalibration, current: ArrayLike, position: ArrayLike,
              time: ArrayLike | None, previous_current: ArrayLike | None,
              keep_motion: bool = False) -> tuple[ForceEstimate, tuple[np.ndarray, np.ndarray] | None]:
    """:func:`estimate_force_with_uncertainty` and, with ``keep_motion`` and stage dynamics, the x' [m/s]
    and x'' [m/s^2] it removed (:func:`stage_motion`)."""
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    i = as_signal(owner, "current", current, "A")
    x = as_signal(owner, "position", position, "m")
    require_same_length(owner, current=i, position=x)
    dyn = calibration.dynamics if time is not None else None
    if previous_current is not None and (dyn is None or dyn.delay == 0.0):
        raise InputError(f"{owner}: previous_current is used only with time and a calibration whose stage dynamics "
                         "hold a delay > 0; leave it out")
    held: list[tuple[int, int]] = []  # samples with no current tau earlier in their block
    if dyn is not None:
        t = as_signal(owner, "time", time, "s")
        require_same_length(owner, current=i, time=t)
        clock = fit_log_clock(t)  # once for both filters and the delay
        # the sampling checked before the long estimate; the floor from the rig's own count
        filters = _dynamics_filters(t, x, clock, calibration.encoder_count)
        delayed = dyn.delay > 0.0 or dyn.delay_std > 0.0
        if delayed:
            # dI/dt for the delay's uncertainty, of the current as logged (the same in a window
            # whether or not its predecessors are given)
            current_logged = i
            current_motion = _motion_filter(t, i, DYNAMICS_WINDOW, clock)
        if dyn.delay > 0.0:  # one log-length copy of the current, paired with the positions
            # block by block: after a gap the current tau earlier was not logged, and the samples
            # before the gap are not it (the block's start is held, as at the log's start)
            parts = []
            for a, b in clock.blocks():
                part, n_held = _delayed_current(owner, i[a:b], previous_current if a == 0 else None, dyn.delay,
                                                clock.step)
                parts.append(part)
                if n_held:
                    held.append((a, a + n_held))
            i = parts[0] if len(parts) == 1 else np.concatenate(parts)
    if calibration.gain_error is not None:
        force, var = calibration.gain_error.predict_variance(i, x)
    else:
        force, var = _eq19_with_variance(calibration, i, x)
    var += calibration.run_repeatability_std ** 2
    p = calibration.params
    noisy = calibration.current_noise_std > 0.0
    motion = (np.empty(x.size), np.empty(x.size)) if keep_motion and dyn is not None else None
    # block by block, in place on the derivative buffers: no log-length x', x'' or temporaries
    # (on a 1e7-sample log they were 160 MB of fresh memory, the costliest part of the estimate);
    # K_f(X) is evaluated once per block for both current terms
    if dyn is not None or noisy:
        for a in range(0, x.size, _STEP_BLOCK):
            b = min(a + _STEP_BLOCK, x.size)
            var_blk = var[a:b]
            kf = force_constant(x[a:b], p.a, p.b, p.c) if noisy or (dyn is not None and delayed) else None
            if noisy:
                # the reading's white noise per sample through eq 19's dF/dI = K_f(X) (module notes, "Current noise")
                term = kf * calibration.current_noise_std
                term *= term
                var_blk += term
            if dyn is None:
                continue
            # the short window only where the motion it resolves exceeds the sample's quasi-static
            # sigma (module notes): elsewhere it would add its noise to F^ for nothing
            level = np.sqrt(var_blk)
            level /= dyn.moving_mass
            v, acc, unresolved, weight, at_rest = _resolved_block(x, filters, a, b, level)
            if motion is not None:
                motion[0][a:b] = v
                motion[1][a:b] = acc
            np.multiply(acc, dyn.moving_mass, out=acc)  # m x''
            np.multiply(v, dyn.damping, out=v)  # c x'
            f_blk = force[a:b]
            f_blk -= acc
            f_blk -= v
            for term in (acc, v):  # (rel m x'')^2 + (rel c x')^2
                term *= dyn.rel_uncertainty
                term *= term
                var_blk += term
            # (m u)^2 E[(rho - G w)^2]: the motion the filters do not resolve (module notes); on the
            # samples where u exceeds its floor (a few % of a grasp at the thesis's speed), not all
            moving = np.flatnonzero(unresolved)
            if moving.size:
                term = unresolved[moving]
                term *= dyn.moving_mass
                term *= term
                term *= unresolved_variance_factor(weight[moving], at_rest[moving])
                var_blk[moving] += term
            if delayed:  # (K_f(X) dI/dt sigma_tau)^2, and (K_f dI/dt tau)^2 where the delay was not applied
                slope = _motion_block(current_logged, current_motion, a, b, acceleration=False)[0]
                slope *= kf
                slope *= slope
                var_blk += slope * dyn.delay_std ** 2
                for h0, h1 in held:
                    lo, hi = max(a, h0), min(b, h1)
                    if hi > lo:
                        var_blk[lo - a:hi - a] += slope[lo - a:hi - a] * dyn.delay ** 2
    sigma = np.sqrt(var, out=var)
    force.setflags(write=False)
    sigma.setflags(write=False)
    return ForceEstimate(force=force, sigma=sigma), motion


def _delayed_current(owner: str, current: np.ndarray, previous: ArrayLike | None, delay: float,
                     dt: float) -> tuple[np.ndarray, int]:
    """The current ``delay`` [s] before each sample, by linear interpolation on the uniform clock of step ``dt`` [s].

    ``previous`` (optional) are the samples before ``current``.  Samples whose current ``delay``
    earlier lies before the first known one take that first one (a hold); their number is returned.
    """
    steps = delay / dt
    whole = int(math.floor(steps))
    frac = steps - whole
    prev = np.empty(0) if previous is None else as_signal(owner, "previous_current", previous, "A")
    reach = whole + (1 if frac > 0.0 else 0)  # samples back the interpolation reads
    prev = prev[max(prev.size - reach, 0):]
    pad = max(reach - prev.size, 0)
    first = prev[0] if prev.size else current[0]
    ext = np.concatenate([np.full(pad, first), prev, current])
    start = pad + prev.size - whole  # ext index of the sample `whole` steps before current[0]
    out = ext[start:start + current.size] * (1.0 - frac)
    if frac > 0.0:
        out += frac * ext[start - 1:start - 1 + current.size]
    return out, min(pad, current.size)


def _eq19_with_variance(calibration: ForceCalibration, i: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq 19 and its variance with the constant gain uncertainty (module notes, "Uncertainty")."""
    p = calibration.params
    kf_i = force_constant(x, p.a, p.b, p.c) * i
    force = kf_i - p.k * (x - p.x0) + p.offset
    # g^T C g with g = [X^2 I, X I, I, X0 - X (, 1)] (the rows of calibration_design_matrix): with
    # u = X - X0 it is I^2 P4(X) + I P3(X) + P2(X) for polynomials whose coefficients follow from C,
    # so a long log costs a few Horner steps and no (n, p) matrix
    # the current's gain term (rho K_f I)^2 is inside the total covariance (ForceCalibration.total_covariance)
    cov = calibration.total_covariance
    c3 = cov[:3, :3]
    p4 = np.zeros(5)
    for j in range(3):
        for m in range(3):
            p4[j + m] += c3[j, m]  # X^(2-j) X^(2-m) -> power 4 - (j + m), polyval index j + m
    lin = np.array([-1.0, p.x0])  # X0 - X as a polynomial in X
    extra = [lin] + ([np.array([1.0])] if calibration.fit_offset else [])
    p3 = np.zeros(4)
    p2 = np.zeros(3)
    for j, ej in enumerate(extra, start=3):
        for m in range(3):  # cross terms 2 C[m, j] X^(2-m) e_j(X)
            p3 = np.polyadd(p3, 2.0 * cov[m, j] * np.polymul(np.eye(3)[m], ej))[-4:]
        for n_, en in enumerate(extra, start=3):
            p2 = np.polyadd(p2, cov[j, n_] * np.polymul(ej, en))[-3:]
    var = _horner(p4, x)
    var *= i
    var += _horner(p3, x)
    var *= i
    var += _horner(p2, x)
    np.maximum(var, 0.0, out=var)
    var += calibration.residual_std**2
    return force, var


def _horner(coefficients: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``numpy.polyval`` in place on one buffer (a long log allocates one array, not one per step)."""
    out = np.full_like(x, coefficients[0])
    for c in coefficients[1:]:
        out *= x
        out += c
    return out


#: nodes per length scale l of the gain error's modes (:func:`force_error_modes`) [-]: the squared-exponential
#: kernel's spectrum at the nodes' Nyquist frequency pi / (l / 2) is exp(-2 pi^2) = 3e-9 of its peak, so
#: interpolating delta from nodes l / 2 apart reproduces its covariance to that order
GAIN_MODE_NODES_PER_LENGTH = 2
#: nodes beyond the samples' currents on each side, in units of l / 2 [-] (3 l: the kernel is 1e-2 there)
_GAIN_MODE_PAD = 6
#: eigenvalues of the nodes' prior correlation below this share of the largest are dropped [-] (the
#: directions the nodes cannot resolve; their share of the covariance is of the same order)
_GAIN_MODE_RCOND = 1e-9


def _gain_modes(gain: GainErrorFit, current: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The kriging gain error's shared part as modes: delta at nodes ``k l / 2`` of each sign class present.

    ``s* (delta(I*) - m(I*)) ~ s* w(I*)^T (delta_n - m_n)`` with ``w = K_nn^+ k_n(I*)`` (delta
    interpolated from the nodes by its prior) and ``cov(delta_n)`` the posterior covariance at the
    nodes (:meth:`GainErrorFit.gain_posterior_covariance`): ``D S D^T`` is the prediction covariance
    ``s* s' (rho^2 k(I*, I') - rho^4 k*^T S Sigma^-1 S k')`` to the nodes' accuracy.
    """
    step = gain.length_scale / GAIN_MODE_NODES_PER_LENGTH
    blocks, nodes, classes = [], [], []
    for positive in (False, True):
        member = (current >= 0.0) if positive else (current < 0.0)
        if not member.any():
            continue
        lo = math.floor(float(current[member].min()) / step) - _GAIN_MODE_PAD
        hi = math.ceil(float(current[member].max()) / step) + _GAIN_MODE_PAD
        lo, hi = (max(lo, 0), hi) if positive else (lo, min(hi, 0))
        node = np.arange(lo, hi + 1) * step
        dn = (node[:, None] - node[None, :]) / gain.length_scale
        val, vec = np.linalg.eigh(np.exp(-0.5 * dn * dn))
        keep = val > _GAIN_MODE_RCOND * val[-1]
        pinv = (vec[:, keep] / val[keep]) @ vec[:, keep].T
        ds = (current[:, None] - node[None, :]) / gain.length_scale
        w = np.exp(-0.5 * ds * ds) @ pinv
        w *= (member * scale)[:, None]
        blocks.append(w)
        nodes.append(node)
        classes.append(np.full(node.size, positive))
    d = np.hstack(blocks)
    return d, gain.gain_posterior_covariance(np.concatenate(nodes), np.concatenate(classes))


def force_error_modes(calibration: ForceCalibration, current: ArrayLike, position: ArrayLike,
                      velocity: ArrayLike | None = None,
                      acceleration: ArrayLike | None = None, *,
                      current_rate: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The errors of F̂ shared by every sample of every log, as modes: ``F̂ - F ~ D delta``, ``delta ~ N(0, S)``.

    A fit to many samples of F̂ (e.g. :func:`sensgrip.estimation.relaxation.fit_free_relaxation`)
    averages the per-sample noise away but not these: the calibration's parameter errors
    (columns of eq 20's design matrix, covariance :attr:`ForceCalibration.total_covariance`), the
    run's own offset from the calibration run (a column of ones, 1-sigma
    :attr:`ForceCalibration.run_repeatability_std`: a run differs from the calibration run by a
    shift common to its samples - on the twin the free-path error of a grasp log has a mean of
    +-10 mN that no parameter error explains) and, when the calibration removes the stage dynamics
    and the motion is given, the errors of the moving mass and damping (columns ``x''`` and ``x'``,
    1-sigma ``rel_uncertainty`` times each) and, with the current's rate given and a delay identified,
    the delay's error (column ``K_f(X) dI/dt``, 1-sigma ``delay_std``: one delay for the whole log,
    the term :func:`estimate_force_with_uncertainty` adds per sample).
    With a kriging calibration the parameter columns are those of its prediction, ``u = a - s b(I)``
    (:meth:`GainErrorFit.predict_variance`), and the gain error's posterior, shared by every sample at
    nearby currents, follows as the gain error at nodes ``l / 2`` apart (:func:`_gain_modes`): ``D S D^T``
    is then the kriging's prediction covariance between the samples (its diagonal
    :meth:`GainErrorFit.predict_variance` less the per-sample terms ``sigma^2 + (sigma_I I)^2``).

    Parameters
    ----------
    calibration : ForceCalibration
        The stage's calibration.
    current, position : array
        Coil current [A] and slider position [m] of the samples.
    velocity, acceleration : array, optional
        Slider velocity [m/s] and acceleration [m/s^2] of the same samples (e.g. :func:`slider_motion`).
    current_rate : array, optional
        The coil current's rate dI/dt [A/s] of the same samples (e.g. ``slider_motion(t, current)[0]``,
        the filter :func:`estimate_force_with_uncertainty` uses for the delay's term).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``D`` of shape (n, m) [N per unit of each mode] and ``S`` of shape (m, m).
    """
    owner = "force_error_modes"
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    d = calibration_design_matrix(current, position, calibration.params.x0, calibration.fit_offset)
    p = d.shape[1]
    gain = calibration.gain_error
    if gain is not None:
        # the kriging's parameter error enters F̂ through u = a - s b(I), not through a alone
        # (GainErrorFit.predict_variance), and its gain error delta through the nodes' modes
        i = as_signal(owner, "current", current, "A")
        x = as_signal(owner, "position", position, "m")
        scale = force_constant(x, float(gain.theta[0]), float(gain.theta[1]), float(gain.theta[2])) * i
        d -= scale[:, None] * gain.terms(i)[1]
        d_gain, s_gain = _gain_modes(gain, i, scale)
    else:
        d_gain, s_gain = np.zeros((d.shape[0], 0)), np.zeros((0, 0))
    g = d_gain.shape[1]
    d = np.column_stack([d, np.ones(d.shape[0]), d_gain])
    s = np.zeros((p + 1 + g, p + 1 + g))
    s[:p, :p] = calibration.total_covariance
    s[p, p] = calibration.run_repeatability_std ** 2
    s[p + 1:, p + 1:] = s_gain
    dyn = calibration.dynamics
    if dyn is None:
        return d, s
    columns: list[np.ndarray] = []
    var: list[float] = []
    if velocity is not None and acceleration is not None:
        v = as_signal(owner, "velocity", velocity, "m/s")
        acc = as_signal(owner, "acceleration", acceleration, "m/s^2")
        require_same_length(owner, position=d[:, 0], velocity=v, acceleration=acc)
        columns += [-acc, -v]
        var += [(dyn.rel_uncertainty * dyn.moving_mass) ** 2, (dyn.rel_uncertainty * dyn.damping) ** 2]
    if current_rate is not None and dyn.delay_std > 0.0:
        rate = as_signal(owner, "current_rate", current_rate, "A/s")
        require_same_length(owner, position=d[:, 0], current_rate=rate)
        p_ = calibration.params
        x = as_signal(owner, "position", position, "m")
        columns.append(force_constant(x, p_.a, p_.b, p_.c) * rate)
        var.append(dyn.delay_std ** 2)
    if not columns:
        return d, s
    full = np.zeros((s.shape[0] + len(var), s.shape[0] + len(var)))
    full[: s.shape[0], : s.shape[0]] = s
    full[s.shape[0]:, s.shape[0]:] = np.diag(var)
    return np.column_stack([d, *columns]), full
