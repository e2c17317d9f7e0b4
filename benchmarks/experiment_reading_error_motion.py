"""EXPERIMENT (not wired into the library): the encoder's periodic error removed from X, then a short
derivative window in motion; scored on the robot sessions' onsets (benchmarks/session_robot_grasps.py).

Question (stop 28, branch dynx).  The robot sessions' clamping half-contact onsets are 87 % within
their stated 2 sigma: near the touch F^ - F follows ~0.6 m x'' of the true motion, because the 51 ms
window (:data:`sensgrip.estimation.force.DYNAMICS_WINDOW`) passes only about half of the ~16-20 Hz
speed swings and smears the contact's deceleration.  The long window is kept in motion because the
encoder's position-periodic error e(X) reads at speed v as a vibration at v / p.  Does removing an
e(X) identified from the log let a short window serve in motion?

What the robot's motion is.  The controller's speed loop (active damping on the read speed,
sensgrip.online.controller) reacts to the reading's e'(t): on the twin the *true* slider motion holds
an X-locked component as large as e itself (seed 1, 2 mm/s: |x_true| at 0.125 mm 0.1-6.8 um against
|e| 0.1-7.7 um; the read X holds ~0.55 of e).  So a fit of "smooth in t + sinusoids in X" to the read
X alone would take the real swings for reading error: e has to be identified through the force.

Estimator (:func:`reading_error`, reads t, I, X and the calibration only).  The short-window F^
``r = F_s(X) - m D2[X] - c D1[X]`` (F_s eq 19 with the delayed current, D the 25 ms quartic) carries
e linearly: ``r = F_load + B[e]``, ``B[g] = F_s'(X) g - m D2[g] - c D1[g]`` (to first order: on the
twin the linearisation leaves 0.4 uN of 1.3 mN).  e is modelled as ``sum_k phi_k(X) (alpha_k +
beta_k I + gamma_k |I|)``, phi_k cos and sin of the log's encoder lines
(:func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`, rule "confirmed"): a field
error of the coil may scale with I or |I| (the twin's does with |I|), so both are offered and the
data choose (on seed 1: 6.9 and 1.7 um/A on |I| for the 0.125 and 0.25 mm lines, the twin's 7.0 and
2.0; the other coefficients < 0.1 um/A).  Pooled over every window of ``WINDOW`` moving samples
(|x'| > ``MOVING_SPEED``) of the log, each window's cubic trend in t projected out (the load force,
the calibration's slow errors), windows whose low-passed residual exceeds ``TRIM`` times the
median dropped (contact kinks), three passes.  On the 20 rigs it leaves 0.36-1.70 um rms of the
twin's 2.8-3.4 um.  Not window-local: it needs the whole log (a monitor's window cannot), so a
library version would identify the coefficients once (calibration) and store them.

Variants (``--variant``): ``base`` (the library as it is); ``derivatives`` (X - e^ only inside the
stage-dynamics derivatives); ``reading`` (the log's X replaced by X - e^ for the whole analysis:
eq 19, the detector, the derivatives).  ``--motion-window MS,ORDER`` blends the derivatives in motion
(above :data:`~sensgrip.estimation.force.RESOLVED_SPEEDS`) to that Savitzky-Golay window instead of
the long one; ``--oracle`` takes the twin's own e (benchmarks may read truth) for the bound.

Measured on main at a31c9e4, 20 seeds (0-19), 80 grasps: half-contact onsets found, |error| median
(worst) [mm], within 2 stated sigma.  The rows "oracle reading, 25,4", "estimated derivatives, 25,4"
and "estimated reading, 25,4 / 35,4" are this script's; the rest came from a scratch harness of the
same hooks (its "estimated reading, 25,4" row agreed with this script's to every digit)::

    variant                         clamping half                  releasing half
    base                            79, 0.0084 (0.031), 87.3 %      79, 0.0151 (0.209), 100 %
    base, --motion-window 25,4      79, 0.0075 (0.031), 84.8 %      78, 0.0145 (0.157), 100 % (sigma med 0.130)
    oracle derivatives, 25,4        80, 0.0066 (0.087), 90.0 %      78, 0.0064 (0.141), 100 %
    oracle reading                  80, 0.0064 (0.045), 91.2 %      79, 0.0165 (0.157), 100 %
    oracle reading, 25,4            80, 0.0044 (0.015), 97.5 %      79, 0.0057 (0.123), 98.7 %
    estimated derivatives, 25,4     80, 0.0064 (0.082), 85.0 %      78, 0.0075 (0.164), 100 %
    estimated reading, long         78, 0.0062 (0.029), 89.7 %      79, 0.0160 (0.161), 100 %
    estimated reading, 25,4         78, 0.0047 (0.025), 94.9 %      78, 0.0066 (0.149), 100 %
    estimated reading, 35,4         77, 0.0048 (0.025), 93.5 %      78, 0.0062 (0.132), 100 %
    --periods-from grasp (stop 28, main 68768c0, this script):
    estimated reading, long         80, 0.0070 (0.066), 88.8 %      79, 0.0161 (0.151), 100 %
    estimated reading, 25,4         80, 0.0055 (0.032), 91.2 %      78, 0.0056 (0.076), 100 %
    estimated reading, 35,4         80, 0.0055 (0.025), 92.5 %      79, 0.0055 (0.133), 100 %

(oracle derivatives with RESOLVED_SPEEDS raised to 100/300 mm/s instead of the window: 80, 0.0084
(0.048), 88.8 %.)  So the derivatives alone do not carry it: eq 19 and the detector must read X less
e as well (the onset's X itself holds e, and F^'s -K e stays in the F^(X) the detector fits).  The
estimated variant reaches the coverage but misses two clamping onsets (85 mm disks, seeds 2 and 3)
and one releasing onset more than the base (seed 18, 95 mm): not GO as it stands.  The misses come
with X - e^ in eq 19 and the detector, not with the short window: the estimated ``reading`` variant
with the long window also finds 78, the ``derivatives`` one 80; the oracle's ``reading`` finds 80.
With the lines from a slow 92 mm grasp of the same rig instead (``--periods-from grasp``, what
``sensgrip calibrate --encoder-periods-from`` stores) no onset is missed that the base finds, and
one more is found: the 35 ms quartic in motion gives clamping 80 of 80, 0.0055 (0.025) mm, 92.5 %
within 2 sigma, releasing 79 of 80, 0.0055 (0.133) mm, 100 %, diameters 80 of 80, 0.050 (0.463) mm,
98 % within 2 sigma (the base: 79, 0.054 (0.487) mm, 99 %): the criteria of the experiment (no
more onsets missed, the error no worse, the coverage up) are met there.  On the slow Experiment-2
grasps of benchmarks/estimation_figures.py (``--experiment2``: seeds 0-19, 88-94 mm, 1.5 periods,
the rig's calibration, the lines from its 92 mm grasp, the library's windows) X - e^ does harm:
onsets 0.0053 (0.0185) mm, 100 % within 2 sigma on X against 0.0052 (3.61) mm, 96.7 % on X - e^
(one onset 3.6 mm off); model diameters 0.012 (0.111) mm, 98.8 % against 0.015 (0.098) mm, 97.5 %.
So it is not in the library.
e^'s residual (0.4-1.7 um) is largest on the rigs with the misses and the late onsets (seeds 2,
3, 15: 1.3-1.5 um), where the lines found are off the twin's by up to 1 % (a 0.2522 mm line for
0.25: over a 10 mm stroke its phase drifts); refining each period by a scan of
+-1 % on the pooled fit's residual did not lower it (seed 15: 1.46 -> 1.61 um).  The motion
window's blend is built on a uniform 1 kHz clock (robot logs have no gaps).

Run::

    python benchmarks/experiment_reading_error_motion.py --variant reading --motion-window 25,4
    python benchmarks/experiment_reading_error_motion.py --variant reading --motion-window 25,4 --oracle
    python benchmarks/experiment_reading_error_motion.py --variant reading --motion-window 35,4 --periods-from grasp
    python benchmarks/experiment_reading_error_motion.py --experiment2   # the slow grasps on X and on X - e^
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parent))
import estimation_figures as ef  # noqa: E402 - --experiment2: the same rig calibration, disks and truth
from _seeds import rows_over_seeds  # noqa: E402
from session_grasps import seed_rig  # noqa: E402
from session_robot_grasps import robot_session, true_touches  # noqa: E402

import sensgrip.estimation.force as force_module  # noqa: E402
from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.devices.encoder import periodic_error  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.calibration_file import encoder_periods_from_log  # noqa: E402
from sensgrip.estimation.clock import fit_log_clock  # noqa: E402
from sensgrip.estimation.pose import Path, Pose, label_paths  # noqa: E402
from sensgrip.estimation.session import analyze_grasps  # noqa: E402
from sensgrip.experiments import Grasp, run  # noqa: E402
from sensgrip.mechanics import GripperModel  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: samples per identification window [-]: 0.25 s at 1 kHz, 0.5 mm at 2 mm/s (4 periods of 0.125 mm)
WINDOW = 250
#: least |x'| of the long window over a whole window for it to count as moving [m/s] (the reading
#: error reads as a vibration only in motion; at rest it is a constant offset)
MOVING_SPEED = 0.5e-3
#: low-passed window residual / median above which a window is dropped [-] (a contact kink the cubic
#: trend cannot follow; the periodic-error module's MISFIT_RATIO)
TRIM = 3.0
#: amplitude regressors of each line: 1, I and |I| (the coil's field scales with I; the twin's error with |I|)
AMPLITUDES = ("1", "I", "|I|")
#: the analysis's variants
VARIANTS = ("base", "derivatives", "reading")

#: where the estimated variant's encoder lines come from: the session log itself, or a slow
#: Experiment-2 grasp of the same rig (92 mm, 1.5 periods), as ``sensgrip calibrate
#: --encoder-periods-from`` reads them into a calibration
PERIOD_SOURCES = ("session", "grasp")

_STATE: dict = {"variant": "base", "motion": None, "oracle": False, "e": None, "t0": 0.0, "dt": 1e-3,
                "periods_from": "session"}


def reading_error(time: np.ndarray, current: np.ndarray, position: np.ndarray, calibration,
                  periods: tuple[float, ...]) -> np.ndarray:
    """The encoder's position-periodic reading error e^ per sample [m] (module notes).

    Parameters
    ----------
    time, current, position : numpy.ndarray
        The log's t [s], I [A] (the calibration's channel) and X [m].
    calibration : ForceCalibration
        With stage dynamics (the basis holds ``m D2`` and ``c D1``).
    periods : tuple of float
        The encoder's lines [m].

    Returns
    -------
    numpy.ndarray
        e^ [m]; zeros without periods or moving windows.
    """
    n = position.size
    dyn = calibration.dynamics
    if dyn is None or not periods:
        return np.zeros(n)
    clock = fit_log_clock(time)
    delayed = force_module._delayed_current("reading_error", current, None, dyn.delay, clock.step)[0] \
        if dyn.delay > 0.0 else current
    f_s = np.asarray(force_module.estimate_force_with_uncertainty(calibration, delayed, position).force, dtype=float)
    h = 1e-6  # [m] central difference of eq 19 at fixed I: the guide and K_f' terms
    slope = (np.asarray(force_module.estimate_actuator_force(calibration.params, delayed, position + h))
             - np.asarray(force_module.estimate_actuator_force(calibration.params, delayed, position - h))) / (2 * h)
    short = force_module._motion_filter(time, position, force_module.DYNAMICS_SHORT_WINDOW, clock,
                                        force_module.DYNAMICS_SHORT_ORDER)
    speed = force_module._motion_block(position, force_module._motion_filter(time, position,
                                                                             force_module.DYNAMICS_WINDOW, clock),
                                       0, n, acceleration=False)[0]

    def derivatives(signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return force_module._motion_block(signal, short, 0, n)

    v_s, a_s = derivatives(position)
    r = f_s - dyn.moving_mass * a_s - dyn.damping * v_s
    scale = {"1": np.ones(n), "I": current, "|I|": np.abs(current)}
    shapes, columns = [], []
    for period in periods:
        w = 2.0 * np.pi / period
        for phi in (np.cos(w * position), np.sin(w * position)):
            for name in AMPLITUDES:
                g = phi * scale[name]
                d1, d2 = derivatives(g)
                shapes.append(g)
                columns.append(slope * g - dyn.moving_mass * d2 - dyn.damping * d1)
    basis = np.column_stack(columns)
    moving = np.abs(speed) > MOVING_SPEED
    starts, k = [], 0
    while k + WINDOW <= n:
        if moving[k:k + WINDOW].all():
            starts.append(k)
            k += WINDOW
        else:
            k += WINDOW // 5
    if not starts:
        return np.zeros(n)
    q, _ = np.linalg.qr(np.column_stack([np.linspace(-1.0, 1.0, WINDOW) ** p for p in range(4)]))
    idx = np.array(starts)[:, None] + np.arange(WINDOW)[None, :]
    rw = r[idx]
    rw = rw - (rw @ q) @ q.T
    bw = basis[idx]
    bw = bw - np.einsum("wnp,nq,mq->wmp", bw, q, q, optimize=True)
    keep = np.ones(len(starts), dtype=bool)
    sol = np.zeros(basis.shape[1])
    for _ in range(3):
        a = bw[keep].reshape(-1, basis.shape[1])
        norm = np.sqrt((a * a).sum(axis=0))
        norm[norm == 0.0] = 1.0
        sol = np.linalg.lstsq(a / norm, rw[keep].ravel(), rcond=None)[0] / norm
        res = rw - bw @ sol
        slow = np.apply_along_axis(lambda z: np.convolve(z, np.ones(25) / 25.0, mode="same"), 1, res)
        rms = np.sqrt((slow ** 2).mean(axis=1))
        keep = rms <= TRIM * statistics.median(rms[keep].tolist())
    return np.column_stack(shapes) @ sol


def _install() -> None:
    """The variants' hooks in the force module (the derivatives of X - e^; the motion window)."""
    dynamics_filters, resolved_block = force_module._dynamics_filters, force_module._resolved_block
    corrected: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    motion_filters: dict[int, tuple[object, object]] = {}

    def filters_hook(time, position, clock=None, encoder_count=force_module.ENCODER_COUNT):
        e = _STATE["e"]
        if _STATE["variant"] == "derivatives" and e is not None:
            k0 = int(round((float(time[0]) - _STATE["t0"]) / _STATE["dt"]))
            fixed = position - e[k0:k0 + position.size]
            corrected[id(position)] = (position, fixed)
            return dynamics_filters(time, fixed, clock, encoder_count)
        return dynamics_filters(time, position, clock, encoder_count)

    def block_hook(position, filters, a, b, level=None):
        held = corrected.get(id(position))
        if held is not None and held[0] is position:
            position = held[1]
        out = resolved_block(position, filters, a, b, level)
        if _STATE["motion"] is None:
            return out
        held = motion_filters.get(id(filters))
        if held is None or held[0] is not filters:
            window, order = _STATE["motion"]
            held = (filters, force_module._motion_filter(np.arange(position.size) * _STATE["dt"], position, window,
                                                         None, order))
            motion_filters[id(filters)] = held
        v_m, a_m = force_module._motion_block(position, held[1], a, b)
        rest = out.at_rest
        return force_module.ResolvedMotion(rest * out.velocity + (1 - rest) * v_m,
                                           rest * out.acceleration + (1 - rest) * a_m, out.unresolved,
                                           rest * out.weight + (1 - rest) / force_module.RING_GAIN_CORRECTION, rest)

    force_module._dynamics_filters, force_module._resolved_block = filters_hook, block_hook


