"""The streaming monitor's diameter by a size model on both fingers' touches, in closed-loop grasps.

A size model fitted with ``--predictor finger-mean`` reads the mean of the two fingers' proximal
touches, which cancels the disk's lateral placement.  Offline, ``analyze`` finds both touches on the
clamping path.  The monitor confirms the first touch while the second finger is still ~0.8 mm of
travel away, so at that moment it can only read the first touch plus half the calibration disks'
finger lag (the lag line), whose scatter (the placement) is in its sigma.  Since this benchmark, the
monitor looks for the second touch on the clamping branch in its ring each time the diameter is asked
for (:meth:`sensgrip.online.monitor.Monitor.diameter`), and the grasp controller asks again at the
hold's end (:func:`sensgrip.online.controller.run_grasp`), as the Robotiq emulator does with its
contact forces.

Per seed a rig is calibrated as ``estimation_figures.py`` calibrates it (``calibrate_rig``).  The size
model is the one ``size_extrapolation.py`` fits: the model's curve (``basis="model"``,
``predictor="finger_mean"``) on the 90-94 mm disks (thesis Fig. 15) of the first ``--fit-seeds`` rigs,
read offline from 1.5-period Experiment-2 logs.  Every rig then runs :func:`run_grasp` (2 N, 2 mm/s,
from -0.5 A) on a :class:`~sensgrip.twin.stepper.StepTwin` for each disk, with a monitor that holds the
size model.  Scored against the twin's effective diameter (the disk as made, its truth), per disk
group (inside the calibration disks; 88 and 95 mm, outside them):

* **lag line**: what the monitor reported before (the first touch through the lag line: the same
  function on the report's confirmed onset);
* **monitor**: the report's diameter now (both touches where the second was seen at the hold's end);
* **offline**: ``analyze`` of the same closed-loop log with the same size model (the reference).

Columns: grasps, |error| median (worst), the share within the stated 2 sigma, and for the monitor
how many grasps read both touches.

Run::

    python benchmarks/monitor_size_model.py                    # seeds 0-19 (~6 min on 2 cores)
    python benchmarks/monitor_size_model.py --first-seed 20
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing as mp
import os
import statistics
import sys
from pathlib import Path as FilePath
from typing import Any

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402

from sensgrip.design import load_design  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.size import SizeModel, diameter_from_regression, fit_size_model  # noqa: E402
from sensgrip.estimation.size import regression_touches  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp  # noqa: E402
from sensgrip.online.monitor import Monitor  # noqa: E402
from sensgrip.twin.simulate import TwinConfig  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the closed-loop grasps' disks [mm]: the calibration disks and two outside them (not 85 mm: there the
#: regression extrapolates by 2.6 mm, benchmarks/size_extrapolation.py, whatever reads it)
DISKS_MM = (88.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0)
#: the controller's grasp (benchmarks/grasp_controller.py's): 2 N at its default 2 mm/s
SETTINGS = GraspSettings(force=2.0)

_MODEL: SizeModel | None = None  # the fitted size model, set before the grasp pool forks


def _grasp_log(cal: Any, gripper: GripperModel, seed: int, diameter: float, size_model: SizeModel | None = None
               ) -> tuple[Any, Any]:
    """One closed-loop grasp of the seed's rig on a disk [m]: its report and its log."""
    twin = StepTwin(TwinConfig(load_design("nylon")), diameter, seed=seed, initial_current=-0.5)
    report = run_grasp(twin, Monitor(grasp_monitor_config(cal, gripper, size_model=size_model)), SETTINGS)
    return report, twin.log()


def calibration_touches(seed: int, fit_on: str) -> list[dict[str, Any]]:
    """The seed's 90-94 mm logs read offline (closed-loop grasps, or 1.5-period Experiment-2 logs with
    ``fit_on="experiment2"``): first and second touch, effective diameter."""
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed)
    gripper = GripperModel(load_design("nylon"))
    rows = []
    for d in ef.SIZE_CAL_DISKS_MM:
        if fit_on == "experiment2":
            log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        else:
            log = _grasp_log(cal, gripper, seed, d * MM)[1]
        first, second = regression_touches(analyze(log, cal, design=gripper).pose)
        rows.append({"first": first, "second": second,
                     "effective": float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])})
    return rows


