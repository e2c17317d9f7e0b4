"""Actuator-force calibration: paper eqs 19-20, thesis 5.5.5 eqs 12-13 (Experiment 1, II.G1).

The stage's net force on its load is estimated from the coil current I and the slider
position X alone (eq 19)::

    F_act = (a X^2 + b X + c) I - K (X - X0)  [+ d]

``K_f(X) = a X^2 + b X + c`` is :func:`sensgrip.devices.vcm.force_constant` (imported, never
re-written) and ``K`` is the guide stiffness.  The model is linear in ``(a, b, c, K)``, so the
calibration is one linear least-squares solve of eq 20 (``A p = F`` with the rows
``[X^2 I, X I, I, X0 - X]``).  ``d`` is an optional constant offset, an extension beyond the
thesis (see "Offset" below).

Conventions
-----------
* **Axis.**  X is the slider (coil) position along +x, the direction in which a positive
  current pushes (``K_f > 0``), in metres from the encoder zero.  ``X0`` is the position at which
  the guide spring exerts no net force *in the orientation of the calibration* (see "Moving
  mass").
* **Force sign.**  ``F_act`` is the force the stage delivers to its load along +x [N]: what is
  left of the Lorentz force after the guide spring has taken its share.  It is positive when the
  stage pushes or pulls the load towards +x.  In Experiment 1 the stage stands vertical with +x
  pointing up (the twin's ``StageParams.tilt = pi/2``) and a weight of mass ``m`` hangs on it,
  so holding it still takes ``F_act = +m g`` (:func:`hung_weight_force`).
* **Residuals** are ``F_prescribed - F_estimated`` ("true value - estimated value", paper
  III.B, Fig. 12).
* **Quasi-static.**  Eq 19 has no inertia term (paper Fig. 7): pass only settled samples (the
  thesis logs X once per current step); ``fit_calibration_from_log(samples=...)`` selects them.
  :func:`settled_means` is the one step average (the twin's settled rows,
  :func:`sensgrip.experiments.runner.settled_rows`, and a raw lab log's,
  :func:`sensgrip.estimation.calibration_file.settled_calibration_rows`).

Moving mass (why the stage's own weight is not in the prescribed force)
-----------------------------------------------------------------------
Eq 19 has no constant term, so the least-squares fit cannot absorb a constant force such as
the weight ``m_s g`` of the stage's own moving mass (coil, carriage, clamps: 0.17 kg effective,
``m_s g / K = 2.75 mm`` of sag, see :mod:`sensgrip.devices.stage`).  sensgrip follows the
thesis (5.5.5: "X0 equals zero during the measurement") and **references X to the unloaded
state**: X0 is the rest position of the vertical stage at zero current with no weight hung, the
state in which the encoder was zeroed.  In that state the guide's pre-deflection carries
``m_s g``, and the stage's own weight cancels exactly out of eq 19::

    K_f I - K (x - x_free) - m_s g - m g = 0   with   X0 = x_free - m_s g / K
    =>  K_f I - K (X - X0) = m g

so the prescribed force is the **hung weight only**, ``F = m g`` (0, 50, 100 g in II.G1;
50 to 500 g in 5.5.5).  If X is referenced anywhere else (an index mark, the horizontal rest
position), the data carry an unknown constant ``K X0' - m_s g``: fit it with
``fit_offset=True``.  ``d`` and ``K X0`` enter eq 19 identically, so with ``fit_offset=True``
X0 is no longer identified on its own; :attr:`ActuatorForceParams.equivalent_x0` gives the X0
that reproduces the same forces with ``d = 0``.

The offset belongs to the calibration set-up, not to the motor.  The same holds for X0: when
the stage is turned from vertical (Experiment 1) to horizontal (Experiment 2) its zero-current
rest position moves by ``m_s g / K``, so X0 (or d) must be re-referenced to the orientation of
use, e.g. ``dataclasses.replace(params, x0=rest_position_measured_at_zero_current)``.

Offset
------
Two things put a constant d into eq 19: an X reference other than the unloaded rest (above), and a
current reading's zero offset ``i_0``, which adds ``K_f(X) i_0`` (nearly constant: K_f changes by
~1e-3 per mm) - a shunt sensor's (5.4.1, Table 2: "offset very low"; 1 mA on the twin, 4.9 mN).  A
commanded current has no zero offset by construction ('perfect source', II.F), but the X reference
is the user's, so neither cause can be ruled out from the channel's name.  Left out, an offset
biases c (the shunt's 1 mA put c 2-4 standard errors off on 11 of 20 twin rigs); fitted where there
is none, it costs c some precision (d and c share the ``I`` direction over 0.1-1.4 A).
:func:`sensgrip.estimation.calibration_file.calibrate_log` (and ``sensgrip calibrate
--fit-offset``) therefore decides from the rows by default (``fit_offset="auto"``,
:class:`OffsetChoice`): eq 19 is fitted with d, and d is kept when its Wald statistic rejects d = 0
at :data:`OFFSET_TEST_LEVEL` (two-sided 1 %); the decision, z, p and level are recorded in the
calibration file and its JSON.  On 20 rigs of each twin (benchmarks/calibration_convergence.py):
the shunt's offset was fitted on 20 of 20 (|z| 4.9-44; c then within 2 sigma on 90 % instead of 45 %),
the commanded current's on 1 of 20 (|z| median 0.5, largest 2.78; on that rig a, b, c, K moved by
less than 0.9 sigma and stayed within 2 sigma), about the 1 % the level states.  ``"yes"`` and
``"no"`` skip the test; :func:`fit_calibration` itself keeps the boolean ``fit_offset``.

Numerics
--------
The columns of eq 20 differ by orders of magnitude in SI (``X^2 I`` ~ 1e-4, ``I`` ~ 1), so the
solve uses the column-normalised design matrix ``A D^-1`` (``D`` = column norms) and its SVD.
The reported condition number is that of the normalised matrix (unit-independent: it measures
collinearity of the regressors, not their units).  A normalised condition number above
:data:`RANK_CONDITION_LIMIT` counts as rank deficient and raises, naming the parameters the data
cannot separate and the likely cause.  The covariance is ``s^2 (A^T A)^-1`` with the residual
variance ``s^2 = sum(r^2) / (n - p)``: the classical result for noise on the prescribed force,
independent and of equal variance.  Noise on the regressors (encoder, current) is not modelled
by it, and neither are errors that repeat within a step: the encoder's periodic error and the
current ripple are constant while a step is held, so fitting every one of N samples of a settled
step shrinks the reported standard errors by about sqrt(N) without adding information.  Pass one
value per step (its settled mean, as Table 8 does) for honest standard errors.  (On a first
twin run of Experiment 1 with 500 samples per step: a = 3254 +- 24 N/(A m^2) per sample, 3254 +-
550 from the 45 step means, against the twin's true 1700.)

Thesis notes
------------
* The fit parameters of 5.5.5 (``a = 0.0017, b = -0.0484, c = 4.9598, K = 0.6162`` with X in mm,
  F in N, I in A) are :data:`THESIS_ACTUATOR_FORCE`, converted to SI once at their definition in
  :mod:`sensgrip.devices.vcm` / :mod:`sensgrip.devices.stage`: ``a = 1700 N/(A m^2)``,
  ``b = -48.4 N/(A m)``, ``K = 616.2 N/m``.
* They do not reproduce Table 8 (0 g: F = 0) within the quoted +-0.08 N: eq 19 with them gives
  F_act from -0.010 N (0.8 A) to +0.348 N (1.4 A) at the eight Table 8 rows.  Rounding of the
  printed parameters accounts for less than 0.01 N.  The likely causes are that the 5.5.5 fit
  used other data (weights 50-500 g, not Table 8's set-up) or other X references; sensgrip keeps
  the published numbers and records the gap (``tests/estimation/test_estimation_calibration.py``).
* Table 8 alone (one weight, F = 0 everywhere) cannot calibrate eq 19: with a zero right-hand
  side the least-squares solution is ``a = b = c = K = 0``; :func:`fit_calibration` refuses it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.validation import (
    require_bool,
    require_choice,
    as_signal,
    readonly,
    require_finite,
    require_number,
    require_non_negative,
    require_same_length,
)
# the model itself lives in force.py; re-exported here so existing imports keep working
from sensgrip.estimation.force import (
    OFFSET_NAME,
    PARAMETER_NAMES,
    PARAMETER_UNITS,
    THESIS_ACTUATOR_FORCE,
    ActuatorForceParams,
    calibration_design_matrix,
    calibration_rows,
    estimate_actuator_force,
)
from sensgrip.io.log import Log
from sensgrip.units import G0

__all__ = [
    "ActuatorForceParams",
    "CalibrationResult",
    "OFFSET_CHOICES",
    "OFFSET_TEST_LEVEL",
    "OffsetChoice",
    "PARAMETER_NAMES",
    "OFFSET_NAME",
    "RANK_CONDITION_LIMIT",
    "THESIS_ACTUATOR_FORCE",
    "calibration_design_matrix",
    "estimate_actuator_force",
    "fit_calibration",
    "fit_calibration_from_log",
    "hung_weight_force",
    "offset_test",
    "settled_means",
]

FloatOrArray = float | np.ndarray

#: normalised condition number above which eq 20 counts as rank deficient.  At 1e10 a parameter's
#: standard error exceeds 1e10 times the force noise (relative to its column scale): the data
#: do not determine it, and returning a number would hide that.
RANK_CONDITION_LIMIT = 1e10

# null-space component above which a parameter counts as involved in a rank deficiency
_NULL_COMPONENT = 0.05

#: how eq 19's constant offset d is chosen (:func:`sensgrip.estimation.calibration_file.calibrate_log`):
#: ``"auto"`` tests it on the calibration rows (:class:`OffsetChoice`), ``"yes"`` fits it, ``"no"`` leaves it out
OFFSET_CHOICES = ("auto", "yes", "no")
#: two-sided level of the offset test of ``fit_offset="auto"`` [-]: the offset is fitted when the rows
#: reject d = 0 at 1 %.  Measured on the twin (benchmarks/calibration_convergence.py, 20 rigs each): the
#: commanded current's |z| reached 2.74 (1 rig of 20 above 2.58), the shunt's 1 mA zero offset gave
#: |z| >= 4.9 on every rig; 1 % keeps a reading without offset from paying for one on most rigs
#: while a real one of the shunt's size is found on all of them
OFFSET_TEST_LEVEL = 0.01


@dataclass(frozen=True, slots=True)
class OffsetChoice:
    """How eq 19's constant offset d was chosen, and on what evidence.

    ``fit_offset="auto"`` fits eq 19 with d and keeps d when its Wald statistic ``z = d / sigma_d``
    rejects d = 0 at :data:`OFFSET_TEST_LEVEL` (two-sided): against the standard normal for the
    kriging fit, whose covariance is scaled for its estimated hyperparameters so that its 2-sigma
    intervals hold as stated (:mod:`sensgrip.estimation.gain_error`, "Covariance"), against Student's
    t with ``n - p`` degrees of freedom for eq 20's least squares (whose covariance the gain error makes
    too small: its |z| reached 3.8 on the twin's commanded current, which has no offset).

    Parameters
    ----------
    mode : {"auto", "yes", "no"}
        What was asked (:data:`OFFSET_CHOICES`).
    fitted : bool
        Whether the calibration fits d.
    z : float or None
        ``d / sigma_d`` of the fit with d [-] (None when not tested: ``mode`` "yes" or "no").
    p_value : float or None
        Two-sided p-value of ``z`` under d = 0 [-] (None when not tested).
    level : float or None
        Level the test was run at [-] (None when not tested).
    reference : str
        The reference distribution: ``"normal"``, ``"t(k)"`` or ``""`` when not tested.
    """

    mode: str
    fitted: bool
    z: float | None = None
    p_value: float | None = None
    level: float | None = None
    reference: str = ""

    def __post_init__(self) -> None:
        owner = "OffsetChoice"
        require_choice(owner, "mode", self.mode, OFFSET_CHOICES)
        require_bool(owner, "fitted", self.fitted)
        tested = (self.z, self.p_value, self.level)
        if self.mode == "auto":
            if any(v is None for v in tested) or not self.reference:
                raise InputError(f"{owner}: mode 'auto' records its test: z, p_value, level and reference are all "
                                 f"needed, got z={self.z!r}, p_value={self.p_value!r}, level={self.level!r}, "
                                 f"reference={self.reference!r}")
            object.__setattr__(self, "z", require_finite(owner, "z", self.z, "-"))
            for name in ("p_value", "level"):
                object.__setattr__(self, name, require_number(owner, name, getattr(self, name), "", low=0.0, high=1.0,
                                                              why="a probability"))
        else:
            if any(v is not None for v in tested) or self.reference:
                raise InputError(f"{owner}: mode {self.mode!r} runs no test; z, p_value, level and reference must be "
                                 "left out")
            if self.fitted != (self.mode == "yes"):
                raise InputError(f"{owner}: mode {self.mode!r} means fitted={self.mode == 'yes'}, got {self.fitted!r}")

    @property
    def summary(self) -> str:
        """One line for notes and the command line."""
        if self.mode != "auto":
            return f"offset d {'fitted' if self.fitted else 'not fitted'} (--fit-offset {self.mode})"
        verdict = "fitted" if self.fitted else "not fitted"
        return (f"offset d {verdict}: z = {self.z:+.2f} ({self.reference}), two-sided p = {self.p_value:.2g} "
                f"{'<' if self.fitted else '>='} level {self.level:g}")


def offset_test(z: float, dof: int | None, level: float = OFFSET_TEST_LEVEL) -> OffsetChoice:
    """The ``fit_offset="auto"`` decision from the offset's Wald statistic ``z = d / sigma_d`` (:class:`OffsetChoice`).

    Parameters
    ----------
    z : float
        ``d / sigma_d`` of the fit with the offset [-].
    dof : int or None
        Degrees of freedom of Student's t reference (eq 20: ``n - p``); None: standard normal.
    level : float
        Two-sided level [-], in (0, 1).
    """
    from scipy import stats

    owner = "offset_test"
    z = require_finite(owner, "z", z, "-")
    level = require_number(owner, "level", level, "", low=0.0, high=1.0, low_inclusive=False, high_inclusive=False,
                           why="a test level")
    if dof is None:
        p_value, reference = float(2.0 * stats.norm.sf(abs(z))), "normal"
    else:
        p_value, reference = float(2.0 * stats.t.sf(abs(z), int(dof))), f"t({int(dof)})"
    return OffsetChoice(mode="auto", fitted=p_value < level, z=z, p_value=p_value, level=level, reference=reference)


def hung_weight_force(load_mass: ArrayLike, *, gravity: float = G0, tilt: float = math.pi / 2) -> FloatOrArray:
    """Prescribed actuator force of Experiment 1: the hung weight ``m g sin(tilt)`` along +x [N].

    Only the hung mass counts: the stage's own weight cancels out of eq 19 when X is referenced
    to the unloaded rest state (module notes, "Moving mass").

    Parameters
    ----------
    load_mass : float or array
        Hung mass m, >= 0 [kg] (0, 0.05, 0.1 kg in paper II.G1).
    gravity : float
        Gravitational acceleration g [m/s^2].
    tilt : float
        Angle by which +x points upwards from horizontal [rad]; pi/2 (default) is the vertical
        stage of Experiment 1 (the convention of ``sensgrip.devices.stage.StageParams.tilt``).

    Returns
    -------
    float or array
        The force the stage must deliver along +x to hold the weight [N].

    Raises
    ------
    InputError
        If a mass is negative or not finite, or ``gravity``/``tilt`` is not finite.
    """
    owner = "hung_weight_force"
    g = require_non_negative(owner, "gravity", gravity, "m/s^2")
    t = require_finite(owner, "tilt", tilt, "rad")
    factor = g * math.sin(t)
    if np.ndim(load_mass) == 0:
        m = require_non_negative(owner, "load_mass", load_mass if not isinstance(load_mass, np.ndarray)
                                 else load_mass.item(), "kg")
        return m * factor
    arr = as_signal(owner, "load_mass", load_mass, "kg")
    negative = np.flatnonzero(arr < 0.0)
    if negative.size:
        k = int(negative[0])
        raise InputError(f"{owner}: load_mass must be >= 0 [kg], got {float(arr[k])!r} at sample {k}")
    return arr * factor


@dataclass(frozen=True, slots=True, eq=False)
class CalibrationResult:
    """Result of :func:`fit_calibration`: parameters, their uncertainty and the residuals.

    Parameters
    ----------
    params : ActuatorForceParams
        Fitted parameters (``offset`` = 0 unless fitted) and the X0 used.
    parameter_names : tuple of str
        Fitted parameters in the order of the covariance: ``("a", "b", "c", "k")`` plus
        ``"offset"`` when fitted.
    covariance : numpy.ndarray
        ``s^2 (A^T A)^-1``, shape (p, p), SI units of the parameters (products of
        [N/(A m^2)], [N/(A m)], [N/A], [N/m], [N]).
    standard_errors : numpy.ndarray
        Square roots of the covariance diagonal, shape (p,) [units of the parameters].
    residuals : numpy.ndarray
        ``F_prescribed - F_estimated`` per sample, shape (n,) [N].
    residual_std : float
        ``s = sqrt(sum(r^2) / (n - p))``, the estimated force noise [N].
    rms_residual : float
        ``sqrt(mean(r^2))`` [N].
    max_abs_residual : float
        ``max |r|`` [N] (the thesis's "+-0.08 N" is this number).
    n_samples : int
        Samples used, n > p.
    condition_number : float
        Condition number of the column-normalised design matrix [-].

    Raises
    ------
    InputError
        If the shapes disagree with each other or with ``parameter_names``.
    """

    params: ActuatorForceParams
    parameter_names: tuple[str, ...]
    covariance: np.ndarray
    standard_errors: np.ndarray
    residuals: np.ndarray
    residual_std: float
    rms_residual: float
    max_abs_residual: float
    n_samples: int
    condition_number: float

    def __post_init__(self) -> None:
        owner = "CalibrationResult"
        if not isinstance(self.params, ActuatorForceParams):
            raise InputError(f"{owner}: params must be ActuatorForceParams, got {type(self.params).__name__}")
        names = tuple(self.parameter_names)
        if names not in (PARAMETER_NAMES, (*PARAMETER_NAMES, OFFSET_NAME)):
            raise InputError(f"{owner}: parameter_names must be {PARAMETER_NAMES} (+ {OFFSET_NAME!r}), got {names}")
        p = len(names)
        cov = readonly(self.covariance)
        se = readonly(self.standard_errors)
        res = readonly(self.residuals)
        if cov.shape != (p, p):
            raise InputError(f"{owner}: covariance must have shape {(p, p)} for {names}, got {cov.shape}")
        if se.shape != (p,):
            raise InputError(f"{owner}: standard_errors must have shape {(p,)}, got {se.shape}")
        if res.ndim != 1 or res.size != self.n_samples:
            raise InputError(f"{owner}: residuals must have n_samples = {self.n_samples} values, got shape {res.shape}")
        if self.n_samples <= p:
            raise InputError(f"{owner}: n_samples must exceed the {p} parameters, got {self.n_samples}")
        object.__setattr__(self, "parameter_names", names)
        object.__setattr__(self, "covariance", cov)
        object.__setattr__(self, "standard_errors", se)
        object.__setattr__(self, "residuals", res)

    @property
    def fit_offset(self) -> bool:
        """Whether the constant offset d was fitted."""
        return OFFSET_NAME in self.parameter_names

    @property
    def values(self) -> np.ndarray:
        """Fitted values in the order of :attr:`parameter_names` [SI units of each]."""
        return np.array([getattr(self.params, n) for n in self.parameter_names])

    @property
    def degrees_of_freedom(self) -> int:
        """``n - p``, the degrees of freedom of the residual variance."""
        return self.n_samples - len(self.parameter_names)

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the parameters, shape (p, p) [-] (NaN-free: 0 where an error is 0)."""
        se = self.standard_errors
        scale = np.where(se > 0.0, se, 1.0)
        return self.covariance / np.outer(scale, scale)

    def standard_error(self, name: str) -> float:
        """Standard error of one fitted parameter, by name (``"a"``, ..., ``"offset"``) [its unit]."""
        if name not in self.parameter_names:
            raise InputError(
                f"CalibrationResult.standard_error: {name!r} was not fitted; fitted: {self.parameter_names}"
            )
        return float(self.standard_errors[self.parameter_names.index(name)])

    def __repr__(self) -> str:
        fitted = ", ".join(
            f"{n}={getattr(self.params, n):.6g}+-{s:.2g} {PARAMETER_UNITS[n]}"
            for n, s in zip(self.parameter_names, self.standard_errors, strict=True)
        )
        return (
            f"CalibrationResult({fitted}; x0={self.params.x0:.6g} m; n={self.n_samples}, "
            f"rms={self.rms_residual:.3g} N, max|r|={self.max_abs_residual:.3g} N, "
            f"cond={self.condition_number:.3g})"
        )


def _rank_problem(owner: str, current: np.ndarray, position: np.ndarray, x0: float, fit_offset: bool,
                  names: tuple[str, ...], null: np.ndarray, rank: int) -> InputError:
    """Explain a rank-deficient eq 20: which parameters are confounded and the likely cause."""
    involved = [n for j, n in enumerate(names) if np.max(np.abs(null[:, j])) > _NULL_COMPONENT]
    causes: list[str] = []
    if np.all(current == 0.0):
        causes.append("every current is 0 A: the K_f columns X^2 I, X I, I vanish, so a, b and c are not "
                      "determined; step the current (Experiment 1: 0.1 to 1.4 A)")
    elif np.all(current == current[0]):
        text = (f"all currents equal ({float(current[0])!r} A): the X I and X0 - X columns are proportional, "
                "so b and k cannot be separated")
        if fit_offset:
            text += ", nor c and offset (I and 1 are proportional)"
        causes.append(text + "; step the current over a range (Experiment 1: 0.1 to 1.4 A)")
    distinct_x = np.unique(position).size
    if distinct_x == 1:
        text = (f"all positions equal ({float(position[0])!r} m): only K_f at that X is seen, so a, b and c "
                "cannot be separated")
        if fit_offset:
            text += ", and k (X0 - X constant) cannot be told from offset"
        causes.append(text)
    elif distinct_x == 2:
        causes.append("X takes only 2 distinct values: the quadratic K_f(X) = a X^2 + b X + c needs at least 3 "
                      "distinct positions to separate a, b and c")
    if not causes:
        causes.append("the regressors are (nearly) linearly dependent, e.g. a current proportional to X or to "
                      "X0 - X")
    return InputError(
        f"{owner}: the data cannot separate the parameters {', '.join(involved)} of eq 19: "
        f"{'; '.join(causes)} [eq 20 design matrix has rank {rank} of {len(names)} at a normalised condition "
        f"limit of {RANK_CONDITION_LIMIT:g}]"
    )


def fit_calibration(current: ArrayLike, position: ArrayLike, force: ArrayLike, x0: float = 0.0,
                    fit_offset: bool = False) -> CalibrationResult:
    """Fit eq 19 to samples of (I, X, F_act) by linear least squares, eq 20.

    Parameters
    ----------
    current : array
        Coil current I per sample, 1-D [A].
    position : array
        Slider position X per sample, same length [m], referenced as described in the module
        notes ("Moving mass").
    force : array
        Prescribed actuator force per sample, same length [N]; in Experiment 1 the hung weight
        ``m g`` (:func:`hung_weight_force`), positive along +x.
    x0 : float
        Known guide rest position X0 [m] (0 in the thesis).
    fit_offset : bool
        Also fit a constant offset d [N] (an extension beyond eq 19; needed when X is not
        referenced to the unloaded rest state).  Default False: the thesis model.

    Returns
    -------
    CalibrationResult
        Parameters, covariance, standard errors and residuals.

    Raises
    ------
    InputError
        On arrays of different lengths, NaN/inf, fewer than p + 1 samples (p = 4 or 5: one more
        than the unknowns, for the residual variance), a prescribed force that is constant where
        it forces the trivial solution, or data that cannot separate the parameters (the
        message names the confounded parameters and the cause, e.g. "all currents equal ...
        b and k cannot be separated").
    """
    owner = "fit_calibration"
    i, x, f = calibration_rows(owner, current, position, force)
    x0 = require_finite(owner, "x0", x0, "m")
    fit_offset = require_bool(owner, "fit_offset", fit_offset)
    names = (*PARAMETER_NAMES, OFFSET_NAME) if fit_offset else PARAMETER_NAMES
    n, p = i.size, len(names)
    if n <= p:
        raise InputError(
            f"{owner}: {p} unknowns ({', '.join(names)}) need at least {p + 1} samples (one more than the "
            f"unknowns, for the residual variance), got {n}"
        )
    if np.all(f == f[0]) and (f[0] == 0.0 or fit_offset):
        what = "the offset alone" if fit_offset and f[0] != 0.0 else "a = b = c = k = 0"
        raise InputError(
            f"{owner}: every prescribed force equals {float(f[0])!r} N, so the least-squares solution is the "
            f"trivial {what}; calibrate with at least two different loads (Experiment 1 hangs 0, 50 and "
            "100 g)"
        )
    a_mat = calibration_design_matrix(i, x, x0, bool(fit_offset))
    norms = np.linalg.norm(a_mat, axis=0)
    scale = np.where(norms > 0.0, norms, 1.0)  # a zero column stays zero and shows up as rank loss
    u, s, vt = np.linalg.svd(a_mat / scale, full_matrices=False)
    small = s <= s[0] / RANK_CONDITION_LIMIT
    if s[0] == 0.0 or np.any(small):
        raise _rank_problem(owner, i, x, x0, bool(fit_offset), names, vt[small] if s[0] > 0 else vt,
                            int(np.count_nonzero(~small)) if s[0] > 0 else 0)
    solution_scaled = vt.T @ ((u.T @ f) / s)
    solution = solution_scaled / scale
    residuals = f - a_mat @ solution
    dof = n - p
    rss = float(residuals @ residuals)
    s2 = rss / dof
    cov_scaled = (vt.T / s**2) @ vt * s2
    covariance = cov_scaled / np.outer(scale, scale)
    covariance = 0.5 * (covariance + covariance.T)  # symmetric to the last bit
    standard_errors = np.sqrt(np.diag(covariance))
    values = dict(zip(names, (float(v) for v in solution), strict=True))
    params = ActuatorForceParams(a=values["a"], b=values["b"], c=values["c"], k=values["k"], x0=x0,
                                 offset=values.get(OFFSET_NAME, 0.0))
    return CalibrationResult(
        params=params,
        parameter_names=names,
        covariance=covariance,
        standard_errors=standard_errors,
        residuals=residuals,
        residual_std=math.sqrt(s2),
        rms_residual=math.sqrt(rss / n),
        max_abs_residual=float(np.max(np.abs(residuals))),
        n_samples=n,
        condition_number=float(s[0] / s[-1]),
    )


def _select(owner: str, samples: ArrayLike | None, n: int) -> np.ndarray | slice:
    """Return an index for ``samples`` (None, boolean mask of length n, or integer indices)."""
    if samples is None:
        return slice(None)
    sel = np.asarray(samples)
    if sel.dtype == np.bool_:
        if sel.shape != (n,):
            raise InputError(f"{owner}: a boolean samples mask must have shape ({n},) like the log, got {sel.shape}")
        return sel
    if sel.dtype.kind not in "iu" or sel.ndim != 1:
        raise InputError(
            f"{owner}: samples must be a boolean mask or a 1-D array of integer indices, got dtype {sel.dtype}, "
            f"shape {sel.shape}"
        )
    out_of_range = np.flatnonzero((sel < 0) | (sel >= n))
    if out_of_range.size:
        raise InputError(f"{owner}: samples index {int(sel[out_of_range[0]])} is outside the log's 0..{n - 1}")
    if np.unique(sel).size != sel.size:
        raise InputError(f"{owner}: samples holds duplicated indices; each sample may be used once")
    return sel


def fit_calibration_from_log(
    log: Log,
    *,
    force: ArrayLike | None = None,
    force_channel: str | None = None,
    load_mass_channel: str = "load_mass_kg",
    current_channel: str = "i_vcm_a",
    position_channel: str = "x_act_m",
    samples: ArrayLike | None = None,
    x0: float = 0.0,
    fit_offset: bool = False,
    gravity: float = G0,
    tilt: float = math.pi / 2,
) -> CalibrationResult:
    """Fit eq 19 to an Experiment 1 log (see :func:`fit_calibration`).

    Reads only measured channels through :meth:`Log.channel`, which refuses ground-truth
    ``true_*`` channels.  The prescribed force comes from exactly one source, in this order:

    1. ``force``: an array with one value per log sample [N];
    2. ``force_channel``: a measured force channel, e.g. a reference load cell ``f_ref_n`` [N];
    3. otherwise ``load_mass_channel``: the hung mass per sample [kg], turned into
       :func:`hung_weight_force` with ``gravity`` and ``tilt``.

    Parameters
    ----------
    log : Log
        The calibration log.
    force : array, optional
        Prescribed force per log sample [N].
    force_channel : str, optional
        Name of a measured force channel [N].
    load_mass_channel : str
        Name of the hung-mass channel [kg] (default ``"load_mass_kg"``).
    current_channel : str
        Coil-current channel [A]; the thesis regressed on the commanded current (5.5.5 Table 8).
    position_channel : str
        Slider-position channel [m].
    samples : array, optional
        Boolean mask or integer indices of the settled samples to fit (eq 19 is quasi-static);
        default all samples.
    x0, fit_offset
        As in :func:`fit_calibration`.
    gravity : float
        [m/s^2], for the load-mass route.
    tilt : float
        Angle by which +x points up [rad], for the load-mass route; pi/2 = vertical stage.

    Raises
    ------
    ProtectedChannelError
        If a channel name is a ``true_*`` ground-truth channel.
    LogFormatError
        If a channel is missing.
    InputError
        If both ``force`` and ``force_channel`` are given, on a bad ``samples`` selection, or as
        :func:`fit_calibration`.
    """
    owner = "fit_calibration_from_log"
    if not isinstance(log, Log):
        raise InputError(f"{owner}: log must be a sensgrip Log, got {type(log).__name__}")
    if force is not None and force_channel is not None:
        raise InputError(f"{owner}: give the prescribed force either as force= or as force_channel=, not both")
    current = log.channel(current_channel)
    position = log.channel(position_channel)
    if force is not None:
        f = as_signal(owner, "force", force, "N")
        require_same_length(owner, log=log.time, force=f)
    elif force_channel is not None:
        f = log.channel(force_channel)
    else:
        f = np.asarray(hung_weight_force(log.channel(load_mass_channel), gravity=gravity, tilt=tilt))
    sel = _select(owner, samples, log.n_samples)
    return fit_calibration(current[sel], position[sel], f[sel], x0=x0, fit_offset=fit_offset)


def settled_means(time: np.ndarray, channels: dict[str, np.ndarray], windows: Sequence[tuple[int, int]]
                  ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """One settled row per window: each channel's mean over the window's samples.

    The one step average of Experiment 1 (module notes, "Quasi-static"): the twin's settled rows
    (:func:`sensgrip.experiments.runner.settled_rows`) and the rows a raw lab log is reduced to
    (:func:`sensgrip.estimation.calibration_file.settled_calibration_rows`) both come from here.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, shape (n,) [s].
    channels : dict of str to numpy.ndarray
        Channels of shape (n,) [their units].
    windows : sequence of (int, int)
        ``(start, stop)`` sample indices of each averaging window, ``0 <= start < stop <= n``.

    Returns
    -------
    (numpy.ndarray, dict of str to numpy.ndarray)
        Each row's time, that of its window's last sample [s], and each channel's row values; a channel
        constant over a window (a weight, a commanded current) keeps its exact value, not a rounded mean.
    """
    n = len(time)
    bad = [w for w in windows if not (0 <= int(w[0]) < int(w[1]) <= n)]
    if bad:
        raise InputError(f"settled_means: every window must satisfy 0 <= start < stop <= {n}, got {bad[0]!r}")
    times = np.array([float(time[stop - 1]) for _, stop in windows])
    rows: dict[str, np.ndarray] = {}
    for name, values in channels.items():
        column = np.empty(len(windows))
        for r, (start, stop) in enumerate(windows):
            part = values[start:stop]
            column[r] = float(part[0]) if part.min() == part.max() else float(np.mean(part))
        rows[name] = column
    return times, rows
