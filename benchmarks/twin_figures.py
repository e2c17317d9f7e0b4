"""Issue 3 figures: the digital twin's logs measured with the thesis's own estimators.

Run::

    python benchmarks/twin_figures.py           # every figure over seed sets (about 20-30 min on 2 cores)
    python benchmarks/twin_figures.py --quick   # 2 sets of 3 seeds, III.A on 1 set (~1.5 min)
    python benchmarks/twin_figures.py --sets 20 --set-size 12 --repeat-sets 5   # the default, spelled out

Prints a markdown table (figure | thesis | twin | target | reached) and notes.  Every log comes
from the public API on the path ``sensgrip twin ...`` takes: ``run(protocol, TwinBackend(),
seed=s)`` with the twin's defaults (nylon design, sourced imperfections, 'perfect source' current
reading).  Estimates read only measured channels (``Log.channel``: ``i_cmd_a``, ``i_vcm_a``,
``x_act_m``, ``load_mass_kg``); ground truth (``Log.ground_truth``) is read only where the
figure is about truth: the coil temperature of Fig. 8 and the true contact onset of item 7.
Figures that depend on random draws (amplifier gain scatter, disk shape and placement, encoder
noise) are run over disjoint seed sets (default 20 sets of 12 seeds; III.A, 14 runs per seed, on
5 sets) and reported as the median of the set medians, the worst set, how many sets meet the
target, and the range over all seeds: a figure reached on one set of 12 seeds may be a lucky set.
A row is reached only if every set meets its target.  Every figure survives every seed: a seed
whose log gives no usable window is counted, not fatal.

Figures (thesis sources)
------------------------
1. Stage eigenfrequency and damping from the chirp FRF (5.5.5, Fig. 22: 9.5 Hz), with
   :func:`sensgrip.estimation.frf.identify_stage`.
2. Voltage step 10.7 V (5.5.2, Figs. 7-8): the current peak against E / R = 10.7 / 10.22 =
   1.047 A (the thesis prints 1.04 A, truncated; we compare with the unrounded value), and
   the thermal settling: temperature rise and current after 1000-3000 s, the thermal time
   constant from eq 7 fitted to the log (against R_T C_T = 18.52 x 24 = 444 s) and the apparent
   exponential time constant of the temperature rise.
3. Experiment 1 at 0 g against Table 8 (5.5.5), with the explanation of the gap (below).
4. Fig. 13 / III.C: drive-stiffness bandwidth (max - min of eq 21) for 0.05, 0.1 and 0.5 mm on
   a 90 mm disk (Experiment 2; clamping branch from X = 0 to before the proximal contact;
   actuator force from eq 19 with the published calibration ``THESIS_ACTUATOR_FORCE`` on the
   measured I and X, as the thesis used its calibration): 242 / 95 / 8 N/m.
5. III.A: displacement spread (max - min) / 2 across the 14 repetitions on the 94 mm disk at
   equal commanded current: maximum about +-0.018 mm; +-0.0079 N of force at 0.4 A; and its
   shape: the spread before any contact, at the proximal contact (where the thesis's maximum
   sits) and after the distal one (where it does not rise), from the twin's truth.
6. Fig. 12 / III.B: residual of the eq 20 calibration fitted on Experiment 1 with 0, 50 and
   100 g: within +-0.08 N.
7. Experiment 2 on 92 mm: the proximal contact detected from measured channels (eq 21 on a
   0.2 mm interval crossing 400 N/m, II.G2 / III.E) and the true contact, against the exact
   kinetostatic onset of the twin's as-built right finger.
8. Speed of one Experiment-2 period (20.9 s at 1 kHz) through the public API (<= 2 s).

Why the twin does not reproduce Table 8
---------------------------------------
The twin's VCM and guide are the published eq 12 fit (a = 0.0017 N/(A mm^2), b = -0.0484
N/(A mm), c = 4.9598 N/A, K = 0.6162 N/mm).  At 0 g, F_act = 0, so the settled X solves
(a X^2 + b X + c) I = K X; that gives 0.799 mm at 0.1 A (Table 8: 0.611) and 10.54 mm at
1.4 A (9.991).  Put the other way, eq 19 with the published parameters gives F_act = +0.117,
+0.110, +0.083, -0.007, -0.010, +0.042, +0.183, +0.348 N at Table 8's eight rows instead of 0:
the published parameters do not describe Table 8 within their own +-0.08 N.  They cannot be
Table 8's fit either: a table with F = 0 everywhere only fixes ratios (its least-squares
solution is a = b = c = K = 0).  The thesis fitted them with 50/100/200/500 g (5.5.5) and
0/50/100 g (II.G1) on an encoder still disturbed by the coil field.  With K fixed at 0.6162
N/mm, Table 8 alone wants a falling force constant (a = -0.018, b = +0.200, c = 4.18: residual
within +-0.053 N), not the published one.  The stage's own weight is not the cause: the
0.173 kg moving mass sags the vertical stage by m g / K = 2.75 mm, and the twin zeroes the
encoder at that unloaded vertical rest (5.5.5: X0 = 0), so the weight cancels out of eq 19; a
zero taken elsewhere would shift every Table 8 row by millimetres, far more than the gap.  A
constant force offset does not close it either (best 0.108 N, still 0.109 N rms).  So a twin
built on the published a, b, c, K reproduces the published model, not Table 8; the row errors
below are that model's, plus the amplifier's gain scatter (the reading is the commanded current).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.vcm import force_constant
from sensgrip.estimation.calibration import (
    THESIS_ACTUATOR_FORCE,
    ActuatorForceParams,
    estimate_actuator_force,
    fit_calibration_from_log,
)
from sensgrip.estimation.frf import identify_stage
from sensgrip.estimation.pose import detect_contact
from sensgrip.estimation.stiffness import (
    BranchDirection,
    drive_stiffness,
    split_branches,
    stiffness_bandwidth,
)
from sensgrip.experiments import (
    TABLE_8_CURRENTS,
    Calibration,
    Chirp,
    Grasp,
    Repeatability,
    VoltageStep,
    run,
    split_runs,
)
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.twin.gripper_load import tabulate_gripper_load
from sensgrip.twin.simulate import simulate, twin_disk
from sensgrip.reference import THESIS
from sensgrip.units import MM

# -- thesis numbers: sensgrip.reference holds each with its source (benchmark units here) ----
F_EIGEN = THESIS["stage_eigenfrequency"].value  # [Hz] 5.5.5, Fig. 22
STEP_VOLTAGE = 10.7  # [V] 5.5.2
R_COIL = 10.22  # [ohm] Table 6
RT_CT = 18.52 * 24.0  # [s] Table 6: R_T C_T = 444.5 s
TABLE_8_X_MM = tuple(round(v / MM, 3) for v in THESIS["table8_x"].value)  # [mm] Table 8, 0 g
FIG13_INTERVALS_MM = tuple(round(v / MM, 3) for v in THESIS["fig13_intervals"].value)  # [mm] Fig. 13
FIG13_BANDS = THESIS["fig13_bands"].value  # [N/m] III.C
FIG13_PERCENT = (120, 45, 4)  # [% of the mean] III.C
SPREAD_MAX_MM = round(THESIS["repeat_spread_x"].value / MM, 3)  # [mm] III.A, Fig. 11b
SPREAD_FORCE_04 = THESIS["repeat_spread_force_04"].value  # [N] III.A, at 0.4 A
RESIDUAL_MAX = THESIS["force_residual_band"].value  # [N] III.B, Fig. 12
CONTACT_INTERVAL = THESIS["pose_interval"].value  # [m] III.D, 5.5.6
TABLE_5_REGION_I_92 = round(THESIS["transition_I"].value[1] / MM, 2)  # [mm] Table 5, 92 mm, experiment
HYSTERESIS_MM = tuple(round(v / MM, 2) for v in THESIS["release_shift"].value)  # [mm] III.H, Fig. 18 (92 mm)

# -- benchmark choices -------------------------------------------------------------------------
BAND_RTOL = 0.25  # relative tolerance on bands and spreads: a max - min over one log scatters ~10-20 % per seed
FIG13_MARGIN = 0.1 * MM  # [m] estimates end this far before the detected contact (half the 0.2 mm interval)


@dataclass(frozen=True)
class Row:
    """One line of the printed table."""

    figure: str
    thesis: str
    twin: str
    target: str
    reached: bool | None

    def __post_init__(self) -> None:
        if self.reached is not None:  # numpy comparisons give numpy.bool_
            object.__setattr__(self, "reached", bool(self.reached))

    def render(self) -> str:
        mark = "-" if self.reached is None else ("yes" if self.reached else "NO")
        return f"| {self.figure} | {self.thesis} | {self.twin} | {self.target} | {mark} |"


def _within(value: float, reference: float, rtol: float) -> bool:
    return abs(value - reference) <= rtol * abs(reference)


# -- shared estimators (measured channels only) -------------------------------------------------

def measured_force(log: Log, params: ActuatorForceParams = THESIS_ACTUATOR_FORCE) -> np.ndarray:
    """Eq 19 on the measured current and encoder reading [N]."""
    return np.asarray(estimate_actuator_force(params, log.channel("i_vcm_a"), log.channel("x_act_m")))


def clamping_branches(log: Log) -> list[slice]:
    """Clamping branches of the commanded sine (clean, so no hysteresis is needed)."""
    return [b.slice for b in split_branches(log.channel("i_cmd_a"), 0.0) if b.direction == BranchDirection.CLAMPING]


# -- 1. FRF --------------------------------------------------------------------------------------

def fig_frf(backend: TwinBackend, seed: int) -> list[Row]:
    fit = identify_stage(run(Chirp(), backend, seed=seed))
    return [
        Row("Stage eigenfrequency, chirp FRF (5.5.5, Fig. 22)", f"{F_EIGEN} Hz", f"{fit.eigenfrequency_hz:.3f} Hz",
            "9.5 +- 0.3 Hz", abs(fit.eigenfrequency_hz - F_EIGEN) <= 0.3),
        Row("Stage damping ratio, chirp FRF", "not given (Fig. 22 lost)", f"{fit.damping_ratio:.4f}",
            f"twin's assumed {backend.config.stage.damping_ratio:g}",
            abs(fit.damping_ratio / backend.config.stage.damping_ratio - 1) <= 0.1),
    ]


# -- 2. voltage step -----------------------------------------------------------------------------

def fig_voltage_step(backend: TwinBackend, seed: int) -> tuple[list[Row], list[str]]:
    from scipy.optimize import curve_fit

    log = run(VoltageStep(voltage=STEP_VOLTAGE, duration=3000.0), backend, seed=seed)
    t, i = log.time, log.channel("i_vcm_a")  # voltage mode: the twin's exact ammeter (5.5.2 used a multimeter)
    d_temp = log.ground_truth("true_temp_coil_c") - backend.config.ambient_temperature_c  # Fig. 8a is truth
    e_over_r = STEP_VOLTAGE / R_COIL
    settled = t >= 1.0  # the stage (back-EMF damped, zeta ~ 0.2) has stopped: 1 s >> 1 / (zeta w) = 0.08 s
    peak = float(np.max(i[settled]))
    raw_peak = float(np.max(i))
    after = t >= 0.0
    ts, temp_s, i_s = t[after], d_temp[after], i[after]
    (rise_fit, tau_app), _ = curve_fit(lambda x, a, tau: a * (1.0 - np.exp(-x / tau)), ts, temp_s, p0=(130.0, 400.0))
    # eq 7, C_T d(dT)/dt + dT / R_T = P with the electrical power P = E I (stalled coil): linear in (C_T, 1/R_T)
    power = STEP_VOLTAGE * i_s
    rate = np.gradient(temp_s, ts)
    (c_t, g_t), *_ = np.linalg.lstsq(np.c_[rate, temp_s], power, rcond=None)
    tau_eq7 = c_t / g_t
    vcm = backend.config.vcm
    alpha = vcm.temperature_coefficient
    lin = alpha * STEP_VOLTAGE**2 / (vcm.resistance * (1.0 + alpha * rise_fit) ** 2)
    tau_expected = vcm.thermal_capacitance / (1.0 / vcm.thermal_resistance + lin)
    at = {s: int(np.searchsorted(t, s)) for s in (1000.0, 2000.0, 3000.0)}
    rows = [
        Row("10.7 V step: current peak after the stage settles (5.5.2, Fig. 7)",
            f"E/R = {e_over_r:.4f} A (printed 1.04 A)", f"{peak:.4f} A ({peak / e_over_r - 1:+.2%} of E/R)",
            "within 2 % of 1.047 A", abs(peak / e_over_r - 1) <= 0.02),
        Row("10.7 V step: temperature rise at 1000 / 2000 / 3000 s (Fig. 8a, truth)", "curve only",
            " / ".join(f"{d_temp[j]:.1f}" for j in at.values()) + " K", "settles", None),
        Row("10.7 V step: current at 1000 / 2000 / 3000 s (Fig. 7a)", "falls as the coil heats",
            " / ".join(f"{i[j]:.4f}" for j in at.values()) + " A", "falls, settles", bool(i[at[1000.0]] > i[at[3000.0]])),
        Row("10.7 V step: thermal time constant, eq 7 fitted to the log", f"R_T C_T = {RT_CT:.0f} s",
            f"{tau_eq7:.0f} s (R_T = {1 / g_t:.2f} K/W, C_T = {c_t:.2f} J/K)", "within 5 % of 444 s",
            abs(tau_eq7 / RT_CT - 1) <= 0.05),
        Row("10.7 V step: apparent time constant of the temperature rise (exponential fit)", "-",
            f"{tau_app:.0f} s (linearised at the steady state: {tau_expected:.0f} s)", "-", None),
    ]
    notes = [
        (f"Voltage step: the overall current maximum is {raw_peak:.4f} A at t = {t[np.argmax(i)]:.1f} s: while the stage "
        "rings after the step the back-EMF alternately lowers and raises the current (the 'drop' of 5.5.2, followed by "
        "an overshoot when the coil swings back); the peak of Fig. 7 is the value after the motion stops."),
        (f"Voltage step: under constant voltage the power falls as the coil warms (P = E^2 / R(T)), so the temperature "
        f"rises faster than R_T C_T = {RT_CT:.0f} s suggests: linearised, tau = C_T / (1/R_T + dP/dT) = {tau_expected:.0f} s; "
        f"fitting eq 7 itself (P = E I from the measured current) returns R_T C_T."),
    ]
    return rows, notes


# -- 3. Table 8 ----------------------------------------------------------------------------------

def _eq12_root(current: float) -> float:
    """X solving (a X^2 + b X + c) I = K X with the published eq 12 parameters (0 g) [m]."""
    p = THESIS_ACTUATOR_FORCE
    lo, hi = 0.0, 0.05
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if force_constant(mid, p.a, p.b, p.c) * current - p.k * mid > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def table8_analysis(backend: TwinBackend) -> list[str]:
    """Why a twin on the published a, b, c, K cannot reproduce Table 8 (computed, module notes)."""
    p = THESIS_ACTUATOR_FORCE
    i = np.asarray(TABLE_8_CURRENTS)
    x = np.asarray(TABLE_8_X_MM) * MM
    residual = np.asarray(estimate_actuator_force(p, i, x))  # 0 g: should be 0 everywhere
    roots = np.array([_eq12_root(c) for c in i])
    # Table 8 alone with K fixed: (a X^2 + b X + c) I = K X is linear in (a, b, c)
    a_mat = np.c_[x**2 * i, x * i, i]
    abc, *_ = np.linalg.lstsq(a_mat, p.k * x, rcond=None)
    own = a_mat @ abc - p.k * x
    offset = float(np.mean(residual))
    stage = backend.config.stage
    sag = stage.mass * stage.gravity / stage.stiffness
    return [
        "Table 8: eq 19 with the published a, b, c, K at the eight 0 g rows gives F_act = "
        + ", ".join(f"{v:+.3f}" for v in residual) + " N instead of 0 (max |F| "
        f"{np.max(np.abs(residual)):.3f} N > the quoted 0.08 N); at 0 g the model's settled X solves "
        "(a X^2 + b X + c) I = K X: " + ", ".join(f"{v / MM:.3f}" for v in roots) + " mm.",
        ("Table 8 alone cannot give the published fit: with F = 0 on every row eq 20 has the trivial solution "
        f"a = b = c = K = 0; with K fixed at 0.6162 N/mm it wants a = {abc[0] * MM**2:.4f} N/(A mm^2), "
        f"b = {abc[1] * MM:+.4f} N/(A mm), c = {abc[2]:.3f} N/A (a force constant falling with X; residual within "
        f"+-{np.max(np.abs(own)):.3f} N).  The published fit used 50/100/200/500 g (5.5.5) or 0/50/100 g (II.G1)."),
        (f"Table 8 and the stage's own weight: the {stage.mass:.3f} kg moving mass sags the vertical stage by "
        f"m g / K = {sag / MM:.2f} mm; the twin zeroes X at that unloaded vertical rest (5.5.5: X0 = 0), so the weight "
        "cancels out of eq 19.  A zero taken anywhere else would offset every row by millimetres; the best constant "
        f"force offset ({offset:+.3f} N, {offset / stage.gravity * 1e3:.0f} g) still leaves "
        f"{np.std(residual - offset):.3f} N rms, so no offset explains the gap either."),
    ]


def fig_table8(backend: TwinBackend, seed: int) -> list[Row]:
    log = run(Calibration(masses=(0.0,)), backend, seed=seed)  # one settled row per current step
    x_twin = log.channel("x_act_m")
    i_rows = log.channel("i_vcm_a")
    tol = RESIDUAL_MAX / THESIS_ACTUATOR_FORCE.k  # 0.08 N of eq 19 at fixed I is 0.13 mm of X
    rows = []
    for current, x_thesis, x, ic in zip(TABLE_8_CURRENTS, TABLE_8_X_MM, x_twin, i_rows, strict=True):
        err = x / MM - x_thesis
        rows.append(Row(f"Table 8, 0 g, {current:g} A: settled X", f"{x_thesis:.3f} mm",
                        f"{x / MM:.3f} mm (err {err:+.3f}; eq 12 root {_eq12_root(ic) / MM:.3f})",
                        f"|err| <= {tol / MM:.2f} mm (0.08 N / K)", abs(err) <= tol / MM))
    return rows


# -- seed sets ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SeedSets:
    """Disjoint sets of consecutive seeds: a figure is reported over every set, never on one."""

    n_sets: int
    size: int
    first: int = 0

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(range(self.first, self.first + self.n_sets * self.size))

    def describe(self) -> str:
        return f"{self.n_sets} sets of {self.size} seeds ({self.first}-{self.first + self.n_sets * self.size - 1})"


def _by_set(values: list[float], sets: SeedSets) -> np.ndarray:
    """Per-set medians of per-seed values (NaN seeds, which could not be measured, are left out)."""
    arr = np.asarray(values, dtype=float).reshape(sets.n_sets, sets.size)
    with np.errstate(all="ignore"):
        return np.array([np.nanmedian(row) if np.any(np.isfinite(row)) else np.nan for row in arr])


def _set_figure(values: list[float], sets: SeedSets, reference: float, rtol: float, fmt: str,
                scale: float = 1.0) -> tuple[str, bool, float]:
    """Text 'median of set medians (worst set w; k/n sets within); seeds lo-hi', whether every set is
    within ``rtol`` of ``reference``, and the median of the set medians."""
    med = _by_set(values, sets) * scale
    ok = np.abs(med - reference) <= rtol * abs(reference)
    worst = med[np.nanargmax(np.abs(med - reference))] if np.any(np.isfinite(med)) else math.nan
    v = np.asarray(values, dtype=float) * scale
    bad = int(np.count_nonzero(~np.isfinite(v)))
    text = (f"{format(float(np.nanmedian(med)), fmt)} (worst set {format(float(worst), fmt)}; "
            f"{int(np.count_nonzero(ok))}/{sets.n_sets} sets within); seeds {format(float(np.nanmin(v)), fmt)}-"
            f"{format(float(np.nanmax(v)), fmt)}" + (f"; {bad} seed(s) without a window" if bad else ""))
    return text, bool(np.all(ok)), float(np.nanmedian(med))


# -- 4. Fig. 13 ----------------------------------------------------------------------------------

def fig13_bands(log: Log, params: ActuatorForceParams = THESIS_ACTUATOR_FORCE) -> dict[str, np.ndarray] | None:
    """Bands of one 90 mm log: literal max - min, trend-removed max - min and the mean, per interval.

    Window: the last clamping branch of the sine (it starts at the turning point of the opening
    half, so the whole no-contact path lies in it), estimates whose interval lies in
    ``[0, X_contact - FIG13_MARGIN]`` with X_contact detected as in item 7 on the part of the
    branch at X >= 0 (the thesis plots the path from X = 0; a detection on the opening side, where
    the free gripper can stiffen, is not a contact), or the end of the branch if it never reaches
    the contact.  None when an interval has fewer than 3 estimates in the window (the benchmark
    then counts the seed as without a window instead of failing).
    """
    f_all, x_all = measured_force(log, params), log.channel("x_act_m")
    s = clamping_branches(log)[-1]
    f, x = f_all[s], x_all[s]
    closing = x >= 0.0
    contact = detect_contact(f[closing], x[closing]) if np.count_nonzero(closing) > 2 else None
    x_end = (contact - FIG13_MARGIN) if contact is not None else float(np.max(x))
    literal, detrended, mean = [], [], []
    for interval_mm in FIG13_INTERVALS_MM:
        res = drive_stiffness(f, x, interval_mm * MM, direction=BranchDirection.CLAMPING)
        keep = (x[res.index_a] >= 0.0) & (x[res.index_b] <= x_end)
        if np.count_nonzero(keep) < 3:
            return None
        k, xc = res.k[keep], res.x_centre[keep]
        trend = np.polyval(np.polyfit(xc, k, 2), xc)  # the gripper's own smooth stiffness change over X
        literal.append(stiffness_bandwidth(k))
        detrended.append(stiffness_bandwidth(k - trend))
        mean.append(float(np.mean(k)))
    return {"literal": np.array(literal), "detrended": np.array(detrended), "mean": np.array(mean),
            "window_mm": np.array([0.0, x_end / MM])}


def _bands_or_nan(log: Log, params: ActuatorForceParams = THESIS_ACTUATOR_FORCE) -> dict[str, np.ndarray]:
    res = fig13_bands(log, params)
    if res is None:
        nan = np.full(len(FIG13_INTERVALS_MM), np.nan)
        return {"literal": nan, "detrended": nan, "mean": nan, "window_mm": np.array([np.nan, np.nan])}
    return res


def fig_13(backend: TwinBackend, sets: SeedSets, shunt: TwinBackend | None = None) -> tuple[list[Row], list[str]]:
    seeds = sets.seeds
    per_seed = [_bands_or_nan(run(Grasp(diameter=90.0 * MM), backend, seed=s)) for s in seeds]
    lit = np.array([p["literal"] for p in per_seed])
    det = np.array([p["detrended"] for p in per_seed])
    mean = np.array([p["mean"] for p in per_seed])
    rows = []
    for j, (iv, band, pct) in enumerate(zip(FIG13_INTERVALS_MM, FIG13_BANDS, FIG13_PERCENT, strict=True)):
        text, ok, med = _set_figure(list(lit[:, j]), sets, band, BAND_RTOL, ".0f")
        rows.append(Row(f"Fig. 13 band, {iv:g} mm interval (eq 21 max - min, 90 mm, no contact, raw)",
                        f"{band:g} N/m ({pct} % of mean)",
                        f"{text} N/m ({med / float(np.nanmedian(mean[:, j])):.0%} of mean)",
                        f"+-{BAND_RTOL:.0%}, every set", ok))
    text, _, med05 = _set_figure(list(lit[:, 2]), sets, FIG13_BANDS[2], 1.0, ".0f")
    rows.append(Row("Fig. 13 raw 0.5 mm band, preset target (issue 8: within 2x of 8 N/m, no trend removed)",
                    "8 N/m", f"{med05:.0f} N/m (median of set medians)", "4-16 N/m", 4.0 <= med05 <= 16.0))
    for j, (iv, band) in enumerate(zip(FIG13_INTERVALS_MM, FIG13_BANDS, strict=True)):
        text, ok, _ = _set_figure(list(det[:, j]), sets, band, BAND_RTOL, ".1f")
        rows.append(Row(f"Fig. 13 band, {iv:g} mm, twin gripper's own stiffness trend removed",
                        f"{band:g} N/m", f"{text} N/m", f"+-{BAND_RTOL:.0%}, every set", ok))
    text, _, m = _set_figure(list(mean[:, 1]), sets, 205.5, 0.1, ".0f")
    rows.append(Row("Fig. 13 mean drive stiffness (0.1 mm)", "200-211 N/m (242/1.20, 95/0.45, 8/0.04)",
                    f"{text} N/m", "200-211 N/m +- 10 %", 180.0 <= m <= 232.0))
    window = next((p["window_mm"] for p in per_seed if np.all(np.isfinite(p["window_mm"]))), np.array([0.0, 3.0]))
    table = backend.load_for(twin_disk(Grasp(diameter=90.0 * MM).profile(), backend.config, seeds[0]))
    on_path = (table.x >= 0.0) & (table.x <= window[1] * MM)
    k_model = table.stiffness[on_path]
    slope = float(np.polyfit(table.x[on_path] / MM, k_model, 1)[0])
    notes = [
        f"Fig. 13 window: last clamping branch, intervals inside X = {window[0]:.2f}..{window[1]:.2f} mm (seed {seeds[0]}); "
        "force from eq 19 with THESIS_ACTUATOR_FORCE on the measured current (the commanded one: 'perfect source') "
        f"and the encoder reading.  Over {sets.describe()}: median of the set medians (worst set; sets within the "
        "target) and the range over all seeds.",
        ("Fig. 13 trend: the twin gripper's own drive stiffness (its kinetostatic load table, nylon preset) changes by "
        f"{slope:+.1f} N/m per mm over the window ({k_model[0]:.0f} N/m at X = 0, {k_model[-1]:.0f} N/m at "
        f"{window[1]:.2f} mm, {np.ptp(k_model):.1f} N/m apart): the refitted geometry is flat, as Fig. 13 says the "
        "real one was (docs/linkage-fit.md).  The trend-removed rows (quadratic least squares in X subtracted) measure "
        "what the sensor chain adds on top of any smooth change."),
    ]
    first = sets.seeds[: sets.size]  # diagnostics on the first set only (each costs a run per seed)
    cal = fit_calibration_from_log(run(Calibration(), backend, seed=first[0])).params
    own = _bands_or_nan(run(Grasp(diameter=90.0 * MM), backend, seed=first[0]), cal)
    notes.append("Fig. 13 with the eq 20 calibration fitted on the twin's Experiment 1 (seed "
                 f"{first[0]}) instead of the published one: bands "
                 + " / ".join(f"{v:.0f}" for v in own["literal"]) + " N/m (trend removed "
                 + " / ".join(f"{v:.1f}" for v in own["detrended"]) + f"), mean {own['mean'][1]:.0f} N/m.")
    # attribution of the 0.5 mm band: the same logs with the amplifier's static gain scatter (App. B) switched off
    quiet_amp = TwinBackend.from_config(dataclasses.replace(
        backend.config, amplifier=dataclasses.replace(backend.config.amplifier, gain_ripple_rms=0.0)))
    quiet = [_bands_or_nan(run(Grasp(diameter=90.0 * MM), quiet_amp, seed=s)) for s in first]
    q_lit = np.array([p["literal"] for p in quiet])
    q_det = np.array([p["detrended"] for p in quiet])
    rows.append(Row("Fig. 13 bands 0.05 / 0.1 / 0.5 mm, amplifier gain scatter off (diagnostic, first set): raw; "
                    "trend removed", "242 / 95 / 8 N/m",
                    " / ".join(f"{v:.1f}" for v in np.nanmedian(q_lit, axis=0)) + " N/m; "
                    + " / ".join(f"{v:.1f}" for v in np.nanmedian(q_det, axis=0)) + " N/m", "-", None))
    notes.append("Fig. 13 0.5 mm band: with the amplifier's gain scatter (App. B, 2 mA/V rms, drawn per seed as a smooth "
                 f"ripple in the command voltage) switched off the raw 0.5 mm band is {np.nanmedian(q_lit[:, 2]):.1f} N/m "
                 f"[{np.nanmin(q_lit[:, 2]):.1f}-{np.nanmax(q_lit[:, 2]):.1f}] (within 2x of the thesis's 8 N/m): "
                 "encoder, creep, quantisation and the flat geometry are consistent with Fig. 13, and the rest of the "
                 "raw band is the slope of that gain ripple over the 0-3.7 V the path commands.  App. B says its 2 mA/V "
                 "may partly be the multimeter's; Fig. 13, measured on the same amplifier, bounds the smooth part of the "
                 "real scatter.  It is left at App. B's value (not fitted to Fig. 13), so the raw row stays NO: "
                 "on the twin the same scatter is also nearly all of Fig. 12's residual, and no size (0-2 mA/V) "
                 "or smoothness (1-4 sinusoids) of it gives both Fig. 12's 0.08 N and Fig. 13's band within 2x "
                 "(benchmarks/gain_ripple_tension.py, 20 seeds per setting: a Fig. 12 residual of 0.058 N comes "
                 "with a 48 N/m band, a 12 N/m band with 0.010 N), so the rig's Fig. 12 residual must have a "
                 "cause the twin does not hold.")
    if shunt is not None:
        sh = np.array([_bands_or_nan(run(Grasp(diameter=90.0 * MM), shunt, seed=s))["literal"] for s in first])
        rows.append(Row("Fig. 13 bands 0.05 / 0.1 / 0.5 mm with the shunt current sensor (not used by the thesis)",
                        "-", " / ".join(f"{v:.0f}" for v in np.nanmedian(sh, axis=0)) + " N/m", "-", None))
    return rows, notes


# -- 5. repeatability ----------------------------------------------------------------------------

def repeatability_figures(log: Log) -> dict[str, float]:
    """III.A figures of one 14-run log: spreads (max - min)/2 over the runs at equal commanded current.

    ``max``: the largest spread; ``at04``: at 0.4 A (both passes); ``force04``: eq 19's force spread
    there; ``free``: the largest spread on the clamping branches before any run touches (truth);
    ``proximal``: the largest within 0.3 mm of travel after the first true proximal touch of the
    clamping branch (the 'contact moment' of III.A); ``distal``: the same after the first distal
    touch; ``max_current``: the current at the largest spread [A]; ``max_pose``: run 0's true pose
    code there.
    """
    runs = split_runs(log)
    n = min(r.n_samples for r in runs)
    x = np.array([r.channel("x_act_m")[:n] for r in runs])
    f = np.array([measured_force(r)[:n] for r in runs])
    command = runs[0].channel("i_cmd_a")[:n]  # every run commands the same sine
    half = 0.5 * (x.max(axis=0) - x.min(axis=0))
    at04 = np.abs(command - 0.4) <= 1.5e-3  # both passes through 0.4 A (0.27 mA per sample at most)
    clamping = np.gradient(command) > 0.0
    x_true = np.array([r.ground_truth("true_x_act_m")[:n] for r in runs])
    prox = np.any([(r.ground_truth("true_f_proximal_n")[:n] > 0) | (r.ground_truth("true_f_proximal_l_n")[:n] > 0)
                   for r in runs], axis=0)
    dist = np.any([(r.ground_truth("true_f_distal_n")[:n] > 0) | (r.ground_truth("true_f_distal_l_n")[:n] > 0)
                   for r in runs], axis=0)
    free = clamping & ~prox & (x_true.min(axis=0) > 0.0)
    x_run0 = x_true[0]

    def after(touch: np.ndarray) -> float:
        on = clamping & touch
        if not np.any(on):
            return math.nan
        x0 = float(np.min(x_run0[on]))
        near = clamping & (x_run0 >= x0) & (x_run0 <= x0 + 0.3 * MM)
        return float(half[near].max())

    j = int(np.argmax(half))
    return {"max": float(half.max()), "at04": float(half[at04].max()),
            "force04": float(0.5 * (f.max(axis=0) - f.min(axis=0))[at04].max()),
            "free": float(half[free].max()) if np.any(free) else math.nan,
            "proximal": after(prox), "distal": after(dist), "max_current": float(command[j]),
            "max_pose": float(runs[0].ground_truth("true_pose")[j])}


def fig_repeatability(backend: TwinBackend, sets: SeedSets) -> tuple[list[Row], list[str]]:
    per = [repeatability_figures(run(Repeatability(), backend, seed=s)) for s in sets.seeds]
    col = {k: [p[k] for p in per] for k in per[0]}
    x04_thesis = SPREAD_FORCE_04 / THESIS_ACTUATOR_FORCE.k  # what +-0.0079 N means in X at fixed current
    t_max, ok_max, med_max = _set_figure(col["max"], sets, SPREAD_MAX_MM, BAND_RTOL, ".4f", 1 / MM)
    t_04, _, med_04 = _set_figure(col["at04"], sets, x04_thesis / MM, BAND_RTOL, ".4f", 1 / MM)
    t_f04, ok_f04, _ = _set_figure(col["force04"], sets, SPREAD_FORCE_04, BAND_RTOL, ".4f")
    t_prox, ok_prox, med_prox = _set_figure(col["proximal"], sets, SPREAD_MAX_MM, BAND_RTOL, ".4f", 1 / MM)
    free = np.nanmedian(_by_set(col["free"], sets)) / MM
    dist = np.nanmedian(_by_set(col["distal"], sets)) / MM
    rows = [
        Row("III.A spread over 14 runs, 94 mm: max over the current range of (max - min)/2",
            f"+-{SPREAD_MAX_MM} mm", f"+-{t_max} mm", f"+-{BAND_RTOL:.0%}, every set", ok_max),
        Row("III.A spread at the proximal contact (0.3 mm of travel after the first true touch)",
            f"+-{SPREAD_MAX_MM} mm (the maximum sits there)", f"+-{t_prox} mm", f"+-{BAND_RTOL:.0%}, every set",
            ok_prox),
        Row("III.A spread at 0.4 A: displacement / eq 19 force",
            f"+-{SPREAD_FORCE_04} N (= +-{x04_thesis / MM:.4f} mm at K)", f"+-{t_04} mm / +-{t_f04} N",
            f"+-{BAND_RTOL:.0%}, every set", ok_f04),
        Row("III.A shape: spread before contact / at the proximal contact / after the distal contact / at 0.4 A "
            "(median of set medians)", "grows at the proximal contact, not at the distal one; 0.4 A = 71 % of max",
            f"+-{free:.4f} / {med_prox:.4f} / {dist:.4f} mm; 0.4 A = {med_04 / med_prox:.0%} of the proximal peak",
            "free < proximal >= distal", bool(free < 0.5 * med_prox and dist <= med_prox)),
    ]
    poses = np.array(col["max_pose"])
    notes = [
        ("III.A: the twin has no per-run encoder offset; runs differ by the disk's placement (imperfection (e), "
        "lateral, per run), the coil temperature and hinge creep each run inherits from the one before "
        "(twin/simulate.py, 'Run to run'), and the encoder's noise.  Without contact the runs repeat to the counts; "
        "the spread rises where a finger touches.  The largest spread sits at currents "
        f"{np.nanmin(col['max_current']):.2f}-{np.nanmax(col['max_current']):.2f} A, in pose "
        + ", ".join(f"{int(p)}: {int(np.count_nonzero(poses == p))} seeds" for p in np.unique(poses))
        + " (0 none, 1 half, 2 full contact): where the grasp locks with one finger and not the other "
        "(the twin's left finger is rotated for Table 5's region I, so it also locks ~1 mm after the right one), "
        "a lateral offset moves the lock position one to one; the thesis saw no rise at the distal contact, so its "
        "rig did not repeat the lateral place worse than the twin's "
        f"{backend.config.imperfections.disk_placement_std / MM * 1e3:.0f} um, or re-centred the disk in its mount.  "
        "No cause the twin holds gives the thesis's shape on its own (benchmarks/repeatability_causes.py: the "
        "placement raises the spread after the distal touch ~1.5x more than at the proximal one at 5 and 10 um; "
        "the inherited creep spreads only the first run, which starts from rested hinges, and again mostly after "
        "the distal touch), so the shape row is not reached.  benchmarks/repeatability_shape.py screens other "
        "asymmetries and causes: a disk the fingers centre on a compliant mount gives the shape only while both "
        "fingers lock together (region II ~0.02-0.04 mm); sized for Table 5's 0.11 mm region II, one finger locks "
        "first again and the distal spread is back above the proximal one."),
    ]
    return rows, notes


# -- 6. Fig. 12 ----------------------------------------------------------------------------------

def fig_12(backend: TwinBackend, sets: SeedSets) -> tuple[list[Row], list[str]]:
    fits = [fit_calibration_from_log(run(Calibration(), backend, seed=s)) for s in sets.seeds]
    worst = [r.max_abs_residual for r in fits]
    rms = [r.rms_residual for r in fits]
    text, ok, _ = _set_figure(worst, sets, RESIDUAL_MAX, BAND_RTOL, ".3f")
    text_rms, _, _ = _set_figure(rms, sets, RESIDUAL_MAX, 1.0, ".3f")
    p = fits[0].params.to_thesis_units()
    rows = [
        Row("Fig. 12 calibration residual (eq 20 on 0/50/100 g): max |r|", f"+-{RESIDUAL_MAX} N",
            f"{text} N", f"+-{BAND_RTOL:.0%}, every set", ok),
        Row("Fig. 12 calibration residual: rms", "-", f"{text_rms} N", "-", None),
        Row(f"eq 20 fit on the twin (seed {sets.seeds[0]}): a, b, c, K", "0.0017, -0.0484, 4.9598, 0.6162",
            f"{p['a']:.4f}, {p['b']:.4f}, {p['c']:.4f}, {p['k']:.4f}", "-", None),
    ]
    notes = [
        ("Fig. 12: each seed is another amplifier (its static gain scatter, App. B, 2 mA/V rms, is drawn once per seed); "
        "with the 'perfect source' the fit regresses on the commanded current, so that scatter is most of the "
        f"residual, and it differs from amplifier to amplifier.  Over {sets.describe()} the set medians scatter as "
        "the row shows: a single 12-seed set is one draw of that scatter, not the figure."),
    ]
    return rows, notes


# -- 7. contact on 92 mm -------------------------------------------------------------------------

def fig_contact(backend: TwinBackend, seed: int) -> tuple[list[Row], list[str]]:
    diameter = 92.0 * MM
    log = run(Grasp(diameter=diameter), backend, seed=seed)
    fingers = backend.fingers  # the twin's as-built fingers: hinge-stiffness deviation (a) and left rotation (b)
    grid = np.linspace(0.0, 8.0 * MM, 161)
    kin_all = GripperModel(fingers.right).sweep(grid, Disk(diameter), f_max=4.0).onsets("proximal")
    effective = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
    kin_eff_all = GripperModel(fingers.right).sweep(grid, Disk(effective), f_max=4.0).onsets("proximal")
    both = GripperModel(fingers.right, left=fingers.left).sweep(grid, Disk(diameter), f_max=4.0, symmetric=False)
    kin_left_all = both.onsets("proximal", "l")
    if not (kin_all and kin_eff_all and kin_left_all):
        return [Row("92 mm proximal contact", "-", "the kinetostatic model gives no proximal touch on 0-8 mm", "-",
                    False)], []
    kin, kin_eff, kin_left = kin_all[0], kin_eff_all[0], kin_left_all[0]
    force = measured_force(log)
    x_meas = log.channel("x_act_m")
    x_true = log.ground_truth("true_x_act_m")
    f_right = log.ground_truth("true_f_proximal_n")
    f_left = log.ground_truth("true_f_proximal_l_n")
    detected = true_right = true_left = None
    one_finger = np.zeros(0)
    branch_end = math.nan
    for s in clamping_branches(log):  # the first clamping branch that starts without contact and makes it
        fr = f_right[s]
        if fr[0] > 0.0 or not np.any(fr > 0.0):
            continue
        true_right = float(x_true[s][np.argmax(fr > 0.0)])
        fl = f_left[s]
        true_left = float(x_true[s][np.argmax(fl > 0.0)]) if np.any(fl > 0.0) else None
        detected = detect_contact(force[s], x_meas[s])
        res = drive_stiffness(force[s], x_meas[s], CONTACT_INTERVAL, direction=BranchDirection.CLAMPING)
        x_a, x_b = x_meas[s][res.index_a], x_meas[s][res.index_b]
        one_finger = res.k[(x_a >= true_right) & (x_b <= (true_left if true_left is not None else x_b.max()))]
        branch_end = float(x_true[s][-1])
        break
    ring_proximal, ring_distal = _ringing(log)
    rows: list[Row] = []
    if true_right is None:
        rows.append(Row("92 mm proximal contact", "-", "no clamping branch makes the contact", "-", False))
        return rows, []
    rows.append(Row("92 mm: proximal contact detected from measured channels (eq 21, 0.2 mm, > 400 N/m)",
                    "= simulation (III.D)",
                    "none" if detected is None else f"{detected / MM:.3f} mm ({(detected - kin) / MM:+.3f} vs kinetostatic "
                    f"{kin / MM:.3f})", "within 0.2 mm", detected is not None and abs(detected - kin) <= 0.2 * MM))
    rows.append(Row("92 mm: true right-finger proximal contact (true_f_proximal_n > 0)", "-",
                    f"{true_right / MM:.3f} mm ({(true_right - kin) / MM:+.3f})", "within 0.2 mm",
                    abs(true_right - kin) <= 0.2 * MM))
    if true_left is not None:
        spread = f"{(true_left - true_right) / MM:.3f} mm (kinetostatic {(kin_left - kin) / MM:.3f})"
    else:
        spread = (f"left not touched before this branch ends (X = {branch_end / MM:.2f} mm); kinetostatic "
                  f"{(kin_left - kin) / MM:.3f} mm")
    rows.append(Row("92 mm: left minus right finger proximal contact (transition region I)",
                    f"{TABLE_5_REGION_I_92} mm (Table 5, 92 mm)", spread, "-", None))
    rows.append(Row("92 mm: contact ringing of the stage after the proximal / distal onset (truth, > 20 Hz)",
                    "- (App. A: wall damping neglected)", f"{ring_proximal * 1e6:.2f} / {ring_distal * 1e6:.2f} um",
                    "proximal < 1 um (one count)", ring_proximal < 1e-6))
    notes = [
        (f"Contact (92 mm, seed {seed}): compared with the right finger.  The kinetostatic onset is that of the twin's "
        "as-built right finger (hinge stiffness x1.2, which does not move onsets) on the nominal rigid disk; the left "
        "finger is rotated by the finger-tolerance imperfection so that it touches ~0.78 mm of travel later (Table 5, "
        "region I), and one finger's contact already lifts the 0.2 mm drive stiffness from ~200 N/m to "
        + (f"{one_finger.min():.0f}-{one_finger.max():.0f} N/m" if one_finger.size else "(no interval between the onsets)")
        + " (intervals between the two true onsets), so the thesis's 400 N/m rule fires at the first (right) finger."),
        (f"Contact error budget: the twin's disk is {effective / MM:.3f} mm (print tolerance, imperfection (d)), whose own "
        f"kinetostatic onset is {kin_eff / MM:.3f} mm ({(kin_eff - kin) / MM:+.3f}); the rest is hinge creep "
        "(imperfection (c)), the compliant disk and the wire stretch.  The detected X is the interval centre at the "
        "first sustained crossing (held over 0.05 mm of travel)."),
    ]
    return rows, notes


def _ringing(log: Log) -> tuple[float, float]:
    """Largest stage vibration above 20 Hz within 1 s after the first right proximal and distal onset [m].

    The twin's contact is undamped (App. A neglects the wall damping), so an onset rings at the
    coupled frequency; this measures on the truth whether that ringing is large enough to matter
    to the 1 um encoder.
    """
    from scipy.signal import butter, sosfiltfilt

    rate = 1.0 / float(log.time[1] - log.time[0])
    high = sosfiltfilt(butter(4, 20.0, "highpass", fs=rate, output="sos"), log.ground_truth("true_x_act_m"))
    out = []
    for name in ("true_f_proximal_n", "true_f_distal_n"):
        f = log.ground_truth(name)
        onsets = np.flatnonzero((f[1:] > 0.0) & (f[:-1] <= 0.0)) + 1
        out.append(max((float(np.max(np.abs(high[j:j + int(rate)]))) for j in onsets), default=0.0))
    return out[0], out[1]


# -- 8. speed ------------------------------------------------------------------------------------

def _switches(log: Log, channel: str, t_from: float) -> tuple[float | None, float | None]:
    """Slider positions [m] where ``channel`` (a true contact force) first turns on and first
    turns off after ``t_from`` [s]."""
    on = log.ground_truth(channel) > 0.0
    x = log.ground_truth("true_x_act_m")
    k = np.flatnonzero(np.diff(on.astype(int)) != 0) + 1
    k = k[log.time[k] > t_from]
    touch = next((x[i] for i in k if on[i]), None)
    release = next((x[i] for i in k if not on[i]), None)
    return touch, release


def fig_hysteresis(backend: TwinBackend, seed: int) -> tuple[list[Row], list[str]]:
    """III.H: on a 92 mm disk the contacts are lost at a larger X on release than they are made
    on clamping (relaxation of the printed hinges).  Measured on the second period of
    Experiment 2 (the first clamps from 0.5 A with the hinges unloaded), from the right finger's
    true contact forces: the clamp of the third period gives the clamping onset."""
    period = 2 * np.pi / 0.3
    log = run(Grasp(diameter=0.092, periods=3.0), backend, seed=seed)
    rows = []
    deltas = []
    for (name, channel), target in zip((("I (proximal)", "true_f_proximal_n"), ("II (distal)", "true_f_distal_n")),
                                       HYSTERESIS_MM):
        touch_2, release_2 = _switches(log, channel, period)
        touch_3, _ = _switches(log, channel, 2 * period)
        touch = touch_3 if release_2 is not None and touch_2 is not None and touch_2 > release_2 else touch_2
        if touch is None or release_2 is None:
            rows.append(Row(f"III.H release before clamp, region {name}", f"{target} mm", "no switch found", "-", False))
            continue
        delta = (release_2 - touch) / MM
        deltas.append(delta)
        rows.append(Row(f"III.H release before clamp, transition region {name}, 92 mm (truth)", f"~{target} mm",
                        f"{delta:.3f} mm (clamp {touch / MM:.3f}, release {release_2 / MM:.3f} mm)",
                        "same size (+-50 %)", 0.5 * target <= delta <= 1.5 * target))
    notes = ["III.H: relaxation is the twin's standard-linear-solid creep of the hinge rest pose "
             "(twin/imperfections.py (c)); the release-minus-clamp positions are those of the right finger"]
    return rows, notes


def fig_speed(runs: int) -> tuple[list[Row], list[str]]:
    grasp = Grasp(diameter=92.0 * MM)
    run(grasp, TwinBackend(), seed=0)  # warm-up: imports (scipy, the design loader) are start-up, not the run
    full = []
    for r in range(runs):
        t0 = time.perf_counter()
        run(grasp, TwinBackend(), seed=r)  # fresh backend: fingers and load table are built inside
        full.append(time.perf_counter() - t0)
    backend = TwinBackend()
    profile = grasp.profile()
    fingers = backend.fingers
    disk = twin_disk(profile, backend.config, 0)
    t_table = []
    for _ in range(runs):
        t0 = time.perf_counter()
        load = tabulate_gripper_load(fingers.right, disk, left=fingers.left, step=backend.config.table_step)
        t_table.append(time.perf_counter() - t0)
    loop = []
    for r in range(runs):
        t0 = time.perf_counter()
        simulate(profile, backend.config, seed=0, fingers=fingers, load=load)
        loop.append(time.perf_counter() - t0)
    med = statistics.median(full)
    rows = [
        Row(f"Speed: one Experiment-2 period ({profile.n_samples} samples, {grasp.period:.1f} s at 1 kHz), "
            "run(Grasp, TwinBackend()) incl. fingers and load table", "-",
            f"{med:.3f} s median of {runs} (min {min(full):.3f})", "<= 2 s", med <= 2.0),
        Row("Speed: simulate() with cached fingers and load table (time loop + sensors + ground truth)", "-",
            f"{statistics.median(loop):.3f} s", "-", None),
        Row("Speed: tabulate_gripper_load (92 mm, 10 um grid)", "-", f"{statistics.median(t_table):.3f} s", "-", None),
    ]
    return rows, []


# -- main ----------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 sets of 3 seeds (III.A: 1 set), 3 timing runs")
    parser.add_argument("--sets", type=int, default=20, help="seed sets for Fig. 12 and Fig. 13")
    parser.add_argument("--set-size", type=int, default=12, help="seeds per set")
    parser.add_argument("--repeat-sets", type=int, default=5,
                        help="seed sets for III.A (14 runs per seed, the costly figure)")
    args = parser.parse_args(argv)
    if args.quick:
        sets, repeat_sets, timing_runs = SeedSets(2, 3), SeedSets(1, 3), 3
    else:
        sets, repeat_sets, timing_runs = SeedSets(args.sets, args.set_size), SeedSets(args.repeat_sets, args.set_size), 7
    seed0 = sets.seeds[0]
    start = time.perf_counter()
    backend = TwinBackend()  # what `sensgrip twin ...` builds: nylon, sourced imperfections, perfect source
    shunt = TwinBackend(current_sensor="shunt")
    rows: list[Row] = fig_frf(backend, seed0)
    notes: list[str] = table8_analysis(backend)
    parts = [fig_voltage_step(backend, seed0), (fig_table8(backend, seed0), []), fig_13(backend, sets, shunt),
             fig_repeatability(backend, repeat_sets), fig_12(backend, sets), fig_contact(backend, seed0),
             fig_hysteresis(backend, seed0), fig_speed(timing_runs)]
    for part_rows, part_notes in parts:
        rows += part_rows
        notes += part_notes
    print("| figure | thesis | twin | target | reached |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(r.render())
    print()
    for n in notes:
        print(f"* {n}")
    missed = [r.figure for r in rows if r.reached is False]
    print()
    print(f"{sum(r.reached is True for r in rows)} of {sum(r.reached is not None for r in rows)} targets reached"
          + (f"; not reached: {'; '.join(missed)}" if missed else ""))
    flags = " --quick" if args.quick else (f" --sets {args.sets} --set-size {args.set_size} --repeat-sets "
                                           f"{args.repeat_sets}")
    print(f"reproduce with: python benchmarks/twin_figures.py{flags}  (wall time {time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
