"""Reconstruct the lost linkage geometry of the Nylon gripper (thesis Fig. 2) by a committed fit.

What is known (Tables 1-4, docs/linkage-topology.md): H1, H5, the distal tip, all link lengths
(A, B, C, E), the hinge stiffnesses and the topology.  What is lost: the crank pivot H2, the
slider hinge H7, the angle of lever C on the distal phalanx, the angle between the crank's
arms and the input-arm length I.  With |H6 H7| = E fixed this leaves six parameters

    p = (phi_c, x2, y2, psi, arm_i, beta)

    H4 = H5 + C (cos(a_d + phi_c), sin(a_d + phi_c))     a_d: distal axis angle as built
    H3 = circle(H4, B) n circle(H2, A), the branch with B behind the proximal phalanx
    H6 = H2 + I R(psi) (H3 - H2) / A
    H7 = H6 + E (cos beta, sin beta)

Cost (every residual is scaled so that |r| <= 1 meets its target; J = sum (w r)^2).  Measured
figures (eq 18, III.A onsets, III.D-E stiffness, Fig. 13) carry weight 1; the contact forces of
III.F, which the thesis computed with SPACAR and never measured ("no experimental validation is
executed to the contact forces"), carry ``FORCE_WEIGHT`` = 0.25 by default:

    r_slope  = (s - (-0.0221)) / (0.05 * 0.0221)           eq 18 slope, +-5 %;  s is the
               least-squares slope of theta_pc(d) (eq 17) against the model's proximal
               onsets X_p(d), d = 90..94 mm: the regression the thesis made for eq 18
    r_slope05= (s05 - (-0.0221)) / (0.05 * 0.0221)         eq 18 as the free path's own slope:
               least-squares dtheta_p/dX over 0 <= X <= 0.5 mm (eq 18 is linear in X)
    r_xp94   = (X_p(94) - 1.00 mm) / 0.15 mm                III.A
    r_xd94   = (X_d(94) - 3.75 mm) / 0.15 mm                III.A
    r_k0     = (max(0, K_0 - 168) + max(0, 112 - K_0)) / 5 N/m      no-contact stiffness at X = 0 in
               110-170 N/m (5.5.3, III.D), 2 N/m inside the ends
    r_kmean  = (max(0, s_a K_mean - 210) + max(0, 201 - s_a K_mean)) / 5 N/m   Fig. 13 mean (200-211
               N/m, measured) with the model's mean no-contact stiffness over the Fig. 13 window
               (X = 0 to the 90 mm onset) times the twin's hinge factor s_a = 1.2 (III.D: measured
               20 % above simulated); with r_k0 this leaves K in about 167-170 N/m
    r_kflat  = s_a dK / 6 N/m                               Fig. 13: the 0.5 mm band over that window is
               8 N/m in all, sensor noise included (the twin's sensor chain alone gives ~7 N/m,
               benchmarks/twin_figures.py), so the gripper's own stiffness change dK (max - min
               over the window) must stay within a few N/m
    r_kh     = sum_d max(0, (450 - K_half(d)) / 50)         half-contact stiffness > 400 N/m
    r_fpmin  = max(0, (0.3 N - F_prox,min) / 0.1 N)         the proximal phalanx stays loaded from the
               distal touch up to 4 N on the 90/92/94 mm disks (III.D: the measured poses are the
               thesis's no / half / full contact and agree with the simulation; a proximal lift-off
               would be a fourth pose, distal only)
    r_fpslope= max(0, (0.1 - dF_prox/dF_act) / 0.05)        III.F: "if full contact occurred, the contact
               forces increase linearly with the actuator force" (92 mm, rigid, locked rows to 4 N);
               a falling proximal force lifts off under any finger asymmetry (the twin's).  Weight 0
               by default (reported only): fitted with weight 1 it costs the eq 18 slope and both
               94 mm onsets (docs/linkage-fit.md)
    r_fp     = (F_prox(92 mm, 4 N) - 2.0 N) / 0.2 N         III.F (computed, weight FORCE_WEIGHT)
    r_fd     = (F_dist(92 mm, 4 N) - 1.4 N) / 0.14 N        III.F (computed, weight FORCE_WEIGHT)
    r_clear  = 10 max(0, (1 mm - clearance) / 1 mm)          links clear of the 90-94 mm disks
    r_centre = 10 max(0, (2 mm - min y) / 2 mm)              crank and links stay on their side
    r_trans  = 10 max(0, (25 deg - worst transmission angle) / 25 deg)   no toggle on 0-10 mm

``--weights`` multiplies residuals (e.g. ``fp92=1,fd92=1`` for the earlier equal-weight fit,
``kflat=0,kmean=0,slope05=0`` for its cost); docs/linkage-fit.md lists the alternatives and the
preset's figures.

Usage::

    python scripts/fit_linkage.py               # fit, print the report
    python scripts/fit_linkage.py --write       # ... and write the points into the presets
    python scripts/fit_linkage.py --evaluate    # report for the geometry in the preset now
    python scripts/fit_linkage.py --scheduler local --workers 2   # population on Dask (or an address)

Takes a few minutes on two cores (differential evolution, seeded, then Nelder-Mead).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution, minimize

from sensgrip.design.loader import parse_design
from sensgrip.design.model import GripperDesign
from sensgrip.errors import SensgripError
from sensgrip.mechanics.contact import Disk, proximal_contact_angle
from sensgrip.mechanics.report import point_segment_distance
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.twin.imperfections import Imperfections

MM = 1e-3
A, B, C, E = 36.28, 56.90, 18.60, 50.0  # Table 1 [mm]
DIAMETERS = (90.0, 91.0, 92.0, 93.0, 94.0)  # [mm]
BOUNDS = [(-math.pi, math.pi), (-70.0, 10.0), (0.0, 90.0), (-math.pi, math.pi), (10.0, 80.0), (-math.pi, math.pi)]
PRESETS = ("nylon", "steel")
#: which circle intersection gives H3: +1 puts B behind (outside) the proximal phalanx
BRANCH = 1.0
FITTED = ("H2", "H3", "H4", "H6", "H7")
#: weight of the computed (never measured) contact forces of III.F against the measured figures
FORCE_WEIGHT = 0.25
#: default residual weights (anything not listed: 1)
#: ``fpslope`` is reported, not fitted, by default: with it the measured targets are missed (docs/linkage-fit.md)
DEFAULT_WEIGHTS = {"fp92": FORCE_WEIGHT, "fd92": FORCE_WEIGHT, "fpslope": 0.0}
#: the twin's hinge-stiffness factor (III.D: measured drive stiffness ~20 % above the simulated one)
HINGE_SCALE = Imperfections().hinge_stiffness_scale


def _raw(name: str = "nylon") -> dict:
    return tomllib.loads((resources.files("sensgrip.design") / "data" / f"{name}.toml").read_text())


BASE = _raw()


def geometry(p: np.ndarray, branch: float = 1.0) -> dict[str, tuple[float, float]] | None:
    """Hinge positions [mm] from the six parameters, or None when the loop cannot close."""
    phi_c, x2, y2, psi, arm_i, beta = p
    pts = BASE["points"]
    h5 = np.array(pts["H5"])
    tip = np.array(pts["tip"])
    a_d = math.atan2(tip[1] - h5[1], tip[0] - h5[0])
    h4 = h5 + C * np.array([math.cos(a_d + phi_c), math.sin(a_d + phi_c)])
    h2 = np.array([x2, y2])
    d = float(np.linalg.norm(h4 - h2))
    if not (abs(B - A) + 1.0 < d < A + B - 1.0):  # 1 mm margin: no loop built at a toggle
        return None
    # circle-circle intersection; take the solution on the back (outer) side of H2->H4
    a = (A**2 - B**2 + d**2) / (2 * d)
    h = math.sqrt(max(A**2 - a**2, 0.0))
    ev = (h4 - h2) / d
    nv = np.array([-ev[1], ev[0]])
    h3 = h2 + a * ev + branch * h * nv
    u3 = (h3 - h2) / A
    rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    h6 = h2 + arm_i * rot @ u3
    h7 = h6 + E * np.array([math.cos(beta), math.sin(beta)])
    return {"H2": tuple(h2), "H3": tuple(h3), "H4": tuple(h4), "H6": tuple(h6), "H7": tuple(h7)}


def make_design(points: dict[str, tuple[float, float]], preset: str = "nylon") -> GripperDesign:
    raw = _raw(preset)
    raw["points"] = dict(raw["points"], **{k: [float(v[0]), float(v[1])] for k, v in points.items()})
    return parse_design(raw, f"fit({preset})")


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cosang = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))


def metrics(design: GripperDesign, n_grid: int = 41) -> dict[str, float]:
    """Every figure the cost uses, computed with the sensgrip model itself."""
    model = GripperModel(design)
    l0 = design.palm_half_width
    out: dict[str, float] = {}
    # free closing motion over the whole stroke: slope, stiffness, transmission angles
    # 0.1 mm steps: the Fig. 13 window and the 0.5 mm slope window get enough points
    xf = np.linspace(0.0, design.slider.stroke, round(design.slider.stroke / (0.1 * MM)) + 1)
    free = model.sweep(xf)
    tp = free.theta_p[:, 0]
    out["k0"] = float(free.stiffness[0])
    out["free_x"], out["free_k"] = xf, free.stiffness
    out["slope_x0"] = float((tp[1] - tp[0]) / ((xf[1] - xf[0]) / MM))
    near = xf <= 0.5 * MM + 1e-12
    out["slope05"] = float(np.polyfit(xf[near] / MM, tp[near], 1)[0])
    onsets = []
    for d in DIAMETERS:
        target = float(proximal_contact_angle(d * MM, l0))
        if not (tp.min() < target < tp[0]):
            onsets.append(np.nan)
            continue
        onsets.append(float(np.interp(-target, -tp, xf)) / MM)
    onsets_arr = np.array(onsets)
    out["onsets"] = onsets_arr
    if np.all(np.isfinite(onsets_arr)):
        thetas = proximal_contact_angle(np.array(DIAMETERS) * MM, l0)
        out["slope"] = float(np.polyfit(onsets_arr, thetas, 1)[0])
    else:
        out["slope"] = np.nan
    pt = free.point
    trans = []
    for a, b, c in (("H3@crank.r", "H2@crank.r", "H4@coupler.r"), ("H6@crank.r", "H2@crank.r", "H7@input.r")):
        # transmission angle at the joint between the crank arm and the link it drives
        joint = pt(a)
        trans.append(_angle(pt(b) - joint, pt(c) - joint))
    for a, b, c in (("H4@distal.r", "H5@distal.r", "H3@coupler.r"),):
        joint = pt(a)
        trans.append(_angle(pt(b) - joint, pt(c) - joint))
    tr = np.concatenate(trans)
    out["transmission_min_deg"] = float(np.min(np.minimum(tr, 180.0 - tr)))
    ys = [pt(n)[:, 1].min() for n in ("H2@crank.r", "H3@crank.r", "H6@crank.r", "H4@distal.r")]
    out["min_y_mm"] = float(min(ys)) / MM
    # object sweeps
    xg = np.linspace(0.0, 8.0 * MM, n_grid)
    clear = np.inf
    kh = []
    fp_locked = []
    for d in (90.0, 92.0, 94.0):
        disk = Disk(d * MM)
        res = model.sweep(xg, disk, f_max=4.0)
        prox = res.onsets("proximal")
        dist = res.onsets("distal")
        half = np.flatnonzero(res.pose == 1)
        kh.append(float(res.stiffness[half[0]]) if half.size else np.nan)
        # the proximal phalanx's force from the distal touch on (0 where it lifts off: pose DISTAL_ONLY)
        touched = np.flatnonzero(res.pose >= 1)
        after = res.contact_force[touched[0]:, 0, 0] if touched.size else np.zeros(1)
        distal_on = res.contact_force[touched[0]:, 0, 1] > 0.0 if touched.size else np.zeros(1, bool)
        fp_locked.append(float(np.min(after[distal_on])) if np.any(distal_on) else np.nan)
        if d == 92.0:  # III.F: in full contact both contact forces grow linearly with the actuator force
            lk = np.flatnonzero(res.force_controlled)
            out["fp_slope"] = (float(np.polyfit(res.force[lk], res.contact_force[lk, 0, 0], 1)[0])
                               if lk.size > 2 else np.nan)
        if d == 94.0:
            out["xp94"] = prox[0] / MM if prox else np.nan
            out["xd94"] = dist[0] / MM if dist else np.nan
        if d == 92.0:
            locked = res.force_controlled
            if locked.any() and abs(res.force[-1] - 4.0) < 1e-9:
                out["fp92"], out["fd92"] = (float(v) for v in res.contact_force[-1, 0])
            else:
                out["fp92"] = out["fd92"] = np.nan
            out["xd92"] = dist[0] / MM if dist else np.nan
            out["xp92"] = prox[0] / MM if prox else np.nan
        centre = disk.centre_xy
        for a, b in (("H3@coupler.r", "H4@coupler.r"), ("H2@crank.r", "H3@crank.r"), ("H2@crank.r", "H6@crank.r"),
                     ("H6@input.r", "H7@input.r"), ("H5@distal.r", "H4@distal.r")):
            dmin = point_segment_distance(centre, res.point(a), res.point(b)).min() - disk.radius
            clear = min(clear, float(dmin))
    out["kh_min"] = float(np.nanmin(kh)) if np.any(np.isfinite(kh)) else np.nan
    out["fp_min"] = float(np.min(fp_locked)) if np.all(np.isfinite(fp_locked)) else np.nan
    x90 = out["onsets"][0] * MM if np.isfinite(out["onsets"][0]) else np.nan
    window = out["free_x"] <= x90
    ok = np.isfinite(x90) and window.sum() > 1
    out["k_drop"] = float(np.ptp(out["free_k"][window])) if ok else np.nan
    out["k_mean"] = float(np.mean(out["free_k"][window])) if ok else np.nan
    out["kh"] = np.array(kh)
    out["clearance_mm"] = clear / MM
    return out


def residuals(m: dict[str, float]) -> dict[str, float]:
    """Unweighted residuals of the module docstring, |r| <= 1 meets each target."""
    return {
        "slope": (m["slope"] + 0.0221) / (0.05 * 0.0221),
        "slope05": (m["slope05"] + 0.0221) / (0.05 * 0.0221),
        "xp94": (m["xp94"] - 1.0) / 0.15,
        "xd94": (m["xd94"] - 3.75) / 0.15,
        # ranges, not points: inside the published range the stiffness is free (5 N/m of slack outside costs 1)
        "k0": (max(0.0, m["k0"] - 168.0) + max(0.0, 112.0 - m["k0"])) / 5.0,
        "kmean": (max(0.0, HINGE_SCALE * m["k_mean"] - 210.0) + max(0.0, 201.0 - HINGE_SCALE * m["k_mean"])) / 5.0,
        "kflat": HINGE_SCALE * m["k_drop"] / 6.0,
        "kh": float(np.sum(np.maximum(0.0, (450.0 - m["kh"]) / 50.0))),
        "fpmin": max(0.0, (0.3 - m["fp_min"]) / 0.1),
        "fpslope": max(0.0, (0.1 - m["fp_slope"]) / 0.05),
        "fp92": (m["fp92"] - 2.0) / 0.2,
        "fd92": (m["fd92"] - 1.4) / 0.14,
        "clear": 10.0 * max(0.0, (1.0 - m["clearance_mm"]) / 1.0),
        "centre": 10.0 * max(0.0, (2.0 - m["min_y_mm"]) / 2.0),
        "trans": 10.0 * max(0.0, (25.0 - m["transmission_min_deg"]) / 25.0),
    }


def weighted(r: dict[str, float], weights: dict[str, float] | None = None) -> np.ndarray:
    """The weighted residual vector: DEFAULT_WEIGHTS, overridden by ``weights``."""
    w = dict(DEFAULT_WEIGHTS, **(weights or {}))
    return np.array([w.get(k, 1.0) * v for k, v in r.items()], dtype=float)


def cost(p: np.ndarray, weights: dict[str, float] | None = None, branch: float = BRANCH) -> float:
    """J = sum of squared (weighted) residuals; weights and branch are passed explicitly so that
    worker processes (which re-import this module) see them."""
    weights = weights or {}
    pts = geometry(p, branch)
    if pts is None:
        return 1e6
    try:
        m = metrics(make_design(pts), n_grid=33)
    except (SensgripError, np.linalg.LinAlgError, FloatingPointError, ValueError):
        return 1e5
    values = weighted(residuals(m), weights)
    if not np.all(np.isfinite(values)):
        return 1e4 + float(np.sum(np.nan_to_num(values, nan=0.0) ** 2))
    return float(np.sum(values**2))


def report(points: dict[str, tuple[float, float]], weights: dict[str, float] | None = None) -> dict[str, float]:
    m = metrics(make_design(points), n_grid=401)
    r = residuals(m)
    print("geometry [mm]: " + ", ".join(f"{k} = ({v[0]:.3f}, {v[1]:.3f})" for k, v in points.items()))
    print(f"  slope (eq 18 regression) {m['slope']:.5f} rad/mm; over 0-0.5 mm {m['slope05']:.5f}; "
          f"at X=0 {m['slope_x0']:.5f} rad/mm")
    print(f"  94 mm onsets: proximal {m['xp94']:.3f} mm, distal {m['xd94']:.3f} mm")
    print(f"  proximal onsets 90..94 mm: {np.array2string(m['onsets'], precision=3)} mm")
    print(f"  no-contact stiffness over the Fig. 13 window (0 to the 90 mm onset): mean {m['k_mean']:.1f}, "
          f"range {m['k_drop']:.1f} N/m (x {HINGE_SCALE:g} in the twin: {HINGE_SCALE * m['k_mean']:.1f} / "
          f"{HINGE_SCALE * m['k_drop']:.1f} N/m)")
    print(f"  no-contact stiffness {m['k0']:.1f} N/m; half-contact at onset 90/92/94: "
          f"{np.array2string(m['kh'], precision=0)} N/m")
    print(f"  92 mm at 4 N: proximal {m['fp92']:.3f} N, distal {m['fd92']:.3f} N; smallest proximal force in full "
          f"contact on 90/92/94 mm up to 4 N: {m['fp_min']:.3f} N; dF_prox/dF_act locked {m['fp_slope']:+.3f}")
    print(f"  clearance to disks {m['clearance_mm']:.2f} mm; min y {m['min_y_mm']:.2f} mm; "
          f"worst transmission angle {m['transmission_min_deg']:.1f} deg")
    print("  residuals: " + ", ".join(f"{k} {v:+.2f}" for k, v in r.items()))
    total = float(np.sum(weighted(r, weights) ** 2))
    print(f"  cost J = {total:.4f} (weights {dict(DEFAULT_WEIGHTS, **(weights or {}))}, others 1)")
    m["cost"] = total
    return m


def write_points(points: dict[str, tuple[float, float]], cost_value: float) -> None:
    root = Path(__file__).resolve().parents[1] / "src" / "sensgrip" / "design" / "data"
    for preset in PRESETS:
        path = root / f"{preset}.toml"
        text = path.read_text()
        for name in FITTED:
            x, y = points[name]
            text, n = re.subn(rf"(?m)^{name} = \[.*\]$", f"{name} = [{x:.4f}, {y:.4f}]", text)
            if n != 1:
                raise SystemExit(f"{path}: could not find the line of point {name}")
        text = re.sub(r'(?m)^geometry = ".*"$',
                      f'geometry = "H2, H3, H4, H6, H7 fitted by scripts/fit_linkage.py (cost J = {cost_value:.3f}; '
                      'cost function in its docstring)"', text)
        path.write_text(text)
        print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the fitted points into the presets")
    ap.add_argument("--evaluate", action="store_true", help="only report the geometry now in the nylon preset")
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--workers", type=int, default=2,
                    help="processes evaluating the population (SciPy's pool, or the LocalCluster with --scheduler)")
    ap.add_argument("--scheduler", default=None,
                    help="evaluate the population on Dask: 'local' (a LocalCluster of --workers processes) or the "
                         "address of a running scheduler (sensgrip.studies.engine; pip install 'sensgrip[dask]')")
    ap.add_argument("--weights", default="", help="residual multipliers, e.g. 'fp92=0.3,fd92=0.3'")
    ap.add_argument("--polish", default=None,
                    help="skip the differential evolution: Nelder-Mead from these six parameters (comma-separated, "
                         "as printed by a fit)")
    ap.add_argument("--branch", type=float, default=1.0, choices=(1.0, -1.0),
                    help="+1: coupler B behind the proximal phalanx; -1: on the palm side")
    args = ap.parse_args(argv)
    weights: dict[str, float] = {}
    for item in filter(None, args.weights.split(",")):
        key, value = item.split("=")
        weights[key.strip()] = float(value)
    extra = (weights, args.branch)
    if args.evaluate:
        report({k: tuple(BASE["points"][k]) for k in FITTED}, weights)
        return 0
    if args.polish is not None:
        start = np.array([float(v) for v in args.polish.split(",")])
        nm = minimize(cost, start, args=extra, method="Nelder-Mead",
                      options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 3000})
        print(f"Nelder-Mead from the given parameters: J = {nm.fun:.4f}; parameters "
              f"{np.array2string(nm.x, precision=5, separator=',')}")
        points = geometry(nm.x, args.branch)
        if points is None:
            print("no closable geometry found", file=sys.stderr)
            return 1
        m = report(points, weights)
        if args.write:
            write_points(points, m["cost"])
        return 0
    t0 = time.perf_counter()
    engine = None
    if args.scheduler is not None:
        from sensgrip.studies.engine import DaskMap

        try:
            engine = DaskMap(args.scheduler, args.workers if args.scheduler == "local" else None)  # an address has its own workers
        except SensgripError as exc:  # no dask, or a scheduler that does not answer: one line, exit 2
            print(f"error: {exc}", file=sys.stderr)
            return 2
    try:
        # a map-like ``workers`` gets each generation's whole population in one call (deferred updating)
        de = differential_evolution(cost, BOUNDS, args=extra, seed=args.seed, maxiter=args.maxiter, popsize=12,
                                    tol=1e-8, mutation=(0.5, 1.0), recombination=0.8, polish=False,
                                    workers=engine if engine is not None else args.workers,
                                    updating="deferred" if engine is not None or args.workers != 1 else "immediate")
    finally:
        if engine is not None:
            engine.close()
    print(f"differential evolution: J = {de.fun:.4f} after {de.nfev} evaluations ({time.perf_counter() - t0:.0f} s)")
    nm = minimize(cost, de.x, args=extra, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 3000})
    best = nm.x if nm.fun < de.fun else de.x
    print(f"Nelder-Mead: J = {min(nm.fun, de.fun):.4f}; parameters {np.array2string(best, precision=5, separator=',')}")
    points = geometry(best, args.branch)
    if points is None:
        print("no closable geometry found", file=sys.stderr)
        return 1
    m = report(points, weights)
    if args.write:
        write_points(points, m["cost"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
