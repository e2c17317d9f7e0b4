"""Which finger asymmetry and which run-to-run cause give Table 5's regions and III.A's shape?

Run::

    python benchmarks/repeatability_shape.py              # 6 seeds (~7 min on a loaded 2-core machine)
    python benchmarks/repeatability_shape.py --seeds 12

Targets (thesis): Table 5, transition region I (no contact -> half contact) 0.78 mm measured, region II
(half -> full contact) 0.11 mm (mean of 90/92/94 mm; the simulation gave 0.01 / 0.01 mm).  III.A, 14 runs
on the 94 mm disk: the spread of X at equal current is at most +-0.018 mm, rises "if the proximal phalanx
makes contact" and "this does not apply to the distal phalanx contact moment"; at 0.4 A it is +-0.0128 mm
(+-0.0079 N through eq 19, 71 % of the maximum).  Acceptance of a pair (asymmetry + run-to-run cause):
region I 0.78 mm +-25 %, region II 0.11 mm +-50 %, free < proximal, distal <= proximal, max 0.018 mm +-25 %.

Part 1, the asymmetry (kinetostatic model, :class:`~sensgrip.mechanics.sweep.GripperModel`, the twin's
right finger: nominal preset with imperfection (a)).  Every hypothesis is sized for region I = 0.78 mm
at 92 mm, the twin's rule for the whole-finger rotation (imperfection (b)), and then measured on
90/92/94 mm two ways:

* onsets: region I = left minus right proximal onset, region II = left minus right distal onset, each
  finger swept alone on a rigid disk (:func:`~sensgrip.twin.imperfections.proximal_onset`'s sweep);
* drive stiffness, as the thesis reads Table 5 (Fig. 14): both fingers on the twin's compliant disk
  (eq 21, ``Imperfections.disk_stiffness``), the 10-90 % width of the rise of K = dF/dX from its free
  value to the largest value before the first distal touch (region I), and from its value just before
  that touch to its value at 4 N
  (III.B's full scale, region II).  With a rigid disk the first finger to lock stops the slider, so the
  second finger's distal onset is reached only by pressing the first one into the disk: region II by
  the drive stiffness is the first lock's rise unless the second lock lies within the disk's give.

Hypotheses: (A) the twin's whole-finger rotation about H1; (B) one left hinge stiffer or softer (the
Discussion's "deviation in the hinge thickness", K ~ t^3 by eq 14), reported at a factor 3 and 1/3;
(C) the left proximal contact surface set back by ``e`` along its normal (a print or assembly offset
of the phalanx face); (D) rotation and set-back together, solved for region I 0.78 mm and region II
0.11 mm (onsets, 92 mm).

Part 2, the run-to-run cause (III.A shape).  The twin's causes are measured on the twin itself by
``benchmarks/repeatability_causes.py`` (placement per run, inherited creep).  Here every cause is
screened quasi-statically: for each of the 14 runs the load curve F(X) of that run's as-built state
(two fingers, compliant disk) is swept, X at each commanded current solves ``K_f(X) I = k_s X + F(X)``
(eq 12's force constant, the stage's measured stiffness; no dynamics, no noise, no hysteresis), and the
runs are written into a copy of a twin Repeatability log (the commanded sine, its run table) so that
``benchmarks/twin_figures.py``'s :func:`repeatability_figures` - the function behind the twin's III.A
rows - measures them.  Without noise the free spread is exactly zero unless the cause acts there.  The
default twin's row is printed beside its screen as the check that the screen reproduces the twin.

Causes (each drawn per run from a seeded stream; sizes are stated assumptions, the shape of a small
linear cause does not depend on its size, only the max row does):

* lateral placement of the fixed disk, N(0, 10 um) (imperfection (e) as the twin holds it);
* the same on a laterally compliant mount, 1e3 N/m: the fingers push the disk sideways and centre it
  (II.G2's "fixed" disk with play; assumed: a printed disk on a pin in a printed palm);
* axial placement, N(0, 10 um): the disk not always flush against the palm;
* hinge modulus per run, N(0, 1 %) on every hinge of both fingers (PA12 near its glass transition,
  Tg ~ 43 degC, softens by of the order of a per cent per kelvin; assumed: the stage and coil warm the
  printed part run to run by a kelvin or so).

Parts 3 and 4 put the disk on the compliant mount for the one asymmetry that narrows region II (D):
part 3 keeps D's sizes from the fixed disk and tries three mount stiffnesses, part 4 solves D's two
sizes again with the 1e3 N/m mount in (the mount lets the first finger push the disk towards the
second, which shortens region I), and each sizes the placement for a median largest spread of 18 um.

Measured (6 seeds, ``python benchmarks/repeatability_shape.py``, on the stop that added it; regions in
mm, spreads in um as median (worst)):

Part 1, regions I / II, mean of 90/92/94 mm (Table 5: 0.78 / 0.11):

| hypothesis | size | onsets | drive stiffness |
|---|---|---|---|
| A rotation about H1 (twin) | alpha 0.0190 rad | 0.780 / 0.947 | 0.779 / 0.001 |
| B one left hinge x3 or x1/3 (H1, H3, H4, H5) | t x1.44 / x0.69 | I at most 0.371 (H1 x3); II 0.000 | - |
| C proximal face set back | e 0.549 mm | 0.780 / -0.255 | 0.779 / 0.057 (0.002, 0.000, 0.168) |
| D rotation + face set back | alpha 0.0057 rad, e 0.382 mm | 0.780 / 0.106 | 0.779 / 0.051 (0.040, 0.112, 0.002) |

* A: the rotated finger reaches its distal contact 0.95 mm after the right one, so the right finger's
  lock stops the slider with the left finger in half contact; by the drive stiffness region II is that
  single lock's rise (1-2 um on the 3e4 N/m disk), below even the simulation's 0.01 mm, and the
  package's detector finds no region II on the twin's logs at all (below).  A rigid
  rotation is consistent with Table 5's region I and not with region II (neither 0.95 nor 0.001 mm).
* B: a hinge's stiffness (or, by the same argument, its stress-free angle) moves only the free closing
  path: once the proximal phalanx rests on the disk the finger's one freedom is taken and the distal
  path is kinematic in X, so region II is exactly zero; and even a factor 3 (a hinge 44 % too thick)
  delays the proximal contact by at most 0.57 mm (90 mm), 0.37 mm on the mean.
* C moves the distal contact the other way (the set-back finger locks 0.17-0.35 mm first); D, the
  rotation and the set-back together, gives both onset regions (by construction at 92 mm), but on the
  twin's disk the second lock lies within 4 N only on 90/92 mm.

Part 2, III.A on the 94 mm disk (thesis: max 18, rising at the proximal contact and not after the
distal one, 12.8 at 0.4 A); columns before contact / proximal / after distal / largest / 0.4 A, then
the seeds with free < proximal >= distal and with the largest within 25 % of 18 um:

| asymmetry | cause | spread | shape | size |
|---|---|---|---|---|
| A | twin default, simulated | 1.0 / 10.8 (13.0) / 19.2 (23.5) / 19.2 (23.5) / 6.0 (11.0) | 0 of 6 | 5 of 6 |
| A | twin, placement 10 um alone, simulated | 1.0 / 10.8 (12.5) / 16.5 (21.0) / 16.5 (21.0) / 2.5 (3.5) | 0 of 6 | 6 of 6 |
| A | lateral placement 10 um, fixed disk | 0.0 / 5.3 (7.6) / 9.6 (13.8) / 9.6 (13.8) / 0.6 (0.9) | 0 of 6 | 1 of 6 |
| A | the same on a 1e3 N/m mount | 0.0 / 4.2 (5.9) / 5.3 (7.2) / 5.3 (7.2) / 0.2 (0.3) | 0 of 6 | 0 of 6 |
| A | axial placement 10 um | 0.0 / 1.9 (2.2) / 11.5 (13.8) / 11.5 (13.8) / 2.8 (3.3) | 0 of 6 | 1 of 6 |
| A | hinge modulus 1 % per run | 4.9 (5.2) / 5.9 (6.3) / 24.3 (25.8) / 24.4 (25.9) / 8.9 (9.5) | 0 of 6 | 2 of 6 |
| D | lateral placement 10 um, fixed disk | 0.0 / 5.3 (7.6) / 9.6 (13.8) / 9.6 (13.8) / 0.5 (0.7) | 0 of 6 | 1 of 6 |
| D | the same on a 1e3 N/m mount | 0.0 / 4.2 (5.9) / 3.9 (5.9) / 4.2 (5.9) / 0.1 (0.2) | 5 of 6 | 0 of 6 |
| D | axial placement 10 um | 0.0 / 1.9 (2.3) / 11.5 (13.8) / 11.5 (13.8) / 2.7 (3.2) | 0 of 6 | 1 of 6 |
| D | hinge modulus 1 % per run | 4.8 (5.1) / 5.9 (6.3) / 23.9 (25.4) / 24.3 (25.8) / 9.0 (9.6) | 0 of 6 | 2 of 6 |

The screen reproduces the twin's verdict for the twin's own cause (placement on a fixed disk: distal
1.8x proximal on the screen, 1.5x on the twin), at about half the twin's size (the twin adds the stage's
dynamics and ringdown at the lock, the encoder's counts and the creep).

Part 3, D on a mount (D's fixed-disk sizes): regions on the mount, drive stiffness, mean:

| mount | regions I / II | placement for 18 um | spread at that placement | shape | size |
|---|---|---|---|---|---|
| 3e2 N/m | 0.502 / 0.038 | 60 um | 0.0 / 14.1 / 11.7 / 14.1 / 0.2 | 6 of 6 | 3 of 6 |
| 1e3 N/m | 0.608 / 0.022 | 37 um | 0.0 / 17.9 / 13.2 / 17.9 / 0.7 | 6 of 6 | 4 of 6 |
| 3e3 N/m | 0.705 / 0.040 | 23 um | 0.0 / 11.9 / 17.0 / 17.0 / 0.7 | 0 of 6 | 4 of 6 |

Part 4, D re-solved on the 1e3 N/m mount (alpha 0.0109 rad, e 0.423 mm): regions by the drive
stiffness 0.805 / 0.090, 0.815 / 0.105, 0.830 / 0.110 mm at 90 / 92 / 94 mm (mean 0.817 / 0.102, within
Table 5's bands); III.A with the placement sized for 18 um (32 um): 0.0 / 12.4 (15.6) / 13.8 (17.0) /
13.8 (17.0) / 0.6 (0.8), shape 0 of 6, size 3 of 6.

Part 5, D on the softer 3e2 N/m mount, 92 mm, alpha 0.011-0.021 rad and e 0.4-0.5 mm: region I by the
drive stiffness 0.655-0.99 mm, region II 0.000-0.015 mm throughout (the second finger's distal contact
0.05 mm after the first's at most, or never reached): where the mount is soft enough for the shape,
region II cannot reach Table 5's 0.11 mm.

The twin itself (A), Experiment 2 through the package's detector (6 seeds): region I 0.66-0.90 mm
where a pass shows it; region II on none of the 18 grasps, and the left finger never touches with
its distal phalanx - the twin has no region II to compare with Table 5's 0.11 mm.

Answers:

1. A rigid finger rotation gives region I and not region II.  An asymmetry that acts on the springs
   only (a hinge's stiffness or stress-free angle) gives region II = 0 exactly and, at a plausible size,
   too little region I.  Table 5 needs a geometric asymmetry of the post-contact path as well: the
   rotation plus a proximal-face set-back of ~0.4 mm (D) gives both regions (0.78 / 0.11 mm), with or
   without the mount once re-solved; 0.4 mm is large for an SLS print (assumed tolerance +-0.1-0.3 mm).
2. No cause screened gives the thesis's shape together with Table 5's regions.  The one that lowers
   the spread after the distal touch is a disk that the fingers centre on a compliant mount, and only
   when the two fingers lock close together: with D's fixed-disk sizes on a 3e2-1e3 N/m mount the shape
   holds in 6 of 6 seeds - but the mount shortens region II to 0.02-0.04 mm.  Re-solved for Table 5's
   0.11 mm on the mount, the fingers lock 0.11 mm apart again and the distal spread is back above the
   proximal one (13.8 against 12.4 um, 0 of 6); on a softer mount region II stays at 0.015 mm or less
   whatever D's sizes (part 5).  The regions and the shape pull against each other in
   this model: a region II of 0.11 mm means one finger locks while the other still moves, and then any
   lateral placement moves the lock.  The hinge modulus (the cause that acts through half contact and
   the only one near the thesis's 0.4 A spread, 8.9 um) grows with the gripper's force up to the lock,
   where it is largest; the axial placement moves both proximal onsets the same way and the lock
   further (11.5 against 1.9 um).
   No pair meets the acceptance, so the twin is not changed (issue 8 §4, a valid outcome).  Every
   screened cause but the modulus leaves 0.4 A (both fingers in half contact, X = 2.05 mm) at or below
   1 um: the thesis's 12.8 um there (71 % of the maximum) asks for a cause that acts through half
   contact without growing towards the lock, which none of these does.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from repeatability_causes import VARIANTS  # noqa: E402
from twin_figures import measured_force, repeatability_figures  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.design import load_design  # noqa: E402
from sensgrip.design.model import GripperDesign  # noqa: E402
from sensgrip.design.stage import load_stage  # noqa: E402
from sensgrip.devices.vcm import VcmParams, vcm_force  # noqa: E402
from sensgrip.estimation.pose import detect_contact_onsets  # noqa: E402
from sensgrip.experiments import Grasp, Repeatability, run  # noqa: E402
from sensgrip.experiments.runner import split_runs  # noqa: E402
from sensgrip.io.log import Log  # noqa: E402
from sensgrip.mechanics.contact import Disk  # noqa: E402
from sensgrip.mechanics.sweep import GripperModel  # noqa: E402
from sensgrip.twin.imperfections import (  # noqa: E402
    Imperfections,
    finger_rotation_for_onset_delay,
    rotate_finger,
    scale_hinge_stiffness,
)
from sensgrip.twin.simulate import prepare_fingers, stage_params_from_design  # noqa: E402
from sensgrip.units import MM, UM  # noqa: E402

REGION_I = 0.78 * MM  # [m] Table 5, experiment, mean of 90/92/94 mm
REGION_II = 0.11 * MM  # [m] Table 5, experiment, mean
SPREAD_MAX = 0.018 * MM  # [m] III.A, Fig. 11b
DIAMETERS_MM = (90.0, 92.0, 94.0)  # Table 5
REFERENCE_MM = 92.0  # Table 5's middle disk, the twin's spread_reference_diameter
FULL_SCALE_FORCE = 4.0  # [N] III.B: "full-scale of an actuator force at 4 N"
ONSET_GRID = np.linspace(0.0, 10.0 * MM, 201)  # events are located exactly between grid points
FINE_STEP = 2.0 * UM  # [m] grid of the drive-stiffness widths (the penalty transition is 1 um)
REPEAT_DISK_MM = 94.0  # III.A

IMP = Imperfections()


@dataclass(frozen=True, slots=True)
class Hypothesis:
    """One finger asymmetry: both fingers as built, its size in words and its parameters."""

    right: GripperDesign
    left: GripperDesign
    size: str
    params: tuple[float, ...] = ()


# -- part 1: asymmetry hypotheses --------------------------------------------------------------

def with_face_points(design: GripperDesign, setback: float) -> GripperDesign:
    """The design with its proximal contact surface moved ``setback`` away from the object along its
    normal, on two new points of the proximal body (a contact must start on a named point of its body).

    Both fingers of a model need the same point names, so the right finger gets them with setback 0.
    """
    contacts, pts, bodies = [], dict(design.points), dict(design.bodies)
    for c in design.contacts:
        if str(c.role) == "proximal" or getattr(c.role, "value", None) == "proximal":
            (sx, sy), (ex, ey) = c.start, c.end
            length = math.hypot(ex - sx, ey - sy)
            nx, ny = -(ey - sy) / length, (ex - sx) / length
            if ny > 0.0:  # the object side of a right finger faces the centre line (y decreasing)
                nx, ny = -nx, -ny
            start, end = (sx - nx * setback, sy - ny * setback), (ex - nx * setback, ey - ny * setback)
            pts["face0"], pts["face1"] = start, end
            bodies[c.body] = tuple(bodies[c.body]) + ("face0", "face1")
            c = dataclasses.replace(c, start=start, end=end)
        contacts.append(c)
    return dataclasses.replace(design, contacts=tuple(contacts), points=pts, bodies=bodies,
                               name=f"{design.name}+face{setback / UM:.0f}um")


def with_hinge_factor(design: GripperDesign, hinge: str, factor: float) -> GripperDesign:
    """The design with one hinge's stiffness multiplied by ``factor``."""
    hinges = tuple(dataclasses.replace(h, stiffness=h.stiffness * factor) if h.name == hinge else h
                   for h in design.hinges)
    return dataclasses.replace(design, hinges=hinges, name=f"{design.name}+{hinge}x{factor:.3g}")


