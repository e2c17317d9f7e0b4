"""The streaming monitor's onsets against the offline analysis of the same Experiment-2 log.

Run::

    nice -n 10 python benchmarks/monitor_vs_offline.py              # 20 seeds, 92 mm, about a minute
    nice -n 10 python benchmarks/monitor_vs_offline.py --seeds 5 --diameters-mm 90 94
    nice -n 10 python benchmarks/monitor_vs_offline.py --angular-frequency 1   # a fast closing (~5 mm/s)

Per seed, a rig of its own: the twin's Experiment 1 (``calibrate_log``) and chirp
(``dynamics_from_chirp``: moving mass, damping and the current's ~1 ms delay) on that seed, as
``sensgrip calibrate --frf`` writes it, and Experiment 2 on the disk, 1.5 periods (its second
clamping pass starts from the open gripper; the stream starts part-way, ``starts_open=False``).
The log is fed to :class:`sensgrip.online.Monitor` one sample at a time and analysed offline by
:func:`sensgrip.estimation.analyze.analyze`.  Rows:

* **threshold, refine=False**: the monitor's clamping half- and full-contact onset samples minus
  ``analyze(method="threshold")``'s [samples] (the README's claim: within one sample);
* **the same, quasi-static**: the monitor given the calibration without its stage dynamics (what
  the monitor's detector read before it took the offline force with the dynamics on its window)
  against the same offline onsets: the mismatch that force difference makes;
* **refined (refine=True)**: the monitor's half-contact onset against
  ``analyze(method="breakpoint")``'s, in samples and in X [um]; where it was located (at the
  threshold's confirmation, later on the branch: ``ONSET_REFINED``, or not: ``REFINE_SKIPPED``),
  and the decision's latency after the onset [ms]; the same with the calibration without its
  stage dynamics (``sensgrip calibrate`` without ``--frf``) against the offline breakpoint on it.

Median and worst (largest magnitude) over the seeds; no figure is taken from a subset.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

from sensgrip.backends.twin import TwinBackend
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp
from sensgrip.estimation.pose import ContactOnset, Path, Pose
from sensgrip.experiments import Calibration, Chirp, Grasp, run
from sensgrip.online import EventKind, Monitor, MonitorConfig
from sensgrip.units import MM


def _feed(config: MonitorConfig, log) -> tuple[ContactOnset | None, list]:
    """The events of the log fed sample by sample, and the grasp's half-contact onset as the monitor last
    held it (read when it was confirmed or refined: a lift-off before the log's end clears it)."""
    monitor = Monitor(config)
    events = []
    half = None
    for a, b, c in zip(log.time.tolist(), log.channel("i_vcm_a").tolist(), log.channel("x_act_m").tolist(),
                       strict=True):
        new = monitor.update(a, b, c)
        if new:
            events.extend(new)
            if any(e.kind in (EventKind.HALF_CONTACT, EventKind.ONSET_REFINED) for e in new):
                half = next((o for o in monitor.onsets if o.pose == Pose.HALF_CONTACT), half)
    return half, events


def _first(events, kind):
    return next((e for e in events if e.kind == kind), None)


def _onset_deltas(events, offline) -> dict[str, int | None]:
    """Monitor onset sample minus offline's per pose; None where one of them has none (counted apart)."""
    out = {}
    for pose, kind in ((Pose.HALF_CONTACT, EventKind.HALF_CONTACT), (Pose.FULL_CONTACT, EventKind.FULL_CONTACT)):
        ref, e = offline.onset(pose, Path.CLAMPING), _first(events, kind)
        out[pose.name.lower()] = None if ref is None and e is None else (
            "missing" if e is None else "extra" if ref is None else e.index - ref.index)
    return out


def _summary(values: list) -> str:
    nums = [v for v in values if isinstance(v, (int, float))]
    other = [v for v in values if not isinstance(v, (int, float)) and v is not None]
    if not nums:
        return f"none ({len(other)} unmatched)" if other else "none"
    worst = max(nums, key=abs)
    text = f"median {statistics.median(nums):+g}, worst {worst:+g}, |d| <= 1 on {sum(abs(v) <= 1 for v in nums)}/{len(nums)}"
    return text + (f"; {len(other)} unmatched ({', '.join(sorted(set(map(str, other))))})" if other else "")


def _refined_row(config: MonitorConfig, log, bp, rows: dict[str, list], where: dict[str, int], key: str) -> None:
    """The refined half-contact onset of one stream against the offline breakpoint onset ``bp``."""
    half, ev = _feed(config, log)
    e_half = _first(ev, EventKind.HALF_CONTACT)
    if half is None or e_half is None:
        where["no onset"] += 1
        return
    refined = _first(ev, EventKind.ONSET_REFINED)
    if _first(ev, EventKind.REFINE_SKIPPED) is not None or half.method != "breakpoint":
        where["not refined"] += 1
    elif refined is not None:
        where["later on the branch"] += 1
    else:
        where["at confirmation"] += 1
    decided = (refined or e_half).value
    rows[key + "latency_ms"].append(round((decided - half.index) * 1e3 * float(log.time[1] - log.time[0]), 1))
    if bp is not None:
        rows[key + ("samples" if key else "ref_samples")].append(half.index - bp.index)
        rows[key + ("um" if key else "ref_um")].append(round((half.x - bp.x) * 1e6, 2))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--diameters-mm", type=float, nargs="+", default=[92.0])
    ap.add_argument("--angular-frequency", type=float, default=0.3,
                    help="the grasp's current frequency [rad/s] (default 0.3, II.G2)")
    args = ap.parse_args(argv)
    if not args.angular_frequency > 0.0:
        ap.error(f"--angular-frequency must be > 0, got {args.angular_frequency}")
    backend = TwinBackend()
    for d_mm in args.diameters_mm:
        rows: dict[str, list] = {k: [] for k in ("thr_half", "thr_full", "qs_half", "qs_full", "ref_samples",
                                                 "ref_um", "latency_ms", "nd_samples", "nd_um", "nd_latency_ms")}
        where_nd: dict[str, int] = {"at confirmation": 0, "later on the branch": 0, "not refined": 0, "no onset": 0}
        where: dict[str, int] = {"at confirmation": 0, "later on the branch": 0, "not refined": 0, "no onset": 0}
        for seed in range(args.seeds):
            cal = calibrate_log(run(Calibration(), backend, seed=seed))
            cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=seed), cal.params.k))
            log = run(Grasp(diameter=d_mm * MM, periods=1.5, angular_frequency=args.angular_frequency), backend,
                      seed=seed)
            thr = analyze(log, cal, method="threshold").pose
            bp = analyze(log, cal, method="breakpoint").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
            _, ev = _feed(MonitorConfig(cal, starts_open=False, refine=False), log)
            dd = _onset_deltas(ev, thr)
            rows["thr_half"].append(dd["half_contact"])
            rows["thr_full"].append(dd["full_contact"])
            _, ev = _feed(MonitorConfig(dataclasses.replace(cal, dynamics=None), starts_open=False, refine=False), log)
            dd = _onset_deltas(ev, thr)
            rows["qs_half"].append(dd["half_contact"])
            rows["qs_full"].append(dd["full_contact"])
            _refined_row(MonitorConfig(cal, starts_open=False), log, bp, rows, where, "")
            plain = dataclasses.replace(cal, dynamics=None)
            bp_plain = analyze(log, plain, method="breakpoint").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
            _refined_row(MonitorConfig(plain, starts_open=False), log, bp_plain, rows, where_nd, "nd_")
        print(f"Experiment 2, {d_mm:g} mm, 1.5 periods at {args.angular_frequency:g} rad/s, {args.seeds} seeds "
              "(a rig per seed, calibrated with its chirp's "
              "stage dynamics):")
        print("  threshold, refine=False, monitor - analyze(method='threshold') [samples]:")
        print(f"    half contact: {_summary(rows['thr_half'])}")
        print(f"    full contact: {_summary(rows['thr_full'])}")
        print("  the same with the quasi-static force (the calibration's dynamics left out of the monitor) [samples]:")
        print(f"    half contact: {_summary(rows['qs_half'])}")
        print(f"    full contact: {_summary(rows['qs_full'])}")
        _print_refined("refine=True, half contact, monitor - analyze(method='breakpoint'):", rows, where, "ref_", "")
        _print_refined("refine=True, the calibration without its stage dynamics (no --frf), against analyze's "
                       "breakpoint on it:", rows, where_nd, "nd_", "nd_")
    return 0


def _print_refined(title: str, rows: dict, where: dict, key: str, latency: str) -> None:
    """One refine=True block: the onsets' differences in samples and um, where they were located, the latency."""
    print("  " + title)
    print(f"    [samples] {_summary(rows[key + 'samples'])}")
    print(f"    [um]      {_summary(rows[key + 'um'])}")
    print("    located: " + ", ".join(f"{k} {v}" for k, v in where.items()))
    lat = rows[latency + "latency_ms"]
    if lat:
        print(f"    decided after the onset [ms]: median {statistics.median(lat):g}, worst {max(lat):g}")


if __name__ == "__main__":
    raise SystemExit(main())
