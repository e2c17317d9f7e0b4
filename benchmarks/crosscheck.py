"""Issue 8 §1 figures (and the start of §2): sensgrip against MuJoCo on three designs.

Run::

    pip install 'sensgrip[mujoco]'
    python benchmarks/crosscheck.py            # agreement table + MuJoCo time at matched accuracy
    python benchmarks/crosscheck.py --quick    # 101 set-points in the timing part instead of 401

Part 1, agreement: for each design, sensgrip's 401-step sweep over the stroke on a centred rigid
disk against MuJoCo's rigid statics of the same design (:mod:`sensgrip.crosscheck.statics`:
Newton on qpos with MuJoCo's kinematics, springs, loop closures and sphere-capsule distances),
row by row up to the lock.  Targets (issue 8): <= 1e-5 N in force and contact force, <= 0.1 um in
onsets.  Designs: the nylon preset (92 mm disk), ``tests/data/nylon_uneven_hinges.toml`` (every
hinge stiffness changed by its own factor; 92 mm) and ``tests/data/fourbar_finger.toml`` (a
three-body four-bar-driven finger that is not the thesis's linkage; 45 mm).

Part 2, time at matched accuracy: MuJoCo used as a simulator (:mod:`sensgrip.crosscheck.relax`:
soft constraints, damped dynamics, a position servo, ``mj_step`` to rest at every set-point),
over a ladder of time steps dt and settling tolerances, single runs and Richardson pairs
(dt, 2 dt).  Its error is the largest |F_MuJoCo(X) - F_sensgrip(X)| over the set-points, with X
read from MuJoCo's slide joint.  For 1e-4 N and 1e-5 N the cheapest MuJoCo configuration
reaching it is timed against sensgrip's warm sweep of the same set-points (model compiled,
solver cached), and the ratio printed.  The errors are deterministic, wall times are not: the
ladder picks the configuration by its mj_step count, then that run is repeated 3 times,
interleaved with 10 runs of sensgrip's sweep after each, and the ratio uses the fastest of each
(the run least disturbed by other load on a shared machine).  Read the ratios, not the absolute
times.  ``benchmarks/run.py`` prints the issue's table: there MuJoCo's settings are searched
further (settling-check interval, integrator, damping, solver iterations) and the fastest run
within each target is timed.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from sensgrip.crosscheck.compare import crosscheck, format_agreement
from sensgrip.crosscheck.relax import RelaxSweep, extrapolate_dt2, relax_sweep
from sensgrip.design.loader import load_design
from sensgrip.errors import ConvergenceError
from sensgrip.mechanics import Disk, GripperModel

MM = 1e-3
UM = 1e-6
DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
CASES = [("nylon", 92.0), (str(DATA / "nylon_uneven_hinges.toml"), 92.0), (str(DATA / "fourbar_finger.toml"), 45.0)]
FORCE_TARGET = 1e-5  # [N], issue 8 §1
ONSET_TARGET = 0.1 * UM  # [m], issue 8 §1
TIMESTEPS = (1.6e-3, 8e-4, 4e-4, 2e-4, 1e-4)  # [s]
SETTLE = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)  # joint velocity [rad/s, m/s] and force imbalance [N m, N] at rest
MATCHED = (1e-4, 1e-5)  # [N], issue 8 §2


def agreement() -> list[str]:
    results = [crosscheck(load_design(name), d_mm * MM) for name, d_mm in CASES]
    lines = format_agreement(results)
    for r in results:
        ok = (r.force_diff <= FORCE_TARGET and r.contact_force_diff <= FORCE_TARGET and r.onset_diff <= ONSET_TARGET
              and r.events_agree)
        lines.append(f"  {r.design}: rows to X = {r.x_end / MM:.4f} mm, events "
                     f"{', '.join(sorted({f'{o.kind} {o.contact}' for o in r.onsets}))}; targets "
                     f"(<= 1e-5 N, <= 0.1 um) {'met' if ok else 'NOT met'}; MuJoCo statics {r.mujoco_seconds:.2f} s")
    lines.append(f"  MuJoCo {results[0].mujoco_version}")
    return lines


def relax_errors(model: GripperModel, disk: Disk, run: RelaxSweep) -> tuple[float, float]:
    """Largest force and contact-force error of a relaxed run against sensgrip at the run's X [N]."""
    ref = model.sweep(run.x, disk)
    n = ref.x.size
    if n < run.x.size:
        return math.inf, math.inf
    cf = np.concatenate([ref.contact_force[:, 0, :], ref.contact_force[:, 1, :]], axis=1)
    return float(np.max(np.abs(run.force - ref.force))), float(np.max(np.abs(run.contact_force - cf)))