def grasps(seed: int) -> list[dict[str, Any]]:
    """The seed's closed-loop grasps with the size model in the monitor, one row per disk."""
    assert _MODEL is not None
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed)
    gripper = GripperModel(load_design("nylon"))
    rows = []
    for d in DISKS_MM:
        report, log = _grasp_log(cal, gripper, seed, d * MM, _MODEL)
        row: dict[str, Any] = {"seed": seed, "disk": d, "detected": report.detected,
                               "effective": float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])}
        if report.detected and report.diameter is not None:
            line = diameter_from_regression(report.onset_x, report.onset_sigma, _MODEL)
            row["line"] = (line.diameter, line.uncertainty)
            row["monitor"] = (report.diameter, report.diameter_sigma)
            # the monitor read both touches when its reading is not the lag line's (the same first touch)
            row["both"] = abs(report.diameter - line.diameter) > 1e-12
        off = analyze(log, cal, size_model=_MODEL).diameter
        if off is not None and off.diameter is not None:
            row["offline"] = (off.diameter, off.uncertainty)
        rows.append(row)
    return rows


def _summary(rows: list[dict[str, Any]], key: str) -> str:
    got = [r for r in rows if key in r]
    if not got:
        return "- | - | -"
    signed = [r[key][0] - r["effective"] for r in got]
    err = [abs(e) for e in signed]
    cover = statistics.mean(e <= 2.0 * r[key][1] for e, r in zip(err, got, strict=True))
    return (f"{len(got)} | {statistics.median(signed) / MM:+.4f} mm | {statistics.median(err) / MM:.4f} "
            f"({max(err) / MM:.4f}) mm | {cover:.0%}")


def main(argv: list[str] | None = None) -> int:
    global _MODEL
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--first-seed", type=int, default=0, help="first rig's seed (default 0; 20: other rigs)")
    ap.add_argument("--fit-seeds", type=int, default=5, help="rigs whose 90-94 mm disks the size model is fitted on")
    ap.add_argument("--fit-on", choices=("grasp", "experiment2"), default="grasp",
                    help="the calibration logs: closed-loop grasps as read (default), or Experiment 2 (0.3 rad/s sine)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0 or not 1 <= args.fit_seeds <= args.seeds:
        ap.error("--seeds and --fit-seeds must be >= 1 (fit-seeds <= seeds), --first-seed >= 0")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    ctx = mp.get_context("fork")
    with ctx.Pool(args.workers) as pool:
        cal_rows = [r for rs in pool.map(functools.partial(calibration_touches, fit_on=args.fit_on),
                                         seeds[: args.fit_seeds], chunksize=1) for r in rs]
    used = [r for r in cal_rows if r["first"] is not None and r["second"] is not None]
    _MODEL = fit_size_model([r["first"][0] for r in used], [r["effective"] for r in used],
                            [r["first"][1] for r in used], design="nylon", basis="model",
                            gripper=GripperModel(load_design("nylon")), predictor="finger_mean",
                            second_x=[r["second"][0] for r in used], second_sigma=[r["second"][1] for r in used])
    with ctx.Pool(args.workers) as pool:  # forked after the fit: every worker holds the model
        rows = [r for rs in pool.map(grasps, seeds, chunksize=1) for r in rs]
    print(f"# the monitor's finger-mean diameter in closed-loop grasps (2 N, 2 mm/s); size model fitted on "
          f"{len(used)} of {len(cal_rows)} calibration logs ({args.fit_on}, 90-94 mm, seeds {seeds.start}-"
          f"{seeds.start + args.fit_seeds - 1}), grasps on seeds {seeds.start}-{seeds.stop - 1}\n")
    print("| disks | reading | grasps | d - d_eff median | \\|d - d_eff\\| median (worst) | within 2 sigma |")
    print("|---|---|---|---|---|---|")
    groups = (("90-94 mm (the calibration disks' sizes)", lambda d: 90.0 <= d <= 94.0),
              ("88 mm (outside them)", lambda d: d == 88.0), ("95 mm (outside them)", lambda d: d == 95.0))
    for label, keep in groups:
        sel = [r for r in rows if keep(r["disk"])]
        for key, what in (("line", "lag line (the monitor before)"), ("monitor", "monitor (now)"),
                          ("offline", "offline analyze, same log")):
            print(f"| {label} | {what} | {_summary(sel, key)} |")
    detected = [r for r in rows if "monitor" in r]
    print(f"\ngrasps detected: {len(detected)} of {len(rows)}; the monitor read both touches on "
          f"{sum(r['both'] for r in detected)} of them")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
