"""Pure evaluation of one gripper, one sample, one batch: what a tolerance study measures.

For a gripper (right and left finger designs) and centred rigid disks of the study's diameters,
:func:`evaluate_gripper` returns

* ``k_free_n_per_m``: the drive stiffness of the free gripper at X = 0 (no object) [N/m];
* per disk ``D`` (a label such as ``d92``, :func:`disk_label`):

  - ``x_prox_r_D_m``, ``x_prox_l_D_m``: the proximal touch of the right / left finger [m];
  - ``x_dist_r_D_m``, ``x_dist_l_D_m``: the distal touch [m]; empty (null) for the finger that
    has not touched when the other one locks the grasp (a rigid grasp stops the slider at the
    first finger's full contact, :mod:`sensgrip.mechanics.sweep`), or when it is not reached
    within the stroke;
  - ``transition_i_D_m``: the width of transition region I (thesis Table 5), the slider travel
    between the first and the second finger's proximal touch [m]; empty when censored;
  - ``transition_i_censored_D_m``: for a *censored* disk (one finger touched, the other not within
    the slider travel left: the stroke's end or the first finger's lock) the travel left after
    the first touch [m], a lower bound of transition I; empty otherwise;
  - ``k_half_D_n_per_m``: the half-contact drive stiffness [N/m] at the middle of the
    half-contact stretch (second proximal touch to first distal touch, or to the last
    half-contact row), evaluated there by a sweep that ends at that point (not interpolated
    between the rows of the slider grid, which made it depend on the grid, F7 of the field
    test); empty (null) when the stretch has no half-contact row (the first finger reaches full
    contact before the second one touches);
  - ``diameter_error_D_m``: what a model-based estimate on the NOMINAL design makes of this
    gripper: the nominal model's onset-vs-diameter curve (:class:`NominalOnsetCurve`) inverted
    at this gripper's first proximal touch, minus the true diameter [m] (exists for a censored
    disk too: the first touch does);
  - ``status_D`` (``ok``, ``censored``, ``failed``) and ``reason_D`` (why a value of the disk is
    missing or bounded; "" when none is).

A disk fails alone (no touch, an overlap of the open gripper with the disk, a solver that does
not converge): its outputs are empty, the sample's free stiffness and other disks are kept.  A
failing *gripper* (a perturbed linkage that cannot close, a free stiffness that does not solve:
any :class:`~sensgrip.errors.SensgripError`) is not an error of the study either:
:func:`evaluate_sample` records its reason (``status`` ``failed``) and leaves every output empty.

Reproducibility.  Sample ``i`` draws from ``np.random.default_rng(SeedSequence(seed,
spawn_key=(i,)))``: the i-th child of ``SeedSequence(seed).spawn(n)``, for every n.  A sample's
draws therefore depend on the seed and its index only, not on the batch it is in, the number of
workers or the number of samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from sensgrip.design.model import GripperDesign, PhalanxRole
from sensgrip.errors import InputError, ObjectSizeError, SensgripError
from sensgrip.mechanics import Disk, EventKind, GripperModel, Pose, graspable_diameters
from sensgrip.studies.tolerances import FINGER_LABELS, ToleranceSpec, draw_perturbation, finger_designs
from sensgrip.units import MM
from sensgrip.validation import readonly, require_integer

__all__ = ["DISK_CENSORED", "DISK_FAILED", "DISK_OK", "DISK_STATUSES", "NOMINAL_TABLE_POINTS", "SLIDER_GRID_POINTS",
           "STATUS_FAILED", "STATUS_OK", "NominalOnsetCurve", "StudySetup", "disk_label", "disk_status_columns",
           "evaluate_batch", "evaluate_disk", "evaluate_gripper", "evaluate_sample",
           "nominal_onset_curve", "output_columns", "perturbation_columns", "sample_rng"]

#: slider positions of each disk sweep, 0 to the stroke: 0.5 mm apart on the 10 mm nylon stroke.
#: Onsets are exact (located by Newton between grid points, mechanics.events) and the half-contact
#: stiffness is solved at its own point (evaluate_disk): no output depends on this grid (tested).
SLIDER_GRID_POINTS = 21
#: diameters of the nominal onset table across the graspable range (as in estimation.size: a
#: monotone cubic through 33 exact onsets is within ~1 um of the exact inverse)
NOMINAL_TABLE_POINTS = 33
#: inset of the tabulated diameters from the graspable limits [m]: at the limits the touch falls
#: on the ends of the stroke, where a sweep has no interval to locate it in
_RANGE_INSET = 1e-6
#: status of a sample whose outputs were all evaluated / of one that failed (reason recorded)
STATUS_OK = "ok"
STATUS_FAILED = "failed"
#: status of one disk of an evaluated sample (column ``status_D``): every output exists; censored (one finger
#: touched, the other not within the slider travel left: transition I is a lower bound, in
#: ``transition_i_censored_D_m``); failed (no touch at all, or the sweep failed: the disk's outputs are empty)
DISK_OK = "ok"
DISK_CENSORED = "censored"
DISK_FAILED = "failed"
DISK_STATUSES = (DISK_OK, DISK_CENSORED, DISK_FAILED)


def disk_label(diameter: float) -> str:
    """Column label of a disk: ``d92`` for 92 mm, ``d92p5`` for 92.5 mm."""
    return "d" + f"{diameter / MM:.6g}".replace(".", "p")


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of sample ``index``: the index-th child of ``SeedSequence(seed)``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


# -- the nominal model's inverse ----------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class NominalOnsetCurve:
    """The nominal design's first proximal touch against the disk diameter, and its inverse.

    Attributes
    ----------
    diameters : (n,) array
        Tabulated diameters, increasing [m].
    onsets : (n,) array
        First proximal touch on each (falls with the diameter) [m].
    """

    diameters: np.ndarray
    onsets: np.ndarray
    _inverse: PchipInterpolator = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = np.asarray(self.diameters, dtype=float)
        x = np.asarray(self.onsets, dtype=float)
        if d.ndim != 1 or d.shape != x.shape or d.size < 4 or not np.all(np.diff(d) > 0):
            raise InputError(f"NominalOnsetCurve: diameters must increase and match onsets, >= 4 points; got "
                             f"shapes {d.shape} and {x.shape}")
        if not np.all(np.diff(x) < 0):
            raise ObjectSizeError("NominalOnsetCurve: the proximal onset does not fall monotonically with the "
                                  "diameter; the onset cannot be inverted")
        object.__setattr__(self, "diameters", readonly(d))
        object.__setattr__(self, "onsets", readonly(x))
        object.__setattr__(self, "_inverse", PchipInterpolator(x[::-1], d[::-1]))

    def diameter(self, onset: float) -> float:
        """The diameter whose nominal onset is ``onset`` [m].

        Raises
        ------
        ObjectSizeError
            ``onset`` lies outside the tabulated onsets.
        """
        lo, hi = float(self.onsets[-1]), float(self.onsets[0])
        if not lo <= onset <= hi:
            raise ObjectSizeError(f"onset {onset / MM:.4g} mm is outside the nominal model's proximal onsets "
                                  f"[{lo / MM:.4g}, {hi / MM:.4g}] mm: no diameter estimate")
        return float(self._inverse(onset))


def first_proximal_touch(result_events: tuple, finger: str | None = None) -> float | None:
    """The first proximal touch of ``finger`` (either when None) among a sweep's events [m]."""
    xs = [e.x for e in result_events if e.kind is EventKind.TOUCH and e.contact == PhalanxRole.PROXIMAL
          and (finger is None or e.finger == finger)]
    return min(xs) if xs else None


