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
   the median (Table 5 averages the 90/92/94 mm disks; here pooled over every grasp of them,
   censored grasps at their lower bound, :func:`scan`), and the largest sigma at which the
   model-based diameter error stays below 0.13 mm (III.E) for 95 % of grasps (the 95th
   percentile of |error|, pooled over the disks).  Both by linear interpolation between scan
   points, beside the same figures on the survivors (the selection the study made before a
   disk could fail alone).  Stiffness CV 0.1 (the default), and a second scan with CV 0
   (positions alone).

Usage::

    python benchmarks/tolerance_study.py            # everything (about 10 min on 2 cores)
    python benchmarks/tolerance_study.py --quick    # small sizes, a smoke run
    python benchmarks/tolerance_study.py --only-scan   # the two sigma scans only (the answers)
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

from sensgrip.studies.engine import dask_client, plan_batches, run_batches, run_study
from sensgrip.studies.evaluate import DISK_CENSORED, DISK_FAILED, DISK_OK, STATUS_OK, disk_label, evaluate_batch
from sensgrip.studies.study import tolerance_setup
from sensgrip.studies.summary import bounded_quantiles
from sensgrip.studies.table import part_name, read_columns, to_arrow, write_part
from sensgrip.units import MM

DIAMETERS = (90 * MM, 92 * MM, 94 * MM)
#: thesis Table 5: transition region I measured, mean of 90/92/94 mm [m]
TRANSITION_TARGET = 0.78 * MM
#: thesis III.E: diameter estimation error [m]
DIAMETER_TARGET = 0.13 * MM
#: hinge-position sigmas of the scan [mm] (stiffness CV 0.1), and of the second scan without
#: stiffness scatter (CV 0), which isolates what position tolerance alone costs the estimate
SIGMAS_MM = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.8)
SIGMAS_MM_CV0 = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1)


def timed_batch(setup, grid_index: int, start: int, stop: int) -> tuple[dict, float, float]:
    """evaluate_batch and the wall and CPU seconds it took on the worker."""
    t, c = time.perf_counter(), time.process_time()
    cols = evaluate_batch(setup, grid_index, start, stop)
    return cols, time.perf_counter() - t, time.process_time() - c


def throughput(n: int, workers: int, batch_size: int) -> dict[str, float]:
    """Samples per second on a LocalCluster of ``workers`` processes (started before the clock).

    Besides the rate, the workers' own clocks say where the time went: ``busy`` is the share of
    the workers' wall time spent inside batches (1 - busy: waiting for the scheduler or the
    client, the engine's overhead), ``cpu_share`` the CPU each busy worker actually got (below 1
    when other processes share the cores).  ``engine_efficiency = busy`` is what the engine can
    be blamed for; the raw scaling also contains the contention.
    """
    setup = tolerance_setup("nylon", samples=n, diameters=DIAMETERS, seed=11)
    names = setup.columns()
    acc = {"wall": 0.0, "cpu": 0.0}
    with dask_client("local", workers) as client, tempfile.TemporaryDirectory() as tmp:
        # warm the workers (imports, first solves) on batches that do not count
        run_batches(timed_batch, setup, plan_batches(2 * workers, 1, 1), lambda t, v: None, client=client)

        def on_result(task: tuple, value: tuple) -> None:  # what run_study does with a batch, plus the clocks
            cols, wall, cpu = value
            write_part(Path(tmp) / part_name(*task), to_arrow(cols, names))
            acc["wall"] += wall
            acc["cpu"] += cpu

        t0 = time.perf_counter()
        run_batches(timed_batch, setup, plan_batches(n, 1, batch_size), on_result, client=client)
        elapsed = time.perf_counter() - t0
    return {"workers": workers, "samples_per_s": n / elapsed, "busy": acc["wall"] / (workers * elapsed),
            "cpu_share": acc["cpu"] / acc["wall"], "cpu_s_per_sample": acc["cpu"] / n}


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


