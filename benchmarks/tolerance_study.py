"""Tolerance study at scale: throughput and scaling on Dask, flat client memory, and the answers.

What it measures (issue 11):

1. Throughput: samples per second (3 disks each) on a LocalCluster of 1 and of 2 worker
   processes, both in this one run (the machine may be shared: the *ratio* is what counts), and
   the scaling efficiency ``rate_2 / (2 rate_1)``.  The clusters are started before the clock
   runs: the figure is the engine's steady state, not the start-up.
2. The full study: N = 10 000 samples x 3 disks with ``sensgrip tolerance`` on 2 local workers,
   wall time including the cluster start (goal <= 10 min).
3. Client memory: the peak RSS of the client process (``ru_maxrss`` of the process that runs
   ``sensgrip tolerance``; the workers are separate processes) at N = 1 000 and N = 10 000
   (goal: within 20 %).
4. The answers, from a sigma scan (``--grid sigma-mm=...``, the same samples scaled):
   the sigma on hinge positions at which transition region I reaches the thesis's 0.78 mm in
   the median (Table 5; per sample the mean over the 90/92/94 mm disks, as Table 5 averages
   them), and the largest sigma at which the model-based diameter error stays below 0.13 mm
   (III.E) for 95 % of grippers (the 95th percentile of |error|, pooled over the disks).  Both
   by linear interpolation between scan points.  Hinge stiffness CV 0.1 throughout.

Usage::

    python benchmarks/tolerance_study.py            # everything (about 10 min on 2 cores)
    python benchmarks/tolerance_study.py --quick    # small sizes, a smoke run
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sensgrip.studies.engine import dask_client, run_study
from sensgrip.studies.study import mean_over_disks, tolerance_setup
from sensgrip.studies.evaluate import STATUS_OK, disk_label
from sensgrip.studies.table import read_columns
from sensgrip.units import MM

DIAMETERS = (90 * MM, 92 * MM, 94 * MM)
#: thesis Table 5: transition region I measured, mean of 90/92/94 mm [m]
TRANSITION_TARGET = 0.78 * MM
#: thesis III.E: diameter estimation error [m]
DIAMETER_TARGET = 0.13 * MM
SIGMAS_MM = (0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.8, 1.2)


def throughput(n: int, workers: int, batch_size: int) -> float:
    """Samples per second on a LocalCluster of ``workers`` processes (started before the clock)."""
    setup = tolerance_setup("nylon", samples=n, diameters=DIAMETERS, seed=11)
    with dask_client("local", workers) as client, tempfile.TemporaryDirectory() as tmp:
        # warm the workers (imports, first solves) on a few batches that do not count
        warm = tolerance_setup("nylon", samples=2 * workers * 2, diameters=DIAMETERS, seed=99)
        run_study(warm, Path(tmp) / "warm.parquet", client=client, batch_size=2, progress=False)
        run = run_study(setup, Path(tmp) / "t.parquet", client=client, batch_size=batch_size, progress=False)
    return run.samples_per_second


def cli_run(n: int, out: Path, workers: int) -> dict[str, float]:
    """``sensgrip tolerance`` in a child process: wall time and the child's peak RSS."""
    code = (
        "import json, resource, sys, time\n"
        "from sensgrip.cli.main import main\n"
        "t = time.perf_counter()\n"
        f"rc = main(['tolerance', '--samples', '{n}', '--workers', '{workers}', '--out', {str(out)!r}, '--quiet'])\n"
        "wall = time.perf_counter() - t\n"
        "print(json.dumps({'rc': rc, 'wall_s': wall, 'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF)"
        ".ru_maxrss / 1024}))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def crossing(xs: np.ndarray, ys: np.ndarray, target: float) -> float | None:
    """First x where ys (increasing with x) reaches target, linear between points; None if never."""
    for i in range(1, xs.size):
        if ys[i - 1] < target <= ys[i]:
            return float(xs[i - 1] + (target - ys[i - 1]) * (xs[i] - xs[i - 1]) / (ys[i] - ys[i - 1]))
    return None


def scan(n: int, workers: int, sigmas_mm: tuple[float, ...]) -> dict[str, object]:
    setup = tolerance_setup("nylon", samples=n, diameters=DIAMETERS, seed=5, grid=("sigma-mm", sigmas_mm))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "scan.parquet"
        t0 = time.perf_counter()
        run_study(setup, out, scheduler="local", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cols = read_columns(out)
    med, p95, failed = [], [], []
    for g in range(len(sigmas_mm)):
        rows = cols["grid_index"] == g
        ok = rows & (cols["status"] == STATUS_OK)
        trans = mean_over_disks(cols, "transition_i_", "_m", DIAMETERS)[ok]
        err = np.concatenate([cols[f"diameter_error_{disk_label(d)}_m"][ok] for d in DIAMETERS])
        med.append(float(np.median(trans)))
        p95.append(float(np.percentile(np.abs(err), 95)))
        failed.append(int(rows.sum() - ok.sum()))
    s = np.array(sigmas_mm)
    sigma_transition = crossing(s, np.array(med) / MM, TRANSITION_TARGET / MM)
    sigma_diameter = crossing(s, np.array(p95) / MM, DIAMETER_TARGET / MM)
    return {"sigmas_mm": list(sigmas_mm), "median_transition_mm": [m / MM for m in med],
            "p95_abs_diameter_error_mm": [p / MM for p in p95], "failed": failed, "n_per_sigma": n,
            "sigma_for_transition_0.78mm": sigma_transition, "sigma_for_diameter_error_0.13mm_p95": sigma_diameter,
            "wall_s": wall}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes: a smoke run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-full", action="store_true", help="skip the N = 10 000 run")
    args = ap.parse_args(argv)
    n_rate = 40 if args.quick else 300
    n_small, n_big = (100, 400) if args.quick else (1000, 10000)
    n_scan = 40 if args.quick else 400
    report: dict[str, object] = {}

    r1 = throughput(n_rate, 1, batch_size=10)
    r2 = throughput(n_rate, args.workers, batch_size=10)
    report["throughput"] = {"n": n_rate, "samples_per_s_1_worker": r1, f"samples_per_s_{args.workers}_workers": r2,
                            "scaling_efficiency": r2 / (args.workers * r1)}
    print(f"throughput ({n_rate} samples x 3 disks): 1 worker {r1:.2f}/s, {args.workers} workers {r2:.2f}/s, "
          f"scaling efficiency {100 * r2 / (args.workers * r1):.0f} % (goal >= 85 %)", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        small = cli_run(n_small, Path(tmp) / "small.parquet", args.workers)
        print(f"N = {n_small}: {small['wall_s']:.0f} s, client peak RSS {small['peak_rss_mb']:.0f} MB", flush=True)
        report["small"] = small
        if not args.skip_full:
            big = cli_run(n_big, Path(tmp) / "big.parquet", args.workers)
            print(f"N = {n_big}: {big['wall_s']:.0f} s ({n_big / big['wall_s']:.1f} samples/s; goal <= 600 s), "
                  f"client peak RSS {big['peak_rss_mb']:.0f} MB ({100 * (big['peak_rss_mb'] / small['peak_rss_mb'] - 1):+.1f} "
                  "% against N = 1000; goal within 20 %)", flush=True)
            report["big"] = big

    answers = scan(n_scan, args.workers, SIGMAS_MM)
    report["scan"] = answers
    print(f"sigma scan ({n_scan} samples per sigma, stiffness cv 0.1, {answers['wall_s']:.0f} s):")
    for s, m, p, f in zip(answers["sigmas_mm"], answers["median_transition_mm"],
                          answers["p95_abs_diameter_error_mm"], answers["failed"]):
        print(f"  sigma {s:5.2f} mm: median transition I {m:.3f} mm, 95 % of |diameter error| below {p:.3f} mm, "
              f"{f} failed")
    st, sd = answers["sigma_for_transition_0.78mm"], answers["sigma_for_diameter_error_0.13mm_p95"]
    print(f"  transition region I reaches 0.78 mm in the median at sigma = "
          f"{'beyond the scan' if st is None else f'{st:.3f} mm'}")
    print(f"  diameter error below 0.13 mm for 95 % of grippers up to sigma = "
          f"{'below the scan' if sd is None else f'{sd:.3f} mm'}")
    print(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
