"""The warm 401-step sweep of ``benchmarks/run.py`` alone (issue 8 §2: <= 5 ms), without MuJoCo
or the rest of the table, for profiling and before/after comparisons.

Run::

    python benchmarks/sweep_speed.py                  # min and median of 300 warm sweeps
    python benchmarks/sweep_speed.py --stages         # where a warm sweep spends its time
    python benchmarks/sweep_speed.py --profile        # cProfile of 100 warm sweeps
    python benchmarks/sweep_speed.py --cpu            # CPU time of this process instead of wall time
    python benchmarks/sweep_speed.py --count          # Newton assemblies and linear solves of a warm sweep
    git archive de3957a src | tar -x -C /tmp/base     # another version's source tree, then:
    python benchmarks/sweep_speed.py --against /tmp/base/src [--blocks 50]
    python benchmarks/sweep_speed.py --rows-against /tmp/base/src   # are the rows the same?

``--against SRC`` runs this tree's sweep and the one of the ``sensgrip`` package under SRC in two
warmed processes, in alternating blocks of 20 sweeps, so both see the same load (the issue 8 §2
before/after figures were measured so), and prints the paired ratio: the median over the blocks of
the ratio of the two versions' block medians.

``--rows-against SRC`` runs a set of sweeps (:data:`ROW_CASES`: both presets, rigid disks from
85 to 96 mm with and without force control (up to 10 N: past the lift-off of 95.5-96 mm), compliant and off-centre disks, the free motion; each
cold and warm) in both trees and prints, per result field, the largest difference of their rows
(and of the events): the check that a speed-up changed no result beyond round-off.

Same sweep as run.py's first row (nylon, rigid centred 92 mm disk, 401 steps 0-8 mm,
``f_max = 4 N``, the model compiled and its free motion cached).  ``--stages`` wraps the sweep
loop's steps in wall-clock timers (the timers add ~2 us a call).
"""

from __future__ import annotations

import argparse
import cProfile
import pickle
import collections
import functools
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from run import DESIGN, DIAMETER, F_MAX, GRID

from sensgrip.design.loader import load_design
from sensgrip.mechanics import sweep as sweep_module
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.units import MM

#: the steps of simulate_sweep timed by --stages (names in sensgrip.mechanics.sweep)
STAGES = ("_check_grid", "free_motion", "first_violation", "locate_event", "lock_events", "predicted_event",
          "solve_from", "locked_statics", "resume_after_lift_off", "build_result", "_check_reached")


def warm_times(model: GripperModel, disk: Disk, repeats: int,
               clock: Callable[[], float] = time.perf_counter) -> list[float]:
    """Times of ``repeats`` warm sweeps on ``clock`` (wall time by default) [s]."""
    out = []
    for _ in range(repeats):
        t0 = clock()
        model.sweep(GRID, disk, f_max=F_MAX)
        out.append(clock() - t0)
    return out


def work_counts(model: GripperModel, disk: Disk) -> dict[str, list[int]]:
    """The rows of each Newton assembly (``Solver.assemble``) and batched linear solve of one warm
    sweep: the sweep's work, independent of the machine's load (this machine has no hardware
    instruction counters for ``perf stat``)."""
    from sensgrip.mechanics import solver as solver_module
    counts: dict[str, list[int]] = {"assemble": [], "solve": []}
    assemble, solve = solver_module.Solver.assemble, solver_module._solve

    def counted_assemble(self, x, *args, **kwargs):
        counts["assemble"].append(len(x))
        return assemble(self, x, *args, **kwargs)

    def counted_solve(jac, rhs):
        counts["solve"].append(jac.shape[0])
        return solve(jac, rhs)

    solver_module.Solver.assemble, solver_module._solve = counted_assemble, counted_solve
    try:
        model.sweep(GRID, disk, f_max=F_MAX)
    finally:
        solver_module.Solver.assemble, solver_module._solve = assemble, solve
    return counts


