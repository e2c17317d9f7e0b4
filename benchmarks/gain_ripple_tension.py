"""Fig. 12 against Fig. 13: can one amplifier gain scatter give both measured figures? (issue 8 §4)

The twin draws the amplifier's static gain scatter (thesis App. B: "the variance on the gain is
still 2 mA/V" above 0.5 V) as a smooth pattern in the command voltage
(:func:`sensgrip.devices.amplifier.draw_gain_ripple`: ``gain_ripple_rms``, ``gain_ripple_harmonics``
sinusoids with periods ``20 V / k``).  Two measured figures of the thesis see it:

* Fig. 12 (III.B): the eq 20 calibration residual, max |r| = 0.08 N.  The rig regresses on the
  *commanded* current ('perfect source'), so the gain scatter is a force error the fit cannot
  follow; on the twin it is nearly all of the residual.
* Fig. 13 (III.D): the raw drive-stiffness band (eq 21, max - min) on a 90 mm disk with no contact,
  8 N/m at the 0.5 mm interval.  The slope of the gain pattern over the 0-3.7 V the free path
  commands is a stiffness error there.

The benchmark runs both figures, as ``benchmarks/twin_figures.py`` measures them (the same
functions), over a grid of scatter sizes and smoothness, and says which settings give both
within their targets: Fig. 12 within 25 % of 0.08 N and Fig. 13 within 2x of 8 N/m (issue 8), on
the median over the seeds.  Every seed is another amplifier (pattern) and another rig.  Run::

    python benchmarks/gain_ripple_tension.py             # 20 seeds per setting
    python benchmarks/gain_ripple_tension.py --seeds 6   # quicker

It changes no twin default; it is the evidence for the note on Fig. 13 in twin_figures.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import twin_figures as tf  # noqa: E402  (Fig. 12 and Fig. 13 exactly as the twin benchmark measures them)

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation.calibration import fit_calibration_from_log  # noqa: E402
from sensgrip.experiments import Calibration, Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: gain scatter RMS above 0.5 V [A/V]: 0 (none) to App. B's 2 mA/V
RMS_A_PER_V = (0.0, 0.0005, 0.001, 0.0015, 0.002)
#: sinusoids in the pattern (shortest period 20 V / n; the twin's default is 4)
HARMONICS = (1, 2, 4)
#: Fig. 12 target: max |r| within 25 % of 0.08 N (twin_figures.BAND_RTOL) [N]
FIG12_RANGE_N = (0.06, 0.10)
#: Fig. 13 target: raw 0.5 mm band within 2x of 8 N/m (issue 8) [N/m]
FIG13_RANGE_N_PER_M = (4.0, 16.0)


def one(args: tuple[float, int, int]) -> tuple[float, int, int, float, float]:
    """(rms, harmonics, seed, Fig. 12 max |r| [N], Fig. 13 raw 0.5 mm band [N/m]) of one rig."""
    rms, harmonics, seed = args
    base = TwinBackend()
    amp = dataclasses.replace(base.config.amplifier, gain_ripple_rms=rms, gain_ripple_harmonics=harmonics)
    backend = TwinBackend.from_config(dataclasses.replace(base.config, amplifier=amp))
    r12 = fit_calibration_from_log(run(Calibration(), backend, seed=seed)).max_abs_residual
    band = tf._bands_or_nan(run(Grasp(diameter=90.0 * MM), backend, seed=seed))["literal"][2]
    return rms, harmonics, seed, float(r12), float(band)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (seeds 0..n-1) per setting")
    ns = ap.parse_args(argv)
    t0 = time.perf_counter()
    jobs = [(r, h, s) for r in RMS_A_PER_V for h in (HARMONICS if r > 0 else (HARMONICS[-1],))
            for s in range(ns.seeds)]
    with mp.get_context("spawn").Pool(min(len(jobs), os.cpu_count() or 1)) as pool:
        results = pool.map(one, jobs)
    print(f"# gain scatter (App. B) against Fig. 12 and Fig. 13 ({ns.seeds} seeds per setting)\n")
    print("| scatter rms [mA/V] | harmonics | Fig. 12 max abs r: median (worst) [N] | Fig. 13 raw 0.5 mm band: "
          "median (worst) [N/m] | Fig. 12 in 0.06-0.10 | Fig. 13 in 4-16 | both |")
    print("|---|---|---|---|---|---|---|")
    both_any = False
    for r in RMS_A_PER_V:
        for h in (HARMONICS if r > 0 else (HARMONICS[-1],)):
            sel = [x for x in results if x[0] == r and x[1] == h]
            r12 = np.array([x[3] for x in sel])
            b13 = np.array([x[4] for x in sel])
            m12, m13 = float(np.median(r12)), float(np.nanmedian(b13))
            ok12 = FIG12_RANGE_N[0] <= m12 <= FIG12_RANGE_N[1]
            ok13 = FIG13_RANGE_N_PER_M[0] <= m13 <= FIG13_RANGE_N_PER_M[1]
            both_any |= ok12 and ok13
            print(f"| {r * 1e3:.1f} | {h if r > 0 else '-'} | {m12:.3f} ({r12.max():.3f}) | {m13:.1f} "
                  f"({np.nanmax(b13):.1f}) | {'yes' if ok12 else 'no'} | {'yes' if ok13 else 'no'} | "
                  f"{'yes' if ok12 and ok13 else 'no'} |")
    print(f"\nsome setting gives both: {'yes' if both_any else 'no'}  (wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
