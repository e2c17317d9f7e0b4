"""The breakpoint detector's own onset offset: onsets on the twin's noise-free true F and true X (issue 7 §3).

Run::

    python benchmarks/onset_systematic.py              # seeds 0-5 x 88-94 mm (~15 s, 2 cores)
    python benchmarks/onset_systematic.py --seeds 10

Each (seed, disk) is a 1.5-period grasp of the default twin, as ``benchmarks/estimation_figures.py``
runs its onset disks.  The detector (:func:`sensgrip.estimation.pose.detect_contact_onsets`,
breakpoint method) reads the twin's *true* actuator force and *true* slider position, which hold
no sensor noise, no encoder error and no calibration error: what is left of its error against
the first true touch is the method's own offset, which the profile likelihood cannot see (it
repeats on every pass).  Its rms over every onset is the source of
:data:`sensgrip.estimation.pose.ONSET_SYSTEMATIC_SIGMA`.  Onsets more than 0.1 mm off are counted
apart, not in the rms: with no noise at all the significance scan's robust scatter is near zero
on the releasing path of the small disks and a kink of the free curve at the open end passes for
a contact (on the measured F^ it never does), which is not the offset of a located onset.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))

import estimation_figures as ef  # noqa: E402  (the benchmark's twin, disks and truth)

from sensgrip.estimation.pose import ONSET_SYSTEMATIC_SIGMA, detect_contact_onsets, label_paths  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: an onset farther than this from the touch is no located onset (module notes) [m]
FAR = 0.1e-3


def seed_offsets(seed: int) -> list[tuple[str, str, float]]:
    """(pose, path, detected - true [m]) of every onset of the onset disks of one seed."""
    backend = ef.backend_for("default")
    out = []
    for d in ef.ONSET_DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        xt, ft = log.ground_truth("true_x_act_m"), log.ground_truth("true_f_act_n")
        codes = label_paths(xt)
        res = detect_contact_onsets(log.time, ft, xt, path=codes)
        for (pose, path), x_true in ef._true_onsets(log, codes).items():
            o = res.onset(pose, path)
            if x_true is not None and o is not None:
                out.append((pose.name.lower(), path.value, o.x - x_true))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = [r for rs in pool.map(seed_offsets, range(args.seeds)) for r in rs]
    print(f"# breakpoint onsets on the twin's noise-free true F and X: seeds 0-{args.seeds - 1}, "
          f"{'/'.join(f'{d:g}' for d in ef.ONSET_DISKS_MM)} mm\n")
    print("| pose | path | onsets | mean [um] | rms [um] | min .. max [um] | > 0.1 mm off |")
    print("|---|---|---|---|---|---|---|")
    near_all = []
    for pose in ("half_contact", "full_contact"):
        for path in ("clamping", "releasing"):
            e = np.array([v for p, q, v in rows if p == pose and q == path])
            near = e[np.abs(e) <= FAR]
            near_all.extend(near.tolist())
            if near.size:
                print(f"| {pose} | {path} | {near.size} | {near.mean() / 1e-6:+.1f} | "
                      f"{np.sqrt(np.mean(near**2)) / 1e-6:.1f} | {near.min() / 1e-6:+.1f} .. {near.max() / 1e-6:+.1f} | "
                      f"{e.size - near.size} |")
    rms = float(np.sqrt(np.mean(np.square(near_all))))
    print(f"\nall located onsets: {len(near_all)}, rms {rms / 1e-6:.1f} um "
          f"(ONSET_SYSTEMATIC_SIGMA = {ONSET_SYSTEMATIC_SIGMA / 1e-6:g} um)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
