"""Object diameter from the contact onsets: the thesis's regression and the model's inverse.

The proximal phalanx touches a centred disk (touching the palm) at a slider position X_p that
falls monotonically with the diameter d: a large disk is touched early.  Two ways turn a detected
onset X_p into d, each with a 1-sigma uncertainty.

(a) Regression on calibration disks (thesis III.E, Fig. 15)
    :func:`fit_size_model` fits ``d = c0 + c1 X_p`` (the thesis's straight line; ``degree=2``
    adds a curvature term when the calibration disks span a wide range) by ordinary least squares
    to onsets measured on disks of known diameter.  :class:`SizeModel` keeps the coefficients,
    their covariance, the residual standard deviation, the onsets and diameters it came from and
    the design name; :func:`write_size_model` / :func:`read_size_model` store it as TOML (SI).
    :func:`diameter_from_regression` evaluates it with the prediction variance

        var(d) = g^T C g  +  (dd/dX)^2 sigma_X^2  +  s_intrinsic^2

    ``g = (1, X, X^2...)``, ``C`` the coefficient covariance, ``sigma_X`` the new onset's
    uncertainty, and ``s_intrinsic^2 = max(0, s_res^2 - mean((dd/dX_i)^2 sigma_i^2))`` the part
    of the calibration scatter the calibration onsets' own uncertainties do not explain (disk
    roundness, run-to-run differences; all of it when no onset sigmas were given).

(a') The same calibration disks on the model's curve, ``basis="model"``
    The straight line is the thesis's; the onset-vs-diameter curve is not straight (dd/dX runs from
    -2.0 mm/mm at 88 mm to -2.2 at 95 mm on the nylon design, and the hinge creep at the touch
    adds a trend of its own), so a line fitted on 90-94 mm misses the disks beyond them: on the
    default twin, 20 seeds, the line fitted on five seeds' 90-94 mm disks reads the other seeds'
    88 mm disks 0.11 mm small and the 95 mm ones 0.06 mm small on average.  ``basis="model"``
    fits ``d = D_m(a0 + a1 X_p)`` instead, ``D_m`` the model's inverse of (b) without any
    correction, by Gauss-Newton: the model gives the curve, the calibration disks an affine map
    of the reading onto the model's X - ``a0`` the reading's zero and the creep's mean share at
    the touch, ``a1`` the creep's trend with the disk (a relaxation offset that grows with the
    onset X scales the X axis).  The prediction variance is the formula above with ``g`` the
    gradient ``dD_m/dX (1, X)`` and ``dd/dX = a1 dD_m/dX``.  The size file then names the basis
    (format version 2) and the design, whose model reads it back.

    Figures (``python benchmarks/estimation_figures.py``, 20 seeds; fitted on 90-94 mm of the
    first 5 seeds, read on 88 / 95 mm and the other seeds): the line 0.031 mm median (worst
    0.163 mm), 78 % within its stated 2 sigma; on the model's curve 0.018 mm (worst 0.069 mm),
    95 %.  Stress twin: 0.041 (0.228) mm against 0.024 (0.118) mm.  The model's inverse (b)
    with the relaxation correction: 0.035 (0.124) mm on 90-94 mm, 0.045 (0.125) mm on 88 / 95 mm,
    96 % within 2 sigma; its worst cases are the relaxation fit's (``sensgrip.estimation.relaxation``,
    module notes: up to 65 um of X, 0.12 mm of diameter) and the disk's placement (below).

(a'') Both fingers' touches as the predictor, ``predictor="finger_mean"``
    A disk placed off the centre line makes one finger touch earlier and the other later, by
    nearly the same slider travel (the fingers are mirror images); the mean of the two touches -
    the start and the end of transition region I on the clamping path - hardly moves with the
    placement, while the first touch moves ~3 um of diameter per um.  The print asymmetry that
    makes the second finger lag (the twin's 0.78 mm) is a property of the rig, the same on every
    calibration disk, so the regression's intercept absorbs it: the model's inverse (b) cannot use
    the mean (it would need that asymmetry), the regression can.  Fitted on the means
    (``SizeModel.onset_x`` then holds the means), on either basis.  A log whose second touch is
    not detected (none of the benchmark's; before the pose detector stopped counting the first
    kink as ripple around the second, 18 of 115 small-disk logs) is read on its first touch plus
    half the lag the calibration disks showed there (a line in the first touch, ``finger_lag``),
    with that line's scatter in the sigma (``finger_lag_std``): the placement error is then
    back, and stated (on those 18 logs: 0.012 mm median, worst 0.057 mm).
    Figures (``python benchmarks/estimation_figures.py``, 20 seeds, fitted on 90-94 mm of the
    first 5 seeds, read on 88 / 95 mm and the other seeds): on the model's curve 0.006 mm median
    (worst 0.051 mm), 100 % within 2 sigma, every one of the 115 logs with both touches; on the
    calibration disks 0.005 (0.018) mm.  The line on the means extrapolates no better than the
    thesis's line: 0.019 (0.154) mm.  Stress twin, model's curve: 0.010 (0.112) mm.  The size file names the predictor
    and the lag line (format version 3).
    Outside the calibration disks the mean extrapolates worse than the first touch: the rig's finger lag
    does not follow the fitted curve there.  Fitted on 90-94 mm, it reads the 85 mm disks (their mean
    2.6 mm beyond the calibration's) 0.13 mm small, 55-60 % within 2 sigma, the first touch 0.02-0.05 mm
    small (``python benchmarks/size_extrapolation.py``, seeds 0-19 and 20-39, once the second touch was
    found on every 85 mm grasp); :meth:`SizeModel.beyond_calibration` says how far a reading lies
    outside, and ``analyze`` notes it.

(a''') The frame of the touches, ``frame="relaxed"``
    Where the fingers are at a given X depends on the printed hinges' creep at that moment, and the creep
    on how the gripper got there: the same disk is touched 0.02-0.07 mm of X later on Experiment 2's
    second closing (0.3 rad/s) than by a grasp controller closing from rest at 2 mm/s, and the free
    path's relaxation fit (``analyze`` with the design, :mod:`sensgrip.estimation.relaxation`) accounts
    for nearly all of it.  The model's inverse (b) removes that offset; a regression on the readings
    (``frame="reading"``, the thesis's) carries its calibration protocol's creep into every log it reads.
    ``frame="relaxed"`` fits and reads each touch less the relaxation offset there
    (:func:`sensgrip.estimation.analyze.relaxed_touches`: the first at its sample, the second finger's
    where the pass reaches it, each with sqrt(2) times the offset's sigma so that their mean carries the
    shared fit's error once); ``analyze`` then needs the design, and the streaming monitor, which has no
    relaxation fit, refuses it.  The size file names the frame (format version 4).
    Figures (``python benchmarks/size_protocol.py [--first-seed 20]``, model's curve, fitted on 90-94 mm
    of 5 rigs with one protocol, read on 20 rigs x 88-95 mm with the other; median (worst), within 2
    sigma; seeds 0-19 / 20-39): both fingers' touches fitted on Experiment 2, read on controller grasps,
    in the reading frame +0.085 / +0.087 mm biased, 0.085 (0.134) / 0.087 (0.136) mm, 11 / 14 %; relaxed
    +0.004 / -0.022 mm, 0.035 (0.220) / 0.034 (0.165) mm, 99 / 98 %.  Fitted on grasps, read on
    Experiment 2: 0.080 (0.178) / 0.085 (0.179) mm, 2 / 0 %, against 0.016 (0.059) / 0.020 (0.088) mm,
    100 / 99 %.  The price is the relaxation fit's sigma and error: a controller grasp's log has one free
    closing to fit it on, and its stated sigma is ~0.1 mm of diameter (the model's inverse on those
    logs: 0.028 (0.218) / 0.025 (0.171) mm at ~0.095 mm).  Calibrated with the protocol it reads, the
    reading frame is the sharper: 0.006 (0.048) / 0.005 (0.038) mm on Experiment 2, 0.016 (0.094) /
    0.013 (0.051) mm on grasps.  So: calibrate on grasps made as the objects will be; where that cannot
    be, the relaxed frame.

What neither method removes (measured, ``benchmarks/diameter_errors.py``, default twin)
    Each run's first touch moves with the disk's lateral placement (the twin: 10 um standard
    deviation, about 3 um of diameter per um of placement, ~30 um rms of diameter): a placed disk
    makes one finger touch earlier and the other later, and the second finger's touch also
    carries the unknown print asymmetry, so the model's inverse of one run cannot tell the
    placement from the size (the regression on both touches can, (a'')).  With the placement
    switched off the model's inverse at the true touch is within ~6 um (median) of the
    effective diameter.  A rig's encoder may add a
    run-to-run zero (the stress twin of ``benchmarks/estimation_figures.py``: 10 um, ~21 um of
    diameter), which the regression cannot see either.  The issue's 0.02 mm per run is then out
    of reach on this twin for the worst runs by either method; the stated sigma carries these
    terms (``X_ZERO_REPEATABILITY`` for the model; the calibration scatter, ``intrinsic_std``,
    for the regression).

(b) Inverse of the kinetostatic model, no calibration disks
    :func:`diameter_from_model` finds d such that the model's first proximal touch on a rigid
    centred disk, found exactly by :class:`sensgrip.mechanics.GripperModel` (its touch event is
    located by Newton on X between grid points), equals the detected onset.  The onset-vs-diameter
    curve is tabulated once per model (cached, :data:`ONSET_TABLE_POINTS` diameters across
    :func:`sensgrip.mechanics.graspable_diameters`), inverted by monotone cubic interpolation,
    then refined by secant steps on exact solves until the model's onset matches to
    :data:`ONSET_MATCH_TOL`.  The uncertainty is ``|dd/dX| sqrt(sigma_X^2 + model_sigma_x^2)``,
    ``model_sigma_x`` by default the run-to-run spread of the first touch (:data:`X_ZERO_REPEATABILITY`).

(c) The full-contact (distal) onset, ``contact="distal"``
    :func:`model_onset` and :func:`diameter_from_model` take the contact whose first touch they
    read: the distal phalanx's touch (the full-contact onset, the lock) moves about half as much
    with the diameter as the proximal one (dd/dX -0.85 mm/mm at 88.5 mm to -1.18 at 95 mm on the
    nylon design, against -2.0 to -2.2), so an error of the onset costs half the diameter; and once
    the proximal phalanx rests on the disk the distal motion is kinematic in X, so the hinge creep
    moves the lock much less than the free path (the twin weights it 0.15; the full-contact branch
    measures the weight, :func:`sensgrip.estimation.contact_forces.fit_full_contact_branch`).  The
    disk's lateral placement moves the first lock by 0.36-0.64 um of X per um (88-94 mm, the model,
    a placed rigid disk) against 1.35 um per um for the first proximal touch.  The price is the
    disk's compliance: the proximal phalanx is pressed into the disk before the distal one arrives,
    and on the twin's disk (3e4 N/m against 1.2x hinges, 2.5e4 N/m against the model's) that makes
    the distal touch 5 um (95 mm) to 32 um (88.5 mm) of X earlier than on a rigid disk, so the
    inverse takes the disk's ``contact_stiffness`` (the branch fit measures it) and locates the
    touch on the compliant disk (Brent on the distal gap).  Its range starts at the disk the distal
    phalanx reaches at the end of the stroke (:func:`onset_range`: 87.9 mm on nylon), and on the
    twin the thesis's 1.4 A peak current reaches the lock only from 91-92 mm up.
    :func:`sensgrip.estimation.analyze.analyze` reports it when the grasp locks (the proximal
    onset otherwise).  :func:`combined_diameter` joins two estimates by their inverse-variance
    mean with their covariance; for the proximal and the distal ones (both carry the reading's zero
    and the same relaxation fit) it was measured and adds nothing: the proximal sigma is ~2.7x the
    distal one's and its error positively correlated with it, so its weight is near zero.
    Figures (``python benchmarks/diameter_full_contact.py``, default twin, 88-95 mm, the 80 of 160
    logs per 20 seeds that lock, all 92-95 mm; seeds 0-19 / 20-39): the distal onset 0.0076
    (worst 0.026) / 0.0064 (0.034) mm, 100 % within 2 sigma, 98 / 96 % within 0.02 mm; the proximal
    onset on the same logs 0.032 (0.124) / 0.032 (0.116) mm; combined 0.0079 (0.026) / 0.0069 (0.038)
    mm.  What is left of the distal onset's error (seeds 0-19, um of diameter, median (worst)):
    the placement and the model 7.3 (26), the onset 2.9 (14), the relaxation term 2.6 (8), the
    reading 1.0 (7), the disk stiffness 0.2 (1.5).  In ``python benchmarks/estimation_figures.py``
    (20 seeds; the full-contact onset where the grasp locks, the proximal one elsewhere; stop 30,
    seeds 0-19, with the relaxation fit fitting F̂'s shared errors): 0.009 (worst 0.074) mm on
    90-94 mm and 0.015 (0.137) mm on 85 / 88 / 95 mm, against 0.018 (0.074) and 0.029 (0.137) mm by
    the proximal onset alone; 0.007 (0.023) mm on the 79 of 160 logs that lock; 99 % within the
    stated 2 sigma.  The worst cases left are the disks that do not lock (85-91 mm), read on the
    proximal onset (their placement, and at 85 mm a first touch located 12-40 um late).

Which onset, which finger
    Both methods take the *first* proximal touch on the clamping path: the first finger to touch
    is the first change the drive stiffness shows.  With a symmetric model both fingers touch
    together; a print tolerance that makes one finger touch later (the twin's left finger, 0.78
    mm later) does not move the first touch, which is the finger that matches the nominal model.

What lies between the model's onset and a measured X (documented model terms)
    * Uniform hinge-stiffness scaling (the twin's x1.2) multiplies every spring torque: the free
      closing path, hence the onset, does not move (tested).
    * Wire stretch: the encoder sits on the stage, the gripper slider is behind the coupling wire
      (1.9e6 N/m); the onset force of 0.2-1.1 N stretches it 0.1-0.6 um, below one encoder count,
      and is neglected (its effect on d is below 1.1 um).
    * Disk compliance and roundness: the onset of a compliant disk is at zero penetration, so its
      stiffness does not move the onset; an out-of-round disk is seen as its effective diameter,
      which is what the estimate is compared with.
    * Hinge creep (relaxation of the printed hinges) shifts the free closing path by an offset
      that depends on the history of X (on the twin 0.02-0.3 mm at a clamping touch, 0.04-0.6 mm
      of diameter); the kinetostatic model knows nothing of it.  Remove it before the inverse:
      :func:`sensgrip.estimation.hysteresis.fit_relaxation` fits the relaxation to the clamping
      and releasing onsets of several grasps (no diameters needed) and
      ``RelaxationFit.corrected_onset`` gives the onset without it, with its uncertainty;
      ``sensgrip analyze --design`` removes the offset that
      :func:`sensgrip.estimation.relaxation.fit_free_relaxation` fits on the log's own free path,
      and :func:`sensgrip.estimation.relaxation.offset_from_onset_shift` reads it from the log's
      clamp/release shift once the relaxation time is known (its notes: one grasp log does not
      fix tau).  The regression absorbs only the part common to the calibration disks.
    * The run-to-run zero of the reading enters the model's inverse in full (the onset is
      absolute in X): ``model_sigma_x`` defaults to its III.A size.
"""

