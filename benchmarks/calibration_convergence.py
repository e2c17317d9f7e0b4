"""Issue 7 section 1: does the calibration's solver settle, and are a, b, c, K within 2 sigma of the twin?

Run::

    python benchmarks/calibration_convergence.py            # 20 seeds x default and stress twin (~3 min, 2 cores)
    python benchmarks/calibration_convergence.py --seeds 5

Each rig (seed) calibrates as ``benchmarks/estimation_figures.py``'s ``calibrate_rig`` does (Experiment 1,
the encoder's periods from a 92 mm grasp of the same rig by the package's default rule, the lines two
strokes confirm and those the rows' likelihood accepts besides, ``benchmarks/encoder_line_selection.py``;
the stage dynamics are left out: they do not enter a, b, c, K).  Printed per twin:

* the row location (:func:`sensgrip.estimation.gain_error._locate_rows`): passes per location round,
  median and worst, rounds that did not settle, rounds dropped from the likelihood comparison and fits
  refused (SolverError); for the Anderson-accelerated location (the package's) and for the plain
  iteration ``x <- g(x)`` (``ANDERSON_MEMORY = 0``, as the package located before), with the same cap of
  :data:`~sensgrip.estimation.gain_error.ENCODER_ITERATIONS` passes;
* a, b, c, K against the twin's truth (``truth_of`` of the figures script) in units of their standard
  errors, for ``fit_offset`` "no", "yes" and "auto" (the package's default): share within 2 sigma,
  median |z|, and every miss (seed, parameter, z);
* the auto decisions: how often the offset was fitted and the range of its z;
* informational, for the misses: the same fit with the twin's true encoder periods (the lines with a
  nonzero amplitude, read from the twin's configuration) instead of those found in the grasp, which
  tells a miss caused by a line the grasp did not confirm from one the model leaves.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import FIT_OFFSET, PERIODS, REL_UNCERTAINTY, backend_for, truth_of  # noqa: E402

from sensgrip.errors import SolverError  # noqa: E402
from sensgrip.estimation import gain_error  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, encoder_periods_from_log  # noqa: E402
from sensgrip.experiments import Calibration, Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

MODES = ("no", "yes", "auto")
NAMES = ("a", "b", "c", "K")


def _true_periods(backend: Any) -> tuple[float, ...]:
    """The twin encoder's periodic lines with a nonzero amplitude [m] (truth: benchmarks only)."""
    enc = backend.config.encoder
    return tuple(enc.periodic_period / k for k, amp in enumerate(enc.periodic_amplitudes, 1) if amp > 0.0)


def _fit(log: Any, kind: str, periods: tuple[float, ...], mode: str, memory: int) -> dict[str, Any]:
    gain_error.ANDERSON_MEMORY = memory
    try:
        cal = calibrate_log(log, current_rel_uncertainty=REL_UNCERTAINTY[kind], encoder_periods=periods,
                            fit_offset=mode)
    except SolverError as exc:
        return {"error": str(exc)}
    finally:
        gain_error.ANDERSON_MEMORY = ANDERSON_MEMORY
    g = cal.gain_error
    return {"values": [cal.params.a, cal.params.b, cal.params.c, cal.params.k],
            "se": [float(v) for v in cal.standard_errors[:4]],
            "passes": list(g.location_passes), "dropped": len(g.dropped_rounds),
            "offset_z": cal.offset_choice.z if cal.offset_choice is not None else None,
            "offset_fitted": cal.fit_offset}


def rig(args: tuple[str, int]) -> dict[str, Any]:
    kind, seed = args
    b = backend_for(kind)
    cal_log = run(Calibration(), b, seed=seed)
    # as calibrate_rig: the first fit's offset choice is the package's default (its rows test the lines)
    first = calibrate_log(cal_log, current_rel_uncertainty=REL_UNCERTAINTY[kind], fit_offset=FIT_OFFSET)
    periods = encoder_periods_from_log(run(Grasp(diameter=92.0 * MM, periods=PERIODS), b, seed=seed), first)
    truth = truth_of(b)
    out: dict[str, Any] = {"seed": seed, "periods": periods, "truth": truth.tolist()}
    for mode in MODES:
        out[mode] = _fit(cal_log, kind, periods, mode, ANDERSON_MEMORY)
    out["plain"] = _fit(cal_log, kind, periods, "no", 0)
    out["true_periods"] = {mode: _fit(cal_log, kind, _true_periods(b), mode, ANDERSON_MEMORY) for mode in ("no", "auto")}
    return out


