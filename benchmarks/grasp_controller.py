"""Grasp controller on the twin: force overshoot, settling, accuracy and detection latency over seeds.

Run::

    python benchmarks/grasp_controller.py               # 20 seeds x 4 objects, 2 N, 2 mm/s
    python benchmarks/grasp_controller.py --seeds 40 --force-n 3

Each run is :func:`sensgrip.online.controller.run_grasp` on :class:`sensgrip.twin.stepper.StepTwin`
(calibration: the twin's Experiment 1 on the same seed, i.e. the same rig - amplifier gain
pattern, encoder - as ``sensgrip grasp --twin`` does; a calibration is valid for the rig it was fitted on).  Objects: the
twin's 90, 92 and 94 mm disks (contact stiffness 3e4 N/m) and a compliant 92 mm disk (3e3 N/m).
The figures use the twin's truth, which only a benchmark may read (``Log.ground_truth``):

* **true onset**: the first sample at which any of the four true contact forces
  (``true_f_proximal_n``, ``true_f_distal_n``, ``..._l_n``) is positive, i.e. the first touch of
  either finger (``true_pose`` turns HALF_CONTACT only when both fingers touch: on the twin the
  left finger is rotated, imperfections (b), and touches ~0.2 s later at 2 mm/s);
* **detection latency**: time the monitor confirmed the half contact minus the true onset
  (negative: the threshold detector's onset lies before the twin's first touch, see
  ``onset error``); **onset error**: detected onset time minus the true onset;
* **overshoot**: largest true actuator force ``true_f_act_n`` after the confirmation minus the
  target [N], and minus the force the grasp settled at (the mean of the last 0.5 s of the hold:
  the dynamics alone, without the estimate's static error) [N];
* **settling time**: from the confirmation until the true force stays within the thesis's
  2 % FS (+-0.08 N, III.B) of the force it settled at, up to the release [s];
* **force error**: true force minus target, mean and largest |.| over the last 0.5 s of the
  hold [N] (the thesis's 0.08 N is the figure to beat); split into the **regulation error**
  (F^ minus target: the controller's part) and the **estimate error** (F^ minus the true force:
  the eq 19 calibration's part, which the controller cannot see);
* **diameter error**: estimate minus the twin disk's diameter [mm], and in units of its 1-sigma.

Prints the median and the worst (largest magnitude) of each figure per object.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.force import estimate_force_with_uncertainty
from sensgrip.experiments import Calibration, run
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.twin.imperfections import Imperfections
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: the thesis's force accuracy, 2 % of the 4 N full scale (III.B) [N]
BAND = 0.08
#: (label, nominal diameter [m], disk contact stiffness [N/m])
OBJECTS = (("90 mm", 90.0 * MM, 3.0e4), ("92 mm", 92.0 * MM, 3.0e4), ("94 mm", 94.0 * MM, 3.0e4),
           ("92 mm compliant", 92.0 * MM, 3.0e3))


def touched_samples(log) -> np.ndarray:
    """Indices of the samples where a phalanx of either finger carries a contact force (the twin's truth)."""
    touch = np.zeros(log.n_samples, dtype=bool)
    for name in ("true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n", "true_f_distal_l_n"):
        touch |= log.ground_truth(name) > 0.0
    return np.flatnonzero(touch)


def one_run(config, calibration, gripper, diameter: float, seed: int, settings: GraspSettings) -> dict[str, float]:
    twin = StepTwin(config, diameter, seed=seed, initial_current=settings.open_current)
    report = run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper)), settings)
    log = twin.log()
    t = log.time
    f_true = log.ground_truth("true_f_act_n")
    touched = touched_samples(log)
    # the monitor's quasi-static F^ (eq 19 with the calibration's gain correction), offline
    f_hat = estimate_force_with_uncertainty(calibration, log.channel("i_vcm_a"), log.channel("x_act_m")).force
    out = {"detected": float(report.detected), "timed_out": float(report.timed_out),
           "reached": float(report.force_reached)}
    if not report.detected or report.target_t is None or touched.size == 0:
        return out
    t_true = float(t[touched[0]])
    release = report.target_t + settings.hold_time
    after = (t >= report.confirm_t) & (t < release)
    last = (t >= release - 0.5) & (t < release)
    f_final = float(np.mean(f_true[last]))
    outside = np.flatnonzero(after & (np.abs(f_true - f_final) > BAND))
    settled_at = float(t[outside[-1]]) + 1.0 / settings.rate_hz if outside.size else report.confirm_t
    err = f_true[last] - settings.force
    out.update({
        "latency_s": report.confirm_t - t_true,
        "onset_error_s": report.onset_t - t_true,
        "overshoot_n": float(np.max(f_true[after])) - settings.force,
        "overshoot_dynamic_n": float(np.max(f_true[after])) - f_final,
        "settling_s": settled_at - report.confirm_t,
        "force_error_mean_n": float(np.mean(err)),
        "force_error_max_n": float(np.max(np.abs(err))),
        "regulation_error_n": float(np.mean(f_hat[last])) - settings.force,
        "estimate_error_n": float(np.mean(f_hat[last] - f_true[last])),
        "diameter_error_mm": (report.diameter - twin.disk.diameter) / MM if report.diameter else float("nan"),
        "diameter_error_sigmas": ((report.diameter - twin.disk.diameter) / report.diameter_sigma
                                  if report.diameter else float("nan")),
    })
    return out


def _worst(values: list[float]) -> float:
    return max(values, key=abs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds per object (>= 20 for the issue's figures)")
    parser.add_argument("--force-n", type=float, default=2.0, help="target force [N]")
    parser.add_argument("--speed-mm-s", type=float, default=2.0, help="closing speed [mm/s]")
    parser.add_argument("--objects", default="0,1,2,3", help="indices into OBJECTS to run (default all)")
    args = parser.parse_args(argv)
    settings = GraspSettings(force=args.force_n, speed=args.speed_mm_s * MM)
    calibrations = {s: calibrate_log(run(Calibration(), TwinBackend(), seed=s)) for s in range(args.seeds)}
    print(f"target {settings.force:g} N, closing {settings.speed / MM:g} mm/s, {args.seeds} seeds per object; "
          f"band +-{BAND} N (thesis 2 % FS)")
    names = ("latency_s", "onset_error_s", "overshoot_n", "overshoot_dynamic_n", "settling_s", "force_error_mean_n", "force_error_max_n",
             "regulation_error_n", "estimate_error_n", "diameter_error_mm", "diameter_error_sigmas")
    for label, diameter, k_disk in (OBJECTS[int(j)] for j in args.objects.split(",")):
        backend = TwinBackend(imperfections=dataclasses.replace(Imperfections(), disk_stiffness=k_disk))
        gripper = GripperModel(backend.config.design)
        runs = [one_run(backend.config, calibrations[s], gripper, diameter, s, settings) for s in range(args.seeds)]
        ok = [r for r in runs if "latency_s" in r]
        print(f"\n{label} (disk {k_disk:.0e} N/m): detected {sum(r['detected'] for r in runs):.0f}/{len(runs)}, "
              f"force reached {sum(r['reached'] for r in runs):.0f}/{len(runs)}, "
              f"timed out {sum(r['timed_out'] for r in runs):.0f}")
        for name in names:
            values = [r[name] for r in ok if np.isfinite(r[name])]
            if values:
                print(f"  {name:22s} median {statistics.median(values):+9.4f}   worst {_worst(values):+9.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