def single_onsets(design: GripperDesign, diameter: float) -> tuple[float, float]:
    """Proximal and distal onset of ``design`` swept alone (both fingers alike) on a rigid centred disk [m]."""
    r = GripperModel(design).sweep(ONSET_GRID, Disk(diameter))
    return float(r.onsets("proximal", "r")[0]), float(r.onsets("distal", "r")[0])


def regions_by_onset(right: GripperDesign, left: GripperDesign, diameter: float) -> tuple[float, float]:
    """(region I, region II) as left minus right onsets, each finger alone [m]."""
    pr, dr = single_onsets(right, diameter)
    pl, dl = single_onsets(left, diameter)
    return pl - pr, dl - dr


def _rise_width(x: np.ndarray, k: np.ndarray, lo: float, hi: float) -> float:
    """10-90 % width of the rise of ``k`` from ``lo`` to ``hi`` along ``x`` (first crossings) [m]."""
    frac = (k - lo) / (hi - lo)
    return float(x[np.argmax(frac >= 0.9)] - x[np.argmax(frac >= 0.1)])


def regions_by_stiffness(right: GripperDesign, left: GripperDesign, diameter: float) -> tuple[float, float]:
    """(region I, region II) as 10-90 % widths of the drive-stiffness rises, both fingers, compliant disk [m]."""
    model = GripperModel(right, left=left)
    rigid = model.sweep(ONSET_GRID, Disk(diameter), symmetric=False)
    first_touch = min(e.x for e in rigid.events)
    x_lock = float(np.max(rigid.x))  # the rigid sweep holds X at the first lock
    grid = np.arange(first_touch - 0.2 * MM, x_lock + 0.25 * MM, FINE_STEP)
    r = model.sweep(grid, Disk(diameter, stiffness=IMP.disk_stiffness, transition=IMP.disk_transition),
                    symmetric=False)
    k, cf = r.stiffness, r.contact_force
    distal = np.flatnonzero(np.max(cf[:, :, 1], axis=1) > 0.0)
    j_d = int(distal[0])
    # region I rises to the plateau reached once both proximal phalanges touch, which then drifts
    # down with X: its top is the largest K before the first distal touch
    k_free = float(k[0])
    width_i = _rise_width(r.x[:j_d], k[:j_d], k_free, float(np.max(k[:j_d - 3])))
    k_half = float(k[j_d - 3])  # a few rows before the first distal touch
    top = np.flatnonzero(r.force >= FULL_SCALE_FORCE)
    j_top = int(top[0]) if top.size else r.n - 1
    width_ii = _rise_width(r.x[j_d - 3:j_top + 1], k[j_d - 3:j_top + 1], k_half, float(k[j_top]))
    return width_i, width_ii


