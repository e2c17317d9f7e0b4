"""Cost per sample of the streaming monitor, and its memory over a one-hour 1 kHz stream.

Run::

    python benchmarks/monitor_speed.py                 # 9 timed passes, 1-hour memory stream
    python benchmarks/monitor_speed.py --hours 0.1     # a shorter memory stream

The stream is an Experiment-2 log of the twin (92 mm disk, 2 periods of the 0.3 rad/s sine,
seed 3; it starts and ends at the bias current, so repeating it gives a continuous stream) fed
sample by sample to :class:`sensgrip.online.Monitor` with the design (every period's clamping
pass is searched and confirmed, so the offline detector's window calls are in the figures).

Prints

1. CPU time per sample (``time.process_time`` over one pass of the log; the code is single
   threaded and the machine is shared, so min and median of ``--runs`` passes);
2. the distribution of single ``update`` calls (``perf_counter_ns`` around each call: median,
   99th percentile), the calls that confirmed an onset (they run the offline detector on the
   window) and the largest other call;
3. the memory: ``tracemalloc``'s traced size at each quarter of a ``--hours`` stream (3.6e6
   samples for 1 h) and the peak.  The event history (``MonitorConfig.history`` = 256 events)
   fills during the first half of the hour (6 events a period of the log), so the growth that
   counts is the last quarter's: the ring buffers are allocated at construction.
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.experiments import Calibration, Grasp, run
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor, MonitorConfig
from sensgrip.units import MM


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="timed passes over the log")
    parser.add_argument("--hours", type=float, default=1.0, help="length of the memory stream [h]")
    args = parser.parse_args(argv)
    backend = TwinBackend()
    calibration = calibrate_log(run(Calibration(), backend, seed=3))
    log = run(Grasp(diameter=92.0 * MM, periods=2.0), backend, seed=3)
    t = log.time.tolist()
    i = log.channel("i_vcm_a").tolist()
    x = log.channel("x_act_m").tolist()
    n = len(t)
    period = n / 1000.0
    config = MonitorConfig(calibration, gripper=GripperModel(load_design("nylon")), starts_open=False)

    # 1. CPU time per sample, one pass of the log per run
    per_sample = []
    contacts = 0
    for _ in range(args.runs):
        monitor = Monitor(config)
        update = monitor.update
        t0 = time.process_time()
        for a, b, c in zip(t, i, x):
            update(a, b, c)
        per_sample.append((time.process_time() - t0) / n * 1e6)
        contacts = sum(e.kind.value == "half_contact" for e in monitor.events)

    # 2. single calls
    monitor = Monitor(config)
    update = monitor.update
    clock = time.perf_counter_ns
    calls = np.empty(n)
    onset_calls = []
    for k, (a, b, c) in enumerate(zip(t, i, x)):
        c0 = clock()
        events = update(a, b, c)
        calls[k] = clock() - c0
        if any(e.kind.value in ("half_contact", "full_contact") for e in events):
            onset_calls.append(k)
    calls /= 1e3
    quiet = np.delete(calls, onset_calls)

    # 3. memory over a long stream (the log repeated, time running on)
    total = int(round(args.hours * 3600.0 * 1000.0))
    monitor = Monitor(config)
    update = monitor.update
    tracemalloc.start()
    marks = {total * q // 4: 0 for q in (1, 2, 3)}
    k = 0
    rep = 0
    while k < total:
        offset = rep * period
        for a, b, c in zip(t, i, x):
            if k >= total:
                break
            update(a + offset, b, c)
            k += 1
            if k in marks:
                marks[k] = tracemalloc.get_traced_memory()[0]
        rep += 1
    end, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    kinds = {}
    for e in monitor.events:
        kinds[e.kind.value] = kinds.get(e.kind.value, 0) + 1

    print(f"log: {n} samples at 1 kHz (92 mm, 2 periods, seed 3); {contacts} half-contact onset(s) per pass")
    print(f"CPU time per sample over {args.runs} passes: min {min(per_sample):.2f} us, "
          f"median {statistics.median(per_sample):.2f} us")
    print(f"single update calls: median {np.median(calls):.2f} us, p99 {np.percentile(calls, 99):.2f} us; "
          f"the calls that confirmed an onset {', '.join(f'{calls[k]:.0f}' for k in onset_calls)} us; the largest "
          f"other call {quiet.max():.0f} us (failed confirmations, turns, and the shared machine's scheduling)")
    quarters = ", ".join(f"{v / 1024:.1f}" for v in marks.values())
    last_quarter = end - marks[total * 3 // 4]
    print(f"memory stream: {total} samples ({total / 3.6e6:.3g} h), traced at 1/4, 1/2, 3/4: {quarters} KiB, "
          f"at the end {end / 1024:.1f} KiB; growth over the last quarter {last_quarter} B; peak {peak / 1024:.1f} KiB; "
          f"last {len(monitor.events)} events held: {kinds}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
