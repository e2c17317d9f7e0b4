"""sensgrip's sweep against MuJoCo's statics of the same design: the agreement figures.

What is compared, row by row on the same slider grid (both sweeps stop where a rigid grasp
locks, sensgrip's without ``f_max``):

* actuator force F [N]: sensgrip's ``F = dU*/dX`` against the generalised force MuJoCo's
  forces need on the slide joint (:mod:`sensgrip.crosscheck.statics`);
* drive stiffness K [N/m]: sensgrip's implicit derivative against a Richardson-combined
  central difference of MuJoCo's force on the same contact branch (rows where sensgrip's
  stiffness is finite);
* contact events: the slider position of every touch and lift-off, per finger and segment,
  and whether the two sequences name the same events;
* contact forces [N]: per finger and segment, every row; and in the locked grasp, where the
  slider no longer moves and the actuator force rises from the lock force to twice that
  (sensgrip's force-controlled rows with ``f_max``), against MuJoCo's linear statics at its
  own lock pose (:func:`~sensgrip.crosscheck.statics.locked_contact_forces`).

Contact law.  The comparison uses sensgrip's rigid contact on both sides (gap >= 0, force >= 0,
complementarity) evaluated with MuJoCo's sphere-capsule distance; MuJoCo's own soft contact
would add a penetration proportional to its constraint softness and is the subject of
:mod:`sensgrip.crosscheck.relax`, not of this exactness check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sensgrip.crosscheck.runtime import require_mujoco
from sensgrip.design.model import PHALANX_ROLES, GripperDesign
from sensgrip.errors import InputError
from sensgrip.mechanics import Disk, GripperModel
from sensgrip.units import MM, UM
from sensgrip.validation import require_integer, require_positive

#: default slider grid: the thesis's 401 steps
DEFAULT_STEPS = 401
#: largest grid accepted: MuJoCo's statics cost a few ms a row (benchmarks/crosscheck.py), so
#: this bounds a run to about a minute
MAX_STEPS = 20001


@dataclass(frozen=True, slots=True)
class OnsetComparison:
    """One contact event found by both engines.

    Attributes
    ----------
    finger : str
        ``"r"`` or ``"l"``.
    contact : str
        Contact segment name.
    kind : str
        ``"touch"``, ``"lift_off"`` or ``"lock"`` (contact ``"all"``).
    x_sensgrip, x_mujoco : float
        Slider position of the event [m]; NaN where that engine did not find it.
    """

    finger: str
    contact: str
    kind: str
    x_sensgrip: float
    x_mujoco: float

    @property
    def difference(self) -> float:
        """|x_mujoco - x_sensgrip| [m] (inf when one engine misses the event)."""
        d = abs(self.x_mujoco - self.x_sensgrip)
        return math.inf if math.isnan(d) else d


@dataclass(frozen=True, slots=True)
class CrosscheckResult:
    """Agreement of sensgrip and MuJoCo on one design and disk.

    Attributes
    ----------
    design : str
        Design name.
    diameter : float
        Disk diameter [m].
    rows : int
        Slider positions compared.
    x_end : float
        Last compared slider position [m].
    force_diff : float
        max |F_mujoco - F_sensgrip| [N].
    stiffness_diff : float
        max |K_mujoco - K_sensgrip| [N/m] over rows with finite stiffness.
    contact_force_diff : float
        max |contact force difference| over rows, fingers and segments [N].
    locked_rows : int
        Rows of the locked grasp compared (0 if the grasp does not lock on the grid).
    locked_contact_force_diff : float
        max |contact force difference| over those rows [N].
    onsets : tuple of OnsetComparison
    force_max : float
        Largest actuator force compared [N], for scale.
    mujoco_seconds, sensgrip_seconds : float
        Wall time of each engine's sweep (MuJoCo's includes the stiffness differences) [s].
    mujoco_version : str
    """

    design: str
    diameter: float
    rows: int
    x_end: float
    force_diff: float
    stiffness_diff: float
    contact_force_diff: float
    locked_rows: int
    locked_contact_force_diff: float
    onsets: tuple[OnsetComparison, ...]
    force_max: float
    mujoco_seconds: float
    sensgrip_seconds: float
    mujoco_version: str

    @property
    def onset_diff(self) -> float:
        """Largest event position difference [m] (inf if the event lists differ, 0 without events)."""
        return max((o.difference for o in self.onsets), default=0.0)

    @property
    def events_agree(self) -> bool:
        """Both engines found the same touch and lift-off events."""
        return all(math.isfinite(o.difference) for o in self.onsets)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready summary: SI values with the unit in the key."""
        return {
            "design": self.design, "diameter_m": self.diameter, "rows": self.rows, "x_end_m": self.x_end,
            "max_force_diff_n": self.force_diff, "max_stiffness_diff_n_per_m": self.stiffness_diff,
            "max_onset_diff_m": self.onset_diff if math.isfinite(self.onset_diff) else None,
            "max_contact_force_diff_n": self.contact_force_diff, "locked_rows": self.locked_rows,
            "max_locked_contact_force_diff_n": self.locked_contact_force_diff, "events_agree": self.events_agree,
            "force_max_n": self.force_max, "mujoco_seconds": self.mujoco_seconds,
            "sensgrip_seconds": self.sensgrip_seconds, "mujoco_version": self.mujoco_version,
            "onsets": [{"finger": o.finger, "contact": o.contact, "kind": o.kind,
                        "x_sensgrip_m": None if math.isnan(o.x_sensgrip) else o.x_sensgrip,
                        "x_mujoco_m": None if math.isnan(o.x_mujoco) else o.x_mujoco} for o in self.onsets],
        }


