"""CPU and wall time of one whole analysis of the 1e7-sample throughput log (issue 7's throughput figure).

``estimation_figures.py`` times the analysis in wall seconds in a subprocess; on a shared or
noisy machine wall time swings by a third from run to run, so this script also reports the
process's CPU time, and two source trees are compared by interleaving runs of each::

    for r in 1 2 3; do for tree in OLD NEW; do
        PYTHONPATH=$tree/src python benchmarks/throughput_cpu.py; done; done

Measured 2026-12-17 (stop 25, 2-core machine, load ~1): this stop's tree 9.25 / 10.99 / 10.02 s CPU
(median 10.0 s, ~1.0e6 samples/s), stop 24's (07f334b) 13.53 / 13.37 / 12.13 s, interleaved.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from analyze_profile import throughput_log  # noqa: E402

import sensgrip  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.io.log import Log  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=float, default=1e7, help="log length (default 1e7)")
    args = ap.parse_args(argv)
    cal, t, i, x = throughput_log(int(args.samples))
    log = Log(t, {"i_vcm_a": i, "x_act_m": x})
    del t, i, x
    c0, w0 = time.process_time(), time.perf_counter()
    analyze(log, cal)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    print(f"{Path(sensgrip.__file__).parents[1]}: {log.n_samples:.3g} samples, CPU {cpu:.2f} s "
          f"({log.n_samples / cpu:.3g} samples/s), wall {wall:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