def stage_times(model: GripperModel, disk: Disk, repeats: int) -> dict[str, float]:
    """Mean wall time per sweep of each step in STAGES, and of the whole sweep [s]."""
    acc: collections.Counter[str] = collections.Counter()
    saved = {name: getattr(sweep_module, name) for name in STAGES if hasattr(sweep_module, name)}

    def timed(name, fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[name] += time.perf_counter() - t0
        return wrapper

    try:
        for name, fn in saved.items():
            setattr(sweep_module, name, timed(name, fn))
        t0 = time.perf_counter()
        for _ in range(repeats):
            model.sweep(GRID, disk, f_max=F_MAX)
        acc["(whole sweep)"] = time.perf_counter() - t0
    finally:
        for name, fn in saved.items():
            setattr(sweep_module, name, fn)
    return {k: v / repeats for k, v in acc.items()}


#: sweeps per block of --against
BLOCK = 20


def serve() -> None:
    """Worker of --against: warm the model, then for each line n on stdin time n warm sweeps
    and print "wall,cpu" pairs [s] on one line."""
    model = GripperModel(load_design(DESIGN))
    disk = Disk(DIAMETER)
    model.sweep(GRID, disk, f_max=F_MAX)
    print("ready", flush=True)
    for line in sys.stdin:
        pairs = []
        for _ in range(int(line)):
            t0, c0 = time.perf_counter(), time.process_time()
            model.sweep(GRID, disk, f_max=F_MAX)
            pairs.append(f"{time.perf_counter() - t0:.6e},{time.process_time() - c0:.6e}")
        print(" ".join(pairs), flush=True)


def against(other_src: Path, blocks: int) -> dict[str, tuple[list[float], list[float]]]:
    """Wall and CPU times [s] of warm sweeps of this tree and of the package under
    ``other_src``, interleaved in blocks of BLOCK sweeps."""
    here = Path(__file__).resolve()
    trees = {"this tree": here.parents[1] / "src", str(other_src): other_src.resolve()}
    procs = {}
    for name, src in trees.items():
        env = dict(os.environ, PYTHONPATH=str(src))
        procs[name] = subprocess.Popen([sys.executable, str(here), "--serve"], stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, text=True, env=env, cwd=here.parent)
        if procs[name].stdout.readline().strip() != "ready":
            raise RuntimeError(f"the sweep worker for {name} did not start")
    times: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in procs}
    try:
        for _ in range(blocks):
            for name, proc in procs.items():
                proc.stdin.write(f"{BLOCK}\n")
                proc.stdin.flush()
                for pair in proc.stdout.readline().split():
                    wall, cpu = pair.split(",")
                    times[name][0].append(float(wall))
                    times[name][1].append(float(cpu))
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    return times


def paired_ratio(a: list[float], b: list[float]) -> float:
    """Median over the blocks of --against of the ratio of the two versions' median times in a
    block: each block pair ran back to back under about the same load, so the ratio is steadier
    than the ratio of the overall medians on a machine shared with other jobs."""
    ratios = [statistics.median(a[i:i + BLOCK]) / statistics.median(b[i:i + BLOCK]) for i in range(0, len(a), BLOCK)]
    return statistics.median(ratios)


#: the sweeps of --rows-against: (design, diameter [mm] or None for the free motion, f_max [N] or
#: None, object stiffness [N/m] or None for a rigid disk, offset from the centre line [mm])
ROW_CASES = ([(design, d, f, None, 0.0) for design, disks in (("nylon", (85, 88, 90, 92, 94, 95, 95.5, 96)),
                                                              ("steel", (88, 92, 95)))
              for d in disks for f in (4.0, None, 8.0, 10.0)]
             + [(design, None, None, None, 0.0) for design in ("nylon", "steel")]
             + [(design, d, None, k, 0.0) for design in ("nylon", "steel") for d, k in ((92, 3e4), (94, 1e6))]
             + [(design, 90, 4.0, None, 0.5) for design in ("nylon", "steel")])
#: the array fields of a SweepResult that --rows-against compares
ROW_FIELDS = ("x", "force", "stiffness", "theta_p", "theta_d", "finger_pose", "pose", "contact_force",
              "contact_point", "gap", "body_rotation", "points", "force_controlled", "segment_force", "segment_gap",
              "segment_point", "segment_in_contact")


def dump_rows(path: str) -> None:
    """Worker of --rows-against: every sweep of ROW_CASES, cold and warm, pickled to ``path``:
    {(case, run): {field: array, "events": [...], "stopped": str} or {"error": repr}}."""
    out: dict = {}
    models: dict[str, GripperModel] = {}
    for case in ROW_CASES:
        design, d_mm, f_max, k, off_mm = case
        model = models.setdefault(design, GripperModel(load_design(design)))
        disk = None if d_mm is None else Disk(d_mm * MM, center=(d_mm * MM / 2, off_mm * MM) if off_mm else None,
                                              stiffness=k)
        for run in ("cold", "warm"):
            try:
                r = model.sweep(GRID, disk, f_max=f_max)
            except Exception as exc:  # (a failure is a result too: both trees must fail alike)
                out[case, run] = {"error": repr(exc)}
                continue
            rows = {f: np.asarray(getattr(r, f)) for f in ROW_FIELDS}
            rows["events"] = [(e.kind.value, str(e.contact), e.finger, e.segment, e.x, e.force, e.theta_p, e.theta_d)
                              for e in r.events]
            rows["stopped"] = r.stopped
            out[case, run] = rows
    with open(path, "wb") as fh:
        pickle.dump(out, fh)


