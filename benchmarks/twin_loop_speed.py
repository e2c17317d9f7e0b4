"""Speed of the twin's integration loop on one Experiment-2 grasp period (92 mm disk, 1 kHz).

Run::

    python benchmarks/twin_loop_speed.py            # median of 9 runs each
    python benchmarks/twin_loop_speed.py --runs 25  # steadier on a loaded machine

Prints the medians (and minima) of the process's CPU time (``time.process_time``: the code is
single-threaded, and CPU time is steadier than wall time on a machine shared with other jobs):

1. ``run(Grasp(92 mm), TwinBackend())`` with a fresh backend per run: the public path
   (load table, loop, sensors, log; the fingers come from
   :func:`~sensgrip.twin.simulate.prepare_fingers`'s cache, the design having been prepared by
   the warm-up), and the same with that cache emptied before each run: the first run on a
   design in a process, as ``sensgrip twin grasp`` does it (plus the fingers); and one
   backend reused on one seed (its table cached, as ``benchmarks/run.py``'s reused row);
2. :func:`sensgrip.twin.simulate.simulate` with the fingers and the load table cached (set-up,
   loop, sensors, ground truth);
3. the loop alone, :func:`sensgrip.twin.integrate.integrate` with the arguments ``simulate``
   passes it, and the time per substep.

The loop is a composition of the devices' unchecked kernels (issue 6); this script is how its
speed was compared before and after that change.  Timings depend on the machine and its load:
compare numbers taken on the same machine at the same time.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time
from typing import Any

from sensgrip.backends.twin import TwinBackend
from sensgrip.experiments import Grasp, run
from sensgrip.units import MM

# the package re-exports the function simulate under the module's name: fetch the module itself
simulate_module = importlib.import_module("sensgrip.twin.simulate")
integrate_module = importlib.import_module("sensgrip.twin.integrate")


def _median_min(times: list[float]) -> str:
    return f"{statistics.median(times):.4f} s (min {min(times):.4f} s)"


def capture_loop_arguments(profile: Any, backend: TwinBackend, load: Any) -> tuple[tuple, dict]:
    """The arguments simulate() passes to the loop for this profile (one call with a spy)."""
    captured: dict[str, Any] = {}
    original = simulate_module.integrate

    def spy(*args: Any, **kwargs: Any) -> Any:
        captured["args"], captured["kwargs"] = args, kwargs
        return original(*args, **kwargs)

    simulate_module.integrate = spy
    try:
        simulate_module.simulate(profile, backend.config, seed=0, fingers=backend.fingers, load=load)
    finally:
        simulate_module.integrate = original
    return captured["args"], captured["kwargs"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="timed runs per figure (median reported)")
    args = parser.parse_args(argv)
    grasp = Grasp(diameter=92.0 * MM)
    run(grasp, TwinBackend(), seed=0)  # warm-up: imports and first-call costs are start-up, not the run

    full, first = [], []
    for r in range(args.runs):  # interleaved, so both see the same load
        t0 = time.process_time()
        run(grasp, TwinBackend(), seed=r)
        full.append(time.process_time() - t0)
        simulate_module._fingers_cache.clear()
        t0 = time.process_time()
        run(grasp, TwinBackend(), seed=r)
        first.append(time.process_time() - t0)

    backend = TwinBackend()
    run(grasp, backend, seed=1)  # tabulates this seed's disk once
    reused = []
    for _ in range(args.runs):
        t0 = time.process_time()
        run(grasp, backend, seed=1)
        reused.append(time.process_time() - t0)
    profile = grasp.profile()
    load = backend.load_for(simulate_module.twin_disk(profile, backend.config, 0))
    cached = []
    for _ in range(args.runs):
        t0 = time.process_time()
        simulate_module.simulate(profile, backend.config, seed=0, fingers=backend.fingers, load=load)
        cached.append(time.process_time() - t0)

    loop_args, loop_kwargs = capture_loop_arguments(profile, backend, load)
    loop = []
    for _ in range(args.runs):
        t0 = time.process_time()
        integrate_module.integrate(*loop_args, **loop_kwargs)
        loop.append(time.process_time() - t0)
    n_sub = loop_args[6]
    substeps = (profile.n_samples - 1) * n_sub

    print(f"Experiment-2 period: {profile.n_samples} samples at {profile.rate_hz:g} Hz, {n_sub} substep(s) per sample")
    duration = profile.n_samples / profile.rate_hz
    print(f"run(Grasp, TwinBackend()), fresh backend : {_median_min(full)}, "
          f"{duration / statistics.median(full):.0f}x real time (median)")
    print(f"  the same, fingers cache emptied        : {_median_min(first)}, "
          f"{duration / statistics.median(first):.0f}x real time (median)")
    print(f"run(Grasp, backend), reused, one seed    : {_median_min(reused)}, "
          f"{duration / statistics.median(reused):.0f}x real time (median)")
    print(f"simulate(), fingers and load cached      : {_median_min(cached)}")
    print(f"integration loop alone                   : {_median_min(loop)}, "
          f"{statistics.median(loop) / substeps * 1e6:.2f} us per substep")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