def slow_grasp_lines(backend, calibration, seed: int) -> tuple[float, ...]:
    """The encoder's lines [m] from a slow Experiment-2 grasp of the rig (92 mm, estimation_figures'
    periods), as ``sensgrip calibrate --encoder-periods-from`` finds them (rule "confirmed")."""
    grasp = run(Grasp(diameter=92.0 * MM, periods=ef.PERIODS), backend, seed=seed)
    return encoder_periods_from_log(grasp, calibration, rule="confirmed")


def seed_rows(seed: int) -> list[dict]:
    """One row per grasp: the clamping and releasing onsets against the twin's touches, the diameter."""
    _STATE["e"] = None  # the session's monitor runs on the library as it is
    backend, gripper, cal, disks = seed_rig(seed)
    log, eff, _ = robot_session(backend.config, cal, gripper, disks, seed)
    t, x = log.time, log.channel("x_act_m")
    if _STATE["variant"] != "base":
        if _STATE["oracle"]:
            e = periodic_error(log.ground_truth("true_x_act_m"), log.ground_truth("true_i_vcm_a"),
                               backend.config.encoder)
        else:
            periods = (encoder_periods_from_log(log, cal, rule="confirmed") if _STATE["periods_from"] == "session"
                       else slow_grasp_lines(backend, cal, seed))
            e = reading_error(t, log.channel(cal.current_channel), x, cal, periods)
        _STATE.update(e=e, t0=float(t[0]), dt=float(np.median(np.diff(t))))
        if _STATE["variant"] == "reading":
            log = log.with_channels(x_act_m=x - e)
            _STATE["e"] = None
    grasps, _ = analyze_grasps(log, cal, design=gripper)
    rows = []
    for k, _d in enumerate(disks):
        row = {"seed": seed}
        if len(grasps) == len(disks) and grasps[k].result is not None:
            res = grasps[k].result
            if res.diameter is not None and res.diameter.diameter is not None:
                row["diameter"] = (res.diameter.diameter - eff[k], res.diameter.uncertainty)
            for path in Path:
                truth = true_touches(log, grasps[k].span.samples, res.pose.path, path)[Pose.HALF_CONTACT]
                o = res.pose.onset(Pose.HALF_CONTACT, path)
                row[path.value] = (truth, None if o is None else o.x, None if o is None else o.uncertainty)
        rows.append(row)
    return rows