from __future__ import annotations

import math
import os
import tomllib
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from sensgrip.design.loader import load_design
from sensgrip.design.model import PhalanxRole
from sensgrip.errors import ConvergenceError, InputError, ObjectSizeError, SolverError
from sensgrip.estimation.pose import Path as TravelPath, Pose, PoseResult
from sensgrip.io._atomic import write_text_atomic
from sensgrip.mechanics import Disk, GripperModel, graspable_diameters
from sensgrip.units import MM
from sensgrip.validation import (
    as_signal,
    require_choice,
    require_finite,
    require_integer,
    require_non_negative,
    require_positive,
    readonly,
)

__all__ = [
    "EXTRAPOLATION_SIGMAS",
    "DIAMETER_CONTACTS",
    "DIAMETER_METHODS",
    "SIZE_BASES",
    "SIZE_PREDICTORS",
    "SIZE_FRAMES",
    "ONSET_CONTACTS",
    "ONSET_MATCH_TOL",
    "ONSET_TABLE_POINTS",
    "SIZE_FILE_KIND",
    "X_ZERO_REPEATABILITY",
    "DiameterEstimate",
    "SizeModel",
    "combined_diameter",
    "diameter_from_model",
    "diameter_from_regression",
    "extrapolation_note",
    "fit_size_model",
    "model_onset",
    "onset_range",
    "read_size_model",
    "regression_touches",
    "size_model_summary",
    "write_size_model",
]

