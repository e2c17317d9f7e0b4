"""What the proximal full-contact contact force's error is made of, on twin logs: one input at a time (issue 7 §5).

Run::

    python benchmarks/contact_force_budget.py                  # 20 seeds x 92-95 mm, default twin (~15 min, 2 cores)
    python benchmarks/contact_force_budget.py --first-seed 20  # seeds 20-39
    python benchmarks/contact_force_budget.py --seeds 3        # 3 seeds

Each (seed, disk) is the 1.5-period grasp of ``benchmarks/estimation_figures.py`` (the same rig
calibration, :func:`estimation_figures.calibrate_rig`) analysed by :func:`sensgrip.estimation.analyze`
with the nylon design; scored as there (``_score_forces``) is the proximal reading at the end of
clamping in full contact, > 0.2 N, against the locked finger's truth (the two fingers' mean once
both are locked).  Its chain (:func:`sensgrip.estimation.analyze._lock_inputs`, ``_read_lock``,
``_forces_at_lock``) is then run again from analyze's own intermediate results (the baseline must
give analyze's reading: checked) with one estimated input replaced by the twin's truth (read here
only; the estimator never sees it):

* ``F``: the true actuator force ``true_f_act_n`` for F^ (the encoder fit, the lock, the branch and
  the estimate read it);
* ``X``: the true slider position moved by the run's reading zero (median of reading - truth), for
  X less the encoder's fitted error;
* ``onset``: the proximal onset (which aligns X on the model) at the true first touch, on X less
  the encoder's error;
* ``lock``: the lock at the leading finger's true distal touch for the kink of X(F^): X there, and
  the true force there plus F^'s error averaged over +-0.1 mm of it (the kink's place true, F^'s
  systematic error kept);
* ``diameter``: the effective diameter (metadata) for the model's;
* ``hinge``: the twin's hinge factor for the one read at the lock (the branch is then fitted at it);
* ``delay``: the fingers' lag at the true touches (X less the encoder's error) for region I's width;
* ``creep``: the twin's creep offset ``true_creep_m`` for the free path's relaxation fit;
* ``disk k``: the twin's disk stiffness for the branch's fit; ``weight``: the twin's blocked
  creep weight for the branch's ``w`` (both through the branch fit's result);
* ``all``: every one of those at once (what is left is the model's own error: the lagging finger's
  approximation, the disk's lateral placement), and ``all but X``.

The chain takes the free path's hinge factor of both fingers from analyze's relaxation fit, as analyze
does (the lagging finger's free part, :func:`sensgrip.estimation.contact_forces.lagging_free_scale`);
no substitution replaces it.

For each reading the signed error with each substitution is printed; the "share" of an input is
how much of the baseline error it removes (|e| - |e_sub|).  The summary gives, over all readings
and over the worst quarter, the median and worst |error| with each substitution, how often each
input is the one that removes most, and the residual's correlation with the disk's lateral
placement (metadata ``placement_lateral_m``, which the drive cannot observe).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import statistics
import sys
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import Any
from unittest import mock

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402 - the same rig calibration, disks and scoring
from _seeds import rows_over_seeds  # noqa: E402

import sensgrip.estimation.analyze as an  # noqa: E402 - its chain, run again with one input true
from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.contact_forces import lock_from_branch  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, path_runs  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM, UM  # noqa: E402

#: the figures' disks that lock before the end of clamping (issue 7 §5: full contact)
DISKS_MM = tuple(d for d in sorted(set(ef.ONSET_DISKS_MM) | set(ef.SIZE_CAL_DISKS_MM) | set(ef.SIZE_NEW_DISKS_MM))
                 if 92.0 <= d <= 95.0)
#: least reference force scored [N] (estimation_figures._score_forces)
MIN_READING = 0.2
SUBSTITUTIONS = ("F", "X", "onset", "lock", "diameter", "hinge", "delay", "creep", "disk k", "weight")
COMBINED = ("all", "all but X", "all but hinge")


@dataclasses.dataclass(frozen=True)
class _Truth:
    """The twin's truth of one log, in the estimator's coordinates where it has one."""

    force: np.ndarray          # true actuator force [N]
    position: np.ndarray       # true X moved by the reading zero [m]
    onset_index: int           # first true proximal touch, clamping pass from the open gripper
    second_index: int          # the other finger's first true proximal touch
    lock_index: int            # the leading finger's first true distal touch on that pass
    diameter: float            # effective diameter [m]
    hinge: float               # hinge-stiffness factor [-]
    creep: np.ndarray          # creep offset [m]
    disk_k: float              # disk stiffness [N/m]
    weight: float              # blocked creep weight [-]
    placement: float           # lateral placement of the disk [m]


def _first(mask: np.ndarray, start: int) -> int:
    hit = np.flatnonzero(mask[start:])
    return -1 if hit.size == 0 else start + int(hit[0])


def truth_of_log(log: Any, res: Any) -> _Truth | None:
    """The truth on the clamping pass of the detected lock (None when a touch or the lock is missing)."""
    full = res.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    if full is None:
        return None
    pr, pl = log.ground_truth("true_f_proximal_n") > 0, log.ground_truth("true_f_proximal_l_n") > 0
    dr, dl = log.ground_truth("true_f_distal_n") > 0, log.ground_truth("true_f_distal_l_n") > 0
    # the closing the detector read (its onsets are on the pass from the open gripper; the end of
    # clamping, the largest X, may lie on the log's first, part-way pass, which starts in contact): after
    # the last sample before the detected lock with neither finger touching
    free = np.flatnonzero(~(pr | pl)[:full.index])
    if free.size == 0:
        return None
    a = int(free[-1]) + 1
    right, left = _first(pr, a), _first(pl, a)
    if right < 0 or left < 0:
        return None
    lead_right = right <= left
    onset, second = (right, left) if lead_right else (left, right)
    lock = _first(dr if lead_right else dl, a)
    if lock < 0:
        return None
    meta = log.ground_truth_metadata()
    imp = meta["imperfections"]
    x, xt = log.channel("x_act_m"), log.ground_truth("true_x_act_m")
    return _Truth(force=log.ground_truth("true_f_act_n"), position=xt + float(np.median(x - xt)),
                  onset_index=onset, second_index=second, lock_index=lock,
                  diameter=float(meta["disk"]["effective_diameter_m"]), hinge=float(imp["hinge_stiffness_scale"]),
                  creep=log.ground_truth("true_creep_m"), disk_k=float(meta["disk"]["stiffness_n_per_m"]),
                  weight=float(imp["creep_blocked_fraction"]), placement=float(meta["disk"]["placement_lateral_m"]))


@contextlib.contextmanager
def _patched(hinge: float | None, disk_k: float | None, weight: float | None) -> Iterator[None]:
    """analyze's hinge factor at the lock and branch fit with the truth in place of what they read."""
    with contextlib.ExitStack() as stack:
        if hinge is not None:
            real = an.hinge_scale_from_lock

            def hinge_true(*args: Any, **kw: Any) -> tuple[float, float]:
                return hinge, real(*args, **kw)[1]

            stack.enter_context(mock.patch.object(an, "hinge_scale_from_lock", hinge_true))
        if disk_k is not None or weight is not None:
            fit = an.fit_full_contact_branch

            def branch_true(*args: Any, **kw: Any) -> Any:
                got = fit(*args, **kw)
                if got is None:
                    return None
                return dataclasses.replace(got, stiffness=got.stiffness if disk_k is None else disk_k,
                                           drift_weight=got.drift_weight if weight is None else weight)

            stack.enter_context(mock.patch.object(an, "fit_full_contact_branch", branch_true))
        yield


