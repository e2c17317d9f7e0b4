"""Per-log wall time of ``analyze`` with a design (model diameter and contact forces), and whether
another tree's ``analyze`` gives the same numbers.

Run::

    python benchmarks/analyze_design_speed.py                     # this tree: 90/92/93/94 mm, seeds 0-2
    python benchmarks/analyze_design_speed.py --seeds 0 1 2 3 --repeats 3
    git archive 1ae675d src | tar -x -C /tmp/base                 # another version's source tree, then:
    python benchmarks/analyze_design_speed.py --against /tmp/base/src

Each case is the 1.5-period grasp of ``benchmarks/estimation_figures.py`` (the default twin, one
seed, one disk) analysed with the nylon design and that benchmark's calibration of the same seed
(``calibrate_rig("default", ..., run_term="thesis")``).  On 93-95 mm the clamping pass locks and
the chain reads the lock's fits twice (``sensgrip.estimation.analyze``, module notes, step 5);
90 mm does not lock.  Per case two figures: ``first``, the first ``analyze`` of that log in a
process that has already analysed another log with the same ``GripperModel`` (a new log: the
model's contact-force tables at its diameters are not yet kept), and ``again``, the same log
analysed ``--repeats`` more times (the tables kept).  Min and median are over the seeds (first)
and over seeds x repeats (again).

``--against SRC`` runs the same cases in two worker processes, one on this tree's ``src`` and one
on the ``sensgrip`` package under ``SRC`` (each calibrates with its own code), alternating which
one runs first case by case so both see the same load, and then compares every number of the
two ``AnalysisResult``s of each case (the dataclasses walked field by field: F^, pose, onsets,
stiffness, diameters, relaxation fit, contact forces and their sigma, notes): "bit-identical" or
the largest relative difference and where.

The load average is printed before and after: figures measured while other jobs use the machine
are marked "under load".  OpenBLAS's threads compete with such jobs (a least-squares call can
take 100x its quiet time); ``OPENBLAS_NUM_THREADS=1`` makes the figures steadier.

Figures (``--against`` 1ae675d, seeds 0-2, 2 repeats, under load: load average 1.6-3.3 on the 2
cores; median per log, first / again): 90 mm 0.19 / 0.15 s on both trees; 92-94 mm 1.20-1.30 /
1.14-1.17 s at 1ae675d, 0.90-0.92 / 0.78-0.83 s after the lock's diameter-independent steps were
done once, the contact forces at the proximal diameter skipped when the full-contact diameter is
reported and identical compliant-grasp sweeps reused; all 12 results bit-identical.  What is left
is the two branch fits (one per diameter, 34 distinct compliant sweeps of ~5 ms each) and the
estimate's 17 sweeps at the reported diameter.
"""

from __future__ import annotations

import argparse
import dataclasses
import enum
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve()
DIAMETERS_MM = (90.0, 92.0, 93.0, 94.0)
#: the log analysed first in each process (not one of the cases): warms the model's solvers and free motion
WARM_CASE = (91.0, 100)


def flatten(obj: Any, prefix: str = "", out: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every number and string of ``obj`` by its path: dataclasses by field, sequences by index,
    dicts by key; numbers as float64 / int64 arrays (objects that are neither, e.g. splines, left out)."""
    out = {} if out is None else out
    if obj is None:
        out[prefix] = "None"
    elif isinstance(obj, enum.Enum):
        out[prefix] = repr(obj.value)
    elif isinstance(obj, str):
        out[prefix] = obj
    elif isinstance(obj, (bool, int, float, np.number, np.bool_)):
        out[prefix] = np.asarray(obj)
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "biuf":
            out[prefix] = np.array(obj)
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            flatten(getattr(obj, f.name), f"{prefix}.{f.name}", out)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            flatten(v, f"{prefix}[{getattr(k, 'label', k)}]", out)
    elif isinstance(obj, (tuple, list)):
        out[f"{prefix}#len"] = np.asarray(len(obj))
        for j, v in enumerate(obj):
            flatten(v, f"{prefix}[{j}]", out)
    return out


def compare(a: dict[str, Any], b: dict[str, Any]) -> tuple[bool, float, str]:
    """(bit-identical, largest relative difference, its path) of two flattened results.

    A field only one tree has (a version that added one) is named in the path and makes the results
    not identical; the fields both have are still compared number by number."""
    only = sorted(set(a) ^ set(b))
    worst, where, same = 0.0, "", not only
    for k in sorted(set(a) & set(b)):
        x, y = a[k], b[k]
        if isinstance(x, str) or isinstance(y, str):
            if x != y:
                return False, float("inf"), f"{k}: {x!r} != {y!r}"
            continue
        if x.shape != y.shape:
            return False, float("inf"), f"{k}: shape {x.shape} != {y.shape}"
        if np.array_equal(x, y, equal_nan=True):
            continue
        same = False
        xf, yf = x.astype(float), y.astype(float)
        rel = float(np.nanmax(np.abs(xf - yf) / np.maximum(np.maximum(np.abs(xf), np.abs(yf)), 1e-300)))
        if rel > worst:
            worst, where = rel, k
    if only:
        where = f"{where or '-'}; fields in one tree only: {only[:3]}"
    return same, worst, where


def serve() -> None:
    """Worker: calibrate, warm, then for each line "diameter_mm seed repeats out.npz" on stdin analyse
    that case and print one JSON line of its times [s]; the result's numbers go to out.npz."""
    sys.path.insert(0, str(HERE.parent))
    import estimation_figures as ef

    from sensgrip.backends.twin import TwinBackend
    from sensgrip.design.loader import load_design
    from sensgrip.estimation.analyze import analyze
    from sensgrip.experiments import Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.units import MM

    backend = TwinBackend()
    gripper = GripperModel(load_design("nylon"))
    cals: dict[int, Any] = {}

    def case(d: float, seed: int) -> tuple[Any, Any]:
        if seed not in cals:
            cals[seed] = ef.calibrate_rig("default", backend, seed, run_term="thesis")
        return run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed), cals[seed]

    log, cal = case(*WARM_CASE)
    analyze(log, cal, design=gripper)
    print("ready", flush=True)
    for line in sys.stdin:
        d, seed, repeats, path = line.split()
        log, cal = case(float(d), int(seed))
        times = []
        for _ in range(1 + int(repeats)):
            t0 = time.perf_counter()
            res = analyze(log, cal, design=gripper)
            times.append(time.perf_counter() - t0)
        flat = flatten(res, "result")
        np.savez(path, **{k: (np.array(v) if isinstance(v, str) else v) for k, v in flat.items()})
        print(json.dumps({"times": times, "label": res.diameter.contact if res.diameter else None}), flush=True)


