"""Issue 8 §2: sensgrip's speed beside the alternatives, one table, every figure measured in this process.

Run::

    pip install 'sensgrip[mujoco]'        # for the MuJoCo rows (skipped, with a note, without it)
    python benchmarks/run.py              # about 3-5 minutes on two shared cores
    python benchmarks/run.py --quick      # 101 set-points, a shorter MuJoCo search: about a minute

Rows (nylon preset, rigid centred 92 mm disk):

* **sensgrip sweep, warm**: ``GripperModel.sweep`` over the issue's 401-step 0-8 mm grid with
  ``f_max = 4 N`` (locked rows included), the model compiled, its solver and the free closing
  motion on this grid cached (``sensgrip.mechanics.sweep.free_motion``: it does not depend on
  the object); the same on a grid the model has not seen (every run shrinks the grid by a new
  factor 1 - k 1e-9, so the free motion is solved again); **cold**: a fresh ``GripperModel``
  (compilation, the as-built pose, the free motion, the first solve) per run.
* **MuJoCo at matched accuracy** (1e-4 N and 1e-5 N): MuJoCo used as a simulator
  (:func:`sensgrip.crosscheck.relax.relax_sweep`: soft constraints, damped dynamics, a position
  servo, ``mj_step`` to rest at each set-point, the force read from the actuator and X from the
  slide joint) on 401 set-points up to 99 % of the lock (MuJoCo's relaxation has no locked
  rows), its error the largest ``|F_MuJoCo(X) - F_sensgrip(X)|`` over them.  MuJoCo is given its
  best settings, not a handicap: a search over the time step (3.2 ms down to 0.2 ms), the
  settling tolerances, Richardson extrapolation over (dt, 2 dt), then, from the cheapest
  configuration that reaches the target, one knob at a time: the settling-check interval, the
  integrator, the damping, the constraint solver's iteration limits; the fastest run (by wall
  time) still within the target is the one timed.  It is compared with sensgrip's warm sweep of
  the same set-points (cached, and on a grid it has not seen).
* **scipy, KKT per step**: ``scipy.optimize.minimize(method="SLSQP")`` of the same energy
  (``0.5 delta^T K delta``) under the same loop closures and contact gaps (sensgrip's
  kinematics functions, analytic Jacobians), one call per set-point warm-started from the step
  before (restarted up to twice where it stops short), the force from the least-squares
  multipliers at its optimum; the set-points of the MuJoCo rows.
* **twin**: one Experiment-2 grasp period at 1 kHz (92 mm): simulated seconds per wall second,
  with a fresh ``TwinBackend`` (load tabulated; the fingers from the process's cache,
  :func:`sensgrip.twin.simulate.prepare_fingers`) and a reused one.
* **analysis**: ``sensgrip.estimation.analyze`` on a 1.5-period twin grasp log (no design):
  samples per second.

Times are wall times (``time.perf_counter``), the minimum over repeats; on a machine shared with
other jobs the minimum is the run least disturbed.  Read the ratios (each pair measured in this
process, interleaved where it matters), not the absolute times.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from sensgrip.design.loader import load_design
from sensgrip.errors import ConvergenceError, MissingDependencyError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.linkage import evaluate
from sensgrip.mechanics.solver import contact_state
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.units import MM

DESIGN = "nylon"
DIAMETER = 92.0 * MM
GRID = np.linspace(0.0, 8.0 * MM, 401)  # the 401-step sweep [m]
F_MAX = 4.0  # [N]
#: issue 8 §2 goals
GOAL_WARM = 5e-3  # [s]
GOAL_RATIO = {1e-4: 30.0, 1e-5: 100.0}
#: MuJoCo search: time steps [s] and settling tolerances (joint velocity [rad/s, m/s] and force
#: imbalance [N m, N] at rest, one number for both)
TIMESTEPS = (3.2e-3, 1.6e-3, 8e-4, 4e-4, 2e-4)
SETTLES = (1e-4, 1e-5, 1e-6, 1e-7)


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Fastest wall time of ``repeats`` calls [s]."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


# -- sensgrip -------------------------------------------------------------------------------------

class NewGrids:
    """The grid ``x`` shrunk by a new factor 1 - k 1e-9 on every call: the same sweep to the
    eye, but a grid the model has not seen, so it solves the free closing motion again instead
    of reusing it (``sensgrip.mechanics.sweep.free_motion``)."""

    def __init__(self, x: np.ndarray) -> None:
        self.x, self.k = x, 0

    def __call__(self) -> np.ndarray:
        self.k += 1
        return self.x * (1.0 - 1e-9 * self.k)


def sensgrip_rows(design, disk: Disk, repeats: int) -> dict[str, float]:
    model = GripperModel(design)
    model.sweep(GRID, disk, f_max=F_MAX)
    warm = [best_time(lambda: model.sweep(GRID, disk, f_max=F_MAX), 1) for _ in range(repeats)]
    grids = NewGrids(GRID)
    new_grid = best_time(lambda: model.sweep(grids(), disk, f_max=F_MAX), repeats)
    cold = best_time(lambda: GripperModel(design).sweep(GRID, disk, f_max=F_MAX), max(5, repeats // 20))
    return {"warm": min(warm), "warm_median": statistics.median(warm), "new_grid": new_grid, "cold": cold}


def lock_setpoints(model: GripperModel, disk: Disk, n: int) -> np.ndarray:
    """``n`` set-points from 0 to 99 % of the lock [m] (as benchmarks/crosscheck.py)."""
    lock = next(e.x for e in model.sweep(GRID, disk).events if e.kind == "lock")
    return np.linspace(0.0, 0.99 * lock, n)


# -- MuJoCo ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MjConfig:
    """One MuJoCo relaxation setting."""

    dt: float
    settle: float
    pair: bool = False  # Richardson over (dt, 2 dt)
    check_every: int = 5
    integrator: str = "implicitfast"
    damping_scale: float = 1.0
    iterations: int | None = None  # constraint solver iterations (None: MuJoCo's default)

    def label(self) -> str:
        base = (f"Richardson dt {self.dt:.1e}+{2 * self.dt:.1e} s" if self.pair else f"dt {self.dt:.1e} s")
        extra = [f"settle {self.settle:.0e}", f"check every {self.check_every}", self.integrator]
        if self.damping_scale != 1.0:
            extra.append(f"damping x{self.damping_scale:g}")
        if self.iterations is not None:
            extra.append(f"{self.iterations} solver iterations")
        return base + ", " + ", ".join(extra)


class MujocoBench:
    """Relaxed MuJoCo sweeps of one design and disk against sensgrip's forces at their X."""

    def __init__(self, design, model: GripperModel, disk: Disk, x: np.ndarray) -> None:
        from sensgrip.crosscheck import relax  # needs mujoco
        from sensgrip.crosscheck.runtime import require_mujoco

        self.mujoco = require_mujoco()
        self.relax = relax
        self.design, self.model, self.disk, self.x = design, model, disk, x
        self.centre = (float(disk.centre_xy[0]), float(disk.centre_xy[1]))

    def _run(self, c: MjConfig, dt: float):
        ints = {"implicitfast": self.mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                "implicit": self.mujoco.mjtIntegrator.mjINT_IMPLICIT, "Euler": self.mujoco.mjtIntegrator.mjINT_EULER}
        options: dict[str, object] = {"integrator": ints[c.integrator]}
        if c.iterations is not None:
            options["iterations"] = c.iterations
            options["ls_iterations"] = c.iterations
        r = self.relax
        return r.relax_sweep(self.design, self.x, self.centre, self.disk.radius, timestep=dt, settle_velocity=c.settle,
                             settle_force=c.settle, check_every=c.check_every,
                             joint_damping=c.damping_scale * r.DAMPING, slide_damping=c.damping_scale * r.SLIDE_DAMPING,
                             options=options)

    def run(self, c: MjConfig, cache: dict | None = None):
        """The relaxed sweep of ``c`` (Richardson-combined for a pair); None if it does not settle."""
        def single(dt: float):
            key = (c.dt if dt == c.dt else 2 * c.dt, c.settle, c.check_every, c.integrator, c.damping_scale,
                   c.iterations)
            if cache is not None and key in cache:
                return cache[key]
            try:
                out = self._run(c, dt)
            except ConvergenceError:
                out = None
            if cache is not None:
                cache[key] = out
            return out

        fine = single(c.dt)
        if fine is None or not c.pair:
            return fine
        coarse = single(2 * c.dt)
        return None if coarse is None else self.relax.extrapolate_dt2(fine, coarse)

    def error(self, run) -> float:
        """Largest |F_MuJoCo - F_sensgrip| at MuJoCo's slider positions [N] (inf if sensgrip stops short)."""
        ref = self.model.sweep(run.x, self.disk)
        if ref.x.size < run.x.size:
            return math.inf
        return float(np.max(np.abs(run.force - ref.force)))

    def search(self, targets: tuple[float, ...], timesteps: tuple[float, ...], settles: tuple[float, ...],
               log: Callable[[str], None]) -> dict[float, tuple[MjConfig, float, int]]:
        """For each target [N], the cheapest configuration reaching it: (config, error, mj_step calls).

        Stage 1 ranks time step x settling x Richardson by their mj_step count (deterministic);
        stage 2 varies one knob at a time from each target's winner and keeps a variant if it
        stays within the target and runs faster (wall time, best of two).
        """
        cache: dict = {}
        rows: list[tuple[MjConfig, float, int]] = []
        for settle in settles:
            for dt in timesteps:
                for pair in (False, True):
                    c = MjConfig(dt=dt, settle=settle, pair=pair)
                    run = self.run(c, cache)
                    if run is None:
                        log(f"    {c.label():<70} did not settle")
                        continue
                    err = self.error(run)
                    rows.append((c, err, run.steps))
                    log(f"    {c.label():<70} {run.steps:8d} steps {run.seconds:7.3f} s  max|dF| {err:.2e} N")
        best: dict[float, tuple[MjConfig, float, int]] = {}
        for target in targets:
            ok = [r for r in rows if r[1] <= target]
            if not ok:
                continue
            winner = min(ok, key=lambda r: r[2])
            c0 = winner[0]
            t0 = min(self.run(c0).seconds for _ in range(2))
            chosen, chosen_err, chosen_t = c0, winner[1], t0
            variants = ([MjConfig(c0.dt, c0.settle, c0.pair, check_every=k) for k in (1, 20, 50)]
                        + [MjConfig(c0.dt, c0.settle, c0.pair, integrator=i) for i in ("implicit", "Euler")]
                        + [MjConfig(c0.dt, c0.settle, c0.pair, damping_scale=s) for s in (0.5, 2.0)]
                        + [MjConfig(c0.dt, c0.settle, c0.pair, iterations=k) for k in (5, 20)])
            for v in variants:
                runs = [self.run(v) for _ in range(2)]
                if any(r is None for r in runs):
                    log(f"    {target:.0e} N variant {v.label():<70} did not settle")
                    continue
                err = self.error(runs[0])
                t = min(r.seconds for r in runs)
                log(f"    {target:.0e} N variant {v.label():<70} {t:7.3f} s  max|dF| {err:.2e} N")
                # knobs are tried one at a time from the stage-1 winner; the best that keeps the
                # accuracy wins (a combination of two good knobs is not searched)
                if err <= target and t < chosen_t:
                    chosen, chosen_err, chosen_t = v, err, t
            best[target] = (chosen, chosen_err, winner[2])
        return best