def _secant(f: Callable[[float], float], a0: float, a1: float, tol: float = 1e-7, n: int = 20) -> float:
    f0, f1 = f(a0), f(a1)
    for _ in range(n):
        if abs(f1) <= tol:
            return a1
        a0, a1, f0 = a1, a1 - f1 * (a1 - a0) / (f1 - f0), f1
        f1 = f(a1)
    raise RuntimeError(f"secant did not converge (last residual {f1:.3g})")


def asymmetries(right: GripperDesign) -> dict[str, Hypothesis]:
    """name -> hypothesis, every hypothesis of part 1."""
    d_ref = REFERENCE_MM * MM
    out: dict[str, Hypothesis] = {}
    alpha = finger_rotation_for_onset_delay(right, d_ref, REGION_I)
    out["A rotation about H1 (twin)"] = Hypothesis(right, rotate_finger(right, alpha), f"alpha = {alpha:.4f} rad",
                                                   (alpha,))
    for hinge in ("H1", "H3", "H4", "H5"):
        for factor in (3.0, 1.0 / 3.0):
            out[f"B {hinge} x{factor:.2g}"] = Hypothesis(right, with_hinge_factor(right, hinge, factor),
                                                        f"t x{factor ** (1 / 3):.2f} (eq 14)", (factor,))
    r0 = with_face_points(right, 0.0)

    def delay_face(e: float) -> float:
        return regions_by_onset(r0, with_face_points(right, e), d_ref)[0] - REGION_I

    e = _secant(delay_face, 0.3 * MM, 0.6 * MM)
    out["C proximal face set back"] = Hypothesis(r0, with_face_points(right, e), f"e = {e / MM:.3f} mm", (e,))

    # D: alpha and e for region I 0.78 and region II 0.11 mm (onsets, 92 mm); Newton with a
    # finite-difference Jacobian from the rotation-only solution
    def residual(p: np.ndarray) -> np.ndarray:
        left = with_face_points(rotate_finger(right, float(p[0])), float(p[1]))
        ri, rii = regions_by_onset(r0, left, d_ref)
        return np.array([ri - REGION_I, rii - REGION_II])

    p = np.array([alpha, 0.1 * MM])
    for _ in range(12):
        res = residual(p)
        if np.max(np.abs(res)) < 1e-7:
            break
        h = np.array([1e-4, 1e-6])
        jac = np.column_stack([(residual(p + np.eye(2)[k] * h[k]) - res) / h[k] for k in range(2)])
        p = p - np.linalg.solve(jac, res)
    out["D rotation + face set back"] = Hypothesis(
        r0, with_face_points(rotate_finger(right, float(p[0])), float(p[1])),
        f"alpha = {p[0]:.4f} rad, e = {p[1] / MM:.3f} mm", (float(p[0]), float(p[1])))
    return out


