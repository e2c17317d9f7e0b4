"""The model's diameter at the full-contact (distal) onset against the proximal one (issue 7 §4(b)).

Run::

    python benchmarks/diameter_full_contact.py                  # seeds 0-19 x 88-95 mm (~6 min, 2 cores)
    python benchmarks/diameter_full_contact.py --first-seed 20  # seeds 20-39: the hold-out check
    python benchmarks/diameter_full_contact.py --quick          # 3 seeds

Each (seed, disk) is the 1.5-period grasp of ``benchmarks/estimation_figures.py`` on the default
twin, the rig calibrated as there (``calibrate_rig``), analysed by
:func:`sensgrip.estimation.analyze` with the nylon design.  Against the twin's effective diameter
(the metadata truth), three model diameters:

(a) ``analyze``'s: the proximal (half-contact) onset less the free-path relaxation offset there;
(b) analyze's ``diameter_distal``: the model's inverse at the detected full-contact (distal) onset of the clamping path
    (:func:`sensgrip.estimation.size.diameter_from_model` with ``contact="distal"``), the onset
    less ``w s``: ``s`` the same free-path relaxation fit's offset at the onset sample, ``w`` the
    weight of that offset in the locked grasp's frame that the full-contact branch measures
    (:func:`sensgrip.estimation.contact_forces.fit_full_contact_branch`); on the disk of contact
    stiffness that branch fit measures divided by the hinge factor read at the lock (the model's
    hinges are nominal; the proximal force, hence the indentation, scales with the hinges); the
    onset on X less the encoder's periodic error the full-contact pipeline identified.  Variants
    beside it switch one correction off at a time;
(c) the inverse-variance combination of (a) and (b) with their correlation
    (:func:`sensgrip.estimation.size.combined_diameter`), the covariance from the stated sigma's
    shared terms (the reading zero ``X_ZERO_REPEATABILITY`` in full and the relaxation offset's
    sigma, which both onsets carry).

``analyze`` reports (b) as the model diameter where the grasp locks (``AnalysisResult.diameter``;
``diameter_proximal`` / ``diameter_distal`` keep (a) and (b)), falling back to (a) on a grasp
without a full-contact onset: on seeds 0-19 and 20-39 (b) is at least as good as (c) in median,
worst and share within 0.02 mm (the proximal estimate's sigma is ~2.7x (b)'s and its error is
positively correlated with (b)'s, so the combination gives it a weight near zero, often negative).

What analyze computes internally and does not return (the branch fit, the encoder fit at the lock)
is caught here by wrapping ``fit_full_contact_branch`` as analyze calls it: benchmark
instrumentation, nothing changes in the estimate.

The error split of (b), in diameter through dD/dX at the distal onset (truth read here only):
onset (detected - the reading at the true first distal touch), reading (the reading - true X
there: the encoder's zero and periodic error left after the correction), creep (the correction
``w s`` against the twin's weighted creep at the touch, ``creep_blocked_fraction`` times its
offset), indentation (the compliant model with the measured stiffness against the twin's own
stiffness and hinge factor), placement (the model's inverse at the true touch on true X with the
twin's own creep, stiffness and hinge factor: what is left is the disk's lateral placement and the
model's own error).
"""

from __future__ import annotations

import argparse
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

import sensgrip.estimation.analyze as analyze_module  # noqa: E402
from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.errors import InputError, ObjectSizeError, SolverError  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.estimation.size import (  # noqa: E402
    X_ZERO_REPEATABILITY,
    combined_diameter,
    diameter_from_model,
    model_onset,
)
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.twin import Imperfections  # noqa: E402
from sensgrip.units import MM, UM  # noqa: E402

DISKS_MM = (88.0, 89.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0)  # every disk estimation_figures uses, and 89
TARGET = 0.02 * MM  # [m] issue 7 §4(b)

_CAUGHT: dict[str, Any] = {}
_FIT = analyze_module.fit_full_contact_branch


def _catching_fit(*args: Any, **kwargs: Any) -> Any:
    """analyze's fit_full_contact_branch, its inputs and answer kept for the study."""
    out = _FIT(*args, **kwargs)
    if "fit" not in _CAUGHT:  # the first call: at the proximal diameter, the one the full-contact diameter reads
        _CAUGHT.update(fit=out, scale=kwargs.get("stiffness_scale", 1.0), encoder=kwargs.get("encoder"))
    return out


def _touch_sample(log: Any, codes: np.ndarray, x_touch: float) -> int:
    xt = log.ground_truth("true_x_act_m")
    dist = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
    return int(np.flatnonzero((codes == 1) & dist & (xt == x_touch))[0])


