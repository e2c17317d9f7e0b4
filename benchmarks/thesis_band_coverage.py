"""The held-out 95 % band coverage at the thesis's speed alone: benchmarks/estimation_figures.py's row
"force: 95 % band coverage of true F (90 + 94 mm grasps), measured run term", default twin.

The same rig per seed as there (:func:`estimation_figures.calibrate_rig`: Experiment 1, the encoder's
periods and the current's noise from a 92 mm grasp, the chirp's stage dynamics, the run term measured
from six 92 mm runs) and the same score (the share of the true actuator force's samples of the
1.5-period 90 and 94 mm grasps within F^'s 95 % band, pooled over both), without the other figures:
~3 min of CPU for 20 seeds (6 min wall on the shared two cores) instead of the whole report's.  For a
change of the force estimate that must keep this row within its 0.93-0.97 target.  Run::

    python benchmarks/thesis_band_coverage.py              # 20 seeds
    python benchmarks/thesis_band_coverage.py --seeds 4

Measured (20 seeds; branch speed): pooled 0.969, per seed median 0.971, range 0.946-0.988 (before
the ring-down's band, stop 24: 0.960, 0.960, 0.932-0.983).
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402
from estimation_figures import PERIODS, backend_for, calibrate_rig  # noqa: E402

from sensgrip.estimation.force import estimate_force_with_uncertainty  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the held-out disks the row scores [mm] (estimation_figures.seed_figures)
DISKS_MM = (90.0, 94.0)


def seed_rows(seed: int) -> list[tuple[int, int]]:
    """(samples within the band, samples) of the seed's rig over both disks."""
    backend = backend_for("default")
    cal = calibrate_rig("default", backend, seed)
    covered, total = 0, 0
    for d in DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=PERIODS), backend, seed=seed)
        lo, hi = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), log.channel("x_act_m"),
                                                 log.time).band()
        tf = log.ground_truth("true_f_act_n")
        covered += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
        total += tf.size
    return [(covered, total)]


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    cov = [c / n for c, n in rows]
    # every seed's logs have the same length: the mean is the pooled share, as estimation_figures judges it
    print(f"95 % band coverage of true F (90 + 94 mm grasps), measured run term, {args.seeds} seeds: pooled "
          f"{statistics.mean(cov):.3f}; per seed median {statistics.median(cov):.3f}, range {min(cov):.3f}-{max(cov):.3f} "
          "(target 0.93-0.97)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
