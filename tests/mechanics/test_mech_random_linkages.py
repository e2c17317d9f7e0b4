"""Random valid linkages: the sweep against an independent energy minimisation and against
itself on two grids (issue 8, section 3).

Family: the two-phalanx four-bar finger of test_mech_robustness.py (proximal phalanx on the
palm at H1, distal phalanx with a lever to D, one link D-S to the slider) with every free
point moved by up to 2.5 mm, every hinge stiffness drawn from 0.005-0.1 N m/rad or 0 (a free
pin), and a rigid disk on the centre line, from touching the palm to 6 mm away from it, of any
diameter the design reaches.

Independent reference: the kinematics and energy are written out here for this family
(rotations a, b, c of the proximal, distal and link bodies; the loop D_distal(a, b) =
D_link(c, X)), and ``scipy.optimize.minimize`` (SLSQP) minimises
``U = k1 a^2/2 + k5 (b - a)^2/2 + kD (c - b)^2/2 + kS c^2/2`` under the two loop-closure
equations and one inequality per contact segment (distance from the disk centre to the
segment >= radius), starting 0.05 rad away from the sweep's answer.  The actuator force of
the two fingers is ``2 dU*/dX`` by central differences of the minimised energy (Richardson
extrapolated).

Default run: 15 examples (about 5-10 s; the suite stays fast); ``pytest -m slow`` runs 150
(one to two minutes).  Checked per example: the same events (kinds, fingers, roles; X within
1e-8 m) and the same forces on the rows both grids share (1e-8 N) on 81 and 161 rows; rotations
within 2e-6 rad of the minimiser and forces within 2e-4 relative of its energy difference at
three moving rows (where the differences over h, h/2 and h/4 converge: a corner of the path
within h is no place to difference the energy).
"""

from __future__ import annotations

import importlib.util
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from sensgrip.design.loader import parse_design
from sensgrip.errors import DesignError, LinkageClosureError, ObjectSizeError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel, graspable_diameters
from sensgrip.units import MM

# the four-bar family's text (tests/fourbar_design.py), loaded by path: importlib mode, no sys.path
_spec = importlib.util.spec_from_file_location("fourbar_design", Path(__file__).parents[1] / "fourbar_design.py")
fourbar_design = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fourbar_design)

BASE, HINGES = fourbar_design.BASE, fourbar_design.HINGES
#: sweep range [m]: within the 10 mm stroke, clear of the loop's toggles for every drawn design
X_END = 8 * MM
#: tolerances of the comparisons, with their reasons
EVENT_ATOL = 1e-8  # [m] event solves converge to 1e-9 m in X; 1e-8 allows round-off of the two grids
ROW_FORCE_ATOL = 1e-8  # [N] a row solved twice from two warm starts: Newton converges to ~1e-12 N
ANGLE_ATOL = 2e-6  # [rad] SLSQP's constrained optimum, ftol 1e-15 on an energy of ~1e-4 J
FORCE_RTOL = 2e-4  # relative: Richardson-extrapolated central differences (h = 2, 1 um) of SLSQP minima
#: SLSQP's tolerance on the scaled energy (~1) at the compared rows, and on the way to them:
#: there it only has to land in the basin of the next row's minimiser (rows 0.1 mm apart)
FTOL = 1e-15
PATH_FTOL = 1e-9
#: least central-difference step of the reference force [m]: 2 um halved five times; the minimised
#: energies' round-off (~1e-16 J here) reaches the force as 1e-16 / 6e-8 ~ 2e-9 N, far below 1e-6 N
REFERENCE_MIN_STEP = 2e-6 / 32


def design_text(points: dict[str, tuple[float, float]], k: dict[str, float]) -> str:
    return fourbar_design.fourbar_text("random_fourbar", k, points=points)


# -- the independent reference ----------------------------------------------------------------