def one_seed(seed: int) -> list[dict[str, Any]]:
    backend = TwinBackend()
    imp = backend.config.imperfections
    k_true = imp.disk_stiffness / imp.hinge_stiffness_scale  # the twin's disk against the nominal hinges
    model = GripperModel(load_design("nylon"))
    cal = ef.calibrate_rig("default", backend, seed)
    analyze_module.fit_full_contact_branch = _catching_fit
    rows = []
    for d in DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        _CAUGHT.clear()
        res = analyze(log, cal, design=model)
        eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
        row: dict[str, Any] = {"seed": seed, "disk": d, "eff": eff,
                               "lateral": float(log.ground_truth_metadata()["disk"]["placement_lateral_m"])}
        prox = res.diameter_proximal
        row["final"] = (res.diameter.diameter, res.diameter.uncertainty, res.diameter.label)
        row["a"] = None if prox is None or prox.diameter is None else (prox.diameter, prox.uncertainty,
                                                                       prox.sensitivity)
        row["relax_prox_sigma"] = None if res.relaxation_at_onset is None else res.relaxation_at_onset[1]
        full = res.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
        rows.append(row)
        if full is None or row["a"] is None:
            row["b"] = None
            continue
        t, x, i = res.t, res.position, res.current
        codes = label_paths(x)
        key = (Pose.FULL_CONTACT, Path.CLAMPING)
        x_true = ef._true_onsets(log, codes)[key]
        x_read = ef._true_onsets(log, codes, reading=True)[key]
        k = _touch_sample(log, codes, x_true)
        creep = log.ground_truth("true_creep_m")
        fit, enc = _CAUGHT.get("fit"), _CAUGHT.get("encoder")
        s, s_sigma = (0.0, 0.0) if res.relaxation is None else res.relaxation.offset_at(t, x, full.index)
        per = 0.0 if enc is None else float(enc.error(np.array([full.x]), i[full.index:full.index + 1])[0])
        w, w_sigma = (0.0, 0.0) if fit is None else (fit.drift_weight, fit.drift_weight_sigma)
        k_meas = None if fit is None else fit.stiffness / _CAUGHT["scale"]
        k_sigma = None if fit is None else fit.stiffness_sigma / _CAUGHT["scale"]
        row.update(full_x=full.x, full_sigma=full.uncertainty, x_true=x_true, x_read=x_read,
                   creep_true=imp.creep_blocked_fraction * float(creep[k]), s=s, s_sigma=s_sigma, w=w,
                   w_sigma=w_sigma, per=per, k_meas=k_meas, k_sigma=k_sigma, k_true=k_true,
                   x_full_sample=float(x[full.index]), true_at_read=float(x_read - x_true))

        def inv(xx: float, sigma: float = 0.0, stiffness: float | None = None) -> tuple[float, float, float] | None:
            try:
                e = diameter_from_model(xx, sigma, model, contact="distal", contact_stiffness=stiffness)
            except (ObjectSizeError, SolverError):
                return None
            return e.diameter, e.uncertainty, e.sensitivity

        x_b = full.x - per - w * s
        # the variants: one correction off at a time (stiffness: the measured one, else the twin's nominal)
        k_use = k_meas if k_meas is not None else imp.disk_stiffness
        row["b_rigid_raw"] = inv(full.x)
        row["b_no_relax"] = inv(full.x - per, 0.0, k_use)
        row["b_no_encoder"] = inv(full.x - w * s, 0.0, k_use)
        row["b_w015"] = inv(full.x - per - imp.creep_blocked_fraction * s, 0.0, k_use)
        row["b_rigid"] = inv(x_b)
        row["b_k_true"] = inv(x_b, 0.0, k_true)
        dist = res.diameter_distal
        row["b"] = None if dist is None else (dist.diameter, dist.uncertainty, dist.sensitivity)
        if dist is not None and res.relaxation_at_onset is not None:
            # (c): shared by both onsets, the reading's zero in full and the relaxation offset (one fit at two
            # moments of one pass: taken as fully correlated)
            cov = prox.sensitivity * dist.sensitivity * (X_ZERO_REPEATABILITY ** 2
                                                         + res.relaxation_at_onset[1] * w * s_sigma)
            try:
                comb = combined_diameter(prox, dist, cov)
                row["c"] = (comb.diameter, comb.uncertainty)
            except InputError:
                row["c"] = None
        # the error split: the inverse at the true touch on true X with the twin's own creep and disk
        row["b_true_touch"] = inv(x_true - row["creep_true"], 0.0, k_true)
    analyze_module.fit_full_contact_branch = _FIT
    return rows


