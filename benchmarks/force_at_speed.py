"""F^ at a robot's closing speeds: the stage-dynamics correction's derivative window (an open item, stop 23).

A lab walkthrough found F^ 40-70 mN low at the end of clamping of a 1 rad/s grasp (Experiment 2's
current, 0.5 + 0.9 sin(w t) A, at w = 1 rad/s instead of 0.3: ~5 mm/s at the touch, a robot's speed),
the contact forces read there 3 sigma off, and only ~79 % of F^ samples within their 2 sigma.  In the
lock the stage rings at ~40-50 Hz (8 um of X), which the 51 ms Savitzky-Golay window of x'' cannot
follow (sensgrip.estimation.force.DYNAMICS_WINDOW).  Each seed is a rig calibrated on its own
Experiment 1 with its own chirp's stage dynamics (``sensgrip calibrate --frf``) grasping a 92 mm disk
for 1.5 periods at w = 0.3, 1 and 3 rad/s; F^ is computed with several derivative windows and scored
against the twin's true actuator force: rms and worst |F^ - F| and the share of samples within 2 stated
sigma.  Run::

    python benchmarks/force_at_speed.py              # 20 seeds
    python benchmarks/force_at_speed.py --seeds 4
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402

import sensgrip.estimation.force as force_module  # noqa: E402
from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.commands import CommandProfile  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp  # noqa: E402
from sensgrip.experiments import Calibration, Chirp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the grasp's angular frequency [rad/s]: the thesis's (II.G2) and two faster
SPEEDS = (0.3, 1.0, 3.0)
#: derivative windows tried [s]: the library's and shorter ones
WINDOWS = (0.051, 0.021, 0.015, 0.011)


def seed_rows(seed: int) -> list[tuple[float, float, float, float, float]]:
    """(w, window, rms error [N], worst error [N], share within 2 sigma) per speed and window."""
    backend = TwinBackend()
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), cal.params.k))
    rows = []
    for w in SPEEDS:
        t = np.arange(int(1.5 * 2.0 * np.pi / w * 1000.0)) / 1000.0
        log = backend.execute(CommandProfile("grasp", "current", 1000.0, 0.5 + 0.9 * np.sin(w * t),
                                             gripper_coupled=True, disk_diameter=92.0 * MM), seed=seed)
        i, x, tt = log.channel("i_vcm_a"), log.channel("x_act_m"), log.time
        truth = log.ground_truth("true_f_act_n")
        for window in WINDOWS:
            force_module.DYNAMICS_WINDOW = window  # the module constant the estimate reads
            fe = force_module.estimate_force_with_uncertainty(cal, i, x, tt)
            e = fe.force - truth
            rows.append((w, window, float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e))),
                         float(np.mean(np.abs(e) <= 2.0 * fe.sigma))))
    return rows


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"F^ against the twin's true actuator force, 92 mm, 1.5 periods, {args.seeds} rigs (calibration with --frf); "
          "median (worst) over the rigs")
    print("| w [rad/s] | window [ms] | rms error [mN] | largest error [mN] | within 2 sigma |")
    print("|---|---|---|---|---|")
    for w in SPEEDS:
        for window in WINDOWS:
            sel = [r for r in rows if r[0] == w and r[1] == window]
            rms, worst, cover = ([r[k] for r in sel] for k in (2, 3, 4))
            print(f"| {w:g} | {window * 1e3:.0f}{' (library)' if window == 0.051 else ''} | "
                  f"{statistics.median(rms) * 1e3:.1f} ({max(rms) * 1e3:.1f}) | {statistics.median(worst) * 1e3:.0f} "
                  f"({max(worst) * 1e3:.0f}) | {statistics.median(cover):.3f} ({min(cover):.3f}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