def rows_against(other_src: Path) -> dict[str, float]:
    """The largest absolute difference per field (and "events") between the ROW_CASES sweeps of this
    tree and of the package under ``other_src``; raises if the two differ in anything but numbers
    (shapes, event kinds, errors, stop messages)."""
    here = Path(__file__).resolve()
    dumps = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, src in enumerate((here.parents[1] / "src", other_src.resolve())):
            path = os.path.join(tmp, f"rows{i}.pkl")
            subprocess.run([sys.executable, str(here), "--dump-rows", path], check=True, cwd=here.parent,
                           env=dict(os.environ, PYTHONPATH=str(src)))
            with open(path, "rb") as fh:
                dumps.append(pickle.load(fh))
    a, b = dumps
    worst: dict[str, float] = collections.defaultdict(float)
    for key, ra in a.items():
        rb = b[key]
        if "error" in ra or "error" in rb:
            if ra.get("error") != rb.get("error"):
                raise RuntimeError(f"{key}: {ra.get('error', 'rows')} against {rb.get('error', 'rows')}")
            continue
        if ra["stopped"] != rb["stopped"] or [e[:4] for e in ra["events"]] != [e[:4] for e in rb["events"]]:
            raise RuntimeError(f"{key}: the events or the stop differ")
        for ea, eb in zip(ra["events"], rb["events"]):
            worst["events"] = max(worst["events"], max(abs(u - v) for u, v in zip(ea[4:], eb[4:])))
        for f in ROW_FIELDS:
            if ra[f].shape != rb[f].shape:
                raise RuntimeError(f"{key}: {f} has shape {ra[f].shape} against {rb[f].shape}")
            if ra[f].dtype.kind == "f":
                same = np.isinf(ra[f]) == np.isinf(rb[f])
                fa, fb = np.where(np.isfinite(ra[f]), ra[f], 0.0), np.where(np.isfinite(rb[f]), rb[f], 0.0)
                diff = float(np.abs(fa - fb).max(initial=0.0)) if same.all() else np.inf
            else:
                diff = 0.0 if np.array_equal(ra[f], rb[f]) else np.inf
            worst[f] = max(worst[f], diff)
    return dict(worst)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--stages", action="store_true", help="time the steps of the sweep loop")
    ap.add_argument("--profile", action="store_true", help="cProfile of 100 warm sweeps (cumulative time)")
    ap.add_argument("--count", action="store_true", help="Newton assemblies and linear solves of one warm sweep")
    ap.add_argument("--cpu", action="store_true",
                    help="this process's CPU time instead of wall time (steadier on a machine shared with other jobs)")
    ap.add_argument("--against", type=Path, default=None, metavar="SRC",
                    help="interleave with the sweep of the sensgrip package under SRC (another version's src/)")
    ap.add_argument("--blocks", type=int, default=50, help="blocks of 20 sweeps per version with --against")
    ap.add_argument("--rows-against", type=Path, default=None, metavar="SRC",
                    help="compare the rows of a set of sweeps (ROW_CASES) with those of the package under SRC")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--dump-rows", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve()
        return 0
    if args.dump_rows is not None:
        dump_rows(args.dump_rows)
        return 0
    if args.rows_against is not None:
        worst = rows_against(args.rows_against)
        print(f"{len(ROW_CASES)} sweeps, cold and warm, against {args.rows_against}: largest absolute difference")
        for name, diff in worst.items():
            print(f"  {name:20s} {diff:.3g}" + ("  (bit-identical)" if diff == 0 else ""))
        return 0
    if args.against is not None:
        load0 = os.getloadavg()[0]
        times = against(args.against, args.blocks)
        for name, (wall, cpu) in times.items():
            print(f"{name}: wall min {min(wall) * 1e3:.3f} ms, median {statistics.median(wall) * 1e3:.3f} ms; "
                  f"CPU min {min(cpu) * 1e3:.3f} ms, median {statistics.median(cpu) * 1e3:.3f} ms ({len(wall)} sweeps)")
        (wall_a, cpu_a), (wall_b, cpu_b) = times.values()
        print(f"paired ratio this tree / {args.against}: wall {paired_ratio(wall_a, wall_b):.3f}, "
              f"CPU {paired_ratio(cpu_a, cpu_b):.3f} (median over blocks of the blocks' median ratio)")
        print(_load_note(load0))
        return 0
    model = GripperModel(load_design(DESIGN))
    disk = Disk(DIAMETER)
    model.sweep(GRID, disk, f_max=F_MAX)  # warm: solver, at-rest pose and free motion cached
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(warm_times, model, disk, 100)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(30)
        return 0
    if args.count:
        for name, rows in work_counts(model, disk).items():
            print(f"{name}: {len(rows)} calls, rows {rows} ({sum(rows)} in all)")
        return 0
    if args.stages:
        stages = stage_times(model, disk, args.repeats)
        for name, t in sorted(stages.items(), key=lambda kv: -kv[1]):
            print(f"{name:24s} {t * 1e3:7.3f} ms")
        return 0
    load0 = os.getloadavg()[0]
    times = warm_times(model, disk, args.repeats, time.process_time if args.cpu else time.perf_counter)
    print(f"warm 401-step sweep ({'CPU' if args.cpu else 'wall'} time): min {min(times) * 1e3:.3f} ms, "
          f"median {statistics.median(times) * 1e3:.3f} ms ({args.repeats} runs); {_load_note(load0)}")
    return 0


def _load_note(load_before: float) -> str:
    """The machine's 1-minute load average before and after a measurement: the figures of a shared
    machine mean little without it (a load above the core count stretches every sweep)."""
    return f"load average {load_before:.2f} -> {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


if __name__ == "__main__":
    raise SystemExit(main())
