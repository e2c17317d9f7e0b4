"""Issue 7 figures owned by "size": object diameter, contact forces, III.H shifts, III.A spread.

A study of the pieces one at a time, on a pipeline of its own (the relaxation from the onsets of
several logs, the contact forces along the whole log): it is not ``sensgrip analyze``'s chain,
whose diameter and contact forces ``benchmarks/estimation_figures.py`` scores for the issue (on the
same twin that chain reads the model diameter to 0.009 mm median where this study's reads 0.065).

Run::

    python benchmarks/size_force_figures.py            # 20 seeds (~17 min on 2 cores)
    python benchmarks/size_force_figures.py --quick    # 3 seeds
    python benchmarks/size_force_figures.py --seeds 40 --jobs 2

Prints a markdown table (figure | thesis | twin: median / worst | target | reached) and notes.
Every log comes from the public API (``TwinBackend().execute(profile, seed=s)``, the path
``sensgrip twin ...`` takes).  Estimates read only measured channels (``Log.channel``): ``t_s``,
``i_vcm_a``, ``x_act_m`` (and ``load_mass_kg`` for the calibration); truth is read through
``Log.ground_truth`` and the metadata truth (``Log.ground_truth_metadata()``: ``effective_diameter_m``) only to score.

Pipeline per seed (one seed = one twin: its amplifier, its disks' shape errors):

1. Experiment 1 -> :func:`sensgrip.estimation.calibration_file.calibrate_log` -> F̂ with its sigma
   (:func:`sensgrip.estimation.force.estimate_force_with_uncertainty`).
2. Experiment 2 (two periods) on each disk.  The proximal onset used is the first clamping onset
   after the first proximal release (the first period starts from the 0.5 A bias, possibly in
   contact, and the hinges' creep has not reached its periodic state yet).  Onsets and poses come from
   ``detect_contact_onsets``; the fingers' lag it finds is compared with the twin's truth (the first
   sample with each finger's true proximal contact force, at the *measured* X).
3. Diameter by (a) the III.E regression fitted on the calibration disks 90/92/94 mm (repetitions
   0 and 2 of the seed: two runs per disk), evaluated on repetition 1 of the calibration disks and
   on the other disks: a straight line on the nominal diameters (the thesis's way), a straight
   line and a parabola on the calibration disks' measured (effective) diameters; and by (b) the
   model's inverse, no calibration.  Error against the
   twin's effective diameter.
4. Contact forces by the kinetostatic model, with the hinge factor from the force at the distal
   onset, and by the pivot statics, along the whole log wherever the detector and a finger are in
   full contact, against the estimate's reference (``estimation_figures.force_reference``: the
   locked finger while the other is not, the two fingers' mean once both are), on readings of at
   least 0.5 N (the relative error of a reading near zero says nothing).  ``estimation_figures.py``
   scores the same estimate at the end of clamping only; this one also scores the releasing path
   and the hold, where the hinges' creep moves the split.
5. III.H shifts from :func:`sensgrip.estimation.hysteresis.onset_shifts`; III.A from
   :func:`sensgrip.estimation.hysteresis.repeatability` on the 14 repetitions of 94 mm.

Twin variants (the error budget): ``default`` (all imperfections), ``no creep`` (hinge
relaxation off), ``no creep, exact zero`` (also no per-run encoder offset), ``symmetric
fingers`` (no 0.78 mm finger tolerance) and a robustness variant with doubled encoder noise,
other periodic-error phases and the shunt current sensor.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
from estimation_figures import force_reference  # noqa: E402 - what a contact-force estimate stands for
from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.devices.encoder import EncoderParams
from sensgrip.estimation.analyze import contact_forces_along
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.errors import ConvergenceError, InputError, SolverError
from sensgrip.estimation.force import estimate_force_with_uncertainty, force_error_modes
from sensgrip.estimation.hysteresis import fit_relaxation, onset_shifts, pose_stiffness, repeatability
from sensgrip.estimation.pose import Path, detect_contact_onsets
from sensgrip.estimation.relaxation import fit_free_relaxation
from sensgrip.estimation.size import diameter_from_model, diameter_from_regression, fit_size_model
from sensgrip.experiments import Calibration, Grasp, Repeatability, run, split_runs
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel, Pose
from sensgrip.reference import THESIS
from sensgrip.twin import Imperfections
from sensgrip.units import MM

#: drive-stiffness interval [m] (thesis 0.2 mm; detect_contact_onsets' default), the lock's fit window
INTERVAL = 0.2 * MM

CALIBRATION_DISKS_MM = (90.0, 92.0, 94.0)
OTHER_DISKS_MM = (85.0, 88.0, 95.0)
CALIBRATION_REPETITIONS = (0, 2)
GRASP = Grasp(periods=2.0)
PERIOD = 2 * math.pi / GRASP.angular_frequency
#: thesis figures
THESIS_DIAMETER_ERROR_MM = THESIS["diameter_error_max"].value / MM  # III.E, Fig. 15b: 0.13 mm
TARGET_DIAMETER_MM = 0.02  # issue 7
TARGET_FORCE_REL = THESIS["contact_force_accuracy"].value  # III.F: 2 %, claimed, never validated
THESIS_SHIFT_MM = (0.5, 0.05)  # III.H, Fig. 18: region I, region II
THESIS_SPREAD_MM, THESIS_SPREAD_N = 0.018, 0.0079  # III.A
MIN_READING = 0.5  # [N] contact forces scored from this reading up

VARIANTS = {
    "default": {},
    "no creep": {"imperfections": Imperfections(creep_fraction=0.0)},
    "no creep, exact zero": {"imperfections": Imperfections(creep_fraction=0.0),
                             "encoder": EncoderParams(repeat_offset_std=0.0)},
    "symmetric fingers": {"imperfections": Imperfections(finger_onset_spread=0.0)},
    # robustness: the twin's tuned noise defaults changed (issue 7: no method may fail outright)
    "2x encoder noise, other phases, shunt": {
        "encoder": EncoderParams(noise_rms=0.4e-6, periodic_phases=(0.0, 1.3, 0.0, 2.1)), "current_sensor": "shunt"},
}


@dataclass
class Onsets:
    """What the estimators get from the pose detection of one log."""

    proximal: tuple[float, float, float] | None  # (x, sigma, t) of the chosen clamping proximal onset
    proximal_onset: Any  # that onset itself
    corrected: tuple[float, float] | None  # (x, sigma) of the proximal boundary without relaxation
    distal_index: int | None  # sample of the following clamping distal onset
    pose: np.ndarray  # per-sample pose code (right finger)
    path: np.ndarray  # per-sample path, +1 clamping / -1 releasing
    delay: float  # width of transition region I on the clamping path (second finger's lag) [m]
    all: tuple  # every onset (for III.H)
    delay_sigma: float = 0.0  # its 1-sigma, both ends' in quadrature (PoseResult.transition_width) [m]


def _true_lag(log: Log) -> float:
    """The twin's true lag of the left finger's clamping touch behind the right one's, at the *measured*
    X [m], on the pass :func:`_choose` reads (the first right-finger touch after its first release: the
    first period may start in contact, where both fingers' "first touch" is sample 0); 0 when a finger
    does not touch on it."""
    x = log.channel("x_act_m")
    fp, fl = log.ground_truth("true_f_proximal_n") > 0, log.ground_truth("true_f_proximal_l_n") > 0
    falls = np.flatnonzero(fp[:-1] & ~fp[1:])
    after = int(falls[0]) + 1 if falls.size else 0

    def touch(on: np.ndarray) -> int | None:
        rises = np.flatnonzero(~on[:-1] & on[1:]) + 1
        rises = rises[rises >= after]
        return int(rises[0]) if rises.size else None

    k_r, k_l = touch(fp), touch(fl)
    return 0.0 if k_r is None or k_l is None else float(x[k_l] - x[k_r])


def _path(o: Any) -> str:
    return str(getattr(o.path, "value", o.path))


def _choose(onsets: list, pose: np.ndarray, path: np.ndarray, delay: float, delay_sigma: float = 0.0) -> Onsets:
    """The first clamping proximal onset after the first proximal release (the second period's
    clamp: the hinges' creep has reached its periodic state), and the distal onset after it."""
    release = next((o for o in onsets if int(o.pose) == Pose.HALF_CONTACT and _path(o) == "releasing"), None)
    t0 = -math.inf if release is None else release.t
    prox = next((o for o in onsets if int(o.pose) == Pose.HALF_CONTACT and _path(o) == "clamping" and o.t > t0), None)
    dist = None
    if prox is not None:
        dist = next((o for o in onsets if int(o.pose) == Pose.FULL_CONTACT and _path(o) == "clamping"
                     and o.t > prox.t), None)
    return Onsets(None if prox is None else (prox.x, prox.uncertainty, prox.t), prox, None,
                  None if dist is None else dist.index,
                  pose, path, delay, tuple(onsets), delay_sigma)


def detect(log: Log, force: np.ndarray) -> Onsets:
    res = detect_contact_onsets(log.time, force, log.channel("x_act_m"))
    lag = res.transition_width(Pose.HALF_CONTACT, Path.CLAMPING)
    delay, delay_sigma = (0.0, 0.0) if lag is None else lag
    return _choose(list(res.onsets), np.asarray(res.pose, dtype=np.int64), np.asarray(res.path), delay, delay_sigma)


def _backend(variant: str) -> TwinBackend:
    return TwinBackend(**VARIANTS[variant])


def _grasp(backend: TwinBackend, d_mm: float, seed: int, repetition: int = 0) -> Log:
    grasp = dataclasses.replace(GRASP, diameter=d_mm * MM)
    # repetition r of a series starts r run spans in: it inherits the state the runs before it left
    # (coil temperature, hinge creep), as the twin requires since issue 8 §4
    t0 = repetition * Repeatability(grasp=grasp).run_span
    return backend.execute(grasp.profile(t0=t0, repetition=repetition), seed=seed)


def _free_path_drift(log: Log, cal: Any, force: np.ndarray, on: Onsets, model: GripperModel
                     ) -> tuple[np.ndarray | None, tuple[float, float] | None]:
    """The hinges' relaxation offset per sample and at the chosen proximal onset, fitted to the
    log's own free path as ``analyze`` does (its step 5: ``fit_free_relaxation`` with F̂'s shared
    error modes), so that ``contact_forces_along`` gets the locked grasp's frame shift; (None, None)
    when the fit refuses the log (the contact forces then run without the shift, as analyze's do)."""
    if on.proximal_onset is None:
        return None, None
    t, x, i = log.time, log.channel("x_act_m"), log.channel("i_vcm_a")
    try:
        fit = fit_free_relaxation(t, x, force, on.pose == Pose.NO_CONTACT, model, on.path,
                                  error_modes=lambda k: force_error_modes(cal, i[k], x[k]))
    except (InputError, SolverError, ConvergenceError):
        return None, None
    return fit.offset(t, x)[0], fit.offset_at(t, x, on.proximal_onset.index)


def seed_figures(args: tuple[str, int]) -> dict[str, Any]:
    """Every number of one seed on one twin variant."""
    variant, seed = args
    backend = _backend(variant)
    model = GripperModel(load_design("nylon"))
    cal = calibrate_log(run(Calibration(), backend, seed=seed))
    out: dict[str, Any] = {"diam": {}, "force": [], "shift": [], "stiffness": []}
    # every log of the seed: calibration runs (repetitions 0 and 2) and test runs (1 on the
    # calibration disks: a new run; 0 on the others)
    runs = [(d, rep, "fit") for d in CALIBRATION_DISKS_MM for rep in CALIBRATION_REPETITIONS]
    runs += [(d, 1 if d in CALIBRATION_DISKS_MM else 0, "test") for d in CALIBRATION_DISKS_MM + OTHER_DISKS_MM]
    analysed = []
    for d, rep, role in runs:
        log = _grasp(backend, d, seed, rep)
        fe = estimate_force_with_uncertainty(cal, log.channel("i_vcm_a"), log.channel("x_act_m"))
        analysed.append((d, role, log, fe, detect(log, fe.force)))
    # relaxation of the hinges: one joint fit over every log of this gripper (no diameters used)
    relax = None
    try:
        relax = fit_relaxation([(log.time, log.channel("x_act_m"), on.all) for _, _, log, _, on in analysed])
    except InputError:
        pass
    for _, _, log, _, on in analysed:
        if relax is not None and on.proximal_onset is not None:
            # the chosen clamping onset, less its fitted relaxation offset (the releasing onsets
            # served the fit; they carry the detector's releasing-path bias, so they are not averaged in)
            on.corrected = relax.corrected_onset(log.time, log.channel("x_act_m"), [on.proximal_onset])
    out["relaxation"] = None if relax is None else (relax.fraction, relax.time_constant)
    cal_runs = [(d, log, on) for d, role, log, _, on in analysed
                if role == "fit" and on.proximal is not None and on.corrected is not None]
    fits = {}
    if len({d for d, _, _ in cal_runs}) == len(CALIBRATION_DISKS_MM):
        x = [on.proximal[0] for _, _, on in cal_runs]
        sx = [on.proximal[1] for _, _, on in cal_runs]
        d_nom = [d * MM for d, _, _ in cal_runs]
        d_eff = [float(log.ground_truth_metadata()["disk"]["effective_diameter_m"]) for _, log, _ in cal_runs]
        fits["regression (nominal d)"] = fit_size_model(x, d_nom, sx, design="nylon")
        fits["regression (measured d)"] = fit_size_model(x, d_eff, sx, design="nylon")
        fits["regression deg 2 (measured d)"] = fit_size_model(x, d_eff, sx, degree=2, design="nylon")
        xc = [on.corrected[0] for _, _, on in cal_runs]
        sc = [on.corrected[1] for _, _, on in cal_runs]
        fits["regression deg 2 (measured d), relaxation-corrected"] = fit_size_model(xc, d_eff, sc, degree=2,
                                                                                     design="nylon")
    for d, role, log, fe, on in analysed:
        if role != "test":
            continue
        truth = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
        kind = "calibration" if d in CALIBRATION_DISKS_MM else "other"
        if on.proximal is None:
            out["diam"].setdefault(("model", kind), []).append((math.inf, math.inf))
            continue
        x, sx, _ = on.proximal
        ests = {"model": diameter_from_model(x, sx, model)}
        if on.corrected is not None:
            ests["model, relaxation-corrected"] = diameter_from_model(*on.corrected, model)
        for name, fit in fits.items():
            if "corrected" in name:
                if on.corrected is not None:
                    ests[name] = diameter_from_regression(*on.corrected, fit)
            else:
                ests[name] = diameter_from_regression(x, sx, fit)
        for name, est in ests.items():
            out["diam"].setdefault((name, kind), []).append((est.diameter - truth, est.uncertainty))
        out.setdefault("delay", []).append((on.delay, _true_lag(log)))
        if variant == "default":
            out["shift"].extend((int(s.pose), s.shift) for s in onset_shifts(on.all))
            for ps in pose_stiffness(log.channel("x_act_m"), fe.force, on.pose, on.path > 0):
                out["stiffness"].append((int(ps.pose), ps.path, d, ps.stiffness))
        # contact forces, where the model has a full contact and one was detected
        if on.distal_index is None:
            continue
        est_d = ests.get("model, relaxation-corrected", ests["model"])
        # the estimate's reference per sample: the locked finger while the other is not, the two fingers'
        # mean once both are (the "symmetric" twin's fingers still differ by ~20 % through the disk's place)
        tp, td = force_reference(*(log.ground_truth(f"true_f_{p}_n") for p in ("proximal", "distal",
                                                                               "proximal_l", "distal_l")))
        f_true = log.ground_truth("true_f_act_n")
        xs = log.channel("x_act_m")
        drift, drift_at_onset = _free_path_drift(log, cal, fe.force, on, model)
        for method, force, label in (("kinetostatic", fe.force, "kinetostatic"), ("pivot", fe.force, "pivot"),
                                     ("kinetostatic", f_true, "kinetostatic, true F (diagnostic)")):
            # analyze's own step 6: the hinge factor at the lock's kink, the disk's stiffness measured
            cf = contact_forces_along(xs, force, fe.sigma, on.pose, on.path, model, est_d.diameter,
                                      est_d.uncertainty, onset_x=x, full_index=on.distal_index,
                                      finger_delay=on.delay, finger_delay_sigma=on.delay_sigma,
                                      interval=INTERVAL, method=method,
                                      drift=drift, drift_at_onset=drift_at_onset)
            if cf is None:
                continue
            full = (on.pose == Pose.FULL_CONTACT) & (td > 0)
            for phal, est, tru, sig in (("proximal", cf.proximal, tp, cf.proximal_sigma),
                                        ("distal", cf.distal, td, cf.distal_sigma)):
                sel = full & (tru >= MIN_READING)
                if np.any(sel):
                    rel = (est[sel] - tru[sel]) / tru[sel]
                    z = (est[sel] - tru[sel]) / np.maximum(sig[sel], 1e-12)
                    out["force"].append((label, phal, d, float(np.median(np.abs(rel))), float(np.max(np.abs(rel))),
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
    print(f"# size / contact-force figures, {len(seeds)} seeds (onsets and poses: detect_contact_onsets); a study "
          "of the pieces on a pipeline of its own, not analyze's chain (estimation_figures.py scores that)\n")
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
        for method in ("kinetostatic", "pivot", "kinetostatic, true F (diagnostic)"):
            for phal in ("proximal", "distal"):
                rows = [f for r in per_seed for f in r["force"] if f[0] == method and f[1] == phal]
                if not rows:
                    continue
                med = [f[3] for f in rows]
                worst = [f[4] for f in rows]
                cover = statistics.median(f[5] for f in rows)
                ok = max(worst) <= TARGET_FORCE_REL
                print(f"| [{variant}] contact force {phal}, {method}, full contact, against the estimate's reference "
                      f"(>= {MIN_READING} N; "
                      f"2-sigma coverage {cover:.0%}) | 2 % (claimed) | {statistics.median(med):.1%} / {max(worst):.1%} "
                      f"| <= 2 % | {'yes' if ok else 'no'} |")
        dl = [abs(a - b) for r in per_seed for a, b in r.get("delay", [])]
        if dl:
            print(f"| [{variant}] transition region I width (the second finger's lag) used by the contact forces: "
                  f"|error| against the twin's true lag | 0.78 mm (Table 5) | {_fmt(dl, 1 / MM)} mm | - | - |")
        rel = [r["relaxation"] for r in per_seed if r["relaxation"] is not None]
        if rel:
            print(f"| [{variant}] hinge relaxation fitted to the proximal onsets of all logs: beta / tau | - (III.H: "
                  f"'relaxation') | {statistics.median(b for b, _ in rel):.3f} / {statistics.median(t for _, t in rel):.2f} s "
                  f"(median over seeds) | - | - |")
        if variant == "default":
            for pose, target in zip((Pose.HALF_CONTACT, Pose.FULL_CONTACT), THESIS_SHIFT_MM):
                shifts = [s for r in per_seed for p, s in r["shift"] if p == pose]
                region = "I (proximal)" if pose == Pose.HALF_CONTACT else "II (distal)"
                print(f"| [{variant}] III.H release minus clamp, region {region}, all disks | ~{target} mm | "
                      f"{_fmt(shifts, 1 / MM)} mm (median / largest) | - | - |")
            for pose in Pose:
                for d in (92.0, 94.0):
                    k = {path: [v for p, pa, dd, v in (x for r in per_seed for x in r["stiffness"])
                                if p == pose and pa == path and dd == d] for path in ("clamping", "releasing")}
                    if k["clamping"] and k["releasing"]:
                        print(f"| [{variant}] III.H drive stiffness in {pose.label}, {d:g} mm: clamping / releasing "
                              f"(median over seeds) | - | {statistics.median(k['clamping']):.0f} / "
                              f"{statistics.median(k['releasing']):.0f} N/m | - | - |")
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
