"""Which encoder lines the calibration correlates: the two-stroke rule against the rows' likelihood test.

Run::

    python benchmarks/encoder_line_selection.py                        # seeds 0-19 and 20-39, both twins
    python benchmarks/encoder_line_selection.py --sets 0:5 --kind stress
    python benchmarks/encoder_line_selection.py --scan 6 --kind stress  # one rig's sensitivity to the periods

Each rig (seed) calibrates as ``benchmarks/estimation_figures.py``'s ``calibrate_rig`` does (Experiment 1,
``fit_offset="auto"``, the encoder's periods from a 92 mm grasp of the same rig through a first
calibration without periods; the stage dynamics are left out: they do not enter a, b, c, K), with the
periods of

* ``confirmed``: :func:`~sensgrip.estimation.calibration_file.encoder_periods_from_log` with
  ``rule="confirmed"`` (the lines two strokes show: the rule before);
* ``likelihood``: the package's default, ``rule="likelihood"`` (those, then the one-stroke lines and the
  octaves of the confirmed ones that the rows' restricted likelihood accepts,
  :func:`~sensgrip.estimation.calibration_file.encoder_lines_from_log`);
* ``true`` (informational): the twin's own lines, read from its configuration.

Printed per twin and seed set: a, b, c, K within 2 sigma of the twin's truth (share of rigs), median and
worst |z|; the candidates' likelihood gains, split into the twin's own lines and the others (how many
were accepted, the largest gain of a refused line); and per rig the periods each rule gave.  The
threshold is :func:`~sensgrip.estimation.gain_error.line_test_threshold` at
:data:`~sensgrip.estimation.gain_error.LINE_TEST_LEVEL`, fixed before these seeds were run: a second
seed set (20-39) checks it on rigs it was never looked at on.

``--scan SEED``: how sensitive one rig's calibration is to the period values.  All the lines (the two-stroke
rule's, then the likelihood rule's) are scaled by one factor (a scale-pitch error) from 0.998 to 1.002,
and printed are the rows' penalised restricted log-likelihood, z of a, b, c, K and the 95 % band's
coverage of the true force on the rig's 90 and 94 mm grasps (with the chirp's stage dynamics, as
estimation_figures scores it).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import FIT_OFFSET, PERIODS, REL_UNCERTAINTY, backend_for, truth_of  # noqa: E402

from sensgrip.errors import SolverError  # noqa: E402
from sensgrip.estimation.calibration_file import (  # noqa: E402
    calibrate_log,
    dynamics_from_chirp,
    encoder_lines_from_log,
    encoder_periods_from_log,
)
from sensgrip.estimation.force import estimate_force_with_uncertainty  # noqa: E402
from sensgrip.estimation.gain_error import RHO_PRIOR_SPREAD  # noqa: E402
from sensgrip.estimation.periodic_error import POOL_RTOL  # noqa: E402
from sensgrip.experiments import Calibration, Chirp, Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

NAMES = ("a", "b", "c", "K")
RULES = ("confirmed", "likelihood", "true")


def _true_periods(backend: Any) -> tuple[float, ...]:
    """The twin encoder's periodic lines with a nonzero amplitude [m] (truth: benchmarks only)."""
    enc = backend.config.encoder
    return tuple(enc.periodic_period / k for k, amp in enumerate(enc.periodic_amplitudes, 1) if amp > 0.0)


def _is_true(period: float, true_lines: tuple[float, ...]) -> bool:
    return any(abs(period - t) <= POOL_RTOL * t for t in true_lines)


