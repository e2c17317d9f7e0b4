"""The gripper as the stage's load: its quasi-static answer tabulated once per run.

The gripper's links are light and the grasp is slow (paper II.B: quasi-static model, no
inertia), so the force the gripper opposes to its slider is a function of the slider position
alone.  :func:`tabulate_gripper_load` asks the kinetostatic model
(:class:`sensgrip.mechanics.sweep.GripperModel`, nothing is re-derived here) for that function
on a fine uniform grid of slider positions X, once per run; the time integration then looks it
up with one multiplication, an index and a linear interpolation (inlined on Python lists in
:mod:`sensgrip.twin.integrate`; :meth:`GripperLoad.locate` is the same lookup for one position).

Between grid points the load is linear: the force is continuous and the local stiffness used by
the integrator is the slope of the segment, so the two are always consistent (a cubic through
the sweep's exact slopes would overshoot at the kink of a contact onset).  Features narrower
than the grid step (the 1 um quadratic transition of the penalty law) are spread over one step.

Rigid objects are refused: with a rigid disk the force becomes unbounded at the lock (the slider
cannot move), which no time integration can follow.  The twin uses the penalty law of
Appendix A eq 21 with a finite object stiffness (see :mod:`sensgrip.twin.imperfections`).

The coupling wire (5.5.3, Table 7, 1.914e6 N/m) is kept as a massless series spring between the
stage and the gripper slider by the simulation (:mod:`sensgrip.twin.simulate`), not in the table:
the stage's encoder sits on the stage, so the wire stretch (up to a few um at a few N) belongs in
what the encoder sees, although it is far too stiff to matter dynamically.  :class:`WireLoad` is
the same table as the stage feels it through the wire: a spring in series with a piecewise-linear
load is piecewise linear in the stage position too, with breakpoints ``X_j + F_j / k_w`` and the
series slopes, so the slider behind the wire is solved exactly (no predictor), and the energy the
gripper and the wire store between two stage positions is exact (:meth:`WireLoad.work`): the
integrator's discrete gradient (:mod:`sensgrip.twin.integrate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sensgrip.design.model import GripperDesign
from sensgrip.errors import InputError, LinkageClosureError, ObjectSizeError, StrokeError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel, graspable_diameters
from sensgrip.units import MM, UM
from sensgrip.validation import require_positive

__all__ = ["DEFAULT_TABLE_STEP", "FORCE_REACH", "GripperLoad", "WireLoad", "tabulate_gripper_load"]

#: largest force [N] the rig can push the gripper slider with, for the table's reach: the TA105's
#: 1.45 A limit (App. B) times the VCM's largest eq 12 force constant ~5 N/A is 7.2 N; 20 N leaves
#: room for the stage's dynamic overshoot.  Only used when the linkage cannot follow the whole stroke
FORCE_REACH = 20.0

#: default grid step of the load table [m]: 10 um, a tenth of the 0.1 mm drive-stiffness interval
#: the thesis found noisy but usable (5.5.6) and ten encoder counts
DEFAULT_TABLE_STEP = 10.0 * UM


@dataclass(frozen=True, slots=True, eq=False)
class GripperLoad:
    """The gripper's quasi-static load on a uniform grid of slider positions.

    Parameters
    ----------
    x : numpy.ndarray
        Uniform grid of slider positions, shape (N,) [m].
    force : numpy.ndarray
        Actuator force the gripper needs at each X, shape (N,) [N].
    stiffness : numpy.ndarray
        Drive stiffness dF/dX of the model at each X, shape (N,) [N/m].
    pose : numpy.ndarray
        Gripper pose code (:class:`~sensgrip.mechanics.contact.Pose`) at each X, shape (N,).
    contact_force : numpy.ndarray
        Normal contact force per finger (r, l) and phalanx (proximal, distal), shape (N, 2, 2) [N].
    design_name : str
        Name of the (right-finger) design.
    disk : Disk or None
        The object, None for free closing.
    onset_proximal, onset_distal : float
        First grid position with a proximal / distal contact force on either finger [m]; inf if
        never.

    Attributes
    ----------
    step : float
        Grid step [m].
    slope : numpy.ndarray
        Segment slopes ``diff(force) / step``, shape (N - 1,) [N/m]: the local stiffness of
        the linear interpolation.
    """

    x: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    pose: np.ndarray
    contact_force: np.ndarray
    design_name: str
    disk: Disk | None
    onset_proximal: float
    onset_distal: float
    step: float = field(init=False)
    slope: np.ndarray = field(init=False)
    # x, force and slope as Python lists for locate(): static_equilibrium's nested bisections
    # call it thousands of times per run, and indexing numpy arrays for one float costs ~4x more
    # (the same doubles, so the same results)
    _lists: tuple[list[float], list[float], list[float]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.x.shape[0] if isinstance(self.x, np.ndarray) and self.x.ndim == 1 else -1
        if n < 2:
            raise InputError(f"GripperLoad: x must be a 1-D grid of at least 2 positions [m], got {self.x!r}")
        for name, shape in (("force", (n,)), ("stiffness", (n,)), ("pose", (n,)), ("contact_force", (n, 2, 2))):
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray) or arr.shape != shape:
                raise InputError(f"GripperLoad: {name} must have shape {shape}, got {getattr(arr, 'shape', arr)!r}")
        if not (np.all(np.isfinite(self.force)) and np.all(np.isfinite(self.contact_force))):
            raise InputError("GripperLoad: force and contact_force must be finite (a rigid object is not tabulable)")
        steps = np.diff(self.x)
        step = float(self.x[-1] - self.x[0]) / (n - 1)
        if not (step > 0 and np.allclose(steps, step, rtol=1e-9, atol=0.0)):
            raise InputError("GripperLoad: x must be strictly increasing and uniformly spaced")
        object.__setattr__(self, "step", step)
        slope = np.diff(self.force) / step
        for name in ("x", "force", "stiffness", "pose", "contact_force"):
            getattr(self, name).setflags(write=False)
        slope.setflags(write=False)
        object.__setattr__(self, "slope", slope)
        object.__setattr__(self, "_lists", (self.x.tolist(), self.force.tolist(), slope.tolist()))

    @property
    def x_min(self) -> float:
        """First grid position [m]."""
        return float(self.x[0])

    @property
    def x_max(self) -> float:
        """Last grid position [m]."""
        return float(self.x[-1])

    def locate(self, x: float) -> tuple[float, float]:
        """Force and local stiffness at one slider position (linear interpolation).

        Parameters
        ----------
        x : float
            Slider position [m], within ``[x_min, x_max]``.

        Returns
        -------
        force : float
            [N].
        stiffness : float
            Slope of the segment holding ``x`` [N/m].

        Raises
        ------
        StrokeError
            If ``x`` lies outside the table.
        """
        xs, fs, ks = self._lists
        if not (xs[0] <= x <= xs[-1]):
            self.check_range(x)  # raises
        j = min(int((x - xs[0]) / self.step), len(ks) - 1)
        k = ks[j]
        return fs[j] + k * (x - xs[j]), k

    def check_range(self, x: float) -> None:
        """Raise :class:`StrokeError` unless ``x_min <= x <= x_max``."""
        if not (self.x_min <= x <= self.x_max):
            raise StrokeError(
                f"the gripper slider reached X = {x / MM:.4g} mm, outside the tabulated load "
                f"[{self.x_min / MM:.4g}, {self.x_max / MM:.4g}] mm of design {self.design_name!r} (its stroke): "
                "the command drives the stage beyond the gripper's stroke"
            )

    def evaluate(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Force, contact forces and pose at many positions (vectorised, for the ground truth).

        Parameters
        ----------
        x : array
            Slider positions within the table [m].

        Returns
        -------
        dict
            ``force`` (n,) [N], ``contact_force`` (n, 2, 2) [N] (linear interpolation) and
            ``pose`` (n,) (the code of the nearest grid point).
        """
        x = np.asarray(x, dtype=float)
        bad = (x < self.x_min) | (x > self.x_max)
        if np.any(bad):
            self.check_range(float(x[np.argmax(bad)]))
        force = np.interp(x, self.x, self.force)
        flat = self.contact_force.reshape(self.x.size, 4)
        cf = np.stack([np.interp(x, self.x, flat[:, j]) for j in range(4)], axis=-1).reshape(x.shape + (2, 2))
        nearest = np.clip(np.rint((x - self.x_min) / self.step).astype(int), 0, self.x.size - 1)
        return {"force": force, "contact_force": cf, "pose": self.pose[nearest]}


