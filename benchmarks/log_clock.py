"""A log's clock: the diameter on clean, jittered, float32, and gapped time axes (sensgrip.estimation.clock).

Each seed is a rig calibrated on its own Experiment 1, once without and once with the stage dynamics
of its own chirp (``sensgrip calibrate`` / ``--frf``), grasping a disk drawn from 88-94 mm
(Experiment 2, 1.5 periods).  The grasp's samples are then given five time axes:

* ``clean``: the twin's uniform 1 kHz stamps;
* ``jittered``: each stamp moved by U(-0.2, 0.2) ms (a PC stamping samples on arrival);
* ``float32``: the time stored in single precision from t = 3725 s (0.24 ms resolution there);
* ``gap at onset``: 300 ms of samples dropped, centred on the twin's first clamping touch;
* ``gap on free path``: 40 ms dropped 1 s before the first clamping touch (no contact within 0.5 s).

Scored against the twin's truth (``Log.ground_truth_metadata()["disk"]["effective_diameter_m"]``; the
estimators read only t_s, i_vcm_a and x_act_m): the logs refused, the diameter's |error| median and
worst, the share within 2 stated sigma, the median stated sigma, and the share read at the full-contact
(distal) onset; for the gap at the onset also the half-contact onset's |error| in its own stated sigma.

Run::

    python benchmarks/log_clock.py              # 20 seeds
    python benchmarks/log_clock.py --seeds 4
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.design import load_design  # noqa: E402
from sensgrip.errors import SensgripError  # noqa: E402
from sensgrip.estimation.analyze import analyze_arrays  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.experiments import Calibration, Chirp, Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: disks drawn per seed [mm]: the thesis's 90-94 mm and one below
DISKS_MM = (88.0, 90.0, 92.0, 94.0)
#: the finder's cases: PC jitter [s], float32 start [s], dropout lengths [s]
JITTER = 0.2e-3
FLOAT32_T0 = 3725.0
GAP_AT_ONSET = 0.3
GAP_FREE = 0.04
VARIANTS = ("clean", "jittered", "float32", "gap at onset", "gap on free path")


def _first_touch(log) -> tuple[np.ndarray, int]:
    """The twin's touches per sample and the sample of its first clamping touch from the open gripper
    (a proximal contact that begins on the clamping path after >= 1 s without one: a log of a small disk
    starts touching at the bias current, which is no touch from the open gripper)."""
    touched = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    begins = np.flatnonzero(touched[1:] & ~touched[:-1]) + 1
    ends = np.flatnonzero(~touched[1:] & touched[:-1]) + 1
    clamping = label_paths(log.channel("x_act_m")) > 0
    for k in begins:
        free_since = ends[ends < k][-1] if np.any(ends < k) else (0 if not touched[0] else k)
        if clamping[k] and log.time[k] - log.time[free_since] >= 1.0:
            return touched, int(k)
    raise RuntimeError("the grasp has no clamping touch from the open gripper")


def _time_axes(log, seed: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each variant's (time axis, kept samples)."""
    t = log.time
    every = np.ones(t.size, dtype=bool)
    touched, first = _first_touch(log)
    t_on = float(t[first])
    at_onset = ~((t > t_on - GAP_AT_ONSET / 2) & (t < t_on + GAP_AT_ONSET / 2))
    start = t_on - 1.0
    free = ~((t > start) & (t < start + GAP_FREE))
    near = (t > start - 0.5) & (t < start + GAP_FREE + 0.5)
    assert not touched[near].any(), "the free-path gap must lie away from any contact"
    rng = np.random.default_rng(1000 + seed)
    return {"clean": (t, every),
            "jittered": (t + rng.uniform(-JITTER, JITTER, t.size), every),
            "float32": ((t + FLOAT32_T0).astype(np.float32).astype(float), every),
            "gap at onset": (t, at_onset),
            "gap on free path": (t, free)}


def seed_rows(seed: int) -> list[dict]:
    """One row per (calibration, variant) of the seed's grasp."""
    backend = TwinBackend()
    gripper = GripperModel(load_design("nylon"))
    plain = calibrate_log(run(Calibration(), backend, seed=seed))
    frf = dataclasses.replace(plain, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), plain.params.k))
    disk = float(np.random.default_rng(seed).choice(DISKS_MM)) * MM
    log = run(Grasp(diameter=disk, periods=1.5), backend, seed=seed)
    truth = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
    x_all = log.channel("x_act_m")
    true_x = float(x_all[_first_touch(log)[1]])
    i_all = log.channel("i_vcm_a")
    rows = []
    for cal_name, cal in (("no --frf", plain), ("--frf", frf)):
        for variant, (t, keep) in _time_axes(log, seed).items():
            row = {"seed": seed, "calibration": cal_name, "variant": variant, "refused": None}
            try:
                res = analyze_arrays(t[keep], i_all[keep], x_all[keep], cal, gripper=gripper)
            except SensgripError as exc:
                row["refused"] = str(exc)
                rows.append(row)
                continue
            d = res.diameter
            row.update(error=None if d.diameter is None else d.diameter - truth, sigma=d.uncertainty,
                       distal=d.contact == "distal")
            onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
            row["onset_z"] = None if onset is None else (onset.x - true_x) / onset.uncertainty
            rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> None:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"{args.seeds} seeds, disks from {DISKS_MM} mm, nylon model; |error| of the diameter against the twin's disk")
    print(f"{'calibration':10s} {'variant':17s} {'refused':>7s} {'median':>8s} {'worst':>8s} {'<=2sig':>7s} "
          f"{'sigma':>8s} {'distal':>7s} {'|z onset| max':>13s}")
    for cal_name in ("no --frf", "--frf"):
        for variant in VARIANTS:
            sel = [r for r in rows if r["calibration"] == cal_name and r["variant"] == variant]
            ok = [r for r in sel if r["refused"] is None and r.get("error") is not None]
            refused = sum(r["refused"] is not None for r in sel)
            if not ok:
                print(f"{cal_name:10s} {variant:17s} {refused:4d}/{len(sel):<2d}  (all refused: "
                      f"{sel[0]['refused'][:80] if sel and sel[0]['refused'] else '-'})")
                continue
            err = [abs(r["error"]) / MM for r in ok]
            within = sum(abs(r["error"]) <= 2.0 * r["sigma"] for r in ok) / len(ok)
            z = [abs(r["onset_z"]) for r in ok if r["onset_z"] is not None]
            print(f"{cal_name:10s} {variant:17s} {refused:4d}/{len(sel):<2d} {statistics.median(err):8.4f} "
                  f"{max(err):8.4f} {within:7.0%} {statistics.median(r['sigma'] for r in ok) / MM:8.4f} "
                  f"{sum(r['distal'] for r in ok) / len(ok):7.0%} {max(z) if z else float('nan'):13.2f}")
    print("(mm; sigma the median stated 1-sigma; distal the share read at the full-contact onset; |z onset| the "
          "largest half-contact onset error over its stated sigma)")


if __name__ == "__main__":
    main()