def nominal_onset_curve(design: GripperDesign, n_points: int = NOMINAL_TABLE_POINTS) -> NominalOnsetCurve:
    """Tabulate the nominal (symmetric) design's first proximal touch across its graspable range."""
    n_points = require_integer("nominal_onset_curve", "n_points", n_points, low=4)
    model = GripperModel(design)
    d_min, d_max = graspable_diameters(model)
    diameters = np.linspace(d_min + _RANGE_INSET, d_max - _RANGE_INSET, n_points)
    grid = _slider_grid(design)
    onsets = []
    for d in diameters:
        x = first_proximal_touch(model.sweep(grid, Disk(float(d))).events)
        if x is None:
            raise ObjectSizeError(f"design {design.name!r}: a {d / MM:.4g} mm disk is not touched within the stroke")
        onsets.append(x)
    return NominalOnsetCurve(diameters, np.array(onsets))


def _slider_grid(design: GripperDesign) -> np.ndarray:
    return np.linspace(0.0, design.slider.stroke, SLIDER_GRID_POINTS)


# -- one gripper --------------------------------------------------------------------------------

def output_columns(diameters: tuple[float, ...]) -> list[str]:
    """Names of the numeric output columns, in table order (module notes)."""
    cols = ["k_free_n_per_m"]
    for d in diameters:
        lab = disk_label(d)
        cols += [f"x_prox_r_{lab}_m", f"x_prox_l_{lab}_m", f"x_dist_r_{lab}_m", f"x_dist_l_{lab}_m",
                 f"transition_i_{lab}_m", f"transition_i_censored_{lab}_m", f"k_half_{lab}_n_per_m",
                 f"diameter_error_{lab}_m"]
    return cols


