"""A robot's session of short one-way grasps (a grasp controller's closings), analysed grasp by grasp.

``benchmarks/session_grasps.py`` runs :class:`sensgrip.experiments.Session`: every grasp a slow
half-cosine closing and opening (Experiment 2's speed), each from rested hinges.  A robot's grasps
are not like that: a controller closes at a set speed until the touch, ramps to a force, holds
and opens fast, grasp after grasp, the hinges' creep carried from one into the next.  Here each
seed is a rig calibrated on its own Experiment 1 with the stage dynamics of its own chirp (the
README's recipe, ``sensgrip calibrate --frf``), driving :func:`sensgrip.online.controller.run_grasp`
(2 N, 2 mm/s, open at -0.5 A, release at 1 A/s) on one :class:`sensgrip.twin.stepper.StepTwin`
four times, the disk changed while the gripper is open (:meth:`~sensgrip.twin.stepper.StepTwin.give_way`:
disks drawn from 85-95 mm, each made and placed as the twin makes a run's disk).  The one log is
analysed with ``analyze_grasps`` (nylon design, model inverse) and scored against each grasp's disk
as made (its effective diameter, the twin's truth):

* the cut: grasps found against grasps run;
* the per-grasp diameter: |error| median and worst, the stated sigma median and worst, the share
  within 2 stated sigma;
* the relaxation fit's hinge factor g per grasp (the twin's hinges are 1.2x the model's), and the
  sessions whose grasps' g disagree beyond chance (``analyze_grasps``' session note);
* the clamping onsets, half and full contact, against the twin's true X where the first proximal
  (distal) phalanx touches on the clamping pass from the open gripper, and the releasing onsets (the
  lift-offs, :mod:`sensgrip.estimation.pose`, "Fast releases") against the true X where the last one
  loses contact on the releasing pass from the grasp to the open gripper: |error| median and worst, the
  stated sigma, the share within 2 stated sigma, the onsets missed and how many of those a note of the
  grasp's says.

Run::

    python benchmarks/session_robot_grasps.py              # 20 seeds
    python benchmarks/session_robot_grasps.py --seeds 4
"""

from __future__ import annotations

import math
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from _seeds import rows_over_seeds  # noqa: E402
from session_grasps import DISKS_MM, GRASPS, seed_rig  # noqa: E402

from sensgrip.commands import CommandProfile  # noqa: E402
from sensgrip.estimation.pose import Path, Pose  # noqa: E402
from sensgrip.estimation.session import analyze_grasps  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp  # noqa: E402
from sensgrip.online.monitor import Monitor  # noqa: E402
from sensgrip.twin.simulate import TwinConfig, twin_disk  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the controller's grasp: 2 N at 2 mm/s (benchmarks/grasp_controller.py's), its other defaults
SETTINGS = GraspSettings(force=2.0)
#: a stated sigma above this is listed grasp by grasp [m]: twice the robot sessions' median after the
#: missed-release fix (0.115 mm), well below the old +-0.4-0.7 mm
LOOSE_SIGMA = 0.25 * MM
#: a releasing branch is the one the detector searches when it reaches this close to the grasp's open
#: end [m] (the detector's default interval, sensgrip.estimation.pose.detect_contact_onsets)
SEARCHED_REACH = 0.2 * MM
#: the onset target the releasing onsets are counted against [m] (sensgrip.estimation.pose.BIN_STEP's
#: "0.02 mm onset target")
ONSET_TARGET = 0.02 * MM
#: the channels that say a phalanx of either finger touches, per pose entered
TOUCH_CHANNELS = {Pose.HALF_CONTACT: ("true_f_proximal_n", "true_f_proximal_l_n"),
                  Pose.FULL_CONTACT: ("true_f_distal_n", "true_f_distal_l_n")}


def true_touches(log, span: slice, codes: np.ndarray, path: Path) -> dict[Pose, float | None]:
    """The twin's true X [m] where the grasp's clamping pass from the open gripper first touches (its
    releasing pass to the open gripper last touches: the lift-off) with a proximal / a distal phalanx, on the
    branch the detector searches; None: no such touch.  Either is the least true X of the branch's touching
    samples."""
    code = 1 if path == Path.CLAMPING else -1
    x = log.channel("x_act_m")[span]
    xt = log.ground_truth("true_x_act_m")[span]
    searched = np.zeros(codes.size, dtype=bool)
    cut = np.flatnonzero(np.diff(codes)) + 1
    for a, e in zip(np.r_[0, cut], np.r_[cut, codes.size]):
        searched[a:e] = codes[a] == code and float(x[a:e].min()) <= float(x.min()) + SEARCHED_REACH
    out = {}
    for pose, channels in TOUCH_CHANNELS.items():
        touch = np.zeros(codes.size, dtype=bool)
        for ch in channels:
            touch |= log.ground_truth(ch)[span] > 0.0
        m = searched & touch
        out[pose] = float(np.min(xt[m])) if m.any() else None
    return out