def _rot(t: float, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


# The gaps are evaluated ~1e5 times per run (SLSQP differences their Jacobian): on plain floats,
# not 2-element arrays, whose numpy call overhead was two thirds of this module's time.
def _rot_xy(t: float, vx: float, vy: float) -> tuple[float, float]:
    c, s = math.cos(t), math.sin(t)
    return c * vx - s * vy, s * vx + c * vy


def _segment_point(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> tuple[float, float]:
    """Distance [m] from the point p to the segment a-b, and the fraction t [-] of a-b at which
    the segment's nearest point lies."""
    abx, aby = bx - ax, by - ay
    t = min(max(((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby), 0.0), 1.0)
    return math.hypot(px - (ax + t * abx), py - (ay + t * aby)), t


class Reference:
    """Energy and constraints of one right finger, in SI units, written out for this family."""

    def __init__(self, points_mm: dict[str, tuple[float, float]], k: dict[str, float], disk: Disk) -> None:
        p = {n: np.array(v) * MM for n, v in points_mm.items()}
        self.h1 = p["H1"]
        self.r15 = p["H5"] - p["H1"]
        self.r5d, self.r5t = p["D"] - p["H5"], p["tip"] - p["H5"]
        self.s0, self.rsd = p["S"], p["D"] - p["S"]
        self.k = k
        self.centre, self.radius = disk.centre_xy, disk.radius
        # the same vectors as plain floats for closure() and gaps()
        self._h1, self._r15, self._r5t, self._r5d, self._s0, self._rsd, self._centre = (
            tuple(map(float, v)) for v in (self.h1, self.r15, self.r5t, self.r5d, self.s0, self.rsd, self.centre))

    def energy(self, q: np.ndarray) -> float:
        a, b, c = q
        k = self.k
        return 0.5 * (k["H1"] * a**2 + k["H5"] * (b - a) ** 2 + k["D"] * (c - b) ** 2 + k["S"] * c**2)

    def energy_gradient(self, q: np.ndarray) -> np.ndarray:
        a, b, c = q
        k = self.k
        return np.array([k["H1"] * a - k["H5"] * (b - a), k["H5"] * (b - a) - k["D"] * (c - b),
                         k["D"] * (c - b) + k["S"] * c])

    def closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        a, b, c = q
        quarter = np.pi / 2  # d R(t) v / dt = R(t + pi/2) v
        return np.stack([_rot(a + quarter, self.r15), _rot(b + quarter, self.r5d), -_rot(c + quarter, self.rsd)],
                        axis=1)

    def closure(self, q: np.ndarray, x: float) -> np.ndarray:
        a, b, c = (float(v) for v in q)
        (h1x, h1y), (s0x, s0y) = self._h1, self._s0
        ux, uy = _rot_xy(a, *self._r15)
        vx, vy = _rot_xy(b, *self._r5d)
        wx, wy = _rot_xy(c, *self._rsd)
        # D reached through the distal phalanx minus D reached through the link
        return np.array([h1x + ux + vx - (s0x + x + wx), h1y + uy + vy - (s0y + wy)])

    def _points(self, q: np.ndarray) -> tuple[tuple[float, float], ...]:
        """H1, H5, tip [m] and the rotations' velocities dH5/da, dtip/db [m/rad] (dtip/da = dH5/da)."""
        a, b, _ = (float(v) for v in q)
        h1x, h1y = self._h1
        ux, uy = _rot_xy(a, *self._r15)
        wx, wy = _rot_xy(b, *self._r5t)
        return (h1x, h1y), (h1x + ux, h1y + uy), (h1x + ux + wx, h1y + uy + wy), (-uy, ux), (-wy, wx)

    def gaps(self, q: np.ndarray) -> np.ndarray:
        h1, h5, tip, _, _ = self._points(q)
        c = self._centre
        return np.array([_segment_point(*c, *h1, *h5)[0], _segment_point(*c, *h5, *tip)[0]]) - self.radius

    def gaps_jacobian(self, q: np.ndarray) -> np.ndarray:
        """d gaps / d(a, b, c) [m/rad]: the distance to a moving segment changes as its nearest
        point moves, held at its fraction t (envelope theorem: t minimises the distance, and a
        clamped t is constant), along the unit vector from the disk centre to that point."""
        h1, h5, tip, v5, vtip = self._points(q)
        cx, cy = self._centre
        out = np.zeros((2, 3))
        # the proximal segment: H1 fixed, H5 turns with a; the distal one: H5 and the tip turn
        # with a, the tip alone with b
        for row, (start, end, moves) in enumerate(((h1, h5, ((0, 0.0, 1.0, v5),)),
                                                   (h5, tip, ((0, 1.0, 1.0, v5), (1, 0.0, 1.0, vtip))))):
            d, t = _segment_point(cx, cy, *start, *end)
            nx = (start[0] + t * (end[0] - start[0]) - cx) / d
            ny = (start[1] + t * (end[1] - start[1]) - cy) / d
            for col, w_start, w_end, (vx, vy) in moves:  # the point at t moves (1-t) v_start + t v_end
                w = (1.0 - t) * w_start + t * w_end
                out[row, col] += w * (nx * vx + ny * vy)
        return out

    def follow(self, xs: np.ndarray, exact: np.ndarray) -> np.ndarray:
        """Minimisers (len(xs), 3) along increasing slider positions, each SLSQP started from the
        one before, the first from the as-built pose (the energy minimum at X = 0): the branch
        a quasi-static closing follows, found without the sweep's answers.  Rows ``exact``
        (indices) are minimised to full precision, the others only closely enough to start the
        next (:data:`PATH_FTOL`)."""
        q = np.zeros(3)
        out = []
        for r, x in enumerate(xs):
            q, _ = self.minimise(float(x), q, ftol=FTOL if r in exact else PATH_FTOL)
            out.append(q)
        return np.array(out)

    def minimise(self, x: float, q0: np.ndarray, ftol: float | None = None) -> tuple[np.ndarray, float]:
        """SLSQP from ``q0`` (then from two shifted starts if it ends infeasible)."""
        scale = 1e4  # energies are ~1e-4 J: scale to order 1 for SLSQP's tolerances
        # analytic gradients of the energy, the loops and the gaps (finite differences would leave noise
        # above ftol near an optimum of zero energy, e.g. with free pins, and cost most of the time)
        cons = [{"type": "eq", "fun": lambda q: self.closure(q, x) / MM,
                 "jac": lambda q: self.closure_jacobian(q) / MM},
                {"type": "ineq", "fun": lambda q: self.gaps(q) / MM, "jac": lambda q: self.gaps_jacobian(q) / MM}]
        res = None
        for shift in (0.0, 0.02, -0.03):
            res = minimize(lambda q: scale * self.energy(q), q0 + shift, method="SLSQP", constraints=cons,
                           jac=lambda q: scale * self.energy_gradient(q), options={"ftol": ftol or FTOL, "maxiter": 500})
            feasible = np.max(np.abs(self.closure(res.x, x))) < 1e-10 and np.min(self.gaps(res.x)) > -1e-10
            # status 8 ("positive directional derivative for linesearch") is SLSQP stopping at
            # the precision limit of its line search; at a feasible point that is the optimum
            # (an infeasible start it could not leave is caught by the feasibility test)
            # U >= 0 (springs k >= 0), so a feasible point of U = 0 is the minimum; SLSQP then stops
            # on its iteration limit (status 9: no relative decrease to measure), e.g. with free pins
            if (res.success or res.status == 8 or self.energy(res.x) == 0.0) and feasible:
                return res.x, self.energy(res.x)
        raise AssertionError(f"SLSQP failed at X = {x!r}: {res.message}")


# -- strategies -------------------------------------------------------------------------------

offset = st.floats(-2.5, 2.5, allow_nan=False)
#: hinge stiffness [N m/rad]: 0.005-0.1, or a free pin (0) now and then
stiffness = st.one_of(st.floats(0.005, 0.1, allow_nan=False), st.just(0.0))


@st.composite
def linkages(draw):
    points = dict(BASE)
    for name in ("H5", "tip", "D", "S"):
        x, y = BASE[name]
        points[name] = (round(x + draw(offset), 6), round(y + draw(offset), 6))
    k = {name: draw(stiffness) for name, _, _ in HINGES}
    return points, k


def _model(points, k) -> GripperModel:
    return GripperModel(parse_design(tomllib.loads(design_text(points, k)), "random four-bar"))


#: graspable centred disks of the unperturbed family [m] (graspable_diameters), the range used
#: when a drawn design's free motion toggles before the end of its stroke (so that it has no
#: smallest disk; free pins make that possible)
FAMILY_RANGE = (32.6 * MM, 48.8 * MM)


def _disk(model: GripperModel, fraction: float, away_mm: float) -> Disk:
    try:
        d_min, d_max = graspable_diameters(model)
    except LinkageClosureError:
        d_min, d_max = FAMILY_RANGE
    d = d_min + fraction * (d_max - d_min)
    return Disk(d, center=(d / 2 + away_mm * MM, 0.0))


def check(points, k, fraction: float, away_mm: float) -> None:
    try:
        model = _model(points, k)
    except DesignError as err:
        # free pins that leave an unsprung motion, or points moved so far that the slider opens the
        # finger (found by the slow run: H5 at (39, 28) with three free pins): refused, not a case
        assume("free pins" not in str(err) and "opens this gripper" not in str(err))
        raise
    disk = _disk(model, fraction, away_mm)
    try:
        a = model.sweep(np.linspace(0, X_END, 81), disk, f_max=0.5)
    except ObjectSizeError:  # moved off the palm, a small disk may be out of reach: not a case
        assume(False)
    except LinkageClosureError as err:  # a rigid jam within the range: test_rigid_jam_is_reported
        assume("rigid object blocks the slider" not in str(err))
        raise
    b = model.sweep(np.linspace(0, X_END, 161), disk, f_max=0.5)

    # 1. the same answer on two grids: events, and forces on the rows both grids share
    assert [(e.kind, e.contact, e.finger) for e in a.events] == [(e.kind, e.contact, e.finger) for e in b.events]
    assert np.allclose([e.x for e in a.events], [e.x for e in b.events], rtol=0, atol=EVENT_ATOL)
    moving_a, moving_b = a.x[~a.force_controlled], b.x[~b.force_controlled]
    common = np.intersect1d(moving_a, moving_b)
    fa = a.force[~a.force_controlled][np.isin(moving_a, common)]
    fb = b.force[~b.force_controlled][np.isin(moving_b, common)]
    assert np.allclose(fa, fb, rtol=0, atol=ROW_FORCE_ATOL)

    # 2. against the independent energy minimisation at a few moving rows, followed along the
    # moving rows from X = 0 (a start near the sweep's answer could fall into the basin of
    # another equilibrium: test_two_free_pins_case_found_by_the_random_test)
    ref = Reference(points, k, disk)
    rows = np.flatnonzero(~a.force_controlled)
    checked = rows[np.linspace(1, rows.size - 1, 3).astype(int)]
    path = ref.follow(a.x[rows[:np.searchsorted(rows, checked[-1]) + 1]], np.searchsorted(rows, checked))
    for i in checked:
        x = float(a.x[i])
        q_sweep = a.body_rotation[i, :3]  # right finger: proximal, distal, link (body order)
        q = path[np.searchsorted(rows, i)]
        assert np.allclose(q, q_sweep, rtol=0, atol=ANGLE_ATOL), (x, q, q_sweep)
        h = 2e-6
        if x - h < 0 or (a.events and min(abs(x - e.x) for e in a.events) < 2 * h):
            continue  # the difference must not straddle the as-built pose or an event

        def central(step: float) -> float:  # two mirrored fingers
            _, u_plus = ref.minimise(x + step, q)  # from the reference's own minimiser
            _, u_minus = ref.minimise(x - step, q)
            return 2 * (u_plus - u_minus) / (2 * step)

        # Richardson: the h^2 error of the central difference cancels (rows just past a touch
        # stiffen to ~3e4 N/m, where h = 2 um alone is off by 0.1 %).  Where the differences do not
        # converge as a smooth energy's, a corner of the path lies within the step, which no event
        # marks: a chain of free pins reaching full stretch (the force rises from 0 there; found by
        # the slow run 1 um past the last row, X = 8.0009 mm), or the contact rolling off a phalanx's
        # end onto its face (the stiffness jumps; test_contact_leaving_the_fingertip_at_a_row): a
        # difference that straddles it measures neither side, so the step is halved until it does
        # not (down to REFERENCE_MIN_STEP); a corner at the row itself is skipped
        c = [central(h), central(h / 2)]
        force = None
        while h / 2 ** (len(c) - 1) > REFERENCE_MIN_STEP:
            c.append(central(h / 2 ** len(c)))
            if _smooth_differences(*c[-3:]):
                force = (4 * c[-2] - c[-3]) / 3
                break
        if force is None:
            continue
        assert force == pytest.approx(a.force[i], rel=FORCE_RTOL, abs=1e-6)


def _smooth_differences(c1: float, c2: float, c4: float) -> bool:
    """Do central differences over h, h/2 and h/4 [N] converge as a smooth energy's do?  Their error
    goes as h^2 (1 + O(h^2)), so successive changes shrink 4x (accepted 3-6x: the next order's
    share); across a corner of the path they do not: a kink in dU/dX gives 0.5x, a jump of the
    stiffness d2U/dX2 (a first-order error) 2x, which the former 2-8x let through (2.2x on the
    fingertip case, 0.04 % off).  Changes within a tenth of the comparison's
    tolerance (FORCE_RTOL relative, 1e-6 N absolute) cannot change its verdict: they pass (there
    the minimised energies' round-off, ~1e-7 relative, sets the ratio, not the h^2 law)."""
    d1, d2 = c1 - c2, c2 - c4
    negligible = 0.1 * (FORCE_RTOL * abs(c2) + 1e-6)
    if abs(d1) <= negligible and abs(d2) <= negligible:
        return True
    return d2 != 0.0 and 3.0 <= d1 / d2 <= 6.0


def test_rigid_jam_is_reported():
    """Found by the random test: a disk 5 mm from the palm touched by the distal phalanx alone
    (6.92 mm); with the distal phalanx on the rigid disk the finger has no free motion, and its
    loop reaches a limit at 7.0566 mm beyond which no pose keeps the phalanx on the disk.  The
    sweep must say so (the object blocks the slider, naming the contact) instead of blaming a
    loop toggle; the reference minimisation agrees up to just below the limit."""
    points = dict(BASE, H5=(39.0, 28.0))
    k = {"H1": 0.0625, "H5": 0.0078125, "D": 0.0078125, "S": 0.0625}
    model = _model(points, k)
    disk = _disk(model, 0.5, 5.0)
    with pytest.raises(LinkageClosureError, match=r"rigid object blocks the slider at X = 7\.05\d* mm: with the "
                                                  r"distal phalanx \(contact 'distal', finger r\)"):
        model.sweep(np.linspace(0, X_END, 81), disk)
    r = model.sweep(np.linspace(0, 7.05 * MM, 141), disk)
    assert [(e.kind.value, e.contact) for e in r.events if e.finger == "r"] == [("touch", "distal")]
    assert r.stiffness[-1] > 10 * r.stiffness[r.x < r.events[0].x][-1]  # stiffening towards the jam
    q, _ = Reference(points, k, disk).minimise(float(r.x[-1]), r.body_rotation[-1, :3] + 0.05)
    assert np.allclose(q, r.body_rotation[-1, :3], rtol=0, atol=ANGLE_ATOL)


def test_body_order_is_proximal_distal_link():
    """The comparison reads body rotations by position: guard the order it assumes."""
    model = _model(dict(BASE), {n: 0.03 for n, _, _ in HINGES})
    assert [b for b in model.mechanism.body_names[:3]] == ["proximal.r", "distal.r", "link.r"]


# derandomize: the default run checks a fixed set of examples (CI must not depend on the draw);
# the slow run below explores fresh ones.  With the reference following its own path from X = 0
# 300 fresh draws passed, and the next ~150 found test_three_free_pins_stretch_found_by_the_random_test
# (since fixed).  Stop 24's run found two faults of this test, none of the sweep's: a drawn design whose
# slider opens the finger (refused by the design check, as it must be) and a corner of the free-pin path
# 1 um past the last row, which the energy's central difference straddled (the sweep's rows agree with
# the minimiser on both sides of it).
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(linkages(), st.floats(0.05, 0.95), st.floats(0.0, 6.0))
def test_random_linkages_agree_with_energy_minimisation_and_across_grids(linkage, fraction, away_mm):
    check(*linkage, fraction, away_mm)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(linkages(), st.floats(0.05, 0.95), st.floats(0.0, 6.0))
def test_random_linkages_many(linkage, fraction, away_mm):
    check(*linkage, fraction, away_mm)


def test_two_free_pins_case_found_by_the_random_test():
    """A case the random test flagged: with two free pins (H5, D) the sweep and SLSQP started
    0.05 rad from the sweep's answer disagreed by 0.1 rad at X = 6.5 mm.  The reference was
    wrong: past the distal touch (6.490 mm) the finger has no free motion at fixed X, the
    closure and the contact leave isolated poses, and that start lay in the basin of another
    one, with 67x the energy (9.8e-5 J against the sweep's 1.45e-6 J) and 1.17 N on the distal
    phalanx instead of 0.168 N; both are KKT points.  SLSQP followed from X = 0 in 0.01 mm steps
    (the path a closing takes) lands on the sweep's pose to 2e-15 rad, and so does a 6501-row
    sweep; the check now follows the reference from X = 0 (:meth:`Reference.follow`)."""
    points = {"H1": (0.0, 20.0), "H5": (41.839753, 27.00001), "tip": (56.1, 15.856287),
              "D": (38.293019, 38.25622), "S": (-10.0, 40.0)}
    k = {"H1": 0.005, "H5": 0.0, "D": 0.0, "S": 0.02}
    check(points, k, 0.5009144761761576, 4.6530594099856115)


def test_three_free_pins_stretch_found_by_the_random_test():
    """Found by the slow random run (2026-12-16): H1, H5 and D free, only S sprung.  Up to
    X* = 7.94198 mm the link S does not rotate (energy, force and every loop multiplier exactly
    0) and the two phalanges, hinged freely at H1, H5 and D, follow D; there they reach full
    stretch.  Beyond, the equilibrium is the straight dyad in tension with the link rotating
    (SLSQP from the last pose: 1.9e-14 J at 7.942 mm, 4.6e-9 J at 7.95 mm).  The sweep used to
    halve its step 30 times there and report "a loop reaches a toggle".

    The cause (wip-sweep): approaching X* the dyad's angles go like sqrt(X* - X) (tangent
    1.7e3 rad/m 12 um before X*, 3.1e4 rad/m 0.05 um before), and the equilibrium beyond is a
    regular KKT point (Newton from the SLSQP pose with least-squares loop forces converges in
    one iteration at 7.9425-8.0 mm), but Newton started with the loop forces the slack side
    carries (zero) fails even from that exact pose: with free pins the only stiffness of the
    dyad's folding mode at full stretch is the loop-force curvature, zero at zero force.  A real
    sweep fault, not a reference fault.  The fix (continuation._corner_step): where the step
    halvings run out, the step is solved first with the bodies anchored to the current pose by a
    weak spring, which holds the folding mode and yields loop forces, then without it.  Here the
    sweep must pass the corner and agree with the energy minimisation and across two grids."""
    points = {"H1": (0.0, 20.0), "H5": (39.0, 29.0), "tip": (58.0, 18.0), "D": (39.0, 40.0), "S": (-10.0, 40.0)}
    k = {"H1": 0.0, "H5": 0.0, "D": 0.0, "S": 0.0625}
    model = _model(points, k)
    # free closing past the corner: before it no spring is bent (F = 0 up to round-off of the
    # loop forces, 1e-12 N), beyond it the link rotates and the force rises (0.017 N at 8 mm)
    free = model.sweep(np.linspace(0, X_END, 161))
    assert free.n == 161 and free.force[-1] > 1e-3
    assert np.all(np.abs(free.force[free.x < 7.94 * MM]) < 1e-12)
    check(points, k, 0.25, 0.0)



def test_contact_leaving_the_fingertip_at_a_row():
    """Found by the slow random run (2026-12-17): H1 alone sprung, the disk 3.5 mm off the palm.  Past the
    distal touch (6.532 mm) the disk rests on the fingertip's corner (the distal segment's end, t = 1) and at
    X = 6.6000 mm, a grid row, rolls onto the phalanx's face (t = 0.99998 at +0.25 um): the stiffness jumps
    from 5.9 to 8.3 kN/m per finger there, in the sweep and in the reference alike.  The sweep's 0.8488952 N
    is the reference's central difference at h = 0.1 um; the reference's Richardson over 2 and 1 um, which
    straddle the jump, read 0.849209 N (0.04 % off) and failed the check.  The check now halves its step
    until the differences converge as a smooth energy's."""
    points = {"H1": (0.0, 20.0), "H5": (41.589844, 30.483484), "tip": (59.710938, 20.185547),
              "D": (38.0, 40.625), "S": (-10.0, 38.0)}
    k = {"H1": 0.0625, "H5": 0.0, "D": 0.0, "S": 0.0}
    check(points, k, 0.75, 3.5)

def test_reference_gap_jacobian_is_the_gaps_slope():
    """The reference's analytic gap Jacobian (envelope theorem) against central differences of its
    gaps, with the nearest point inside each segment and at its ends (disks on and off the palm):
    h = 1e-7 rad on distances ~1e-2 m gives truncation ~h^2 ~1e-14 and round-off ~1e-16 / 1e-7 ~1e-9
    m/rad; asserted to 1e-8 m/rad (the gaps' slopes are ~1e-2 m/rad)."""
    rng = np.random.default_rng(5)
    for away_mm, d_mm in ((0.0, 30.0), (3.0, 40.0), (8.0, 50.0)):
        ref = Reference(dict(BASE), {n: 0.03 for n, _, _ in HINGES},
                        Disk(d_mm * MM, center=((d_mm / 2 + away_mm) * MM, 0.0)))
        for q in rng.uniform(-0.6, 0.6, (5, 3)):
            h = 1e-7
            numeric = np.stack([(ref.gaps(q + h * e) - ref.gaps(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
            np.testing.assert_allclose(ref.gaps_jacobian(q), numeric, rtol=0, atol=1e-8)