def phalanx_slot(design: GripperDesign, index: int) -> int:
    """Column of contact segment ``index`` in a sweep's ``contact_force[:, finger, :]``.

    sensgrip's result holds one column per phalanx role in :data:`PHALANX_ROLES` order
    (proximal, distal); a segment goes to the column of its declared role.
    """
    return PHALANX_ROLES.index(design.contacts[index].role)


def crosscheck(design: GripperDesign, diameter: float, *, x_max: float | None = None,
               steps: int = DEFAULT_STEPS) -> CrosscheckResult:
    """Compare sensgrip's sweep with MuJoCo's statics for a centred rigid disk.

    Parameters
    ----------
    design : GripperDesign
    diameter : float
        Disk diameter d [m]; the disk is centred and touches the palm (sensgrip's default).
    x_max : float or None
        Last slider position [m]; None: the design's stroke.
    steps : int
        Slider positions from 0 to ``x_max``.

    Returns
    -------
    CrosscheckResult

    Raises
    ------
    MissingDependencyError
        MuJoCo is not installed.
    InputError, ObjectSizeError, StrokeError
        Bad grid or a disk the gripper cannot grasp (sensgrip's checks).
    """
    mujoco = require_mujoco()
    from sensgrip.crosscheck.statics import MujocoStatics, locked_contact_forces, sweep_statics  # needs mujoco

    steps = require_integer("crosscheck", "steps", steps, low=2, high=MAX_STEPS)
    x_max = design.slider.stroke if x_max is None else require_positive("crosscheck", "x_max", x_max, "m")
    disk = Disk(diameter)
    x = np.linspace(0.0, x_max, steps)

    model = GripperModel(design)
    t0 = time.perf_counter()
    ref = model.sweep(x, disk)
    t1 = time.perf_counter()
    centre = tuple(float(c) for c in disk.centre_xy)
    solver = MujocoStatics(design, centre, disk.radius)
    mj = sweep_statics(solver, x)
    t2 = time.perf_counter()

    n = min(ref.x.size, mj.x.size)
    if n == 0 or not np.array_equal(ref.x[:n], mj.x[:n]):
        raise InputError(f"crosscheck of {design.name!r}: the two sweeps share no slider grid rows")
    force_diff = float(np.max(np.abs(mj.force[:n] - ref.force[:n])))
    finite = np.isfinite(ref.stiffness[:n])
    stiffness_diff = float(np.max(np.abs(mj.stiffness[:n][finite] - ref.stiffness[:n][finite]), initial=0.0))
    contact_diff = 0.0
    for k, cg in enumerate(solver.mjcf.contacts):
        ref_cf = ref.contact_force[:n, 0 if cg.finger == "r" else 1, phalanx_slot(design, cg.index)]
        contact_diff = max(contact_diff, float(np.max(np.abs(mj.contact_force[:n, k] - ref_cf))))

    # Pair the events: the i-th (finger, segment, kind) event of one engine with the other's i-th.
    locked_rows, locked_diff = 0, 0.0
    lock = next((e for e in ref.events if e.kind == "lock"), None)
    if lock is not None and mj.lock is not None:
        held = model.sweep(x, disk, f_max=2.0 * lock.force)
        rows = ~np.isfinite(held.stiffness)  # the force-controlled rows after the lock (K = inf)
        nu = locked_contact_forces(solver, mj.lock, mj.lock_active, held.force[rows])
        for k, cg in enumerate(solver.mjcf.contacts):
            ref_cf = held.contact_force[rows, 0 if cg.finger == "r" else 1, phalanx_slot(design, cg.index)]
            locked_diff = max(locked_diff, float(np.max(np.abs(nu[:, k] - ref_cf), initial=0.0)))
        locked_rows = int(rows.sum())

    names = [c.name for c in design.contacts]
    found: dict[tuple[str, str, str, int], list[float]] = {}
    for side, events in ((0, [(e.finger, _label(e.contact), e.kind, e.x) for e in ref.events]),
                         (1, [(e.finger, "all" if e.contact < 0 else names[e.contact], e.kind, e.x)
                              for e in mj.events])):
        counts: dict[tuple[str, str, str], int] = {}
        for finger, contact, kind, xe in events:
            key = (finger, contact, kind)
            i = counts.get(key, 0)
            counts[key] = i + 1
            found.setdefault((*key, i), [math.nan, math.nan])[side] = float(xe)
    onsets = tuple(OnsetComparison(finger=k[0], contact=k[1], kind=k[2], x_sensgrip=v[0], x_mujoco=v[1])
                   for k, v in sorted(found.items(),
                                      key=lambda kv: (float(np.nanmin(kv[1])), kv[0][2] == "lock", kv[0])))
    return CrosscheckResult(
        design=design.name, diameter=float(diameter), rows=int(n), x_end=float(ref.x[n - 1]), force_diff=force_diff,
        stiffness_diff=stiffness_diff, contact_force_diff=contact_diff, locked_rows=locked_rows,
        locked_contact_force_diff=locked_diff, onsets=onsets,
        force_max=float(np.max(np.abs(ref.force[:n]))), mujoco_seconds=t2 - t1, sensgrip_seconds=t1 - t0,
        mujoco_version=str(mujoco.__version__))


def _label(contact: object) -> str:
    """A sensgrip event's contact as text: its name, or the lower-case name of a role enum."""
    return contact if isinstance(contact, str) else str(getattr(contact, "name", contact)).lower()


def format_agreement(results: list[CrosscheckResult]) -> list[str]:
    """The agreement table, one line per design (units in the header)."""
    head = (f"{'design':<16} {'d [mm]':>7} {'rows':>5} {'max|F| [N]':>10} {'max|dF| [N]':>11} "
            f"{'max|dK| [N/m]':>13} {'onsets [um]':>11} {'max|dFc| [N]':>12} {'locked dFc [N]':>14} {'events':>7}")
    lines = [head]
    for r in results:
        onset = f"{r.onset_diff / UM:11.3g}" if math.isfinite(r.onset_diff) else f"{'differ':>11}"
        lines.append(f"{r.design:<16} {r.diameter / MM:7.2f} {r.rows:5d} {r.force_max:10.4g} {r.force_diff:11.2e} "
                     f"{r.stiffness_diff:13.2e} {onset} {r.contact_force_diff:12.2e} "
                     f"{r.locked_contact_force_diff:14.2e} "
                     f"{'same' if r.events_agree else 'DIFFER':>7}")
    return lines
