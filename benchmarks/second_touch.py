"""The second finger's touch (the end of transition region I) against the twin's truth, with and without
the search on F^ less its periodic error (issue 7 §3, Table 5).

Run::

    python benchmarks/second_touch.py                  # seeds 0-19 x 85-95 mm, default twin (~1 min, 2 cores)
    python benchmarks/second_touch.py --first-seed 20  # seeds 20-39
    python benchmarks/second_touch.py --angular-frequency 1   # a fast closing (~4-5 mm/s at the touches)
    python benchmarks/second_touch.py --controller-speed-mm-s 2   # a grasp controller's closing (~2 min)

Each (seed, disk) is the 1.5-period grasp of ``benchmarks/estimation_figures.py`` with the same rig
calibration (:func:`estimation_figures.calibrate_rig`), analysed by :func:`sensgrip.estimation.analyze`
(no design: the pose does not need one).  Scored per path is the half-contact transition region's end,
``TransitionRegion.x_end``: the second finger's proximal touch on the clamping path, its lift-off on
the releasing path.  The truth (read here only) is the encoder's reading at the smallest true X with
both fingers' proximal phalanges in contact on that path's passes from the open gripper, the passes
the detector searches (``estimation_figures.searched_passes``, as its ``_true_onsets`` reads the first
touch): against the reading, so the reading's run-to-run zero cancels and what is left is the detector's
error.

With ``--controller-speed-mm-s V`` each log is instead one closed-loop grasp of
:func:`sensgrip.online.controller.run_grasp` on a :class:`~sensgrip.twin.stepper.StepTwin` of the same rig
(2 N, closing at V from the open rest at -0.5 A, a hold, the release), a robot's grasp.  The summary adds
the signed error's median (a late location is positive).

Each log is analysed twice, the second time with :func:`sensgrip.estimation.pose._second_touch`
switched off (what the detector did before it): found (of the paths where the second finger touched),
|error| median (worst), within the stated 2 sigma (``end_uncertainty``), and regions reported where
the truth has no second touch.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path as FilePath
from typing import Any

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402 - the same rig calibration and grasps
from _seeds import rows_over_seeds  # noqa: E402

import sensgrip.estimation.pose as pose_module  # noqa: E402
from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.design import load_design  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp  # noqa: E402
from sensgrip.online.monitor import Monitor  # noqa: E402
from sensgrip.twin.simulate import TwinConfig  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM, UM  # noqa: E402

DISKS_MM = (85.0, 86.0, 88.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0)
TARGET = 0.02 * MM  # [m] issue 7's onset target, for the share within it
_SEARCH = pose_module._second_touch


def true_second_touches(log: Any) -> dict[Path, float | None]:
    """The encoder's reading at the smallest true X with both proximal phalanges in contact, per path,
    on the passes from the open gripper [m] (None where the second finger never touched)."""
    xt, x = log.ground_truth("true_x_act_m"), log.channel("x_act_m")
    both = (log.ground_truth("true_f_proximal_n") > 0) & (log.ground_truth("true_f_proximal_l_n") > 0)
    codes = label_paths(x)
    searched = ef.searched_passes(x, codes)
    out: dict[Path, float | None] = {}
    for code, path in ((1, Path.CLAMPING), (-1, Path.RELEASING)):
        m = (codes == code) & both & searched
        out[path] = None if not m.any() else float(x[np.flatnonzero(m)[int(np.argmin(xt[m]))]])
    return out


def _regions(res: Any) -> dict[Path, tuple[float, float]]:
    return {r.path: (r.x_end, r.end_uncertainty) for r in res.pose.transition_regions if r.pose == Pose.HALF_CONTACT}


def one_seed(seed: int, args: Any) -> list[dict[str, Any]]:
    backend = TwinBackend()
    cal = ef.calibrate_rig("default", backend, seed)
    rows = []
    gripper = GripperModel(load_design("nylon")) if args.controller_speed_mm_s > 0.0 else None
    for d in DISKS_MM:
        if gripper is None:
            log = run(Grasp(diameter=d * MM, periods=ef.PERIODS, angular_frequency=args.angular_frequency), backend,
                      seed=seed)
        else:
            twin = StepTwin(TwinConfig(load_design("nylon")), d * MM, seed=seed, initial_current=-0.5)
            run_grasp(twin, Monitor(grasp_monitor_config(cal, gripper)),
                      GraspSettings(force=2.0, speed=args.controller_speed_mm_s * MM))
            log = twin.log()
        truth = true_second_touches(log)
        now = _regions(analyze(log, cal))
        pose_module._second_touch = lambda *args, **kwargs: None
        try:
            before = _regions(analyze(log, cal))
        finally:
            pose_module._second_touch = _SEARCH
        for path in (Path.CLAMPING, Path.RELEASING):
            rows.append({"seed": seed, "disk": d, "path": path, "truth": truth[path],
                         "now": now.get(path), "before": before.get(path)})
    return rows


def summary(rows: list[dict[str, Any]], key: str) -> str:
    touched = [r for r in rows if r["truth"] is not None]
    found = [r for r in touched if r[key] is not None]
    false = sum(1 for r in rows if r["truth"] is None and r[key] is not None)
    if not found:
        return f"found 0 of {len(touched)}; {false} where the second finger never touched"
    signed = [r[key][0] - r["truth"] for r in found]
    err = [abs(e) for e in signed]
    within = sum(1 for r, e in zip(found, err, strict=True) if e <= 2.0 * r[key][1])
    near = sum(1 for e in err if e <= TARGET)
    return (f"found {len(found)} of {len(touched)}; error median {statistics.median(signed) / MM:+.4f} mm, "
            f"|error| {statistics.median(err) / MM:.4f} "
            f"(worst {max(err) / MM:.4f}) mm; within 2 sigma {100.0 * within / len(found):.0f} %; "
            f"within {TARGET / MM:.2f} mm {100.0 * near / len(found):.0f} %; "
            f"{false} where the second finger never touched")


def _options(ap: Any) -> None:
    ap.add_argument("--angular-frequency", type=float, default=0.3,
                    help="the grasp's current frequency [rad/s] (default 0.3, II.G2)")
    ap.add_argument("--controller-speed-mm-s", type=float, default=0.0,
                    help="closed-loop grasps closing at this speed [mm/s] instead of Experiment 2 (default 0: off)")


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, one_seed, argv, extra=_options)
    seeds = args.seed_range
    print(f"# second finger's touch (end of transition region I), default twin, seeds {seeds.start}-{seeds.stop - 1}, "
          f"{', '.join(f'{d:.0f}' for d in DISKS_MM)} mm, "
          + (f"closed-loop grasps closing at {args.controller_speed_mm_s:g} mm/s (2 N)\n" if args.controller_speed_mm_s > 0
             else f"1.5 periods at {args.angular_frequency:g} rad/s\n"))
    for path in (Path.CLAMPING, Path.RELEASING):
        sub = [r for r in rows if r["path"] == path]
        print(f"## {path.value}")
        print(f"* with the search on F^ less its periodic error: {summary(sub, 'now')}")
        print(f"* without it (the detector before):              {summary(sub, 'before')}")
        for d in DISKS_MM:
            dd = [r for r in sub if r["disk"] == d]
            print(f"  - {d:.0f} mm: now {summary(dd, 'now')}\n           before {summary(dd, 'before')}")
        print()
    worst = max((r for r in rows if r["truth"] is not None and r["now"] is not None),
                key=lambda r: abs(r["now"][0] - r["truth"]), default=None)
    if worst is not None:
        print(f"worst now: seed {worst['seed']}, {worst['disk']:.0f} mm, {worst['path'].value}: "
              f"{(worst['now'][0] - worst['truth']) / UM:+.1f} um at a stated {worst['now'][1] / UM:.1f} um")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