def rig(args: tuple[str, int]) -> dict[str, Any]:
    kind, seed = args
    b = backend_for(kind)
    rho = REL_UNCERTAINTY[kind]
    cal_log = run(Calibration(), b, seed=seed)
    first = calibrate_log(cal_log, current_rel_uncertainty=rho, fit_offset=FIT_OFFSET)
    grasp = run(Grasp(diameter=92.0 * MM, periods=PERIODS), b, seed=seed)
    t0 = time.perf_counter()
    selection = encoder_lines_from_log(grasp, first)
    dt = time.perf_counter() - t0
    true_lines = _true_periods(b)
    periods = {"confirmed": encoder_periods_from_log(grasp, first, rule="confirmed"),
               "likelihood": selection.periods, "true": true_lines}
    truth = truth_of(b)
    out: dict[str, Any] = {"kind": kind, "seed": seed, "periods": periods, "seconds": dt,
                           "tests": [(t.period, t.step, t.gain, t.threshold, t.accepted, _is_true(t.period, true_lines))
                                     for t in selection.tests]}
    for rule, per in periods.items():
        try:
            cal = calibrate_log(cal_log, current_rel_uncertainty=rho, encoder_periods=per, fit_offset=FIT_OFFSET)
        except SolverError as exc:
            out[rule] = None
            out[rule + "_error"] = str(exc)
            continue
        v = np.array([cal.params.a, cal.params.b, cal.params.c, cal.params.k])
        out[rule] = ((v - truth) / cal.standard_errors[:4]).tolist()
    return out


def report(rigs: list[dict[str, Any]], label: str) -> list[str]:
    lines = [f"\n## {label} ({len(rigs)} rigs)\n", "| periods | within 2 sigma a / b / c / K | median abs z | worst abs z |",
             "|---|---|---|---|"]
    for rule in RULES:
        ok = [r[rule] for r in rigs if r[rule] is not None]
        z = np.abs(np.array(ok))
        refused = len(rigs) - len(ok)
        lines.append(f"| {rule}{f' ({refused} refused)' if refused else ''} | "
                     + " / ".join(f"{v:.0%}" for v in np.mean(z <= 2.0, axis=0)) + " | "
                     + " / ".join(f"{v:.2f}" for v in np.median(z, axis=0)) + " | "
                     + " / ".join(f"{v:.2f}" for v in np.max(z, axis=0)) + " |")
    first_step = [t for r in rigs for t in r["tests"] if t[1] == 0]
    true_gain = [t[2] for t in first_step if t[5]]
    other = [t for r in rigs for t in r["tests"] if not t[5]]
    accepted_true = sum(t[4] for r in rigs for t in r["tests"] if t[5])
    accepted_other = sum(t[4] for t in other)
    refused_other = [t[2] for t in other if not t[4]]
    lines.append("")
    lines.append(f"* the twin's own lines among the candidates: {len(true_gain)} (first step), gain "
                 + (f"{min(true_gain):.1f} to {max(true_gain):.1f}" if true_gain else "-")
                 + f" log-units; accepted {accepted_true}")
    lines.append(f"* other candidates: {len(other)} tests, accepted {accepted_other}; largest gain of a refused "
                 f"one {max(refused_other) if refused_other else float('nan'):.1f} (thresholds "
                 f"{min(t[3] for r in rigs for t in r['tests']) if other else float('nan'):.2f}-"
                 f"{max(t[3] for r in rigs for t in r['tests']) if other else float('nan'):.2f})")
    have = [r["seed"] for r in rigs if any(_is_true(0.25e-3, (p,)) for p in r["periods"]["likelihood"])]
    had = [r["seed"] for r in rigs if any(_is_true(0.25e-3, (p,)) for p in r["periods"]["confirmed"])]
    lines.append(f"* rigs with a 0.25 mm line: confirmed {len(had)} of {len(rigs)}, likelihood {len(have)}")
    secs = sorted(r["seconds"] for r in rigs)
    lines.append(f"* selection time per rig (machine shared): median {secs[len(secs) // 2]:.1f} s, worst {secs[-1]:.1f} s")
    lines.append("")
    lines.append("| seed | confirmed [um] | likelihood adds [um] (gain) | z a b c K confirmed | z likelihood |")
    lines.append("|---|---|---|---|---|")
    for r in rigs:
        conf = r["periods"]["confirmed"]
        added = [f"{t[0] * 1e6:.2f}{'*' if t[5] else ''} ({t[2]:+.1f})" for t in r["tests"] if t[4]]

        def zs(key: str, r: dict[str, Any] = r) -> str:
            return "refused" if r[key] is None else " ".join(f"{v:+.1f}" for v in r[key])
        lines.append(f"| {r['seed']} | {', '.join(f'{p * 1e6:.2f}' for p in conf)} | {', '.join(added) or '-'} | "
                     f"{zs('confirmed')} | {zs('likelihood')} |")
    return lines