def part1(right: GripperDesign) -> dict[str, Hypothesis]:
    hyps = asymmetries(right)
    print("## Part 1: asymmetry -> Table 5 regions I / II [mm] (thesis 0.78 / 0.11; each sized for I at 92 mm)")
    print("| hypothesis | size | onsets I / II at 90, 92, 94 mm | mean I / II | drive stiffness I / II at 90, 92, 94 mm "
          "| mean I / II | within I +-25 %, II +-50 % |")
    print("|---|---|---|---|---|---|---|")
    for name, hyp in hyps.items():
        r, left, size = hyp.right, hyp.left, hyp.size
        by_onset = [regions_by_onset(r, left, dd * MM) for dd in DIAMETERS_MM]
        mi, mii = (statistics.fmean(v[k] for v in by_onset) for k in (0, 1))
        if name.startswith("B"):  # a hinge factor does not reach region I: the stiffness widths say nothing new
            stiff, si, sii = None, math.nan, math.nan
        else:
            stiff = [regions_by_stiffness(r, left, dd * MM) for dd in DIAMETERS_MM]
            si, sii = (statistics.fmean(v[k] for v in stiff) for k in (0, 1))
        ok = abs(si - REGION_I) <= 0.25 * REGION_I and abs(sii - REGION_II) <= 0.5 * REGION_II
        fmt = lambda pairs: ", ".join(f"{a / MM:.3f}/{b / MM:.3f}" for a, b in pairs)  # noqa: E731
        print(f"| {name} | {size} | {fmt(by_onset)} | {mi / MM:.3f}/{mii / MM:.3f} | "
              f"{'-' if stiff is None else fmt(stiff)} | {'-' if stiff is None else f'{si / MM:.3f}/{sii / MM:.3f}'} | "
              f"{'yes' if ok else 'no'} |",
              flush=True)
    return hyps