def robot_session(config: TwinConfig, calibration, gripper: GripperModel, diameters: tuple[float, ...],
                  seed: int) -> tuple[object, list[float], list[str]]:
    """One StepTwin driven by ``run_grasp`` once per disk, the disk changed while open: the log, each
    grasp's effective diameter [m] (truth) and each grasp's outcome."""
    twin = StepTwin(config, diameters[0], seed=seed, initial_current=SETTINGS.open_current)
    eff, outcome = [], []
    for k, d in enumerate(diameters):
        if k:
            # the next disk as the twin makes a run's disk (its shape error, its placement)
            profile = CommandProfile("closed-loop", "current", SETTINGS.rate_hz, np.zeros(2), gripper_coupled=True,
                                     disk_diameter=d, repetition=k)
            twin.give_way(twin.time, twin_disk(profile, config, twin.entropy))
        report = run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper)), SETTINGS)
        eff.append(float(twin.disk.diameter))
        outcome.append("detected" if report.detected else "no contact")
    return twin.log(), eff, outcome


def seed_rows(seed: int) -> list[dict]:
    """One row per grasp of the seed's robot session."""
    backend, gripper, cal, disks = seed_rig(seed)
    log, eff, outcome = robot_session(backend.config, cal, gripper, disks, seed)
    grasps, notes = analyze_grasps(log, cal, design=gripper)
    disagree = any("hinge factors disagree" in n for n in notes)
    rows = []
    for k, d in enumerate(disks):
        row = {"seed": seed, "disk_mm": d / MM, "eff": eff[k], "found": len(grasps), "outcome": outcome[k],
               "disagree": disagree}
        if len(grasps) == len(disks) and grasps[k].result is not None:
            res = grasps[k].result
            est = res.diameter
            row["d"] = None if est is None else est.diameter
            row["sigma"] = None if est is None else est.uncertainty
            if res.relaxation is not None:
                row["g"] = res.relaxation.hinge_scale
                row["g_sigma"] = math.sqrt(max(res.relaxation.covariance[0][0], 0.0))
            for path in Path:
                truth = true_touches(log, grasps[k].span.samples, res.pose.path, path)
                for pose, word in ((Pose.HALF_CONTACT, "half"), (Pose.FULL_CONTACT, "full")):
                    o = res.pose.onset(pose, path)
                    said = (f"no {path.value} {word}-contact onset", f"no {path.value} onset searched")
                    row[f"{path.value}_{word}"] = (truth[pose], None if o is None else o.x,
                                                   None if o is None else o.uncertainty,
                                                   next((n for n in res.notes if n.startswith(said)), None),
                                                   res.pose.onset(pose, Path.CLAMPING) is not None)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_rows, argv)
    seeds = sorted({r["seed"] for r in rows})
    found_ok = sum(all(r["found"] == GRASPS for r in rows if r["seed"] == s) for s in seeds)
    disks = ", ".join(f"{d:.0f}" for d in DISKS_MM)
    print(f"robot sessions, nylon, {GRASPS} controller grasps ({SETTINGS.force:g} N, {SETTINGS.speed / MM:g} mm/s) of "
          f"{disks} mm disks drawn per seed, {len(seeds)} rigs (calibration with --frf dynamics); controller "
          f"outcomes: {sum(r['outcome'] == 'detected' for r in rows)} of {len(rows)} detected")
    print(f"grasps found = grasps run: {found_ok} of {len(seeds)} sessions; sessions whose grasps' hinge factors "
          f"disagree (session note): {sum(any(r['disagree'] for r in rows if r['seed'] == s) for s in seeds)}")
    scored = [r for r in rows if r.get("d") is not None]
    print(f"grasps with no diameter: {len(rows) - len(scored)} of {len(rows)}")
    print("| grasps | n | \\|error\\| median (worst) [mm] | stated sigma median (worst) [mm] | within 2 sigma |")
    print("|---|---|---|---|---|")
    for lo, hi, name in ((85.0, 95.0, "all disks"), (85.0, 88.0, "85-87 mm"), (88.0, 95.0, "89-95 mm")):
        sel = [r for r in scored if lo <= r["disk_mm"] <= hi and (hi == 95.0 or r["disk_mm"] < hi)]
        if not sel:
            print(f"| {name} | 0 | - | - | - |")
            continue
        err = [abs(r["d"] - r["eff"]) for r in sel]
        sig = [r["sigma"] for r in sel]
        cover = statistics.mean(abs(r["d"] - r["eff"]) <= 2 * r["sigma"] for r in sel)
        print(f"| {name} | {len(sel)} | {statistics.median(err) / MM:.3f} ({max(err) / MM:.3f}) | "
              f"{statistics.median(sig) / MM:.3f} ({max(sig) / MM:.3f}) | {cover:.0%} |")
    loose = sorted((r for r in scored if r["sigma"] > LOOSE_SIGMA), key=lambda r: -r["sigma"])
    print(f"grasps stated looser than {LOOSE_SIGMA / MM:g} mm: {len(loose)}" + "".join(
        f"; seed {r['seed']} {r['disk_mm']:.0f} mm: {(r['d'] - r['eff']) / MM:+.3f} +- {r['sigma'] / MM:.3f} mm, g "
        + (f"{r['g']:.3f} +- {r['g_sigma']:.3f}" if "g" in r else "not fitted") for r in loose[:8]))
    none = [r for r in rows if r.get("d") is None]
    if none:
        print("no diameter: " + "; ".join(f"seed {r['seed']} {r['disk_mm']:.0f} mm ({r['outcome']})" for r in none))
    gs = [r for r in rows if "g" in r]
    if gs:
        g = [r["g"] for r in gs]
        print(f"relaxation fit's hinge factor g ({len(gs)} grasps; the twin's 1.2): median {statistics.median(g):.3f}, "
              f"range {min(g):.3f}..{max(g):.3f}, stated sigma median {statistics.median(r['g_sigma'] for r in gs):.3f}")
    for path in Path:
        onset_figures(rows, path)
    return 0


