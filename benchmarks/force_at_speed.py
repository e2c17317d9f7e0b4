"""F^ at a robot's closing speeds: the stage-dynamics correction's derivatives (issue 7 section 1, stop 23's open item).

A lab walkthrough found F^ 40-70 mN low at the end of clamping of a 1 rad/s grasp (Experiment 2's
current, 0.5 + 0.9 sin(w t) A, at w = 1 rad/s instead of 0.3: ~5 mm/s at the touch, a robot's speed),
the contact forces read there 3 sigma off, and only ~77 % of F^ samples within their 95 % band.  In the
lock the stage rings at ~50 Hz (15 um of X, ~0.2 N of m x''), which the 51 ms Savitzky-Golay window
of x'' does not pass; a short window everywhere follows it but reads the encoder's position-periodic
error as motion while the slider moves.  The library now takes the short window at rest and the long
one in motion, and bands what neither resolves (sensgrip.estimation.force, module notes "Motion the
filters do not resolve").  Each seed is a rig calibrated on its own Experiment 1 with its own chirp's
stage dynamics (``sensgrip calibrate --frf``) grasping a 92 mm disk for 1.5 periods at w = 0.3, 1 and
3 rad/s; F^ is computed with the library and with one window alone (the estimate before the fix,
51 ms, and 15 ms), and scored against the twin's true actuator force: rms and largest |F^ - F|, the
share of samples within 2 stated sigma and within the 95 % band (Z_95 sigma).  Run::

    python benchmarks/force_at_speed.py              # 20 seeds
    python benchmarks/force_at_speed.py --seeds 4

Measured (20 rigs, median (worst); branch speed, shared machine)::

    | w [rad/s] | derivatives          | rms error [mN] | largest error [mN] | within 2 sigma | within the 95 % band |
    | 0.3       | 51 ms alone (before) | 11.2 (25.2)    | 44 (85)            | 0.973 (0.704)  | 0.970 (0.702)        |
    | 0.3       | 15 ms alone          | 10.4 (25.1)    | 33 (92)            | 0.994 (0.698)  | 0.994 (0.694)        |
    | 0.3       | library              | 10.5 (25.1)    | 33 (85)            | 0.982 (0.712)  | 0.982 (0.710)        |
    | 1         | 51 ms alone (before) | 31.9 (43.9)    | 193 (237)          | 0.774 (0.677)  | 0.771 (0.671)        |
    | 1         | 15 ms alone          | 19.4 (29.3)    | 84 (134)           | 0.698 (0.575)  | 0.692 (0.570)        |
    | 1         | library              | 15.2 (28.2)    | 75 (121)           | 0.906 (0.834)  | 0.902 (0.830)        |
    | 3         | 51 ms alone (before) | 136.9 (222.4)  | 629 (968)          | 0.508 (0.440)  | 0.502 (0.436)        |
    | 3         | 15 ms alone          | 57.4 (78.8)    | 280 (394)          | 0.536 (0.423)  | 0.531 (0.416)        |
    | 3         | library              | 47.0 (65.5)    | 358 (775)          | 0.860 (0.765)  | 0.854 (0.759)        |

With the twin's true derivatives F^ would be ~12 mN rms at 1 rad/s.  At 3 rad/s the largest errors
are the lock's impact (an x'' step no smooth filter follows, reached while the long window still
reads the approach's speed).  The 0.3 rad/s worst rigs (~0.71; 5 of the 20 below 0.9) carry a steady
+-10 mN offset of F^ in contact against a sigma of ~6 mN, the same with every derivative: the
calibration's, not the dynamics'.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402

import sensgrip.estimation.force as force_module  # noqa: E402
from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.commands import CommandProfile  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp  # noqa: E402
from sensgrip.experiments import Calibration, Chirp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the grasp's angular frequency [rad/s]: the thesis's (II.G2) and two faster
SPEEDS = (0.3, 1.0, 3.0)
#: no slider speed is below a negative one: the long window everywhere (the estimate before the fix)
_LONG_ONLY = (-2.0, -1.0)
#: one window everywhere and no unresolved-motion term: the estimate before the fix
_ONE_WINDOW = {"RESOLVED_SPEEDS": _LONG_ONLY, "UNRESOLVED_MOTION_FACTOR": 0.0}
#: settings compared: label, and the force module's constants they set (the library's own: none)
SETTINGS: tuple[tuple[str, dict[str, object]], ...] = (
    ("51 ms alone (before)", {"DYNAMICS_WINDOW": 0.051, **_ONE_WINDOW}),
    ("15 ms alone", {"DYNAMICS_WINDOW": 0.015, **_ONE_WINDOW}),
    ("library", {}),
)


def _estimate(cal: force_module.ForceCalibration, i: np.ndarray, x: np.ndarray, t: np.ndarray,
              setting: dict[str, object]) -> force_module.ForceEstimate:
    """F^ of current ``i`` [A], position ``x`` [m] at times ``t`` [s] with the force module's constants
    of ``setting``, restored afterwards."""
    saved = {name: getattr(force_module, name) for name in setting}
    try:
        for name, value in setting.items():
            setattr(force_module, name, value)  # module constants the estimate reads
        return force_module.estimate_force_with_uncertainty(cal, i, x, t)
    finally:
        for name, value in saved.items():
            setattr(force_module, name, value)


def seed_rows(seed: int) -> list[tuple[float, str, float, float, float, float]]:
    """(w, setting, rms error [N], worst error [N], share within 2 sigma, share within the 95 % band)
    per speed and setting."""
    backend = TwinBackend()
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), cal.params.k))
    rows = []
    for w in SPEEDS:
        t = np.arange(int(1.5 * 2.0 * np.pi / w * 1000.0)) / 1000.0
        log = backend.execute(CommandProfile("grasp", "current", 1000.0, 0.5 + 0.9 * np.sin(w * t),
                                             gripper_coupled=True, disk_diameter=92.0 * MM), seed=seed)
        i, x, tt = log.channel(cal.current_channel), log.channel("x_act_m"), log.time
        truth = log.ground_truth("true_f_act_n")
        for label, setting in SETTINGS:
            fe = _estimate(cal, i, x, tt, setting)
            e = np.abs(fe.force - truth)
            rows.append((w, label, float(np.sqrt(np.mean(e ** 2))), float(np.max(e)),
                         float(np.mean(e <= 2.0 * fe.sigma)), float(np.mean(e <= force_module.Z_95 * fe.sigma))))
    return rows


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"F^ against the twin's true actuator force, 92 mm, 1.5 periods, {args.seeds} rigs (calibration with --frf); "
          "median (worst) over the rigs")
    print("| w [rad/s] | derivatives | rms error [mN] | largest error [mN] | within 2 sigma | within the 95 % band |")
    print("|---|---|---|---|---|---|")
    for w in SPEEDS:
        for label, _ in SETTINGS:
            sel = [r for r in rows if r[0] == w and r[1] == label]
            rms, worst, two, band = ([r[k] for r in sel] for k in (2, 3, 4, 5))
            print(f"| {w:g} | {label} | {statistics.median(rms) * 1e3:.1f} ({max(rms) * 1e3:.1f}) | "
                  f"{statistics.median(worst) * 1e3:.0f} ({max(worst) * 1e3:.0f}) | "
                  f"{statistics.median(two):.3f} ({min(two):.3f}) | {statistics.median(band):.3f} ({min(band):.3f}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