def _load(path: str) -> dict[str, Any]:
    with np.load(path) as z:
        return {k: (str(z[k]) if z[k].dtype.kind == "U" else z[k]) for k in z.files}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--diameters", type=float, nargs="+", default=list(DIAMETERS_MM), help="disks [mm]")
    ap.add_argument("--repeats", type=int, default=2, help="analyses of each log after the first")
    ap.add_argument("--against", type=Path, default=None, metavar="SRC",
                    help="also run the sensgrip package under SRC (another version's src/) and compare the results")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve()
        return 0
    trees = {"this tree": HERE.parents[1] / "src"}
    if args.against is not None:
        trees[str(args.against)] = args.against.resolve()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    procs = {}
    for name, src in trees.items():
        env = dict(os.environ, PYTHONPATH=str(src))
        procs[name] = subprocess.Popen([sys.executable, str(HERE), "--serve"], stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, text=True, env=env, cwd=HERE.parent)
    for name, proc in procs.items():
        if proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the analyze worker for {name} did not start")
    first: dict[tuple[str, float], list[float]] = {}
    again: dict[tuple[str, float], list[float]] = {}
    labels: dict[tuple[str, float], set] = {}
    identity: list[tuple[float, int, bool, float, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            for j, (d, seed) in enumerate((d, s) for d in args.diameters for s in args.seeds):
                order = list(procs.items())
                if j % 2:
                    order.reverse()  # who runs first alternates: both see the same load
                out = {}
                for name, proc in order:
                    path = os.path.join(tmp, f"{len(out)}_{j}.npz")
                    proc.stdin.write(f"{d} {seed} {args.repeats} {path}\n")
                    proc.stdin.flush()
                    reply = json.loads(proc.stdout.readline())
                    first.setdefault((name, d), []).append(reply["times"][0])
                    again.setdefault((name, d), []).extend(reply["times"][1:])
                    labels.setdefault((name, d), set()).add(reply["label"])
                    out[name] = path
                if len(out) == 2:
                    a, b = (_load(p) for p in out.values())
                    identity.append((d, seed, *compare(a, b)))
        finally:
            for proc in procs.values():
                proc.stdin.close()
                proc.wait()
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"\nanalyze(log, cal, design=nylon), 1.5-period grasps, seeds {args.seeds}; wall time per log [s]")
    print(f"{'tree':24s} {'disk':>6s} {'diameter read':>14s} {'first min':>9s} {'median':>7s} "
          f"{'again min':>9s} {'median':>7s}")
    for name in procs:
        for d in args.diameters:
            f, a = first[(name, d)], again[(name, d)]
            lab = "/".join(sorted(str(v) for v in labels[(name, d)]))
            am = f"{min(a):9.3f} {statistics.median(a):7.3f}" if a else f"{'-':>9s} {'-':>7s}"
            print(f"{name[-24:]:24s} {d:6.1f} {lab:>14s} {min(f):9.3f} {statistics.median(f):7.3f} {am}")
    if identity:
        n_same = sum(1 for *_, same, _, _ in identity if same)
        print(f"\nresults of the two trees: {n_same} of {len(identity)} cases bit-identical")
        for d, seed, same, rel, where in identity:
            if not same:
                print(f"  {d:g} mm seed {seed}: largest relative difference {rel:.3g} at {where}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