def chain_reading(res: Any, cal: Any, model: GripperModel, truth: _Truth, use: frozenset[str]) -> tuple[float, float]:
    """The proximal force at the end of clamping from analyze's chain with the inputs in ``use`` true [N],
    and the hinge factor the chain used [-]."""
    pose = res.pose
    k_end = res.end_of_clamping
    t, i, x = res.t, res.current, res.position
    f = truth.force if "F" in use else res.force.force
    sf = res.force.sigma
    clamp = pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    full = pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    region = next(r for r in pose.transition_regions if r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING)
    delay = region.width
    drift, at_onset = res.relaxation.offset(t, x), res.relaxation_at_onset
    inputs = an._lock_inputs(x, f, sf, pose.pose, pose.path, onset_x=clamp.x, full_index=full.index,
                             finger_delay=delay, interval=res.interval, time=t, current=i, calibration=cal)
    xe = inputs.position  # X less the encoder's fitted error: the estimator's coordinate
    if "X" in use:
        xe = truth.position
        lock = lock_from_branch(xe, f, pose.path, full.index, window=res.interval, force_sigma=float(sf[full.index]))
        inputs = dataclasses.replace(inputs, position=xe, lock=lock, lock_error=None)
    if "onset" in use:
        inputs = dataclasses.replace(inputs, onset_x=float(xe[truth.onset_index]))
    if "lock" in use:
        # the kink's place true, F^'s own error there kept: the true force at the true touch plus F^ - F
        # averaged over +-0.1 mm of it on the pass (one sample's F^ past the lock rises by tens of mN per
        # micrometre of the disk's indentation, and carries its own noise)
        k = truth.lock_index
        a, b = next((a, b) for a, b, _ in path_runs(pose.path) if a <= k < b)
        near = np.zeros(xe.size, dtype=bool)
        near[a:b] = np.abs(xe[a:b] - xe[k]) < 0.1 * MM
        f_lock = float(truth.force[k] + np.mean(f[near] - truth.force[near]))
        inputs = dataclasses.replace(inputs, lock=(float(xe[k]), f_lock, float(sf[k])), lock_error=None)
    if "delay" in use:
        delay = float(xe[truth.second_index] - xe[truth.onset_index])
    drift_values = drift[0]
    if "creep" in use:
        drift_values = truth.creep
        at_onset = (float(truth.creep[clamp.index]), 0.0)
    d = res.diameter
    diameter = truth.diameter if "diameter" in use else d.diameter
    notes: list[str] = []
    with _patched(truth.hinge if "hinge" in use else None, truth.disk_k if "disk k" in use else None,
                  truth.weight if "weight" in use else None):
        rel = res.relaxation  # the free path's factor of both fingers, as analyze passes it
        lock = an._read_lock(inputs, f, pose.pose, pose.path, model, diameter, full_index=full.index,
                             finger_delay=delay, notes=notes, drift=drift_values, drift_at_onset=at_onset, current=i,
                             free_scale=(rel.hinge_scale, math.sqrt(max(rel.covariance[0][0], 0.0))))
        est = an._forces_at_lock(lock, f, sf, pose.pose, model, diameter, d.uncertainty or 0.0,
                                 finger_delay=delay, method="kinetostatic", notes=notes)
    return float(est.proximal[k_end]), lock.scale


