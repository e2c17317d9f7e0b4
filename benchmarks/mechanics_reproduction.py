"""Issue 2 figures: the kinetostatic model against the thesis, its speed and its robustness.

Run::

    python benchmarks/mechanics_reproduction.py            # all three parts
    python benchmarks/mechanics_reproduction.py --quick    # fewer timing runs

Prints a reproduction table (published vs model vs error), the sweep timing (median wall time
of the 401-step 0-8 mm sweep of both fingers on a rigid 92 mm disk, with the force residual
after convergence), and the robustness grid d = 70..100 mm x object stiffness {rigid, 1e3 ..
1e6 N/m}.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

from sensgrip.design.loader import load_design, parse_design
from sensgrip.design.model import GripperDesign
from sensgrip.errors import ObjectSizeError, SensgripError
from sensgrip.mechanics.contact import Disk, Pose, proximal_contact_angle
from sensgrip.mechanics.statics import pivot_statics_at
from sensgrip.mechanics.sweep import GripperModel, graspable_diameters

MM = 1e-3
GRID = np.linspace(0.0, 8.0 * MM, 401)
REPO = Path(__file__).resolve().parents[1]


def row(name: str, published: str, model: str, target: str, ok: bool | None) -> str:
    mark = "" if ok is None else ("yes" if ok else "NO")
    return f"| {name} | {published} | {model} | {target} | {mark} |"


def transition_width(model: GripperModel, disk: Disk, x_event: float, half_span: float = 0.05 * MM) -> float:
    """10-90 % width of the drive-stiffness rise around a contact onset, on a fine local sweep [m]."""
    x = np.linspace(max(x_event - half_span, 0.0), x_event + half_span, 2001)
    r = model.sweep(x, disk)
    k = r.stiffness
    k_lo, k_hi = k[0], k[-1]
    frac = (k - k_lo) / (k_hi - k_lo)
    above10 = x[np.argmax(frac >= 0.1)]
    above90 = x[np.argmax(frac >= 0.9)]
    return float(above90 - above10)


def pre_refit_design() -> GripperDesign:
    """The nylon preset with its linkage points before the issue-8 refit (tests/data/nylon_pre_refit_points.toml)."""
    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    raw["points"].update(tomllib.loads((REPO / "tests" / "data" / "nylon_pre_refit_points.toml").read_text()))
    return parse_design(raw, "nylon (pre-refit geometry)")


def pivot_limit_rows(design: GripperDesign, label: str) -> list[str]:
    """Fig. 35 rows: the sweep with every hinge softened 1e9 times against the pivot statics (eqs 6-15).

    At the first locked row the analytic statics gives the proximal and distal forces for the
    sweep's F; where it gives a negative proximal force the pivots admit no both-contact
    equilibrium and the sweep must report the proximal lift-off at the lock instead.
    """
    soft = GripperModel(dataclasses.replace(design, hinges=tuple(
        dataclasses.replace(h, stiffness=h.stiffness * 1e-9) for h in design.hinges)))
    rs = soft.sweep(GRID, Disk(92 * MM), f_max=10.0)
    locked = np.flatnonzero(rs.force_controlled)
    first = pivot_statics_at(rs, int(locked[0]))
    if first.f_proximal < 0:
        lifted = [e for e in rs.events if e.kind == "lift_off" and e.contact == "proximal"]
        lock_x = min(e.x for e in rs.events if e.kind == "lock")
        ok = bool(lifted) and abs(lifted[0].x - lock_x) < 1e-9
        return [row(f"hinge stiffness -> 0, {label}: pivot statics' proximal force in full contact (92 mm)",
                    "> 0 (Fig. 35)", f"{first.f_proximal / rs.force[locked[0]]:+.3f} F (negative: no both-contact "
                    f"equilibrium); sweep lifts the proximal off at the lock: {'yes' if ok else 'no'}",
                    "sweep agrees in kind", ok)]
    worst = 0.0
    for i in locked:
        st = pivot_statics_at(rs, int(i))
        worst = max(worst, float(np.max(np.abs(rs.contact_force[i, 0] / [st.f_proximal, st.f_distal] - 1))))
    return [row(f"hinge stiffness -> 0, {label}: numerical vs analytic pivot contact forces (92 mm, up to 10 N)",
                "agree (Fig. 35)", f"max relative difference {worst:.1e} over {locked.size} locked rows",
                "<= 0.5 %", worst <= 5e-3)]


def reproduction(model: GripperModel) -> list[str]:
    design = model.design
    l0 = design.palm_half_width
    out = ["| figure | thesis | model | target | reached |", "|---|---|---|---|---|"]
    sweeps = {d: model.sweep(GRID, Disk(d * MM), f_max=4.0) for d in (90, 91, 92, 93, 94)}
    onsets = np.array([sweeps[d].onsets("proximal")[0] for d in (90, 91, 92, 93, 94)])
    theta_onset = np.array([[e.theta_p for e in sweeps[d].events if e.kind == "touch" and e.contact == "proximal"
                             and e.finger == "r"][0] for d in (90, 91, 92, 93, 94)])
    theta_eq17 = proximal_contact_angle(np.array([90, 91, 92, 93, 94]) * MM, l0)
    slope_reg = float(np.polyfit(onsets / MM, theta_eq17, 1)[0])
    free = model.sweep(np.linspace(0, 0.02 * MM, 3))
    slope_x0 = float((free.theta_p[1, 0] - free.theta_p[0, 0]) / (0.01))
    err = slope_reg / -0.0221 - 1
    out.append(row("no-contact slope dtheta_p/dX (eq 18 regression over the 90-94 mm onsets)", "-0.0221 rad/mm",
                   f"{slope_reg:.5f} rad/mm ({err:+.1%}); at X = 0: {slope_x0:.5f}", "+-5 %", abs(err) <= 0.05))
    xp94 = sweeps[94].onsets("proximal")[0] / MM
    xd94 = sweeps[94].onsets("distal")[0] / MM
    out.append(row("94 mm: proximal onset", "1.0 mm", f"{xp94:.3f} mm ({xp94 - 1.0:+.3f})", "+-0.15 mm",
                   abs(xp94 - 1.0) <= 0.15))
    out.append(row("94 mm: distal onset", "3.75 mm", f"{xd94:.3f} mm ({xd94 - 3.75:+.3f})", "+-0.15 mm",
                   abs(xd94 - 3.75) <= 0.15))
    dev = float(np.max(np.abs(theta_onset - theta_eq17)))
    mono = bool(np.all(np.diff(onsets) < 0))
    out.append(row("90-94 mm proximal onsets vs eq 17 at simulated theta_p", "eq 17",
                   f"max |dtheta| = {dev:.1e} rad; onsets {np.array2string(onsets / MM, precision=3)} mm, "
                   f"{'monotonic' if mono else 'NOT monotonic'}", "1e-6 rad, monotonic", dev <= 1e-6 and mono))
    near = np.linspace(0.0, 0.5 * MM, 11)
    slope05 = float(np.polyfit(near / MM, model.sweep(near).theta_p[:, 0], 1)[0])
    err05 = slope05 / -0.0221 - 1
    out.append(row("eq 18 as the free path's slope: least squares dtheta_p/dX over 0 <= X <= 0.5 mm", "-0.0221 rad/mm",
                   f"{slope05:.5f} rad/mm ({err05:+.1%})", "+-5 %", abs(err05) <= 0.05))
    k0 = float(free.stiffness[0])
    no_contact = sweeps[90].stiffness[sweeps[90].pose == Pose.NO_CONTACT]
    window = sweeps[90].pose == Pose.NO_CONTACT
    k_win = sweeps[90].stiffness[window & (sweeps[90].x >= 0.0)]
    out.append(row("no-contact stiffness over Fig. 13's window (X = 0 to the 90 mm onset): max - min",
                   "flat: the 0.5 mm band is 8 N/m with the sensors (III.C)",
                   f"{np.ptp(k_win):.1f} N/m ({k_win.min():.1f}-{k_win.max():.1f}; x 1.2 in the twin: "
                   f"{1.2 * np.ptp(k_win):.1f} N/m)", "<= 6 N/m after x 1.2", 1.2 * np.ptp(k_win) <= 6.0))
    out.append(row("no-contact drive stiffness (2 fingers)", "110 N/m (5.5.3); meas. ~200 = sim +20 % (III.D)",
                   f"{k0:.1f} N/m at X = 0; {no_contact.min():.1f}-{no_contact.max():.1f} over 90 mm no-contact",
                   "110-170 N/m", 110 <= k0 <= 170))
    kh = []
    kh_min = []
    for d in (90, 91, 92, 93, 94):
        r = sweeps[d]
        half = r.pose == Pose.HALF_CONTACT
        kh.append(float(r.stiffness[half][0]))
        kh_min.append(float(r.stiffness[half].min()))
    out.append(row("half-contact stiffness at onset, 90..94 mm", "> 400 N/m threshold (III.E)",
                   f"{np.array2string(np.array(kh), precision=0)} N/m (minimum over half contact "
                   f"{np.array2string(np.array(kh_min), precision=0)})", "> 400 N/m", min(kh) > 400))
    r92 = sweeps[92]
    lk = r92.force_controlled
    fp_slope = float(np.polyfit(r92.force[lk], r92.contact_force[lk, 0, 0], 1)[0]) if lk.sum() > 2 else float("nan")
    out.append(row("92 mm, full contact: dF_proximal / dF_act", "> 0 ('the contact forces increase linearly', III.F)",
                   f"{fp_slope:+.3f}", "> 0", fp_slope > 0))
    fp, fd = r92.contact_force[-1, 0]
    ok_f = abs(r92.force[-1] - 4.0) < 1e-9 and fp > 0 and fd > 0
    out.append(row("92 mm at F_act = 4 N: proximal / distal contact force", "~2 N / ~1.4 N (III.F)",
                   f"{fp:.3f} / {fd:.3f} N", "both positive, ~2 / ~1.4", ok_f and abs(fp - 2) < 0.3
                   and abs(fd - 1.4) < 0.21))
    # transition regions: rigid contact gives an exact jump at the located event
    widths = []
    worst_width = 0.0
    for k in (1e5, 1e6):
        disk = Disk(92 * MM, stiffness=k)
        w1 = transition_width(model, disk, r92.onsets("proximal")[0])
        w2 = transition_width(model, disk, r92.onsets("distal")[0])
        widths.append(f"k = {k:.0e}: I {w1 / MM:.4f} mm, II {w2 / MM:.4f} mm")
        worst_width = max(worst_width, w1, w2)
    out.append(row("transition regions I / II (92 mm), 10-90 % of the stiffness rise", "0.01 / 0.01 mm (Table 5 Sim.)",
                   "rigid: 0 / 0 (event-located jump); " + "; ".join(widths), "<= 0.01 mm",
                   worst_width <= 0.01 * MM))
    # Appendix A / Fig. 35: hinge stiffness -> 0, numerical vs analytic pivot statics (eqs 6-15).
    # On the refitted preset the analytic statics itself gives the proximal phalanx a negative force
    # in full contact (it unloads as F rises, docs/linkage-fit.md), so a both-contact equilibrium does
    # not exist with pivots: the two are compared in kind there (the sweep must lift the proximal off
    # at the lock) and in value on the pre-refit geometry, whose proximal phalanx stays loaded.
    out.extend(pivot_limit_rows(design, "preset"))
    out.extend(pivot_limit_rows(pre_refit_design(), "pre-refit geometry"))
    locked = r92.force_controlled
    ratio = np.diff(r92.contact_force[locked, 0, 0]) / np.diff(r92.contact_force[locked, 0, 1])
    spread = float(np.ptp(ratio) / abs(np.mean(ratio)))
    out.append(row("full contact: dF_proximal / dF_distal (92 mm)", "constant (eq 16)",
                   f"{np.mean(ratio):.4f}, relative spread {spread:.1e}", "constant", spread < 1e-6))
    d_min, d_max = graspable_diameters(model)
    out.append(row("graspable centred disks over the 10 mm stroke", "70-100 mm (6.3, design range)",
                   f"{d_min / MM:.1f}-{d_max / MM:.1f} mm", "-", None))
    return out


def timing(model: GripperModel, runs: int) -> list[str]:
    disk = Disk(92 * MM)
    model.sweep(GRID, disk, f_max=4.0)  # warm-up: compiles the solver for this disk
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = model.sweep(GRID, disk, f_max=4.0, symmetric=True)
        times.append(time.perf_counter() - t0)
    t_two = []
    for _ in range(max(3, runs // 5)):
        t0 = time.perf_counter()
        model.sweep(GRID, disk, f_max=4.0, symmetric=False)
        t_two.append(time.perf_counter() - t0)
    # force convergence: restart Newton from the converged rows and see how far the force moves
    solver = model.solver(disk)
    moving = ~r.force_controlled
    act = np.stack([r.finger_pose[moving, 0] >= Pose.HALF_CONTACT, r.finger_pose[moving, 0] == Pose.FULL_CONTACT], 1)
    nu0 = r.contact_force[moving, 0]
    eq, ok = solver.solve(r.x[moving], r.body_rotation[moving], None, nu0, act, raise_on_failure=False)
    df = float(np.max(np.abs(eq.force - r.force[moving])))
    return [
        f"401-step 0-8 mm sweep, rigid 92 mm disk, both fingers (symmetric one-finger solve): "
        f"median {statistics.median(times) * 1e3:.2f} ms over {runs} runs (min {min(times) * 1e3:.2f} ms)",
        f"same sweep with both fingers solved explicitly: median {statistics.median(t_two) * 1e3:.2f} ms",
        f"force change when Newton restarts from the converged rows: {df:.1e} N (target 1e-6 N)",
    ]


def robustness(model: GripperModel) -> list[str]:
    ok = clear = other = 0
    lines = []
    for d in range(70, 101):
        for k in (None, 1e3, 1e4, 1e5, 1e6):
            try:
                r = model.sweep(GRID, Disk(d * MM, stiffness=k), f_max=4.0 if k is None else None)
                if not np.all(np.isfinite(r.force)):
                    other += 1
                    lines.append(f"  d = {d} mm, k = {k}: non-finite force")
                else:
                    ok += 1
            except ObjectSizeError:
                clear += 1
            except SensgripError as exc:
                clear += 1
                lines.append(f"  d = {d} mm, k = {k}: {type(exc).__name__}: {exc}")
            except Exception as exc:  # noqa: BLE001 - the benchmark counts anything unexpected
                other += 1
                lines.append(f"  d = {d} mm, k = {k}: UNEXPECTED {type(exc).__name__}: {exc}")
    head = (f"robustness: {ok} sweeps converged, {clear} stopped with a clear sensgrip error "
            f"(object too small/large for the stroke), {other} failed otherwise, of {31 * 5}")
    return [head] + lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="nylon")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    model = GripperModel(load_design(args.design))
    print(f"## Reproduction ({args.design})\n")
    print("\n".join(reproduction(model)))
    print("\n## Speed\n")
    print("\n".join(timing(model, 20 if args.quick else 100)))
    print("\n## Robustness\n")
    print("\n".join(robustness(model)))


if __name__ == "__main__":
    main()
