"""Slip detection on the twin: false slips on clean holds, detection rate and latency of give-ways.

Run::

    nice -n 10 python benchmarks/slip_detection.py                  # 20 seeds, both designs, ~15 min
    nice -n 10 python benchmarks/slip_detection.py --seeds 3 --designs nylon --disks-mm 92

Each case is one rig (the twin's Experiment 1 on the seed calibrates it, as ``sensgrip grasp --twin``
does) closing on one disk with the grasp controller (:class:`~sensgrip.online.controller.GraspController`,
2 N, 2 mm/s, the design's monitor: :func:`~sensgrip.online.controller.grasp_monitor_config`), fed
exactly as :func:`~sensgrip.online.controller.run_grasp` feeds it (the controller's reference as the
monitor's ``force_target``).  Two runs per case:

* **clean**: the force regulated at the target for :data:`REGULATED_S`, then the current held at its
  last command for :data:`HELD_S` (an open-loop hold: ``force_target`` None).  Every SLIP event is a
  false slip (target 0).  ``margin`` is the largest ``|Monitor.hold_travel|`` over the holds - the
  slip test's statistic (travel beyond the hold's drift) - beside the threshold ``slip_travel``;
* **slipping**: the same holds, with the disk giving way (:meth:`sensgrip.twin.stepper.StepTwin.give_way`:
  its diameter shrinks by the step, the disk still against the palm, as an object crushed or
  yielding in the fingers) at the times of :data:`GIVE_WAYS`.  A give-way is detected when a SLIP
  event follows it within :data:`DETECT_S`; its latency is the event's time minus the give-way's.  A
  SLIP event outside those spans is a false slip.

Cases: designs nylon and steel, disks 88, 92 and 95 mm at the twin's 30 kN/m and a compliant 3 kN/m
(``Imperfections.disk_stiffness``), the twin's creep on (its hinges relax during the hold: the
slider drifts by up to ~0.3 mm over a regulated hold).  A disk the twin cannot tabulate (95 mm at
3 kN/m: the linkage folds) is skipped and counted.  The figures use the twin's truth only for the
give-way times, which the benchmark sets itself, and to leave out a give-way of an object that
carries no contact force (:data:`HELD_FORCE`: the free gripper reached the target as it touched).

Figures (this machine, shared while measured, 797 s; defaults: 20 seeds x 12 cases)::

    clean holds: 240 rigs x (regulated 4.5 s + held current 4.5 s): false slips 0 (target 0)
      largest |hold_travel| regulated: median 2.5 um, worst 6.5 um (threshold 15 um: margin 2.3x)
      largest |hold_travel| held     : median 2.0 um, worst 6.0 um (threshold 15 um: margin 2.5x)
    slipping runs: false slips 0 (target 0); give-ways of an object holding nothing left out: 200
      (steel 88 mm: the free gripper reaches 2 N as it touches)
      give-way 0.05 mm regulated   : 116/200 (58 %), latency median 18 ms, worst 52 ms
      give-way 0.10 mm regulated   : 200/200,         latency median 14 ms, worst 44 ms
      give-way 0.20 mm regulated   : 200/200,         latency median  9 ms, worst 24 ms
      give-way 0.05 mm held current: 190/200 (95 %), latency median 21 ms, worst 88 ms
      give-way 0.10 mm held current: 194/200 (97 %), latency median 12 ms, worst 35 ms

A 0.05 mm give-way moves a regulated slider ~14 um in 50 ms, at the threshold; the misses at a held
current are give-ways within the ringing of the one before (the same slip episode to the monitor).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import LinkageClosureError, ObjectSizeError
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.levels import design_contact_levels
from sensgrip.experiments import Calibration, run
from sensgrip.mechanics import GripperModel
from sensgrip.online import EventKind, Monitor
from sensgrip.online.controller import GraspController, GraspSettings, Phase, grasp_monitor_config
from sensgrip.twin.imperfections import Imperfections
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: regulated hold, from the reference reaching the target [s]
REGULATED_S = 4.5
#: held-current hold after it [s]
HELD_S = 4.5
#: (time after the hold starts [s], diameter step [m]) of each give-way in a slipping run: three in
#: the regulated hold, 1 s apart (the regulated slider comes to rest within ~0.3 s), two at the held
#: current (from REGULATED_S), 2 s apart: without the controller's damping the stage rings after a
#: give-way for over a second (3 % damping), and a give-way within that ringing is the same slip
#: episode to the monitor (one slip, one event: sensgrip.online.monitor.SLIP_QUIET)
GIVE_WAYS = ((1.5, 0.05 * MM), (2.5, 0.1 * MM), (3.5, 0.2 * MM), (6.0, 0.05 * MM), (8.0, 0.1 * MM))
#: a SLIP event within this after a give-way detects it [s]
DETECT_S = 0.5
#: a give-way counts only when the object carries at least this much true contact force (all four
#: phalanges) the sample before [N]: a target the free gripper reaches as it barely touches (steel,
#: 88 mm at 2 N: 1 mN) holds nothing that could slip, and its give-way moves nothing
HELD_FORCE = 0.1
#: longest closing before the hold [s]
CLOSE_TIMEOUT = 12.0
#: the twin's true contact-force channels of both fingers
CONTACT_CHANNELS = ("true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n", "true_f_distal_l_n")


def hold_run(twin: StepTwin, monitor: Monitor, settings: GraspSettings, give_ways=()) -> dict:
    """Close, regulate, hold regulated then at a held current; give way as scheduled (module notes)."""
    ctl = GraspController(monitor, settings, hold=True)
    command = ctl.command
    t_hold = held = None
    pending = list(give_ways)
    done: list[tuple[float, float, bool]] = []  # (give-way time, step, regulated)
    slips: list[float] = []
    peaks = {"regulated": 0.0, "held": 0.0}
    n_max = int((CLOSE_TIMEOUT + REGULATED_S + HELD_S) * settings.rate_hz)
    for _ in range(n_max):
        sample = twin.step(command)
        target = ctl.force_target if held is None else None  # the held current is an open-loop hold
        events = monitor.update(sample.t, sample.current, sample.position, force_target=target)
        slips += [e.t for e in events if e.kind == EventKind.SLIP]
        travel = monitor.hold_travel
        if t_hold is not None and math.isfinite(travel):
            key = "regulated" if held is None else "held"
            peaks[key] = max(peaks[key], abs(travel))
        if held is None:
            command = ctl.next_command(sample.t, events)
        if t_hold is None and ctl.phase == Phase.HOLD:
            t_hold = sample.t
        if t_hold is None:
            if ctl.phase in (Phase.RELEASE, Phase.DONE):
                break
            continue
        age = sample.t - t_hold
        if held is None and age >= REGULATED_S:
            held = command
        if pending and age + 2.0 / settings.rate_hz >= pending[0][0]:
            offset, step = pending.pop(0)
            d = twin.disk
            centre = None if d.center is None else (d.center[0] - 0.5 * step, d.center[1])
            t_gw = max(t_hold + offset, twin.time)
            twin.give_way(t_gw, dataclasses.replace(d, diameter=d.diameter - step, center=centre, law=None))
            done.append((t_gw, step, offset < REGULATED_S))
        if age >= REGULATED_S + HELD_S:
            break
    # the twin's truth (a benchmark may read it): the contact force the object carried before each give-way
    held_forces = []
    if done:
        log = twin.log()
        total = sum(log.ground_truth(name) for name in CONTACT_CHANNELS)
        held_forces = [float(total[int(round(t * settings.rate_hz)) - 1]) for t, _, _ in done]
    return {"held": t_hold is not None, "t_hold": t_hold, "slips": slips, "give_ways": done, "peaks": peaks,
            "held_forces": held_forces}


def score(result: dict) -> tuple[int, list[tuple[float, bool, float | None, bool]]]:
    """False slips and, per give-way, (step, regulated, latency or None, whether the object was held)."""
    spans = [(t, t + DETECT_S) for t, _, _ in result["give_ways"]]
    false = sum(not any(a <= s <= b for a, b in spans) for s in result["slips"])
    found = []
    for (t, step, regulated), force in zip(result["give_ways"], result["held_forces"], strict=True):
        after = [s - t for s in result["slips"] if t <= s <= t + DETECT_S]
        found.append((step, regulated, min(after) if after else None, force >= HELD_FORCE))
    return false, found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds (rigs) per case")
    parser.add_argument("--designs", default="nylon,steel")
    parser.add_argument("--disks-mm", default="88,92,95")
    parser.add_argument("--stiffness", default="3e4,3e3", help="disk contact stiffnesses [N/m]")
    parser.add_argument("--force-n", type=float, default=2.0)
    args = parser.parse_args(argv)
    settings = GraspSettings(force=args.force_n, timeout=CLOSE_TIMEOUT + REGULATED_S + HELD_S)
    disks = [float(d) * MM for d in args.disks_mm.split(",")]
    stiffnesses = [float(k) for k in args.stiffness.split(",")]
    started = time.perf_counter()
    totals = {"clean": 0, "false_clean": 0, "false_slipping": 0, "skipped": 0, "no_hold": 0, "not_held": 0}
    detections: dict[tuple[float, bool], list[float | None]] = {}
    peaks = {"regulated": [], "held": []}
    slip_travel = None
    for design in args.designs.split(","):
        backend = TwinBackend(design=design)
        gripper = GripperModel(backend.config.design)
        levels = design_contact_levels(gripper).pair
        calibrations = [calibrate_log(run(Calibration(), backend, seed=s)) for s in range(args.seeds)]
        for k_disk in stiffnesses:
            config = dataclasses.replace(backend.config, imperfections=dataclasses.replace(
                backend.config.imperfections, disk_stiffness=k_disk))
            for diameter in disks:
                case_false = case_n = 0
                case_hits = [0] * len(GIVE_WAYS)
                case_held = [0] * len(GIVE_WAYS)
                for seed in range(args.seeds):
                    cfg = grasp_monitor_config(calibrations[seed], gripper, levels=levels)
                    slip_travel = cfg.slip_travel
                    runs = []
                    for give_ways in ((), GIVE_WAYS):
                        try:
                            twin = StepTwin(config, diameter, seed=seed, initial_current=settings.open_current,
                                            history=bool(give_ways))
                        except (ObjectSizeError, LinkageClosureError):
                            totals["skipped"] += 1
                            break
                        runs.append(hold_run(twin, Monitor(cfg), settings, give_ways))
                    if len(runs) < 2:
                        continue
                    clean, slipping = runs
                    if not (clean["held"] and slipping["held"]):
                        totals["no_hold"] += 1
                        continue
                    totals["clean"] += 1
                    case_n += 1
                    totals["false_clean"] += len(clean["slips"])
                    case_false += len(clean["slips"])
                    for key in peaks:
                        peaks[key].append(clean["peaks"][key])
                    false, found = score(slipping)
                    totals["false_slipping"] += false
                    for j, (step, regulated, latency, held) in enumerate(found):
                        if not held:
                            totals["not_held"] += 1
                            continue
                        detections.setdefault((step, regulated), []).append(latency)
                        case_hits[j] += latency is not None
                        case_held[j] += 1
                print(f"  {design:5s} {diameter / MM:4.0f} mm {k_disk:7.0f} N/m: {case_n} rigs, false slips on clean "
                      f"holds {case_false}; give-ways detected (in order) "
                      f"{' '.join(f'{a}/{b}' for a, b in zip(case_hits, case_held, strict=True))}", flush=True)
    print(f"\nslip test: slip_travel {slip_travel * 1e6:.0f} um over the window beyond the drift "
          f"(sensgrip.online.monitor); {time.perf_counter() - started:.0f} s")
    print(f"clean holds: {totals['clean']} rigs x (regulated {REGULATED_S:g} s + held current {HELD_S:g} s): "
          f"false slips {totals['false_clean']} (target 0); skipped {totals['skipped']} (not tabulable), "
          f"no hold reached {totals['no_hold']}")
    for key, values in peaks.items():
        if values:
            print(f"  largest |hold_travel| {key:9s}: median {statistics.median(values) * 1e6:5.1f} um, worst "
                  f"{max(values) * 1e6:5.1f} um (threshold {slip_travel * 1e6:.0f} um: margin "
                  f"{slip_travel / max(values):.1f}x)")
    print(f"slipping runs: false slips outside the {DETECT_S:g} s after a give-way {totals['false_slipping']} (target 0); "
          f"give-ways of an object carrying < {HELD_FORCE:g} N of contact force (nothing held) left out: "
          f"{totals['not_held']}")
    for (step, regulated), lat in sorted(detections.items(), key=lambda kv: (not kv[0][1], kv[0][0])):
        hits = [v * 1e3 for v in lat if v is not None]
        where = "regulated" if regulated else "held current"
        tail = (f", latency median {statistics.median(hits):5.1f} ms, worst {max(hits):5.1f} ms" if hits else "")
        print(f"  give-way {step / MM:4.2f} mm at {where:12s}: detected {len(hits)}/{len(lat)} "
              f"({100.0 * len(hits) / len(lat):5.1f} %){tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
