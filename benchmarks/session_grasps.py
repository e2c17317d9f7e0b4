"""A robot's session log of different objects, analysed grasp by grasp (``sensgrip analyze --per-grasp``).

Each seed is a rig calibrated on its own Experiment 1 with the stage dynamics of its own chirp (the
README's recipe, ``sensgrip calibrate --frf``) running a session (:class:`sensgrip.experiments.Session`):
four grasps of disks drawn from 85-95 mm, the gripper opened between them.  Scored against the twin's
truth of each run (``Log.ground_truth_metadata()["runs"][k]["disk"]["effective_diameter_m"]``):

* the cut: grasps found against grasps run, and each cut where the slider rests open before its grasp
  (within 0.1 mm of the run's most open true X, no disk touched); the sessions whose grasps' hinge
  factors disagree beyond chance (``analyze_grasps``' session note);
* the per-grasp diameter (nylon design, model inverse): |error| median and worst, the share within
  2 stated sigma;
* the same grasp's samples analysed as a log of their own (the run's samples, cut at the run
  boundary): how far the per-grasp reading lies from it, in its stated sigma;
* the whole log analysed as one (``sensgrip analyze`` without ``--per-grasp``): its one diameter against
  each grasp's disk, what a user read before.

A robot's short controller grasps are ``benchmarks/session_robot_grasps.py``'s.

Run::

    python benchmarks/session_grasps.py              # 20 seeds
    python benchmarks/session_grasps.py --seeds 4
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
from sensgrip.estimation.analyze import analyze, analyze_arrays, measured_inputs  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp  # noqa: E402
from sensgrip.estimation.session import analyze_grasps  # noqa: E402
from sensgrip.experiments import Calibration, Chirp, Session, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: disks a session draws from [mm]: the graspable range beyond the thesis's 90-94 mm
DISKS_MM = (85.0, 87.0, 89.0, 91.0, 93.0, 95.0)
#: grasps per session
GRASPS = 4


def seed_rig(seed: int) -> tuple[TwinBackend, GripperModel, object, tuple[float, ...]]:
    """The seed's rig: the twin, the nylon model, its calibration with --frf dynamics and the session's
    disks [m] (also benchmarks/session_robot_grasps.py's)."""
    backend = TwinBackend()
    gripper = GripperModel(load_design("nylon"))
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), cal.params.k))
    rng = np.random.default_rng(seed)
    disks = tuple(float(d) * MM for d in rng.choice(DISKS_MM, size=GRASPS, replace=False))
    return backend, gripper, cal, disks


def seed_rows(seed: int) -> list[dict]:
    """One row per grasp of the seed's session."""
    backend, gripper, cal, disks = seed_rig(seed)
    protocol = Session(diameters=disks)
    log = run(protocol, backend, seed=seed)
    truth = log.ground_truth_metadata()["runs"]
    runs = log.metadata["runs"]
    grasps, notes = analyze_grasps(log, cal, design=gripper)
    disagree = any("hinge factors disagree" in n for n in notes)
    whole = analyze(log, cal, design=gripper).diameter
    t, i, x, _ = measured_inputs(log)
    rows = []
    for k, d in enumerate(disks):
        eff = float(truth[k]["disk"]["effective_diameter_m"])
        a = int(round(runs[k]["t_start_s"] * protocol.rate_hz))
        s = slice(a, a + int(runs[k]["n_samples"]))
        alone = analyze_arrays(t[s], i[s], x[s], cal, gripper=gripper).diameter
        row = {"seed": seed, "disk_mm": d / MM, "eff": eff, "found": len(grasps), "disagree": disagree,
               "whole": None if whole is None else whole.diameter,
               "alone": None if alone is None else alone.diameter}
        if len(grasps) == len(disks):
            g = grasps[k]
            # the cut lies where the slider rests open before the grasp: the run's first dwell_s or the
            # last of the previous run's opening (its half-cosine ends at the open current), no disk touched
            c = g.span.start
            touched = log.ground_truth("true_f_proximal_n")[c] > 0 or log.ground_truth("true_f_proximal_l_n")[c] > 0
            near = abs(float(log.ground_truth("true_x_act_m")[c]) - float(np.min(log.ground_truth("true_x_act_m")[s])))
            row["cut_ok"] = (a - protocol.closing * protocol.rate_hz <= c <= a + protocol.dwell * protocol.rate_hz
                             and not touched and near < 0.1 * MM)
            est = None if g.result is None or g.result.diameter is None else g.result.diameter
            row["d"] = None if est is None else est.diameter
            row["sigma"] = None if est is None else est.uncertainty
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    seeds = sorted({r["seed"] for r in rows})
    found_ok = sum(all(r["found"] == GRASPS for r in rows if r["seed"] == s) for s in seeds)
    cut_ok = [r.get("cut_ok", False) for r in rows]
    print(f"session logs, nylon, {GRASPS} grasps of {', '.join(f'{d:.0f}' for d in DISKS_MM)} mm disks drawn per seed, "
          f"{len(seeds)} rigs (calibration with --frf dynamics)")
    print(f"grasps found = grasps run: {found_ok} of {len(seeds)} sessions; cuts at the open rest: "
          f"{sum(cut_ok)} of {len(cut_ok)}; sessions whose grasps' hinge factors disagree (session note): "
          f"{sum(any(r['disagree'] for r in rows if r['seed'] == s) for s in seeds)}")
    scored = [r for r in rows if r.get("d") is not None and r["d"] is not None]
    missing = len(rows) - len(scored)
    print("| reading | n | \\|error\\| median (worst) [mm] | within 2 sigma |")
    print("|---|---|---|---|")

    def line(name: str, errs: list[float], cover: list[bool] | None) -> None:
        if not errs:
            print(f"| {name} | 0 | - | - |")
            return
        share = "-" if cover is None else f"{statistics.mean(cover):.0%}"
        print(f"| {name} | {len(errs)} | {statistics.median(errs) / MM:.3f} ({max(errs) / MM:.3f}) | {share} |")

    for lo, hi, name in ((85.0, 95.0, "per grasp, all disks"), (85.0, 88.0, "  85-87 mm"),
                         (88.0, 95.0, "  89-95 mm")):
        sel = [r for r in scored if lo <= r["disk_mm"] <= hi and (hi == 95.0 or r["disk_mm"] < hi)]
        line(name, [abs(r["d"] - r["eff"]) for r in sel], [abs(r["d"] - r["eff"]) <= 2 * r["sigma"] for r in sel])
    print(f"grasps with no diameter: {missing} of {len(rows)}")
    both = [r for r in scored if r["alone"] is not None]
    dz = [abs(r["d"] - r["alone"]) / r["sigma"] for r in both]
    if dz:
        print(f"per grasp against the same run's samples analysed alone ({len(dz)} grasps): |difference| / stated "
              f"sigma median {statistics.median(dz):.2f}, worst {max(dz):.2f}; identical in "
              f"{sum(r['d'] == r['alone'] for r in both)}")
    line("whole log as one (no --per-grasp): its diameter against each grasp's disk",
         [abs(r["whole"] - r["eff"]) for r in rows if r["whole"] is not None], None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