def _z(entry: dict[str, Any], truth: list[float]) -> np.ndarray:
    return (np.array(entry["values"]) - np.array(truth)) / np.array(entry["se"])


def report(kind: str, rigs: list[dict[str, Any]]) -> list[str]:
    lines = [f"\n## {kind} twin ({len(rigs)} rigs)\n"]
    for label, key in (("Anderson-accelerated (package)", "no"), ("plain iteration (ANDERSON_MEMORY 0)", "plain")):
        ok = [r[key] for r in rigs if "error" not in r[key]]
        passes = [n for e in ok for n in e["passes"]]
        capped = sum(n >= gain_error.ENCODER_ITERATIONS for n in passes)
        refused = len(rigs) - len(ok)
        lines.append(f"* row location, {label}: {len(passes)} location rounds, passes median "
                     f"{statistics.median(passes) if passes else '-'} worst {max(passes) if passes else '-'}; "
                     f"rounds at the cap of {gain_error.ENCODER_ITERATIONS} passes {capped}, dropped "
                     f"{sum(e['dropped'] for e in ok)}, fits refused (SolverError) {refused}")
    for mode in MODES:
        ok = [r for r in rigs if "error" not in r[mode]]
        z = np.array([_z(r[mode], r["truth"]) for r in ok])
        within = np.mean(np.abs(z) <= 2.0, axis=0)
        misses = [f"{r['seed']}:{n} {v:+.2f}" for r, zr in zip(ok, z, strict=True) for n, v in zip(NAMES, zr, strict=True)
                  if abs(v) > 2.0]
        lines.append(f"* fit_offset={mode}: within 2 sigma " + ", ".join(f"{n} {w:.0%}" for n, w in zip(NAMES, within))
                     + "; median |z| " + ", ".join(f"{v:.2f}" for v in np.median(np.abs(z), axis=0))
                     + f"; misses (seed:parameter z) {', '.join(misses) or 'none'}")
    auto = [r["auto"] for r in rigs if "error" not in r["auto"]]
    zs = [abs(e["offset_z"]) for e in auto]
    lines.append(f"* auto: offset fitted on {sum(e['offset_fitted'] for e in auto)} of {len(auto)} rigs; |z| of d "
                 f"median {statistics.median(zs):.2f}, range {min(zs):.2f}-{max(zs):.2f} (threshold 2.58, level 1 %)")
    missing = [r["seed"] for r in rigs if not any(abs(p - 0.25e-3) < 0.01e-3 for p in r["periods"])]
    lines.append(f"* rigs whose periods hold no 0.25 mm line: {len(missing)} of {len(rigs)} (seeds {missing})")
    for mode in ("no", "auto"):
        ok = [r for r in rigs if "error" not in r["true_periods"][mode]]
        z = np.array([_z(r["true_periods"][mode], r["truth"]) for r in ok])
        misses = [f"{r['seed']}:{n} {v:+.2f}" for r, zr in zip(ok, z, strict=True) for n, v in zip(NAMES, zr, strict=True)
                  if abs(v) > 2.0]
        lines.append(f"* informational, the twin's true periods, fit_offset={mode}: within 2 sigma "
                     + ", ".join(f"{n} {w:.0%}" for n, w in zip(NAMES, np.mean(np.abs(z) <= 2.0, axis=0)))
                     + f"; misses {', '.join(misses) or 'none'}")
    return lines


ANDERSON_MEMORY = gain_error.ANDERSON_MEMORY


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    tasks = [(kind, s) for kind in ("default", "stress") for s in range(args.seeds)]
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = pool.map(rig, tasks, chunksize=1)
    out = ["# calibration convergence and 2-sigma figures (issue 7 section 1)"]
    for kind in ("default", "stress"):
        out.extend(report(kind, [r for (k, _), r in zip(tasks, results, strict=True) if k == kind]))
    out.append(f"\n(total {time.perf_counter() - t0:.0f} s)")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