def scan(kind: str, seed: int) -> list[str]:
    """One rig's likelihood, z and coverage with every line scaled by one factor (module notes, ``--scan``)."""
    b = backend_for(kind)
    rho = REL_UNCERTAINTY[kind]
    cal_log = run(Calibration(), b, seed=seed)
    first = calibrate_log(cal_log, current_rel_uncertainty=rho, fit_offset=FIT_OFFSET)
    selection = encoder_lines_from_log(run(Grasp(diameter=92.0 * MM, periods=PERIODS), b, seed=seed), first)
    chirp = run(Chirp(), b, seed=seed)
    grasps = [run(Grasp(diameter=d * MM, periods=PERIODS), b, seed=seed) for d in (90.0, 94.0)]
    truth = truth_of(b)
    out = [f"\n## {kind} twin, seed {seed}: every line scaled by one factor\n",
           "| lines | factor | log L_R (penalised) | z a b c K | coverage |", "|---|---|---|---|---|"]
    for label, periods in (("confirmed", selection.base), ("likelihood", selection.periods)):
        for factor in (0.998, 0.999, 0.9997, 1.0, 1.0003, 1.001, 1.002):
            per = tuple(p * factor for p in periods)
            cal = calibrate_log(cal_log, current_rel_uncertainty=rho, encoder_periods=per, fit_offset=FIT_OFFSET)
            g = cal.gain_error
            objective = g.log_restricted_likelihood - 0.5 * (math.log(g.rho / rho) / math.log(RHO_PRIOR_SPREAD)) ** 2
            cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(chirp, cal.params.k))
            covered = total = 0
            for log in grasps:
                fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), log.channel("x_act_m"),
                                                     log.time)
                lo, hi = fe.band()
                tf = log.ground_truth("true_f_act_n")
                covered += int(np.count_nonzero((tf >= lo) & (tf <= hi)))
                total += tf.size
            v = np.array([cal.params.a, cal.params.b, cal.params.c, cal.params.k])
            z = (v - truth) / cal.standard_errors[:4]
            out.append(f"| {label} {', '.join(f'{p * 1e6:.2f}' for p in periods)} um | {factor:.4f} | {objective:.2f} | "
                       + " ".join(f"{x:+.2f}" for x in z) + f" | {covered / total:.3f} |")
    return out


def _seed_set(text: str) -> range:
    lo, hi = (int(v) for v in text.split(":"))
    return range(lo, hi)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sets", nargs="+", default=["0:20", "20:40"], help="seed sets lo:hi (default 0:20 20:40)")
    ap.add_argument("--kind", choices=("default", "stress", "both"), default="both")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--scan", type=int, default=None, metavar="SEED", help="one rig's sensitivity to the periods")
    args = ap.parse_args(argv)
    if args.scan is not None:
        kind = "stress" if args.kind == "both" else args.kind
        print("\n".join(["# one rig's calibration against the encoder periods' values", *scan(kind, args.scan)]))
        return 0
    kinds = ("default", "stress") if args.kind == "both" else (args.kind,)
    sets = [_seed_set(s) for s in args.sets]
    tasks = sorted({(k, s) for k in kinds for seeds in sets for s in seeds})
    t0 = time.perf_counter()
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = dict(zip(tasks, pool.map(rig, tasks, chunksize=1), strict=True))
    out = ["# encoder lines for the calibration: two-stroke rule against the rows' likelihood test"]
    for kind in kinds:
        for seeds in sets:
            out.extend(report([results[(kind, s)] for s in seeds], f"{kind} twin, seeds {seeds.start}-{seeds.stop - 1}"))
    out.append(f"\n(total {time.perf_counter() - t0:.0f} s, {args.workers} workers, machine shared)")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
