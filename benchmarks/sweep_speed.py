"""The warm 401-step sweep of ``benchmarks/run.py`` alone (issue 8 §2: <= 5 ms), without MuJoCo
or the rest of the table, for profiling and before/after comparisons.

Run::

    python benchmarks/sweep_speed.py                  # min and median of 300 warm sweeps
    python benchmarks/sweep_speed.py --stages         # where a warm sweep spends its time
    python benchmarks/sweep_speed.py --profile        # cProfile of 100 warm sweeps
    python benchmarks/sweep_speed.py --cpu            # CPU time of this process instead of wall time

Same sweep as run.py's first row (nylon, rigid centred 92 mm disk, 401 steps 0-8 mm,
``f_max = 4 N``, the model compiled and its free motion cached).  ``--stages`` wraps the sweep
loop's steps in wall-clock timers (the timers add ~2 us a call).
"""

from __future__ import annotations

import argparse
import cProfile
import collections
import functools
import pstats
import statistics
import time
from collections.abc import Callable

from run import DESIGN, DIAMETER, F_MAX, GRID

from sensgrip.design.loader import load_design
from sensgrip.mechanics import sweep as sweep_module
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--stages", action="store_true", help="time the steps of the sweep loop")
    ap.add_argument("--profile", action="store_true", help="cProfile of 100 warm sweeps (cumulative time)")
    ap.add_argument("--cpu", action="store_true",
                    help="this process's CPU time instead of wall time (steadier on a machine shared with other jobs)")
    args = ap.parse_args(argv)
    model = GripperModel(load_design(DESIGN))
    disk = Disk(DIAMETER)
    model.sweep(GRID, disk, f_max=F_MAX)  # warm: solver, at-rest pose and free motion cached
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(warm_times, model, disk, 100)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(30)
        return 0
    if args.stages:
        stages = stage_times(model, disk, args.repeats)
        for name, t in sorted(stages.items(), key=lambda kv: -kv[1]):
            print(f"{name:24s} {t * 1e3:7.3f} ms")
        return 0
    times = warm_times(model, disk, args.repeats, time.process_time if args.cpu else time.perf_counter)
    print(f"warm 401-step sweep ({'CPU' if args.cpu else 'wall'} time): min {min(times) * 1e3:.3f} ms, "
          f"median {statistics.median(times) * 1e3:.3f} ms ({args.repeats} runs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