def disk_status_columns(diameters: tuple[float, ...]) -> list[str]:
    """Names of the per-disk text columns: ``status_D`` (:data:`DISK_STATUSES`) and ``reason_D``."""
    return [c for d in diameters for c in (f"status_{disk_label(d)}", f"reason_{disk_label(d)}")]


def _empty_disk(lab: str) -> dict[str, float]:
    return {c: np.nan for c in (f"x_prox_r_{lab}_m", f"x_prox_l_{lab}_m", f"x_dist_r_{lab}_m", f"x_dist_l_{lab}_m",
                                f"transition_i_{lab}_m", f"transition_i_censored_{lab}_m", f"k_half_{lab}_n_per_m",
                                f"diameter_error_{lab}_m")}


def evaluate_disk(model: GripperModel, diameter: float, nominal: NominalOnsetCurve,
                  n_grid: int = SLIDER_GRID_POINTS) -> tuple[dict[str, object], str, str]:
    """The outputs of one gripper on one disk, its status and the reason of what is missing.

    Returns
    -------
    values : dict
        The disk's output columns (module notes); NaN where a value does not exist.
    status : str
        :data:`DISK_OK`, :data:`DISK_CENSORED` (one finger touched, the other not within the
        slider travel left: the transition is only known to exceed that travel) or
        :data:`DISK_FAILED` (no finger touched, or the sweep failed: every value NaN).
    reason : str
        Why a value is missing or bounded ("" when none is).

    Raises
    ------
    SensgripError
        The disk cannot be evaluated (the caller records it as the disk's failure).
    """
    design = model.design
    lab = disk_label(diameter)
    out: dict[str, object] = _empty_disk(lab)
    disk = Disk(diameter)
    res = model.sweep(np.linspace(0.0, design.slider.stroke, n_grid), disk)
    prox = {f: first_proximal_touch(res.events, f) for f in FINGER_LABELS}
    touched = {f: x for f, x in prox.items() if x is not None}
    if not touched:
        raise ObjectSizeError(f"the {diameter / MM:.4g} mm disk is touched by neither finger's proximal phalanx "
                              "within the stroke")
    dist = {f: [e.x for e in res.events if e.kind is EventKind.TOUCH and e.contact == PhalanxRole.DISTAL
                and e.finger == f] for f in FINGER_LABELS}
    out[f"x_prox_r_{lab}_m"] = np.nan if prox["r"] is None else prox["r"]
    out[f"x_prox_l_{lab}_m"] = np.nan if prox["l"] is None else prox["l"]
    out[f"x_dist_r_{lab}_m"] = min(dist["r"]) if dist["r"] else np.nan
    out[f"x_dist_l_{lab}_m"] = min(dist["l"]) if dist["l"] else np.nan
    x_first = min(touched.values())
    status, reasons = DISK_OK, []
    moving = res.x[~res.force_controlled]
    if len(touched) == 1:
        # censored: the second finger does not touch within the travel the slider has left (the stroke's end, or
        # the lock of the first finger's full contact); its transition region I exceeds that travel
        x_reach = float(moving[-1]) if moving.size else x_first
        late = next(f for f in FINGER_LABELS if prox[f] is None)
        out[f"transition_i_censored_{lab}_m"] = x_reach - x_first
        status = DISK_CENSORED
        reasons.append(f"censored: the {late} finger does not touch the {diameter / MM:.4g} mm disk by X = "
                       f"{x_reach / MM:.4g} mm ({'lock' if res.force_controlled.any() else 'stroke end'}); "
                       f"transition I > {(x_reach - x_first) / MM:.4g} mm")
    else:
        x_second = max(touched.values())
        out[f"transition_i_{lab}_m"] = x_second - x_first
        x_dist = min((min(v) for v in dist.values() if v), default=None)
        half = (res.pose == Pose.HALF_CONTACT) & ~res.force_controlled
        if np.any(half):
            x_end = float(res.x[half][-1]) if x_dist is None else x_dist
            x_mid = 0.5 * (x_second + x_end)
            # the stiffness at the stretch's midpoint itself, from a sweep that ends there (events are exact whatever
            # the grid, mechanics.sweep), not interpolated between grid rows: on a stretch shorter than a grid step
            # np.interp clamped to one row (-3.3 % at 78 mm, F7), elsewhere the chord biased it by +0.2 %
            mid = model.sweep(np.array([0.0, x_mid]), disk)
            if mid.pose[-1] == Pose.HALF_CONTACT and not mid.force_controlled[-1]:
                out[f"k_half_{lab}_n_per_m"] = float(mid.stiffness[-1])
            else:
                reasons.append(f"no half contact at the stretch's midpoint X = {x_mid / MM:.4g} mm")
        else:
            reasons.append("no half contact: the first finger reaches full contact before the second one touches")
    try:
        out[f"diameter_error_{lab}_m"] = nominal.diameter(x_first) - diameter
    except ObjectSizeError as exc:
        reasons.append(f"no diameter error: {exc}")
    return out, status, "; ".join(reasons)