def _mw(values: list[float]) -> str:
    if not values:
        return "-"
    a = [abs(v) for v in values]
    return f"{statistics.median(a) / MM:.4f} (worst {max(a) / MM:.4f}) mm"


def report(rows: list[dict[str, Any]], seeds: range) -> list[str]:
    out = [f"# the model's diameter at the full-contact onset (issue 7 §4(b)); seeds {seeds.start}-{seeds.stop - 1}, "
           f"disks {', '.join(f'{d:.0f}' for d in DISKS_MM)} mm, default twin\n",
           "| estimate | logs | \\|d - d_eff\\| median (worst) | mean d - d_eff | within 2 sigma | <= 0.02 mm |",
           "|---|---|---|---|---|---|"]

    def line(name: str, pairs: list[tuple[float, float | None]], n: int) -> None:
        errs = [e for e, _ in pairs]
        cover = [abs(e) <= 2 * s for e, s in pairs if s is not None]
        out.append(f"| {name} | {len(pairs)} of {n} | {_mw(errs)} | {statistics.mean(errs) / UM:+.1f} um | "
                   f"{f'{statistics.mean(cover):.0%}' if cover else '-'} | "
                   f"{statistics.mean([abs(e) <= TARGET for e in errs]):.0%} |" if errs
                   else f"| {name} | 0 of {n} | - | - | - | - |")

    n = len(rows)
    both = [r for r in rows if r.get("b") is not None]
    line("(a) proximal onset (diameter_proximal: the model diameter before), every log", [(r["a"][0] - r["eff"], r["a"][1]) for r in rows if r["a"]], n)
    line("(a) the same, logs with a full-contact (b)", [(r["a"][0] - r["eff"], r["a"][1]) for r in both], n)
    line("(b) distal onset: encoder, w s, measured disk stiffness / hinge factor", [(r["b"][0] - r["eff"], r["b"][1])
                                                                                      for r in both], n)
    for key, name in (("b_rigid_raw", "  (b) rigid disk, no correction"),
                      ("b_rigid", "  (b) rigid disk, encoder and w s removed"),
                      ("b_no_relax", "  (b) without the relaxation term w s"),
                      ("b_no_encoder", "  (b) without the encoder's periodic error removed"),
                      ("b_w015", "  (b) with the twin's w = 0.15 instead of the measured w"),
                      ("b_k_true", "  (b) with the twin's disk stiffness / hinge factor (truth)")):
        line(name, [(r[key][0] - r["eff"], None) for r in both if r.get(key) is not None], n)
    comb = [(r["c"][0] - r["eff"], r["c"][1]) for r in both if r.get("c") is not None]
    line("(c) inverse-variance combination of (a) and (b)", comb, n)
    line("analyze's model diameter: (b), else (a) (no full contact), every log",
         [(r["final"][0] - r["eff"], r["final"][1]) for r in rows], n)
    for lo, hi in ((88.0, 89.0), (90.0, 94.0), (95.0, 95.0)):
        sub = [r for r in both if lo <= r["disk"] <= hi]
        out.append(f"\n{lo:.0f}-{hi:.0f} mm ({len(sub)} logs): (a) {_mw([r['a'][0] - r['eff'] for r in sub])}, "
                   f"(b) {_mw([r['b'][0] - r['eff'] for r in sub])}, "
                   f"(c) {_mw([r['c'][0] - r['eff'] for r in sub if r.get('c') is not None])}")
    missing = [(r["seed"], r["disk"]) for r in rows if r.get("b") is None]
    out.append(f"\nlogs without (b) (no full-contact onset, or outside the model's distal range): {len(missing)}"
               + (f": {missing[:12]}" if missing else ""))
    if len(both) > 2:
        ea = np.array([r["a"][0] - r["eff"] for r in both])
        eb = np.array([r["b"][0] - r["eff"] for r in both])
        out.append(f"empirical correlation of the (a) and (b) errors: {float(np.corrcoef(ea, eb)[0, 1]):.2f}")
    # the split of (b), in diameter through |dD/dX| at the distal onset
    out.append("\n## what (b)'s error is made of, in um of diameter (dD/dX at the distal onset)\n")
    out.append("| term | median (worst) |")
    out.append("|---|---|")

    def term(name: str, values: list[float]) -> None:
        a = [abs(v) for v in values]
        out.append(f"| {name} | {statistics.median(a) / UM:.1f} (worst {max(a) / UM:.1f}) |" if a else f"| {name} | - |")

    g = {id(r): abs(r["b"][2]) for r in both}
    term("onset: detected - the reading at the true first distal touch", [g[id(r)] * (r["full_x"] - r["x_read"])
                                                                          for r in both])
    term("reading at the touch - true X, less the removed periodic error (zero + what is left)",
         [g[id(r)] * (r["true_at_read"] - r["per"]) for r in both])
    term("  the periodic error removed there", [g[id(r)] * r["per"] for r in both])
    term("creep: w s removed - the twin's 0.15 s at the touch", [g[id(r)] * (r["w"] * r["s"] - r["creep_true"])
                                                                  for r in both])
    term("  the twin's creep at the touch itself (0.15 s)", [g[id(r)] * r["creep_true"] for r in both])
    term("indentation: measured stiffness against the twin's", [r["b"][0] - r["b_k_true"][0] for r in both
                                                                if r.get("b_k_true") is not None])
    term("  the indentation's whole shift (compliant - rigid model)", [r["b"][0] - r["b_rigid"][0] for r in both
                                                                       if r.get("b_rigid") is not None])
    tt = [r for r in both if r.get("b_true_touch") is not None]
    term("placement + model: inverse at the true touch, twin's creep and disk, - d_eff", [r["b_true_touch"][0] - r["eff"]
                                                                                         for r in tt])
    if len(tt) > 2:
        lat = np.array([r["lateral"] for r in tt])
        e = np.array([r["b_true_touch"][0] - r["eff"] for r in tt])
        out.append(f"|   its slope on the lateral placement: {float(np.polyfit(lat, e, 1)[0]):.2f} um/um, correlation "
                   f"{float(np.corrcoef(lat, e)[0, 1]):.2f}; placement std {float(np.std(lat)) / UM:.1f} um | - |")
    ks = [r["k_meas"] for r in both if r["k_meas"] is not None]
    if ks:
        out.append(f"\nmeasured disk stiffness / hinge factor: median {statistics.median(ks):.3g} N/m, range "
                   f"{min(ks):.3g}-{max(ks):.3g} (the twin's {both[0]['k_true']:.3g}); stated 1-sigma median "
                   f"{statistics.median([r['k_sigma'] for r in both if r['k_sigma'] is not None]):.3g}")
    ws = [r["w"] for r in both]
    out.append(f"measured drift weight w: median {statistics.median(ws):.3f}, range {min(ws):.3f}-{max(ws):.3f} "
               f"(the twin's {Imperfections().creep_blocked_fraction}); stated 1-sigma median "
               f"{statistics.median([r['w_sigma'] for r in both]):.3f}")
    wa = [(r["c"][0] - r["b"][0]) / (r["a"][0] - r["b"][0]) for r in both
          if r.get("c") is not None and abs(r["a"][0] - r["b"][0]) > 1e-9]
    if wa:
        out.append(f"weight of (a) in (c): median {statistics.median(wa):.2f}, range {min(wa):.2f} to {max(wa):.2f}")
    sb = [r["b"][1] for r in both]
    out.append(f"(b)'s stated 1-sigma: median {statistics.median(sb) / UM:.1f} um, range {min(sb) / UM:.1f}-"
               f"{max(sb) / UM:.1f} um; (a)'s on the same logs: median "
               f"{statistics.median([r['a'][1] for r in both]) / UM:.1f} um")
    out.append("\nworst (b): seed, disk, (a) err, (b) err +- sigma | onset, reading, creep, indentation, true touch [um of d]")
    for r in sorted(both, key=lambda r: -abs(r["b"][0] - r["eff"]))[:8]:
        gg = g[id(r)]
        ind = float("nan") if r.get("b_k_true") is None else (r["b"][0] - r["b_k_true"][0]) / UM
        tru = float("nan") if r.get("b_true_touch") is None else (r["b_true_touch"][0] - r["eff"]) / UM
        out.append(f"* {r['seed']:2d} {r['disk']:.0f} mm: {(r['a'][0] - r['eff']) / UM:+6.1f} {(r['b'][0] - r['eff']) / UM:+6.1f} "
                   f"+- {r['b'][1] / UM:4.1f} | {gg * (r['full_x'] - r['x_read']) / UM:+5.1f} "
                   f"{gg * (r['true_at_read'] - r['per']) / UM:+5.1f} {gg * (r['w'] * r['s'] - r['creep_true']) / UM:+5.1f} "
                   f"{ind:+5.1f} {tru:+5.1f}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 seeds")
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds (default 20, --quick 3)")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed (20: the hold-out seeds 20-39)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + (args.seeds or (3 if args.quick else 20)))
    with mp.get_context("fork").Pool(args.workers) as pool:
        results = pool.map(one_seed, list(seeds), chunksize=1)
    print("\n".join(report([r for rr in results for r in rr], seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
