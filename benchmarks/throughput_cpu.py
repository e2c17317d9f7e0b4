"""CPU and wall time of one whole analysis of the 1e7-sample throughput log (issue 7's throughput figure).

``estimation_figures.py`` times the analysis in wall seconds in a subprocess; on a shared or
noisy machine wall time swings by a third from run to run, so this script also reports the
process's CPU time, and two source trees are compared by interleaving runs of each::

    for r in 1 2 3; do for tree in OLD NEW; do
        PYTHONPATH=$tree/src python benchmarks/throughput_cpu.py; done; done

Measured 2026-12-17 (stop 25, 2-core machine, load ~1): this stop's tree 9.25 / 10.99 / 10.02 s CPU
(median 10.0 s, ~1.0e6 samples/s), stop 24's (07f334b) 13.53 / 13.37 / 12.13 s, interleaved.

Measured 2026-12-17 19:20 UTC (branch thru2 against 768a9fa, interleaved as above, both cores busy
with two other jobs, load average 3.1): thru2 7.30 / 7.08 / 8.49 s CPU (median 7.30 s, 1.37e6
samples/s), 768a9fa 8.97 / 9.27 / 8.52 s (median 8.97 s, 1.11e6 samples/s); at load 3.2-4.4 thru2
9.58 / 9.48 / 8.38 s against 10.21 / 11.54 / 10.69 s.  Results against 768a9fa (``--compare-against``):
pose, paths, onset samples, regions, the branches' grid points and the notes identical; F^ within
4.4e-16 N (1 ulp of 3.3 N), its sigma 3.5e-18 N, onsets 1.3e-17 m, stiffness 1e-11 N/m (sigma
3.6e-9 N/m of 344): round-off.

Measured 2026-12-17 20:14 UTC (stop 27: main a464962+, thru2 merged with the pose fix and
``_combine``'s one conversion, against 768a9fa, interleaved, load average 1.3-2.2, nothing else
running but the machine's own speed drifting by up to 1.6x from minute to minute): main 11.11 / 9.42
/ 7.45 s CPU (median 9.42 s, 1.06e6 samples/s), 768a9fa 12.43 / 12.19 / 9.71 s (median 12.19 s);
the results identical to thru2's at 1e7 samples (``--compare-against``).

``--compare-against TREE`` checks that a speed-up left the results as they were: the other
source tree (``TREE/src``) analyses the same log in a child process and writes its result's
fields to a scratch file, this tree analyses it here, and the largest difference per field is
printed (float fields: largest absolute difference; codes, counts and notes: the number of
entries that differ), exit status 1 when a discrete field differs or a shape does not match.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from analyze_profile import throughput_log  # noqa: E402

import sensgrip  # noqa: E402
from sensgrip.estimation.analyze import AnalysisResult, analyze  # noqa: E402
from sensgrip.io.log import Log  # noqa: E402

#: result fields compared as discrete values (any difference is a changed result, not round-off)
_DISCRETE = ("pose", "path", "onset_key", "onset_index", "onset_passes", "region_key", "stiffness_sizes",
             "end_of_clamping", "notes")


def result_fields(res: AnalysisResult) -> dict[str, np.ndarray]:
    """The analysis's results as named arrays (onsets and regions in their order, the branches'
    stiffness concatenated with their sizes, the per-pose medians NaN where a pose was not seen)."""
    onsets = res.onsets
    regions = res.pose.transition_regions
    fields = {
        "force": res.force.force, "force_sigma": res.force.sigma, "pose": res.pose.pose, "path": res.pose.path,
        "onset_key": np.array([f"{o.pose.name}/{o.path.value}" for o in onsets]),
        "onset_x": np.array([o.x for o in onsets]), "onset_t": np.array([o.t for o in onsets]),
        "onset_uncertainty": np.array([o.uncertainty for o in onsets]),
        "onset_index": np.array([o.index for o in onsets]), "onset_passes": np.array([o.passes for o in onsets]),
        "onset_spread": np.array([o.spread for o in onsets]),
        "region_key": np.array([f"{r.pose.name}/{r.path.value}" for r in regions]),
        "region_x": np.array([(r.x_start, r.x_end) for r in regions]).reshape(-1, 2),
        "region_end_uncertainty": np.array([r.end_uncertainty for r in regions]),
        "stiffness_sizes": np.array([s.x.size for s in res.stiffness]),
        "stiffness_x": np.concatenate([s.x for s in res.stiffness]) if res.stiffness else np.zeros(0),
        "stiffness_k": np.concatenate([s.k for s in res.stiffness]) if res.stiffness else np.zeros(0),
        "stiffness_sigma": np.concatenate([s.sigma for s in res.stiffness]) if res.stiffness else np.zeros(0),
        "stiffness_median": np.array([np.nan if v is None else v for _, v in sorted(res.stiffness_median.items())]),
        "end_of_clamping": np.array([-1 if res.end_of_clamping is None else res.end_of_clamping]),
        "notes": np.array(res.notes, dtype=str),
    }
    return fields


def compare(mine: dict[str, np.ndarray], theirs: dict[str, np.ndarray]) -> bool:
    """Print the largest difference per field; True when every discrete field and every shape agrees."""
    same = True
    print(f"{'field':24s} {'shape':>14s} {'largest |difference|':>22s} {'largest |value|':>16s}")
    for name, a in mine.items():
        b = theirs[name]
        if a.shape != b.shape:
            print(f"{name:24s} {str(a.shape):>14s} shapes differ: {b.shape} in the other tree")
            same = False
            continue
        if name in _DISCRETE:
            differ = int(np.count_nonzero(a != b))
            same &= differ == 0
            print(f"{name:24s} {str(a.shape):>14s} {differ:>16d} differ")
            continue
        # a pose not seen is NaN in both trees: no difference; NaN in one only is one
        gap = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b))
        diff = float(np.max(gap, initial=0.0))
        top = float(np.nanmax(np.abs(b), initial=0.0))
        same &= not np.isnan(diff)
        print(f"{name:24s} {str(a.shape):>14s} {diff:22.3g} {top:16.3g}")
    return same


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=float, default=1e7, help="log length (default 1e7)")
    ap.add_argument("--compare-against", metavar="TREE", type=Path, default=None,
                    help="another source tree (its src/ is imported in a child process): print the largest "
                         "difference per result field between its analysis and this tree's")
    ap.add_argument("--dump", metavar="NPZ", type=Path, default=None, help=argparse.SUPPRESS)  # the child's output
    args = ap.parse_args(argv)
    theirs = None
    if args.compare_against is not None:
        src = args.compare_against.resolve() / "src"
        if not (src / "sensgrip").is_dir():
            print(f"--compare-against: {args.compare_against} holds no src/sensgrip", file=sys.stderr)
            return 2
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "theirs.npz"
            # the child runs before this process builds its log: one analysis in memory at a time
            subprocess.run([sys.executable, __file__, "--samples", str(args.samples), "--dump", str(out)],
                           env={**os.environ, "PYTHONPATH": str(src)}, check=True)
            with np.load(out) as data:
                theirs = {k: data[k] for k in data.files}
    cal, t, i, x = throughput_log(int(args.samples))
    log = Log(t, {"i_vcm_a": i, "x_act_m": x})
    del t, i, x
    c0, w0 = time.process_time(), time.perf_counter()
    res = analyze(log, cal)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    print(f"{Path(sensgrip.__file__).parents[1]}: {log.n_samples:.3g} samples, CPU {cpu:.2f} s "
          f"({log.n_samples / cpu:.3g} samples/s), wall {wall:.2f} s")
    if args.dump is not None:
        np.savez(args.dump, **result_fields(res))
    if theirs is not None:
        return 0 if compare(result_fields(res), theirs) else 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