def evaluate_gripper(right: GripperDesign, left: GripperDesign, diameters: tuple[float, ...],
                     nominal: NominalOnsetCurve, n_grid: int = SLIDER_GRID_POINTS) -> dict[str, object]:
    """The outputs of one gripper (module notes) with each disk's ``status_D`` and ``reason_D``.

    A disk that cannot be evaluated fails alone: its outputs are NaN, its status
    :data:`DISK_FAILED` and its reason the error; the free stiffness and the other disks keep
    their values (one disk failing the whole sample censored the worst grippers from every
    output, F1 of the field test).

    Raises
    ------
    SensgripError
        The gripper itself cannot be evaluated (the free stiffness): the sample fails.
    """
    model = GripperModel(right, left=left)
    out: dict[str, object] = {"k_free_n_per_m": float(model.sweep(np.array([0.0])).stiffness[0])}
    for d in diameters:
        lab = disk_label(d)
        try:
            values, status, reason = evaluate_disk(model, d, nominal, n_grid)
        except (SensgripError, np.linalg.LinAlgError, FloatingPointError) as exc:
            values, status, reason = _empty_disk(lab), DISK_FAILED, f"{type(exc).__name__}: {exc}"
        out.update(values)
        out[f"status_{lab}"], out[f"reason_{lab}"] = status, reason
    return out


