"""A size model calibrated with one grasp protocol, read on another: the reading frame against the relaxed one.

The regression (thesis III.E, Fig. 15; ``sensgrip fit-size``) maps the slider position at the touch to the
diameter.  Where the fingers are at a given X depends on the printed hinges' creep at that moment, and the
creep depends on how the gripper got there: Experiment 2's 0.3 rad/s sine, read on its second closing,
touches a disk at another X than a robot's closing from rest at 2 mm/s.  The model's inverse removes the
creep (``analyze`` with the design fits the free path's relaxation, :mod:`sensgrip.estimation.relaxation`);
the regression in the ``reading`` frame cannot, so it carries the calibration protocol's creep into every
log it reads.  ``frame="relaxed"`` (``fit-size --frame relaxed``) fits and reads the touches less that
offset (:func:`sensgrip.estimation.analyze.relaxed_touches`).

Per seed a rig is calibrated as ``estimation_figures.py`` does (``calibrate_rig``); each disk is grasped
with both protocols: Experiment 2 (1.5 periods at 0.3 rad/s, the thesis's) and the grasp controller
(:func:`sensgrip.online.controller.run_grasp`: 2 N at 2 mm/s from the open rest at -0.5 A, on a
:class:`~sensgrip.twin.stepper.StepTwin`).  Every log is analysed offline with the nylon design.  Size
models on the model's curve (``basis="model"``) are fitted on the 90-94 mm disks of the first
``--fit-seeds`` rigs, with each protocol, each predictor and each frame, and read on every rig's logs of
both protocols; scored against the twin's effective diameter.  Columns: logs, signed error median,
|error| median (worst), share within the stated 2 sigma, the stated sigma's median.  The model's inverse
(no calibration disks) is printed per protocol as the reference.

Run::

    python benchmarks/size_protocol.py                    # seeds 0-19 (~8 min on 2 cores)
    python benchmarks/size_protocol.py --first-seed 20
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path as FilePath
from typing import Any

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402
from _seeds import rows_over_seeds  # noqa: E402

from sensgrip.design import load_design  # noqa: E402
from sensgrip.estimation.analyze import analyze, relaxed_touches  # noqa: E402
from sensgrip.estimation.size import diameter_from_regression, fit_size_model, regression_touches  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp  # noqa: E402
from sensgrip.online.monitor import Monitor  # noqa: E402
from sensgrip.twin.simulate import TwinConfig  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: the disks [mm]: the calibration disks' sizes (thesis Fig. 15) and one either side
DISKS_MM = (88.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0)
PROTOCOLS = ("experiment2", "grasp")
#: the controller's grasp (benchmarks/grasp_controller.py's): 2 N at its default 2 mm/s
SETTINGS = GraspSettings(force=2.0)


def _log(protocol: str, backend: Any, cal: Any, gripper: GripperModel, seed: int, diameter: float) -> Any:
    if protocol == "experiment2":
        return run(Grasp(diameter=diameter, periods=ef.PERIODS), backend, seed=seed)
    twin = StepTwin(TwinConfig(load_design("nylon")), diameter, seed=seed, initial_current=-0.5)
    run_grasp(twin, Monitor(grasp_monitor_config(cal, gripper)), SETTINGS)
    return twin.log()


def one_seed(seed: int, args: Any = None) -> list[dict[str, Any]]:
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed)
    gripper = GripperModel(load_design("nylon"))
    rows = []
    for protocol in PROTOCOLS:
        for d in DISKS_MM:
            log = _log(protocol, backend, cal, gripper, seed, d * MM)
            res = analyze(log, cal, design=gripper)
            model = res.diameter
            rows.append({"seed": seed, "disk": d, "protocol": protocol,
                         "effective": float(log.ground_truth_metadata()["disk"]["effective_diameter_m"]),
                         "reading": regression_touches(res.pose), "relaxed": relaxed_touches(res),
                         "model": None if model is None or model.diameter is None
                         else (model.diameter, model.uncertainty)})
    return rows


def _row(label: str, scored: list[tuple[float, float, float]]) -> str:
    """``scored``: (estimate, sigma, effective) [m] per log."""
    if not scored:
        return f"| {label} | 0 | - | - | - | - |"
    err = [e - t for e, _, t in scored]
    cover = statistics.mean(abs(e) <= 2.0 * s for e, (_, s, _) in zip(err, scored, strict=True))
    return (f"| {label} | {len(err)} | {statistics.median(err) / MM:+.4f} mm | "
            f"{statistics.median(abs(e) for e in err) / MM:.4f} ({max(abs(e) for e in err) / MM:.4f}) mm | "
            f"{cover:.0%} | {statistics.median(s for _, s, _ in scored) / MM:.4f} mm |")


def main(argv: list[str] | None = None) -> int:
    ap_args, rows = rows_over_seeds(__doc__, one_seed, argv, extra=_options)
    seeds = ap_args.seed_range
    fit_seeds = set(range(seeds.start, seeds.start + ap_args.fit_seeds))
    gripper = GripperModel(load_design("nylon"))
    print(f"# a size model fitted with one protocol, read on both (model's curve; fitted on 90-94 mm of seeds "
          f"{seeds.start}-{seeds.start + ap_args.fit_seeds - 1}, read on seeds {seeds.start}-{seeds.stop - 1}, "
          f"{', '.join(f'{d:g}' for d in DISKS_MM)} mm)\n")
    print("| fitted on | predictor | frame | read on | logs | d - d_eff median | \\|d - d_eff\\| median (worst) | "
          "within 2 sigma | stated sigma median |")
    print("|---|---|---|---|---|---|---|---|---|")
    for fit_on in PROTOCOLS:
        for predictor in ("first_onset", "finger_mean"):
            for frame in ("reading", "relaxed"):
                cal = [r for r in rows if r["seed"] in fit_seeds and r["protocol"] == fit_on
                       and 90.0 <= r["disk"] <= 94.0 and r[frame][0] is not None
                       and (predictor == "first_onset" or r[frame][1] is not None)]
                extra = {} if predictor == "first_onset" else {
                    "second_x": [r[frame][1][0] for r in cal], "second_sigma": [r[frame][1][1] for r in cal]}
                model = fit_size_model([r[frame][0][0] for r in cal], [r["effective"] for r in cal],
                                       [r[frame][0][1] for r in cal], design="nylon", basis="model",
                                       gripper=gripper, predictor=predictor, frame=frame, **extra)
                for read_on in PROTOCOLS:
                    scored = []
                    for r in rows:
                        if r["protocol"] != read_on or r[frame][0] is None:
                            continue
                        est = diameter_from_regression(*r[frame][0], model, second=r[frame][1])
                        scored.append((est.diameter, est.uncertainty, r["effective"]))
                    print(_row(f"{fit_on} ({len(cal)}) | {predictor} | {frame} | {read_on}", scored))
    print()
    for protocol in PROTOCOLS:
        scored = [(*r["model"], r["effective"]) for r in rows if r["protocol"] == protocol and r["model"] is not None]
        print(_row(f"- | model's inverse (analyze --design) | - | {protocol}", scored))
    return 0


def _options(ap: Any) -> None:
    ap.add_argument("--fit-seeds", type=int, default=5, help="rigs whose 90-94 mm disks the size models are fitted on")


if __name__ == "__main__":
    raise SystemExit(main())