def twin_regions(seeds: int) -> None:
    """The twin's own Experiment 2 logs through the package's detector (eq 19 force, measured X)."""
    backend = TwinBackend()
    print("\ntwin default (A), Experiment 2 through detect_contact_onsets (either path; c clamping, r releasing); "
          "per disk: region I widths [mm], grasps with a region II, grasps where the left finger touches with its "
          "distal phalanx")
    for dd in DIAMETERS_MM:
        widths, n_ii, n_left = [], 0, 0
        for seed in range(seeds):
            log = run(Grasp(diameter=dd * MM), backend, seed=seed)
            res = detect_contact_onsets(log.time, measured_force(log), log.channel("x_act_m"))
            widths += [f"{r.width / MM:.3f}{str(getattr(r.path, 'value', r.path))[0]}"
                       for r in res.transition_regions if int(r.pose) == 1]
            n_ii += any(int(r.pose) == 2 for r in res.transition_regions)
            n_left += bool(np.max(log.ground_truth("true_f_distal_l_n")) > 0.0)
        print(f"  {dd:.0f} mm: region I " + (", ".join(widths) or "none")
              + f"; region II on {n_ii} of {seeds}; left distal touch on {n_left} of {seeds}", flush=True)


# -- part 2: run-to-run causes, quasi-static screen --------------------------------------------

X_GRID = np.arange(-3.5 * MM, 4.4 * MM, 5.0 * UM)  # [m] the sine's -0.4..1.4 A on the 94 mm disk
STAGE_K = stage_params_from_design(load_stage()).stiffness  # [N/m] 5.5.5 measured guide stiffness
VCM = VcmParams()
LATERAL_STD = 10.0 * UM  # [m] the twin's imperfection (e)
AXIAL_STD = 10.0 * UM  # [m] assumed, as the lateral
MOUNT_STIFFNESS = 1.0e3  # [N/m] assumed: printed disk on a pin with play
MODULUS_STD = 0.01  # [-] assumed: ~1 K of hinge temperature run to run near PA12's Tg


