"""Where :func:`sensgrip.estimation.analyze.analyze_arrays` spends its time on the throughput log (issue 7).

Run::

    python benchmarks/analyze_profile.py                 # 1e7 samples, as the throughput figure
    python benchmarks/analyze_profile.py --samples 2e6
    python benchmarks/analyze_profile.py --entry arrays  # the caller's writeable arrays (the result copies them)

The log and the calibration are those of the throughput figure in
``benchmarks/estimation_figures.py`` (a 2-period 92 mm grasp of seed 0 tiled to the sample count;
the kriging calibration of seed 0 with the stage dynamics from a chirp), and ``analyze_arrays`` (no
design) runs once, in this fresh process, as there.  The stages are timed from inside that one call
by wrapping the functions ``analyze_arrays`` calls (and the two periodic-error steps under the local
stiffness), each reporting its wall time, the process's user and system CPU time (system time is
mostly the first touch of new memory: on this project's virtual machines ~4-8 ms per MB) and the
growth of the peak RSS.  Nested rows are part of the row above them.  A stage-by-stage figure of a
*warm* process (memory already mapped) is smaller by most of the system time.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.estimation import analyze as analyze_module
from sensgrip.estimation import local_stiffness as local_stiffness_module
from sensgrip.estimation import pose as pose_module
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp
from sensgrip.experiments import Calibration, Chirp, Grasp, run
from sensgrip.io.log import Log
from sensgrip.units import MM

#: (module, attribute, label, depth): the calls timed, as their callers look them up
STAGES = (
    (analyze_module, "estimate_force_with_uncertainty", "force F^ and sigma (estimate_force_with_uncertainty)", 0),
    (analyze_module, "label_paths", "paths (label_paths)", 0),
    (analyze_module, "detect_contact_onsets", "pose and onsets (detect_contact_onsets)", 0),
    (pose_module, "_breakpoint_path", "breakpoint search per branch", 1),
    (analyze_module, "_stiffness", "drive stiffness per branch (pooled_drive_stiffness)", 0),
    (local_stiffness_module, "find_periods", "periodic error: find_periods", 1),
    (local_stiffness_module, "periodic_part", "periodic error: periodic_part", 1),
    (analyze_module, "AnalysisResult", "result (copies writeable t, X, I)", 0),
)


def _usage() -> tuple[float, float, float]:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime, r.ru_stime, r.ru_maxrss * 1024.0


def throughput_log(n_target: int) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
    """The calibration and the tiled log of the throughput figure (estimation_figures.py, _CHILD)."""
    b = TwinBackend()
    cal = calibrate_log(run(Calibration(), b, seed=0))
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), b, seed=0), cal.params.k))
    g = run(Grasp(diameter=92 * MM, periods=2.0), b, seed=0)
    t1, i1, x1 = g.time, g.channel("i_vcm_a"), g.channel("x_act_m")
    reps = max(1, n_target // t1.size)
    period = t1[-1] + (t1[1] - t1[0])
    t = (t1[None, :] + period * np.arange(reps)[:, None]).ravel()
    return cal, t, np.tile(i1, reps), np.tile(x1, reps)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=float, default=1e7, help="log length (default 1e7, the figure's)")
    ap.add_argument("--entry", choices=("log", "arrays"), default="log",
                    help="analyze(Log), the figure's (default), or analyze_arrays on writeable arrays (copied)")
    args = ap.parse_args()
    cal, t, i, x = throughput_log(int(args.samples))
    if args.entry == "log":
        # as the figure runs it: the Log's frozen channels, which the result keeps (no copies)
        log = Log(t, {"i_vcm_a": i, "x_act_m": x})
        del i, x
        t, i, x = log.time, log.channel("i_vcm_a"), log.channel("x_act_m")
    totals: dict[str, list[float]] = {}
    calls: dict[str, int] = {}

    def wrap(fn: Callable[..., Any], label: str) -> Callable[..., Any]:
        def timed(*a: Any, **k: Any) -> Any:
            u0, s0, m0 = _usage()
            w0 = time.perf_counter()
            out = fn(*a, **k)
            u1, s1, m1 = _usage()
            acc = totals.setdefault(label, [0.0, 0.0, 0.0, 0.0])
            for j, v in enumerate((time.perf_counter() - w0, u1 - u0, s1 - s0, m1 - m0)):
                acc[j] += v
            calls[label] = calls.get(label, 0) + 1
            return out
        return timed

    for module, name, label, _ in STAGES:
        setattr(module, name, wrap(getattr(module, name), label))
    u0, s0, m0 = _usage()
    w0 = time.perf_counter()
    res = analyze_module.analyze_arrays(t, i, x, cal)  # what analyze(log) calls, on the log's channels
    wall = time.perf_counter() - w0
    u1, s1, m1 = _usage()
    print(f"analyze_arrays ({args.entry}, no design) on {t.size:.3g} samples: {wall:.2f} s wall -> {t.size / wall:.3g} samples/s; "
          f"user {u1 - u0:.2f} s, system {s1 - s0:.2f} s; peak RSS {m1 / 1e9:.2f} GB (+{(m1 - m0) / 1e6:.0f} MB); "
          f"{len(res.onsets)} onsets")
    print(f"\n{'stage':58s} {'calls':>6s} {'wall s':>7s} {'user s':>7s} {'sys s':>6s} {'peak +MB':>8s}")
    for _, _, label, depth in STAGES:
        if label in totals:
            w, u, s, m = totals[label]
            print(f"{'  ' * depth + label:58s} {calls[label]:6d} {w:7.2f} {u:7.2f} {s:6.2f} {m / 1e6:8.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
