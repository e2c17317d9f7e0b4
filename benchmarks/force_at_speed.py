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

Two more columns score the share within the band on the lock's ring-down (a true distal contact
with the slider below 1 mm/s) and at its impacts (-5..+30 ms of each distal touch), from the twin's
truth.  Measured (20 rigs, median (worst); branch speed, stop 25, shared machine)::

    | w [rad/s] | derivatives          | rms error [mN] | largest error [mN] | within 2 sigma | within the 95 % band | band: ring-down | band: impacts |
    | 0.3       | 51 ms alone (before) | 11.2 (25.2)    | 44 (85)            | 0.973 (0.704)  | 0.970 (0.702)        | 0.920 (0.047)   | 0.607 (0.170) |
    | 0.3       | 15 ms alone          | 10.4 (25.1)    | 33 (92)            | 0.994 (0.698)  | 0.994 (0.694)        | 0.981 (0.034)   | 0.950 (0.229) |
    | 0.3       | library              | 10.5 (25.1)    | 33 (85)            | 0.995 (0.728)  | 0.995 (0.726)        | 0.990 (0.130)   | 0.971 (0.443) |
    | 1         | 51 ms alone (before) | 31.9 (43.9)    | 193 (237)          | 0.774 (0.677)  | 0.771 (0.671)        | 0.294 (0.209)   | 0.109 (0.030) |
    | 1         | 15 ms alone          | 19.4 (29.3)    | 84 (134)           | 0.698 (0.575)  | 0.692 (0.570)        | 0.704 (0.319)   | 0.535 (0.103) |
    | 1         | library              | 14.5 (28.4)    | 71 (110)           | 0.985 (0.894)  | 0.984 (0.890)        | 0.969 (0.650)   | 0.916 (0.820) |
    | 3         | 51 ms alone (before) | 136.9 (222.4)  | 629 (968)          | 0.508 (0.440)  | 0.502 (0.436)        | 0.041 (0.026)   | 0.045 (0.011) |
    | 3         | 15 ms alone          | 57.4 (78.8)    | 280 (394)          | 0.536 (0.423)  | 0.531 (0.416)        | 0.388 (0.080)   | 0.248 (0.069) |
    | 3         | library              | 43.8 (58.6)    | 348 (768)          | 0.962 (0.941)  | 0.960 (0.935)        | 0.988 (0.883)   | 0.914 (0.752) |

Stop 24's library (first-order reading gain, kappa 0.41, the noise floor subtracted from the
motion) gave 15.2 / 47.0 mN rms and 0.902 (0.830) / 0.854 (0.759) within the band at 1 / 3 rad/s,
its 1 rad/s ring-down 0.754 (0.475) (sensgrip.estimation.force, module notes, "Motion the filters
do not resolve", for the derivation that replaced it).  With the twin's true derivatives F^ would
be ~12 mN rms at 1 rad/s.  At 3 rad/s the largest errors are the lock's impact (an x'' step no
smooth filter follows, reached while the long window still reads the approach's speed); the band
states most of them (the impacts' 0.914), missing the samples where the filters' difference crosses
zero while the true x'' does not.  The 1 rad/s share above 0.97 is outside the ring-down: in motion
(0.994; the periodic error's own vibration is counted as unresolved motion) and at rest off the lock
(0.988, the quasi-static band).  The 0.3 rad/s worst rigs (~0.73; 5 of the 20 below 0.9) carry a
steady +-10 mN offset of F^ in contact against a sigma of ~6 mN, the same with every derivative:
the calibration's, not the dynamics'.  The held-out coverage at the thesis's speed, which a change
here must keep within 0.93-0.97: ``python benchmarks/thesis_band_coverage.py``.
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


def _no_unresolved_term(weight: np.ndarray, at_rest: np.ndarray) -> np.ndarray:
    """No band for the motion the filters do not resolve (the estimate before stop 23's fix)."""
    return np.zeros_like(weight)


#: one window everywhere and no unresolved-motion term: the estimate before the fix
_ONE_WINDOW = {"RESOLVED_SPEEDS": _LONG_ONLY, "unresolved_variance_factor": _no_unresolved_term}
#: the samples scored as the lock's impact: from 5 ms before to 30 ms after each distal touch [s]
IMPACT = (-0.005, 0.030)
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


def seed_rows(seed: int) -> list[tuple[float, str, float, float, float, float, float, float]]:
    """(w, setting, rms error [N], worst error [N], share within 2 sigma, share within the 95 % band,
    the same in the ring-down (a distal contact, the slider below the first of the RESOLVED_SPEEDS)
    and at the lock's impacts (:data:`IMPACT` around each distal touch)) per speed and setting."""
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
        # scored on the twin's truth: its distal contact, and the slider's speed as the long window reads it
        lock = log.ground_truth("true_f_distal_n") > 0.0
        ring = lock & (np.abs(force_module.slider_motion(tt, x)[0]) < force_module.RESOLVED_SPEEDS[0])
        impact = np.zeros(lock.size, dtype=bool)
        for k in np.flatnonzero(lock[1:] & ~lock[:-1]) + 1:
            impact[max(k + int(IMPACT[0] * 1000.0), 0):k + int(IMPACT[1] * 1000.0)] = True
        for label, setting in SETTINGS:
            fe = _estimate(cal, i, x, tt, setting)
            e = np.abs(fe.force - truth)
            inside = e <= force_module.Z_95 * fe.sigma
            rows.append((w, label, float(np.sqrt(np.mean(e ** 2))), float(np.max(e)),
                         float(np.mean(e <= 2.0 * fe.sigma)), float(np.mean(inside)),
                         float(np.mean(inside[ring])), float(np.mean(inside[impact]))))
    return rows


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"F^ against the twin's true actuator force, 92 mm, 1.5 periods, {args.seeds} rigs (calibration with --frf); "
          "median (worst) over the rigs")
    print("| w [rad/s] | derivatives | rms error [mN] | largest error [mN] | within 2 sigma | within the 95 % band "
          "| band: ring-down | band: impacts |")
    print("|---|---|---|---|---|---|---|---|")
    for w in SPEEDS:
        for label, _ in SETTINGS:
            sel = [r for r in rows if r[0] == w and r[1] == label]
            rms, worst, two, band, ring, impact = ([r[k] for r in sel] for k in (2, 3, 4, 5, 6, 7))
            print(f"| {w:g} | {label} | {statistics.median(rms) * 1e3:.1f} ({max(rms) * 1e3:.1f}) | "
                  f"{statistics.median(worst) * 1e3:.0f} ({max(worst) * 1e3:.0f}) | "
                  f"{statistics.median(two):.3f} ({min(two):.3f}) | {statistics.median(band):.3f} ({min(band):.3f}) | "
                  f"{statistics.median(ring):.3f} ({min(ring):.3f}) | {statistics.median(impact):.3f} ({min(impact):.3f}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