def _sweep(right: GripperDesign, left: GripperDesign, centre: tuple[float, float],
           diameter: float = REPEAT_DISK_MM * MM, grid: np.ndarray = X_GRID,
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(force, lateral force on the disk, contact forces) on ``grid``, two fingers, compliant disk."""
    disk = Disk(diameter, center=centre, stiffness=IMP.disk_stiffness, transition=IMP.disk_transition)
    r = GripperModel(right, left=left).sweep(grid, disk, symmetric=False)
    n = np.asarray(disk.centre_xy) - r.contact_point
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    lateral = np.sum(r.contact_force * n[..., 1], axis=(1, 2))  # on the disk, +y [N]
    return np.array(r.force), lateral, np.array(r.contact_force)


class MobileDisk:
    """Load curves of a disk on a lateral spring mount: the disk sits where the fingers' lateral push
    balances the mount, ``L(X, y) = k_m (y - y_rest)``, found on a grid of fixed-disk sweeps (energy is
    stationary in y there, so the drive force is the fixed-disk force at that y).

    Only the mount's lateral spring: the disk stays against the palm axially, as imperfection (e).
    """

    def __init__(self, right: GripperDesign, left: GripperDesign, stiffness: float,
                 diameter: float = REPEAT_DISK_MM * MM, grid: np.ndarray = X_GRID) -> None:
        self.y = np.arange(-1.2 * MM, 0.4 * MM + 1e-12, 20.0 * UM)
        self.grid = grid
        tabs = [_sweep(right, left, (0.5 * diameter, float(y)), diameter, grid) for y in self.y]
        self.force = np.array([t[0] for t in tabs])
        self.lateral = np.array([t[1] for t in tabs])
        self.contact = np.array([t[2] for t in tabs])
        self.k = stiffness

    def load(self, rest: float) -> tuple[np.ndarray, np.ndarray]:
        """(force, contact forces) on the grid with the mount's rest at lateral ``rest`` [m]."""
        resid = self.lateral - self.k * (self.y[:, None] - rest)  # decreasing in y at every X
        f = np.empty(self.grid.size)
        c = np.empty((self.grid.size, 2, 2))
        for j in range(self.grid.size):
            r = resid[:, j]
            roots = np.flatnonzero((r[:-1] > 0.0) & (r[1:] <= 0.0))
            if roots.size != 1:
                raise RuntimeError(f"MobileDisk: {roots.size} lateral equilibria at X = {self.grid[j] / MM:.3f} mm "
                                   "on the y grid (widen it)")
            k = int(roots[0])
            w = r[k] / (r[k] - r[k + 1])
            f[j] = (1 - w) * self.force[k, j] + w * self.force[k + 1, j]
            c[j] = (1 - w) * self.contact[k, j] + w * self.contact[k + 1, j]
        return f, c


def regions_mobile(right: GripperDesign, left: GripperDesign, stiffness: float,
                   diameter: float) -> tuple[float, float, float, float]:
    """(region I, region II) by the drive stiffness and (I, II) by the first contact force of each
    finger, on the disk's mount of lateral ``stiffness`` with its rest on the centre line [m]."""
    rigid = GripperModel(right, left=left).sweep(ONSET_GRID, Disk(diameter), symmetric=False)
    first_touch = min(e.x for e in rigid.events)
    grid = np.arange(first_touch - 0.3 * MM, float(np.max(rigid.x)) + 0.25 * MM, 5.0 * UM)
    f, c = MobileDisk(right, left, stiffness, diameter, grid).load(0.0)
    k = np.gradient(f, grid)
    j_d = int(np.flatnonzero(np.max(c[:, :, 1], axis=1) > 0.0)[0])
    width_i = _rise_width(grid[:j_d], k[:j_d], float(k[0]), float(np.max(k[:j_d - 3])))
    top = np.flatnonzero(f >= FULL_SCALE_FORCE)
    j_top = int(top[0]) if top.size else grid.size - 1
    width_ii = _rise_width(grid[j_d - 3:j_top + 1], k[j_d - 3:j_top + 1], float(k[j_d - 3]), float(k[j_top]))

    def onset(finger: int, phalanx: int) -> float:
        on = np.flatnonzero(c[:, finger, phalanx] > 0.0)
        return float(grid[on[0]]) if on.size else math.inf

    return width_i, width_ii, onset(1, 0) - onset(0, 0), onset(1, 1) - onset(0, 1)


def quasi_static_log(template: Log, loads: list[tuple[np.ndarray, np.ndarray]]) -> Log:
    """``template`` (a twin Repeatability log) with each run's X and contact truth replaced by the
    quasi-static answer of its load curve (force, contact forces on X_GRID)."""
    runs = split_runs(template)
    out = []
    for part, (force, contact) in zip(runs, loads):
        g = STAGE_K * X_GRID + force
        ratio = g / vcm_force(X_GRID, 1.0, VCM)
        if not np.all(np.diff(ratio) > 0.0):
            raise RuntimeError("quasi_static_log: K_f(X) I = k_s X + F(X) has no unique X")
        i = part.channel("i_cmd_a")
        x = np.interp(i, ratio, X_GRID)
        channels = dict(part.channels)
        channels["x_act_m"] = x
        channels["i_vcm_a"] = i
        channels["true_x_act_m"] = x
        for k, name in enumerate(("true_f_proximal_n", "true_f_distal_n")):
            channels[name] = np.interp(x, X_GRID, contact[:, 0, k])
            channels[name.replace("_n", "_l_n")] = np.interp(x, X_GRID, contact[:, 1, k])
        out.append(Log(part.time, channels, {}, dict(part.metadata)))
    meta = dict(template.metadata)
    return Log.concat(out, metadata=meta)


#: cause -> function(right, left, rng, cache) -> the 14 runs' load curves
def _placement(lateral: float, axial: float) -> Callable[..., list[tuple[np.ndarray, np.ndarray]]]:
    def runs(right: GripperDesign, left: GripperDesign, rng: np.random.Generator, n: int, cache: dict) -> list:
        d = REPEAT_DISK_MM * MM
        out = []
        for _ in range(n):
            y, x = lateral * float(rng.standard_normal()), axial * float(rng.standard_normal())
            f, _, c = _sweep(right, left, (0.5 * d + x, y))
            out.append((f, c))
        return out
    return runs


def _mobile_cause(std: float, stiffness: float) -> Callable[..., list[tuple[np.ndarray, np.ndarray]]]:
    def runs(right: GripperDesign, left: GripperDesign, rng: np.random.Generator, n: int, cache: dict) -> list:
        key = (id(right), id(left), stiffness)
        if key not in cache:
            cache[key] = MobileDisk(right, left, stiffness)
        return [cache[key].load(std * float(rng.standard_normal())) for _ in range(n)]
    return runs


def _modulus(right: GripperDesign, left: GripperDesign, rng: np.random.Generator, n: int, cache: dict) -> list:
    d = REPEAT_DISK_MM * MM
    out = []
    for _ in range(n):
        s = 1.0 + MODULUS_STD * float(rng.standard_normal())
        f, _, c = _sweep(scale_hinge_stiffness(right, s), scale_hinge_stiffness(left, s), (0.5 * d, 0.0))
        out.append((f, c))
    return out


CAUSES: dict[str, Callable[..., list]] = {
    "lateral placement 10 um, fixed disk (twin (e))": _placement(LATERAL_STD, 0.0),
    "lateral placement 10 um, mount 1e3 N/m (fingers centre it)": _mobile_cause(LATERAL_STD, MOUNT_STIFFNESS),
    "axial placement 10 um": _placement(0.0, AXIAL_STD),
    "hinge modulus 1 % per run": _modulus,
}

KEYS = (("free", "before contact"), ("proximal", "proximal"), ("distal", "after distal"), ("max", "largest"),
        ("at04", "0.4 A"))


def _mw(values: list[float]) -> str:
    return f"{statistics.median(values) / UM:.1f} ({max(values) / UM:.1f})"


def screen(right: GripperDesign, left: GripperDesign, cause: Callable[..., list], templates: list[Log],
           key: int, cache: dict) -> list[dict[str, float]]:
    """III.A figures of the quasi-static screen, one per template (seed); ``key`` separates the causes' streams."""
    per = []
    for s, template in enumerate(templates):
        rng = np.random.default_rng(np.random.SeedSequence(s, spawn_key=(key,)))
        loads = cause(right, left, rng, len(split_runs(template)), cache)
        per.append(repeatability_figures(quasi_static_log(template, loads)))
    return per


def _cells(per: list[dict[str, float]]) -> str:
    """The figures of KEYS, median (worst), then how many seeds have the shape and the size."""
    n = len(per)
    shape = sum(p["free"] < p["proximal"] >= p["distal"] for p in per)
    size = sum(abs(p["max"] - SPREAD_MAX) <= 0.25 * SPREAD_MAX for p in per)
    return " | ".join(_mw([p[k] for p in per]) for k, _ in KEYS) + f" | {shape} of {n} | {size} of {n}"


def _row(asym: str, cause: str, per: list[dict[str, float]]) -> str:
    return f"| {asym} | {cause} | {_cells(per)} |"


def part2(hyps: dict[str, Hypothesis], templates: list[Log], cache: dict) -> None:
    seeds = len(templates)
    twin = [repeatability_figures(t) for t in templates]
    alone_overrides, pause = VARIANTS["placement 10 um alone (creep 0)"]
    alone_backend = TwinBackend(imperfections=dataclasses.replace(IMP, **alone_overrides))
    alone = [repeatability_figures(run(Repeatability(pause=pause), alone_backend, seed=s)) for s in range(seeds)]
    print(f"\n## Part 2: III.A spread (max - min)/2 over 14 runs on 94 mm [um], median (worst) over {seeds} seeds; "
          "thesis: max 18, rising at the proximal contact, not at the distal one, 0.4 A = 12.8")
    print("| asymmetry | cause | " + " | ".join(label for _, label in KEYS)
          + " | free < prox >= distal | max within 25 % |")
    print("|---|---|" + "---|" * (len(KEYS) + 2))
    print(_row("A", "twin default, simulated (placement, creep, temperature, noise)", twin))
    print(_row("A", "twin, placement 10 um alone, simulated", alone), flush=True)
    for hname in ("A rotation about H1 (twin)", "D rotation + face set back"):
        right, left = hyps[hname].right, hyps[hname].left
        for ci, (cname, cause) in enumerate(CAUSES.items()):
            print(_row(hname[0], cname + " (screen)", screen(right, left, cause, templates, ci, cache)), flush=True)


def part3(hyps: dict[str, Hypothesis], templates: list[Log], cache: dict) -> None:
    """What the only pair with the shape would need: D on a compliant mount, its regions re-measured
    there (the mount lets the first finger push the disk, so the regions change) and the placement
    sized so that the median largest spread is III.A's 18 um (linear in the placement)."""
    right, left = hyps["D rotation + face set back"].right, hyps["D rotation + face set back"].left
    print("\n## Part 3: asymmetry D on a compliant mount: regions on the mount [mm], and the placement for 18 um")
    print("| mount [N/m] | drive-stiffness I / II at 90, 92, 94 mm | mean I / II | first-contact I / II, mean "
          "| placement for max 18 um | shape at that placement (screen) |")
    print("|---|---|---|---|---|---|")
    for k, stiffness in enumerate((3.0e2, 1.0e3, 3.0e3)):
        regs = [regions_mobile(right, left, stiffness, dd * MM) for dd in DIAMETERS_MM]
        mi, mii, oi, oii = (statistics.fmean(r[j] for r in regs) for j in range(4))
        base = screen(right, left, _mobile_cause(LATERAL_STD, stiffness), templates, 100 + k, cache)
        std = LATERAL_STD * SPREAD_MAX / statistics.median(p["max"] for p in base)
        sized = screen(right, left, _mobile_cause(std, stiffness), templates, 100 + k, cache)
        print(f"| {stiffness:.0e} | " + ", ".join(f"{r[0] / MM:.3f}/{r[1] / MM:.3f}" for r in regs)
              + f" | {mi / MM:.3f}/{mii / MM:.3f} | {oi / MM:.3f}/{oii / MM:.3f} | {std / UM:.0f} um | "
              + _cells(sized).replace(" | ", "; ") + " |", flush=True)


def solve_on_mount(right: GripperDesign, stiffness: float, start: tuple[float, float],
                   ) -> tuple[GripperDesign, GripperDesign, float, float]:
    """Rotation alpha and face set-back e of the left finger for first-contact regions I = 0.78 mm and
    II = 0.11 mm at 92 mm with the disk on a mount of lateral ``stiffness`` (Newton, finite differences
    with steps well above the 5 um grid of the onsets)."""
    r0 = with_face_points(right, 0.0)
    d_ref = REFERENCE_MM * MM

    def left_of(p: np.ndarray) -> GripperDesign:
        return with_face_points(rotate_finger(right, float(p[0])), float(p[1]))

    def residual(p: np.ndarray) -> np.ndarray:
        _, _, oi, oii = regions_mobile(r0, left_of(p), stiffness, d_ref)
        return np.array([oi - REGION_I, oii - REGION_II])

    p = np.array(start, dtype=float)
    h = np.array([2.0e-3, 40.0 * UM])
    for _ in range(6):
        res = residual(p)
        if np.max(np.abs(res)) <= 10.0 * UM:
            break
        jac = np.column_stack([(residual(p + np.eye(2)[k] * h[k]) - res) / h[k] for k in range(2)])
        p = p - np.linalg.solve(jac, res)
    return r0, left_of(p), float(p[0]), float(p[1])


def part4(hyps: dict[str, Hypothesis], templates: list[Log], cache: dict,
          stiffness: float = MOUNT_STIFFNESS) -> None:
    """The pair re-solved on the mount: D's two sizes for Table 5 with the mount in, then III.A."""
    right = prepare_fingers(load_design("nylon"), IMP).right
    alpha0, e0 = hyps["D rotation + face set back"].params
    r0, left, alpha, e = solve_on_mount(right, stiffness, (alpha0, e0))
    regs = [regions_mobile(r0, left, stiffness, dd * MM) for dd in DIAMETERS_MM]
    mi, mii, oi, oii = (statistics.fmean(r[j] for r in regs) for j in range(4))
    base = screen(r0, left, _mobile_cause(LATERAL_STD, stiffness), templates, 200, cache)
    std = LATERAL_STD * SPREAD_MAX / statistics.median(p["max"] for p in base)
    sized = screen(r0, left, _mobile_cause(std, stiffness), templates, 200, cache)
    ok_regions = abs(mi - REGION_I) <= 0.25 * REGION_I and abs(mii - REGION_II) <= 0.5 * REGION_II
    print(f"\n## Part 4: D re-solved on a {stiffness:.0e} N/m mount: alpha = {alpha:.4f} rad, e = {e / MM:.3f} mm")
    print("drive-stiffness regions I / II at 90, 92, 94 mm: "
          + ", ".join(f"{r[0] / MM:.3f}/{r[1] / MM:.3f}" for r in regs)
          + f"; mean {mi / MM:.3f}/{mii / MM:.3f} mm (first contacts {oi / MM:.3f}/{oii / MM:.3f}); "
          f"Table 5 within I +-25 %, II +-50 %: {'yes' if ok_regions else 'no'}")
    print(f"placement for a median largest spread of 18 um: {std / UM:.0f} um")
    print("| asymmetry | cause | " + " | ".join(label for _, label in KEYS)
          + " | free < prox >= distal | max within 25 % |")
    print("|---|---|" + "---|" * (len(KEYS) + 2))
    print(_row("D on mount", f"lateral placement {LATERAL_STD / UM:.0f} um (screen)", base))
    print(_row("D on mount", f"lateral placement {std / UM:.0f} um (screen)", sized), flush=True)


def part5(right: GripperDesign, stiffness: float = 3.0e2) -> None:
    """A softer mount, where part 3 found the shape in every seed: can D's two sizes still give Table 5?
    A scan (Newton leaves the domain there: the second finger's distal contact is not reached)."""
    r0 = with_face_points(right, 0.0)
    print(f"\n## Part 5: D on a {stiffness:.0e} N/m mount, 92 mm: regions [mm] over a scan of alpha and e")
    print("| alpha [rad] | e [mm] | drive stiffness I / II | first contact I / II |")
    print("|---|---|---|---|")
    for alpha in (0.011, 0.016, 0.021):
        for e in (0.4 * MM, 0.5 * MM):
            left = with_face_points(rotate_finger(right, alpha), e)
            wi, wii, oi, oii = regions_mobile(r0, left, stiffness, REFERENCE_MM * MM)
            print(f"| {alpha:.3f} | {e / MM:.2f} | {wi / MM:.3f} / {wii / MM:.3f} | {oi / MM:.3f} / {oii / MM:.3f} |",
                  flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=6)
    args = ap.parse_args(argv)
    right = prepare_fingers(load_design("nylon"), IMP).right
    hyps = part1(right)
    twin_regions(args.seeds)
    templates = [run(Repeatability(), TwinBackend(), seed=s) for s in range(args.seeds)]
    cache: dict = {}
    part2(hyps, templates, cache)
    part3(hyps, templates, cache)
    part4(hyps, templates, cache)
    part5(right)
    print(f"\nreproduce with: python benchmarks/repeatability_shape.py --seeds {args.seeds}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
