"""Clamping against releasing (thesis III.H) and repeatability over repetitions (III.A, Fig. 11).

III.H - the releasing path passes the contact moments at other slider positions than the
clamping path (Fig. 18: about 0.5 mm in transition region I, 0.05 mm in region II), and the
drive stiffness of a pose differs between the two paths.

* :func:`onset_shifts` pairs each releasing onset with the clamping onset of the same contact
  boundary nearest to it in time (est's detector pools the branches of a path into one onset per
  boundary and path, so a log holds one of each) and returns ``x_release - x_clamp`` with the 1-sigma of the
  difference (the two onsets' uncertainties in quadrature; the detections are independent).
  Onsets are est's :class:`~sensgrip.estimation.pose.ContactOnset` (any object with ``pose``,
  ``path``, ``x``, ``t`` and ``uncertainty`` will do): ``pose`` names the contact boundary,
  ``HALF_CONTACT`` the proximal one (region I) and ``FULL_CONTACT`` the distal one (region II),
  on either path.
* :func:`pose_stiffness` fits ``F = k X + c`` by least squares to every stretch of samples of
  one pose on one path (at least ``min_span`` of travel, so a stretch is a slope and not noise)
  and gives the median ``k`` per (pose, path) with the spread over stretches.

Relaxation (III.H's cause) - :func:`fit_relaxation` removes the relaxation offset from a contact
boundary.  The thesis ascribes the clamp/release shift to "gripper relaxation": the printed
hinges are viscoelastic, their rest pose creeps towards the current one, and the free closing
path (which decides the proximal touch) moves by an offset ``s(t)``.  Model: a standard linear
solid, ``ds/dt = (beta X - s) / tau``, so ``s = beta L_tau[X]`` with ``L_tau`` the first-order
low-pass of the slider position over the log (zero state at the start: the log begins after the
gripper rested open), and every onset of one boundary, on either path, satisfies

    x_k = x_b + beta L_tau[X](t_k)

with ``x_b`` the boundary without relaxation - the model's onset.  For each ``tau`` the fit is
linear in ``(x_b, beta)`` (weighted by the onsets' stated uncertainties); ``tau`` is found by a
log-spaced search refined by a bounded scalar minimisation.  beta is constrained to be >= 0
(relaxation lets the rest pose follow the pose, never run from it): a detector's own
clamp/release bias would otherwise pass for a negative relaxation; at the bound the fit is "no
relaxation" and the correction vanishes.  The clamp/release pairs carry the
information (their shift is ``beta`` times the low-pass difference), so onsets on both paths are
required.  The 1-sigma of ``x_b`` and beta
come from the Gauss-Newton covariance of all unknowns (``x_b`` per log, beta, log tau), the
onsets' uncertainties scaled up when the misfit exceeds them (``chi^2 / dof > 1``).  The model
assumes one relaxation time; a material with a spectrum of times will leave a residual, which
the scatter then shows.

III.A - :func:`repeatability` takes runs of the same command, sample-aligned, and gives the
half-range ``(max - min) / 2`` over runs of X and F̂ at every sample, their maxima and where they
occur, and the values at chosen currents (0.4 A in the thesis); the arrays are the Fig. 11
data (X against the commanded current, one curve per run).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from sensgrip.errors import InputError
from sensgrip.estimation.pose import ESTIMATED_POSES
from sensgrip.estimation.relaxation import DEFAULT_TAU_BOUNDS
from sensgrip.estimation.relaxation import lowpass_zero_state as _lowpass
from sensgrip.estimation.relaxation import uniform_log as _uniform_log
from sensgrip.mechanics import Pose
from sensgrip.units import MM
from sensgrip.validation import (
    as_signal,
    readonly,
    require_choice,
    require_non_negative,
    require_positive,
    require_same_length,
)

__all__ = [
    "CLAMPING",
    "RELEASING",
    "OnsetShift",
    "RelaxationFit",
    "PoseStiffness",
    "Repeatability",
    "fit_relaxation",
    "onset_shifts",
    "pose_stiffness",
    "repeatability",
]

#: path names (the values of est's ``Path`` enum)
CLAMPING = "clamping"
RELEASING = "releasing"
#: shortest stretch of travel a stiffness is fitted to [m] (the thesis's 0.2 mm interval)
DEFAULT_MIN_SPAN = 0.2 * MM
#: floor on an onset's stated 1-sigma in the relaxation fit [m] (a tenth of the 1 um encoder
#: count: an onset stated exact must not take all the weight)
ONSET_SIGMA_FLOOR = 0.1e-6
#: points of the log-spaced tau search before the bounded refinement
_TAU_GRID = 48
#: current tolerance when picking the samples at a chosen current [A] (0.27 mA per sample at
#: most on the III.A sine: 1.5 mA catches both passes)
DEFAULT_CURRENT_TOL = 1.5e-3


def _path_name(path: Any) -> str:
    name = str(getattr(path, "value", path))
    if name not in (CLAMPING, RELEASING):
        raise InputError(f"onset path must be {CLAMPING!r} or {RELEASING!r}, got {path!r}")
    return name


@dataclass(frozen=True, slots=True)
class OnsetShift:
    """Releasing minus clamping position of one contact boundary (III.H).

    Attributes
    ----------
    pose : Pose
        ``HALF_CONTACT`` (proximal boundary, region I) or ``FULL_CONTACT`` (distal, region II).
    x_clamp, x_release : float
        The two onsets [m].
    t_clamp, t_release : float
        Their times [s].
    shift : float
        ``x_release - x_clamp`` [m] (positive: contact is lost at a larger X than it was made).
    uncertainty : float
        1-sigma of the shift [m].
    """

    pose: Pose
    x_clamp: float
    x_release: float
    t_clamp: float
    t_release: float
    shift: float
    uncertainty: float


def onset_shifts(onsets: Iterable[Any]) -> tuple[OnsetShift, ...]:
    """Pair releasing onsets with the nearest clamping onset of the same boundary (module notes).

    Parameters
    ----------
    onsets : iterable of ContactOnset
        Detected onsets of one log (any order).

    Returns
    -------
    tuple of OnsetShift
        In time order of the releasing onsets; a releasing onset without a clamping onset of its
        boundary in the log is skipped.
    """
    items = []
    for o in onsets:
        try:
            pose = Pose(int(o.pose))
            items.append((pose, _path_name(o.path), float(o.x), float(o.t), float(o.uncertainty)))
        except (AttributeError, TypeError, ValueError) as exc:
            raise InputError(
                f"onset_shifts: every onset needs pose, path, x, t and uncertainty, got {o!r} ({exc})") from exc
    out = []
    for pose, path, x, t, u in sorted(items, key=lambda item: item[3]):
        if path != RELEASING or pose == Pose.NO_CONTACT:
            continue
        clamps = [c for c in items if c[0] == pose and c[1] == CLAMPING]
        if not clamps:
            continue
        _, _, xc, tc, uc = min(clamps, key=lambda c: abs(c[3] - t))
        out.append(OnsetShift(pose, xc, x, tc, t, x - xc, math.hypot(u, uc)))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class PoseStiffness:
    """Drive stiffness of one pose on one path (III.H).

    Attributes
    ----------
    pose : Pose
    path : str
        ``"clamping"`` or ``"releasing"``.
    stiffness : float
        Median over stretches of the fitted slope dF/dX [N/m].
    spread : float
        Half-range of the slopes over stretches [N/m] (0 for one stretch).
    stretches : int
        Number of stretches fitted.
    """

    pose: Pose
    path: str
    stiffness: float
    spread: float
    stretches: int


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the True runs of a boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def pose_stiffness(position: np.ndarray, force: np.ndarray, pose: np.ndarray, clamping: np.ndarray, *,
                   min_span: float = DEFAULT_MIN_SPAN) -> tuple[PoseStiffness, ...]:
    """Least-squares drive stiffness of every pose on each path (module notes).

    Parameters
    ----------
    position : (n,) array
        Slider position X [m].
    force : (n,) array
        Actuator force F̂ [N].
    pose : (n,) int array
        Pose code per sample.
    clamping : (n,) bool array
        True on clamping samples (X increasing), False on releasing ones.
    min_span : float
        Shortest travel of a stretch that is fitted [m].

    Returns
    -------
    tuple of PoseStiffness
        One per (pose, path) with at least one stretch, poses in order, clamping first.
    """
    owner = "pose_stiffness"
    x = as_signal(owner, "position", position, "m", min_samples=2)
    f = as_signal(owner, "force", force, "N", min_samples=2)
    codes = np.asarray(pose)
    clamp = np.asarray(clamping)
    require_same_length(owner, position=x, force=f, pose=codes, clamping=clamp)
    if clamp.dtype != bool:
        raise InputError(f"{owner}: clamping must be a boolean array (True while X increases), got dtype {clamp.dtype}")
    span = require_positive(owner, "min_span", min_span, "m")
    out = []
    for p in ESTIMATED_POSES:
        for path, sel in ((CLAMPING, clamp), (RELEASING, ~clamp)):
            slopes = []
            for a, b in _runs((codes == p) & sel):
                xs, fs = x[a:b], f[a:b]
                if b - a < 3 or float(xs.max() - xs.min()) < span:
                    continue
                slopes.append(float(np.polyfit(xs, fs, 1)[0]))
            if slopes:
                out.append(PoseStiffness(p, path, statistics.median(slopes), 0.5 * (max(slopes) - min(slopes)),
                                         len(slopes)))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class Repeatability:
    """Run-to-run spread of X and F̂ over repetitions of one command (III.A, Fig. 11).

    Attributes
    ----------
    command : (n,) array
        Commanded current of every run [A].
    position, force : (runs, n) arrays
        X [m] and F̂ [N] of each run (Fig. 11: ``position`` against ``command``).
    position_spread, force_spread : (n,) arrays
        ``(max - min) / 2`` over runs at each sample [m], [N].
    max_position_spread, max_force_spread : float
        Their maxima [m], [N].
    current_at_max : float
        Command where the position spread is largest [A].
    at_current : dict
        Chosen current [A] -> (largest position spread [m], largest force spread [N]) over the
        samples within the current tolerance of it.
    """

    command: np.ndarray
    position: np.ndarray
    force: np.ndarray
    position_spread: np.ndarray
    force_spread: np.ndarray
    max_position_spread: float
    max_force_spread: float
    current_at_max: float
    at_current: dict[float, tuple[float, float]]

    @property
    def runs(self) -> int:
        return self.position.shape[0]


def repeatability(command: np.ndarray, positions: Sequence[np.ndarray], forces: Sequence[np.ndarray], *,
                  currents: Sequence[float] = (0.4,), current_tol: float = DEFAULT_CURRENT_TOL) -> Repeatability:
    """Spread of X and F̂ over sample-aligned repetitions (module notes).

    Parameters
    ----------
    command : (n,) array
        Commanded current, the same in every run [A].
    positions, forces : sequences of (n_i,) arrays
        X [m] and F̂ [N] of each run; runs are cut to the shortest (``n``).
    currents : sequence of float
        Currents at which the spreads are reported [A].
    current_tol : float
        Samples within this of a chosen current count as at it [A].

    Returns
    -------
    Repeatability

    Raises
    ------
    InputError
        Fewer than two runs, runs of different counts in positions and forces, a current the
        command never passes.
    """
    owner = "repeatability"
    if len(positions) < 2 or len(positions) != len(forces):
        raise InputError(f"{owner}: need at least two runs with one position and one force array each, got "
                         f"{len(positions)} positions and {len(forces)} forces")
    xs = [as_signal(owner, f"positions[{k}]", p, "m", min_samples=2) for k, p in enumerate(positions)]
    fs = [as_signal(owner, f"forces[{k}]", p, "N", min_samples=2) for k, p in enumerate(forces)]
    n = min(min(a.size for a in xs), min(a.size for a in fs))
    cmd = as_signal(owner, "command", command, "A", min_samples=n)[:n]
    x = np.array([a[:n] for a in xs])
    f = np.array([a[:n] for a in fs])
    tol = require_non_negative(owner, "current_tol", current_tol, "A")
    half_x = 0.5 * (x.max(axis=0) - x.min(axis=0))
    half_f = 0.5 * (f.max(axis=0) - f.min(axis=0))
    at = {}
    for c in currents:
        sel = np.abs(cmd - float(c)) <= tol
        if not np.any(sel):
            raise InputError(f"{owner}: the command never comes within {tol!r} A of the current {c!r} A "
                             f"(range {float(cmd.min()):.4g} to {float(cmd.max()):.4g} A)")
        at[float(c)] = (float(half_x[sel].max()), float(half_f[sel].max()))
    k = int(np.argmax(half_x))
    return Repeatability(command=readonly(cmd), position=readonly(x), force=readonly(f),
                         position_spread=readonly(half_x), force_spread=readonly(half_f),
                         max_position_spread=float(half_x[k]), max_force_spread=float(half_f.max()),
                         current_at_max=float(cmd[k]), at_current=at)


# -- relaxation ----------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class RelaxationFit:
    """Relaxation of the hinges fitted to the onsets of one contact boundary (module notes).

    Attributes
    ----------
    pose : Pose
        The boundary: ``HALF_CONTACT`` (proximal) or ``FULL_CONTACT`` (distal).
    fraction : float
        beta: relaxed fraction of the slider position [-].
    fraction_sigma : float
        Its 1-sigma [-].
    time_constant : float
        tau [s].
    onset_x : tuple of float
        Per log: the boundary without relaxation, ``x_b`` [m] (compare with the model's onset).
    uncertainty : tuple of float
        Per log: 1-sigma of ``onset_x`` [m].
    sigma_scale : float
        Factor >= 1 on the onsets' stated uncertainties that makes the misfit consistent with
        them, ``max(1, sqrt(chi^2 / dof))`` [-].
    events : int
        Onsets fitted.
    """

    pose: Pose
    fraction: float
    fraction_sigma: float
    time_constant: float
    onset_x: tuple[float, ...]
    uncertainty: tuple[float, ...]
    sigma_scale: float
    events: int

    def offset(self, t: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The relaxation offset ``beta L_tau[X]`` per sample of one log [m]."""
        tt, x = _uniform_log("RelaxationFit.offset", t, position)
        return self.fraction * _lowpass(tt, x, self.time_constant)

    def corrected_onset(self, t: np.ndarray, position: np.ndarray, onsets: Iterable[Any]) -> tuple[float, float]:
        """The boundary without relaxation in another log of the same gripper, beta and tau held.

        ``x_b`` is the inverse-variance mean of ``x_k - beta L_tau(t_k)`` over the log's onsets
        of the boundary (one suffices); its 1-sigma combines theirs (times ``sigma_scale``) with
        the beta term ``mean(L) fraction_sigma`` [m].

        Raises
        ------
        InputError
            The log has no onset of this boundary.
        """
        owner = "RelaxationFit.corrected_onset"
        tt, x = _uniform_log(owner, t, position)
        ev = _events(tt, onsets, self.pose)
        if not ev:
            raise InputError(f"{owner}: the log has no {self.pose.label} onset")
        y = np.array([e[1] for e in ev])
        w = 1.0 / np.array([e[3] for e in ev]) ** 2
        lp = np.interp([e[2] for e in ev], tt, _lowpass(tt, x, self.time_constant))
        x_b = float(np.sum(w * (y - self.fraction * lp)) / np.sum(w))
        mean_l = float(np.sum(w * lp) / np.sum(w))
        sigma = math.hypot(self.sigma_scale / math.sqrt(float(np.sum(w))), mean_l * self.fraction_sigma)
        return x_b, sigma


def _events(t: np.ndarray, onsets: Iterable[Any], pose: Pose) -> list[tuple[str, float, float, float]]:
    """(path, x, time, sigma) of the onsets of one boundary; sigma floored at ONSET_SIGMA_FLOOR."""
    out = []
    for o in onsets:
        try:
            if int(o.pose) != pose:
                continue
            out.append((_path_name(o.path), float(o.x), float(o.t), max(float(o.uncertainty), ONSET_SIGMA_FLOOR)))
        except (AttributeError, TypeError) as exc:
            raise InputError(f"every onset needs pose, path, x, t and uncertainty, got {o!r} ({exc})") from exc
    return out


def fit_relaxation(records: Sequence[tuple[Any, Any, Iterable[Any]]], *, pose: Pose = Pose.HALF_CONTACT,
                   tau_bounds: tuple[float, float] = DEFAULT_TAU_BOUNDS) -> RelaxationFit:
    """Fit ``x_k = x_b,j + beta L_tau[X_j](t_k)`` to the onsets of one boundary in logs j (module notes).

    beta and tau belong to the gripper and are shared by the logs; each log j (each object) has
    its own ``x_b,j``.  The diameters are not needed, so any grasps of the gripper serve: one
    log identifies tau only through its first-period transient and may find a spurious short
    tau; several logs (several disks) pin it down.  Weighted least squares with the onsets'
    stated uncertainties.

    Parameters
    ----------
    records : sequence of (t, position, onsets)
        Per log: sample times [s] (uniform), slider position [m] and its detected onsets
        (``ContactOnset``-like; those of ``pose`` are used).
    pose : Pose
        Boundary to fit.
    tau_bounds : (float, float)
        Search range of tau [s].

    Returns
    -------
    RelaxationFit

    Raises
    ------
    InputError
        No onsets of the boundary on one of the two paths (the clamp/release shift is what
        measures the relaxation), fewer onsets than unknowns plus one, or bad arrays.
    """
    owner = "fit_relaxation"
    pose = Pose(require_choice(owner, "pose", int(pose), [int(Pose.HALF_CONTACT), int(Pose.FULL_CONTACT)]))
    lo, hi = (require_positive(owner, "tau_bounds", b, "s") for b in tau_bounds)
    if not lo < hi:
        raise InputError(f"{owner}: tau_bounds must be (low, high) with low < high [s], got {tau_bounds!r}")
    if len(records) < 1:
        raise InputError(f"{owner}: needs at least one log, got none")
    logs = []
    for j, (t, position, onsets) in enumerate(records):
        tt, x = _uniform_log(f"{owner}: log {j}", t, position)
        ev = _events(tt, onsets, pose)
        if ev:
            logs.append((tt, x, ev))
    n_ev = sum(len(ev) for _, _, ev in logs)
    paths = {e[0] for _, _, ev in logs for e in ev}
    n_unknown = len(logs) + 2  # x_b per log, beta, tau
    if paths != {CLAMPING, RELEASING} or n_ev < n_unknown + 1:
        raise InputError(f"{owner}: needs {pose.label} onsets on both paths (clamping and releasing: their shift "
                         f"measures the relaxation) and at least {n_unknown + 1} of them for {len(logs)} log(s), got "
                         f"{n_ev} on {sorted(paths) or 'no path'}")
    y = np.concatenate([[e[1] for e in ev] for _, _, ev in logs])
    inv_u = 1.0 / np.concatenate([[e[3] for e in ev] for _, _, ev in logs])
    owner_col = np.concatenate([[j] * len(ev) for j, (_, _, ev) in enumerate(logs)])
    base = np.zeros((y.size, len(logs)))
    base[np.arange(y.size), owner_col] = 1.0

    def design(log_tau: float) -> np.ndarray:
        tau = math.exp(log_tau)
        # the low-pass at the onset times (between samples: linear interpolation)
        lp = np.concatenate([np.interp([e[2] for e in ev], tt, _lowpass(tt, x, tau)) for tt, x, ev in logs])
        return np.column_stack([base, lp])

    def solve(log_tau: float) -> tuple[float, np.ndarray, np.ndarray]:
        a = design(log_tau)
        sol, *_ = np.linalg.lstsq(a * inv_u[:, None], y * inv_u, rcond=None)
        if sol[-1] < 0.0:
            # relaxation only lets the rest pose follow the pose (beta >= 0): at the bound the
            # model is no relaxation, x_b alone
            sol = np.zeros(a.shape[1])
            sol[:-1], *_ = np.linalg.lstsq(a[:, :-1] * inv_u[:, None], y * inv_u, rcond=None)
        r = (y - a @ sol) * inv_u
        return float(r @ r), sol, a

    grid = np.linspace(math.log(lo), math.log(hi), _TAU_GRID)
    sse = np.array([solve(g)[0] for g in grid])
    j = int(np.argmin(sse))
    best = minimize_scalar(lambda g: solve(g)[0], bounds=(grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]),
                           method="bounded", options={"xatol": 1e-4})
    log_tau = float(best.x) if best.fun <= sse[j] else float(grid[j])
    chi2, sol, a = solve(log_tau)
    dof = y.size - n_unknown
    scale2 = max(chi2 / dof, 1.0)
    # Gauss-Newton covariance of (x_b..., beta, log tau): the model is linear in the first ones,
    # its derivative in log tau is beta times that of the low-pass column (central difference)
    h = 1e-4
    d_lp = (design(log_tau + h)[:, -1] - design(log_tau - h)[:, -1]) / (2 * h)
    jac = np.column_stack([a, sol[-1] * d_lp]) * inv_u[:, None]
    cov = scale2 * np.linalg.pinv(jac.T @ jac)
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))[:-1]
    return RelaxationFit(pose=pose, fraction=float(sol[-1]), fraction_sigma=float(sig[-1]),
                         time_constant=math.exp(log_tau), onset_x=tuple(float(v) for v in sol[:-1]),
                         uncertainty=tuple(float(v) for v in sig[:-1]), sigma_scale=math.sqrt(scale2),
                         events=int(y.size))
