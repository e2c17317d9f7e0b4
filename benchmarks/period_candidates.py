"""Could the calibration rows tell which encoder lines to correlate?  The restricted likelihood per candidate line.

Run::

    python benchmarks/period_candidates.py                 # 20 rigs x default and stress twin (~4 min, 2 cores)
    python benchmarks/period_candidates.py --seeds 5 --kind stress

:func:`sensgrip.estimation.calibration_file.encoder_periods_from_log` keeps the lines that two strokes of a
grasp confirm.  Every line that only one stroke found is a candidate here: the rig is calibrated as
``benchmarks/estimation_figures.py`` does (fit_offset auto), then again with the candidate added to the
periods, and printed are the change of the fit's minus restricted log-likelihood (with the rho prior;
negative: the rows favour the candidate) and a, b, c, K in units of their standard errors against the
twin's truth, the twin's true lines marked.  The study that led to the package's rule
(``encoder_periods_from_log(rule="likelihood")``, a forward selection at a stated likelihood-ratio level,
its figures in ``benchmarks/encoder_line_selection.py``); this script keeps showing the candidates of
the two-stroke rule (``rule="confirmed"``) one at a time.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import PERIODS, REL_UNCERTAINTY, backend_for, truth_of  # noqa: E402

from sensgrip.devices.vcm import force_constant  # noqa: E402
from sensgrip.estimation import gain_error, periodic_error  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, encoder_periods_from_log  # noqa: E402
from sensgrip.estimation.force import ForceCalibration, calibration_design_matrix  # noqa: E402
from sensgrip.experiments import Calibration, Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402


def neg_reml(cal: ForceCalibration, rho0: float) -> float:
    """The fit's minus restricted log-likelihood (+ the rho prior) at its hyperparameters and located rows,
    as :func:`sensgrip.estimation.gain_error.fit_gain_error` maximises it."""
    g = cal.gain_error
    a_mat = calibration_design_matrix(g.current, g.position, g.x0, g.fit_offset)
    theta = np.linalg.lstsq(a_mat, g.force, rcond=None)[0]
    s = force_constant(g.position, theta[0], theta[1], theta[2]) * g.current
    located = g.position if g.row_positions is None else g.row_positions
    enc = gain_error._encoder_correlation(located, g.encoder_periods)
    hyper = np.log([g.rho, g.length_scale, g.white_std, max(g.current_noise, 1e-300)])
    return gain_error._neg_reml(hyper, a_mat, g.force, g.current, s, math.log(rho0), enc)


def rig(args: tuple[str, int]) -> str:
    kind, seed = args
    b = backend_for(kind)
    enc = b.config.encoder
    true_lines = [enc.periodic_period / k for k, amp in enumerate(enc.periodic_amplitudes, 1) if amp > 0.0]
    rho = REL_UNCERTAINTY[kind]
    cal_log = run(Calibration(), b, seed=seed)
    first = calibrate_log(cal_log, current_rel_uncertainty=rho, fit_offset="no")
    found: list[np.ndarray] = []
    real = periodic_error.find_periods

    def recording(*a: Any, **k: Any) -> np.ndarray:
        out = real(*a, **k)
        found.append(out)
        return out

    periodic_error.find_periods = recording
    try:
        periods = encoder_periods_from_log(run(Grasp(diameter=92.0 * MM, periods=PERIODS), b, seed=seed), first,
                                           rule="confirmed")
    finally:
        periodic_error.find_periods = real
    singles: list[float] = []
    for arr in found:
        for p in np.asarray(arr, dtype=float).tolist():
            if not any(abs(p - q) <= periodic_error.POOL_RTOL * q for q in list(periods) + singles):
                singles.append(p)
    truth = truth_of(b)

    def z(c: ForceCalibration) -> str:
        v = np.array([c.params.a, c.params.b, c.params.c, c.params.k])
        return " ".join(f"{x:+.1f}" for x in (v - truth) / c.standard_errors[:4])

    def mark(p: float) -> str:
        return "*" if any(abs(p - t) <= periodic_error.POOL_RTOL * t for t in true_lines) else ""

    base = calibrate_log(cal_log, current_rel_uncertainty=rho, encoder_periods=periods)
    l0 = neg_reml(base, rho)
    lines = [f"| {kind} {seed} | {', '.join(f'{p * 1e3:.4f}{mark(p)}' for p in periods)} | - | {z(base)} |"]
    for p in singles:
        c = calibrate_log(cal_log, current_rel_uncertainty=rho, encoder_periods=periods + (p,))
        lines.append(f"| | + {p * 1e3:.4f}{mark(p)} | {neg_reml(c, rho) - l0:+.2f} | {z(c)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--kind", choices=("default", "stress", "both"), default="both")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    kinds = ("default", "stress") if args.kind == "both" else (args.kind,)
    tasks = [(k, s) for k in kinds for s in range(args.seeds)]
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = pool.map(rig, tasks, chunksize=1)
    print("# candidate encoder lines (found on one stroke of the 92 mm grasp); * = a line of the twin")
    print("| rig | periods [mm] | change of -log L_R | z of a b c K |")
    print("|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