def sensgrip_time(model: GripperModel, x: np.ndarray, disk: Disk, runs: int = 20) -> float:
    """Fastest wall time of ``runs`` warm sweeps of ``x`` [s] (the first call compiles the solver)."""
    model.sweep(x, disk)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        model.sweep(x, disk)
        times.append(time.perf_counter() - t0)
    return min(times)


def matched_accuracy(name: str, d_mm: float, n_points: int) -> list[str]:
    design = load_design(name)
    disk = Disk(d_mm * MM)
    model = GripperModel(design)
    lock = next(e.x for e in model.sweep(np.linspace(0, design.slider.stroke, 401), disk).events if e.kind == "lock")
    x = np.linspace(0.0, 0.99 * lock, n_points)  # up to just before the rigid lock
    centre = (disk.radius, 0.0)

    t_sensgrip = sensgrip_time(model, x, disk)

    lines = [f"{design.name}, {d_mm:g} mm disk, {n_points} set-points 0-{x[-1] / MM:.3f} mm (99 % of the lock "
             f"X): sensgrip warm sweep {t_sensgrip * 1e3:.2f} ms (fastest of 20)",
             f"  {'MuJoCo run':<42} {'steps':>8} {'time [s]':>9} {'max|dF| [N]':>12} {'max|dFc| [N]':>12}"]
    runs: dict[tuple[float, float], RelaxSweep] = {}
    rows: list[tuple[str, int, float, tuple]] = []  # label, mj_step calls, force error, (dt, settle, pair)
    for settle in SETTLE:
        for dt in TIMESTEPS:
            label = f"dt {dt:.1e} s, settle {settle:.0e}"
            try:
                run = relax_sweep(design, x, centre, disk.radius, timestep=dt, settle_velocity=settle,
                                  settle_force=settle)
            except ConvergenceError as exc:
                lines.append(f"  {label:<42} did not settle: {exc}")
                continue
            runs[(dt, settle)] = run
            ef, ec = relax_errors(model, disk, run)
            rows.append((label, run.steps, ef, (dt, settle, False)))
            lines.append(f"  {label:<42} {run.steps:8d} {run.seconds:9.3f} {ef:12.2e} {ec:12.2e}")
        for dt in TIMESTEPS:
            if (dt, settle) in runs and (2 * dt, settle) in runs:
                ext = extrapolate_dt2(runs[(dt, settle)], runs[(2 * dt, settle)])
                ef, ec = relax_errors(model, disk, ext)
                label = f"Richardson dt {dt:.1e}+{2 * dt:.1e}, settle {settle:.0e}"
                rows.append((label, ext.steps, ef, (dt, settle, True)))
                lines.append(f"  {label:<42} {ext.steps:8d} {ext.seconds:9.3f} {ef:12.2e} {ec:12.2e}")
    for target in MATCHED:
        ok = [r for r in rows if r[2] <= target]
        if not ok:
            lines.append(f"  at {target:.0e} N: no MuJoCo configuration of the ladder reaches it")
            continue
        label, steps, err, (dt, settle, pair) = min(ok, key=lambda r: r[1])
        t_mj, t_sg = math.inf, math.inf
        for _ in range(3):
            run = relax_sweep(design, x, centre, disk.radius, timestep=dt, settle_velocity=settle, settle_force=settle)
            if pair:
                run = extrapolate_dt2(run, relax_sweep(design, x, centre, disk.radius, timestep=2 * dt,
                                                       settle_velocity=settle, settle_force=settle))
            t_mj = min(t_mj, run.seconds)
            t_sg = min(t_sg, sensgrip_time(model, x, disk, runs=10))
        lines.append(f"  at {target:.0e} N: cheapest MuJoCo run {label} ({err:.1e} N, {steps} steps) takes "
                     f"{t_mj:.3f} s against sensgrip's {t_sg * 1e3:.2f} ms (fastest of 3 / 30): {t_mj / t_sg:.0f}x")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="101 set-points in the timing part")
    parser.add_argument("--all", action="store_true", help="time all three designs, not only nylon")
    args = parser.parse_args()
    print("## Agreement: sensgrip sweep vs MuJoCo statics (401 steps over the stroke, rigid disk)")
    for line in agreement():
        print(line)
    print()
    print("## MuJoCo dynamics relaxed to rest: time at matched accuracy (issue 8 §2)")
    for name, d_mm in (CASES if args.all else CASES[:1]):
        for line in matched_accuracy(name, d_mm, 101 if args.quick else 401):
            print(line)


if __name__ == "__main__":
    main()
