"""Would a measured relaxation time bring the model's diameter to 0.02 mm?  (issue 7 §4b, a study)

The model-based diameter removes the hinges' relaxation offset at the first touch, fitted to the
log's own free path (:func:`sensgrip.estimation.relaxation.fit_free_relaxation`).  One grasp log
at one drive frequency leaves the relaxation time tau to ~30 % (that module's notes), and the
notes name the cure: tau measured once per gripper, "e.g. with a step-and-hold".  This study
tries it on the twin, reading only what a rig measures:

1. a step-and-hold log of the free gripper (no disk; the current ramps in 2 s between -0.3 and
   0.5 A and holds each level 30 s, twice): the free-path fit on it gives tau and its 1-sigma;
2. each grasp (88-95 mm) of the same rig analysed as ``sensgrip analyze --design`` does, and the
   offset at the clamping onset re-read two ways with that tau: the free-path fit with tau held,
   and the clamp/release shift of the onsets (:func:`~sensgrip.estimation.relaxation.offset_from_onset_shift`,
   rested hinges at the log's start, true on the twin's first run);
3. each offset against the twin's creep at the onset sample, and each diameter against the
   twin's effective diameter (truth: the benchmark's, never the estimator's).

Run::

    python benchmarks/relaxation_hold.py             # 20 rigs x 5 disks
    python benchmarks/relaxation_hold.py --seeds 6   # quicker

Prints tau against the twin's, and the offset and diameter errors (median, worst) of the three
ways.  It changes nothing in sensgrip: it is the evidence for the decision not to add a
step-and-hold experiment yet.  Measured (20 rigs, 111 s): tau 5.15 s median against the twin's
5 s, but 4.47-79 s, the fit falling into a long-tau basin (tau beyond the holds reads as a
constant offset) on 2 of 20 rigs; wider levels (-0.6/0.8 A) or 60 s holds give 4-6 % median and
3 rigs in that basin.  Diameter (100 logs): 36.1 (worst 124) um as analyze is, 36.3 (worst 1169)
um with tau held, 22.7 (worst 214) um through the shift: the median improves, the worst does
not, and the disk's lateral placement (~18-20 um with an exact tau, benchmarks/diameter_errors.py)
stays.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path as FilePath
from typing import Any

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402  (the benchmark's rigs and calibration)

from sensgrip.commands import CommandProfile  # noqa: E402
from sensgrip.design import load_design  # noqa: E402
from sensgrip.errors import InputError, ObjectSizeError, SolverError  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.force import estimate_force_with_uncertainty  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.estimation.relaxation import fit_free_relaxation, offset_from_onset_shift  # noqa: E402
from sensgrip.estimation.size import diameter_from_model  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the hold levels [A] and their durations [s]; 2 s raised-cosine ramps between them (a step
#: would ring the 3 %-damped stage to twice its travel)
HOLD_LEVELS = ((-0.3, 30.0), (0.5, 30.0), (-0.3, 30.0), (0.5, 30.0))
RAMP_S = 2.0
RATE_HZ = 1000.0
DISKS_MM = (88.0, 90.0, 92.0, 94.0, 95.0)


def hold_profile() -> CommandProfile:
    """The step-and-hold command of the free gripper (no disk)."""
    parts, prev = [], 0.0
    n_ramp = int(RAMP_S * RATE_HZ)
    for level, duration in HOLD_LEVELS:
        parts.append(prev + (level - prev) * 0.5 * (1.0 - np.cos(np.pi * np.arange(n_ramp) / n_ramp)))
        parts.append(np.full(int(duration * RATE_HZ), level))
        prev = level
    return CommandProfile("hold", "current", RATE_HZ, np.concatenate(parts), gripper_coupled=True,
                          disk_diameter=None, description={"name": "hold"})


def one_rig(seed: int) -> dict[str, Any]:
    """tau from the rig's hold log, and per disk the offsets and diameters of the three ways."""
    backend = ef.backend_for("default")
    model = GripperModel(load_design("nylon"))
    cal = ef.calibrate_rig("default", backend, seed)
    log = backend.execute(hold_profile(), seed=seed)
    t, x = log.time, log.channel("x_act_m")
    fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), x, t)
    hold = fit_free_relaxation(t, x, fe.force, np.ones(t.size, dtype=bool), model, label_paths(x))
    tau = hold.time_constant
    tau_sd = tau * math.sqrt(hold.covariance[3][3])  # the covariance is of ln tau
    out: dict[str, Any] = {"seed": seed, "tau": tau, "tau_sd": tau_sd, "disks": []}
    for d in DISKS_MM:
        g = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        res = analyze(g, cal, design=model)
        on = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
        rel = res.pose.onset(Pose.HALF_CONTACT, Path.RELEASING)
        if on is None or rel is None or res.relaxation_at_onset is None or res.diameter is None:
            out["disks"].append({"d": d, "missing": True})
            continue
        eff = float(g.ground_truth_metadata()["disk"]["effective_diameter_m"])
        creep = float(g.ground_truth("true_creep_m")[on.index])
        entry: dict[str, Any] = {"d": d, "creep": creep, "eff": eff,
                                 "now": (res.relaxation_at_onset[0], res.diameter.diameter)}
        ways = {}
        try:
            held = fit_free_relaxation(res.t, res.position, res.force.force, res.pose.pose == Pose.NO_CONTACT,
                                       model, res.pose.path, tau_bounds=(tau * (1 - 1e-4), tau * (1 + 1e-4)))
            ways["held"] = held.offset_at(res.t, res.position, on.index)
        except (InputError, SolverError) as exc:
            entry["held_failed"] = str(exc)
        try:
            sh = offset_from_onset_shift(res.t, res.position, on.index, rel.index, rel.x - on.x,
                                         math.hypot(on.uncertainty, rel.uncertainty), tau, tau_sd)
            ways["shift"] = (sh.offset, sh.uncertainty)
        except InputError as exc:
            entry["shift_failed"] = str(exc)
        for name, (off, sd) in ways.items():
            try:
                diam = diameter_from_model(on.x - off, math.hypot(on.uncertainty, sd), model).diameter
            except ObjectSizeError:
                diam = math.nan
            entry[name] = (off, diam)
        out["disks"].append(entry)
    return out