# -- scipy ----------------------------------------------------------------------------------------

def scipy_sweep(model: GripperModel, disk: Disk, x: np.ndarray) -> np.ndarray:
    """Actuator force [N] at each ``x`` by SLSQP per step (see the module docstring)."""
    solver = model.solver(disk)  # the one-finger model of the symmetric case, as sensgrip solves it
    mech = solver.mech
    k_mat, u, cx = mech.spring_matrix, mech.slider_direction, solver.c_x
    nb = mech.n_bodies

    def closure(q: np.ndarray, xk: float) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.cos(q)[None], np.sin(q)[None]
        val, rx, ry = evaluate(mech.constraints, c, s, np.array([xk]), u)
        jac = np.empty((2 * mech.constraints.n, nb))
        jac[0::2] = -ry[0].T
        jac[1::2] = rx[0].T
        return val[0].reshape(-1), jac

    def gaps(q: np.ndarray, xk: float):
        c, s = np.cos(q)[None], np.sin(q)[None]
        pts, prx, pry = evaluate(mech.contact_starts, c, s, np.array([xk]), u)
        cs = contact_state(mech, disk, c, s, pts, prx, pry, need_hess=False, need_point=False)
        return cs.gap[0], cs.grad[0]

    q = np.zeros(nb)
    forces = np.empty(x.size)
    failed: list[tuple[float, int]] = []
    for i, xk in enumerate(x):
        cons = [{"type": "eq", "fun": lambda q, xk=xk: closure(q, xk)[0] / MM,
                 "jac": lambda q, xk=xk: closure(q, xk)[1] / MM},
                {"type": "ineq", "fun": lambda q, xk=xk: gaps(q, xk)[0] / MM,
                 "jac": lambda q, xk=xk: gaps(q, xk)[1] / MM}]
        scale = 1e4  # energies ~1e-4 J
        for _ in range(3):  # a stop short of the optimum (status 8/9) is restarted from where it stopped
            res = minimize(lambda q: scale * 0.5 * q @ k_mat @ q, q, jac=lambda q: scale * (k_mat @ q),
                           method="SLSQP", constraints=cons, options={"ftol": 1e-12, "maxiter": 200})
            q = res.x
            if res.success:
                break
        else:
            failed.append((float(xk), res.status))
        # multipliers: stationarity K q + J^T lam - G_active^T nu = 0, least squares
        _, jac = closure(q, float(xk))
        g, gg = gaps(q, float(xk))
        act = g < 1e-7  # SLSQP holds an active gap to ~1e-10 m; a nearly touching open one gets nu ~ 0
        a = np.concatenate([jac.T, -gg[act].T], axis=1)
        mult, *_ = np.linalg.lstsq(a, -(k_mat @ q), rcond=None)
        forces[i] = mech.multiplicity * (mult[:jac.shape[0]] @ cx)
    scipy_sweep.failed = failed  # rows where SLSQP reported no success (status), for the table
    return forces