def experiment2_rows(seed: int) -> list[dict]:
    """The slow Experiment-2 grasps of estimation_figures.py (88-94 mm) analysed on X and on X - e^:
    per log and variant the onsets' (error, sigma) against the true touches and the model diameter's."""
    model = GripperModel(load_design("nylon"))
    backend = ef.backend_for("default")
    cal = ef.calibrate_rig("default", backend, seed, run_term="thesis")
    periods = slow_grasp_lines(backend, cal, seed)
    rows = []
    for d in ef.ONSET_DISKS_MM:
        log = run(Grasp(diameter=d * MM, periods=ef.PERIODS), backend, seed=seed)
        x = log.channel("x_act_m")
        e = reading_error(log.time, log.channel(cal.current_channel), x, cal, periods)
        eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
        truth = ef._true_onsets(log, label_paths(x))
        for variant, read in (("X", log), ("X - e^", log.with_channels(x_act_m=x - e))):
            res = analyze(read, cal, design=model)
            onsets = [(o.x - tv, o.uncertainty) for key, tv in truth.items() if tv is not None
                      for o in [res.pose.onset(*key)] if o is not None]
            dia = res.diameter
            rows.append({"seed": seed, "variant": variant, "onsets": onsets,
                         "diameter": None if dia is None or dia.diameter is None
                         else (dia.diameter - eff, dia.uncertainty)})
    return rows


