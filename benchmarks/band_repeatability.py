"""Why the 95 % band of F^ over-covers on the twin: its run-repeatability term against what the twin's runs draw.

Run::

    python benchmarks/band_repeatability.py              # 3 rigs x default twin, 14 runs of a 90 mm grasp (~1 min)
    python benchmarks/band_repeatability.py --seeds 10 --repetitions 6
    python benchmarks/band_repeatability.py --seeds 5 --kind stress

The band of :func:`sensgrip.estimation.force.estimate_force_with_uncertainty` adds the calibration's
``run_repeatability_std`` (default 4.6 mN, the thesis's III.A +-0.0079 N over 14 runs) to every sample's
variance: the run-to-run scatter of the force at a fixed current on the real rig.  Per rig (calibrated as
``benchmarks/estimation_figures.py``'s ``calibrate_rig``), over the 14 repetitions of a 90 mm grasp
(III.A's protocol), printed: the run-to-run standard deviation of ``F^ - F`` at each sample (the part of
the error that differs between runs, which the term stands for: median and 90th percentile over the
samples), the rms of ``F^ - F``, the band's 1 sigma without the term (median), and the share of the
true force inside the 95 % band without and with the term.

Beside them, the term as the rig measures it (:func:`sensgrip.estimation.run_repeatability.run_repeatability_from_runs`
on the same runs, the first a warm-up; ``calibrate_rig`` measures it on a separate 92 mm series), the
coverage with it, and what the runs of one rig share and the term therefore cannot see: the mean of
``F^ - F`` over the contact-free samples (common to the rig's runs: the calibration run against the
grasps), and the part of ``F^ - F`` that follows the slider's velocity (least-squares slope [N s/m]: the
logged commanded current leads the coil's by the drive's one-sample hold, sensgrip.estimation.gain_error
notes).  Last, which band term is too narrow once the term is measured (diagnostic, from the truth): the
coverage with the measured term and a variance ``(slope v)^2`` added (that velocity error stated), and with
the per-sample noise between runs that the measurement left out (``white_std``) added, less the
current reading's noise the band already holds (``current_noise_std`` through K_f).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import PERIODS, backend_for, calibrate_rig  # noqa: E402

from sensgrip.devices.vcm import force_constant  # noqa: E402
from sensgrip.estimation.force import Z_95, estimate_force_with_uncertainty, slider_motion  # noqa: E402
from sensgrip.estimation.run_repeatability import run_repeatability_from_runs  # noqa: E402
from sensgrip.experiments import Grasp, Repeatability, run, split_runs  # noqa: E402
from sensgrip.units import MM  # noqa: E402

MN = 1e-3  # [N]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--kind", choices=("default", "stress"), default="default")
    ap.add_argument("--repetitions", type=int, default=14)
    ap.add_argument("--diameter-mm", type=float, default=90.0)
    args = ap.parse_args(argv)
    b = backend_for(args.kind)
    print(f"# {args.kind} twin, {args.repetitions} runs of a {args.diameter_mm:g} mm grasp per rig")
    print("| rig | run-to-run std of F^-F: median (p90) [mN] | rms F^-F [mN] | band 1 sigma w/o the term, median [mN] "
          "| thesis term [mN] | coverage w/o term | with thesis term | measured term [mN] | with measured term "
          "| free-path mean F^-F, common to the runs [mN] | F^-F per slider velocity [N s/m] "
          "| measured term + (slope v)^2 | measured term + white noise not in the band |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in range(args.seeds):
        cal = calibrate_rig(args.kind, b, seed, run_term="thesis")
        bare = dataclasses.replace(cal, run_repeatability_std=0.0)
        runs = split_runs(run(Repeatability(grasp=Grasp(diameter=args.diameter_mm * MM, periods=PERIODS),
                                            repetitions=args.repetitions), b, seed=seed))
        n = min(r.n_samples for r in runs)
        measured = run_repeatability_from_runs(runs, cal)
        mcal = dataclasses.replace(cal, run_repeatability_std=measured.term, run_repeatability_source=measured.source())
        errors, sigmas, covered = [], [], {"bare": [], "full": [], "measured": []}
        velocity, err_all, sig_measured = [], [], []
        for r in runs:
            i, x, tf = r.channel(cal.current_channel), r.channel("x_act_m"), r.ground_truth("true_f_act_n")
            velocity.append(slider_motion(r.time, x)[0])
            for key, c in (("bare", bare), ("full", cal), ("measured", mcal)):
                fe = estimate_force_with_uncertainty(c, i, x, r.time)
                lo, hi = fe.band()
                covered[key].append(float(np.mean((tf >= lo) & (tf <= hi))))
                if key == "bare":
                    errors.append((fe.force - tf)[:n])
                    sigmas.append(fe.sigma[:n])
                    err_all.append(fe.force - tf)
                if key == "measured":
                    sig_measured.append(fe.sigma)
        e = np.array(errors)
        between = np.std(e - e.mean(axis=0), axis=0, ddof=1)
        # the free path as the truth has it (no proximal or distal force on either finger), runs 1.. (as counted)
        free = np.logical_and.reduce([
            np.logical_and.reduce([r.ground_truth(name)[:n] <= 0.0 for name in
                                   ("true_f_proximal_n", "true_f_proximal_l_n", "true_f_distal_n", "true_f_distal_l_n")])
            for r in runs[1:]])
        common = float(np.mean(e[1:, free]))
        v, ea = np.concatenate(velocity), np.concatenate(err_all)
        slope = float(np.polyfit(v, ea, 1)[0])
        # the per-sample white noise between runs less the part the band already holds, the current reading's
        # noise through K_f(X) (calibration current_noise_std; before it was measured this column counted it twice)
        xa = np.concatenate([r.channel("x_act_m") for r in runs])
        p = cal.params
        in_band = (force_constant(xa, p.a, p.b, p.c) * cal.current_noise_std) ** 2
        extra = {}
        for key, add in (("v", (slope * v) ** 2), ("w", np.maximum(measured.white_std ** 2 - in_band, 0.0))):
            sig = np.sqrt(np.concatenate(sig_measured) ** 2 + add)
            extra[key] = float(np.mean(np.abs(ea) <= Z_95 * sig))
        print(f"| {seed} | {np.median(between) / MN:.2f} ({np.percentile(between, 90) / MN:.2f}) | "
              f"{np.sqrt(np.mean(e ** 2)) / MN:.2f} | {np.median(np.array(sigmas)) / MN:.2f} | "
              f"{cal.run_repeatability_std / MN:.1f} | {np.mean(covered['bare']):.3f} | {np.mean(covered['full']):.3f} | "
              f"{measured.term / MN:.3f}{'' if measured.resolved else ' (resolution)'} | "
              f"{np.mean(covered['measured']):.3f} | {common / MN:+.2f} | {slope:+.2f} | {extra['v']:.3f} | "
              f"{extra['w']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