#: names of the two diameter methods
DIAMETER_METHODS = ("regression", "model")
#: what a model diameter's ``contact`` may name: one onset, or both combined (module notes (c))
DIAMETER_CONTACTS = ("proximal", "distal", "proximal+distal")
#: diameters tabulated across the graspable range for the model inverse (cubic interpolation
#: between them is within ~1 um of the exact inverse; the exact refinement removes the rest)
ONSET_TABLE_POINTS = 33
#: the model's onset at the returned diameter matches the detected one to this [m] (1e-4 of the
#: 1 um encoder count: far below every other term)
ONSET_MATCH_TOL = 1e-10
#: 1-sigma run-to-run spread of the first touch in slider travel [m]: III.A, the 14 repetitions
#: spread by at most +-0.018 mm where the proximal phalanx makes contact, and the expected half-range
#: of 14 normal draws is 1.70 sigma, so sigma = 10.6 um.  The model's onset is absolute in X, so what
#: moves a run's touch (the disk's placement, a reading zero) enters the diameter in full and the
#: drive cannot see it (module notes); on the default twin the placement alone moves the touch by
#: ~14 um rms (benchmarks/diameter_errors.py).  The regression's calibration runs hold their own
#: and its scatter already includes it.
X_ZERO_REPEATABILITY = 0.018 * MM / 1.70
#: ``kind`` entry of a size file
SIZE_FILE_KIND = "sensgrip-size-model"
#: version of the size file format: 1 for the polynomial basis (no ``basis`` entry), 2 names it
SIZE_FILE_VERSION = 1
#: the version a file with ``basis = "model"`` is written with (older readers refuse it)
SIZE_FILE_VERSION_BASIS = 2
#: regressors of the size regression: powers of X (the thesis's line), or the model's inverse (module notes (a'))
SIZE_BASES = ("polynomial", "model")
#: what the regression reads (module notes (a), (a'')): the first proximal touch, or the mean of
#: both fingers' proximal touches
SIZE_PREDICTORS = ("first_onset", "finger_mean")
#: how far beyond the model's onsets (the range's edges) a reading is still inverted, in its own
#: 1-sigma (the onset's and the model's, in quadrature) [-]: a disk at the edge of the graspable range
#: (96.4 mm on the nylon design touches at +0.02 mm) is read up to ~0.05 mm beyond it, where the model
#: has no solution (the open gripper at X = 0 overlaps a larger disk); the inverse is then extended
#: linearly from its end (``DiameterEstimate.beyond_range``), and refused beyond this many sigmas
EXTRAPOLATION_SIGMAS = 3.0
#: size file version that names the predictor and the finger-lag line (finger_mean)
SIZE_FILE_VERSION_PREDICTOR = 3
#: size file version that names the frame the touches are read in (``frame = "relaxed"``)
SIZE_FILE_VERSION_FRAME = 4
#: the frame of the touches a size model reads (module notes (a''')): the encoder's reading at each touch
#: (the thesis's), or that reading less the hinges' relaxation offset the free path's fit gives there
#: (``analyze`` with the design; the model inverse's own correction)
SIZE_FRAMES = ("reading", "relaxed")
#: the contacts whose first onset the model's inverse reads (module notes (b), (c))
ONSET_CONTACTS = (PhalanxRole.PROXIMAL, PhalanxRole.DISTAL)
#: bisections for the smallest disk the distal phalanx reaches within the stroke (2^-40 of the
#: graspable range: far below a micrometre)
_REACH_BISECTIONS = 40
#: slider grid points of one exact onset solve (the touch is located exactly between them)
_ONSET_GRID = 21
#: inset of the tabulated diameters from the graspable limits [m]: at the limits the touch falls
#: on the ends of the stroke, where the sweep has no interval to locate it in
_RANGE_INSET = 1e-6


# -- results ----------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class DiameterEstimate:
    """An object diameter with its 1-sigma uncertainty.

    Attributes
    ----------
    diameter : float or None
        Diameter [m]; None when no onset was detected.
    uncertainty : float or None
        1-sigma uncertainty [m]; None with ``diameter``.
    method : str
        ``"regression"`` or ``"model"``.
    sensitivity : float or None
        dd/dX at the onset [m/m] (negative: a later touch is a smaller disk).
    onset_x : float or None
        The onset the estimate came from [m].
    contact : str or None
        The model's inverse: the contact whose onset it read (``"proximal"``, ``"distal"``, or
        ``"proximal+distal"`` for a combination of both); None for the regression.
    beyond_range : float
        The model's inverse: how far the onset lay beyond the model's onsets [m] (0 inside them);
        the diameter is then the inverse extended linearly from its end (:data:`EXTRAPOLATION_SIGMAS`).
    beyond_calibration : float
        The regression: how far its reading lay outside the calibration disks' readings [m]
        (:meth:`SizeModel.beyond_calibration`), counted only when that is more than the reading's own
        1-sigma (a reading at the calibration's edge is no extrapolation); 0 otherwise and for the
        model.  Above 0 the regression extrapolates, and ``uncertainty`` does not hold how the curve
        bends there.
    """

    diameter: float | None
    uncertainty: float | None
    method: str
    sensitivity: float | None = None
    onset_x: float | None = None
    contact: str | None = None
    beyond_range: float = 0.0
    beyond_calibration: float = 0.0

    def __post_init__(self) -> None:
        owner = "DiameterEstimate"
        require_choice(owner, "method", self.method, DIAMETER_METHODS)
        if (self.diameter is None) != (self.uncertainty is None):
            raise InputError(f"{owner}: diameter and uncertainty must both be set or both be None, got "
                             f"{self.diameter!r} and {self.uncertainty!r}")
        if self.diameter is not None:
            object.__setattr__(self, "diameter", require_finite(owner, "diameter", self.diameter, "m"))
            object.__setattr__(self, "uncertainty",
                               require_non_negative(owner, "uncertainty", self.uncertainty, "m"))
        if self.contact is not None:
            require_choice(owner, "contact", self.contact, DIAMETER_CONTACTS)
        if self.contact is not None and self.method != "model":
            raise InputError(f"{owner}: contact names the onset of the model's inverse; a {self.method} estimate has "
                             f"none, got contact={self.contact!r}")
        for name in ("beyond_range", "beyond_calibration"):
            object.__setattr__(self, name, require_non_negative(owner, name, getattr(self, name), "m"))
        if self.beyond_calibration > 0.0 and self.method != "regression":
            raise InputError(f"{owner}: beyond_calibration is the regression's distance beyond its calibration disks; "
                             f"a {self.method} estimate has none, got {self.beyond_calibration!r}")
        for name in ("sensitivity", "onset_x"):
            value = getattr(self, name)
            if value is not None:
                unit = "m/m" if name == "sensitivity" else "m"
                object.__setattr__(self, name, require_finite(owner, name, value, unit))

    @property
    def label(self) -> str:
        """The method and, for the model, the onset(s) it read: ``"regression"``, ``"model:proximal"``,
        ``"model:distal"`` or ``"model:proximal+distal"``."""
        return self.method if self.contact is None else f"{self.method}:{self.contact}"

    @classmethod
    def not_detected(cls, method: str) -> "DiameterEstimate":
        """The estimate of a grasp without a detected proximal onset: no number."""
        return cls(None, None, method)


