"""The first touch's ripple shift (sensgrip.estimation.pose, "The encoder's ripple"): half-contact onsets
against the twin's true first touch, with the shift in their stated 1-sigma and without it.

Per twin (default, and the stress twin of ``estimation_figures.py``: doubled encoder noise, other
periodic-error phases, the shunt current sensor) and per disk of the onset figure (88-94 mm), on
1.5-period Experiment-2 logs scored as ``estimation_figures.py`` scores its onset row: |error| median
(worst), the stated 1-sigma's median and the share within 2 stated sigma, each path apart, once as
``detect_contact_onsets`` states it and once with the ripple shift set to zero (the sigma before it).
The calibration is the benchmark's (its band's run term the thesis's: the onsets read F^ alone, not its
band).  ``--reach`` sets :data:`sensgrip.estimation.pose.RIPPLE_REACH_FIT_WINDOWS` (100: the periodic
fit over the whole branch, the comparison its comment cites).

Run::

    python benchmarks/onset_ripple.py                            # 20 seeds, both twins
    python benchmarks/onset_ripple.py --first-seed 20 --seeds 10
    python benchmarks/onset_ripple.py --reach 100 --seeds 10     # whole-branch periodic fit
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path as FilePath

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402
from _seeds import rows_over_seeds  # noqa: E402

import sensgrip.estimation.pose as pose_module  # noqa: E402
from sensgrip.estimation.force import estimate_force_with_uncertainty  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, detect_contact_onsets, label_paths  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

KINDS = ("default", "stress")


def _onsets(t, f, x, codes) -> dict:
    return detect_contact_onsets(t, f, x, method="breakpoint", interval=ef.INTERVAL, path=codes)


def seed_rows(seed: int) -> list[dict]:
    """One row per half-contact onset the twin's truth and the detector both have."""
    rows = []
    shift = pose_module._ripple_shift
    for kind in KINDS:
        backend = ef.backend_for(kind)
        cal = ef.calibrate_rig(kind, backend, seed, run_term="thesis")
        for d in ef.ONSET_DISKS_MM:
            log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
            x = log.channel("x_act_m")
            f = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), x, log.time).force
            codes = label_paths(x)
            truth = ef._true_onsets(log, codes)
            with_shift = _onsets(log.time, f, x, codes)
            pose_module._ripple_shift = lambda *a: 0.0
            try:
                without = _onsets(log.time, f, x, codes)
            finally:
                pose_module._ripple_shift = shift
            for path in Path:
                true_x = truth.get((Pose.HALF_CONTACT, path))
                o, o0 = with_shift.onset(Pose.HALF_CONTACT, path), without.onset(Pose.HALF_CONTACT, path)
                if true_x is None or o is None or o0 is None:
                    continue
                rows.append({"kind": kind, "disk": d, "path": path.value, "err": o.x - true_x,
                             "sigma": o.uncertainty, "sigma0": o0.uncertainty})
    return rows


def _summary(rows: list[dict]) -> str:
    err = [abs(r["err"]) for r in rows]
    cover = statistics.mean(abs(r["err"]) <= 2 * r["sigma"] for r in rows)
    cover0 = statistics.mean(abs(r["err"]) <= 2 * r["sigma0"] for r in rows)
    return (f"| {len(rows)} | {statistics.median(err) / MM * 1e3:.1f} ({max(err) / MM * 1e3:.1f}) | "
            f"{statistics.median(r['sigma0'] for r in rows) / MM * 1e3:.1f} -> "
            f"{statistics.median(r['sigma'] for r in rows) / MM * 1e3:.1f} | {cover0:.0%} -> {cover:.0%} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--reach", type=float, default=None,
                    help="RIPPLE_REACH_FIT_WINDOWS for this run (default: the library's)")
    own, rest = ap.parse_known_args(argv)
    if own.reach is not None:
        if not own.reach > 0:
            ap.error(f"--reach must be > 0, got {own.reach}")
        pose_module.RIPPLE_REACH_FIT_WINDOWS = own.reach  # set before the pool forks
    args, rows = rows_over_seeds(__doc__, seed_rows, rest)
    print(f"half-contact onsets against the twin's true first touch, seeds {args.seed_range.start}-"
          f"{args.seed_range.stop - 1}, 88-94 mm, 1.5 periods; reach {pose_module.RIPPLE_REACH_FIT_WINDOWS:g} fit "
          "windows; without the ripple shift -> with it")
    for kind in KINDS:
        print(f"\n{kind} twin")
        print("| rows | n | \\|error\\| median (worst) [um] | stated sigma median [um] | within 2 sigma |")
        print("|---|---|---|---|---|")
        for path in ("clamping", "releasing"):
            sel = [r for r in rows if r["kind"] == kind and r["path"] == path]
            if sel:
                print(f"| {path} " + _summary(sel))
        for d in ef.ONSET_DISKS_MM:
            sel = [r for r in rows if r["kind"] == kind and r["disk"] == d]
            if sel:
                print(f"| {d:.0f} mm, both paths " + _summary(sel))
    return 0


if __name__ == "__main__":
    sys.exit(main())