@dataclass(frozen=True, slots=True, eq=False)
class WireLoad:
    """The gripper load table as the stage feels it through the wire (a massless series spring).

    With the slider at table position ``u`` and a creep shift ``c`` (the slider sits at
    ``x_g = u + c``), the stage is at ``x = u + c + F(u) / k_w``.  On a segment of the table
    ``F`` is linear in ``u``, so ``F`` is linear in ``y = x - c`` too: breakpoints
    ``y_j = X_j + F_j / k_w`` and slopes ``k_j k_w / (k_j + k_w)`` (the series stiffness).  The
    table's force values are kept (one formula, one place: the kinetostatic model's).

    Parameters
    ----------
    load : GripperLoad
        The table.
    wire_stiffness : float
        Axial stiffness of the wire k_w [N/m].

    Attributes
    ----------
    y : numpy.ndarray
        Breakpoints ``x - c`` at the table's grid points, shape (N,) [m]; increasing while every
        segment slope exceeds ``-k_w`` (checked).
    slope : numpy.ndarray
        Series stiffness of each segment, shape (N - 1,) [N/m].
    """

    load: GripperLoad
    wire_stiffness: float
    y: np.ndarray = field(init=False)
    slope: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.load, GripperLoad):
            raise InputError(f"WireLoad: load must be a GripperLoad, got {type(self.load).__name__}")
        kw = require_positive("WireLoad", "wire_stiffness", self.wire_stiffness, "N/m")
        k = self.load.slope
        if np.any(k <= -kw):
            raise InputError(f"WireLoad: a segment of the table falls faster ({float(np.min(k)):.4g} N/m) than the "
                             f"wire is stiff ({kw:.4g} N/m): the slider behind the wire has no unique position")
        y = self.load.x + self.load.force / kw
        slope = k * kw / (k + kw)  # the series stiffness, as the loop's tangent (twin.integrate)
        y.setflags(write=False)
        slope.setflags(write=False)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "slope", slope)

    def segment(self, y: float) -> int:
        """Index of the segment holding ``y = x - c`` (the last one holds its right end).

        Raises
        ------
        StrokeError
            If ``y`` puts the slider outside the table.
        """
        if not (self.y[0] <= y <= self.y[-1]):
            # the slider position beyond the end: x_g = y - F_end / k_w
            u = float(y - self.load.force[0 if y < self.y[0] else -1] / self.wire_stiffness)
            self.load.check_range(u)
            raise StrokeError(f"the gripper slider left the tabulated load of design {self.load.design_name!r} "
                              f"(stage at y = {y / MM:.6g} mm less the creep shift)")
        return int(min(np.searchsorted(self.y, y, side="right") - 1, self.slope.size - 1))

    def force(self, y: float | np.ndarray) -> float | np.ndarray:
        """Force in the wire with the stage at ``y = x - c`` [N] (linear on each segment).

        ``y`` is a float or an array [m]; outside the table a :class:`StrokeError`.
        """
        if np.ndim(y) == 0:
            j = self.segment(float(y))
            return float(self.load.force[j]) + float(self.slope[j]) * (float(y) - float(self.y[j]))
        y = np.asarray(y, dtype=float)
        outside = (y < self.y[0]) | (y > self.y[-1])
        if np.any(outside):
            self.segment(float(y[np.argmax(outside)]))  # raises
        j = np.minimum(np.searchsorted(self.y, y, side="right") - 1, self.slope.size - 1)
        return self.load.force[j] + self.slope[j] * (y - self.y[j])

    def work(self, y0: float, y1: float) -> float:
        """Energy the gripper and the wire store as the stage moves from ``y0`` to ``y1`` [J].

        The exact integral of the piecewise-linear force, summed segment by segment from ``y0``
        (differences of a running potential would lose the small steps of a substep to round-off).
        """
        if y1 < y0:
            return -self.work(y1, y0)
        j0, j1 = self.segment(y0), self.segment(y1)
        f0 = self.force(y0)
        if j0 == j1:
            return 0.5 * (f0 + self.force(y1)) * (y1 - y0)
        yb, fb = self.y.tolist(), self.load.force.tolist()
        total = 0.5 * (f0 + fb[j0 + 1]) * (yb[j0 + 1] - y0)
        for j in range(j0 + 1, j1):
            total += 0.5 * (fb[j] + fb[j + 1]) * (yb[j + 1] - yb[j])
        return total + 0.5 * (fb[j1] + self.force(y1)) * (y1 - yb[j1])