def _mw(values: list[float]) -> str:
    """|values| as 'median (worst)' in um, the failed (NaN) ones left out (estimation_figures' format)."""
    return ef._mw([abs(u) for u in values if math.isfinite(u)], ".1f", 1e6)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (seeds 0..n-1)")
    ns = ap.parse_args(argv)
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(min(ns.seeds, os.cpu_count() or 1)) as pool:
        rigs = pool.map(one_rig, range(ns.seeds))
    true_tau = ef.backend_for("default").config.imperfections.creep_time_constant
    taus = np.array([r["tau"] for r in rigs])
    z = np.array([(r["tau"] - true_tau) / r["tau_sd"] for r in rigs])
    print(f"# relaxation time from a step-and-hold log ({ns.seeds} rigs x {len(DISKS_MM)} disks)\n")
    print(f"tau from the hold log: median {np.median(taus):.2f} s, range {taus.min():.2f}-{taus.max():.2f} s "
          f"(twin {true_tau:g} s); |error| median {np.median(np.abs(taus - true_tau)) / true_tau:.0%}, worst "
          f"{np.max(np.abs(taus - true_tau)) / true_tau:.0%}; within 2 sigma {np.mean(np.abs(z) <= 2):.0%}\n")
    disks = [e for r in rigs for e in r["disks"] if not e.get("missing")]
    missing = sum(1 for r in rigs for e in r["disks"] if e.get("missing"))
    print("| offset at the clamping onset | offset - twin's creep [um of X] | diameter - effective [um] |")
    print("|---|---|---|")
    for name, label in (("now", "free-path fit, tau free (what analyze does)"),
                        ("held", "free-path fit, tau held at the hold log's"),
                        ("shift", "clamp/release shift, the hold log's tau")):
        have = [e for e in disks if name in e]
        print(f"| {label} ({len(have)} logs) | {_mw([e[name][0] - e['creep'] for e in have])} | "
              f"{_mw([e[name][1] - e['eff'] for e in have])} |")
    fails = sum(1 for e in disks if "held_failed" in e or "shift_failed" in e)
    print(f"\n{missing} logs without both onsets or a diameter; {fails} with a way that failed "
          f"(wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
