"""Hinge relaxation read from the free closing path's force, for one log and no calibration disk.

Why: the printed hinges are viscoelastic.  While deformed, their rest angles creep towards the
current pose (the thesis's "gripper relaxation", III.H), so the unloaded pose of the gripper
follows the slider with a lag and the *free* closing path - the one degree of freedom per finger
that the hinge springs decide - moves by a slowly varying offset ``s(t)`` in slider travel.  The
first proximal touch, which the model-based diameter inverts (:func:`~sensgrip.estimation.size.diameter_from_model`),
moves with it: on the twin's default rig 0.1 mm of creep at the onset of an 88 mm disk costs 0.2 mm
of diameter.  :func:`sensgrip.estimation.hysteresis.fit_relaxation` measures the relaxation from
the clamp/release shift of the onsets and needs several logs; this module measures it from the
*force* on every no-contact sample of one log.

Model (a standard linear solid per hinge, one relaxation time, the same law as
:func:`~sensgrip.estimation.hysteresis.fit_relaxation`): with no contact the linkage answers the
slider as the unrelaxed model does at ``X - s``,

    F̂(t) = g F_free(X(t) - s(t)),      s(t) = beta (u_0 e^(-t/tau) + L_tau[X](t))

* ``F_free`` - the design's free-motion actuator force (:meth:`sensgrip.mechanics.GripperModel.sweep`
  without a disk), tabulated once per model and interpolated by a cubic spline;
* ``g`` - a common hinge-stiffness factor (a print deviation scales every hinge, III.D's ~20 %);
* ``L_tau`` - the first-order low-pass of the slider position, zero initial state
  (:func:`lowpass_zero_state`); ``s_0 = beta u_0`` - the offset the log starts with (the creep
  the previous run left: a rig's log never starts from a known rest state).  ``u_0`` is the
  low-passed slider position of the past, so it lies within the positions the slider can take:
  it is bounded to the log's travel widened by one stroke on each side.  (A free ``s_0`` is not
  identified when the log starts in contact - a disk that the bias current already touches -
  and wandered to the bound of any box.)  No force offset is fitted: with a long tau the
  low-pass is nearly the log's mean position, and ``beta`` would trade against the offset (on
  the twin that turned a 0.1 mm offset into 0.6-1.3 mm).
* ``beta`` - the relaxed fraction (relaxed/instantaneous modulus ``1 - beta``), ``tau`` [s].

Identifiability: ``g`` scales the force, ``beta`` the part of it that lags the slider.  They
separate when the log's motion is not much slower than tau (the thesis's 0.3 rad/s sine and a
tau of seconds: the low-pass lags by ~50 deg).  The fit is separable: for a given tau it is linear
in ``(g, g beta, g beta u_0)`` after a first-order expansion of ``F_free`` about the current
offset, so Gauss-Newton on the exact model converges in a few linear solves; tau is found by a
log-spaced search refined by a bounded scalar minimisation.  What limits it on the twin is F̂'s
own error shared by the log's samples (with the true force the offset comes out within 2 um): on
the default twin the offset at the onset is within 2.6 um of the twin's creep (median; worst
20 um; 100 % within the stated 2 sigma) over 140 logs with those errors fitted under their prior
(12.3 um, worst 58 um, without; "Shared errors and uncertainty" below;
``python benchmarks/estimation_figures.py``, seeds 0-19).

What is not observable in one log, and why the worst cases stay (this paragraph and the list
below were measured with the plain fit, before F̂'s shared errors were fitted at stop 30; what they
say about tau and the clamp/release shift holds, the offsets the fit now reaches are in "Shared
errors and uncertainty"): F̂'s shared error on the free path is mostly a slope in X (the
calibration's K and force-constant errors and the amplifier's gain pattern: on the worst seed,
18, F̂ - F has 35 N/m of slope against the free gripper's
~200 N/m), and with one drive frequency the *in-phase* part of the low-pass, ``beta`` times the
share of ``L_tau[X]`` that follows X, is the same softening of the free path: the hysteresis
fixes ``beta omega tau / (1 + omega^2 tau^2)`` (seed 18: 0.056 against the twin's 0.055), not
``beta`` and ``tau`` apart (fitted 0.16 and 8.4 s against 0.12 and 5 s), and the offset at a
touch needs both.  With the twin's creep switched off the fit still reports offsets of 22 um
(median; worst 0.11 mm) from that error alone, 99 % within its stated 2 sigma
(``python benchmarks/diameter_errors.py``, 20 seeds x 5 disks).  What would separate them is a
second drive frequency, or a calibration whose slope error is below ~5 N/m.

What does and does not fix tau in one grasp log (measured on the 100 default-twin logs of
``benchmarks/diameter_errors.py``, seeds 0-19 x 88/90/92/94/95 mm, with scratch variants of
this fit; offset at the clamping onset against the twin's creep, this fit 13.3 um median, worst
66 um):

* the offset at the touch moves by ~0.1 mm per unit of ``ln tau`` when beta is refitted, and
  knowing tau is nearly all that is missing: tau held at the twin's 5 s (u_0 = 0) gives 1.8 um
  (worst 28 um);
* the rested start (u_0 = 0, true on the twin) adds nothing (13.3 um, worst 72 um): the start
  transient is in contact for disks of 92 mm and more, and elsewhere too short against F̂'s error;
* a free force offset and slope let beta trade with them (0.2 mm median); a velocity term for
  the stage damping's error (on seed 18 F̂ - F has +1.9 N s/m, -20 mN and +10 N/m on the free
  path) takes the hysteresis with it (28 um, worst 0.13 mm); F̂'s error modes fitted as nuisance
  parameters with their stated prior (generalised least squares) were tried then on seeds 0 and
  18 only and read seed 18 worse (+30 to +79 um); with today's modes (the kriging gain posterior,
  the run's offset, the stage dynamics) they are the fit (stop 30: seed 18 15-18 um; "Shared
  errors and uncertainty" below);
* the clamp/release shift of the half-contact onsets ``X_r - X_c`` *is* F̂-free and is read to
  2.5 um (worst 8 um) of the creep's change between the two onsets: the same touch in the model's
  frame, so with tau known it gives the offset at the clamping onset without beta and without F̂
  (:func:`offset_from_onset_shift`; with the twin's tau 0.3 um, worst 1.7 um, and the diameter
  17.9 um, worst 73 um, against this fit's 39.2 um, worst 125 um: what is then left is the disk's
  lateral placement).  It does not give tau: matched against this fit's beta(tau) it gives
  15 um (worst 75 um, the two constraints cross at a shallow angle); with this fit's own tau
  15 um (worst 0.36 mm, a tau of 32 s); with the median tau of the same seed's other four disks'
  fits (one rig, one calibration) 11.5 um (worst 63 um; diameter 29.8 um, worst 125 um); with
  the median over the other seeds' logs (other calibrations, which one rig cannot average)
  5.5 um (worst 7.2 um); and :func:`sensgrip.estimation.hysteresis.fit_relaxation` over the
  other seeds' shifts finds 7.5 s (each disk's onsets sit at nearly one phase of the sine:
  little lever on tau, and a few um of detector bias between the paths moves it).

So one log at one frequency leaves tau to ~30 % (this fit's ``ln tau`` sigma is ~0.35); a tau
known to ~5 % - a property of the printed hinges, measured once, e.g. with a second drive
frequency or a step-and-hold - brings the offset to a few micrometres through the shift.

Samples used: the detected no-contact samples (``mask``), with a guard of travel
(``guard``) left out next to every contact boundary so that a detector's few-micrometre lag does
not put contact samples into the free path; at most :data:`MAX_FIT_SAMPLES`, evenly spaced in
time (the low-pass itself runs over every sample of the log).  A release the detector missed is
not taken for free travel: a grasp controller opens fast (1 A/s, ~5 mm/s), and on such a release the
detector can see no end of contact, or one far above the touch, and call the pass free from the
object down (on a twin's robot session a fifth to a third of the releasing pass, its F̂ up to 0.9 N
above the free path's).  In the fit those samples made the free path look stiff and the lag small:
g 1.45 median (1.23-1.72) against the twin's 1.2, beta at 0 and tau at its lower bound, the offset
at the onset 0 +- 0.27 mm, and the diameter stated at +-0.375 mm median (worst +-0.98 mm) where it
was off by 0.064 mm (``benchmarks/session_robot_grasps.py``, 20 rigs x 4 grasps; with the rule
below +-0.115 mm, off by 0.054 mm, 99 % within 2 sigma).  So when a releasing pass that follows a
clamping pass ended in contact shows no contact, or its last contact more than
:data:`MAX_RELEASE_SHIFT` above that pass's touch, only its samples below the touch (less
``guard``) are fitted (:func:`_without_missed_release`); a release the detector saw is read as it
is.  The detector now finds a fast release's lift-off (:mod:`sensgrip.estimation.pose`, "Fast
releases", with :data:`~sensgrip.estimation.pose.MAX_RELEASE_SHIFT`, the same bound, defined there) or
says in a note that it could not; the rule stays for a release it could not resolve, which would
otherwise read its contact as free travel.

Shared errors and uncertainty: F̂'s errors that every sample has in common (``error_modes``: the
calibration's parameter covariance and, with a kriging calibration, its gain error's posterior,
the run's own offset and the stage dynamics' uncertainty,
:func:`sensgrip.estimation.force.force_error_modes`) are fitted with the four unknowns as nuisance
unknowns with their stated prior, ``F̂ = g F_free(X - s) + D delta``, ``delta ~ N(0, S)``
(generalised least squares: tau searched on that cost, :func:`_shared_error_weight`, then
Gauss-Newton on all four, :func:`_shared_error_step`).  Why: with one drive frequency and a nearly
straight free force (nylon: 168 N/m within 0.3 % over 0-3 mm, F_free(0) = 0) a slope error of F̂
in X *is* a change of ``g``, ``beta`` trades with ``g`` at fixed ``g beta`` (the hysteresis), and
a constant or curved error moves tau too: the offset then depends on what those errors may be.
The plain fit takes them as nil and only widened its sigma by the modes.  The amplifier's gain
pattern (App. B) is such an error on the twin: the plain fit's offset at the onset came out
13.3 um (median; worst 58 um) from the twin's creep, 97 % within its stated 2 sigma (median
sigma 35 um); with the modes fitted 2.6 um (worst 16 um), 100 % within 2 sigma (median sigma
15 um) (scratch probe of stop 30: default twin, seeds 0-19 x 88/90/92/94 mm, the estimation
benchmark's calibration; seed 18, where the first try on two seeds had read it worse: 58 ->
13-14 um).  On a synthetic free path with a curved error drawn from the modes' prior the offset's
rms error falls tenfold, one draw's from 1.3 mm to 0.11 mm (tests/estimation/test_relaxation.py).
A pure slope error is different: there the modes' prior alone sets how far ``g`` may move, and
with none present the noise moves the estimate along that valley within its stated sigma (on
the synthetic path with no error and a 30 mN/mm prior: 18 um at a 16 um sigma, where the plain
fit is right) - the price of not assuming the calibration exact.  The scale of the noise is
the plain fit's residual variance times the residual's integrated autocorrelation time (the
residual of a force model is not white: the encoder's periodic error and the calibration's
slowly varying error are correlated over many samples, and a covariance from white noise would
state far too small an error); the covariance is the joint posterior's, ``delta`` marginalised.
Without ``error_modes`` it is the plain Gauss-Newton covariance at that scale.  The 1-sigma of
the offset at a sample follows by the delta method.

What the fit assumes and a user should know: one relaxation time (a material with a spectrum
of times leaves a residual, which the scale above then carries), a common hinge factor (unevenly
changed hinges also bend ``F_free``), and F̂ free of a drift over the log (a force offset would
be read as part of ``g``).  No truth of a twin is read: only F̂, X, t and the detected pose.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter

from sensgrip.errors import ConvergenceError, InputError, SolverError
from sensgrip.estimation.clock import SAMPLING_JITTER_RTOL, fit_log_clock
from sensgrip.estimation.pose import MAX_RELEASE_SHIFT, path_runs
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM
from sensgrip.validation import (
    as_signal,
    require_integer,
    require_non_negative,
    require_number,
    require_positive,
    require_same_length,
)

__all__ = [
    "DEFAULT_GUARD",
    "DEFAULT_TAU_BOUNDS",
    "FreeRelaxationFit",
    "JITTER_RTOL",
    "MAX_FIT_SAMPLES",
    "MIN_FIT_SAMPLES",
    "UNFITTED_RELAXATION_SIGMA",
    "UNRESOLVED_OFFSET_SIGMA",
    "fit_free_hinge_scale",
    "fit_free_relaxation",
    "OnsetShiftOffset",
    "lowpass_zero_state",
    "offset_from_onset_shift",
    "uniform_log",
]

#: accepted spread of the time steps about their mean for the stamps to be the clock as they are [-]
#: (:data:`sensgrip.estimation.clock.SAMPLING_JITTER_RTOL`); beyond it :func:`uniform_log` fits the
#: stamps to a uniform clock (jitter, float32 time) and finds the gaps
JITTER_RTOL = SAMPLING_JITTER_RTOL
#: travel left out of the fit next to each contact boundary [m]: several times the breakpoint
#: detector's onset error on the twin (median 5 um, worst 21 um, benchmarks/estimation_figures.py)
DEFAULT_GUARD = 0.05 * MM
#: most samples the fit evaluates (evenly spaced in time); 20 000 keep a fit at ~0.1-0.2 s and
#: leave the estimate's noise far below the residual's correlated part
MAX_FIT_SAMPLES = 20_000
#: fewest no-contact samples a fit accepts (four unknowns and a residual autocorrelation)
MIN_FIT_SAMPLES = 200
#: least slider travel of the fitted samples on each path [m]: below it the force hardly changes and
#: g, beta and s_0 cannot be told apart.  Both paths are needed: on a monotone approach at speed v
#: the low-pass is ``X - v tau`` and the offset ``beta (X - v tau)`` is a softer hinge plus a
#: constant (a controller's 7 s grasp log fitted -115 +- 12 um where the twin's creep was -68 um)
MIN_FIT_TRAVEL = 0.5 * MM
#: bounds of the unknowns: beta in [0, 0.9] (relaxation follows the pose and never reverses it; a
#: relaxed modulus above a tenth of the instantaneous one), u_0 within a stroke of the log's
#: travel (module notes), g in [0.1, 10], tau in ``tau_bounds``
_BETA_MAX = 0.9
_G_BOUNDS = (0.1, 10.0)
#: search range of the relaxation time constant [s]: from a few samples' worth to far beyond any
#: log of a few periods (a longer tau is indistinguishable from a constant offset).  The lower end
#: also keeps a fit from reading a stiffness change as relaxation: with tau -> 0 the offset
#: ``beta X`` follows the slider without lag and the force cannot tell it from a softer hinge
#: (a 2 mN-noise log made with no relaxation then fitted 0.01 at 10 ms, 40 um of offset)
DEFAULT_TAU_BOUNDS = (0.2, 200.0)
#: 1-sigma of the relaxation offset at an onset when it cannot be fitted (a one-way approach, a
#: stream) [m]: on the twin (whose creep is tuned to III.H's clamp/release shift) the offset at
#: the clamping onset over the 140 default-twin logs of benchmarks/estimation_figures.py has |s|
#: median 36 um, largest 109 um; 50 um puts ~93 % of them within 2 sigma.  A rig's own size: the
#: offset ``sensgrip analyze --design`` fits on an Experiment-2 log
UNFITTED_RELAXATION_SIGMA = 50.0e-6
#: a fit whose offset at the onset is less certain than this does not resolve the relaxation [m]:
#: it then says less than the unfitted bound, and the onset keeps that bound instead.  Twice
#: :data:`UNFITTED_RELAXATION_SIGMA`: every creeping log of the default and the stress twin
#: states <= 52 um with F̂'s shared errors fitted (stop 30: 80 + 60 default-twin logs, 85-95 mm,
#: and 80 stress-twin logs), while a log whose hinges hardly creep (the ideal twin) either leaves tau
#: at its lower bound, where beta X trades against g and the sigma runs to millimetres, or resolves
#: beta ~ 0 at 16-80 um, or at 0.1-0.4 mm, which made the diameter's sigma 0.2-0.8 mm against the
#: ~0.11 mm of the unfitted bound (ideal twin, seeds 0-7 x 88-94 mm).  It was 0.5 mm, ten times
#: the unfitted bound, when the plain fit stated creeping logs to 62 um
UNRESOLVED_OFFSET_SIGMA = 2.0 * UNFITTED_RELAXATION_SIGMA
#: Gauss-Newton steps per tau and the offset change that ends them [m] (the model is nearly
#: linear in the offset: 3-5 steps reach 1 nm)
_GN_ITER = 50
_GN_TOL = 1e-9
#: points of the log-spaced tau search before the refinement
_TAU_GRID = 32
#: spacing of the free-motion table [m] and its margin beyond the fitted travel [m] (the model
#: is read at X - s: s stays below beta times the travel)
_TABLE_STEP = 0.02 * MM
_TABLE_MARGIN = 1.5 * MM

_FREE_TABLES: "weakref.WeakKeyDictionary[GripperModel, dict[tuple[float, float], CubicSpline]]" = (
    weakref.WeakKeyDictionary())


def lowpass_zero_state(t: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """First-order low-pass ``L_tau[x]``, zero initial state, x held over each sample step (exact).

    Parameters
    ----------
    t : numpy.ndarray
        Sample times of a uniform sampling [s], possibly with gaps (missing samples) and jittered
        or single-precision stamps (:func:`sensgrip.estimation.clock.fit_log_clock`).
    x : numpy.ndarray
        Signal [any unit].
    tau : float
        Time constant [s].

    Notes
    -----
    The step is the fitted clock's: a jitter that does not accumulate moves each sample by a
    fraction of a step, which a low-pass of tau >= 0.2 s does not see.  Across a gap of ``m`` steps
    the state decays by ``a^m`` towards the last sample before it, the same hold the filter applies
    to every step (no sample is made up: the hold is the low-pass's own rule between samples; over
    the finder's 0.3 s gap at a few mm/s its error is below ``0.3 s / tau`` of the travel there).
    """
    clock = fit_log_clock(t)
    clock.require_uniform("the hinges' relaxation low-pass", owner="lowpass_zero_state")
    a = math.exp(-clock.step / tau)
    if not clock.gaps:
        return lfilter([0.0, 1.0 - a], [1.0, -a], x)
    out = np.empty(x.size)
    state = 0.0
    for (s, e), gap in zip(clock.blocks(), clock.gaps + (None,)):
        # the block's zero-state response plus its initial state's decay
        out[s:e] = lfilter([0.0, 1.0 - a], [1.0, -a], x[s:e])
        out[s:e] += state * np.power(a, np.arange(e - s))
        if gap is not None:  # y_(e-1+m) = a^m y_(e-1) + (1 - a^m) x_(e-1), m = missing + 1 steps
            am = a ** (gap.missing + 1)
            state = am * out[e - 1] + (1.0 - am) * x[e - 1]
    return out


def uniform_log(owner: str, t: Any, position: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(t, position)`` of a uniformly sampled log (the low-pass steps by one sample).

    The stamps may stray from the uniform clock by up to a quarter step (the time stamps of a real
    rig, or float32 times) and samples may be missing (gaps): :func:`sensgrip.estimation.clock.fit_log_clock`;
    the times returned are that clock's (the stamps when they are uniform).  A reversed or
    irregular axis is refused, the message naming where.
    """
    tt = as_signal(owner, "t", t, "s", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, t=tt, position=x)
    clock = fit_log_clock(tt)
    clock.require_uniform("the hinges' relaxation low-pass (it steps by one sample)", owner=owner)
    return clock.time, x


@dataclass(frozen=True, slots=True)
class FreeRelaxationFit:
    """Relaxation fitted to the free path's force of one log (module notes).

    Attributes
    ----------
    fraction : float
        beta, relaxed fraction of the slider position [-].
    time_constant : float
        tau [s].
    initial_position : float
        u_0, the past's low-passed slider position the log starts with [m] (``s_0 = beta u_0``).
    hinge_scale : float
        g, the common hinge-stiffness factor of the free path [-].
    covariance : tuple of tuple of float
        4 x 4 covariance of ``(g, beta, u_0, ln tau)`` [-, -, m, -], scaled as in the module notes.
    residual_rms : float
        RMS of ``F̂ - model`` over the fitted samples [N].
    correlation_time : float
        Integrated autocorrelation time of the residual, in fitted samples [-] (the factor on the
        white-noise covariance).
    samples : int
        Samples fitted.
    t0 : float
        Time of the log's first sample [s] (the origin of ``s_0``).
    """

    fraction: float
    time_constant: float
    initial_position: float
    hinge_scale: float
    covariance: tuple[tuple[float, ...], ...]
    residual_rms: float
    correlation_time: float
    samples: int
    t0: float

    def __post_init__(self) -> None:
        owner = "FreeRelaxationFit"
        if not (0.0 <= self.fraction <= _BETA_MAX and self.time_constant > 0.0 and self.hinge_scale > 0.0
                and math.isfinite(self.initial_position)):
            raise InputError(f"{owner}: fraction in [0, {_BETA_MAX}], time_constant > 0 [s], hinge_scale > 0 and a "
                             f"finite initial_position [m] expected, got {self.fraction!r}, {self.time_constant!r}, "
                             f"{self.hinge_scale!r}, {self.initial_position!r}")
        cov = np.asarray(self.covariance, dtype=float)
        if cov.shape != (4, 4) or not np.all(np.isfinite(cov)):
            raise InputError(f"{owner}: covariance must be a finite 4 x 4 matrix, got shape {cov.shape}")

    @property
    def fraction_sigma(self) -> float:
        """1-sigma of beta [-]."""
        return math.sqrt(max(self.covariance[1][1], 0.0))

    def _basis(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = self.time_constant
        low = lowpass_zero_state(t, x, tau)
        decay = np.exp(-(t - self.t0) / tau)
        # d L_tau[x] / d ln tau by a central difference (the filter is smooth in tau)
        h = 1e-4
        d_low = (lowpass_zero_state(t, x, tau * math.exp(h)) - lowpass_zero_state(t, x, tau * math.exp(-h))) / (2 * h)
        return low, decay, d_low

    def offset(self, t: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The offset ``s(t)`` and its 1-sigma per sample of the fitted log [m].

        Parameters
        ----------
        t : numpy.ndarray
            The log's uniform sample times [s] (the same log: s_0 belongs to its start).
        position : numpy.ndarray
            Slider position [m].
        """
        tt, x = uniform_log("FreeRelaxationFit.offset", t, position)
        low, decay, d_low = self._basis(tt, x)
        beta, u0 = self.fraction, self.initial_position
        s = beta * (u0 * decay + low)
        # derivatives in (g, beta, u_0, ln tau); d decay / d ln tau = decay (t - t0) / tau
        grad = np.column_stack([np.zeros_like(s), u0 * decay + low, beta * decay,
                                beta * (u0 * decay * (tt - self.t0) / self.time_constant + d_low)])
        cov = np.asarray(self.covariance)
        var = np.einsum("ij,jk,ik->i", grad, cov, grad)
        return s, np.sqrt(np.maximum(var, 0.0))

    def offset_at(self, t: np.ndarray, position: np.ndarray, index: int) -> tuple[float, float]:
        """The offset and its 1-sigma at sample ``index`` of the fitted log [m].

        The low-pass is causal, so only the samples up to ``index`` are filtered (a long log is not
        filtered whole for one value).
        """
        n = np.asarray(t).shape[0] if np.ndim(t) == 1 else 0
        if not (isinstance(index, (int, np.integer)) and 0 <= index < n):
            raise InputError(f"FreeRelaxationFit.offset_at: index must be a sample of the log (0..{n - 1}), "
                             f"got {index!r}")
        s, sigma = self.offset(t[: index + 1], position[: index + 1])
        return float(s[-1]), float(sigma[-1])

    def to_dict(self) -> dict[str, float | int]:
        """JSON-ready SI values."""
        return {"fraction": self.fraction, "fraction_sigma": self.fraction_sigma,
                "time_constant_s": self.time_constant, "initial_offset_m": self.fraction * self.initial_position,
                "hinge_scale": self.hinge_scale, "residual_rms_n": self.residual_rms, "samples": self.samples}


@dataclass(frozen=True, slots=True)
class OnsetShiftOffset:
    """The relaxation offset at a clamping onset read from the clamp/release shift (:func:`offset_from_onset_shift`).

    Attributes
    ----------
    offset : float
        ``s`` at the clamping onset [m].
    uncertainty : float
        Its 1-sigma from the shift's and the time constant's [m].
    fraction : float
        beta implied by the shift [-].
    time_constant : float
        The tau it was read with [s].
    """

    offset: float
    uncertainty: float
    fraction: float
    time_constant: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.offset) and self.uncertainty >= 0.0 and 0.0 <= self.fraction <= _BETA_MAX
                and self.time_constant > 0.0):
            raise InputError(f"OnsetShiftOffset: a finite offset [m], uncertainty >= 0 [m], fraction in "
                             f"[0, {_BETA_MAX}] and time_constant > 0 [s] expected, got {self.offset!r}, "
                             f"{self.uncertainty!r}, "
                             f"{self.fraction!r}, {self.time_constant!r}")


def offset_from_onset_shift(t: Any, position: Any, clamp_index: int, release_index: int, shift: float,
                            shift_sigma: float, time_constant: float, time_constant_sigma: float = 0.0, *,
                            initial_position: float = 0.0) -> OnsetShiftOffset:
    """The offset at a clamping half-contact onset from its shift to the releasing one, given tau (no F̂, no beta).

    Both onsets are the same proximal touch of the same disk, so in the unrelaxed model's frame
    they lie at one position ``u_c``: ``X_c = u_c + s(t_c)`` and ``X_r = u_c + s(t_r)``.  With
    ``s = beta a(t)``, ``a = u_0 e^(-(t - t_0)/tau) + L_tau[X]`` (the module's law), the shift
    ``X_r - X_c = beta (a(t_r) - a(t_c))`` fixes beta for the given tau, and

        s(t_c) = (X_r - X_c) a(t_c) / (a(t_r) - a(t_c)).

    The shift is read from the onsets alone (on the twin within 2.5 um median, worst 8 um, of
    the creep's own change: ``python benchmarks/diameter_errors.py``), so F̂'s shared errors,
    which limit :func:`fit_free_relaxation`, do not enter; beta is not needed either.  tau is:
    ``s(t_c)`` moves by ~0.1 mm per unit of ``ln tau`` on the twin's grasps, and one
    1.5-period log does not fix tau to better than ~30 % (module notes), so tau must come from
    elsewhere - the relaxation time of the rig, e.g. :func:`sensgrip.estimation.hysteresis.fit_relaxation`
    over many grasps of the same gripper (no diameters needed).

    Parameters
    ----------
    t, position : array_like
        The log's uniform sample times [s] and slider position [m] (its start is the origin of
        ``u_0``).
    clamp_index, release_index : int
        Samples of the clamping and the releasing half-contact onsets.
    shift, shift_sigma : float
        ``X_r - X_c`` and its 1-sigma [m] (the onsets' positions, not their samples' readings).
    time_constant, time_constant_sigma : float
        tau and its 1-sigma [s].
    initial_position : float
        u_0 [m]: 0 for hinges rested at the encoder's zero (the unloaded gripper at zero current,
        where the encoder is zeroed) before the log.

    Returns
    -------
    OnsetShiftOffset

    Raises
    ------
    InputError
        Bad arrays or indices, the two onsets at one low-passed position (the shift then says
        nothing of beta), or a shift that implies a beta outside [0, 0.9] (not relaxation: a
        detector's error, or onsets of different contacts).
    """
    owner = "offset_from_onset_shift"
    tt, x = uniform_log(owner, t, position)
    n = tt.size
    ic = require_integer(owner, "clamp_index", clamp_index, low=0, high=n - 1)
    ir = require_integer(owner, "release_index", release_index, low=0, high=n - 1)
    if ic == ir:
        raise InputError(f"{owner}: clamp_index and release_index must be different samples, both are {ic}")
    shift = require_number(owner, "shift", shift, "m")
    shift_sigma = require_non_negative(owner, "shift_sigma", shift_sigma, "m")
    tau = require_positive(owner, "time_constant", time_constant, "s")
    tau_sigma = require_non_negative(owner, "time_constant_sigma", time_constant_sigma, "s")
    u0 = require_number(owner, "initial_position", initial_position, "m")
    last = max(ic, ir) + 1

    def lag_pair(tau_: float) -> tuple[float, float]:
        low = lowpass_zero_state(tt[:last], x[:last], tau_)
        a_c_, a_r_ = (u0 * math.exp(-(tt[k] - tt[0]) / tau_) + float(low[k]) for k in (ic, ir))
        return a_c_, a_r_

    def offset(tau_: float) -> float:
        a_c, a_r = lag_pair(tau_)
        return shift * a_c / (a_r - a_c)

    a_c, a_r = lag_pair(tau)
    # a few nanometres of low-passed travel between the onsets: below any shift a detector reads
    if abs(a_r - a_c) < 1e-9:
        raise InputError(f"{owner}: the low-passed position is the same at both onsets ({a_c:.6g} m): the shift "
                         "cannot tell the relaxed fraction")
    beta = shift / (a_r - a_c)
    if not 0.0 <= beta <= _BETA_MAX:
        raise InputError(f"{owner}: the shift {shift:.4g} m implies a relaxed fraction {beta:.3g} at tau = "
                         f"{tau:.3g} s, outside [0, {_BETA_MAX}]: not a relaxation (a detector's error, or onsets of "
                         "different contacts)")
    s = shift * a_c / (a_r - a_c)
    # d s / d ln tau by a central difference (the low-pass is smooth in tau)
    h = 1e-3
    ds = (offset(tau * math.exp(h)) - offset(tau * math.exp(-h))) / (2 * h)
    sigma = math.hypot(abs(a_c / (a_r - a_c)) * shift_sigma, ds * tau_sigma / tau)
    return OnsetShiftOffset(offset=s, uncertainty=sigma, fraction=beta, time_constant=tau)


@dataclass(frozen=True, slots=True)
class _Inner:
    """One tau's solution: squared residual [N^2], (g, beta, u_0), residual [N], Jacobian."""

    sse: float
    x: tuple[float, float, float]
    r: np.ndarray
    jac: np.ndarray


def _free_force(gripper: GripperModel, x_lo: float, x_hi: float) -> CubicSpline:
    """The design's free-motion actuator force on ``[x_lo, x_hi]`` as a spline, cached per model."""
    key = (round(x_lo / _TABLE_STEP) * _TABLE_STEP, round(x_hi / _TABLE_STEP) * _TABLE_STEP)
    tables = _FREE_TABLES.setdefault(gripper, {})
    spline = tables.get(key)
    if spline is None:
        n = int(round((key[1] - key[0]) / _TABLE_STEP)) + 1
        grid = np.linspace(key[0], key[1], max(n, 4))
        try:
            result = gripper.sweep(grid)
        except (SolverError, ConvergenceError) as exc:
            raise SolverError(f"fit_free_relaxation: the design's free motion cannot be followed over "
                              f"{key[0] / MM:.3f}..{key[1] / MM:.3f} mm ({exc})") from exc
        if result.n != grid.size:
            raise SolverError(f"fit_free_relaxation: the design's free motion ends at X = {result.x[-1] / MM:.3f} mm, "
                              f"short of the {key[1] / MM:.3f} mm the log's free path needs")
        spline = CubicSpline(grid, np.asarray(result.force))
        tables[key] = spline
    return spline


def _guarded(mask: np.ndarray, x: np.ndarray, guard: float) -> np.ndarray:
    """``mask`` without the samples within ``guard`` of travel of a boundary to a masked-out sample."""
    keep = mask.copy()
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1  # first sample of each new run
    if guard == 0.0 or edges.size == 0:
        return keep
    starts = np.r_[0, edges]
    ends = np.r_[edges, mask.size]
    for a, e in zip(starts, ends):
        if not mask[a]:
            continue
        if a > 0:  # the run starts at a boundary
            keep[a:e] &= np.abs(x[a:e] - x[a]) >= guard
        if e < mask.size:  # the run ends at a boundary
            keep[a:e] &= np.abs(x[a:e] - x[e - 1]) >= guard
    return keep


def _correlation_time(r: np.ndarray) -> float:
    """Integrated autocorrelation time ``1 + 2 sum rho_k``, summed up to the first negative rho [-]."""
    n = r.size
    r = r - r.mean()
    f = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    if acf[0] <= 0.0:
        return 1.0
    rho = acf / acf[0]
    neg = np.flatnonzero(rho[1:] <= 0.0)
    stop = int(neg[0]) + 1 if neg.size else n
    return float(max(1.0, 1.0 + 2.0 * np.sum(rho[1:stop])))


def _modes(owner: str, error_modes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
           use: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``error_modes(use)`` as float arrays, D (n, m) and S (m, m), checked."""
    d_modes, s_modes = (np.asarray(a, dtype=float) for a in error_modes(use))
    if d_modes.ndim != 2 or d_modes.shape[0] != use.size or s_modes.shape != (d_modes.shape[1],) * 2:
        raise InputError(f"{owner}: error_modes must give D of shape ({use.size}, m) and S of shape (m, m), got "
                         f"{d_modes.shape} and {s_modes.shape}")
    return d_modes, s_modes


def _mode_factor(d_modes: np.ndarray, s_modes: np.ndarray) -> np.ndarray:
    """``D L`` with ``S = L L^T`` [N per unit of z]: the shared errors as ``D L z``, ``z ~ N(0, I)``;
    a mode with no variance (or a round-off negative one) adds no column."""
    ev, vec = np.linalg.eigh(0.5 * (s_modes + s_modes.T))
    keep = ev > max(float(ev.max(initial=0.0)), 0.0) * 1e-12
    return d_modes @ (vec[:, keep] * np.sqrt(ev[keep]))


def _shared_error_weight(b: np.ndarray, noise_var: float) -> Callable[[np.ndarray], np.ndarray]:
    """``v -> W v`` with ``W = I - B (B^T B + noise_var I)^-1 B^T``, ``B = D L`` (:func:`_mode_factor`):
    for a residual r, ``r^T W r = min_z |r - B z|^2 + noise_var |z|^2``, the cost of a least-squares fit
    in which F̂'s shared errors are fitted too with their prior (``noise_var`` [N^2], the per-sample
    noise)."""
    z_of = np.linalg.inv(b.T @ b + noise_var * np.eye(b.shape[1]))  # z = z_of B^T v, the best z for v

    def weigh(v: np.ndarray) -> np.ndarray:
        return v - b @ (z_of @ (b.T @ v))

    return weigh


def _shared_error_step(jac: np.ndarray, r: np.ndarray, noise_var: float, dl: np.ndarray,
                       free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One Gauss-Newton step of a least-squares fit with F̂'s shared errors as nuisance unknowns.

    The data are ``F̂ = model(theta) + D delta + noise`` with ``delta ~ N(0, S)`` (``error_modes``)
    and a noise of variance ``noise_var`` per sample [N^2] (scaled by the residual's correlation
    time); linearised at the present parameters (residual ``r = F̂ - model`` [N], Jacobian
    ``jac = dr/dtheta``; ``dl = D L`` with ``S = L L^T``, :func:`_mode_factor`) the step ``Delta``
    and ``delta = L z`` minimise ``|r + J Delta - D L z|^2 / noise_var + |z|^2`` (module notes,
    "Shared errors and uncertainty").  Parameters not ``free`` (at a bound) keep their value.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The step of the parameters and their posterior covariance (``delta`` marginalised).
    """
    p, m = jac.shape[1], dl.shape[1]
    a = np.hstack([jac, -dl])
    normal = a.T @ a / noise_var
    normal[p:, p:] += np.eye(m)
    rhs = -(a.T @ r) / noise_var
    use = np.concatenate([np.asarray(free, dtype=bool), np.ones(m, dtype=bool)])
    step = np.zeros(p + m)
    step[use] = np.linalg.lstsq(normal[np.ix_(use, use)], rhs[use], rcond=None)[0]
    return step[:p], np.linalg.pinv(normal)[:p, :p]


def _without_missed_release(mask: np.ndarray, x: np.ndarray, codes: np.ndarray, guard: float) -> np.ndarray:
    """``mask`` less the releasing samples a missed release left in it (module notes, "Samples used").

    A clamping run that ends in contact turns at the object, and the release that follows leaves it
    near where the clamping run first touched it: above that touch by the hold's creep (the hinges
    relax towards the closed pose), the thesis's 0.5 mm at most (III.H, Fig. 18).  When the
    releasing run's contact ends more than :data:`MAX_RELEASE_SHIFT` above the touch, or shows no
    contact at all, the detector missed the release (a robot's fast opening), and of that run only
    the samples below the touch, less ``guard``, are kept: free whatever the release's own end was."""
    keep = mask
    runs = path_runs(codes)
    for (a, b, code), (c, e, nxt) in zip(runs[:-1], runs[1:]):
        if not (code > 0 > nxt and not mask[b - 1]):
            continue
        touch = float(np.min(x[a:b][~mask[a:b]]))
        held = x[c:e][~mask[c:e]]
        if held.size and float(np.min(held)) <= touch + MAX_RELEASE_SHIFT:
            continue
        if keep is mask:
            keep = mask.copy()
        keep[c:e] &= x[c:e] < touch - guard
    return keep


def _free_samples(owner: str, t: Any, position: Any, force: Any, mask: Any, gripper: GripperModel, path: Any,
                  guard: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``(t, X, F̂, use)`` of a free-path fit: ``use`` the fitted samples (no contact,
    ``guard`` from its boundaries, enough travel on both paths, thinned to MAX_FIT_SAMPLES)."""
    tt, x = uniform_log(owner, t, position)
    f = as_signal(owner, "force", force, "N", min_samples=2)
    m = np.asarray(mask)
    if m.dtype != bool or m.shape != x.shape:
        raise InputError(f"{owner}: mask must be a boolean array with one value per sample ({x.size}), got "
                         f"dtype {m.dtype} and shape {m.shape}")
    require_same_length(owner, t=tt, force=f)
    codes = np.asarray(path)
    if codes.shape != x.shape or not np.all(np.isin(codes, (-1, 1))):
        raise InputError(f"{owner}: path must hold +1 (clamping) or -1 (releasing) per sample ({x.size}), got shape "
                         f"{codes.shape} and values {np.unique(codes)[:5].tolist()}")
    if not isinstance(gripper, GripperModel):
        raise InputError(f"{owner}: gripper must be a sensgrip.mechanics.GripperModel, got {type(gripper).__name__}")
    guard = require_non_negative(owner, "guard", guard, "m")
    use = np.flatnonzero(_guarded(_without_missed_release(m, x, codes, guard), x, guard))
    if use.size < MIN_FIT_SAMPLES:
        raise InputError(f"{owner}: {use.size} free samples away from the contact boundaries, at least "
                         f"{MIN_FIT_SAMPLES} needed (a log that never moves freely says nothing of the relaxation)")
    for code, name in ((1, "clamping"), (-1, "releasing")):
        on_path = x[use][codes[use] == code]
        travel = float(np.ptp(on_path)) if on_path.size else 0.0
        if travel < MIN_FIT_TRAVEL:
            raise InputError(f"{owner}: the free samples span {travel / MM:.3f} mm of travel on the {name} path, at "
                             f"least {MIN_FIT_TRAVEL / MM:.2g} mm on each path needed: the relaxation shows as the lag "
                             "between the two directions, and one direction alone cannot tell it from the hinge factor")
    if use.size > MAX_FIT_SAMPLES:
        use = use[np.linspace(0, use.size - 1, MAX_FIT_SAMPLES).round().astype(np.int64)]
    return tt, x, f, use


def fit_free_relaxation(t: Any, position: Any, force: Any, mask: Any, gripper: GripperModel, path: Any, *,
                        guard: float = DEFAULT_GUARD,
                        tau_bounds: tuple[float, float] = DEFAULT_TAU_BOUNDS,
                        error_modes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
                        ) -> FreeRelaxationFit:
    """Fit ``F̂ = g F_free(X - beta (u_0 e^(-t/tau) + L_tau[X]))`` to the no-contact samples of one log.

    Parameters
    ----------
    t : array_like
        Uniform sample times [s].
    position : array_like
        Slider position X [m].
    force : array_like
        F̂, the actuator force estimate on the linkage [N] (with the stage dynamics removed when
        the calibration has them).
    mask : array_like of bool
        The samples with no contact (e.g. ``PoseResult.pose == Pose.NO_CONTACT``).
    gripper : GripperModel
        The design (its free-motion force).
    path : array_like of int
        Path per sample, +1 clamping and -1 releasing (:func:`sensgrip.estimation.pose.label_paths`,
        ``PoseResult.path``).  The free samples must cover :data:`MIN_FIT_TRAVEL` on each path.
    guard : float
        Travel left out next to each contact boundary [m].
    tau_bounds : (float, float)
        Search range of tau [s].
    error_modes : callable, optional
        ``error_modes(indices) -> (D, S)``: F̂'s errors shared by the samples at ``indices`` as
        modes, ``F̂ - F ~ D delta`` with ``delta ~ N(0, S)`` (e.g. from
        :func:`sensgrip.estimation.force.force_error_modes`).  They are fitted as nuisance
        unknowns with that prior (module notes, "Shared errors and uncertainty"); without them the
        fit takes F̂ as free of shared errors and its covariance holds only the residual's scatter.

    Returns
    -------
    FreeRelaxationFit

    Raises
    ------
    InputError
        Bad arrays, or too few free samples or too little free travel on either path to tell the
        unknowns apart.
    SolverError
        The design's free motion cannot be followed over the travel the fit needs.
    ConvergenceError
        The least-squares refinement did not converge.
    """
    owner = "fit_free_relaxation"
    tau_lo, tau_hi = (require_positive(owner, "tau_bounds", b, "s") for b in tau_bounds)
    if not tau_lo < tau_hi:
        raise InputError(f"{owner}: tau_bounds must be (low, high) with low < high [s], got {tau_bounds!r}")
    tt, x, f, use = _free_samples(owner, t, position, force, mask, gripper, path, guard)
    xu, fu, tu = x[use], f[use], tt[use]
    x_lo, x_hi = float(np.min(x)), float(np.max(x))
    spline = _free_force(gripper, x_lo - _TABLE_MARGIN, x_hi + _TABLE_MARGIN)
    dspline = spline.derivative()
    f0, k0 = spline(xu), dspline(xu)
    log_tau_bounds = (math.log(tau_lo), math.log(tau_hi))

    columns: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def offset_columns(log_tau: float) -> tuple[np.ndarray, np.ndarray]:
        # the low-pass runs over every sample of the log (its state carries the whole history); kept
        # per tau on the fitted samples, as the search with F̂'s shared errors runs the same grid again
        if log_tau not in columns:
            tau = math.exp(log_tau)
            columns[log_tau] = lowpass_zero_state(tt, x, tau)[use], np.exp(-(tu - tt[0]) / tau)
        return columns[log_tau]

    stroke = gripper.design.slider.stroke
    u_bounds = (x_lo - stroke, x_hi + stroke)

    def inner(log_tau: float, weigh: Callable[[np.ndarray], np.ndarray] | None = None) -> _Inner:
        """(g, beta, u_0) for one tau (tau outside: with beta -> 0 neither u_0 nor tau moves the
        model, and a joint search wanders along that valley).  Gauss-Newton on the exact model:
        at the current offset s_k, ``F_free(X - s) ~ F(u_k) - k(u_k) (s - s_k)`` with
        ``u_k = X - s_k`` is linear in ``(g, g beta, g beta u_0)``; the bounds are kept by
        solving again with the bound parameter fixed.  ``weigh`` applies the shared errors'
        weight W (:func:`_shared_error_weight`): the least squares then also fit them, with their
        prior, and the cost is ``r^T W r``."""
        low, decay = offset_columns(log_tau)
        g, beta, u0 = 1.0, 0.0, 0.0

        def solve(*cols: np.ndarray) -> np.ndarray:
            a = np.column_stack(cols)
            if weigh is None:
                sol, *_ = np.linalg.lstsq(a, fu, rcond=None)
            else:
                wa = weigh(a)
                sol, *_ = np.linalg.lstsq(a.T @ wa, wa.T @ fu, rcond=None)
            return sol

        for _ in range(_GN_ITER):
            lag = u0 * decay + low
            s_k = beta * lag
            uk = xu - s_k
            fk, kk = spline(uk), dspline(uk)
            base = fk + kk * s_k
            g_n, q1, q2 = solve(base, -kk * low, -kk * decay)
            beta_n = q1 / g_n if g_n > 0.0 else 0.0
            if not 0.0 < beta_n <= _BETA_MAX:
                # at a bound of beta (nil or the largest): u_0 then has no say beyond beta u_0
                beta_n = min(max(beta_n, 0.0), _BETA_MAX)
                (g_n,) = solve(base - kk * beta_n * low)
                u0_n = u0
            else:
                u0_n = q2 / q1
                if not u_bounds[0] <= u0_n <= u_bounds[1]:
                    u0_n = min(max(u0_n, u_bounds[0]), u_bounds[1])
                    g_n, q1 = solve(base, -kk * (u0_n * decay + low))
                    beta_n = min(max(q1 / g_n, 0.0), _BETA_MAX) if g_n > 0.0 else 0.0
            if not _G_BOUNDS[0] <= g_n <= _G_BOUNDS[1]:
                raise ConvergenceError(f"{owner}: the hinge factor came out {g_n:.3g}, outside "
                                       f"{_G_BOUNDS[0]}..{_G_BOUNDS[1]}: the force does not look like the design's "
                                       "free motion (another design, a wrong calibration, or contact samples)")
            step = float(np.max(np.abs(beta_n * (u0_n * decay + low) - s_k)))
            g, beta, u0 = float(g_n), float(beta_n), float(u0_n)
            if step < _GN_TOL:
                break
        else:
            raise ConvergenceError(f"{owner}: the offset did not settle within {_GN_ITER} Gauss-Newton steps "
                                   f"at tau = {math.exp(log_tau):.3g} s (last step {step:.3g} m)")
        lag = u0 * decay + low
        u = xu - beta * lag
        r = fu - g * spline(u)
        gk = g * dspline(u)
        jac = np.column_stack([-spline(u), gk * lag, gk * beta * decay])
        return _Inner(float(r @ (r if weigh is None else weigh(r))), (g, beta, u0), r, jac)

    grid = np.linspace(*log_tau_bounds, _TAU_GRID)

    def search(weigh: Callable[[np.ndarray], np.ndarray] | None) -> tuple[float, _Inner]:
        """The tau of least cost: the log-spaced grid, then a bounded refinement about its best.
        With the shared errors fitted a tau whose solve leaves the bounds of g scores as no fit (the
        modes can take up most of g's column there, the search moves on); with none left it raises."""
        no_fit = math.inf

        def sse(v: float) -> float:
            if weigh is None:
                return inner(v).sse
            try:
                return inner(v, weigh).sse
            except ConvergenceError:
                return no_fit

        cost = np.array([sse(float(v)) for v in grid])
        j = int(np.argmin(cost))
        if not math.isfinite(cost[j]):
            inner(float(grid[j]), weigh)  # raises, saying why
        no_fit = 10.0 * float(np.max(cost[np.isfinite(cost)]))  # finite for the refinement's parabolas
        best = minimize_scalar(lambda v: sse(float(v)), bounds=(grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]),
                               method="bounded", options={"xatol": 1e-4})
        v = float(best.x) if best.success and best.fun <= cost[j] else float(grid[j])
        return v, inner(v, weigh)

    log_tau, sol = search(None)
    h = 1e-4  # step of ln tau for d r / d ln tau, by a central difference

    def residual_jac(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residual [N], Jacobian and offset s [m] on the fitted samples at (g, beta, u_0, ln tau)."""
        g_, b_, u_, v_ = (float(c) for c in theta)

        def residual_at(v: float) -> np.ndarray:
            low, decay = offset_columns(v)
            return fu - g_ * spline(xu - b_ * (u_ * decay + low))

        low, decay = offset_columns(v_)
        lag = u_ * decay + low
        u = xu - b_ * lag
        gk = g_ * dspline(u)
        d_tau = (residual_at(v_ + h) - residual_at(v_ - h)) / (2 * h)
        return fu - g_ * spline(u), np.column_stack([-spline(u), gk * lag, gk * b_ * decay, d_tau]), b_ * lag

    theta = np.array([*sol.x, log_tau])
    r, jac, offset = residual_jac(theta)
    n, p = r.size, jac.shape[1]
    tau_int = _correlation_time(r)
    # the noise's scale is the plain fit's residual (it also holds the shared errors' part: the data
    # then weigh a little less against the modes' prior than they could, the cautious side)
    var = float(r @ r) / (n - p) * tau_int
    if error_modes is None:
        cov = var * np.linalg.pinv(jac.T @ jac)
    else:
        # F̂'s shared errors (the calibration's, the amplifier's gain pattern, the run's offset) as
        # nuisance unknowns with their stated prior, fitted with the four (module notes, "Shared errors
        # and uncertainty"): tau searched again on that cost (a constant or curved error can move the
        # plain fit's tau into another valley), then Gauss-Newton on all four for the posterior
        dl = _mode_factor(*_modes(owner, error_modes, use))
        log_tau, sol = search(_shared_error_weight(dl, var))
        theta = np.array([*sol.x, log_tau])
        r, jac, offset = residual_jac(theta)
        # bounds of (g, beta, u_0, ln tau): a parameter at one is held, a step past one stops there (g is
        # not bounded here but checked: leaving _G_BOUNDS means no fit)
        lower = np.array([-math.inf, 0.0, u_bounds[0], log_tau_bounds[0]])
        upper = np.array([math.inf, _BETA_MAX, u_bounds[1], log_tau_bounds[1]])
        for _ in range(_GN_ITER):
            step, cov = _shared_error_step(jac, r, var, dl, (lower < theta) & (theta < upper))
            new = np.clip(theta + step, lower, upper)
            if not _G_BOUNDS[0] <= new[0] <= _G_BOUNDS[1]:
                raise ConvergenceError(f"{owner}: with F̂'s shared errors fitted the hinge factor came out "
                                       f"{new[0]:.3g}, outside {_G_BOUNDS[0]}..{_G_BOUNDS[1]}")
            theta = new
            r, jac, new_offset = residual_jac(theta)
            moved = float(np.max(np.abs(new_offset - offset)))
            offset = new_offset
            if moved < _GN_TOL:
                break
        else:
            raise ConvergenceError(f"{owner}: with F̂'s shared errors fitted the offset did not settle within "
                                   f"{_GN_ITER} Gauss-Newton steps (last step {moved:.3g} m)")
    g, beta, u0, log_tau = (float(c) for c in theta)
    return FreeRelaxationFit(fraction=beta, time_constant=math.exp(log_tau), initial_position=u0, hinge_scale=g,
                             covariance=tuple(tuple(float(v) for v in row) for row in cov),
                             residual_rms=float(np.sqrt(np.mean(r * r))), correlation_time=tau_int,
                             samples=int(n), t0=float(tt[0]))


def fit_free_hinge_scale(t: Any, position: Any, force: Any, mask: Any, gripper: GripperModel, path: Any, *,
                         guard: float = DEFAULT_GUARD,
                         error_modes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
                         ) -> tuple[float, float]:
    """The hinge factor ``g`` of ``F̂ = g F_free(X)`` and its 1-sigma [-], on the samples
    :func:`fit_free_relaxation` fits, with no relaxation.

    For a log whose hinges do not creep measurably: there the relaxation's fraction and time
    constant are not identified (with tau at its lower bound the offset ``beta X`` trades against
    ``g``), and :func:`fit_free_relaxation`'s covariance then states g to +-400 % although the free
    path fixes it to a few %.  Its uncertainty is the residual's scatter (scaled by its
    correlation time); with ``error_modes`` F̂'s shared errors are fitted with g under their prior, as
    in that fit, and its uncertainty is their joint posterior's.

    Parameters
    ----------
    t, position, force, mask, gripper, path, guard, error_modes
        As :func:`fit_free_relaxation`.

    Returns
    -------
    (float, float)
        ``g`` and its 1-sigma [-].
    """
    owner = "fit_free_hinge_scale"
    tt, x, f, use = _free_samples(owner, t, position, force, mask, gripper, path, guard)
    spline = _free_force(gripper, float(np.min(x)) - _TABLE_MARGIN, float(np.max(x)) + _TABLE_MARGIN)
    col = spline(x[use])
    norm = float(col @ col)
    if not norm > 0.0:
        raise InputError(f"{owner}: the design's free force is nil over the fitted travel: no hinge factor")
    g = float(col @ f[use]) / norm
    if not _G_BOUNDS[0] <= g <= _G_BOUNDS[1]:
        raise ConvergenceError(f"{owner}: the hinge factor came out {g:.3g}, outside {_G_BOUNDS[0]}..{_G_BOUNDS[1]}: "
                               "the force does not look like the design's free motion")
    r = f[use] - g * col
    noise_var = float(r @ r) / (r.size - 1) * _correlation_time(r)
    if error_modes is None:
        return g, math.sqrt(noise_var / norm)
    # with F̂'s shared errors as nuisance unknowns, as fit_free_relaxation (g is linear: one step)
    dl = _mode_factor(*_modes(owner, error_modes, use))
    step, cov = _shared_error_step(-col[:, None], r, noise_var, dl, np.ones(1, dtype=bool))
    g += float(step[0])
    if not _G_BOUNDS[0] <= g <= _G_BOUNDS[1]:
        raise ConvergenceError(f"{owner}: with F̂'s shared errors fitted the hinge factor came out {g:.3g}, outside "
                               f"{_G_BOUNDS[0]}..{_G_BOUNDS[1]}")
    return g, math.sqrt(float(cov[0, 0]))
