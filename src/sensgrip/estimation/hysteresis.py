"""Clamping against releasing (thesis III.H) and repeatability over repetitions (III.A, Fig. 11).

III.H - the releasing path passes the contact moments at other slider positions than the
clamping path (Fig. 18: about 0.5 mm in transition region I, 0.05 mm in region II), and the
drive stiffness of a pose differs between the two paths.

* :func:`onset_shifts` pairs each releasing onset with the clamping onset of the same contact
  boundary that precedes it in time and returns ``x_release - x_clamp`` with the 1-sigma of the
  difference (the two onsets' uncertainties in quadrature; the detections are independent).
  Onsets are est's :class:`~sensgrip.estimation.pose.ContactOnset` (any object with ``pose``,
  ``path``, ``x``, ``t`` and ``uncertainty`` will do): ``pose`` names the contact boundary,
  ``HALF_CONTACT`` the proximal one (region I) and ``FULL_CONTACT`` the distal one (region II),
  on either path.
* :func:`pose_stiffness` fits ``F = k X + c`` by least squares to every stretch of samples of
  one pose on one path (at least ``min_span`` of travel, so a stretch is a slope and not noise)
  and gives the median ``k`` per (pose, path) with the spread over stretches.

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

from sensgrip.errors import InputError
from sensgrip.mechanics import Pose
from sensgrip.units import MM
from sensgrip.validation import as_signal, readonly, require_non_negative, require_positive, require_same_length

__all__ = [
    "CLAMPING",
    "RELEASING",
    "OnsetShift",
    "PoseStiffness",
    "Repeatability",
    "onset_shifts",
    "pose_stiffness",
    "repeatability",
]

#: path names (the values of est's ``Path`` enum)
CLAMPING = "clamping"
RELEASING = "releasing"
#: shortest stretch of travel a stiffness is fitted to [m] (the thesis's 0.2 mm interval)
DEFAULT_MIN_SPAN = 0.2 * MM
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
    """Pair releasing onsets with the preceding clamping onset of the same boundary (module notes).

    Parameters
    ----------
    onsets : iterable of ContactOnset
        Detected onsets of one log (any order).

    Returns
    -------
    tuple of OnsetShift
        In time order of the releasing onsets; a releasing onset without an earlier clamping
        onset of its boundary is skipped (the log started in contact).
    """
    items = []
    for o in onsets:
        try:
            pose = Pose(int(o.pose))
            items.append((pose, _path_name(o.path), float(o.x), float(o.t), float(o.uncertainty)))
        except (AttributeError, TypeError, ValueError) as exc:
            raise InputError(f"onset_shifts: every onset needs pose, path, x, t and uncertainty, got {o!r} ({exc})") from exc
    out = []
    for pose, path, x, t, u in sorted(items, key=lambda item: item[3]):
        if path != RELEASING or pose == Pose.NO_CONTACT:
            continue
        before = [c for c in items if c[0] == pose and c[1] == CLAMPING and c[3] < t]
        if not before:
            continue
        _, _, xc, tc, uc = max(before, key=lambda c: c[3])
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
    for p in Pose:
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
