"""The grasp controller closing fast: false objects on disks it never touches, detection on disks it does.

Run::

    nice -n 10 python benchmarks/grasp_false_contact.py                 # 20 seeds, 2-10 mm/s, ~6 min
    nice -n 10 python benchmarks/grasp_false_contact.py --seeds 5 --speeds-mm-s 5 10

User report F1: with nothing between the fingers, ``sensgrip grasp --twin --speed-mm-s 5`` (and
``sensgrip serve`` at rSP >= 200, every Robotiq client's default speed) reported an 84 mm object.
Each run is :func:`sensgrip.online.controller.run_grasp` on :class:`sensgrip.twin.stepper.StepTwin`
at 2 N, calibrated on its own seed's Experiment 1 as ``sensgrip grasp --twin`` does, at each
closing speed.  The twin's truth (benchmarks only, ``Log.ground_truth``) says whether a finger
touched: any of the four true contact forces positive on any sample.

Rows per speed:

* **untouched**: the 70 and 80 mm disks on every seed where no finger touched them (the nylon
  gripper's smallest graspable disk is 76.8 mm, at the end of its 10 mm stroke, which the 1.4 A
  current limit does not reach: an 80 mm disk is touched on some seeds, those are left out and
  counted); **false** = the report says ``detected`` (target 0); **retracted** = grasps whose
  confirmed onset the contact check took back (``GraspReport.retracted``);
* **touched**: the 86, 90 and 94 mm disks; **detected** (target all), the diameter error in units
  of its 1-sigma (median |z| and the worst), and how many of them had an onset retracted first.

Every seed and speed is counted; no figure comes from a subset.

Measured 2026-12-17, stop 25 (20 seeds, 2 N, loaded machine, 1147 s; the command above): false
objects 0 / 40 at each of 2, 4, 5, 7, 10 mm/s (0, 22, 34, 40, 40 of the 40 retracted); touched
disks detected 60 / 60 at each speed, median |z| 1.12 / 0.38 / 0.17 / 0.14 / 0.37, worst z -2.50 /
-2.83 / -2.73 / -2.15 / -2.61, 0 / 15 / 13 / 8 / 20 of them with an onset retracted first.  The
7 mm/s grasp an earlier run of this script found 10.6 sigma off is gone (fixed by a later change: not
traced to one).  Before the contact check (user report F1, 8 seeds at 4-10 mm/s on 70 mm): a false
object on nearly every grasp.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.levels import design_contact_levels
from sensgrip.experiments import Calibration, run
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: disks the fingers do not reach (70) or reach only on some seeds at the current limit (80) [mm]
UNTOUCHED_MM = (70.0, 80.0)
#: disks in the graspable range [mm]
TOUCHED_MM = (86.0, 90.0, 94.0)
#: the true contact forces (any positive: a finger touched)
CONTACT_CHANNELS = ("true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n", "true_f_distal_l_n")


def grasp_once(backend: TwinBackend, calibration, gripper: GripperModel, levels, diameter: float, speed: float,
               seed: int, force: float) -> dict:
    """One closed-loop grasp; what it reported against the twin's truth."""
    settings = GraspSettings(force=force, speed=speed)
    plant = StepTwin(backend.config, diameter, seed=seed, initial_current=settings.open_current)
    report = run_grasp(plant, Monitor(grasp_monitor_config(calibration, gripper, levels=levels)), settings)
    log = plant.log()
    touched = any(bool(np.any(log.ground_truth(name) > 0.0)) for name in CONTACT_CHANNELS)
    truth = log.ground_truth_metadata()["disk"]["effective_diameter_m"]
    z = None
    if report.diameter is not None and report.diameter_sigma:
        z = (report.diameter - truth) / report.diameter_sigma
    return {"touched": touched, "detected": report.detected, "z": z,
            "retracted": len(getattr(report, "retracted", ())), "onset_x": report.onset_x}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--speeds-mm-s", type=float, nargs="+", default=[2.0, 4.0, 5.0, 7.0, 10.0])
    ap.add_argument("--force-n", type=float, default=2.0)
    args = ap.parse_args(argv)
    backend = TwinBackend(design="nylon")
    gripper = GripperModel(backend.config.design)
    levels = design_contact_levels(gripper).pair  # once: the model solves take ~0.1 s
    t0 = time.perf_counter()
    rows: dict[tuple[float, float], list[dict]] = {}
    for seed in range(args.seeds):
        cal = calibrate_log(run(Calibration(), backend, seed=seed))
        for v in args.speeds_mm_s:
            for d in UNTOUCHED_MM + TOUCHED_MM:
                r = grasp_once(backend, cal, gripper, levels, d * MM, v * MM, seed, args.force_n)
                r["seed"] = seed
                rows.setdefault((v, d), []).append(r)
    print(f"grasp controller, {args.seeds} seeds, {args.force_n:g} N, nylon ({time.perf_counter() - t0:.0f} s)")
    print(f"{'speed':>9} | {'untouched 70/80 mm: false / runs (retracted; 80 mm touched, left out)':<62} | "
          f"touched 86/90/94 mm: detected / runs, median |z|, worst z (retracted first)")
    for v in args.speeds_mm_s:
        free = [r for d in UNTOUCHED_MM for r in rows[(v, d)] if not r["touched"]]
        grazed = sum(r["touched"] for d in UNTOUCHED_MM for r in rows[(v, d)])
        false = [r for r in free if r["detected"]]
        real = [r for d in TOUCHED_MM for r in rows[(v, d)]]
        found = [r for r in real if r["detected"]]
        zs = [r["z"] for r in found if r["z"] is not None]
        worst = max(zs, key=abs) if zs else float("nan")
        med = statistics.median(abs(z) for z in zs) if zs else float("nan")
        print(f"{v:6.1f} mm/s | {len(false):3d} / {len(free):3d} ({sum(r['retracted'] > 0 for r in free)} retracted; "
              f"{grazed} touched){'':<26} | {len(found):3d} / {len(real):3d}, {med:.2f}, {worst:+.2f} "
              f"({sum(r['retracted'] > 0 for r in real)})")
        for r in false:
            print(f"             false object: seed {r['seed']}, onset X = {r['onset_x'] / MM:.3f} mm")
        for r in real:
            if not r["detected"]:
                print(f"             missed: seed {r['seed']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
