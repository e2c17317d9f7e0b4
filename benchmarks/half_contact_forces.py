"""The leading finger's proximal contact force at the end of clamping on grasps that do not lock, per log.

``estimation_figures.py`` pools these readings into one row ("contact forces at the end of clamping in half
contact"); this prints them per twin and per disk, with their sign, so that a bias shows apart from the
scatter. Per twin (default, the stress twin of ``estimation_figures.py``: doubled encoder noise, other
periodic-error phases, the shunt current sensor, and the default rig with symmetric fingers), per disk (85-91
mm: the disks whose grasps end in half contact; 91 mm locks within the last few um of clamping on some seeds,
where :func:`sensgrip.estimation.contact_forces.estimate_contact_forces` weighs a lock the detector did not
see), on 1.5-period Experiment-2 logs analysed as ``estimation_figures.py`` analyses its diameter and force
rows (the rig's own calibration, the nylon model). Each reading is scored against the twin's leading finger
(the one whose proximal phalanx the truth touches first), readings above 0.2 N, as the benchmark scores its
row: signed error median, |error| median (worst), stated 1-sigma median (all relative to the truth), the share
within 2 stated sigma, and how many the estimate marks as a lock it did not see (``unseen_lock``).

Run::

    python benchmarks/half_contact_forces.py                     # seeds 0-19, the three twins
    python benchmarks/half_contact_forces.py --first-seed 20 --seeds 10
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path as FilePath

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402
from _seeds import rows_over_seeds  # noqa: E402

from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the twins: default, stress, and the default rig with both fingers printed alike (``finger_onset_spread`` 0:
#: no lag between the fingers' touches, so no second touch to see)
KINDS = ("default", "stress", "symmetric")
#: the disks whose grasps end in half contact on the nylon twin [mm]
DISKS_MM = (85.0, 86.0, 88.0, 89.0, 90.0, 91.0)
#: least true force scored [N] (estimation_figures.py's rows)
LEAST_FORCE = 0.2


def seed_rows(seed: int) -> list[dict]:
    """One row per log whose end of clamping the estimate reads in half contact."""
    rows = []
    model = GripperModel(load_design("nylon"))
    for kind in KINDS:
        rig = "default" if kind == "symmetric" else kind
        backend = ef.backend_for(rig)
        cal = ef.calibrate_rig(rig, backend, seed)
        if kind == "symmetric":
            # the rig's own calibration serves: the finger print does not change Experiment 1's stage
            backend = ef.symmetric_backend(backend)
        for d in DISKS_MM:
            log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
            res = analyze(log, cal, design=model)
            entry = ef._force_entry(res, log)
            if "forces_half" not in entry:
                continue
            est, truth, sigma = entry["forces_half"]
            if truth <= LEAST_FORCE:
                continue
            unseen = res.contact_forces.unseen_lock
            rows.append({"kind": kind, "disk": d, "err": (est - truth) / truth, "sigma": sigma / truth,
                         "unseen": bool(unseen is not None and unseen[res.end_of_clamping])})
    return rows


def _summary(rows: list[dict]) -> str:
    err = [r["err"] for r in rows]
    cover = statistics.mean(abs(r["err"]) <= 2 * r["sigma"] for r in rows)
    return (f"| {len(rows)} | {statistics.median(err):+.1%} | {statistics.median(abs(e) for e in err):.1%} "
            f"({max(abs(e) for e in err):.1%}) | {statistics.median(r['sigma'] for r in rows):.1%} | {cover:.0%} | "
            f"{sum(r['unseen'] for r in rows)} |")


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    print(f"leading finger's proximal force at the end of clamping, grasps that do not lock, seeds "
          f"{args.seed_range.start}-{args.seed_range.stop - 1}, 1.5 periods, readings > {LEAST_FORCE} N")
    for kind in KINDS:
        print(f"\n{kind} twin")
        print("| rows | n | error median | \\|error\\| median (worst) | stated sigma median | within 2 sigma | "
              "unseen lock |")
        print("|---|---|---|---|---|---|---|")
        sel = [r for r in rows if r["kind"] == kind]
        if sel:
            print("| every disk " + _summary(sel))
        for d in DISKS_MM:
            sel = [r for r in rows if r["kind"] == kind and r["disk"] == d]
            if sel:
                print(f"| {d:.0f} mm " + _summary(sel))
    return 0


if __name__ == "__main__":
    sys.exit(main())
