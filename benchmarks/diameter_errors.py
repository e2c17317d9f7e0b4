"""What the model-based diameter's error is made of, on twin logs: one term at a time (issue 7 §4).

Run::

    python benchmarks/diameter_errors.py            # 20 seeds x 5 disks, default twin and two imperfections off (~8 min, 2 cores)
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
"""

from __future__ import annotations

import argparse
import dataclasses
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
from sensgrip.errors import ObjectSizeError  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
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
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