def scan(n: int, workers: int, sigmas_mm: tuple[float, ...], stiffness_cv: float) -> dict[str, object]:
    """The sigma scan's answers over ALL grasps, and over the survivors the study used to keep.

    Transition I and the diameter error are pooled over every (sample, disk) grasp that gives
    them: a censored disk (one finger touched, the other not within the travel left) enters
    transition I at its lower bound, the travel left, so the median is a lower bound where the
    censored grasps reach it (``summary.bounded_quantiles``), and gives its diameter error (its
    first touch exists); a disk that failed outright (the open perturbed gripper overlaps it,
    no finger touches) is no grasp, gives neither, and is counted.  "survivors" repeats the
    figures the old way: per sample the mean of transition I over the disks and the pooled
    diameter errors, on the samples whose every disk is ``ok`` (the selection the study made
    before a disk could fail alone, F1 of the field test).
    """
    setup = tolerance_setup("nylon", samples=n, diameters=DIAMETERS, seed=5, grid=("sigma-mm", sigmas_mm),
                            stiffness_cv=stiffness_cv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "scan.parquet"
        t0 = time.perf_counter()
        run_study(setup, out, scheduler="local", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cols = read_columns(out)
    labs = [disk_label(d) for d in DIAMETERS]
    exact = np.column_stack([cols[f"transition_i_{lb}_m"] for lb in labs])
    bound = np.column_stack([cols[f"transition_i_censored_{lb}_m"] for lb in labs])
    st = np.column_stack([cols[f"status_{lb}"] for lb in labs])
    err_all = np.column_stack([cols[f"diameter_error_{lb}_m"] for lb in labs])
    rows_out: dict[str, list] = {k: [] for k in ("med", "med_bound", "p95", "censored", "disk_failed", "failed",
                                                  "med_surv", "p95_surv", "n_surv")}
    for g in range(len(sigmas_mm)):
        rows = cols["grid_index"] == g
        ok = rows & (cols["status"] == STATUS_OK)
        grasps = ok[:, None] & (st != DISK_FAILED)
        cens = ok[:, None] & (st == DISK_CENSORED)
        trans = np.where(cens, bound, exact)
        (_, med, _), flags = bounded_quantiles(trans[grasps], cens[grasps])
        err = err_all[ok][np.isfinite(err_all[ok])]
        surv = ok & np.all(st == DISK_OK, axis=1)
        rows_out["med"].append(float(med))
        rows_out["med_bound"].append(bool(flags[1]))
        rows_out["p95"].append(float(np.percentile(np.abs(err), 95)))
        rows_out["censored"].append(int(cens.sum()))
        rows_out["disk_failed"].append(int((ok[:, None] & (st == DISK_FAILED)).sum()))
        rows_out["failed"].append(int(rows.sum() - ok.sum()))
        rows_out["med_surv"].append(float(np.median(np.mean(exact[surv], axis=1))))
        rows_out["p95_surv"].append(float(np.percentile(np.abs(err_all[surv]), 95)))
        rows_out["n_surv"].append(int(surv.sum()))
    s = np.array(sigmas_mm)

    def answers(med: list, p95: list) -> tuple[float | None, float | None]:
        return (crossing(s, np.array(med) / MM, TRANSITION_TARGET / MM),
                crossing(s, np.array(p95) / MM, DIAMETER_TARGET / MM))

    st_all, sd_all = answers(rows_out["med"], rows_out["p95"])
    st_surv, sd_surv = answers(rows_out["med_surv"], rows_out["p95_surv"])
    return {"stiffness_cv": stiffness_cv, "sigmas_mm": list(sigmas_mm), "n_per_sigma": n,
            "median_transition_mm": [m / MM for m in rows_out["med"]],
            "median_transition_is_lower_bound": rows_out["med_bound"],
            "p95_abs_diameter_error_mm": [p / MM for p in rows_out["p95"]],
            "censored_grasps": rows_out["censored"], "failed_disks": rows_out["disk_failed"],
            "failed": rows_out["failed"],
            "survivors": {"n": rows_out["n_surv"], "median_transition_mm": [m / MM for m in rows_out["med_surv"]],
                          "p95_abs_diameter_error_mm": [p / MM for p in rows_out["p95_surv"]],
                          "sigma_for_transition_0.78mm": st_surv, "sigma_for_diameter_error_0.13mm_p95": sd_surv},
            "sigma_for_transition_0.78mm": st_all, "sigma_for_diameter_error_0.13mm_p95": sd_all, "wall_s": wall}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes: a smoke run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-full", action="store_true", help="skip the N = 10 000 run")
    ap.add_argument("--only-throughput", action="store_true", help="only the 1- and 2-worker throughput")
    ap.add_argument("--only-memory", action="store_true", help="only the N = 1000 and 10 000 runs (time, RSS)")
    ap.add_argument("--only-scan", action="store_true", help="only the two sigma scans (the answers)")
    args = ap.parse_args(argv)
    n_rate = 40 if args.quick else 300
    n_small, n_big = (100, 400) if args.quick else (1000, 10000)
    n_scan = 30 if args.quick else 300
    report: dict[str, object] = {}

    if args.only_memory:
        args.only_throughput = False
    if args.only_scan:
        return _scans(n_scan, args.workers, report)
    t1 = throughput(n_rate, 1, batch_size=10) if not args.only_memory else None
    t2 = throughput(n_rate, args.workers, batch_size=10) if not args.only_memory else None
    r1, r2 = (t1["samples_per_s"], t2["samples_per_s"]) if t1 else (float("nan"), float("nan"))
    report["throughput"] = {"n": n_rate, "one": t1, "many": t2, "scaling_efficiency": r2 / (args.workers * r1)}
    print(f"throughput ({n_rate} samples x 3 disks): 1 worker {r1:.2f}/s, {args.workers} workers {r2:.2f}/s, "
          f"scaling efficiency {100 * r2 / (args.workers * r1):.0f} % (goal >= 85 %)", flush=True)
    for t in (t1, t2) if t1 else ():
        print(f"  {t['workers']} worker(s): busy {100 * t['busy']:.0f} % of worker wall time (engine overhead "
              f"{100 * (1 - t['busy']):.0f} %), CPU share while busy {100 * t['cpu_share']:.0f} % (contention), "
              f"{1e3 * t['cpu_s_per_sample']:.0f} ms CPU per sample", flush=True)
    if args.only_throughput:
        print(json.dumps(report, indent=1, default=float))
        return 0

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
    if args.only_memory:
        print(json.dumps(report, indent=1, default=float))
        return 0

    return _scans(n_scan, args.workers, report)


def _scans(n_scan: int, workers: int, report: dict[str, object]) -> int:
    for key, sigmas, cv in (("scan", SIGMAS_MM, 0.1), ("scan_cv0", SIGMAS_MM_CV0, 0.0)):
        answers = scan(n_scan, workers, sigmas, cv)
        report[key] = answers
        surv = answers["survivors"]
        print(f"sigma scan ({n_scan} samples x {len(DIAMETERS)} disks per sigma, stiffness cv {cv:g}, "
              f"{answers['wall_s']:.0f} s), pooled over all grasps [survivors, the old selection: per-sample mean of "
              "the disks, samples whose every disk both fingers touch]:")
        for i, s in enumerate(answers["sigmas_mm"]):
            ge = ">= " if answers["median_transition_is_lower_bound"][i] else ""
            print(f"  sigma {s:5.3f} mm: median transition I {ge}{answers['median_transition_mm'][i]:.3f} mm "
                  f"[{surv['median_transition_mm'][i]:.3f}], 95 % of |diameter error| below "
                  f"{answers['p95_abs_diameter_error_mm'][i]:.3f} mm [{surv['p95_abs_diameter_error_mm'][i]:.3f}]; "
                  f"{answers['censored_grasps'][i]} censored grasps, {answers['failed_disks'][i]} failed disks, "
                  f"{answers['failed'][i]} failed samples [{surv['n'][i]} survivors]")
        for label, res in (("all grasps", answers), ("survivors", surv)):
            st, sd = res["sigma_for_transition_0.78mm"], res["sigma_for_diameter_error_0.13mm_p95"]
            p0 = res["p95_abs_diameter_error_mm"][0]
            print(f"  {label}: transition region I reaches 0.78 mm in the median at sigma = "
                  f"{'beyond the scan' if st is None else f'{st:.3f} mm'}; diameter error below 0.13 mm for 95 % up "
                  "to sigma = " + (f"{sd:.3f} mm" if sd is not None else
                                   f"none (sigma 0 gives {p0:.3f} mm)" if p0 >= 0.13 else "beyond the scan"),
                  flush=True)
    print(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
