"""What the model-based diameter's error is made of, on twin logs: one term at a time (issue 7 §4).

Run::

    python benchmarks/diameter_errors.py            # 20 seeds x 5 disks, default twin and two imperfections off (~10 min, 2 cores)
    python benchmarks/diameter_errors.py --quick    # 3 seeds, default twin only

Each (seed, disk) is a 1.5-period grasp analysed by :func:`sensgrip.estimation.analyze` with the
nylon design (the model's inverse after the relaxation correction), as in
``benchmarks/estimation_figures.py``.  The estimate reads only the measured channels; the truth
is read here to split its error d_model - d_eff into (X in slider travel, d = D_m(X)):

* onset: the detected half-contact onset against the encoder's reading at the true first touch;
* reading zero: the encoder's run-to-run offset (reading minus true X minus its coil-field error,
  median over the log);
* relaxation: the fitted offset at the onset against the twin's creep there, and against creep
  plus reading zero (the free-path fit reads the force against X, so a reading zero looks to it
  like an offset of the free path, and it takes up most of it);
* model at the true touch: the inverse of the true first touch on true X with the twin's creep
  there removed, against the effective diameter: what is left is the disk's lateral placement
  (one finger touches earlier), the compliant disk and the model's own error.

Then the same with one twin imperfection switched off (:class:`sensgrip.twin.Imperfections`):
the disk's placement (``disk_placement_std = 0``) and the hinge creep (``creep_fraction = 0``).

What separates the relaxation (default twin only): the clamp/release shift of the half-contact
onsets ``X_r - X_c`` is the creep's change between the two moments and needs no F̂; given tau it
gives the offset at the clamping onset without beta
(:func:`sensgrip.estimation.relaxation.offset_from_onset_shift`, rested hinges at the log's
start).  It is read here with five taus: the twin's own (what a known relaxation time would
buy; truth, benchmark only), the log's own free-path fit's (what one log gives), the median of
the free-path fits of the same seed's other four disks (one rig, one calibration: what a rig's
other grasps give), the median over the other seeds' logs (other calibrations: what averaging
the calibration's error away would give, which one rig cannot do), and one fitted to the other
seeds' onsets by :func:`sensgrip.estimation.hysteresis.fit_relaxation` (leave one seed out: the
twin's creep law is the same on every seed; no diameters are used) - each with the diameter it
gives.  The sigma of a median tau is the spread of the ln tau it is taken over / sqrt(n).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing as mp
import os
import statistics
import sys
from pathlib import Path as FilePath
from typing import Any

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402 - the same rig calibration and truth of the onsets

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.devices.encoder import periodic_error  # noqa: E402
from sensgrip.errors import InputError, ObjectSizeError  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.hysteresis import fit_relaxation  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.estimation.relaxation import offset_from_onset_shift  # noqa: E402
from sensgrip.estimation.size import diameter_from_model  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.twin import Imperfections  # noqa: E402
from sensgrip.units import MM, UM  # noqa: E402

DISKS_MM = (88.0, 90.0, 92.0, 94.0, 95.0)
VARIANTS = {
    "default": Imperfections(),
    "placement off": dataclasses.replace(Imperfections(), disk_placement_std=0.0),
    "creep off": dataclasses.replace(Imperfections(), creep_fraction=0.0),
}


def one_seed(args: tuple[str, int]) -> list[dict[str, Any]]:
    variant, seed = args
    backend = TwinBackend(imperfections=VARIANTS[variant])
    model = GripperModel(load_design("nylon"))
    cal = ef.calibrate_rig("default", backend, seed)
    rows = []
    for d in DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        res = analyze(log, cal, design=model)
        onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
        if onset is None or res.diameter is None or res.diameter.diameter is None:
            rows.append({"seed": seed, "disk": d, "missing": True})
            continue
        x, xt = log.channel("x_act_m"), log.ground_truth("true_x_act_m")
        creep = log.ground_truth("true_creep_m")
        codes = label_paths(x)
        key = (Pose.HALF_CONTACT, Path.CLAMPING)
        x_touch, x_touch_read = ef._true_onsets(log, codes)[key], ef._true_onsets(log, codes, reading=True)[key]
        prox = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
        k = int(np.flatnonzero((codes == 1) & prox & (xt == x_touch))[0])
        per = periodic_error(xt, log.ground_truth("true_i_vcm_a"), backend.config.encoder)
        eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
        try:
            d_true = diameter_from_model(x_touch - float(creep[k]), 0.0, model).diameter
        except ObjectSizeError:
            d_true = None
        relax = res.relaxation_at_onset
        release = res.pose.onset(Pose.HALF_CONTACT, Path.RELEASING)
        shift = None
        if release is not None and variant == "default":
            shift = {"t": log.channel("t_s"), "x": x, "onsets": res.pose.onsets, "clamp": onset, "release": release,
                     "onset_sigma": onset.uncertainty, "creep_release": float(creep[release.index]),
                     "fit_tau": None if res.relaxation is None else res.relaxation.time_constant,
                     "fit_tau_sigma": None if res.relaxation is None else
                     res.relaxation.time_constant * float(np.sqrt(res.relaxation.covariance[3][3]))}
        rows.append({
            "seed": seed, "disk": d, "missing": False,
            "err": res.diameter.diameter - eff, "sigma": res.diameter.uncertainty,
            "sens": res.diameter.sensitivity,
            "onset": onset.x - x_touch_read,
            "zero": float(np.median(x - xt - per)),
            "relax": None if relax is None else relax[0] - float(creep[onset.index]),
            "relax_sigma": None if relax is None else relax[1],
            "model_true": None if d_true is None else d_true - eff,
            "lateral": float(log.ground_truth_metadata()["disk"]["placement_lateral_m"]),
            "creep_onset": float(creep[onset.index]), "eff": eff, "shift": shift,
        })
    return rows


def _mw(values: list[float], scale: float = 1 / UM) -> str:
    if not values:
        return "-"
    a = [abs(v) for v in values]
    return f"{statistics.median(a) * scale:.1f} (worst {max(a) * scale:.1f})"


def report(variant: str, rows: list[dict[str, Any]]) -> list[str]:
    ok = [r for r in rows if not r["missing"]]
    rel = [r for r in ok if r["relax"] is not None]
    mt = [r for r in ok if r["model_true"] is not None]
    out = [f"\n## {variant} ({len({r['seed'] for r in rows})} seeds x {len(DISKS_MM)} disks; "
           f"{len(rows) - len(ok)} without a diameter)\n", "| term | median (worst) |", "|---|---|"]
    out.append(f"| diameter by the model, d - d_eff [um] | {_mw([r['err'] for r in ok])} |")
    out.append(f"|   within the stated 2 sigma | {statistics.mean([abs(r['err']) <= 2 * r['sigma'] for r in ok]):.0%} |")
    out.append(f"| onset: detected - reading at the true touch [um of X] | {_mw([r['onset'] for r in ok])} |")
    out.append(f"| reading zero (run-to-run offset) [um of X] | {_mw([r['zero'] for r in ok])} |")
    out.append(f"| relaxation offset - twin's creep [um of X] | {_mw([r['relax'] for r in rel])} |")
    out.append(f"| relaxation offset - (creep + reading zero) [um of X] | {_mw([r['relax'] - r['zero'] for r in rel])} |")
    if rel:
        out.append(f"|   within its stated 2 sigma (against creep + zero) | "
                   f"{statistics.mean([abs(r['relax'] - r['zero']) <= 2 * r['relax_sigma'] for r in rel]):.0%} |")
    out.append(f"| model's inverse at the true touch, twin's creep removed, d - d_eff [um] | "
               f"{_mw([r['model_true'] for r in mt])} |")
    if len(mt) > 2 and np.std([r["lateral"] for r in mt]) > 0:
        lat = np.array([r["lateral"] for r in mt])
        e = np.array([r["model_true"] for r in mt])
        slope = float(np.polyfit(lat, e, 1)[0])
        out.append(f"|   its share from the disk's lateral placement: slope {slope:.2f} um/um, correlation "
                   f"{float(np.corrcoef(lat, e)[0, 1]):.2f} | - |")
    if variant == "default":
        out.append("\nworst cases: seed, disk, d - d_eff, sigma | onset, zero, relaxation - creep, dd/dX, "
                   "model at the true touch, lateral placement [um]")
        for r in sorted(ok, key=lambda r: -abs(r["err"]))[:8]:
            relax = float("nan") if r["relax"] is None else r["relax"] / UM
            true = float("nan") if r["model_true"] is None else r["model_true"] / UM
            out.append(f"* {r['seed']:2d} {r['disk']:.0f} mm: {r['err'] / UM:+7.1f} +- {r['sigma'] / UM:5.1f} | "
                       f"{r['onset'] / UM:+5.1f} {r['zero'] / UM:+6.1f} {relax:+6.1f} {r['sens']:.2f} "
                       f"{true:+6.1f} {r['lateral'] / UM:+5.1f}")
    return out


def _shift_offset(r: dict[str, Any], tau: float, tau_sigma: float) -> tuple[float, float] | None:
    """The offset at the clamping onset from the clamp/release shift with ``tau`` [m], or None if refused."""
    sh = r["shift"]
    c, rel = sh["clamp"], sh["release"]
    try:
        got = offset_from_onset_shift(sh["t"], sh["x"], c.index, rel.index, rel.x - c.x,
                                      float(np.hypot(c.uncertainty, rel.uncertainty)), tau, tau_sigma)
    except InputError:
        return None
    return got.offset, got.uncertainty


def shift_report(rows: list[dict[str, Any]], model: GripperModel) -> list[str]:
    """The rows of the onset-shift offset (module notes): three taus, offsets and diameters."""
    ok = [r for r in rows if not r["missing"] and r["shift"] is not None]
    if not ok:
        return []
    tau_twin = Imperfections().creep_time_constant
    out = [f"\n## what separates the relaxation: the clamp/release shift of the half-contact onsets "
           f"(default twin, {len(ok)} logs)\n", "| term | median (worst) | within 2 sigma |", "|---|---|---|"]
    meas = [(r["shift"]["release"].x - r["shift"]["clamp"].x) - (r["shift"]["creep_release"] - r["creep_onset"])
            for r in ok]
    out.append(f"| shift X_r - X_c - the creep's change between the onsets [um of X] | {_mw(meas)} | - |")
    pooled: dict[int, tuple[float, float]] = {}
    for seed in sorted({r["seed"] for r in ok}):
        others = [r for r in ok if r["seed"] != seed]
        if len({r["seed"] for r in others}) < 2:
            continue
        fit = fit_relaxation([(r["shift"]["t"], r["shift"]["x"], r["shift"]["onsets"]) for r in others])
        # tau's 1-sigma is not part of RelaxationFit: the pooled fits' spread over the folds stands in
        pooled[seed] = (fit.time_constant, 0.0)
    if pooled:
        spread = float(np.std([v[0] for v in pooled.values()]))
        pooled = {k: (v[0], spread) for k, v in pooled.items()}
    def median_tau(others: list[dict[str, Any]]) -> tuple[float, float] | None:
        """Median and spread of the other logs' own free-path taus, in ln tau."""
        v = [math.log(r["shift"]["fit_tau"]) for r in others if r["shift"]["fit_tau"] is not None]
        if len(v) < 2:
            return None
        return math.exp(statistics.median(v)), math.exp(statistics.median(v)) * statistics.stdev(v) / math.sqrt(len(v))

    same_rig = {id(r): median_tau([q for q in ok if q["seed"] == r["seed"] and q is not r]) for r in ok}
    other_rigs = {id(r): median_tau([q for q in ok if q["seed"] != r["seed"]]) for r in ok}
    choices = {"the twin's tau (oracle)": lambda r: (tau_twin, 0.0),
               "the log's own free-path fit's tau": lambda r: (r["shift"]["fit_tau"], r["shift"]["fit_tau_sigma"])
               if r["shift"]["fit_tau"] is not None else None,
               "tau = median of the same seed's other disks' own fits": lambda r: same_rig[id(r)],
               "tau = median of the other seeds' own fits": lambda r: other_rigs[id(r)],
               "tau pooled from the other seeds' onsets (fit_relaxation)": lambda r: pooled.get(r["seed"])}
    for name, pick in choices.items():
        offs, dia, cover = [], [], []
        for r in ok:
            tau = pick(r)
            got = None if tau is None else _shift_offset(r, *tau)
            if got is None:
                continue
            offs.append(got[0] - r["creep_onset"])
            c = r["shift"]["clamp"]
            try:
                d = diameter_from_model(c.x - got[0], float(np.hypot(c.uncertainty, got[1])), model)
            except ObjectSizeError:
                continue
            if d.diameter is None:
                continue
            dia.append(d.diameter - r["eff"])
            cover.append(abs(d.diameter - r["eff"]) <= 2 * d.uncertainty)
        out.append(f"| offset from the shift with {name} - twin's creep [um of X] ({len(offs)} logs) | "
                   f"{_mw(offs)} | - |")
        out.append(f"|   its diameter, d - d_eff [um] | {_mw(dia)} | "
                   f"{statistics.mean(cover) if cover else float('nan'):.0%} |")
    if pooled:
        taus = [v[0] for v in pooled.values()]
        out.append(f"\npooled tau over the folds: median {statistics.median(taus):.2f} s, range {min(taus):.2f}-"
                   f"{max(taus):.2f} s (the twin's {tau_twin:g} s)")
    fit_taus = [r["shift"]["fit_tau"] for r in ok if r["shift"]["fit_tau"] is not None]
    if fit_taus:
        out.append(f"the logs' own free-path fits' tau: median {statistics.median(fit_taus):.2f} s, range "
                   f"{min(fit_taus):.2f}-{max(fit_taus):.2f} s")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 seeds, the default twin only")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per variant (default 20, --quick 3)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    n = args.seeds or (3 if args.quick else 20)
    variants = ["default"] if args.quick else list(VARIANTS)
    tasks = [(v, s) for v in variants for s in range(n)]
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = pool.map(one_seed, tasks, chunksize=1)
    out = ["# what the model-based diameter's error is made of (issue 7 §4)"]
    for v in variants:
        out.extend(report(v, [r for (vv, _), rr in zip(tasks, results) if vv == v for r in rr]))
    out.extend(shift_report([r for (vv, _), rr in zip(tasks, results) if vv == "default" for r in rr],
                            GripperModel(load_design("nylon"))))
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
