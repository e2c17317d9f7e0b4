"""Calibration from a raw Experiment 1 log (every sample, as a lab logger records it) against the twin's truth.

A lab walkthrough's Simulink log of Experiment 1 held every sample of every dwell; ``calibrate`` ran out
of memory (kriging) or fitted the transients as statics (K 12 % low at 93 sigma).  ``calibrate_log`` now
finds the steps and reduces them to settled rows itself (sensgrip.estimation.calibration.settled_means,
the average the twin's own rows use).  Each seed is a rig (default twin, commanded current; and the
shunt-sensor twin, measured current only, whose steps are found by change detection) logged raw at 500
Hz and 1 kHz with no metadata; scored: a, b, c, K within 2 stated sigma of the twin's own (VCM force
constant, guide stiffness: ``estimation_figures.truth_of``), beside the same rig's settled-row log.  The
recipe is the shortest one (no ``--encoder-periods-from``): its a and b miss the truth alike on both
kinds of log (the encoder's periodic error read as a slope; README, Force); what is measured here is
that the raw log calibrates as its settled rows do.
Run::

    python benchmarks/calibration_raw_log.py              # 20 seeds
    python benchmarks/calibration_raw_log.py --seeds 4
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402
from estimation_figures import truth_of  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log  # noqa: E402
from sensgrip.experiments import Calibration, run  # noqa: E402
from sensgrip.io.log import Log  # noqa: E402

NAMES = ("a", "b", "c", "k")
CASES = (("perfect", "i_cmd_a", 500.0), ("perfect", "i_cmd_a", 1000.0), ("shunt", "i_vcm_a", 1000.0))


def _lab(log: Log, current: str) -> Log:
    """The channels a lab log holds, no metadata (no 'rows' mark, no truth)."""
    return Log(log.time, {n: log.channel(n) for n in (current, "x_act_m", "load_mass_kg")}, {}, {})


def seed_rows(seed: int) -> list[tuple[str, str, list[float], list[float], int]]:
    """(case, log kind, |z| of a, b, c, K against the truth, rows fitted) per case and kind."""
    out = []
    for sensor, current, rate in CASES:
        backend = TwinBackend(current_sensor=sensor)
        protocol = Calibration(rate_hz=rate)
        raw = Log.concat([backend.execute(p, seed=seed) for p in protocol.profiles()], metadata={})
        rows = run(protocol, backend, seed=seed)
        truth = truth_of(backend)
        case = f"{sensor} sensor, {current}, {rate:g} Hz"
        for kind, log, noise in (("raw samples", _lab(raw, current), None),
                                 ("settled rows", _lab(rows, current), _lab(raw, current) if sensor == "shunt" else None)):
            cal = calibrate_log(log, noise_from=noise)
            sd = np.sqrt(np.diag(cal.covariance))
            se = dict(zip(cal.parameter_names, sd))
            z = [abs(getattr(cal.params, n) - t) / se[n] for n, t in zip(NAMES, truth)]
            out.append((case, kind, z, [getattr(cal.params, n) for n in NAMES], cal.n_samples))
    return out


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"calibration against the twin's a, b, c, K, {args.seeds} rigs: share within 2 sigma; median (worst) |z|; "
          "K median [N/m]")
    print("| case | log | rows | a | b | c | K | K [N/m] |")
    print("|---|---|---|---|---|---|---|---|")
    for case in dict.fromkeys(r[0] for r in rows):
        for kind in ("raw samples", "settled rows"):
            sel = [r for r in rows if r[0] == case and r[1] == kind]
            z = np.array([r[2] for r in sel])
            cells = [f"{np.mean(z[:, j] <= 2):.0%}; {np.median(z[:, j]):.2f} ({z[:, j].max():.2f})" for j in range(4)]
            print(f"| {case} | {kind} | {statistics.median(r[4] for r in sel):.0f} | {' | '.join(cells)} | "
                  f"{statistics.median(r[3][3] for r in sel):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