def seed_budget(seed: int) -> list[dict[str, Any]]:
    """One row per scored proximal reading of one seed (or a row with ``failure``)."""
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed)
    model = GripperModel(load_design("nylon"))
    rows: list[dict[str, Any]] = []
    for dmm in DISKS_MM:
        log = run(Grasp(diameter=dmm * MM, periods=ef.PERIODS), backend, seed=seed)
        res = analyze(log, cal, design=model)
        entry = ef._force_entry(res, log)
        if "forces" not in entry:
            continue
        p, _, tp, td, tpl, tdl, sp, _ = entry["forces"]
        both = (td > 0) == (tdl > 0)
        ref = 0.5 * (tp + tpl) if both else (tp if td > 0 else tpl)
        if ref <= MIN_READING:
            continue
        row: dict[str, Any] = {"seed": seed, "disk_mm": dmm, "ref": ref, "est": p, "sigma": sp, "both": both}
        truth = truth_of_log(log, res)
        if truth is None or res.relaxation is None:
            rows.append(row | {"failure": "no true touch on the pass, or no relaxation fit"})
            continue
        row["placement_um"] = truth.placement / UM
        try:
            base, row["hinge_read"] = chain_reading(res, cal, model, truth, frozenset())
            if abs(base - p) > 1e-9:
                rows.append(row | {"failure": f"the chain gives {base:.6f} N, analyze {p:.6f} N"})
                continue
            sets = {name: frozenset({name}) for name in SUBSTITUTIONS}
            sets.update({name: frozenset(SUBSTITUTIONS) - {name[len("all but "):]} for name in COMBINED[1:]})
            sets["all"] = frozenset(SUBSTITUTIONS)
            row["hinge_true"] = truth.hinge
            row["sub"] = {}
            for name, use in sets.items():
                got, scale = chain_reading(res, cal, model, truth, use)
                row["sub"][name] = (got - ref) / ref
                if name == "all but hinge":
                    row["hinge_all_but"] = scale
        except Exception as exc:  # noqa: BLE001 - a benchmark counts failures, it does not hide them
            rows.append(row | {"failure": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append(row)
    return rows


def report(rows: list[dict[str, Any]]) -> list[str]:
    out: list[str] = []
    # a reading whose decomposition failed part way keeps the substitutions it got; it is not scored
    failed = [r for r in rows if "failure" in r]
    ok = [r for r in rows if "sub" in r and "failure" not in r]
    names = SUBSTITUTIONS + COMBINED
    out.append(f"# proximal full-contact readings (> {MIN_READING} N, end of clamping): {len(ok)} scored, "
               f"{len(failed)} not decomposed")
    for r in failed:
        out.append(f"  seed {r['seed']} {r['disk_mm']:g} mm: {r['failure']}")
    out.append("\nper reading, signed error (estimate - truth) / truth with each input true:")
    head = f"{'seed':>4} {'disk':>4} {'ref N':>6} {'sig %':>5} {'plc um':>6} {'s':>6} {'s*':>6} {'base':>6} " + " ".join(
        f"{n:>9}" for n in names)
    out.append(head)
    ok.sort(key=lambda r: -abs((r["est"] - r["ref"]) / r["ref"]))
    for r in ok:
        e0 = (r["est"] - r["ref"]) / r["ref"]
        out.append(f"{r['seed']:>4} {r['disk_mm']:>4g} {r['ref']:6.3f} {r['sigma'] / r['ref']:5.1%} "
                   f"{r['placement_um']:6.1f} {r['hinge_read']:6.3f} {r['hinge_all_but']:6.3f} {e0:+6.1%} " + " ".join(f"{r['sub'][n]:+9.1%}" for n in names))
    if not ok:
        return out
    worst = ok[:max(1, len(ok) // 4)]
    for label, group in (("all readings", ok), (f"the worst quarter ({len(worst)})", worst)):
        out.append(f"\n## {label}: |error| median (worst)")
        base = [abs(r["est"] - r["ref"]) / r["ref"] for r in group]
        out.append(f"  {'estimate as it is':<22} {ef._mw(base, '.1%')}")
        for n in names:
            out.append(f"  {n + ' true':<22} {ef._mw([abs(r['sub'][n]) for r in group], '.1%')}   share removed: median "
                       f"{statistics.median(abs((r['est'] - r['ref']) / r['ref']) - abs(r['sub'][n]) for r in group):+.2%}")
        top = {n: 0 for n in SUBSTITUTIONS}
        for r in group:
            e0 = abs(r["est"] - r["ref"]) / r["ref"]
            top[max(SUBSTITUTIONS, key=lambda n: e0 - abs(r["sub"][n]))] += 1
        out.append("  the input whose truth removes most, count: "
                   + ", ".join(f"{n} {c}" for n, c in sorted(top.items(), key=lambda kv: -kv[1]) if c))
    base = np.array([(r["est"] - r["ref"]) / r["ref"] for r in ok])
    rest = np.array([r["sub"]["all"] for r in ok])
    plc = np.array([r["placement_um"] for r in ok])
    if len(ok) >= 3 and np.ptp(plc) > 0:
        out.append(f"\ncorrelation with the lateral placement (unobservable): estimate r = "
                   f"{np.corrcoef(base, plc)[0, 1]:+.2f}, all inputs true r = {np.corrcoef(rest, plc)[0, 1]:+.2f}")
    for dmm in DISKS_MM:
        group = [r for r in ok if r["disk_mm"] == dmm]
        if len(group) < 3:  # no correlation from fewer
            continue
        e = np.array([(r["est"] - r["ref"]) / r["ref"] for r in group])
        s_read = np.array([r["hinge_read"] / r["hinge_true"] - 1.0 for r in group])
        s_star = np.array([r["hinge_all_but"] / r["hinge_true"] - 1.0 for r in group])
        p = np.array([r["placement_um"] for r in group])
        out.append(f"{dmm:g} mm ({len(group)}): signed error median {np.median(e):+.1%} ({e.min():+.1%} .. {e.max():+.1%}); "
                   f"hinge factor read / true - 1: {np.median(s_read):+.2%} ({s_read.min():+.2%} .. {s_read.max():+.2%}), "
                   f"with every other input true (s*) {np.median(s_star):+.2%} ({s_star.min():+.2%} .. "
                   f"{s_star.max():+.2%}); r(error, placement) = {np.corrcoef(e, p)[0, 1]:+.2f}, "
                   f"r(error, s - 1) = {np.corrcoef(e, s_read)[0, 1]:+.2f}")
    z = np.array([abs(r["est"] - r["ref"]) / r["sigma"] for r in ok])
    out.append(f"stated sigma: median {statistics.median(r['sigma'] / r['ref'] for r in ok):.1%} of the reading; "
               f"within 1 sigma {float(np.mean(z <= 1.0)):.0%}, within 2 sigma {float(np.mean(z <= 2.0)):.0%}")
    return out


def main(argv: list[str] | None = None) -> int:
    args, rows = rows_over_seeds(__doc__, seed_budget, argv)
    seeds = args.seed_range
    print(f"# contact-force error budget, default twin, seeds {seeds.start}-{seeds.stop - 1}, disks "
          f"{' / '.join(f'{d:g}' for d in DISKS_MM)} mm")
    print("\n".join(report(rows)))
    return 0

if __name__ == "__main__":
    sys.exit(main())
