"""The current reading's gain error as a smooth unknown function of the current (an extension of eqs 19-20).

Why
---
Eq 19 multiplies the force constant by the current the rig *reads*.  On the thesis rig that is the
commanded current ('perfect source', II.F); the TA105's static gain scatters by about 2 mA/V on
150 mA/V (App. B), so the coil carries ``I (1 + delta(I))`` with a gain error ``delta`` of ~1.3 %
that depends on the current and repeats every time that current is commanded.  A shunt reading
(5.4.1, Table 2) has a smaller one (gain error, offset).  Eq 20's least squares treats the
resulting force error ``K_f(X) I delta(I)`` as independent noise, which it is not: in Experiment 1
a current is applied at every hung load, so the error repeats across loads, bends a and b (the
positions of one current differ by load, and ``delta`` seen through them looks like a function of X)
and leaves standard errors that are far too small (on the twin, a and b sat 3-9 standard errors
from the truth on some rigs) - and it is there again, unmodelled, in every later force estimate.

Model
-----
``F = A theta + S delta + e`` for the calibration rows, with ``A`` the eq 20 design matrix,
``S = diag(K_f(X_j) I_j)``, ``e`` the row error: ``sigma`` [N] independent per row (hung-mass
tolerance, encoder noise through K) plus ``sigma_I |I|`` [N/A], the encoder's periodic error,
which the coil's field drives in proportion to the current (thesis 5.5.4, 5.5.6), seen through K
(see "Encoder" for how it is correlated between rows), and ``delta`` a Gaussian process in the
current::

    delta ~ GP(0, rho^2 exp(-(I - I')^2 / (2 l^2)))   for I, I' of the same sign, 0 otherwise

``rho`` [-] is the RMS gain error the user states (App. B: 2/150 for a commanded current, Table 2:
0.5 % for a shunt), ``l`` [A] how far apart two currents must be for their errors to differ.
Nothing assumes the TA105's pattern: any static, smooth, current-dependent gain error fits the
prior, and a constant one (the shunt's gain error) is its ``l -> infinity`` limit.  Currents of
opposite sign are uncorrelated: a linear drive delivers them through the two halves of its output
stage, and a calibration that hangs weights sees only one sign, so what it learns must not be
carried across zero.  (Carried across with one stationary kernel, the correction learnt at
0.1-0.4 A was extrapolated to -0.4 A on the twin and missed the true force by 2.4 sigma there.)

Encoder
-------
The encoder's error repeats with *position* (:mod:`sensgrip.devices.encoder`,
:mod:`sensgrip.estimation.periodic_error`), and Experiment 1 puts its rows at positions that are
nearly commensurate with its period: a hung 50 g moves X by ``m g / K = 0.80 mm`` and a 0.1 A step
by ``K_f 0.1 A / K = 0.80 mm``, 6.4 periods of the twin's 0.125 mm line, the same at every
current.  The rows' reading errors are then a pattern, not independent draws: on the twin they
had the same sign across the three loads of most currents, which reads as a slope of F in X and
bent a and b.  That, not the length scale, was what put the 95 % band of F^ at 66-76 % on a
quarter of the default twin's rigs, where a grasp reaches 1.4 A at X 3 mm below the calibration's
X (fitted on the *true* positions the same fits covered 96.5-97.9 %, with the same ``l`` to
10 %; marginalising ``l`` over its restricted likelihood moved the worst rig from 0.66 to 0.83
and left a and b where they were).  With the encoder's periods ``p_k`` given
(``encoder_periods``), the ``sigma_I`` part is correlated between rows as random-phase sinusoids
of those periods::

    cov(e_j, e_l) = sigma_I^2 |I_j| |I_l| mean_k cos(2 pi (X_j - X_l) / p_k)   (+ sigma^2 on the diagonal)

The rows' own positions cannot tell the period (the restricted likelihood over a grid of periods
peaked at 0.37 or 0.75 mm, aliases of the row spacing), so it comes from a log of the same rig
where the slider moves: :func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`
(every line two strokes confirm, and those one stroke found that the rows' likelihood accepts,
"Which lines": the twin's weaker 0.25 mm line, 2 um/A, left out of the correlation, bent a and b by up
to 6.7 standard errors on its calibration rows read with the true current).

The error repeats with the *true* position x, not with the reading ``X = x + e``: at 1.4 A the
twin's 0.125 mm line is 10 um, 0.08 of its period, so as a function of X it is phase-modulated by
itself (a distortion of ~25 % of its amplitude at 1.4 A, which the correlation on X leaves to a
and b: fitted on the readings, a sat up to 2.1 standard errors off on rows whose only error was
this line, 0.05 on their true positions).  The fit therefore locates the rows
(:attr:`GainErrorFit.row_positions`): ``x_j = X_j - e_j`` with ``e_j`` the kriging mean of the
encoder part of row j's residual divided by eq 19's slope in X, ``K - K_f'(X_j) I_j``, solved as
a fixed point (Anderson-accelerated: the plain iteration oscillated and used all 30 passes on one
twin rig, see :func:`_locate_rows`), and the correlation is taken on those positions.  A location
that does not settle is said so: its round is left out of the likelihood comparison and recorded
(:attr:`GainErrorFit.dropped_rounds`, the calibration file, ``sensgrip calibrate``'s JSON and
notes), and a fit none of whose location rounds settled raises :class:`~sensgrip.errors.SolverError`.  The positions depend on the
hyperparameters and the hyperparameters on the positions: :func:`fit_gain_error` alternates the
two (:data:`ENCODER_REML_ROUNDS`, each location started from the previous one: the fixed point is
not unique where the error is a sizeable part of the period) and keeps the round of the highest
restricted likelihood.  On synthetic rows the located positions are ~5x closer to the truth than
the readings (median rms ratio 0.2).
Without periods the part is independent per row (``(sigma_I I_j)^2`` on the diagonal), as in
files of format 2.  At a new sample the reading error is taken as independent of the rows' (it is
another run, and the same position is not reached at the same phase), so it adds
``(sigma_I I*)^2`` to the variance.

Which lines
-----------
Which periods to correlate is a model choice the rows can judge, though not find: the rows' restricted
likelihood cannot locate a period (it aliases on the row spacing, above), but it can compare a few
candidates a grasp proposes.  :func:`select_encoder_lines` keeps the *base* lines (those two strokes of
a grasp confirm) and adds candidates (lines a single stroke found, the octaves 2p and p/2 of a base
line) by forward selection: each step fits every remaining candidate beside the lines kept and adds the
one that raises the penalised restricted log-likelihood (:attr:`GainErrorFit.log_restricted_likelihood`
less the rho prior: what the fit maximises) the most, if the rise exceeds :func:`line_test_threshold`.
The threshold is a likelihood-ratio test, fixed before any twin rig was looked at: the equal-share
correlation with the candidate is one point of the family that gives the candidate a variance share
``w`` in [0, 1] (``w = 0``: without it), so its gain is at most the profile likelihood ratio of ``w``,
whose null distribution on the boundary is the 50:50 mixture of chi^2_0 and chi^2_1 (Self & Liang
1987); the level is eq 19's offset test's, :data:`LINE_TEST_LEVEL` = 1 %, Bonferroni-corrected for
the candidates of a step (2.71 log-units for one candidate, 3.94 for four).  Using the gain at the
equal share rather than the profile makes the test conservative.  The base lines are not tested (the
two-stroke rule is their own test; dropping them by this one was looked at and not taken, below).

Figures (``python benchmarks/encoder_line_selection.py``: each rig calibrated as the estimation figures
do, ``fit_offset="auto"``; a, b, c, K within 2 sigma of the twin's truth, share of 20 rigs).  The
level was set before the rule ran on any rig (the idea came from period_candidates.py on seeds 0-19,
the threshold from the test alone); seeds 20-39 had never been run by either script:

==================  ===========================  ===========================  ==========================
twin, seeds         confirmed lines              likelihood test (default)    the twin's true lines
==================  ===========================  ===========================  ==========================
default, 0-19       95 / 100 / 100 / 95 %        95 / 95 / 100 / 95 %         100 / 100 / 100 / 100 %
default, 20-39      80 / 85 / 100 / 85 %         85 / 95 / 100 / 95 %         95 / 95 / 100 / 95 %
stress, 0-19        70 / 80 / 90 / 95 %          80 / 85 / 100 / 85 %         100 / 100 / 100 / 90 %
stress, 20-39       65 / 70 / 90 / 90 %          90 / 95 / 100 / 80 %         100 / 100 / 100 / 90 %
==================  ===========================  ===========================  ==========================

Worst |z| of a / b: default 2.8 / 1.8 -> 2.3 / 2.1 and 6.2 / 4.4 -> 6.2 / 4.4 (rig 31, whose 0.25 mm
line no stroke found and whose octave candidate at 0.25 mm gained 2.0, below the threshold); stress
4.5 / 3.5 -> 3.3 / 2.9 and 6.6 / 5.2 -> 4.2 / 2.5.  Misses over the 160 rig-parameters of each twin: default
12 -> 8, stress 30 -> 17.  The 0.25 mm line is taken on 32 of the 36 stress rigs where a candidate had
it (13 of 16, 19 of 20; first-step gains -8.2 to +30.3 log-units against thresholds 2.7-4.1), which the
two-stroke rule had on 4 of 40.  Of 249 tests of other candidates one was accepted (default rig 14, a
50.16 um line, +6.7 at a threshold of 3.3: a from -2.8 to +2.3, b from +1.8 to -2.1): one false line in
80 rigs, the 1 % level's rate.  Refused false candidates rose by up to 6.4 when tested beside a missing
0.25 mm line, whose correlation on the rows they mimic in part, and fell below their threshold once the
line was in.  What it costs: K, whose misses on the stress twin rise from 1 and 2 to 3 and 4 (z -2.1 to
-3.0 on the six rigs where the 0.25 mm line was added; with the twin's true lines 2 and 2, and K's median |z|
1.2 and 1.4 there against 1.0 and 0.9 with the likelihood rule's lines and 0.55 with the two-stroke
rule's): on the stress twin K spreads beyond its sigma with the right lines too.  Why
(benchmarks/stiffness_spread.py): not a sigma too small but a bias, the shunt's 1 mA zero offset of the
current reading, which eq 19 sees as ``-K_f(X) i0 = -i0 (a X^2 + b X + c)``; the offset d takes ``c i0``,
K takes ``b i0`` = -48 mN/m (~0.8 sigma_K; K^ - K has a mean of -55 mN/m on both seed sets, its scatter
over the rigs the stated sigma_K's size), and the rows cannot tell i0 from d and K (fitted beside them it
is +-10 mA, which would widen sigma_K 8x).  With the offset switched off the stress twin's K is at mean z
-0.4 / -0.2; the encoder's doubled noise and phases do not move K.  Carrying a stated bound on the
reading's zero offset into the error model (a rank-one ``sigma0^2 K_f K_f^T`` in Sigma, and the same
offset at every later sample) is the model change this asks for; it was not built.  Dropping base lines by the same test was looked at on 7 rigs and not taken (the rows disfavour the 0.0625 mm line by 3.4-7.6
log-units on 6 of them, but dropping it moved a, b by 0.1-0.7 sigma, as often away from the truth as
towards it).  The selection costs 2.5-5 s per rig (median, machine shared; 0.4 s per candidate fit of 24
rows).

The rows are tested in the mean model the calibration's offset choice made (with eq 19's offset where
its z rejected d = 0): tested without it, the stress twin's shunt offset (1 mA) hid the 0.25 mm line
on 8 of its 20 rigs (seeds 0-19), which take it with it on 17 (calibration_convergence.py's first fit
was "no" before: a, b, c, K there 75 / 80 / 95 / 85 %).

The period values matter to a and b, and with the 0.25 mm line missing to the band too
(``encoder_line_selection.py --scan 6 --kind stress``: every line scaled by 0.998-1.002): stress rig 6's
coverage on its 90 + 94 mm grasps moved 0.78-0.90 with the two-stroke lines (0.899 as found; the same
rig once fell to 0.70 when its 0.0625 mm line moved by 0.03 %), and stays 0.979-0.980 with the likelihood
rule's lines, whose z of K still moves from -2.7 to -1.1.  The rows' likelihood is sharply peaked in the
period (-18 and -21 log-units at +-0.1 % on rigs 6 and 28, within 0.02 % of the twin's true 0.125 mm as
found), so a refinement of the periods by it is possible but was not built: the found values are at its
peak to the scan's step already, and the z that moves most there is K's, whose spread on the stress
twin the true lines leave too (above).

Fit (universal kriging)
-----------------------
* ``theta`` by generalised least squares with ``Sigma = rho^2 S K S + sigma^2 1``; its covariance
  ``(A^T Sigma^-1 A)^-1`` now contains the gain error's share (a constant ``delta`` is confounded
  with c, and the fit says so instead of hiding it).  ``S`` is built with the fitted ``K_f``, so the
  solve is repeated until theta settles (:data:`GLS_ITERATIONS`).
* ``l``, ``sigma``, ``sigma_I`` (and ``rho`` within a factor of :data:`RHO_PRIOR_SPREAD` of the stated value,
  a log-normal prior) maximise the restricted (REML) likelihood of the rows.
* At any new (I, X) the error is predicted from the calibration residuals ``r = F - A theta``::

      F^  = a*^T theta + s* m(I),            m(I)  = rho^2 k(I)^T S Sigma^-1 r
      var = s*^2 (rho^2 - h(I)) + u^T C u + sigma^2 + (sigma_I I*)^2,   u = a* - s* b(I)

  with ``s* = K_f(X*) I*``, ``k(I)_j = exp(-(I - I_j)^2 / (2 l^2))``, ``h(I) = rho^4 k^T S Sigma^-1 S k``
  and ``b(I) = rho^2 A^T Sigma^-1 S k``.  ``m`` is the gain correction the data show; far from every
  calibrated current it returns to 0 and the variance to the prior ``(rho s*)^2``: an estimate
  outside the calibrated range is not more certain than the prior says.

A calibration file stores the located positions with the rows (format 4), so that reading it
rebuilds the same numbers without repeating the search.

``m``, ``b`` and ``h`` depend on the current only.  For long logs (more than 4096 samples) they
are tabulated on nodes ``I = k Delta`` (anchored at 0 A, :data:`TABLE_STEP_PER_LENGTH` nodes per
``l``, one table per sign because the functions jump at 0 A) and interpolated linearly, so a long
log and any long window of it get the same numbers; a short window is evaluated exactly.  The
interpolation error is below ``(Delta / l)^2 / 8 = 3e-5`` of the functions' scale (<= 6e-6 N on
the thesis stage up to 1.4 A).

Covariance
----------
``(A^T Sigma^-1 A)^-1`` holds for known hyperparameters (the encoder periods come from another log
and are not among them); estimated from the same few rows (24 in Experiment 1), the plug-in under-covers: on 150 rig draws from the model's own prior the 2-sigma
intervals held the truth in 87-91 % of the fits instead of 95 %.  The covariance is therefore
scaled by ``(n - p) / (n - p - 2 q)`` for q = 4 hyperparameters (each costs about two rows; 1.67
for 24 rows, which brought the same draws to 95-96 %), and the fit needs ``n > p + 2 q`` rows.

A leave-one-row-out residual (:attr:`GainErrorFit.loo_residuals`, the kriging prediction of each
row from the others) is the honest counterpart of eq 20's in-sample residual band.

Figures (force rows of ``python benchmarks/estimation_figures.py``, 20 seeds, the encoder periods
from a 92 mm grasp of each rig, scored on its 90 and 94 mm grasps).  Default twin: a, b, c, K
within 2 sigma on 95 / 100 / 100 / 95 % of the rigs, median |z| 0.3 / 0.3 / 0.3 / 0.5 (the one a
beyond, z -3.0, is a rig whose grasp confirmed no 0.25 mm line; K at 2.04); 95 % band coverage
pooled 0.975, per rig median 0.975, worst 0.962.  Before the rows were located and the 0.25 mm line
taken: 85 / 90 / 100 / 100 %, median |z| 1.1 / 0.7 / 0.2 / 0.5, pooled 0.971, worst 0.907 (and with
independent rows: 65 / 85 / 100 / 95 %, 0.920, worst 0.663).  Stress twin (shunt, other
periodic phases, doubled encoder noise): 80 / 85 / 45 / 95 %, pooled 0.958, median 0.968, worst
0.894 (was 80 / 90 / 90 / 100 %, 0.959, worst 0.847): its a and b misses are rigs whose grasp
confirmed no 0.25 mm line (16 of 20 confirmed none there, 2 of 20 on the default twin), and c is
biased by the shunt's 1 mA zero offset, ``K_f(X) i_0`` (median z -2.3), which the tighter a and b
no longer hide.  With eq 19's
constant offset (``fit_offset=True``, ``--fit-offset yes``; it takes up ``K_f(X) i_0``, nearly constant):
default 95 / 100 / 100 / 100 %, pooled 0.975, worst 0.964; stress 70 / 80 / 90 / 95 %, pooled 0.968,
worst 0.923.  A later run of each rig (repetition 1): default 0.970 pooled (worst 0.945), stress
0.955 (worst 0.868).  With the package's default ``fit_offset="auto"``
(:mod:`sensgrip.estimation.calibration`, "Offset"; the offset fitted on 1 of 20 default rigs, 20 of 20
stress rigs): default 95 / 100 / 100 / 95 %, pooled 0.975, median 0.975, worst 0.962; stress 70 / 80 /
90 / 95 %, pooled 0.968, median 0.974, worst 0.923; repetition 1: 0.970 (worst 0.945), 0.961 (worst 0.872).
With the encoder lines chosen by the rows' likelihood ("Which lines", the default since; the figures
above are the two-stroke rule's): default 95 / 95 / 100 / 95 %, median |z| 0.3 / 0.3 / 0.3 / 0.5,
pooled 0.977, median 0.977, worst 0.973, max |F^ - F| on the held-out grasps 0.066 (worst 0.075) N, as
with the two-stroke rule (0.977 and 0.066 (0.075) N, measured before the change; only rig 14's lines differ); stress 80 / 85 / 100 /
85 %, median |z| 1.2 / 0.4 / 0.3 / 1.0, pooled 0.974, median 0.975, worst 0.940, 0.068 (worst 0.080) N;
repetition 1: 0.975 (worst 0.968), 0.973 (worst 0.964).

What is left of the 2-sigma misses (benchmarks/calibration_convergence.py, 20 rigs per twin) is the
encoder's periods, not the model: fitted with the twin's true lines (0.125 and 0.25 mm) instead of
those the 92 mm grasp gave, the default twin's rigs hold a, b, c, K within 2 sigma on 100 / 100 /
100 / 100 % and the stress twin's (auto offset) on 100 / 100 / 100 / 90 % (K at 2.01 and 2.99), about
the 5 % per parameter a calibrated 2 sigma leaves.  The grasp's period search
(:func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`) confirmed no 0.25 mm line on
16 of 20 stress rigs (it is found on one of the grasp's two 8 mm strokes on most of them, and a line
needs two), and the default twin's misses are its rigs 14 (no 0.25 mm line: a at -3.0) and 3 (K at
-2.04, with a 0.0625 mm line confirmed beside the true two).  Taking a one-stroke line that is a
harmonic of a confirmed one was tried: it found the 0.25 mm line on 14 of 20 stress rigs but took
false ones too (a at +6.3 on one rig) and was not kept.  The rows' own restricted likelihood does tell
the 0.25 mm line where one stroke found it (benchmarks/period_candidates.py: it raises log L_R by 8.6-27
on the stress twin, 75 false one-stroke lines by at most 6.5), which is now the package's rule: a
forward selection at a stated level ("Which lines"; the figures of this paragraph and the one before
are those of the two-stroke rule, ``rule="confirmed"``).  On default rig 14 the search also stops in the flat maximum without the encoder
term (sigma_I at its floor, -log L_R 130.3) beside a higher one with it (131.6, sigma_I 3e-3 N/A);
one search per sigma_I start level found it but moved a, b on that rig only from -3.0 / +1.9 to
+2.4 / -2.2 sigma (the confirmed 0.0625 mm line, which takes half the correlation's variance, is the
rest: with 0.125 and 0.25 mm alone the rig is at +1.2 / -1.0), took about 4x the benchmark's time and lost 5 and 10 points
of a and b on the stress twin, so it was not kept either.

Row location: the plain fixed-point iteration used all 30 passes on one default rig (round 2, an
oscillation shrinking by 0.81 a pass, 16 nm from its fixed point when it stopped) and 10 passes on the
median; Anderson-accelerated, 7 on the median and 10 at worst over the 80 location rounds of both
twins, none unsettled, none dropped.

What the band leaves (the pooled coverage is 0.005 above the issue's 93-97 %): the 90 mm grasps
cover 1.000 and the 94 mm ones 0.94-0.97.  On 94 mm the stage rings at ~55 Hz against the stiff
contact (+-70 mN of m x'' that the 51 ms derivative window of :mod:`sensgrip.estimation.force`
does not pass).  On 90 mm the band's run repeatability (4.6 mN, III.A) dominates: the twin's
runs differ in their physics (placement, creep, temperature), which moves the true force as much as
F^, not in their reading, so the term is not exercised on the twin; without it the pooled coverage
is 0.896 (worst 0.743), because the term then no longer covers an error the band does not state:
the logged commanded current leads the coil's by the drive's one-sample hold, ``K_f dI/dt dt`` ~1 mN
on the grasp's ramps (the error follows the slider's velocity at ~0.9 N s/m; the twin's own model
with the true current has 0.02 mN there).  A band with that term and without the run repeatability
covered 0.946 pooled but 0.794 on the worst rig (scratch measurement, not in the package); the
default keeps the thesis's run repeatability, which a real rig's re-zeroed encoder needs.  Over 14
runs of a 90 mm grasp (III.A's protocol; benchmarks/band_repeatability.py, 5 default rigs) the part of
F^ - F that differs between the twin's runs is 0.28 mN (median over the samples; 1.2-1.3 mN at the
90th percentile), against the term's 4.6 mN: those runs cover 0.934-0.957 without the term and 1.000
with it (stress twin, whose shunt noise differs from run to run: 2.4 mN; 0.86 and 1.00).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import minimize

from sensgrip.devices.vcm import force_constant, force_constant_slope_unchecked
from sensgrip.errors import InputError, SolverError
from sensgrip.estimation.force import calibration_design_matrix, calibration_rows
from sensgrip.estimation.periodic_error import POOL_RTOL
from sensgrip.validation import (
    as_positive_array,
    as_signal,
    readonly,
    require_bool,
    require_finite,
    require_integer,
    require_non_negative,
    require_positive,
)

__all__ = [
    "CANDIDATE_RTOL",
    "GainErrorFit",
    "LINE_TEST_LEVEL",
    "LineSelection",
    "LineTest",
    "RowLocation",
    "fit_gain_error",
    "line_test_threshold",
    "select_encoder_lines",
    "GLS_ITERATIONS",
    "RHO_PRIOR_SPREAD",
    "TABLE_STEP_PER_LENGTH",
]

#: hyperparameters estimated from the rows: rho, l, sigma, sigma_I
N_HYPERPARAMETERS = 4
#: GLS re-solves with S rebuilt from the fitted K_f; the gain error is ~1 %, so theta moves by
#: ~1e-2 relative per pass and 4 passes leave ~1e-8 (checked by the tests' fixed-point test)
GLS_ITERATIONS = 4
#: most passes of the location map while the rows' located positions settle (module notes, "Encoder";
#: :func:`_locate_rows`): a plain pass shrinks the position error by the map's dominant eigenvalue,
#: |lambda| <= 0.81 on the twin's rigs, so 30 plain passes left up to 0.81^30 = 2e-3 of the first step;
#: accelerated, the twin's rigs settled in at most ``calibration_convergence.py``'s worst count
ENCODER_ITERATIONS = 30
#: the rows' positions have settled when no pass moves one by more than this [m] (1 nm: 1e-3 of a count)
ENCODER_POSITION_TOL = 1e-9
#: passes the Anderson acceleration of the row location combines (:func:`_locate_rows`): a few more than
#: the slow eigen-directions seen on the twin's rigs (one or two, of either sign)
ANDERSON_MEMORY = 4
#: a combined (accelerated) point whose largest change exceeds this many times the previous point's is
#: replaced by the plain pass [-]: the max-norm of the plain iteration is not monotone on these maps, and
#: a factor 1 (reject any increase) threw away good steps (worst rig 25 passes; with 2: 10, measured by
#: benchmarks/calibration_convergence.py)
ANDERSON_SAFEGUARD = 2.0
#: REML rounds, each after the first on the encoder correlation of the positions located with the
#: previous round's hyperparameters (module notes, "Encoder")
ENCODER_REML_ROUNDS = 3
#: rho may move from the stated value by this factor (1 sigma of the log-normal prior) [-]:
#: App. B's "about 2 mA/V" is a rough figure, not a specification
RHO_PRIOR_SPREAD = 2.0
#: tabulation nodes per length scale l for long logs [-] (module notes: error <= (1/64)^2/8)
TABLE_STEP_PER_LENGTH = 64
#: relative difference below which two encoder periods are one line [-]: the grasp's strokes' pooling
#: tolerance (:data:`sensgrip.estimation.periodic_error.POOL_RTOL`: they resolve a period to ~1 %)
CANDIDATE_RTOL = POOL_RTOL
#: length-scale search range [A]: from well below the 0.1-0.2 A steps of Experiment 1 to far
#: above the 1.45 A range (a constant gain error)
_LENGTH_RANGE = (0.01, 50.0)
# samples per block when evaluating long logs: 128 kB per temporary, so a block's ~20 temporaries
# stay in cache and in memory malloc reuses; 2 MB blocks (1 << 18) took 30 % more CPU on a
# 5e6-sample log and faulted in fresh pages for every temporary (the force stage on the log of
# benchmarks/analyze_profile.py at 5e6 samples: 0.60 -> 0.46 s user, system 0.1-1.0 -> 0.02 s)
_BLOCK = 1 << 14
# evaluate directly (no table) below this many samples: exact, and cheap for a window
_DIRECT_MAX = 4096


def _kernel(a: np.ndarray, b: np.ndarray, length: float, a_positive: np.ndarray | None = None) -> np.ndarray:
    """Squared-exponential correlation in the current, zero between currents of opposite sign.

    ``a_positive`` gives the sign class of the points ``a`` (default ``a >= 0``); a table node at
    exactly 0 A is evaluated once as the limit from each side.
    """
    d = (a[:, None] - b[None, :]) / length
    k = np.exp(-0.5 * d * d)
    pos = (a >= 0.0) if a_positive is None else a_positive
    k *= pos[:, None] == (b[None, :] >= 0.0)
    return k


@dataclass(frozen=True, slots=True)
class LineTest:
    """One candidate line tested by :func:`select_encoder_lines`.

    ``period`` [m], > 0; ``step`` the forward step (0-based) it was tested in; ``gain`` the rise of the
    rows' penalised restricted log-likelihood when it joins the lines kept so far [log-units] (``-inf`` if
    its fit failed); ``threshold`` that step's :func:`line_test_threshold` [log-units], > 0; ``accepted``
    whether it was added at that step.
    """

    period: float
    step: int
    gain: float
    threshold: float
    accepted: bool

    def __post_init__(self) -> None:
        owner = "LineTest"
        object.__setattr__(self, "period", require_positive(owner, "period", self.period, "m"))
        object.__setattr__(self, "step", require_integer(owner, "step", self.step, low=0))
        gain = float(self.gain) if isinstance(self.gain, (int, float, np.floating)) else math.nan
        if math.isnan(gain) or gain == math.inf:
            raise InputError(f"{owner}: gain must be a number or -inf [log-units], got {self.gain!r}")
        object.__setattr__(self, "gain", gain)
        object.__setattr__(self, "threshold", require_positive(owner, "threshold", self.threshold, "log-units"))
        object.__setattr__(self, "accepted", require_bool(owner, "accepted", self.accepted))


@dataclass(frozen=True, slots=True, eq=False)
class GainErrorFit:
    """Eq 19 fitted by universal kriging with a current-dependent gain error (module notes).

    Built by :func:`fit_gain_error`; every derived array is recomputed from the rows and the four
    hyperparameters, so a calibration file stores only those.

    Parameters
    ----------
    current, position, force : numpy.ndarray
        Calibration rows I_j [A], X_j [m], F_j [N], shape (n,).
    x0 : float
        Guide rest position X0 [m].
    fit_offset : bool
        Whether eq 19's constant offset is a parameter.
    rho : float
        RMS relative gain error of the current reading [-], > 0.
    length_scale : float
        Correlation length l of the gain error in the current [A], > 0.
    white_std : float
        Standard deviation sigma of the independent row error [N], > 0.
    current_noise : float
        sigma_I, the part of the row error proportional to the current [N/A], >= 0.
    encoder_periods : tuple of float
        Periods in position of the encoder's reading error [m], each > 0 (module notes, "Encoder");
        empty (default): the sigma_I part is independent from row to row.
    row_positions : numpy.ndarray or None
        The rows' located true positions [m] the encoder correlation is taken on (module notes,
        "Encoder"); None: on the readings.
    location_passes : tuple of int
        Passes of the location map each location round used (:func:`fit_gain_error`'s record of its
        search; not used by the numbers), each >= 1.
    dropped_rounds : tuple of str
        Why each location round left out of the likelihood comparison was (its positions did not
        settle), one line per round; empty when every round settled.
    line_base : tuple of float
        When the encoder periods were chosen by :func:`select_encoder_lines` (``calibrate_log(periods_from=)``):
        the base lines it kept untested [m]; empty otherwise (a record, not used by the numbers).
    line_tests : tuple of LineTest
        The tests that selection made, in order; empty when the periods were given.
    """

    current: np.ndarray
    position: np.ndarray
    force: np.ndarray
    x0: float
    fit_offset: bool
    rho: float
    length_scale: float
    white_std: float
    current_noise: float = 0.0
    encoder_periods: tuple[float, ...] = ()
    row_positions: np.ndarray | None = None
    location_passes: tuple[int, ...] = ()
    dropped_rounds: tuple[str, ...] = ()
    line_base: tuple[float, ...] = ()
    line_tests: tuple[LineTest, ...] = ()
    theta: np.ndarray = field(init=False)
    covariance: np.ndarray = field(init=False)
    loo_residuals: np.ndarray = field(init=False)
    residuals: np.ndarray = field(init=False)
    log_restricted_likelihood: float = field(init=False)
    _sw: np.ndarray = field(init=False, repr=False)
    _m: np.ndarray = field(init=False, repr=False)
    _q: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        owner = "GainErrorFit"
        i, x, f = calibration_rows(owner, self.current, self.position, self.force)
        for name, unit in (("rho", "-"), ("length_scale", "A"), ("white_std", "N")):
            object.__setattr__(self, name, require_positive(owner, name, getattr(self, name), unit))
        object.__setattr__(self, "x0", require_finite(owner, "x0", self.x0, "m"))
        object.__setattr__(self, "current_noise", require_non_negative(owner, "current_noise", self.current_noise, "N/A"))
        object.__setattr__(self, "encoder_periods", _periods(owner, self.encoder_periods))
        if not isinstance(self.location_passes, tuple) or not all(
                isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in self.location_passes):
            raise InputError(f"{owner}: location_passes must be a tuple of integers >= 1, got {self.location_passes!r}")
        if not isinstance(self.dropped_rounds, tuple) or not all(isinstance(t, str) for t in self.dropped_rounds):
            raise InputError(f"{owner}: dropped_rounds must be a tuple of strings, got {self.dropped_rounds!r}")
        object.__setattr__(self, "line_base", _periods(owner, self.line_base, "line_base"))
        if not isinstance(self.line_tests, tuple) or not all(isinstance(t, LineTest) for t in self.line_tests):
            raise InputError(f"{owner}: line_tests must be a tuple of LineTest, got {self.line_tests!r}")
        a_mat = calibration_design_matrix(i, x, self.x0, bool(self.fit_offset))
        dof = i.size - a_mat.shape[1] - 2 * N_HYPERPARAMETERS
        if dof <= 0:
            raise InputError(f"{owner}: the kriging fit needs more than {a_mat.shape[1] + 2 * N_HYPERPARAMETERS} rows "
                             f"({a_mat.shape[1]} parameters and {N_HYPERPARAMETERS} hyperparameters), got {i.size}; "
                             "calibrate with more steps or with gain_model='constant'")
        if self.row_positions is None:
            located = x
        else:
            located = as_signal(owner, "row_positions", self.row_positions, "m")
            if located.shape != x.shape:
                raise InputError(f"{owner}: row_positions must hold one position per row ({x.size}), got shape "
                                 f"{located.shape}")
            if not self.encoder_periods:
                raise InputError(f"{owner}: row_positions locate the rows for the encoder correlation; without "
                                 "encoder_periods there is none: leave row_positions out")
            object.__setattr__(self, "row_positions", readonly(located))
        enc = _encoder_correlation(located, self.encoder_periods)
        theta, chol, s = _gls(a_mat, f, i, x, self.rho, self.length_scale, self.white_std, self.current_noise, enc)
        r = f - a_mat @ theta
        w = cho_solve(chol, r)
        sia = cho_solve(chol, a_mat)
        # plug-in correction for the estimated hyperparameters (module notes, "Covariance")
        cov_known = np.linalg.inv(a_mat.T @ sia)
        cov = cov_known * ((i.size - a_mat.shape[1]) / dof)
        cov = 0.5 * (cov + cov.T)
        sig_inv = cho_solve(chol, np.eye(i.size))
        # leave-one-out residuals of the GLS/kriging predictor (closed form: Dubrule 1983 for
        # universal kriging): with P = Sigma^-1 - Sigma^-1 A C A^T Sigma^-1, r_loo_j = (P F)_j / P_jj
        p_mat = sig_inv - sia @ cov_known @ sia.T
        loo = (p_mat @ f) / np.diag(p_mat)
        # the restricted log-likelihood as fit_gain_error maximises it (S from the OLS theta, the rho prior
        # left out), so that two fits of the same rows compare (select_encoder_lines)
        theta_ols = np.linalg.lstsq(a_mat, f, rcond=None)[0]
        s_ols = force_constant(x, theta_ols[0], theta_ols[1], theta_ols[2]) * i
        hyper = np.log([self.rho, self.length_scale, self.white_std, max(self.current_noise, 1e-300)])
        object.__setattr__(self, "log_restricted_likelihood",
                           -_neg_reml(hyper, a_mat, f, i, s_ols, 0.0, enc, prior=False))
        for name, value in (("current", i), ("position", x), ("force", f), ("theta", theta),
                            ("covariance", cov), ("loo_residuals", loo), ("residuals", r)):
            object.__setattr__(self, name, readonly(value))
        object.__setattr__(self, "_sw", readonly(s * w))
        object.__setattr__(self, "_m", readonly(s[:, None] * sig_inv * s[None, :]))
        object.__setattr__(self, "_q", readonly(s[:, None] * sia))

    @property
    def n_parameters(self) -> int:
        """Eq 19 parameters fitted (4, or 5 with the offset)."""
        return int(self.theta.size)

    def _terms(self, current: np.ndarray, positive: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """m(I), b(I) (n, p) and h(I) at the given currents, exactly (module notes)."""
        rho2 = self.rho * self.rho
        k = _kernel(current, self.current, self.length_scale, positive)
        m = rho2 * (k @ self._sw)
        b = rho2 * (k @ self._q)
        h = rho2 * rho2 * np.einsum("ij,ij->i", k @ self._m, k)
        return m, b, h

    @property
    def table_step(self) -> float:
        """Spacing of the tabulation nodes ``I = k Delta`` [A] (module notes)."""
        return self.length_scale / TABLE_STEP_PER_LENGTH

    def table(self, lo: int, hi: int, positive: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """m, b and h on the nodes ``k Delta``, ``k = lo..hi``, of one sign class (module notes).

        The node at 0 A belongs to both sides and is evaluated as the limit from the side asked for,
        so a sample between 0 and the first node never mixes the two classes.
        """
        nodes = np.arange(lo, hi + 1) * self.table_step
        return self._terms(nodes, np.full(nodes.size, bool(positive)))

    def _tables_for(self, current: np.ndarray) -> tuple[int, np.ndarray]:
        """Tables spanning the currents, both signs in one array (nodes anchored at 0 A: module notes).

        Returns ``(lo, table)``: ``table`` is (2 + p, nodes) with rows m, h, b_1..b_p; its first
        ``-lo + 1`` nodes are ``k Delta`` for k = lo..0 of the negative class, the rest k = 0..hi of
        the positive class (the node at 0 A appears once per class).
        """
        step = self.table_step
        lo = min(math.floor(float(current.min()) / step), -1)
        hi = max(math.ceil(float(current.max()) / step), 1)
        parts = []
        for positive, (a, b) in ((False, (lo, 0)), (True, (0, hi))):
            tm, tb, th = self.table(a, b, positive)
            parts.append(np.vstack([tm, th, tb.T]))
        return lo, np.ascontiguousarray(np.hstack(parts))

    def _lookup(self, current: np.ndarray, lo: int, table: np.ndarray) -> list[np.ndarray]:
        """Linear interpolation of the tables at the currents: [m, h, b_1..b_p], each (n,)."""
        pos = current / self.table_step - lo  # node index within the negative part
        j = np.floor(pos)
        frac = pos - j
        j = j.astype(np.intp)
        # positive currents index the second part, which starts one node later (0 A twice)
        j += (current >= 0.0)
        np.minimum(j, table.shape[1] - 2, out=j)
        # each node's step to the next node, once per table (the same difference of the same two
        # floats the interpolation forms per sample): one gather per row instead of two
        steps = np.diff(table, axis=1)
        out = []
        for row, step in zip(table, steps, strict=True):
            v0 = row.take(j)
            v0 += frac * step.take(j)
            out.append(v0)
        return out

    def terms(self, current: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """m(I) [-], b(I) [per parameter] and h(I) [-] at the currents: exact for a window,
        tabulated on nodes anchored at 0 A for a long log (module notes)."""
        if current.size <= _DIRECT_MAX:
            return self._terms(current)
        m, h, *b = self._lookup(current, *self._tables_for(current))
        return m, np.column_stack(b), h

    def row_covariance(self, force_scale: np.ndarray) -> np.ndarray:
        """The rows' error covariance Sigma [N^2] with the fit's hyperparameters, for a given S (module notes, "Fit").

        Parameters
        ----------
        force_scale : numpy.ndarray
            S_j = K_f(X_j) I_j per row [N], shape (n,): the force the gain error scales (the fit
            rebuilds it from its theta each GLS pass; a caller refitting eq 19 another way passes its own).

        Returns
        -------
        numpy.ndarray
            Sigma, shape (n, n), on the rows' located positions (the encoder correlation's coordinates).
        """
        s = as_signal("GainErrorFit.row_covariance", "force_scale", force_scale, "N")
        if s.shape != self.current.shape:
            raise InputError(f"GainErrorFit.row_covariance: force_scale must have one value per row, shape "
                             f"{self.current.shape}, got {s.shape}")
        located = self.position if self.row_positions is None else self.row_positions
        return _sigma(self.current, s, self.rho, self.length_scale, self.white_std, self.current_noise,
                      _encoder_correlation(located, self.encoder_periods))

    def gain_posterior_covariance(self, current: np.ndarray, positive: np.ndarray) -> np.ndarray:
        """Posterior covariance of the gain error delta between currents [-] (module notes, "Fit").

        ``rho^2 k(I, I') - rho^4 k(I)^T S Sigma^-1 S k(I')``: the part of the prediction error that
        two samples share through delta (its diagonal is ``rho^2 - h(I)``).  ``positive`` gives each
        current's sign class (a node at exactly 0 A belongs to the side asked for, as in :meth:`table`).
        Used by :func:`sensgrip.estimation.force.force_error_modes`; arrays already validated.
        """
        rho2 = self.rho * self.rho
        k = _kernel(current, self.current, self.length_scale, positive)
        d = (current[:, None] - current[None, :]) / self.length_scale
        prior = np.exp(-0.5 * d * d) * (positive[:, None] == positive[None, :])
        return rho2 * prior - rho2 * rho2 * (k @ self._m @ k.T)

    def predict(self, current: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F^ and its 1-sigma at (I, X) samples [N] (module notes); arrays already validated."""
        force, var = self.predict_variance(current, position)
        return force, np.sqrt(var, out=var)

    def predict_variance(self, current: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F^ [N] and its variance [N^2] at (I, X) samples; arrays already validated.

        The variance, so that a caller adding terms (run repeatability, stage dynamics) takes one
        square root.  Written column by column on 1-D arrays: an (n, p) @ (p, p) product through BLAS costs
        ~100x more on this shape (thread start-up per call), and a long log is all such blocks.
        """
        n = current.size
        force = np.empty(n)
        variance = np.empty(n)
        rho2 = self.rho * self.rho
        tables = self._tables_for(current) if n > _DIRECT_MAX else None
        # u^T C u as |L^T u|^2 with C = L L^T
        try:
            chol_c = np.linalg.cholesky(self.covariance)
        except np.linalg.LinAlgError:  # semi-definite to rounding: the symmetric square root serves
            w, v = np.linalg.eigh(self.covariance)
            chol_c = v * np.sqrt(np.maximum(w, 0.0))
        theta = [float(v) for v in self.theta]
        p = len(theta)
        white2 = self.white_std**2
        for a in range(0, n, _BLOCK):
            i = current[a:a + _BLOCK]
            x = position[a:a + _BLOCK]
            xi = x * i
            # the rows of calibration_design_matrix, as columns: X^2 I, X I, I, X0 - X (, 1)
            cols = [x * xi, xi, i, self.x0 - x] + ([np.ones_like(x)] if self.fit_offset else [])
            s = force_constant(x, theta[0], theta[1], theta[2]) * i
            if tables is None:
                m, bmat, h = self._terms(i)
                b = [bmat[:, k] for k in range(p)]
            else:
                m, h, *b = self._lookup(i, *tables)
            # written straight into the output blocks (the same operations, no block copies)
            f = force[a:a + _BLOCK]
            np.multiply(s, m, out=f)
            for k in range(p):
                f += theta[k] * cols[k]
            u = [cols[k] - s * b[k] for k in range(p)]
            var = variance[a:a + _BLOCK]
            np.multiply(s, s, out=var)
            var *= np.maximum(rho2 - h, 0.0)
            var += white2 + (self.current_noise * i) ** 2
            for k in range(p):
                q = chol_c[k, k] * u[k]
                for j in range(k + 1, p):
                    q += chol_c[j, k] * u[j]
                var += q * q
        return force, variance


def _periods(owner: str, periods: object, name: str = "encoder_periods") -> tuple[float, ...]:
    """Encoder periods as a tuple of floats [m]: empty, or a 1-D sequence of finite numbers > 0."""
    if not isinstance(periods, (tuple, list, np.ndarray)):
        raise InputError(f"{owner}: {name} must be a sequence of periods [m], got {periods!r}")
    if len(periods) == 0:
        return ()
    arr = as_positive_array(owner, name, periods, "m")
    if arr.ndim != 1:
        raise InputError(f"{owner}: {name} must be 1-D, got shape {arr.shape}")
    return tuple(float(p) for p in arr)


def _encoder_correlation(x: np.ndarray, periods: tuple[float, ...]) -> np.ndarray | None:
    """Correlation of the encoder's reading error between the rows (module notes, "Encoder").

    ``mean_k cos(2 pi (X_j - X_l) / p_k)``: a sinusoid of each period with a random phase; None when
    no period is given (the rows' errors are independent).
    """
    if not periods:
        return None
    d = x[:, None] - x[None, :]
    return sum(np.cos((2.0 * math.pi / p) * d) for p in periods) / len(periods)


def _sigma(i: np.ndarray, s: np.ndarray, rho: float | np.ndarray, length: float | np.ndarray,
           white: float | np.ndarray, per_amp: float | np.ndarray, encoder: np.ndarray | None) -> np.ndarray:
    """The rows' covariance Sigma (n, n) [N^2] (module notes, "Fit"); hyperparameters given as arrays of
    shape (m, 1, 1) give a batch (m, n, n) of them, one per set (the start grid of :func:`fit_gain_error`)."""
    n = i.size
    out = rho * rho * (s[:, None] * _kernel(i, i, length) * s[None, :])
    if encoder is None:
        nugget = white * white + (per_amp * i) ** 2
    else:
        a = np.abs(i)
        out += (per_amp * a[:, None]) * encoder * (per_amp * a[None, :])
        nugget = white * white + np.zeros(n)
    # the diagonal of each matrix: the nugget (n,) or, batched, (m, 1, n) as (m, n)
    diagonal = np.arange(n)
    out[..., diagonal, diagonal] += np.broadcast_to(nugget, out.shape[:-2] + (1, n)).reshape(out.shape[:-1])
    return out


def _gls(a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, x: np.ndarray, rho: float, length: float,
         white: float, per_amp: float, encoder: np.ndarray | None
         ) -> tuple[np.ndarray, tuple[np.ndarray, bool], np.ndarray]:
    """Iterated GLS: theta, the Cholesky factor of Sigma and S (module notes, "Fit")."""
    theta = np.linalg.lstsq(a_mat, f, rcond=None)[0]
    for _ in range(GLS_ITERATIONS):
        s = force_constant(x, theta[0], theta[1], theta[2]) * i
        chol = cho_factor(_sigma(i, s, rho, length, white, per_amp, encoder), lower=True)
        sia = cho_solve(chol, a_mat)
        theta = np.linalg.solve(a_mat.T @ sia, sia.T @ f)
    s = force_constant(x, theta[0], theta[1], theta[2]) * i
    return theta, cho_factor(_sigma(i, s, rho, length, white, per_amp, encoder), lower=True), s


@dataclass(frozen=True, slots=True)
class RowLocation:
    """One location of the calibration rows' true positions (:func:`_locate_rows`).

    ``positions`` [m]; ``passes`` evaluations of the location map; ``change`` [m] the largest
    ``|g(x) - x|`` of the last pass (the fixed point's residual); ``settled`` whether it is within
    :data:`ENCODER_POSITION_TOL`; ``worst_row`` the row of that largest change.
    """

    positions: np.ndarray
    passes: int
    change: float
    settled: bool
    worst_row: int


def _location_map(a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, x: np.ndarray, xt: np.ndarray,
                  hyper: tuple[float, float, float, float], periods: tuple[float, ...]) -> np.ndarray:
    """One pass ``g(x_t) = X - r_enc / (K - K_f'(X) I)`` with the encoder correlation on ``x_t`` (module notes)."""
    rho, length, white, per_amp = hyper
    amp = per_amp * np.abs(i)
    enc = _encoder_correlation(xt, periods)
    theta, chol, _ = _gls(a_mat, f, i, x, rho, length, white, per_amp, enc)
    r_enc = amp * (enc @ (amp * cho_solve(chol, f - a_mat @ theta)))
    slope = theta[3] - force_constant_slope_unchecked(x, theta[0], theta[1]) * i
    return x - r_enc / slope


def _locate_rows(a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, x: np.ndarray, start: np.ndarray,
                 hyper: np.ndarray, periods: tuple[float, ...]) -> RowLocation:
    """The rows' true positions: the readings less the encoder error the fit sees (module notes, "Encoder").

    ``x_j = X_j - e_j`` with ``e_j = r_enc_j / (K - K_f'(X_j) I_j)``: ``r_enc = Sigma_enc Sigma^-1 (F - A theta)``
    [N] is the kriging mean of the encoder part of the residuals, and a reading ``X = x + e`` makes eq 19's
    force ``F^(X) = F(x) + (K_f' I - K) e``.  Sigma_enc depends on the positions, so ``x = g(x)`` is a fixed
    point, solved from ``start`` (the previous round's positions: the fixed point is not unique where the
    error is a sizeable part of the period, and a start from the readings can settle on another).

    The plain iteration ``x <- g(x)`` contracts by the map's dominant eigenvalue, which on the twin's rigs
    ranged from +0.45 to -0.81 (an oscillation between two states, shrinking by 0.81 a pass: a default-twin
    rig used all 30 passes and stopped 16 nm from its fixed point).  No fixed damping suits both signs, so
    the passes are Anderson-accelerated (Walker & Ni 2011, memory :data:`ANDERSON_MEMORY`): each new point is
    the combination of the last passes whose residuals ``g(x) - x`` cancel best in least squares, which on
    a nearly linear map removes its few slow eigen-directions within as many passes.  A combined point whose
    largest change exceeds :data:`ANDERSON_SAFEGUARD` times the previous point's is discarded for the plain
    pass from the last accepted point (``g`` of it, already evaluated), and the history starts afresh.  The rows have settled when ``max |g(x) - x| <=``
    :data:`ENCODER_POSITION_TOL` (the point returned is then ``g(x)``); after :data:`ENCODER_ITERATIONS`
    passes the location is returned unsettled, with its last change, for the caller to report.
    """
    hyp = tuple(float(v) for v in np.exp(hyper))
    xt = np.array(start, dtype=float)
    xs: list[np.ndarray] = []
    gs: list[np.ndarray] = []
    last = math.inf
    change, worst = math.inf, 0
    accelerated = False
    for n in range(1, ENCODER_ITERATIONS + 1):
        gx = _location_map(a_mat, f, i, x, xt, hyp, periods)
        res = gx - xt
        worst = int(np.argmax(np.abs(res)))
        change = float(abs(res[worst]))
        if change <= ENCODER_POSITION_TOL:
            return RowLocation(readonly(gx), n, change, True, worst)
        if accelerated and change >= ANDERSON_SAFEGUARD * last:
            # the combined point did much worse than the last accepted one: discard it for the plain
            # pass from that accepted point (its g, already evaluated) and start the history afresh
            xt, xs, gs, accelerated = gs[-1], [], [], False
            continue
        last = change
        xs.append(xt)
        gs.append(gx)
        xs, gs = xs[-(ANDERSON_MEMORY + 1):], gs[-(ANDERSON_MEMORY + 1):]
        if len(xs) == 1:
            xt = gx
            continue
        accelerated = True
        r = np.column_stack([g - v for g, v in zip(gs, xs, strict=True)])
        d_r = np.diff(r, axis=1)
        d_g = np.diff(np.column_stack(gs), axis=1)
        gamma = np.linalg.lstsq(d_r, r[:, -1], rcond=None)[0]
        xt = gx - d_g @ gamma
    return RowLocation(readonly(xt), ENCODER_ITERATIONS, change, False, worst)


def _rho_penalty(log_rho: float | np.ndarray, log_rho0: float) -> float | np.ndarray:
    """Minus the log of rho's log-normal prior (centre rho0, spread :data:`RHO_PRIOR_SPREAD`), up to a constant."""
    return 0.5 * ((log_rho - log_rho0) / math.log(RHO_PRIOR_SPREAD)) ** 2


def _neg_reml(log_params: np.ndarray, a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, s: np.ndarray,
              log_rho0: float, encoder: np.ndarray | None = None, *, prior: bool = True) -> float:
    """Minus the restricted log-likelihood of the rows, plus (``prior``) the log-normal prior on rho.

    Up to the constant ``(n - p) / 2 log(2 pi)``, the same for every fit of the same rows."""
    return _neg_reml_gradient(log_params, a_mat, f, i, s, log_rho0, encoder, prior=prior, gradient=False)[0]


def _neg_reml_gradient(log_params: np.ndarray, a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, s: np.ndarray,
                       log_rho0: float, encoder: np.ndarray | None = None, *, prior: bool = True,
                       gradient: bool = True) -> tuple[float, np.ndarray]:
    """:func:`_neg_reml` and its gradient in the four log-hyperparameters (``gradient=False``: zeros).

    With ``alpha = Sigma^-1 r`` (``= P F``) and ``P = Sigma^-1 - Sigma^-1 A (A^T Sigma^-1 A)^-1 A^T Sigma^-1``,
    ``d(-l_R)/d phi = (tr(P dSigma) - alpha^T dSigma alpha) / 2`` (Harville 1977); the covariance's parts
    (:func:`_sigma`) give ``dSigma/d log rho = 2 G`` with ``G = rho^2 S K S``, ``dSigma/d log l = G o D^2 / l^2``
    (``D_jk = I_j - I_k``; the opposite-sign zeros stay zero), ``dSigma/d log sigma = 2 sigma^2 1`` and
    ``dSigma/d log sigma_I = 2 diag((sigma_I I)^2)`` or, with encoder lines, ``2 (a a^T) o C_enc``.  The
    analytic gradient lets L-BFGS-B take one evaluation per step instead of five finite-difference ones.
    """
    zero = np.zeros(4)
    log_rho, log_len, log_white, log_amp = (float(v) for v in log_params)
    rho, length, white, amp = math.exp(log_rho), math.exp(log_len), math.exp(log_white), math.exp(log_amp)
    sig = _sigma(i, s, rho, length, white, amp, encoder)
    try:
        chol = cho_factor(sig, lower=True)
    except np.linalg.LinAlgError:
        return 1e300, zero
    sia = cho_solve(chol, a_mat)
    info = a_mat.T @ sia
    try:
        cinfo = cho_factor(info, lower=True)
    except np.linalg.LinAlgError:
        return 1e300, zero
    theta = cho_solve(cinfo, sia.T @ f)
    r = f - a_mat @ theta
    alpha = cho_solve(chol, r)
    quad = float(r @ alpha)
    logdet = 2.0 * float(np.sum(np.log(np.diag(chol[0])))) + 2.0 * float(np.sum(np.log(np.diag(cinfo[0]))))
    value = 0.5 * (logdet + quad) + (_rho_penalty(log_rho, log_rho0) if prior else 0.0)
    if not gradient:
        return value, zero
    p_mat = cho_solve(chol, np.eye(i.size)) - sia @ cho_solve(cinfo, sia.T)
    d = i[:, None] - i[None, :]
    g_mat = _sigma(i, s, rho, length, 0.0, 0.0, None)  # rho^2 S K S
    amp_part = _sigma(i, s, 0.0, length, 0.0, amp, encoder)  # the current-noise (or encoder) part
    parts = (2.0 * g_mat, g_mat * (d * d) / (length * length), None, 2.0 * amp_part)
    grad = np.empty(4)
    for k, part in enumerate(parts):
        if part is None:  # 2 sigma^2 times the identity
            grad[k] = white * white * (float(np.trace(p_mat)) - float(alpha @ alpha))
        else:
            grad[k] = 0.5 * (float(np.sum(p_mat * part)) - float(alpha @ part @ alpha))
    if prior:
        grad[0] += (log_rho - log_rho0) / math.log(RHO_PRIOR_SPREAD) ** 2  # the penalty's slope
    return value, grad


def _neg_reml_many(log_params: np.ndarray, a_mat: np.ndarray, f: np.ndarray, i: np.ndarray, s: np.ndarray,
                   log_rho0: float, encoder: np.ndarray | None = None) -> np.ndarray:
    """:func:`_neg_reml` (with the prior) at each row of ``log_params`` (m, 4), as one batch of matrices.

    The coarse start grid of :func:`fit_gain_error` is 180 points a round: one call per point spent
    more time in Python and LAPACK call overhead than in the 24x24 factorisations.  The same
    likelihood, solved by LU instead of Cholesky (numpy has no batched triangular solve), so equal to
    the scalar one to round-off; a batch whose factorisation fails anywhere (a point where Sigma is
    not positive definite) is evaluated point by point, where such a point gets 1e300."""
    hyper = np.exp(log_params)
    n = i.size
    sig = _sigma(i, s, *(hyper[:, k, None, None] for k in range(4)), encoder)
    try:
        chol = np.linalg.cholesky(sig)
        solved = np.linalg.solve(sig, np.broadcast_to(np.column_stack([a_mat, f]), (len(sig), n, a_mat.shape[1] + 1)))
        sia, sif = solved[..., :-1], solved[..., -1]
        info = np.einsum("nk,gnl->gkl", a_mat, sia)
        cinfo = np.linalg.cholesky(info)
    except np.linalg.LinAlgError:
        return np.array([_neg_reml(q, a_mat, f, i, s, log_rho0, encoder) for q in log_params])
    theta = np.linalg.solve(info, (a_mat.T @ sif[..., None]))[..., 0]
    r = f - theta @ a_mat.T
    quad = np.einsum("gn,gn->g", r, sif - np.einsum("gnk,gk->gn", sia, theta))
    logdet = 2.0 * (np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
                    + np.log(np.diagonal(cinfo, axis1=1, axis2=2)).sum(axis=1))
    return 0.5 * (logdet + quad) + _rho_penalty(log_params[:, 0], log_rho0)


def fit_gain_error(current: ArrayLike, position: ArrayLike, force: ArrayLike, *, rho: float, x0: float = 0.0,
                   fit_offset: bool = False, encoder_periods: tuple[float, ...] = (),
                   locate_rows: bool = True) -> GainErrorFit:
    """Fit eq 19 with a current-dependent gain error by universal kriging (module notes).

    Parameters
    ----------
    current, position, force : array
        Calibration rows (one per settled step): I [A], X [m], prescribed F [N].
    rho : float
        Stated RMS relative gain error of the current reading [-], > 0 (the prior's centre).
    x0 : float
        Guide rest position X0 [m].
    fit_offset : bool
        Also fit eq 19's constant offset.
    encoder_periods : tuple of float
        Periods in position of the encoder's reading error [m] (module notes, "Encoder"), e.g. from
        :func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`; empty: independent rows.
    locate_rows : bool
        Correlate the rows' encoder errors on their estimated true positions (default; module notes,
        "Encoder"); False: on the readings, as calibration files of format 3 were fitted.  Needs
        ``encoder_periods`` to do anything.

    Returns
    -------
    GainErrorFit

    Raises
    ------
    InputError
        On bad arrays or a non-positive ``rho``.
    SolverError
        If the likelihood maximisation does not converge (the message names the hyperparameters), or
        if the rows' located positions settle in none of the location rounds (the message names the
        row, its last change [m] and :data:`ENCODER_POSITION_TOL`; a round that does not settle while
        another does is left out of the likelihood comparison and recorded in
        :attr:`GainErrorFit.dropped_rounds`).
    """
    owner = "fit_gain_error"
    i, x, f = calibration_rows(owner, current, position, force)
    rho0 = require_positive(owner, "rho", rho, "-")
    periods = _periods(owner, encoder_periods)
    locate = require_bool(owner, "locate_rows", locate_rows)
    enc = _encoder_correlation(x, periods)
    a_mat = calibration_design_matrix(i, x, x0, bool(fit_offset))
    theta = np.linalg.lstsq(a_mat, f, rcond=None)[0]
    s = force_constant(x, theta[0], theta[1], theta[2]) * i
    ols_std = float(np.sqrt(np.sum((f - a_mat @ theta) ** 2) / max(i.size - a_mat.shape[1], 1)))
    # the white error is bounded below by a floor far under any physical noise (1e-6 of the
    # largest force), so an exactly interpolable data set cannot drive Sigma singular
    white_floor = 1e-6 * max(float(np.max(np.abs(f))), 1e-3)
    # start from the best point of a coarse grid (the likelihood can have several local maxima
    # in l); the continuous search then makes the result independent of the grid
    # sigma_I's floor: 1e-4 of the white floor per ampere, i.e. "absent" (the search runs in logs)
    amp_floor = white_floor * 1e-4
    # sigma_I's starts span two decades below the OLS scatter as well as the floor: the search runs
    # in logs, where the likelihood is flat in log sigma_I once sigma_I I << sigma, so a search
    # started at the floor never leaves it (on the twin it stayed there on 17 of 20 rigs, at a
    # restricted likelihood up to e^2.8 below the one it missed)
    amp_starts = [math.log(amp_floor)] + [math.log(max(ols_std * r, amp_floor)) for r in (1e-2, 1e-1, 1.0)]
    bounds = [(math.log(rho0) - 3 * math.log(RHO_PRIOR_SPREAD), math.log(rho0) + 3 * math.log(RHO_PRIOR_SPREAD)),
              (math.log(_LENGTH_RANGE[0]), math.log(_LENGTH_RANGE[1])),
              (math.log(white_floor), math.log(max(10.0 * ols_std, 10.0 * white_floor))),
              (math.log(amp_floor), math.log(max(10.0 * ols_std, 10.0 * amp_floor)))]
    whites = np.linspace(math.log(max(ols_std * 1e-2, white_floor)), math.log(max(ols_std, white_floor)), 5)
    grid = [np.array([math.log(rho0), log_len, log_white, log_amp])
            for log_len in np.linspace(math.log(0.05), math.log(5.0), 9)
            for log_white in whites for log_amp in amp_starts]
    found: np.ndarray | None = None
    xt = x
    kept: tuple[float, np.ndarray, np.ndarray | None] = (math.inf, grid[0], None)
    passes: list[int] = []
    dropped: list[str] = []
    unsettled: RowLocation | None = None
    n_rounds = ENCODER_REML_ROUNDS if enc is not None and locate else 1
    # with encoder periods, each round after the first correlates the rows' reading errors on the true
    # positions located with the previous round's hyperparameters (module notes, "Encoder"); the round
    # of the highest restricted likelihood is kept (the positions are then its parameters too).  A round
    # whose location did not settle is fitted (the next round starts from it) but left out of that
    # comparison: its positions are not the fixed point its likelihood assumes
    for round_ in range(n_rounds):
        settled = True
        if round_ > 0:
            where = _locate_rows(a_mat, f, i, x, xt, found, periods)
            passes.append(where.passes)
            xt = where.positions
            enc = _encoder_correlation(xt, periods)
            if not where.settled:
                settled, unsettled = False, where
                dropped.append(f"round {round_ + 1} of {n_rounds}: the rows' located positions did not settle in "
                               f"{where.passes} passes (last change {where.change:.3g} m at row {where.worst_row}, "
                               f"tolerance {ENCODER_POSITION_TOL:g} m); left out of the likelihood comparison")
        trials = grid + ([found] if found is not None else [])
        values = _neg_reml_many(np.array(trials), a_mat, f, i, s, math.log(rho0), enc)
        start = trials[int(np.argmin(values))]  # the first of equal values, as the loop it replaced
        # the start's value as the search computes it (the batch solves by LU, which rounds differently)
        best = _neg_reml(start, a_mat, f, i, s, math.log(rho0), enc)
        res = minimize(_neg_reml_gradient, start, args=(a_mat, f, i, s, math.log(rho0), enc), method="L-BFGS-B",
                       jac=True, bounds=bounds, options={"maxiter": 500, "ftol": 1e-12, "gtol": 1e-8})
        # a search that ends where it started (a later round starts at the previous optimum) may stop
        # "abnormally" a rounding above its start: the start, whose likelihood is known, is then kept;
        # the first round starts on the coarse grid, where a failed search that ends above its start is
        # a likelihood that did not converge (as before the rounds)
        failed_first = round_ == 0 and not res.success and res.fun > best
        if not np.isfinite(min(float(res.fun), best)) or failed_first:
            raise SolverError(f"{owner}: the gain-error likelihood did not converge ({res.message}); start rho="
                              f"{math.exp(start[0]):.3g}, l={math.exp(start[1]):.3g} A, "
                              f"sigma={math.exp(start[2]):.3g} N, sigma_I={math.exp(start[3]):.3g} N/A")
        found = res.x if res.fun <= best else start
        if settled and min(float(res.fun), best) < kept[0]:
            kept = (min(float(res.fun), best), found, xt if round_ > 0 else None)
    if unsettled is not None and len(dropped) == n_rounds - 1:
        # every located round failed: the readings' round alone would hide that the rows were meant to
        # be located, so the fit refuses (house rule: a solver that does not converge says so)
        raise SolverError(f"{owner}: the rows' located positions did not settle in any of the {n_rounds - 1} "
                          f"location rounds (last: {unsettled.passes} passes, last change {unsettled.change:.3g} m "
                          f"at row {unsettled.worst_row} (I = {float(i[unsettled.worst_row]):.4g} A, X = "
                          f"{float(x[unsettled.worst_row]):.6g} m), tolerance {ENCODER_POSITION_TOL:g} m); "
                          "fit with locate_rows=False or without encoder periods")
    _, found, located = kept
    log_rho, log_len, log_white, log_amp = found
    amp = math.exp(log_amp)
    return GainErrorFit(current=i, position=x, force=f, x0=float(x0), fit_offset=bool(fit_offset),
                        rho=math.exp(log_rho), length_scale=math.exp(log_len), white_std=math.exp(log_white),
                        current_noise=0.0 if amp <= amp_floor * (1.0 + 1e-9) else amp, encoder_periods=periods,
                        row_positions=located, location_passes=tuple(passes), dropped_rounds=tuple(dropped))


#: family-wise level of the encoder-line test of :func:`select_encoder_lines` [-]: the level of eq 19's
#: offset test (:data:`sensgrip.estimation.calibration.OFFSET_TEST_LEVEL`, 1 %): a line is added only
#: when the rows would show its gain by chance in fewer than 1 % of the rigs that lack it
LINE_TEST_LEVEL = 0.01


def line_test_threshold(n_candidates: int, level: float = LINE_TEST_LEVEL) -> float:
    """Gain of the rows' restricted log-likelihood a candidate line needs [log-units] (module notes, "Which lines").

    Half the upper ``2 level / m`` quantile of chi^2 with one degree of freedom, for ``m`` candidates
    tested at once: the likelihood-ratio test of a variance share on its boundary (Self & Liang 1987:
    under "no such line" the statistic is the 50:50 mixture of chi^2_0 and chi^2_1), Bonferroni-corrected
    for the ``m`` candidates: 2.71 for one candidate, 3.94 for four, 4.77 for ten.
    """
    from scipy.stats import chi2  # scipy.stats is slow to import; only the line selection needs it

    owner = "line_test_threshold"
    m = require_integer(owner, "n_candidates", n_candidates, low=1)
    alpha = require_positive(owner, "level", level, "-")
    if alpha >= 0.5:
        raise InputError(f"{owner}: level must be in (0, 0.5), got {level!r}")
    return 0.5 * float(chi2.isf(2.0 * alpha / m, 1))


@dataclass(frozen=True, slots=True, eq=False)
class LineSelection:
    """The encoder lines :func:`select_encoder_lines` kept: ``periods`` [m] (the base first, then the
    accepted candidates in the order taken), ``base`` [m], every test made (``tests``) and the fit of
    the rows with ``periods`` (``fit``; None when no rows were fitted)."""

    periods: tuple[float, ...]
    base: tuple[float, ...]
    tests: tuple[LineTest, ...]
    fit: GainErrorFit | None

    def __post_init__(self) -> None:
        owner = "LineSelection"
        object.__setattr__(self, "periods", _periods(owner, self.periods, "periods"))
        object.__setattr__(self, "base", _periods(owner, self.base, "base"))
        if self.periods[:len(self.base)] != self.base:
            raise InputError(f"{owner}: periods must start with the base lines {self.base!r}, got {self.periods!r}")
        if not isinstance(self.tests, tuple) or not all(isinstance(t, LineTest) for t in self.tests):
            raise InputError(f"{owner}: tests must be a tuple of LineTest, got {self.tests!r}")
        if self.fit is not None and not isinstance(self.fit, GainErrorFit):
            raise InputError(f"{owner}: fit must be a GainErrorFit or None, got {type(self.fit).__name__}")


def select_encoder_lines(current: ArrayLike, position: ArrayLike, force: ArrayLike, *, rho: float,
                         base: tuple[float, ...], candidates: tuple[float, ...], x0: float = 0.0,
                         fit_offset: bool = False, level: float = LINE_TEST_LEVEL) -> LineSelection:
    """The encoder lines the calibration rows' restricted likelihood supports (module notes, "Which lines").

    Forward selection from ``base``: at each step every remaining candidate is fitted beside the lines
    kept (:func:`fit_gain_error`), and the one that raises the penalised restricted log-likelihood most
    is added if its gain exceeds :func:`line_test_threshold` for the number of candidates tested at that
    step; the selection stops at the first step where none does.  The base lines are kept whatever
    their likelihood (they come from another test: two strokes of a grasp).

    Parameters
    ----------
    current, position, force : array
        Calibration rows (:func:`fit_gain_error`): I [A], X [m], F [N].
    rho : float
        Stated RMS relative gain error [-] (:func:`fit_gain_error`).
    base : tuple of float
        Lines kept unconditionally [m] (may be empty).
    candidates : tuple of float
        Lines to test [m]; a candidate within :data:`CANDIDATE_RTOL` of a base line or of an earlier
        candidate is the same line and is tested once.
    x0, fit_offset
        As :func:`fit_gain_error`.
    level : float
        Family-wise level of each step's test [-] (:data:`LINE_TEST_LEVEL`).

    Returns
    -------
    LineSelection

    Raises
    ------
    InputError
        On bad rows, periods or level.
    SolverError
        If the fit with the base lines fails (:func:`fit_gain_error`); a candidate whose fit fails is
        refused (its gain recorded as ``-inf``).
    """
    owner = "select_encoder_lines"
    kept = list(_periods(owner, base, "base"))
    pool: list[float] = []
    for p in _periods(owner, candidates, "candidates"):
        if all(abs(p - q) > CANDIDATE_RTOL * q for q in kept + pool):
            pool.append(p)
    rho0 = require_positive(owner, "rho", rho, "-")
    line_test_threshold(1, level)  # validates the level before any fit

    def fitted(periods: list[float]) -> GainErrorFit:
        return fit_gain_error(current, position, force, rho=rho0, x0=x0, fit_offset=fit_offset,
                              encoder_periods=tuple(periods))

    def objective(g: GainErrorFit) -> float:
        # the penalised restricted log-likelihood fit_gain_error maximises
        return g.log_restricted_likelihood - 0.5 * (math.log(g.rho / rho0) / math.log(RHO_PRIOR_SPREAD)) ** 2

    current_fit = fitted(kept)
    value = objective(current_fit)
    tests: list[LineTest] = []
    step = 0
    while pool:
        threshold = line_test_threshold(len(pool), level)
        trials: list[tuple[float, float, GainErrorFit | None]] = []
        for p in pool:
            try:
                g = fitted(kept + [p])
            except SolverError:
                trials.append((p, -math.inf, None))
                continue
            trials.append((p, objective(g) - value, g))
        best = max(range(len(trials)), key=lambda k: trials[k][1])
        take = trials[best][1] > threshold
        tests.extend(LineTest(period=p, step=step, gain=gain, threshold=threshold, accepted=take and k == best)
                     for k, (p, gain, _) in enumerate(trials))
        if not take:
            break
        p, gain, g = trials[best]
        assert g is not None  # a finite gain has a fit
        kept.append(p)
        pool.remove(p)
        current_fit, value = g, value + gain
        step += 1
    return LineSelection(periods=tuple(kept), base=_periods(owner, base, "base"), tests=tuple(tests),
                         fit=current_fit)