# -- twin and analysis ---------------------------------------------------------------------------

def twin_rows(repeats: int) -> dict[str, float]:
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.analyze import analyze
    from sensgrip.estimation.calibration_file import calibrate_log
    from sensgrip.experiments import Calibration, Grasp, run

    grasp = Grasp(diameter=DIAMETER)
    backend = TwinBackend()
    log = run(grasp, backend, seed=0)  # warm-up (imports, first-call costs)
    duration = float(log.time[-1] - log.time[0] + (log.time[1] - log.time[0]))
    fresh = best_time(lambda: run(grasp, TwinBackend(), seed=1), max(3, repeats // 40))
    reused = best_time(lambda: run(grasp, backend, seed=1), max(3, repeats // 40))
    cal = calibrate_log(run(Calibration(), backend, seed=0))
    g = run(Grasp(diameter=DIAMETER, periods=1.5), backend, seed=1)
    analyze(g, cal)
    t_an = best_time(lambda: analyze(g, cal), max(3, repeats // 40))
    return {"duration": duration, "fresh": fresh, "reused": reused, "samples": float(g.time.size), "analyze": t_an}


# -- the table ------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="101 set-points, a shorter MuJoCo search, fewer repeats")
    ap.add_argument("--repeats", type=int, default=None, help="timed runs of the sweep (default 200, quick 50)")
    ap.add_argument("--verbose", action="store_true", help="print every MuJoCo configuration tried")
    args = ap.parse_args(argv)
    repeats = args.repeats or (50 if args.quick else 200)
    n_set = 101 if args.quick else 401
    log = print if args.verbose else (lambda s: None)

    design = load_design(DESIGN)
    disk = Disk(DIAMETER)
    sg = sensgrip_rows(design, disk, repeats)
    model = GripperModel(design)
    xs = lock_setpoints(model, disk, n_set)
    model.sweep(xs, disk)
    t_set = best_time(lambda: model.sweep(xs, disk), repeats)
    set_grids = NewGrids(xs)
    t_set_new = best_time(lambda: model.sweep(set_grids(), disk), repeats)

    rows = [("sensgrip sweep, warm (401 steps 0-8 mm, f_max 4 N): model compiled, solver and free motion cached",
             sg["warm"], 1.0, f"median {sg['warm_median'] * 1e3:.2f} ms; goal <= {GOAL_WARM * 1e3:g} ms: "
             f"{'yes' if sg['warm'] <= GOAL_WARM else 'NO'}"),
            ("sensgrip sweep, warm model, a grid it has not seen (free motion solved too)", sg["new_grid"],
             sg["new_grid"] / sg["warm"], "the free closing motion does not depend on the object: a model keeps it "
             "per grid"),
            ("sensgrip sweep, cold (new GripperModel + sweep)", sg["cold"], sg["cold"] / sg["warm"],
             "compile, as-built pose, free motion, first solve"),
            (f"sensgrip sweep, warm, {n_set} set-points to 99 % of the lock (no locked rows)", t_set,
             t_set / sg["warm"], f"the comparator of the rows below; a new grid each run: {t_set_new * 1e3:.2f} ms")]

    try:
        bench = MujocoBench(design, model, disk, xs)
    except MissingDependencyError as exc:
        bench = None
        rows.append(("MuJoCo", math.nan, math.nan, f"skipped: {exc}"))
    if bench is not None:
        steps = TIMESTEPS[:3] if args.quick else TIMESTEPS
        settles = SETTLES[:3] if args.quick else SETTLES
        found = bench.search(tuple(GOAL_RATIO), steps, settles, log)
        for target, goal in GOAL_RATIO.items():
            if target not in found:
                rows.append((f"MuJoCo at {target:.0e} N", math.nan, math.nan, "no configuration searched reaches it"))
                continue
            cfg, err, _ = found[target]
            t_mj, t_sg, t_sg_new = math.inf, math.inf, math.inf
            for _ in range(3):  # interleaved with sensgrip, so both see the same load
                t_mj = min(t_mj, bench.run(cfg).seconds)
                t_sg = min(t_sg, best_time(lambda: model.sweep(xs, disk), 20))
                t_sg_new = min(t_sg_new, best_time(lambda: model.sweep(set_grids(), disk), 20))
            ratio = t_mj / t_sg
            rows.append((f"MuJoCo relaxed to rest, matched {target:.0e} N (its best settings)", t_mj, ratio,
                         f"{cfg.label()}; max|dF| {err:.1e} N; {ratio:.0f}x sensgrip's {t_sg * 1e3:.2f} ms "
                         f"(goal >= {goal:g}x: {'yes' if ratio >= goal else 'NO'}); {t_mj / t_sg_new:.0f}x a sweep "
                         f"on a new grid ({t_sg_new * 1e3:.2f} ms)"))

    ref = model.sweep(xs, disk)
    scipy_forces = scipy_sweep(model, disk, xs)
    t_sp = best_time(lambda: scipy_sweep(model, disk, xs), 2)
    t_sg = best_time(lambda: model.sweep(xs, disk), 50)
    failed = scipy_sweep.failed
    err = np.abs(scipy_forces - ref.force)
    ok_rows = ~np.isin(xs, [f for f, _ in failed])
    rows.append((f"scipy SLSQP, KKT per step ({n_set} set-points)", t_sp, t_sp / t_sg,
                 f"max|dF| {err.max():.1e} N against sensgrip ({err[ok_rows].max():.1e} N on the "
                 f"{int(ok_rows.sum())} rows where SLSQP reports success; {len(failed)} stop short, status "
                 f"{sorted({st for _, st in failed})}); {t_sp / t_sg:.0f}x sensgrip's {t_sg * 1e3:.2f} ms"))

    tw = twin_rows(repeats)
    rows.append(("twin, Experiment-2 period (1 kHz), fresh TwinBackend", tw["fresh"], math.nan,
                 f"{tw['duration'] / tw['fresh']:.1f}x real time ({tw['duration']:.1f} s simulated)"))
    rows.append(("twin, same, TwinBackend reused", tw["reused"], math.nan,
                 f"{tw['duration'] / tw['reused']:.1f}x real time"))
    rows.append(("analysis, estimation.analyze of a 1.5-period twin log", tw["analyze"], math.nan,
                 f"{tw['samples'] / tw['analyze']:.3g} samples/s ({tw['samples']:.0f} samples)"))

    print(f"## sensgrip speed (issue 8 §2): nylon, rigid {DIAMETER / MM:g} mm disk; wall time, min of repeats, "
          "this process (ratios: time / the sensgrip row it is compared with)")
    print()
    print("| what | time | ratio | notes |")
    print("|---|---|---|---|")
    for name, t, ratio, note in rows:
        ts = "-" if math.isnan(t) else (f"{t * 1e3:.2f} ms" if t < 1 else f"{t:.2f} s")
        rs = "-" if math.isnan(ratio) else f"{ratio:.1f}x"
        print(f"| {name} | {ts} | {rs} | {note} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
