"""Issue 7 figures owned by "size": object diameter, contact forces, III.H shifts, III.A spread.

Run::

    python benchmarks/size_force_figures.py            # 20 seeds (~10 min on 2 cores)
    python benchmarks/size_force_figures.py --quick    # 3 seeds
    python benchmarks/size_force_figures.py --seeds 40 --jobs 2

Prints a markdown table (figure | thesis | twin: median / worst | target | reached) and notes.
Every log comes from the public API (``TwinBackend().execute(profile, seed=s)``, the path
``sensgrip twin ...`` takes).  Estimates read only measured channels (``Log.channel``): ``t_s``,
``i_vcm_a``, ``x_act_m`` (and ``load_mass_kg`` for the calibration); truth is read through
``Log.ground_truth`` and the metadata's ``effective_diameter_m`` only to score.

Pipeline per seed (one seed = one twin: its amplifier, its disks' shape errors):

1. Experiment 1 -> :func:`sensgrip.estimation.calibration_file.calibrate_log` -> F̂ with its sigma
   (:func:`sensgrip.estimation.force.estimate_force_with_uncertainty`).
2. Experiment 2 (two periods) on each disk.  The proximal onset used is the first clamping onset
   after the first proximal release (the first period starts from the 0.5 A bias, possibly in
   contact, and the hinges' creep has not reached its periodic state yet).  Onsets and poses come from est's
   ``detect_contact_onsets`` when it is on this branch; otherwise from the twin's truth (the
   first sample with a true proximal contact force, at the *measured* X), and the table says so.
3. Diameter by (a) the III.E regression fitted on the calibration disks 90/92/94 mm (repetitions
   0 and 2 of the seed: two runs per disk), evaluated on repetition 1 of the calibration disks and
   on the other disks: a straight line on the nominal diameters (the thesis's way), a straight
   line and a parabola on the calibration disks' measured (effective) diameters; and by (b) the
   model's inverse, no calibration.  Error against the
   twin's effective diameter.
4. Contact forces of the right finger (the first to touch) by the kinetostatic model, with the
   hinge factor from the force at the distal onset, and by the pivot statics, against
   ``true_f_proximal_n`` / ``true_f_distal_n`` in the right finger's full contact, on readings of
   at least 0.5 N (the relative error of a reading near zero says nothing).
5. III.H shifts from :func:`sensgrip.estimation.hysteresis.onset_shifts`; III.A from
   :func:`sensgrip.estimation.hysteresis.repeatability` on the 14 repetitions of 94 mm.

Twin variants (the error budget): ``default`` (all imperfections), ``no creep`` (hinge
relaxation off), ``no creep, exact zero`` (also no per-run encoder offset) and ``symmetric
fingers`` (no 0.78 mm finger tolerance).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.devices.encoder import EncoderParams
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.contact_forces import estimate_contact_forces, hinge_scale_from_lock
from sensgrip.estimation.force import estimate_force_with_uncertainty
from sensgrip.estimation.hysteresis import onset_shifts, repeatability
from sensgrip.estimation.size import diameter_from_model, diameter_from_regression, fit_size_model
from sensgrip.experiments import Calibration, Grasp, Repeatability, run, split_runs
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel, Pose
from sensgrip.twin import Imperfections
from sensgrip.units import MM

try:  # est's detector (issue 7, section 3); absent until wip-est is merged
    from sensgrip.estimation.pose import detect_contact_onsets
except ImportError:  # pragma: no cover - depends on the branch
    detect_contact_onsets = None

CALIBRATION_DISKS_MM = (90.0, 92.0, 94.0)
OTHER_DISKS_MM = (85.0, 88.0, 95.0)
CALIBRATION_REPETITIONS = (0, 2)
GRASP = Grasp(periods=2.0)
PERIOD = 2 * math.pi / GRASP.angular_frequency
#: thesis figures
THESIS_DIAMETER_ERROR_MM = 0.13  # III.E
TARGET_DIAMETER_MM = 0.02  # issue 7
TARGET_FORCE_REL = 0.02  # issue 7 (the thesis claims 2 %, never validated)
THESIS_SHIFT_MM = (0.5, 0.05)  # III.H, Fig. 18: region I, region II
THESIS_SPREAD_MM, THESIS_SPREAD_N = 0.018, 0.0079  # III.A
MIN_READING = 0.5  # [N] contact forces scored from this reading up

VARIANTS = {
    "default": {},
    "no creep": {"imperfections": Imperfections(creep_fraction=0.0)},
    "no creep, exact zero": {"imperfections": Imperfections(creep_fraction=0.0),
                             "encoder": EncoderParams(repeat_offset_std=0.0)},
    "symmetric fingers": {"imperfections": Imperfections(finger_onset_spread=0.0)},
}


@dataclass
class Onsets:
    """What the estimators get from the pose detection of one log."""

    proximal: tuple[float, float, float] | None  # (x, sigma, t) of the chosen clamping proximal onset
    distal_index: int | None  # sample of the following clamping distal onset
    pose: np.ndarray  # per-sample pose code (right finger)
    all: tuple  # every onset (for III.H)
    source: str


def _truth_onsets(log: Log) -> Onsets:
    """Stand-in for est's detector: the twin's true right-finger contacts at the measured X."""
    x = log.channel("x_act_m")
    fp, fd = log.ground_truth("true_f_proximal_n") > 0, log.ground_truth("true_f_distal_n") > 0
    pose = np.where(fp & fd, Pose.FULL_CONTACT, np.where(fp, Pose.HALF_CONTACT, Pose.NO_CONTACT)).astype(np.int64)
    t = log.time
    found = []
    for code, on in ((Pose.HALF_CONTACT, fp), (Pose.FULL_CONTACT, fd)):
        for k in np.flatnonzero(np.diff(on.astype(np.int8)) != 0) + 1:
            found.append(_TruthOnset(code, "clamping" if on[k] else "releasing", float(x[k]), float(t[k]), 1e-6, int(k)))
    found.sort(key=lambda o: o.t)
    return _choose(found, pose, "twin truth (est's detector not on this branch)")


@dataclass(frozen=True)
class _TruthOnset:
    pose: Pose
    path: str
    x: float
    t: float
    uncertainty: float
    index: int


def _path(o: Any) -> str:
    return str(getattr(o.path, "value", o.path))


def _choose(onsets: list, pose: np.ndarray, source: str) -> Onsets:
    """The first clamping proximal onset after the first proximal release (the second period's
    clamp: the hinges' creep has reached its periodic state), and the distal onset after it."""
    release = next((o for o in onsets if int(o.pose) == Pose.HALF_CONTACT and _path(o) == "releasing"), None)
    t0 = -math.inf if release is None else release.t
    prox = next((o for o in onsets if int(o.pose) == Pose.HALF_CONTACT and _path(o) == "clamping" and o.t > t0), None)
    dist = None
    if prox is not None:
        dist = next((o for o in onsets if int(o.pose) == Pose.FULL_CONTACT and _path(o) == "clamping"
                     and o.t > prox.t), None)
    return Onsets(None if prox is None else (prox.x, prox.uncertainty, prox.t), None if dist is None else dist.index,
                  pose, tuple(onsets), source)


def detect(log: Log, force: np.ndarray) -> Onsets:
    if detect_contact_onsets is None:
        return _truth_onsets(log)
    res = detect_contact_onsets(log.time, force, log.channel("x_act_m"))
    return _choose(list(res.onsets), np.asarray(res.pose, dtype=np.int64), "est's detect_contact_onsets")


def _backend(variant: str) -> TwinBackend:
    return TwinBackend(**VARIANTS[variant])


def _grasp(backend: TwinBackend, d_mm: float, seed: int, repetition: int = 0) -> Log:
    return backend.execute(dataclasses.replace(GRASP, diameter=d_mm * MM).profile(repetition=repetition), seed=seed)


def seed_figures(args: tuple[str, int]) -> dict[str, Any]:
    """Every number of one seed on one twin variant."""
    variant, seed = args
    backend = _backend(variant)
    model = GripperModel(load_design("nylon"))
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    out: dict[str, Any] = {"diam": {}, "force": [], "shift": [], "source": ""}
    onsets_cal, d_nom, d_eff = [], [], []
    for d in CALIBRATION_DISKS_MM:  # calibration runs: repetitions 0 and 2 (1 is the test run)
        for rep in CALIBRATION_REPETITIONS:
            log = _grasp(backend, d, seed, rep)
            fe = estimate_force_with_uncertainty(cal, log.channel("i_vcm_a"), log.channel("x_act_m"))
            on = detect(log, fe.force)
            if on.proximal is not None:
                onsets_cal.append(on.proximal)
                d_nom.append(d * MM)
                d_eff.append(float(log.metadata["disk"]["effective_diameter_m"]))
    fits = {}
    if len(set(d_nom)) == len(CALIBRATION_DISKS_MM):
        x, s = [o[0] for o in onsets_cal], [o[1] for o in onsets_cal]
        fits["regression (nominal d)"] = fit_size_model(x, d_nom, s, design="nylon")
        fits["regression (measured d)"] = fit_size_model(x, d_eff, s, design="nylon")
        fits["regression deg 2 (measured d)"] = fit_size_model(x, d_eff, s, degree=2, design="nylon")
    for d in CALIBRATION_DISKS_MM + OTHER_DISKS_MM:
        rep = 1 if d in CALIBRATION_DISKS_MM else 0  # a new run on a calibration disk
        log = _grasp(backend, d, seed, rep)
        truth = float(log.metadata["disk"]["effective_diameter_m"])
        fe = estimate_force_with_uncertainty(cal, log.channel("i_vcm_a"), log.channel("x_act_m"))
        on = detect(log, fe.force)
        out["source"] = on.source
        kind = "calibration" if d in CALIBRATION_DISKS_MM else "other"
        if on.proximal is None:
            out["diam"].setdefault(("model", kind), []).append((math.inf, math.inf))
            continue
        x, sx, _ = on.proximal
        ests = {"model": diameter_from_model(x, sx, model)}
        for name, fit in fits.items():
            ests[name] = diameter_from_regression(x, sx, fit)
        for name, est in ests.items():
            out["diam"].setdefault((name, kind), []).append((est.diameter - truth, est.uncertainty))
        if variant == "default":
            out["shift"].extend((int(s.pose), s.shift) for s in onset_shifts(on.all))
        # contact forces (right finger), where the model has a full contact and one was detected
        if on.distal_index is None:
            continue
        est_d = ests["model"]
        scale, _ = hinge_scale_from_lock(float(fe.force[on.distal_index]), float(fe.sigma[on.distal_index]),
                                         est_d.diameter, model)
        tp, td = log.ground_truth("true_f_proximal_n"), log.ground_truth("true_f_distal_n")
        for method in ("kinetostatic", "pivot"):
            cf = estimate_contact_forces(log.channel("x_act_m"), fe.force, fe.sigma, est_d.diameter, model,
                                         method=method, diameter_sigma=est_d.uncertainty, pose=on.pose,
                                         onset_x=x, stiffness_scale=scale)
            full = (on.pose == Pose.FULL_CONTACT) & (tp > 0) & (td > 0)
            for phal, est, tru, sig in (("proximal", cf.proximal, tp, cf.proximal_sigma),
                                        ("distal", cf.distal, td, cf.distal_sigma)):
                sel = full & (tru >= MIN_READING)
                if np.any(sel):
                    rel = (est[sel] - tru[sel]) / tru[sel]
                    z = (est[sel] - tru[sel]) / np.maximum(sig[sel], 1e-12)
                    out["force"].append((method, phal, d, float(np.median(np.abs(rel))), float(np.max(np.abs(rel))),
                                         float(np.mean(np.abs(z) <= 2.0))))
    return out


def repeatability_figures(seed: int) -> tuple[float, float, float]:
    backend = TwinBackend()
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    runs = split_runs(run(Repeatability(), backend, seed=seed))
    x = [r.channel("x_act_m") for r in runs]
    f = [estimate_force_with_uncertainty(cal, r.channel("i_vcm_a"), r.channel("x_act_m")).force for r in runs]
    res = repeatability(runs[0].channel("i_cmd_a"), x, f, currents=(0.4,))
    return res.max_position_spread, *res.at_current[0.4]


def _fmt(values: list[float], scale: float, digits: int = 3) -> str:
    if not values:
        return "-"
    return f"{statistics.median(values) * scale:.{digits}f} / {max(values) * scale:.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--quick", action="store_true", help="3 seeds")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS))
    args = parser.parse_args(argv)
    seeds = list(range(3 if args.quick else args.seeds))
    results: dict[str, list[dict[str, Any]]] = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for variant in args.variants:
            results[variant] = list(pool.map(seed_figures, [(variant, s) for s in seeds]))
        spreads = list(pool.map(repeatability_figures, seeds))
    source = results[args.variants[0]][0]["source"]
    print(f"# size / contact-force figures, {len(seeds)} seeds (onsets and poses: {source})\n")
    print("| figure | thesis | twin: median / worst | target | reached |")
    print("|---|---|---|---|---|")
    for variant, per_seed in results.items():
        keys = sorted({k for r in per_seed for k in r["diam"]})
        for name, kind in keys:
            pairs = [p for r in per_seed for p in r["diam"].get((name, kind), [])]
            err = [abs(e) for e, _ in pairs]
            cover = np.mean([abs(e) <= 2 * u for e, u in pairs if math.isfinite(e)]) if pairs else math.nan
            disks = CALIBRATION_DISKS_MM if kind == "calibration" else OTHER_DISKS_MM
            ok = bool(err) and max(err) <= TARGET_DIAMETER_MM * MM
            print(f"| [{variant}] diameter, {name}, {kind} disks {'/'.join(f'{d:g}' for d in disks)} mm: |error| "
                  f"(2-sigma coverage {cover:.0%}) | {THESIS_DIAMETER_ERROR_MM} mm | {_fmt(err, 1 / MM)} mm | "
                  f"<= {TARGET_DIAMETER_MM} mm | {'yes' if ok else 'no'} |")
        for method in ("kinetostatic", "pivot"):
            for phal in ("proximal", "distal"):
                rows = [f for r in per_seed for f in r["force"] if f[0] == method and f[1] == phal]
                if not rows:
                    continue
                med = [f[3] for f in rows]
                worst = [f[4] for f in rows]
                cover = statistics.median(f[5] for f in rows)
                ok = max(worst) <= TARGET_FORCE_REL
                print(f"| [{variant}] contact force {phal}, {method}, right finger in full contact (>= {MIN_READING} N; "
                      f"2-sigma coverage {cover:.0%}) | 2 % (claimed) | {statistics.median(med):.1%} / {max(worst):.1%} "
                      f"| <= 2 % | {'yes' if ok else 'no'} |")
        if variant == "default":
            for pose, target in zip((Pose.HALF_CONTACT, Pose.FULL_CONTACT), THESIS_SHIFT_MM):
                shifts = [s for r in per_seed for p, s in r["shift"] if p == pose]
                region = "I (proximal)" if pose == Pose.HALF_CONTACT else "II (distal)"
                print(f"| [{variant}] III.H release minus clamp, region {region}, all disks | ~{target} mm | "
                      f"{_fmt(shifts, 1 / MM)} mm (median / largest) | - | - |")
    sx = [s[0] for s in spreads]
    s04 = [s[1] for s in spreads]
    f04 = [s[2] for s in spreads]
    print(f"| III.A spread over 14 runs, 94 mm: max (max-min)/2 of X | +-{THESIS_SPREAD_MM} mm | +-{_fmt(sx, 1 / MM, 4)} mm "
          "| - | - |")
    print(f"| III.A spread at 0.4 A: X / F̂ | +-{THESIS_SPREAD_N} N | +-{_fmt(s04, 1 / MM, 4)} mm / "
          f"+-{_fmt(f04, 1.0, 4)} N | - | - |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
