"""First touches against the encoder's periodic error: fixed and random phases, disks beyond 88-94 mm (issue 7 §3).

Run::

    python benchmarks/onset_encoder_phase.py                          # 20 rigs per twin, seeds 0-19 (~4 min, 2 cores)
    python benchmarks/onset_encoder_phase.py --first-seed 20
    python benchmarks/onset_encoder_phase.py --angular-frequency 0.1  # a slower grasp (II.G2's is 0.3 rad/s)

The encoder's position-periodic error bends the kink of F^(X) at a touch: the reading maps the force curve
by ``-k e(X)`` (k the drive stiffness, which jumps at the touch) and F^ carries its own response to e
(eq 19's ``-K e``, less the stage-dynamics term's reading of e as motion, which depends on the speed).
How far the kink moves depends on the error's phase where the touch lies, and the twins hold fixed
phases: the default twin the same phases on every rig, the stress twin another fixed set.  So the onset
figure of ``benchmarks/estimation_figures.py`` samples two phase sets, not the phase.  Three twins here:

* ``default``: the default twin (phases 0);
* ``stress``: issue 7's stress twin (doubled encoder noise, other phases, the shunt current sensor);
* ``random phases``: the default twin with the encoder's four phases drawn per rig (uniform, from the
  seed): the error's phase at a touch is then a draw, as on rigs whose scales were mounted anywhere.

Each rig is calibrated as ``benchmarks/estimation_figures.py`` does and grasps 85, 88, 90, 92 and 94 mm
disks (1.5 periods).  ``sensgrip.estimation.analyze`` reads each log (no design); its clamping and
releasing half-contact onsets (each path's first touch) are scored against the twin's true X at the
first true touch.  Printed per twin, disk and path: the median signed error, the median and worst
|error| [um], and the share within the stated 2 sigma.  It measures ``analyze`` as it stands (each path's
first touch moved onto the reading less its fitted error, sensgrip.estimation.reading_error); run with
``PYTHONPATH`` at an older tree's ``src`` for the touches as located on the reading (stop 34's comparison).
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
import estimation_figures as ef  # noqa: E402  (the benchmark's rigs, calibration and truth)

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

DISKS_MM = (85.0, 88.0, 90.0, 92.0, 94.0)
TWINS = ("default", "stress", "random phases")
PATHS = (Path.CLAMPING, Path.RELEASING)
UM = 1e-6


def backend(twin: str, seed: int) -> TwinBackend:
    """The twin of a rig; ``random phases`` draws the encoder's phases from the seed."""
    if twin != "random phases":
        return ef.backend_for(twin)
    enc = TwinBackend().config.encoder
    draw = np.random.default_rng([seed, 7]).uniform(0.0, 2.0 * np.pi, len(enc.periodic_phases))
    return TwinBackend(encoder=dataclasses.replace(enc, periodic_phases=tuple(float(v) for v in draw)))


def rig(args: tuple[str, int, float]) -> list[tuple[str, float, str, float, float]]:
    """(twin, disk [mm], path, error [m], stated 1-sigma [m]) per half-contact onset of one rig."""
    twin, seed, w = args
    b = backend(twin, seed)
    cal = ef.calibrate_rig("stress" if twin == "stress" else "default", b, seed)
    out = []
    for d in DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=ef.PERIODS, angular_frequency=w), b, seed=seed)
        res = analyze(log, cal)
        truth = ef._true_onsets(log, label_paths(log.channel("x_act_m")))
        for path in PATHS:
            got, x_true = res.pose.onset(Pose.HALF_CONTACT, path), truth[(Pose.HALF_CONTACT, path)]
            if got is not None and x_true is not None:
                out.append((twin, d, path.value, got.x - x_true, got.uncertainty))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs per twin (default 20)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--angular-frequency", type=float, default=0.3,
                    help="the grasp's current frequency [rad/s] (default 0.3, II.G2)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0 or not args.angular_frequency > 0.0:
        ap.error(f"--seeds must be >= 1, --first-seed >= 0 and --angular-frequency > 0, got {args.seeds}, "
                 f"{args.first_seed} and {args.angular_frequency}")
    t0 = time.perf_counter()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    tasks = [(twin, s, args.angular_frequency) for twin in TWINS for s in seeds]
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = [r for rs in pool.map(rig, tasks, chunksize=1) for r in rs]
    print(f"# first touches (half-contact onsets of analyze), seeds {seeds.start}-{seeds.stop - 1}, "
          f"{args.angular_frequency:g} rad/s: error against the twin's true X at the first true touch [um]")
    print("| twin | disk | path | n | median | median abs (worst) | within 2 sigma |")
    print("|---|---|---|---|---|---|---|")
    for twin in TWINS:
        for d in (*DISKS_MM, None):
            for path in PATHS:
                sel = [r for r in rows if r[0] == twin and r[2] == path.value and (d is None or r[1] == d)]
                if not sel:
                    continue
                e, s = np.array([r[3] for r in sel]), np.array([r[4] for r in sel])
                label = "all" if d is None else f"{d:g} mm"
                abs_e = np.abs(e)
                print(f"| {twin} | {label} | {path.value} | {len(sel)} | {np.median(e) / UM:+.1f} | "
                      f"{np.median(abs_e) / UM:.1f} ({np.max(abs_e) / UM:.1f}) | {np.mean(abs_e <= 2 * s):.0%} |")
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
