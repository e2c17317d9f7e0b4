"""The streaming monitor's contact forces at the end of a controller grasp's hold, against the twin's truth.

Each seed is a rig calibrated on its own Experiment 1 (as ``benchmarks/grasp_controller.py`` and
``sensgrip grasp --twin`` do), driving :func:`sensgrip.online.controller.run_grasp` (2 N, 2 mm/s, its
other defaults) on a fresh :class:`sensgrip.twin.stepper.StepTwin` per disk (87, 89, 91, 93, 95 mm,
the twin's default imperfections: a rotated left finger that touches later, hinges 1.2x the model's,
a 3e4 N/m disk).  :meth:`sensgrip.online.monitor.Monitor.contact_forces` is what the controller puts in
its report at the end of the hold; it is read at that sample (the monitor's latest good one) and
compared with the twin's truth there, which only a benchmark may read (``Log.ground_truth``):

* against the finger the estimate stands for: the *right* finger (``true_f_proximal_n``,
  ``true_f_distal_n``), the one that touches first on the twin (the leading finger);
* against the two fingers' mean (with the ``..._l_n`` channels of the lagging left finger).

Per true pose of the right finger at that sample (half contact: its distal phalanx free; full contact:
both phalanges loaded) and per phalanx: the median and the worst relative error (readings above
:data:`MIN_READING`; a distal truth of 0 in half contact is scored in absolute terms), and the share
of the estimates within 2 stated sigma of the truth.  The estimates the monitor marks not ``valid``
(when it says so) are counted apart: a robot should not use them.

Run::

    python benchmarks/monitor_contact_forces.py --workers 1     # 20 seeds x 5 disks, 2 N
    python benchmarks/monitor_contact_forces.py --force-n 3.5   # the 93 / 95 mm grasps lock (full contact)
    python benchmarks/monitor_contact_forces.py --seeds 4 --workers 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log  # noqa: E402
from sensgrip.experiments import Calibration, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp  # noqa: E402
from sensgrip.online.monitor import Monitor  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the controller's grasp (benchmarks/grasp_controller.py's): 2 N at 2 mm/s
SETTINGS = GraspSettings(force=2.0)
#: disks [mm]: the brief's 85-95 mm range, odd sizes (the tests use even ones)
DISKS_MM = (87.0, 89.0, 91.0, 93.0, 95.0)
#: smallest true force scored in relative terms [N]: below it a relative error means little
MIN_READING = 0.05
TRUTH = {"right": ("true_f_proximal_n", "true_f_distal_n"), "left": ("true_f_proximal_l_n", "true_f_distal_l_n")}


class _ReadingMonitor(Monitor):
    """A monitor that remembers the sample at which the controller asked for the contact forces."""

    def contact_forces(self):  # type: ignore[override]
        self.read_at = self.samples - 1
        return super().contact_forces()


def seed_rows(seed: int) -> list[dict]:
    """One row per disk of the seed's rig."""
    backend = TwinBackend()
    gripper = GripperModel(backend.config.design)
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    config = grasp_monitor_config(cal, gripper)
    rows = []
    for d in DISKS_MM:
        twin = StepTwin(backend.config, d * MM, seed=seed, initial_current=SETTINGS.open_current)
        monitor = _ReadingMonitor(config)
        report = run_grasp(twin, monitor, SETTINGS)
        row = {"seed": seed, "disk_mm": d, "cf": report.contact_forces, "pose": report.pose}
        j = getattr(monitor, "read_at", None)
        if j is not None:
            log = twin.log()
            for side, names in TRUTH.items():
                row[side] = tuple(float(log.ground_truth(n)[j]) for n in names)
        rows.append(row)
    return rows


def _score(rows: list[dict], phalanx: int, against: str) -> str:
    key = ("proximal", "distal")[phalanx]
    rel, absolute, inside = [], [], []
    for r in rows:
        cf = r["cf"]
        truth = r["right"][phalanx] if against == "right" else 0.5 * (r["right"][phalanx] + r["left"][phalanx])
        err = cf[key] - truth
        inside.append(abs(err) <= 2.0 * cf[f"{key}_sigma"])
        if truth > MIN_READING:
            rel.append(err / truth)
        else:
            absolute.append(err)
    cells = []
    if rel:
        worst = max(rel, key=abs)
        cells.append(f"{statistics.median(abs(e) for e in rel):6.1%} ({worst:+7.1%})")
    else:
        cells.append("      -          ")
    if absolute:
        cells.append(f"abs {statistics.median(abs(e) for e in absolute):.3f} ({max(absolute, key=abs):+.3f}) N")
    else:
        cells.append("")
    return f"{cells[0]} | {statistics.mean(inside):4.0%} | {cells[1]}"


def main(argv: list[str] | None = None) -> int:
    global SETTINGS
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--force-n", type=float, default=SETTINGS.force, help="target force [N] (default 2)")
    known, rest = pre.parse_known_args(argv)
    SETTINGS = GraspSettings(force=known.force_n)  # read by seed_rows in the forked workers
    args, rows = rows_over_seeds(__doc__, seed_rows, rest)
    scored = [r for r in rows if r["cf"] is not None and "right" in r]
    print(f"monitor contact forces at the end of the hold, {SETTINGS.force:g} N at {SETTINGS.speed / MM:g} mm/s, "
          f"disks {', '.join(f'{d:.0f}' for d in DISKS_MM)} mm, {args.seeds} rigs; {len(scored)} of {len(rows)} grasps "
          "with an estimate")
    has_valid = any("valid" in r["cf"] for r in scored)
    if has_valid:
        invalid = [r for r in scored if not r["cf"]["valid"]]
        print(f"marked not valid by the monitor: {len(invalid)} of {len(scored)}"
              + "".join(f"; seed {r['seed']} {r['disk_mm']:.0f} mm" for r in invalid[:8]))
        print("model: " + " | ".join(sorted({r['cf']['model'] for r in scored})))
        sources = [r["cf"]["finger_delay_source"] for r in scored]
        lags = [r["cf"]["finger_delay_m"] for r in scored if r["cf"]["finger_delay_source"] == "transition_region_i"]
        print(f"finger lag from transition region I on {len(lags)} of {len(sources)} grasps"
              + (f" (median {statistics.median(lags) / MM:.3f} mm)" if lags else ""))
    groups = (("all", lambda r: True), ("valid", lambda r: r["cf"].get("valid", True))) if has_valid else (
        ("all", lambda r: True),)
    print("| estimates | true pose (right finger) | monitor pose | n | phalanx | against | |rel. error| median "
          "(worst) | within 2 sigma | truth ~0: |error| median (worst) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for gname, keep in groups:
        for pose in ("half", "full"):
            sel = [r for r in scored if keep(r) and (r["right"][1] > 0.0) == (pose == "full")]
            if not sel:
                continue
            mon = ", ".join(f"{p} {sum(r['pose'] == p for r in sel)}" for p in sorted({r["pose"] for r in sel}))
            for phalanx in (0, 1):
                for against in ("right", "mean"):
                    print(f"| {gname} | {pose} | {mon} | {len(sel)} | {('proximal', 'distal')[phalanx]} | "
                          f"{against} | {_score(sel, phalanx, against)} |")
    missing = [r for r in rows if r["cf"] is None]
    if missing:
        print("no estimate: " + "; ".join(f"seed {r['seed']} {r['disk_mm']:.0f} mm ({r['pose']})" for r in missing[:10]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