@dataclass(frozen=True, slots=True)
class SizeModel:
    """Regression of the diameter on the proximal onset X (thesis III.E, Fig. 15).

    ``d = sum_k coefficients[k] X^k``.

    Attributes
    ----------
    coefficients : (degree + 1,) array
        Polynomial coefficients, constant first [m, 1, 1/m, ...].
    covariance : (degree + 1, degree + 1) array
        Their covariance (units of the products).
    residual_std : float
        Standard deviation of the fit residuals, ``sqrt(SSR / (n - degree - 1))`` [m].
    intrinsic_std : float
        The part of ``residual_std`` not explained by the onsets' own uncertainties [m]
        (module notes).
    onset_x, diameters : (n,) arrays
        The calibration onsets and diameters [m].
    onset_sigma : (n,) array
        1-sigma of the calibration onsets [m] (zeros when not given).
    design : str
        Name of the gripper design the onsets were measured on ("" when not stated).
    source : str
        Where the data came from (log names, a command line).
    basis : str
        ``"polynomial"`` (``d = sum_k c_k X^k``) or ``"model"`` (``d = D_m(a0 + a1 X)``, module
        notes (a'); two coefficients [m, -]).
    gripper : GripperModel or None
        The design's model, needed by the ``"model"`` basis (not compared, not stored in the file).
    predictor : str
        ``"first_onset"`` (the thesis's: ``onset_x`` are first touches) or ``"finger_mean"``
        (``onset_x`` are the means of both fingers' touches, module notes (a'')).
    finger_lag : tuple of float or None
        ``finger_mean`` only: the second finger's lag behind the first, ``l0 + l1 X_first``, on
        the calibration disks (l0 [m], l1 [-]); what a log without a second touch is read with.
    finger_lag_std : float
        ``finger_mean`` only: the residual standard deviation of that line [m].
    frame : str
        ``"reading"`` (the touches as the encoder read them, the thesis's) or ``"relaxed"`` (each
        touch less the hinges' relaxation offset there, :func:`sensgrip.estimation.analyze.analyze`
        with the design; module notes (a''')).  ``onset_x`` and the finger-lag line are in that frame.
    """

    coefficients: np.ndarray
    covariance: np.ndarray
    residual_std: float
    intrinsic_std: float
    onset_x: np.ndarray
    diameters: np.ndarray
    onset_sigma: np.ndarray
    design: str = ""
    source: str = ""
    basis: str = "polynomial"
    gripper: GripperModel | None = field(default=None, compare=False, repr=False)
    predictor: str = "first_onset"
    finger_lag: tuple[float, float] | None = None
    finger_lag_std: float = 0.0
    frame: str = "reading"

    def __post_init__(self) -> None:
        owner = "SizeModel"
        require_choice(owner, "predictor", self.predictor, SIZE_PREDICTORS)
        require_choice(owner, "frame", self.frame, SIZE_FRAMES)
        if self.predictor == "finger_mean":
            lag = self.finger_lag
            if (not isinstance(lag, (tuple, list)) or len(lag) != 2
                    or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in lag)):
                raise InputError(f"{owner}: predictor 'finger_mean' needs finger_lag, two finite numbers (l0 [m], "
                                 f"l1 [-]), got {lag!r}")
            object.__setattr__(self, "finger_lag", (float(lag[0]), float(lag[1])))
            object.__setattr__(self, "finger_lag_std",
                               require_non_negative(owner, "finger_lag_std", self.finger_lag_std, "m"))
        elif self.finger_lag is not None or self.finger_lag_std != 0.0:
            raise InputError(f"{owner}: finger_lag and finger_lag_std belong to predictor 'finger_mean', got "
                             f"predictor {self.predictor!r} with finger_lag {self.finger_lag!r}")
        coef = np.asarray(self.coefficients, dtype=float)
        if coef.ndim != 1 or not 2 <= coef.size <= 3 or not np.all(np.isfinite(coef)):
            raise InputError(f"{owner}: coefficients must be 2 or 3 finite numbers (degree 1 or 2), "
                             f"got {self.coefficients!r}")
        cov = np.asarray(self.covariance, dtype=float)
        if cov.shape != (coef.size, coef.size) or not np.all(np.isfinite(cov)):
            raise InputError(f"{owner}: covariance must be a finite {coef.size}x{coef.size} matrix, "
                             f"got shape {cov.shape}")
        if not np.allclose(cov, cov.T, rtol=1e-9, atol=0.0) or np.any(np.diag(cov) < 0):
            raise InputError(f"{owner}: covariance must be symmetric with a non-negative diagonal, "
                             f"got {cov.tolist()!r}")
        x = as_signal(owner, "onset_x", self.onset_x, "m", min_samples=coef.size + 1)
        d = as_signal(owner, "diameters", self.diameters, "m", min_samples=coef.size + 1)
        s = as_signal(owner, "onset_sigma", self.onset_sigma, "m", min_samples=coef.size + 1)
        if not (x.size == d.size == s.size):
            raise InputError(f"{owner}: onset_x, diameters and onset_sigma must have one value per disk, got "
                             f"{x.size}, {d.size} and {s.size}")
        if np.any(d <= 0) or np.any(s < 0):
            raise InputError(f"{owner}: diameters must be positive and onset_sigma non-negative [m]")
        object.__setattr__(self, "coefficients", readonly(coef))
        object.__setattr__(self, "covariance", readonly(cov))
        object.__setattr__(self, "onset_x", readonly(x))
        object.__setattr__(self, "diameters", readonly(d))
        object.__setattr__(self, "onset_sigma", readonly(s))
        object.__setattr__(self, "residual_std", require_non_negative(owner, "residual_std", self.residual_std, "m"))
        object.__setattr__(self, "intrinsic_std", require_non_negative(owner, "intrinsic_std", self.intrinsic_std, "m"))
        for name in ("design", "source"):
            if not isinstance(getattr(self, name), str):
                raise InputError(f"{owner}: {name} must be a string, got {getattr(self, name)!r}")
        require_choice(owner, "basis", self.basis, SIZE_BASES)
        if self.basis == "model":
            if coef.size != 2:
                raise InputError(f"{owner}: the model basis has two coefficients (a0 [m], a1 [-]), got {coef.size}")
            if not isinstance(self.gripper, GripperModel):
                raise InputError(f"{owner}: the model basis needs the design's GripperModel (gripper), got "
                                 f"{type(self.gripper).__name__}")

    @property
    def degree(self) -> int:
        """Polynomial degree (1: the thesis's straight line; 1 in D_m for the model basis)."""
        return self.coefficients.size - 1

    def _mapped(self, onset_x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model basis: ``(D_m(a0 + a1 X), dD_m/dX there)`` per onset [m], [m/m]."""
        a0, a1 = (float(v) for v in self.coefficients)
        est = [diameter_from_model(a0 + a1 * float(v), 0.0, self.gripper) for v in onset_x.ravel()]
        return (np.array([e.diameter for e in est]).reshape(onset_x.shape),
                np.array([e.sensitivity for e in est]).reshape(onset_x.shape))

    def gradient(self, onset_x: float) -> np.ndarray:
        """d(diameter)/d(coefficients) at one onset: the powers of X, or ``dD_m/dX (1, X)`` [m^k]."""
        x = float(onset_x)
        if self.basis == "polynomial":
            return x ** np.arange(self.coefficients.size)
        _, sens = self._mapped(np.array([x]))
        return float(sens[0]) * np.array([1.0, x])

    def predict(self, onset_x: float | np.ndarray) -> np.ndarray:
        """Diameter at onset(s) ``onset_x`` [m], without uncertainty."""
        x = np.asarray(onset_x, dtype=float)
        if self.basis == "polynomial":
            return np.polynomial.polynomial.polyval(x, self.coefficients)
        return self._mapped(x)[0]

    def slope(self, onset_x: float | np.ndarray) -> np.ndarray:
        """dd/dX at ``onset_x`` [m/m]."""
        x = np.asarray(onset_x, dtype=float)
        if self.basis == "polynomial":
            return np.polynomial.polynomial.polyval(x, np.polynomial.polynomial.polyder(self.coefficients))
        return self._mapped(x)[1] * float(self.coefficients[1])

    def beyond_calibration(self, reading: float) -> float:
        """How far ``reading`` (what the regression reads: an onset, or the touches' mean for
        ``finger_mean``) lies outside the calibration disks' readings [m]; 0 inside them.

        Outside, the regression extrapolates, and its sigma holds the fit's covariance only, not how
        the onset-diameter curve bends where no disk was measured (``python
        benchmarks/size_extrapolation.py``: a finger-mean fit on 90-94 mm reads the 85 mm disks, 2.6 mm
        of reading beyond it, 0.13 mm small, and the 88 mm ones, 1.0 mm beyond, 0.02 mm small).
        """
        x = require_finite("SizeModel.beyond_calibration", "reading", reading, "m")
        return max(float(self.onset_x.min()) - x, x - float(self.onset_x.max()), 0.0)

    def reading(self, first: tuple[float, float] | None, second: tuple[float, float] | None
                ) -> tuple[float | None, float | None, bool]:
        """What the regression reads in one log, from its touches (:func:`regression_touches`).

        Parameters
        ----------
        first, second : (float, float) or None
            The first and the second finger's proximal touch on the clamping path and their
            1-sigma [m]; None when not detected.

        Returns
        -------
        (x, sigma, from_lag)
            The predictor's value and 1-sigma [m] (None, None without a first touch), and whether
            a ``finger_mean`` model read the first touch plus half its lag line (no second touch).
        """
        if first is None:
            return None, None, False
        x1, s1 = first
        if self.predictor == "first_onset":
            return x1, s1, False
        if second is not None:
            x2, s2 = second
            return 0.5 * (x1 + x2), 0.5 * math.hypot(s1, s2), False
        l0, l1 = self.finger_lag
        return (x1 + 0.5 * (l0 + l1 * x1), math.hypot((1.0 + 0.5 * l1) * s1, 0.5 * self.finger_lag_std), True)


def regression_touches(pose: PoseResult) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """The first and the second finger's proximal touch on the clamping path, each (X, 1-sigma) [m].

    The first is the clamping half-contact onset; the second the end of transition region I on
    that path (None when either is not detected).
    """
    onset = pose.onset(Pose.HALF_CONTACT, TravelPath.CLAMPING)
    if onset is None:
        return None, None
    region = next((r for r in pose.transition_regions
                   if r.pose == Pose.HALF_CONTACT and r.path == TravelPath.CLAMPING), None)
    second = None if region is None or region.x_end <= onset.x else (region.x_end, region.end_uncertainty)
    return (onset.x, onset.uncertainty), second


# -- (a) regression ---------------------------------------------------------------------------------

def fit_size_model(onset_x: Sequence[float] | np.ndarray, diameters: Sequence[float] | np.ndarray,
                   onset_sigma: Sequence[float] | np.ndarray | None = None, *, degree: int = 1,
                   design: str = "", source: str = "", basis: str = "polynomial",
                   gripper: GripperModel | None = None, predictor: str = "first_onset",
                   second_x: Sequence[float] | np.ndarray | None = None,
                   second_sigma: Sequence[float] | np.ndarray | None = None, frame: str = "reading") -> SizeModel:
    """Fit the diameter as a polynomial of the proximal onset (thesis III.E, Fig. 15).

    Parameters
    ----------
    onset_x : array, shape (n,)
        Proximal onsets (the first finger's touches) measured on calibration disks [m] (several
        runs per disk are welcome).
    diameters : array, shape (n,)
        Their diameters [m].
    onset_sigma : array, shape (n,), or None
        1-sigma of each onset [m]; None when not known (then all scatter counts as intrinsic).
    degree : int
        1 (the thesis's straight line) or 2.
    design : str
        Name of the gripper design the onsets belong to (written into the size file).
    source : str
        Where the data came from.
    basis : str
        ``"polynomial"`` (default, the thesis's) or ``"model"``: ``d = D_m(a0 + a1 X)``, the
        model's inverse at an affine map of the onset (module notes (a'); ``degree`` must be 1).
    gripper : GripperModel, optional
        The design's model, required by ``basis="model"``.
    predictor : str
        ``"first_onset"`` (default, the thesis's) or ``"finger_mean"``: the regression on the
        mean of both fingers' touches (module notes (a'')), which needs ``second_x``.
    second_x, second_sigma : array, shape (n,), optional
        ``finger_mean`` only: the second finger's touch on each disk (the end of transition
        region I, :func:`regression_touches`) and its 1-sigma [m].
    frame : str
        The frame the touches are given in and the model reads (module notes (a''')):
        ``"reading"`` (default, the encoder's reading) or ``"relaxed"`` (the touches less the
        hinges' relaxation offset, :func:`sensgrip.estimation.analyze.relaxed_touches`).

    Returns
    -------
    SizeModel

    Raises
    ------
    InputError
        Fewer than ``degree + 2`` onsets (no residual to estimate the scatter from), fewer than
        ``degree + 1`` distinct onsets or diameters (the line is not determined), a fit whose
        diameter does not fall with the onset at every calibration onset (the diameters and the
        onsets in different orders, most often), or bad values.
    ObjectSizeError
        With ``basis="model"``: an onset outside the model's onsets over the graspable range.
    """
    owner = "fit_size_model"
    degree = require_integer(owner, "degree", degree, low=1, high=2)
    basis = require_choice(owner, "basis", basis, SIZE_BASES)
    if basis == "model":
        if degree != 1:
            raise InputError(f"{owner}: the model basis is d = D_m(a0 + a1 X) (two coefficients), got degree {degree}")
        if not isinstance(gripper, GripperModel):
            raise InputError(f"{owner}: basis 'model' needs the design's GripperModel (gripper), got "
                             f"{type(gripper).__name__}")
    x = as_signal(owner, "onset_x", onset_x, "m")
    d = as_signal(owner, "diameters", diameters, "m")
    if x.size != d.size:
        raise InputError(f"{owner}: onset_x and diameters must have one value per disk, got {x.size} and {d.size}")
    s = np.zeros_like(x) if onset_sigma is None else as_signal(owner, "onset_sigma", onset_sigma, "m")
    if s.size != x.size:
        raise InputError(f"{owner}: onset_sigma must have one value per onset, got {s.size} for {x.size} onsets")
    if np.any(d <= 0) or np.any(s < 0):
        raise InputError(f"{owner}: diameters must be positive and onset_sigma non-negative [m]")
    predictor = require_choice(owner, "predictor", predictor, SIZE_PREDICTORS)
    lag_line: tuple[float, float] | None = None
    lag_std = 0.0
    if predictor == "finger_mean":
        if second_x is None:
            raise InputError(f"{owner}: predictor 'finger_mean' needs second_x, the second finger's touch on each "
                             "disk [m]")
        x2 = as_signal(owner, "second_x", second_x, "m")
        s2 = np.zeros_like(x2) if second_sigma is None else as_signal(owner, "second_sigma", second_sigma, "m")
        if x2.size != x.size or s2.size != x.size:
            raise InputError(f"{owner}: second_x and second_sigma must have one value per onset ({x.size}), got "
                             f"{x2.size} and {s2.size}")
        if np.any(x2 <= x) or np.any(s2 < 0):
            k = int(np.flatnonzero((x2 <= x) | (s2 < 0))[0])
            raise InputError(f"{owner}: the second finger's touch must come after the first one, with a "
                             f"non-negative sigma; disk {k}: first {x[k]!r} m, second {x2[k]!r} m (sigma {s2[k]!r} m)")
        if x.size < 3 or np.unique(x).size < 2:
            raise InputError(f"{owner}: the finger-lag line needs at least 3 disks with 2 different first touches, "
                             f"got {x.size}")
        # the lag as a line in the first touch: what a log without a second touch is read with
        lag = x2 - x
        c1, c0 = np.polyfit(x, lag, 1)
        lag_line = (float(c0), float(c1))
        lag_std = math.sqrt(float(np.sum((lag - (c0 + c1 * x)) ** 2)) / (x.size - 2))
        # the regression's own variable: the mean of the two touches, and its sigma
        x, s = 0.5 * (x + x2), 0.5 * np.hypot(s, s2)
    elif second_x is not None or second_sigma is not None:
        raise InputError(f"{owner}: second_x and second_sigma belong to predictor 'finger_mean', got predictor "
                         f"{predictor!r}")
    need = degree + 2
    if x.size < need:
        raise InputError(f"{owner}: a degree-{degree} fit needs at least {need} onsets (one more than its "
                         f"{degree + 1} coefficients, to estimate the scatter), got {x.size}")
    for name, values in (("onset_x", x), ("diameters", d)):
        distinct = np.unique(values).size
        if distinct < degree + 1:
            raise InputError(f"{owner}: {name} holds {distinct} distinct value(s); a degree-{degree} fit needs at "
                             f"least {degree + 1} different disks")
    if basis == "model":
        coef, cov, s2, slope = _fit_model_map(x, d, gripper)
    else:
        # centre and scale X for the solve (millimetres of X around its mean), then map back
        x0, scale = float(np.mean(x)), MM
        a = np.vander((x - x0) / scale, degree + 1, increasing=True)
        coef_c, *_ = np.linalg.lstsq(a, d, rcond=None)
        residual = d - a @ coef_c
        dof = x.size - degree - 1
        s2 = float(residual @ residual) / dof
        cov_c = s2 * np.linalg.inv(a.T @ a)
        # map the coefficients of u = (x - x0)/scale back to powers of x: d = sum c_k u^k
        t = _shift_matrix(degree, x0, scale)
        coef = t @ coef_c
        cov = t @ cov_c @ t.T
        cov = 0.5 * (cov + cov.T)
        slope = np.polynomial.polynomial.polyval(x, np.polynomial.polynomial.polyder(coef))
    rising = np.flatnonzero(np.asarray(slope) >= 0.0)
    if rising.size:
        # a closing gripper touches a larger disk earlier (Fig. 15: -2 mm of diameter per mm of X on the
        # nylon design); a diameter that rises with the onset is no size model: most often the diameters
        # were given in another order than the onsets (the logs)
        k = int(rising[0])
        raise InputError(f"{owner}: the fitted diameter rises with the onset (dd/dX = {float(slope[k]):+.3g} m/m at "
                         f"X = {float(x[k]) / MM:.4g} mm): a closing gripper touches a larger disk earlier, so the "
                         "slope must be negative; are the diameters given in the order of the onsets (the logs)?")
    explained = float(np.mean((slope * s) ** 2))
    intrinsic = math.sqrt(max(0.0, s2 - explained))
    return SizeModel(coefficients=coef, covariance=cov, residual_std=math.sqrt(s2), intrinsic_std=intrinsic,
                     onset_x=x, diameters=d, onset_sigma=s, design=design, source=source, basis=basis,
                     gripper=gripper if basis == "model" else None, predictor=predictor,
                     finger_lag=lag_line, finger_lag_std=lag_std, frame=frame)


#: Gauss-Newton steps of the model-basis fit and the coefficient change that ends them [m of a0]
#: (D_m is smooth and nearly linear over a calibration's range: 2-4 steps reach 1 nm)
_MAP_ITER = 20
_MAP_TOL = 1e-10


def _fit_model_map(x: np.ndarray, d: np.ndarray, gripper: GripperModel
                   ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """``d = D_m(a0 + a1 X)`` by Gauss-Newton from (0, 1): coefficients, covariance, s^2, dd/dX per onset."""
    a = np.array([0.0, 1.0])
    xc = float(np.mean(x))  # the Jacobian in (a0 + a1 xc, a1) is well conditioned; mapped back below
    for _ in range(_MAP_ITER):
        est = [diameter_from_model(a[0] + a[1] * float(v), 0.0, gripper) for v in x]
        pred = np.array([e.diameter for e in est])
        sens = np.array([e.sensitivity for e in est])
        jac = sens[:, None] * np.column_stack([np.ones_like(x), x - xc])  # d pred / d(b0, a1), b0 = a0 + a1 xc
        step, *_ = np.linalg.lstsq(jac, d - pred, rcond=None)
        a = a + np.array([step[0] - step[1] * xc, step[1]])
        if abs(step[0]) < _MAP_TOL and abs(step[1]) * MM < _MAP_TOL:
            break
    else:
        raise ConvergenceError(f"fit_size_model: the model-basis fit did not settle in {_MAP_ITER} steps (last step "
                              f"{step[0]:.3g} m, {step[1]:.3g}): the onsets do not follow the design's curve")
    est = [diameter_from_model(a[0] + a[1] * float(v), 0.0, gripper) for v in x]
    residual = d - np.array([e.diameter for e in est])
    sens = np.array([e.sensitivity for e in est])
    s2 = float(residual @ residual) / (x.size - 2)
    jac = sens[:, None] * np.column_stack([np.ones_like(x), x])
    cov = s2 * np.linalg.inv(jac.T @ jac)
    return a, 0.5 * (cov + cov.T), s2, sens * a[1]


def _shift_matrix(degree: int, x0: float, scale: float) -> np.ndarray:
    """T with ``coef_x = T coef_u`` for ``u = (x - x0) / scale`` (binomial expansion)."""
    t = np.zeros((degree + 1, degree + 1))
    for k in range(degree + 1):  # u^k = sum_j C(k, j) x^j (-x0)^(k-j) / scale^k
        for j in range(k + 1):
            t[j, k] = math.comb(k, j) * (-x0) ** (k - j) / scale ** k
    return t


def diameter_from_regression(onset_x: float | None, onset_sigma: float | None, model: SizeModel, *,
                             second: tuple[float, float] | None = None) -> DiameterEstimate:
    """Diameter from a proximal onset by a fitted :class:`SizeModel` (module notes, (a), (a'')).

    Parameters
    ----------
    onset_x : float or None
        Detected proximal onset, the first finger's touch [m]; None (not detected) gives a
        :class:`DiameterEstimate` without a number.
    onset_sigma : float or None
        Its 1-sigma uncertainty [m].
    model : SizeModel
    second : (float, float), optional
        The second finger's touch and its 1-sigma [m] (:func:`regression_touches`), read by a
        ``finger_mean`` model; without it such a model reads the first touch through its lag
        line (:meth:`SizeModel.reading`).  A ``first_onset`` model ignores it.

    Returns
    -------
    DiameterEstimate
        Its ``onset_x`` is what the regression read (the touches' mean for ``finger_mean``), and its
        ``beyond_calibration`` how far that lay outside the calibration disks' readings, beyond its
        1-sigma.
    """
    owner = "diameter_from_regression"
    if not isinstance(model, SizeModel):
        raise InputError(f"{owner}: model must be a SizeModel (fit_size_model or read_size_model), got {model!r}")
    if onset_x is None:
        return DiameterEstimate.not_detected("regression")
    x1 = require_finite(owner, "onset_x", onset_x, "m")
    s1 = require_non_negative(owner, "onset_sigma", 0.0 if onset_sigma is None else onset_sigma, "m")
    if second is not None:
        if not isinstance(second, (tuple, list)) or len(second) != 2:
            raise InputError(f"{owner}: second must be (X, sigma) of the second finger's touch [m], got {second!r}")
        second = (require_finite(owner, "second[0]", second[0], "m"),
                  require_non_negative(owner, "second[1]", second[1], "m"))
    x, sx, _ = model.reading((x1, s1), second)
    g = model.gradient(x)
    slope = float(model.slope(x))
    var = float(g @ model.covariance @ g) + (slope * sx) ** 2 + model.intrinsic_std ** 2
    beyond = model.beyond_calibration(x)
    return DiameterEstimate(float(model.predict(x)), math.sqrt(max(var, 0.0)), "regression",
                            sensitivity=slope, onset_x=x, beyond_calibration=beyond if beyond > sx else 0.0)


def extrapolation_note(model: SizeModel, estimate: DiameterEstimate) -> str:
    """The note of a regression read outside its calibration disks, in words (one line, mm).

    Parameters
    ----------
    model : SizeModel
        The model that gave ``estimate``.
    estimate : DiameterEstimate
        From :func:`diameter_from_regression`, with ``beyond_calibration`` above 0.

    Returns
    -------
    str
    """
    if estimate.beyond_calibration <= 0.0 or estimate.onset_x is None:
        raise InputError(f"extrapolation_note: the estimate does not extrapolate (beyond_calibration = "
                         f"{estimate.beyond_calibration!r} m); there is nothing to note")
    what = "the touches' mean" if model.predictor == "finger_mean" else "the onset"
    return (f"the size model read {what} at {estimate.onset_x / MM:.3f} mm, {estimate.beyond_calibration / MM:.3f} "
            f"mm beyond its calibration disks' {model.onset_x.min() / MM:.3f} to {model.onset_x.max() / MM:.3f} mm: "
            "the regression extrapolates, and its sigma holds the fit's covariance, not how the curve bends where no "
            "disk was measured (fit-size with disks that span the objects, or --design for the model's inverse)")


# -- size file --------------------------------------------------------------------------------------

def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"size file: cannot write the non-finite number {v!r}")
    return repr(v)


def _file_version(model: SizeModel) -> int:
    """The size-file format version ``model`` is written in (the oldest that holds it)."""
    if model.frame != "reading":
        return SIZE_FILE_VERSION_FRAME
    if model.predictor == "finger_mean":
        return SIZE_FILE_VERSION_PREDICTOR
    return SIZE_FILE_VERSION if model.basis == "polynomial" else SIZE_FILE_VERSION_BASIS


def size_model_summary(model: SizeModel) -> dict[str, Any]:
    """What the size file of ``model`` holds (:func:`write_size_model`), as JSON-ready data (SI).

    The file's top-level entries under its own names (``coefficients``, ``covariance``,
    ``residual_std_m``, ``intrinsic_std_m``; ``finger_lag`` and ``finger_lag_std_m`` for the
    ``finger_mean`` predictor), with the units of the coefficients spelt out
    (``coefficient_units``: [m, 1] for the line or the model basis, [m, 1, 1/m] for degree 2; the
    covariance's entry (i, j) is in units i times j) and of the lag line (``finger_lag_units``).
    The file's ``[data]`` is ``disks``, one entry per calibration disk: ``diameter_m`` and the
    predictor value the fit was made on, ``predictor_x_m`` with its 1-sigma ``predictor_sigma_m``
    (the file's ``onset_x_m`` and ``onset_sigma_m``: the first touch, or the mean of both
    fingers' touches with ``finger_mean``).

    Parameters
    ----------
    model : SizeModel

    Returns
    -------
    dict
    """
    if not isinstance(model, SizeModel):
        raise InputError(f"size_model_summary: model must be a SizeModel, got {model!r}")
    units = ["m", "1", "1/m"][: model.coefficients.size]  # d [m] = sum c_k X^k, X [m]; the model basis: a0 [m], a1 [-]
    summary: dict[str, Any] = {
        "kind": SIZE_FILE_KIND,
        "version": _file_version(model),
        "basis": model.basis,
        "predictor": model.predictor,
        "frame": model.frame,
        "design": model.design,
        "source": model.source,
        "degree": model.degree,
        "coefficients": [float(v) for v in model.coefficients],
        "coefficient_units": units,
        "covariance": [[float(v) for v in row] for row in model.covariance],
        "residual_std_m": float(model.residual_std),
        "intrinsic_std_m": float(model.intrinsic_std),
    }
    if model.predictor == "finger_mean":
        summary.update(finger_lag=list(model.finger_lag), finger_lag_units=["m", "1"],
                       finger_lag_std_m=float(model.finger_lag_std))
    summary["disks"] = [{"diameter_m": float(d), "predictor_x_m": float(x), "predictor_sigma_m": float(s)}
                        for d, x, s in zip(model.diameters, model.onset_x, model.onset_sigma, strict=True)]
    return summary


def write_size_model(path: str | os.PathLike[str], model: SizeModel) -> None:
    """Write ``model`` as a TOML size file (SI units), whole or not at all.

    The file is written to a temporary file in the same folder and moved over ``path``
    (``os.replace``), so a reader never sees half a file.
    """
    if not isinstance(model, SizeModel):
        raise InputError(f"write_size_model: model must be a SizeModel, got {model!r}")
    finger = model.predictor == "finger_mean"
    version = _file_version(model)
    lines = [
        "# sensgrip size model: object diameter d [m] as a function of the proximal onset X [m]"
        + (" (X: the mean of both fingers' touches)" if finger else ""),
        ("# d = sum_k coefficients[k] * X^k  (thesis III.E, Fig. 15); all values SI" if model.basis == "polynomial"
         else "# d = D_m(coefficients[0] + coefficients[1] * X), D_m the design's model inverse; all values SI"),
        f"kind = {_toml_value(SIZE_FILE_KIND)}",
        f"version = {version}",
        *([] if version == SIZE_FILE_VERSION else [f"basis = {_toml_value(model.basis)}"]),
        *([] if version != SIZE_FILE_VERSION_FRAME else [
            "# the touches less the hinges' relaxation offset at each (analyze with the design reads them so)",
            f"frame = {_toml_value(model.frame)}"]),
        *([] if version < SIZE_FILE_VERSION_PREDICTOR else [f"predictor = {_toml_value(model.predictor)}"]),
        *([] if not finger else [
            "# the second finger's lag behind the first: l0 [m] + l1 [-] * X_first, and its scatter",
            f"finger_lag = {_toml_value(model.finger_lag)}",
            f"finger_lag_std_m = {_toml_value(model.finger_lag_std)}"]),
        f"design = {_toml_value(model.design)}",
        f"source = {_toml_value(model.source)}",
        f"degree = {model.degree}",
        f"coefficients = {_toml_value(model.coefficients)}",
        f"covariance = {_toml_value([list(row) for row in model.covariance])}",
        f"residual_std_m = {_toml_value(model.residual_std)}",
        f"intrinsic_std_m = {_toml_value(model.intrinsic_std)}",
        "",
        "[data]",
        f"onset_x_m = {_toml_value(model.onset_x)}",
        f"onset_sigma_m = {_toml_value(model.onset_sigma)}",
        f"diameter_m = {_toml_value(model.diameters)}",
        "",
    ]
    write_text_atomic(path, "\n".join(lines))


def read_size_model(path: str | os.PathLike[str], gripper: GripperModel | None = None) -> SizeModel:
    """Read and validate a size file written by :func:`write_size_model`.

    Parameters
    ----------
    path : path
    gripper : GripperModel, optional
        The design's model for a ``basis = "model"`` file; default the file's design loaded by
        name (:func:`sensgrip.design.loader.load_design`).

    Raises
    ------
    InputError
        Not TOML, not a size file, a missing or malformed entry (the message names the file and
        the entry), an inconsistent model, or a model-basis file whose design cannot be loaded.
    FileNotFoundError
        No such file.
    """
    name = os.fspath(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{name}: not a UTF-8 text (TOML) size file (byte {exc.start})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{name}: not a valid TOML size file ({exc})") from exc
    if raw.get("kind") != SIZE_FILE_KIND:
        raise InputError(f"{name}: not a sensgrip size file (kind must be {SIZE_FILE_KIND!r}, got {raw.get('kind')!r})")
    version = raw.get("version")
    versions = (SIZE_FILE_VERSION, SIZE_FILE_VERSION_BASIS, SIZE_FILE_VERSION_PREDICTOR, SIZE_FILE_VERSION_FRAME)
    if isinstance(version, bool) or version not in versions:
        raise InputError(f"{name}: size file version must be one of {', '.join(map(str, versions))}, got {version!r}")
    basis = raw.get("basis", "polynomial") if version != SIZE_FILE_VERSION else "polynomial"
    if version != SIZE_FILE_VERSION and "basis" not in raw:
        raise InputError(f"{name}: size file lacks the entry basis (version {version} names it)")
    predictor = raw.get("predictor", "first_onset") if version >= SIZE_FILE_VERSION_PREDICTOR else "first_onset"
    for entry, since in (("predictor", SIZE_FILE_VERSION_PREDICTOR), ("frame", SIZE_FILE_VERSION_FRAME)):
        if version >= since and entry not in raw:
            raise InputError(f"{name}: size file lacks the entry {entry} (version {version} names it)")
    frame = raw.get("frame", "reading") if version >= SIZE_FILE_VERSION_FRAME else "reading"
    if basis == "model" and gripper is None:
        design_name = raw.get("design", "")
        try:
            gripper = GripperModel(load_design(design_name))
        except (InputError, OSError) as exc:
            raise InputError(f"{name}: the model-basis size file needs its design {design_name!r}, which does not "
                             f"load ({exc}); pass the design's model") from exc

    def get(table: dict[str, Any], key: str, where: str) -> Any:
        if key not in table:
            raise InputError(f"{name}: size file lacks the entry {where}{key}")
        return table[key]

    def array(table: dict[str, Any], key: str, where: str) -> np.ndarray:
        value = get(table, key, where)
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{name}: size file entry {where}{key} must be a rectangular array of numbers, "
                             f"got {value!r}") from None

    data = get(raw, "data", "")
    if not isinstance(data, dict):
        raise InputError(f"{name}: size file entry data must be a table, got {data!r}")
    lag = array(raw, "finger_lag", "") if predictor == "finger_mean" else None
    try:
        model = SizeModel(
            coefficients=array(raw, "coefficients", ""),
            covariance=array(raw, "covariance", ""),
            residual_std=get(raw, "residual_std_m", ""),
            intrinsic_std=get(raw, "intrinsic_std_m", ""),
            onset_x=array(data, "onset_x_m", "data."),
            diameters=array(data, "diameter_m", "data."),
            onset_sigma=array(data, "onset_sigma_m", "data."),
            design=get(raw, "design", ""),
            source=get(raw, "source", ""),
            basis=basis,
            gripper=gripper if basis == "model" else None,
            predictor=predictor,
            finger_lag=None if lag is None else (tuple(lag.tolist()) if lag.ndim == 1 else lag.tolist()),
            finger_lag_std=get(raw, "finger_lag_std_m", "") if lag is not None else 0.0,
            frame=frame,
        )
    except (TypeError, ValueError) as exc:  # InputError is a ValueError: prefix the file name
        raise InputError(f"{name}: bad size file: {exc}") from exc
    if model.degree != get(raw, "degree", ""):
        raise InputError(f"{name}: size file says degree = {raw['degree']!r} but holds {model.coefficients.size} "
                         "coefficients")
    return model


# -- (b) inverse of the kinetostatic model ----------------------------------------------------------

@dataclass(frozen=True, slots=True)
class _OnsetTable:
    """The model's first onset of one contact on a grid of diameters (both increasing in d)."""

    diameters: np.ndarray
    onsets: np.ndarray
    inverse: PchipInterpolator = field(repr=False)  # d as a function of X (X increasing)


_TABLES: "weakref.WeakKeyDictionary[GripperModel, dict[PhalanxRole, _OnsetTable]]" = weakref.WeakKeyDictionary()


def _role(owner: str, contact: PhalanxRole | str) -> PhalanxRole:
    require_choice(owner, "contact", str(contact), tuple(r.value for r in ONSET_CONTACTS))
    return PhalanxRole(str(contact))


def _first_touch(result: Any, role: PhalanxRole) -> float | None:
    touches = [e.x for e in result.events if e.contact == role and e.kind == "touch"]
    return float(min(touches)) if touches else None


def _distal_gap(gripper: GripperModel, disk: Disk, x: float) -> float:
    """Smallest distal gap of either finger at slider position ``x`` on the branch from X = 0 [m]."""
    result = gripper.sweep(np.linspace(0.0, x, _ONSET_GRID), disk)
    cols = [c.index for c in result.contacts if c.role == PhalanxRole.DISTAL]
    return float(np.min(result.gap[-1][:, cols]))


def model_onset(gripper: GripperModel, diameter: float, contact: PhalanxRole | str = PhalanxRole.PROXIMAL, *,
                contact_stiffness: float | None = None) -> float:
    """The model's first touch of ``contact`` on a centred disk of ``diameter`` [m].

    The first of either finger (the first change the drive sees).  On a rigid disk exact to the
    solver's event location (Newton on X between grid points).  With ``contact_stiffness`` the
    disk is compliant (eq 21 penalty law, :class:`sensgrip.mechanics.Disk`): the proximal phalanx
    is pressed into it before the distal one arrives, so the distal touch (gap zero) comes earlier
    than on the rigid disk - on the nylon design with 2.5e4 N/m by 5 um of X at 95 mm to 35 um at
    88 mm (module notes (c)); it is located by Brent's method on the distal gap at the end of a
    sweep from X = 0, bracketed by a coarse compliant sweep up to the rigid touch.  The proximal
    touch is at zero penetration before any contact, so the stiffness does not move it.

    Parameters
    ----------
    gripper : GripperModel
    diameter : float
        Disk diameter [m].
    contact : PhalanxRole or str
        ``"proximal"`` (the half-contact onset) or ``"distal"`` (the full-contact onset).
    contact_stiffness : float, optional
        The disk's contact stiffness against the model's hinges [N/m] (a measured stiffness on a
        gripper whose hinges are ``s`` times the model's enters as ``k / s``: the proximal force,
        hence the indentation, scales with the hinges); None for a rigid disk.

    Raises
    ------
    ObjectSizeError
        The disk's ``contact`` phalanx is not touched within the stroke (the disk is too small
        for it, or too large to be gripped).
    """
    owner = "model_onset"
    role = _role(owner, contact)
    if contact_stiffness is not None:
        contact_stiffness = require_positive(owner, "contact_stiffness", contact_stiffness, "N/m")
    stroke = gripper.design.slider.stroke
    rigid = _first_touch(gripper.sweep(np.linspace(0.0, stroke, _ONSET_GRID), Disk(float(diameter))), role)
    if rigid is None:
        raise ObjectSizeError(f"{owner}: the {role.value} phalanx of design {gripper.design.name!r} does not touch a "
                              f"{diameter / MM:.4g} mm disk within its stroke of {stroke / MM:.4g} mm")
    if contact_stiffness is None or role == PhalanxRole.PROXIMAL:
        return rigid
    disk = Disk(float(diameter), stiffness=contact_stiffness)
    coarse = gripper.sweep(np.linspace(0.0, rigid, _ONSET_GRID), disk)
    cols = [c.index for c in coarse.contacts if c.role == PhalanxRole.DISTAL]
    closed = np.flatnonzero(np.min(coarse.gap[:, :, cols], axis=(1, 2)) <= 0.0)
    if closed.size == 0 or closed[0] == 0:
        raise SolverError(f"{owner}: no distal touch of a {diameter / MM:.4g} mm disk of stiffness "
                          f"{contact_stiffness:.3g} N/m before the rigid disk's at X = {rigid / MM:.4g} mm")
    a, b = float(coarse.x[closed[0] - 1]), float(coarse.x[closed[0]])
    return float(brentq(lambda x: _distal_gap(gripper, disk, x), a, b, xtol=ONSET_MATCH_TOL))


def _reach_limit(gripper: GripperModel, role: PhalanxRole) -> float:
    """Smallest centred disk whose ``role`` phalanx is touched within the stroke [m], by bisection."""
    d_min, d_max = graspable_diameters(gripper)
    if role == PhalanxRole.PROXIMAL:
        return d_min  # the free gripper at the end of its stroke just touches it
    lo, hi = d_min, d_max - _RANGE_INSET  # lo: not touched; hi: touched
    for _ in range(_REACH_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _first_touch(gripper.sweep(np.linspace(0.0, gripper.design.slider.stroke, _ONSET_GRID), Disk(mid)),
                        role) is None:
            lo = mid
        else:
            hi = mid
    return hi


def onset_range(gripper: GripperModel, contact: PhalanxRole | str = PhalanxRole.PROXIMAL) -> tuple[float, float]:
    """Smallest and largest centred (rigid) disk whose ``contact`` onset the inverse reads [m].

    The proximal onset: :func:`sensgrip.mechanics.graspable_diameters`.  The distal one: from the
    disk whose distal phalanx is just touched at the end of the stroke (88 mm on the nylon design)
    to the largest graspable disk.
    """
    d = _onset_table(gripper, _role("onset_range", contact)).diameters
    return float(d[0]), float(d[-1])


def _onset_table(gripper: GripperModel, role: PhalanxRole = PhalanxRole.PROXIMAL) -> _OnsetTable:
    tables = _TABLES.setdefault(gripper, {})
    table = tables.get(role)
    if table is None:
        d_max = graspable_diameters(gripper)[1]
        d = np.linspace(_reach_limit(gripper, role) + _RANGE_INSET, d_max - _RANGE_INSET, ONSET_TABLE_POINTS)
        x = np.array([model_onset(gripper, di, role) for di in d])
        if not np.all(np.diff(x) < 0):
            raise ObjectSizeError(f"design {gripper.design.name!r}: the model's {role.value} onset does not fall "
                                  "monotonically with the diameter; the onset cannot be inverted")
        table = _OnsetTable(readonly(d), readonly(x), PchipInterpolator(x[::-1], d[::-1]))
        tables[role] = table
    return table


def diameter_from_model(onset_x: float | None, onset_sigma: float | None, gripper: GripperModel, *,
                        contact: PhalanxRole | str = PhalanxRole.PROXIMAL, contact_stiffness: float | None = None,
                        model_sigma_x: float = X_ZERO_REPEATABILITY, max_iter: int = 8) -> DiameterEstimate:
    """Diameter whose model onset equals the detected one (module notes, (b), (c)).

    Parameters
    ----------
    onset_x : float or None
        Detected first onset of ``contact`` on a clamping path [m] (slider position); None gives a
        :class:`DiameterEstimate` without a number.
    onset_sigma : float or None
        Its 1-sigma uncertainty [m].
    gripper : GripperModel
        The nominal model (the hinge-stiffness scale does not matter on a rigid disk: it does not
        move onsets).
    contact : PhalanxRole or str
        ``"proximal"`` (half-contact onset, the default) or ``"distal"`` (full-contact onset).
    contact_stiffness : float, optional
        The disk's contact stiffness against the model's hinges [N/m] (:func:`model_onset`);
        None for a rigid disk.  Moves only the distal onset.
    model_sigma_x : float
        1-sigma of what lies between the model's onset and the reading, in slider travel [m];
        added in quadrature to ``onset_sigma``.  Default: the run-to-run zero of the reading
        (:data:`X_ZERO_REPEATABILITY`, III.A).  Add unmodelled creep here when it is known.
    max_iter : int
        Largest number of exact secant refinements.

    Returns
    -------
    DiameterEstimate
        Its ``contact`` names the onset it inverted.

    Raises
    ------
    ObjectSizeError
        The onset lies outside the model's onsets of ``contact`` over the range it reads
        (:func:`onset_range`: the object is too small or too large, or the onset is not of that contact).
    """
    owner = "diameter_from_model"
    if not isinstance(gripper, GripperModel):
        raise InputError(f"{owner}: gripper must be a sensgrip.mechanics.GripperModel, got {gripper!r}")
    role = _role(owner, contact)
    if contact_stiffness is not None:
        contact_stiffness = require_positive(owner, "contact_stiffness", contact_stiffness, "N/m")
    if onset_x is None:
        return DiameterEstimate(None, None, "model", contact=role.value)
    x = require_finite(owner, "onset_x", onset_x, "m")
    sx = require_non_negative(owner, "onset_sigma", 0.0 if onset_sigma is None else onset_sigma, "m")
    sm = require_non_negative(owner, "model_sigma_x", model_sigma_x, "m")
    max_iter = require_integer(owner, "max_iter", max_iter, low=0)
    table = _onset_table(gripper, role)
    x_lo, x_hi = float(table.onsets[-1]), float(table.onsets[0])
    reach = EXTRAPOLATION_SIGMAS * math.hypot(sx, sm)
    if not x_lo - reach <= x <= x_hi + reach:
        d_lo, d_hi = float(table.diameters[0]), float(table.diameters[-1])
        raise ObjectSizeError(
            f"{owner}: onset_x = {x / MM:.4g} mm is outside the model's {role.value} onsets "
            f"[{x_lo / MM:.4g}, {x_hi / MM:.4g}] mm of design {gripper.design.name!r}, by more than "
            f"{EXTRAPOLATION_SIGMAS:g} sigma ({reach / MM:.3g} mm): the object is outside "
            + ("its graspable range" if role == PhalanxRole.PROXIMAL else "the range of disks its distal phalanx reaches")
            + f" ({d_lo / MM:.1f} to {d_hi / MM:.1f} mm for a centred disk)"
        )
    if not x_lo <= x <= x_hi:
        # a reading within its own sigma of the range's edge, beyond it: the model has no solution there
        # (an open gripper overlapping a larger disk, a stroke too short for a smaller one); the inverse
        # is extended linearly from its last exact point
        end = x_lo if x < x_lo else x_hi
        slope = float(table.inverse.derivative()(end))
        diameter = float(table.inverse(end)) + slope * (x - end)
        return DiameterEstimate(diameter, abs(slope) * math.hypot(sx, sm), "model", sensitivity=slope, onset_x=x,
                                contact=role.value, beyond_range=abs(x - end))
    d0 = float(table.inverse(x))
    slope = float(table.inverse.derivative()(x))

    def onset(d: float) -> float:
        return model_onset(gripper, d, role, contact_stiffness=contact_stiffness)

    # secant refinement on exact solves: r(d) = onset(d) - x
    lo, hi = float(table.diameters[0]), float(table.diameters[-1])
    r0 = onset(d0) - x
    d1 = min(max(d0 - r0 * slope, lo), hi)
    for _ in range(max_iter):
        if abs(r0) <= ONSET_MATCH_TOL:
            break
        r1 = onset(d1) - x
        if r1 != r0 and d1 != d0:
            slope = (d1 - d0) / (r1 - r0)  # dd/dX from the last two exact solves
        d0, r0 = d1, r1
        d1 = min(max(d0 - r0 * slope, lo), hi)
    diameter = d0
    sigma = abs(slope) * math.hypot(sx, sm)
    return DiameterEstimate(diameter, sigma, "model", sensitivity=slope, onset_x=x, contact=role.value)


def combined_diameter(first: DiameterEstimate, second: DiameterEstimate, covariance: float = 0.0) -> DiameterEstimate:
    """The inverse-variance (best linear unbiased) mean of two model diameters of one object (module notes (c)).

    With variances ``v1``, ``v2`` and covariance ``c`` the weight of ``first`` is
    ``(v2 - c) / (v1 + v2 - 2c)`` and the variance ``(v1 v2 - c^2) / (v1 + v2 - 2c)``: correlated
    estimates (a reading zero both onsets carry) are not counted twice.

    Parameters
    ----------
    first, second : DiameterEstimate
        Model diameters with a number and a positive uncertainty [m] (the proximal and the distal onset's).
    covariance : float
        Covariance of their errors [m^2]; its correlation must lie strictly inside (-1, 1).

    Returns
    -------
    DiameterEstimate
        ``contact`` the two contacts joined by ``+``; no sensitivity or onset.
    """
    owner = "combined_diameter"
    for name, e in (("first", first), ("second", second)):
        if not isinstance(e, DiameterEstimate) or e.method != "model" or e.diameter is None or not e.uncertainty:
            raise InputError(f"{owner}: {name} must be a model DiameterEstimate with a diameter and a positive "
                             f"uncertainty, got {e!r}")
    c = require_finite(owner, "covariance", covariance, "m^2")
    v1, v2 = first.uncertainty ** 2, second.uncertainty ** 2
    rho = c / math.sqrt(v1 * v2)
    if not -1.0 < rho < 1.0:
        raise InputError(f"{owner}: covariance = {c:.4g} m^2 is a correlation of {rho:.4g}; it must lie strictly "
                         "inside (-1, 1)")
    den = v1 + v2 - 2.0 * c
    w = (v2 - c) / den
    diameter = w * first.diameter + (1.0 - w) * second.diameter
    sigma = math.sqrt(max((v1 * v2 - c * c) / den, 0.0))
    return DiameterEstimate(diameter, sigma, "model", contact=f"{first.contact}+{second.contact}")
