"""Why the 95 % band of F^ over-covers on the twin: its run-repeatability term against what the twin's runs draw.

Run::

    python benchmarks/band_repeatability.py              # 3 rigs x default twin, 14 runs of a 90 mm grasp (~1 min)
    python benchmarks/band_repeatability.py --seeds 5 --kind stress

The band of :func:`sensgrip.estimation.force.estimate_force_with_uncertainty` adds the calibration's
``run_repeatability_std`` (default 4.6 mN, the thesis's III.A +-0.0079 N over 14 runs) to every sample's
variance: the run-to-run scatter of the force at a fixed current on the real rig.  Per rig (calibrated as
``benchmarks/estimation_figures.py``'s ``calibrate_rig``), over the 14 repetitions of a 90 mm grasp
(III.A's protocol), printed: the run-to-run standard deviation of ``F^ - F`` at each sample (the part of
the error that differs between runs, which the term stands for: median and 90th percentile over the
samples), the rms of ``F^ - F``, the band's 1 sigma without the term (median), and the share of the
true force inside the 95 % band without and with the term.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import PERIODS, backend_for, calibrate_rig  # noqa: E402

from sensgrip.estimation.force import estimate_force_with_uncertainty  # noqa: E402
from sensgrip.experiments import Grasp, Repeatability, run, split_runs  # noqa: E402
from sensgrip.units import MM  # noqa: E402

MN = 1e-3  # [N]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--kind", choices=("default", "stress"), default="default")
    ap.add_argument("--repetitions", type=int, default=14)
    args = ap.parse_args(argv)
    b = backend_for(args.kind)
    print(f"# {args.kind} twin, {args.repetitions} runs of a 90 mm grasp per rig")
    print("| rig | run-to-run std of F^-F: median (p90) [mN] | rms F^-F [mN] | band 1 sigma w/o the term, median [mN] "
          "| term [mN] | coverage w/o term | with term |")
    print("|---|---|---|---|---|---|---|")
    for seed in range(args.seeds):
        cal = calibrate_rig(args.kind, b, seed)
        bare = dataclasses.replace(cal, run_repeatability_std=0.0)
        runs = split_runs(run(Repeatability(grasp=Grasp(diameter=90.0 * MM, periods=PERIODS),
                                            repetitions=args.repetitions), b, seed=seed))
        n = min(r.n_samples for r in runs)
        errors, sigmas, covered = [], [], {"bare": [], "full": []}
        for r in runs:
            i, x, tf = r.channel(cal.current_channel), r.channel("x_act_m"), r.ground_truth("true_f_act_n")
            for key, c in (("bare", bare), ("full", cal)):
                fe = estimate_force_with_uncertainty(c, i, x, r.time)
                lo, hi = fe.band()
                covered[key].append(float(np.mean((tf >= lo) & (tf <= hi))))
                if key == "bare":
                    errors.append((fe.force - tf)[:n])
                    sigmas.append(fe.sigma[:n])
        e = np.array(errors)
        between = np.std(e - e.mean(axis=0), axis=0, ddof=1)
        print(f"| {seed} | {np.median(between) / MN:.2f} ({np.percentile(between, 90) / MN:.2f}) | "
              f"{np.sqrt(np.mean(e ** 2)) / MN:.2f} | {np.median(np.array(sigmas)) / MN:.2f} | "
              f"{cal.run_repeatability_std / MN:.1f} | {np.mean(covered['bare']):.3f} | {np.mean(covered['full']):.3f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
