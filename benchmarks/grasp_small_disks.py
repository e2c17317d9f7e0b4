"""The grasp controller's diameter on small disks, against the twin's effective diameter (user walkthrough).

On 85-86 mm the nylon gripper's first touch lies 2 mm before the closed end of the stroke and its kink is
weak; the monitor's level crossing can be the second finger's touch, ~1 mm later, which the breakpoint
refinement cannot always locate.  Such an onset's 1-sigma is widened to half the window searched
(sensgrip.online.confirmation).  Each seed is a rig calibrated on its own Experiment 1 (no stage dynamics,
the README's shortest recipe) closing on 85, 86, 88 and 92 mm disks at 2 N, 2 mm/s.  Run::

    python benchmarks/grasp_small_disks.py              # 20 seeds
    python benchmarks/grasp_small_disks.py --seeds 5

Prints per disk: |error| median and worst, the share within 2 and 3 stated sigma, and how many onsets were
widened.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
from typing import Any

from sensgrip.backends.twin import TwinBackend
from sensgrip.design import load_design
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.experiments import Calibration, run
from sensgrip.mechanics import GripperModel
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.online.events import EventKind
from sensgrip.online.monitor import Monitor
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

DISKS_MM = (85.0, 86.0, 88.0, 92.0)


def seed_rows(seed: int) -> list[tuple[float, float | None, float | None, bool]]:
    """(disk [mm], error [m] or None, stated sigma [m] or None, widened) per disk of one rig."""
    design = load_design("nylon")
    gripper = GripperModel(design)
    cal = calibrate_log(run(Calibration(), TwinBackend(), seed=seed))
    rows = []
    for d in DISKS_MM:
        twin = StepTwin(TwinConfig(design), d * MM, seed=seed, initial_current=-0.5)
        monitor = Monitor(grasp_monitor_config(cal, gripper))
        report = run_grasp(twin, monitor, GraspSettings(force=2.0))
        eff = float(twin.log().ground_truth_metadata()["disk"]["effective_diameter_m"])
        widened = any(e.kind == EventKind.REFINE_SKIPPED and "widened" in e.detail for e in monitor.events)
        err = None if report.diameter is None else report.diameter - eff
        rows.append((d, err, report.diameter_sigma, widened))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows: list[Any] = [r for rs in pool.map(seed_rows, range(args.seeds)) for r in rs]
    print(f"grasp controller, nylon, 2 N at 2 mm/s, {args.seeds} rigs (calibration without stage dynamics)")
    print("| disk | n | \\|error\\| median (worst) [mm] | within 2 sigma | within 3 sigma | onsets widened |")
    print("|---|---|---|---|---|---|")
    for d in DISKS_MM:
        got = [(e, s, w) for dd, e, s, w in rows if dd == d and e is not None and s]
        if not got:
            print(f"| {d:g} mm | 0 | - | - | - | - |")
            continue
        errs = [abs(e) / MM for e, _, _ in got]
        in2 = statistics.mean(abs(e) <= 2 * s for e, s, _ in got)
        in3 = statistics.mean(abs(e) <= 3 * s for e, s, _ in got)
        print(f"| {d:g} mm | {len(got)} | {statistics.median(errs):.3f} ({max(errs):.3f}) | {in2:.0%} | {in3:.0%} | "
              f"{sum(w for _, _, w in got)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