def tabulate_gripper_load(design: GripperDesign, disk: Disk | None, left: GripperDesign | None = None,
                          x_min: float | None = None, x_max: float | None = None,
                          step: float = DEFAULT_TABLE_STEP) -> GripperLoad:
    """Tabulate the gripper's quasi-static load with :class:`GripperModel` on a uniform grid.

    Parameters
    ----------
    design : GripperDesign
        The (right-finger) design, imperfections already applied.
    disk : Disk or None
        The object; it must be compliant (``stiffness`` set).  None for free closing.
    left : GripperDesign or None
        A different left finger (see :func:`sensgrip.twin.imperfections.rotate_finger`).
    x_min, x_max : float or None
        Grid range [m]; None uses the design's stroke ``-stroke`` / ``+stroke`` (``x_max`` None:
        or less, where the linkage folds under a compliant disk at forces beyond the rig's, see
        :data:`FORCE_REACH`).
    step : float
        Wanted grid step [m]; the grid has ``ceil((x_max - x_min) / step) + 1`` points.

    Returns
    -------
    GripperLoad

    Raises
    ------
    InputError
        For a rigid disk, a bad range or step.
    ObjectSizeError, LinkageClosureError
        From the kinetostatic model (disk too large, linkage cannot follow).
    """
    if disk is not None and disk.rigid:
        raise InputError(
            f"tabulate_gripper_load: the {disk.describe()} is rigid; the twin integrates the load in time and "
            "needs a finite force at every slider position: give the disk a contact stiffness "
            "(Disk(..., stiffness=k), e.g. Imperfections.disk_stiffness)"
        )
    stroke = design.slider.stroke
    lo = -stroke if x_min is None else float(x_min)
    hi = stroke if x_max is None else float(x_max)
    if not (math.isfinite(lo) and math.isfinite(hi) and -stroke <= lo < hi <= stroke):
        raise InputError(
            f"tabulate_gripper_load: need -stroke <= x_min < x_max <= stroke = {stroke / MM:.4g} mm, "
            f"got x_min = {lo!r} m, x_max = {hi!r} m"
        )
    if not (isinstance(step, (int, float)) and math.isfinite(step) and 0 < step <= (hi - lo)):
        raise InputError(f"tabulate_gripper_load: step must be positive and below the range [m], got {step!r}")
    n = math.ceil((hi - lo) / step - 1e-9) + 1
    grid = np.linspace(lo, hi, n)
    model = GripperModel(design, left=left)
    if disk is not None and disk.center is None:
        # refuse an oversized disk before the sweep: continuing the open gripper to X < 0 into a
        # disk it already overlaps ends in a linkage toggle, whose message would hide the cause
        d_min, d_max = graspable_diameters(model)
        if disk.diameter > d_max:
            raise ObjectSizeError(
                f"the {disk.describe()} is too large for design {design.name!r}: the open gripper (X = 0) already "
                f"overlaps it (a centred disk touching the palm must be {d_min / MM:.1f} to {d_max / MM:.1f} mm)"
            )
    symmetric = None if left is None else False
    try:
        result = model.sweep(grid, disk, symmetric=symmetric)
    except LinkageClosureError:
        if disk is None or x_max is not None:
            raise
        # Deep in full contact a compliant disk lets the fingers press on until the linkage folds
        # (the distal phalanx snaps through, at forces far beyond the rig's).  End the table where
        # the rig cannot push: beyond the rigid lock the disk alone resists with at least its
        # stiffness, so X_lock + FORCE_REACH / k_disk bounds every position the stage reaches; a run
        # that goes further still stops with the StrokeError of the table's end.
        lock = model.sweep(grid[grid >= 0.0], Disk(disk.diameter, center=disk.center), symmetric=symmetric)
        x_lock = float(np.max(lock.x))  # the rigid sweep ends (or holds X) at the lock
        hi = min(hi, x_lock + FORCE_REACH / float(disk.stiffness))
        n = math.ceil((hi - lo) / step - 1e-9) + 1
        grid = np.linspace(lo, hi, n)
        result = model.sweep(grid, disk, symmetric=symmetric)
    if result.n != n or not np.array_equal(result.x, grid):
        raise InputError(
            f"tabulate_gripper_load: the sweep of design {design.name!r} returned {result.n} of {n} rows; "
            "the object cannot be tabulated"
        )
    cf = np.array(result.contact_force, dtype=float)
    onsets = []
    for phalanx in (0, 1):
        touching = np.flatnonzero(np.max(cf[:, :, phalanx], axis=1) > 0.0)
        onsets.append(float(grid[touching[0]]) if touching.size else math.inf)
    return GripperLoad(
        x=grid, force=np.array(result.force, dtype=float), stiffness=np.array(result.stiffness, dtype=float),
        pose=np.array(result.pose, dtype=np.int64), contact_force=cf, design_name=design.name, disk=disk,
        onset_proximal=onsets[0], onset_distal=onsets[1],
    )

