"""False contacts on grasps that never touch (issue 7: "a grasp that never touches says so").

The fingers of the nylon gripper never reach a 70 or a 74 mm disk, so every onset ``analyze``
reports on such a grasp is false.  Each seed is a rig as in ``benchmarks/estimation_figures.py``
(its calibration: ``calibrate_rig``); its 1.5-period grasps of both disks are analysed without a
design and the onsets counted.  Run::

    python benchmarks/false_contacts.py               # 20 seeds
    python benchmarks/false_contacts.py --seeds 10

Prints the count of grasps with any onset (target 0) and each false onset found.
"""

from __future__ import annotations

import sys
from pathlib import Path as FilePath

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402  (the benchmark's rigs and calibration)
from _seeds import rows_over_seeds  # noqa: E402

from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: disks the fingers never reach [mm] (nylon design: graspable from 76.8 mm, sensgrip.mechanics.graspable_diameters)
UNTOUCHED_DISKS_MM = (70.0, 74.0)


def seed_onsets(seed: int) -> list[tuple[int, float, list[tuple[str, str, float, float]]]]:
    """(seed, disk [mm], [(path, pose, X [mm], 1-sigma [mm]), ...]) for each untouched disk."""
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed)
    out = []
    for d in UNTOUCHED_DISKS_MM:
        res = analyze(run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed), cal)
        out.append((seed, d, [(o.path.value, o.pose.label, o.x / MM, o.uncertainty / MM) for o in res.onsets]))
    return out


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_onsets, argv)
    false = [r for r in rows if r[2]]
    print(f"false contacts: {len(false)} of {len(rows)} grasps of {', '.join(f'{d:g}' for d in UNTOUCHED_DISKS_MM)} mm "
          f"disks ({args.seeds} seeds) report an onset (target 0)")
    for seed, d, onsets in false:
        for path, pose, x, s in onsets:
            print(f"  seed {seed}, {d:g} mm: {pose} on {path} at {x:.3f} +- {s:.3f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