# -- one sample, one batch -----------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class StudySetup:
    """Everything a worker needs to evaluate any sample of a study (small and picklable).

    Parameters
    ----------
    design : GripperDesign
        The nominal design.
    grid : tuple of ToleranceSpec
        The tolerance specs the study runs (one for a plain study; several for ``--grid``).
    diameters : tuple of float
        Centred rigid disks [m].
    seed : int
        Root seed of the sample draws.
    n_samples : int
        Samples per grid point.
    nominal : NominalOnsetCurve
        The nominal model's onset curve (for the diameter error).
    """

    design: GripperDesign
    grid: tuple[ToleranceSpec, ...]
    diameters: tuple[float, ...]
    seed: int
    n_samples: int
    nominal: NominalOnsetCurve

    def __post_init__(self) -> None:
        owner = "StudySetup"
        if not self.grid or not all(isinstance(s, ToleranceSpec) for s in self.grid):
            raise InputError(f"{owner}: grid must hold at least one ToleranceSpec, got {self.grid!r}")
        if not self.diameters or not all(np.isfinite(d) and d > 0 for d in self.diameters):
            raise InputError(f"{owner}: diameters must be positive [m], got {self.diameters!r}")
        if len(set(self.diameters)) != len(self.diameters):
            raise InputError(f"{owner}: diameters must be distinct, got {self.diameters!r}")
        object.__setattr__(self, "seed", require_integer(owner, "seed", self.seed, low=0))
        object.__setattr__(self, "n_samples", require_integer(owner, "n_samples", self.n_samples, low=1))
        points = {s.point_names(self.design) for s in self.grid}
        if len(points) != 1:
            raise InputError(f"{owner}: every grid point must perturb the same points, got {sorted(points)}")

    @property
    def points(self) -> tuple[str, ...]:
        """The perturbed points."""
        return self.grid[0].point_names(self.design)

    def columns(self) -> list[str]:
        """Every column of the study table, in order."""
        return ["grid_index", "sample", "position_sigma_m", "stiffness_cv", "status", "reason",
                *disk_status_columns(self.diameters), *perturbation_columns(self.design, self.points), *output_columns(self.diameters)]


def perturbation_columns(design: GripperDesign, points: tuple[str, ...]) -> list[str]:
    """Perturbation columns: ``dx_<point>_<finger>_m``, ``dy_...`` then ``kf_<hinge>_<finger>``."""
    cols = [f"d{c}_{p}_{f}_m" for f in FINGER_LABELS for p in points for c in "xy"]
    cols += [f"kf_{h.name}_{f}" for f in FINGER_LABELS for h in design.hinges]
    return cols


def evaluate_sample(setup: StudySetup, grid_index: int, index: int) -> dict[str, object]:
    """One row of the study table: the sample's perturbation, status, reason and outputs."""
    spec = setup.grid[grid_index]
    pert = draw_perturbation(spec, setup.design, sample_rng(setup.seed, index))
    shifts, factors = pert.shifts(spec), pert.stiffness_factors(spec)
    row: dict[str, object] = {"grid_index": grid_index, "sample": index, "position_sigma_m": spec.position_sigma,
                              "stiffness_cv": spec.stiffness_cv}
    for f, label in enumerate(FINGER_LABELS):
        for j, p in enumerate(pert.points):
            row[f"dx_{p}_{label}_m"] = float(shifts[f, j, 0])
            row[f"dy_{p}_{label}_m"] = float(shifts[f, j, 1])
    for f, label in enumerate(FINGER_LABELS):
        for j, h in enumerate(pert.hinges):
            row[f"kf_{h}_{label}"] = float(factors[f, j])
    outputs = output_columns(setup.diameters)
    try:
        right, left = finger_designs(setup.design, pert, spec)
        values = evaluate_gripper(right, left, setup.diameters, setup.nominal)
        row.update(status=STATUS_OK, reason="", **values)
    except (SensgripError, np.linalg.LinAlgError, FloatingPointError) as exc:
        # a perturbed gripper that cannot be evaluated is a result of the study, not its end
        reason = f"{type(exc).__name__}: {exc}"
        row.update(status=STATUS_FAILED, reason=reason, **{c: np.nan for c in outputs})
        for d in setup.diameters:  # the gripper itself failed: so did every disk, for the sample's reason
            row[f"status_{disk_label(d)}"], row[f"reason_{disk_label(d)}"] = DISK_FAILED, "the sample failed"
    return row


def evaluate_batch(setup: StudySetup, grid_index: int, start: int, stop: int) -> dict[str, list]:
    """Samples ``start`` to ``stop - 1`` of grid point ``grid_index`` as columns (name -> values)."""
    grid_index = require_integer("evaluate_batch", "grid_index", grid_index, low=0, high=len(setup.grid) - 1)
    start = require_integer("evaluate_batch", "start", start, low=0, high=setup.n_samples - 1)
    stop = require_integer("evaluate_batch", "stop", stop, low=start + 1, high=setup.n_samples)
    cols: dict[str, list] = {c: [] for c in setup.columns()}
    for i in range(start, stop):
        row = evaluate_sample(setup, grid_index, i)
        for c in cols:
            cols[c].append(row[c])
    return cols