def _experiment2(rest: list[str]) -> int:
    _, rows = rows_over_seeds(__doc__, experiment2_rows, rest)
    for variant in ("X", "X - e^"):
        mine = [r for r in rows if r["variant"] == variant]
        on = [c for r in mine for c in r["onsets"]]
        dia = [r["diameter"] for r in mine if r["diameter"] is not None]
        on_err, dia_err = [abs(e) for e, _ in on], [abs(e) for e, _ in dia]
        on_in = statistics.mean(abs(e) <= 2 * s for e, s in on)
        dia_in = statistics.mean(abs(e) <= 2 * s for e, s in dia)
        print(f"Experiment 2 on {variant}: onsets {len(on)}, |error| {statistics.median(on_err) / MM:.4f} "
              f"({max(on_err) / MM:.4f}) mm, within 2 sigma {on_in:.1%}; model diameters {len(dia)}, |error| "
              f"{statistics.median(dia_err) / MM:.4f} ({max(dia_err) / MM:.4f}) mm, within 2 sigma {dia_in:.1%}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--variant", choices=VARIANTS, default="base")
    ap.add_argument("--motion-window", default=None, help="MS,ORDER: the derivative window in motion")
    ap.add_argument("--oracle", action="store_true", help="the twin's own e (the bound)")
    ap.add_argument("--periods-from", choices=PERIOD_SOURCES, default="session",
                    help="the estimated e's encoder lines: from the session log, or from a slow 92 mm grasp of the rig")
    ap.add_argument("--experiment2", action="store_true",
                    help="instead: the slow Experiment-2 grasps of estimation_figures.py on X and on X - e^")
    mine, rest = ap.parse_known_args(argv)
    if mine.experiment2:
        return _experiment2(rest)
    if mine.motion_window:
        ms, order = mine.motion_window.split(",")
        _STATE["motion"] = (float(ms) * 1e-3, int(order))
    _STATE.update(variant=mine.variant, oracle=mine.oracle, periods_from=mine.periods_from)
    _install()
    _, rows = rows_over_seeds(__doc__, seed_rows, rest)
    print(f"variant {mine.variant}, motion window {mine.motion_window or 'long'}, "
          f"{'oracle' if mine.oracle else 'estimated'} e, {len({r['seed'] for r in rows})} rigs")
    for path in Path:
        cells = [r[path.value] for r in rows if path.value in r and r[path.value][0] is not None]
        found = [c for c in cells if c[1] is not None]
        err = [abs(c[1] - c[0]) for c in found]
        cover = statistics.mean(abs(c[1] - c[0]) <= 2 * c[2] for c in found)
        print(f"{path.value} half onsets: {len(found)} of {len(cells)}, |error| {statistics.median(err) / MM:.4f} "
              f"({max(err) / MM:.3f}) mm, stated sigma median {statistics.median(c[2] for c in found) / MM:.4f} mm, "
              f"within 2 sigma {cover:.1%}")
    d = [r["diameter"] for r in rows if "diameter" in r]
    cover = statistics.mean(abs(e) <= 2 * s for e, s in d)
    print(f"diameters: {len(d)}, |error| {statistics.median(abs(e) for e, _ in d) / MM:.4f} "
          f"({max(abs(e) for e, _ in d) / MM:.3f}) mm, within 2 sigma {cover:.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