def onset_figures(rows: list[dict], path: Path) -> None:
    """One path's onsets' table (module notes)."""
    against = "first touch" if path == Path.CLAMPING else "lift-off"
    print(f"{path.value} onsets against the twin's true {against} (the grasps with a diameter's analysis):")
    print("| pose | true onsets | found | \\|error\\| median (worst) [mm] | within 0.02 mm | stated sigma median (worst) "
          "[mm] | within 2 sigma | missed (noted) | onsets without a touch |")
    print("|---|---|---|---|---|---|---|---|---|")
    for word in ("half", "full"):
        cells = [r[f"{path.value}_{word}"] for r in rows if f"{path.value}_{word}" in r]
        real = [c for c in cells if c[0] is not None]
        found = [c for c in real if c[1] is not None]
        missed = [c for c in real if c[1] is None]
        false = [c for c in cells if c[0] is None and c[1] is not None]
        if found:
            err = [abs(c[1] - c[0]) for c in found]
            sig = [c[2] for c in found]
            cover = statistics.mean(abs(c[1] - c[0]) <= 2 * c[2] for c in found)
            fig = (f"{statistics.median(err) / MM:.3f} ({max(err) / MM:.3f}) | "
                   f"{statistics.mean(e <= ONSET_TARGET for e in err):.0%} | {statistics.median(sig) / MM:.3f} "
                   f"({max(sig) / MM:.3f}) | {cover:.0%}")
        else:
            fig = "- | - | - | -"
        print(f"| {word} contact | {len(real)} | {len(found)} | {fig} | {len(missed)} ({sum(c[3] is not None for c in missed)}) | "
              f"{len(false)} |")
        unseen = sum(not c[4] for c in missed)
        if unseen and path == Path.RELEASING:
            print(f"  ({unseen} of the {len(missed)} missed {word}-contact onsets follow a clamping pass whose "
                  f"{word}-contact onset was not detected either: the detector has no sign of that contact to note)")
    key = {w: f"{path.value}_{w}" for w in ("half", "full")}
    said = [(r["seed"], r["disk_mm"], r[key[w]][3]) for r in rows for w in ("half", "full")
            if key[w] in r and r[key[w]][3] is not None]
    for seed, disk, note in said[:6]:
        print(f"noted, seed {seed} {disk:.0f} mm: {note}")
    wrong = [(r["seed"], r["disk_mm"], w, r[key[w]]) for r in rows for w in ("half", "full")
             if key[w] in r and None not in r[key[w]][:3] and abs(r[key[w]][1] - r[key[w]][0]) > 2 * r[key[w]][2]]
    if wrong:
        print("outside 2 sigma: " + "; ".join(f"seed {s} {d:.0f} mm {w}: {(c[1] - c[0]) / MM:+.3f} +- {c[2] / MM:.3f} mm"
                                              for s, d, w, c in wrong[:10]))


if __name__ == "__main__":
    raise SystemExit(main())
