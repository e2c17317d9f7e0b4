"""The numbers of ``sensgrip demo``: every experiment's logs in, one table of results out.

This module computes; :mod:`sensgrip.demo.render` draws and renders (through
:mod:`sensgrip.report.html`).  :func:`analyse_logs` is a pure function of the logs (and the settings that chose the
experiments), so ``sensgrip report DIR`` and the tests can recompute every number from the CSV
files the demo wrote.

Each number is a :class:`ResultRow`: the thesis's value (from :mod:`sensgrip.reference`, or the
table it prints), sensgrip's value and the twin's truth.  sensgrip's value is computed from the
channels a rig measures only (``t_s``, ``i_vcm_a``, ``x_act_m``, ``load_mass_kg``, through
:meth:`Log.channel`, by the public estimators of :mod:`sensgrip.estimation`); the truth column
reads :meth:`Log.ground_truth` and the twin's metadata and nothing else uses it.

The experiments (:func:`demo_protocols`):

* Experiment 1 (:class:`~sensgrip.experiments.Calibration`, 0 / 50 / 100 g) -> eq 20 calibration;
* Experiment 2 (:class:`~sensgrip.experiments.Grasp`) on each disk, 1.75 periods of the thesis's
  sine.  The first 0.75 period (bias current up to 1.4 A and down to -0.4 A) is a warm-up: the
  printed hinges' creep reaches its periodic state and the gripper ends fully open.  The
  analysed part is the last period, from the open gripper (-0.4 A) through the closing pass
  (clamping) to 1.4 A and the opening pass (releasing) back to -0.4 A: the one log in which
  both paths pass every contact boundary from the open end (:data:`ANALYSIS_START_PHASE`);
* Experiment 2 repeated (:class:`~sensgrip.experiments.Repeatability`) on 94 mm, III.A;
* the bare stage's chirp (Fig. 22) and the 10.7 V voltage step (Figs. 7-8).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.analyze import AnalysisResult, analyze
from sensgrip.estimation.calibration import hung_weight_force
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.force import ForceCalibration, estimate_force_with_uncertainty
from sensgrip.estimation.frf import FrequencyResponse, SecondOrderFit, estimate_frf, fit_second_order
from sensgrip.estimation.hysteresis import Repeatability as RepeatabilityResult
from sensgrip.estimation.hysteresis import onset_shifts, repeatability
from sensgrip.estimation.local_stiffness import local_drive_stiffness
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.size import SizeModel, diameter_from_regression, fit_size_model
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness, stiffness_bandwidth
from sensgrip.experiments import Calibration, Chirp, Grasp, Protocol, Repeatability, VoltageStep, split_runs
from sensgrip.io.log import Log
from sensgrip.mechanics import Disk, GripperModel
from sensgrip.mechanics.result import SweepResult
from sensgrip.reference import THESIS
from sensgrip.units import MM
from sensgrip.validation import require_integer

__all__ = [
    "ANALYSIS_START_PHASE",
    "DemoAnalysis",
    "DemoSettings",
    "ResultRow",
    "SECTIONS",
    "analyse_logs",
    "demo_protocols",
    "grasp_log_name",
]

#: phase of the sine ``bias + amplitude sin(w t)`` where the analysed period starts: its minimum,
#: the open gripper (module notes) [rad]
ANALYSIS_START_PHASE = 1.5 * math.pi
#: Experiment 2 length: 0.75 period of warm-up + the analysed period [periods]
GRASP_PERIODS = 1.75
#: disks of Experiment 2 [mm] (III.E: 90, 91, 92, 93, 94 mm); --quick keeps the three of Table 5
DISKS_MM = (90.0, 91.0, 92.0, 93.0, 94.0)
QUICK_DISKS_MM = (90.0, 92.0, 94.0)
#: Table 5's experimental transition widths by disk [m]
TABLE_5_DISKS_MM = (90.0, 92.0, 94.0)
#: the disk of III.F (contact forces) and III.H (hysteresis) [mm]
FORCE_DISK_MM = 92.0
#: the disk of III.A (repeatability) and of Fig. 11a's onsets [mm]
REPEAT_DISK_MM = 94.0
#: the disk of Fig. 13 (no contact on its whole no-contact stretch) [mm]
FIG13_DISK_MM = 90.0
#: Fig. 13's window ends this far before the detected contact, so no interval straddles it [m]
FIG13_MARGIN = 0.5 * MM
#: the thesis's voltage step (5.5.2) [V] and its printed current peak [A]
STEP_VOLTAGE = 10.7
THESIS_STEP_PEAK_A = 1.04
#: the stage has stopped ringing this long after the voltage step [s] (back-EMF damped: 1/(zeta w) ~ 0.08 s)
STEP_SETTLE_S = 1.0
#: closing sweep of the model: slider range [m], points and the force cap of a locked grasp [N]
SWEEP_X_MAX = 8.0 * MM
SWEEP_POINTS = 401
SWEEP_F_MAX = 4.0

#: section id -> (title, the thesis's section)
SECTIONS: dict[str, tuple[str, str]] = {
    "model": ("The model: closing the gripper on a 92 mm disk", "II.B, Fig. 14 (simulation)"),
    "stage": ("The stage: frequency response and voltage step", "5.5.2, 5.5.5, Figs. 7-8, 22"),
    "calibration": ("Experiment 1: actuator-force calibration", "III.B, Fig. 12, 5.5.5"),
    "repeatability": ("Repeatability over repeated grasps", "III.A, Fig. 11"),
    "stiffness": ("Drive-stiffness estimate", "III.C, Fig. 13"),
    "poses": ("Gripping pose and transition regions", "III.D, Fig. 14, Table 5"),
    "size": ("Object diameter", "III.E, Fig. 15"),
    "contact": ("Contact forces", "III.F, Fig. 16"),
    "natural": ("Natural grasp", "III.G, Fig. 17"),
    "hysteresis": ("Hysteresis: clamping against releasing", "III.H, Fig. 18"),
}


@dataclass(frozen=True, slots=True)
class DemoSettings:
    """What the demo runs.

    Parameters
    ----------
    quick : bool
        Fewer disks (Table 5's three), fewer repetitions and a shorter chirp.
    seed : int
        Seed of every twin experiment.
    """

    quick: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.quick, bool):
            raise InputError(f"DemoSettings: quick must be True or False, got {self.quick!r}")
        require_integer("DemoSettings", "seed", self.seed, low=0)

    @property
    def disks_mm(self) -> tuple[float, ...]:
        """Experiment 2's disks [mm]."""
        return QUICK_DISKS_MM if self.quick else DISKS_MM

    @property
    def repetitions(self) -> int:
        """III.A repetitions (14 in the thesis)."""
        return 4 if self.quick else 14

    @property
    def chirp_duration(self) -> float:
        """Chirp length [s]: 40 s resolves the 9.5 Hz peak (Q = 17) finely; 20 s still does."""
        return 20.0 if self.quick else 40.0

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return {"quick": self.quick, "seed": self.seed, "disks_mm": list(self.disks_mm),
                "repetitions": self.repetitions, "chirp_duration_s": self.chirp_duration}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> DemoSettings:
        """Inverse of :meth:`to_dict`."""
        return cls(quick=bool(data["quick"]), seed=int(data["seed"]))


def grasp_log_name(diameter_mm: float) -> str:
    """Log name of Experiment 2 on one disk, e.g. ``grasp_092mm``."""
    return f"grasp_{diameter_mm:03.0f}mm"


def demo_protocols(settings: DemoSettings) -> dict[str, Protocol]:
    """Log name -> protocol of every experiment the demo runs (module notes)."""
    out: dict[str, Protocol] = {"calibration": Calibration()}
    for d in settings.disks_mm:
        out[grasp_log_name(d)] = Grasp(diameter=d * MM, periods=GRASP_PERIODS)
    out["repeatability_094mm"] = Repeatability(grasp=Grasp(diameter=REPEAT_DISK_MM * MM),
                                               repetitions=settings.repetitions)
    out["chirp"] = Chirp(duration=settings.chirp_duration)
    out["voltage_step"] = VoltageStep(voltage=STEP_VOLTAGE)
    return out


@dataclass(frozen=True, slots=True)
class ResultRow:
    """One number of the report: the thesis's, sensgrip's and the twin's truth.

    Values are SI; ``scale`` converts them to the displayed ``unit`` (display = value / scale).

    Parameters
    ----------
    key : str
        Unique id (also the JSON key and the HTML row id).
    section : str
        A key of :data:`SECTIONS`.
    source : str
        Figure / table / section of the thesis.
    quantity : str
        What the number is, in words.
    unit : str
        Display unit.
    scale : float
        SI value of one display unit [SI unit].
    thesis : float or None
        The thesis's value [SI]; None when it gives none.
    thesis_text : str
        The thesis's own wording (or why there is no value).
    sensgrip : float or None
        sensgrip's estimate [SI]; None when not detected (``note`` says why).
    sigma : float or None
        sensgrip's 1-sigma [SI], when the estimator gives one.
    truth : float or None
        The twin's true value [SI].
    lower_is_better : bool
        An error or a spread of an estimate: a smaller sensgrip value than the thesis's beats it.
    note : str
        Definition details, or why a value is missing.
    """

    key: str
    section: str
    source: str
    quantity: str
    unit: str
    scale: float
    thesis: float | None
    thesis_text: str
    sensgrip: float | None
    sigma: float | None = None
    truth: float | None = None
    lower_is_better: bool = False
    note: str = ""

    def __post_init__(self) -> None:
        if self.section not in SECTIONS:
            raise InputError(f"ResultRow: section must be one of {sorted(SECTIONS)}, got {self.section!r}")
        if not (isinstance(self.scale, float) and self.scale > 0.0):
            raise InputError(f"ResultRow {self.key}: scale must be a positive float, got {self.scale!r}")
        for name in ("thesis", "sensgrip", "sigma", "truth"):
            value = getattr(self, name)
            if value is not None:
                if not math.isfinite(value):
                    raise InputError(f"ResultRow {self.key}: {name} must be finite or None, got {value!r}")
                object.__setattr__(self, name, float(value))

    @property
    def beats_thesis_by(self) -> float | None:
        """Thesis value / sensgrip value, when sensgrip's error or spread is the smaller one."""
        if not self.lower_is_better or self.thesis is None or self.sensgrip is None:
            return None
        if abs(self.sensgrip) >= abs(self.thesis):
            return None
        return abs(self.thesis) / max(abs(self.sensgrip), 1e-300)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (SI values, display unit and scale, the beat factor)."""
        out = asdict(self)
        out["beats_thesis_by"] = self.beats_thesis_by
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ResultRow:
        """Inverse of :meth:`to_dict` (``beats_thesis_by`` is recomputed)."""
        fields = {k: v for k, v in data.items() if k != "beats_thesis_by"}
        return cls(**fields)


@dataclass(frozen=True, slots=True, eq=False)
class DemoAnalysis:
    """Every estimator result the report shows (figures) and its rows (tables).

    Parameters
    ----------
    settings : DemoSettings
    calibration : ForceCalibration
        Eq 20 fitted on Experiment 1.
    analyses : dict
        Disk [mm] -> :class:`AnalysisResult` of the analysed period of its grasp.
    grasps : dict
        Disk [mm] -> the analysed part of the grasp log (truth channels kept, for the figures' truth curves).
    size_model : SizeModel or None
        Regression of the diameter on the proximal onset over the disks (None when fewer than
        three onsets were detected).
    frf, frf_fit : FrequencyResponse, SecondOrderFit
        The stage's chirp FRF and its mass-spring-damper fit.
    repeatability : Repeatability result
        III.A spreads.
    sweep : SweepResult
        The model's closing sweep on the 92 mm disk.
    voltage_step : Log
        The voltage step log.
    calibration_log : Log
        Experiment 1 (settled rows).
    rows : tuple of ResultRow
    """

    settings: DemoSettings
    calibration: ForceCalibration
    analyses: dict[float, AnalysisResult]
    grasps: dict[float, Log]
    size_model: SizeModel | None
    frf: FrequencyResponse
    frf_fit: SecondOrderFit
    repeatability: RepeatabilityResult
    sweep: SweepResult
    voltage_step: Log
    calibration_log: Log
    rows: tuple[ResultRow, ...] = field(default=())

    def row(self, key: str) -> ResultRow:
        """The row ``key``; KeyError lists the keys."""
        for r in self.rows:
            if r.key == key:
                return r
        raise KeyError(f"no result row {key!r}; known: {', '.join(r.key for r in self.rows)}")


# -- helpers on the truth side ---------------------------------------------------------------------

def analysed_part(log: Log, protocol_frequency: float) -> Log:
    """The analysed period of an Experiment-2 log: from the sine's minimum on (module notes)."""
    return log.slice(ANALYSIS_START_PHASE / protocol_frequency)


def _command_passes(log: Log) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks of the clamping (rising command) and releasing halves of the analysed period.

    Truth side only: the command is the experimenter's sine, so its turning point is exact.
    """
    cmd = log.channel("i_cmd_a")
    top = int(np.argmax(cmd))
    idx = np.arange(cmd.size)
    return idx <= top, idx > top


def _first_true(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


def true_onsets(log: Log) -> dict[str, float | None]:
    """The twin's true contact onsets on the analysed period at the true slider position [m].

    Keys ``{right,left}_{proximal,distal}_{clamping,releasing}``: the X where that phalanx first
    touches on the clamping half, and where it last touches on the releasing half.
    """
    x = log.ground_truth("true_x_act_m")
    clamp, release = _command_passes(log)
    out: dict[str, float | None] = {}
    channels = {"right_proximal": "true_f_proximal_n", "right_distal": "true_f_distal_n",
                "left_proximal": "true_f_proximal_l_n", "left_distal": "true_f_distal_l_n"}
    for name, channel in channels.items():
        touching = log.ground_truth(channel) > 0.0
        k = _first_true(touching & clamp)
        out[f"{name}_clamping"] = None if k is None else float(x[k])
        rel = np.flatnonzero(touching & release)
        out[f"{name}_releasing"] = float(x[rel[-1]]) if rel.size else None
    return out


def _min_or_none(*values: float | None) -> float | None:
    vals = [v for v in values if v is not None]
    return min(vals) if vals else None


def _max_or_none(*values: float | None) -> float | None:
    vals = [v for v in values if v is not None]
    return max(vals) if vals else None


def _width(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else abs(a - b)


def _pose_onset_truth(tr: Mapping[str, float | None], pose: Pose, path: str) -> float | None:
    """True X of a gripper pose boundary: the first phalanx of its kind to touch (clamping) or the
    last to lose contact, seen from the open end (releasing)."""
    kind = "proximal" if pose == Pose.HALF_CONTACT else "distal"
    a, b = tr[f"right_{kind}_{path}"], tr[f"left_{kind}_{path}"]
    return _min_or_none(a, b)


# -- the sections -----------------------------------------------------------------------------------

def _model_rows(sweep: SweepResult) -> tuple[list[ResultRow], float]:
    onsets = {role.value if hasattr(role, "value") else str(role): x
              for role, x in ((e.contact, e.x) for e in sweep.events_of(finger="r") if e.kind == "touch")}
    free = sweep.stiffness[(sweep.pose == Pose.NO_CONTACT) & np.isfinite(sweep.stiffness)]
    k_free = float(np.median(free))
    rows = [
        ResultRow("model_onset_proximal_92", "model", "II.B (model)", "model: proximal touch on a rigid 92 mm disk",
                  "mm", MM, None, "simulated, Fig. 14", onsets.get("proximal"),
                  note="the nylon preset's kinetostatic model (nominal hinges); no noise, no imperfection"),
        ResultRow("model_onset_distal_92", "model", "II.B (model)", "model: distal touch on a rigid 92 mm disk",
                  "mm", MM, None, "simulated, Fig. 14", onsets.get("distal")),
        ResultRow("model_free_stiffness", "model", "5.5.3", "model: drive stiffness without contact (median)",
                  "N/m", 1.0, THESIS["free_stiffness_designed"].value, THESIS["free_stiffness_designed"].published,
                  k_free, note="the preset is the reconstructed geometry (docs/linkage-fit.md), not the 5.5.3 design"),
    ]
    return rows, k_free


def _stage_rows(frf_fit: SecondOrderFit, step: Log) -> list[ResultRow]:
    stage = step.ground_truth_metadata().get("stage", {}) if step.metadata.has_truth else {}
    f_true = zeta_true = None
    if stage:
        f_true = math.sqrt(float(stage["stiffness_n_per_m"]) / float(stage["mass_kg"])) / (2.0 * math.pi)
        zeta_true = float(stage["damping_ratio"])
    t, i = step.time, step.channel("i_vcm_a")
    settled = t >= STEP_SETTLE_S
    i_true = step.ground_truth("true_i_vcm_a")
    temp = step.ground_truth("true_temp_coil_c")
    return [
        ResultRow("stage_eigenfrequency", "stage", "5.5.5, Fig. 22", "stage eigenfrequency (chirp FRF, fitted)", "Hz",
                  1.0, THESIS["stage_eigenfrequency"].value, THESIS["stage_eigenfrequency"].published,
                  frf_fit.eigenfrequency_hz, truth=f_true, note="truth: sqrt(K / m) of the twin's bare stage"),
        ResultRow("stage_damping", "stage", "5.5.5, Fig. 22", "stage damping ratio (chirp FRF, fitted)", "-", 1.0,
                  None, "not given (Fig. 22 lost)", frf_fit.damping_ratio, truth=zeta_true),
        ResultRow("step_peak_current", "stage", "5.5.2, Fig. 7", "10.7 V step: current peak after the stage settles",
                  "A", 1.0, THESIS_STEP_PEAK_A, "1.04 A", float(np.max(i[settled])),
                  truth=float(np.max(i_true[settled])), note=f"after t = {STEP_SETTLE_S:g} s (the stage has stopped)"),
        ResultRow("step_final_current", "stage", "5.5.2, Fig. 7", "10.7 V step: current at the end (coil warm)", "A",
                  1.0, None, "falls as the coil heats (curve only)", float(i[-1]), truth=float(i_true[-1])),
        ResultRow("step_temperature_rise", "stage", "5.5.2, Fig. 8", "10.7 V step: coil temperature rise at the end",
                  "K", 1.0, None, "curve only", None, truth=float(temp[-1] - temp[0]),
                  note="a rig without a thermometer cannot measure it; the twin's truth only"),
    ]


def calibration_residuals(cal: ForceCalibration, log: Log) -> np.ndarray:
    """Residual of every calibration row [N]: predicted from the other rows for a kriging calibration
    (an in-sample residual of a model that learns the gain error from the rows would flatter it), in-sample
    for the thesis's eq 20."""
    if cal.gain_error is not None:
        return np.asarray(cal.gain_error.loo_residuals)
    i, x = log.channel(cal.current_channel), log.channel("x_act_m")
    return np.asarray(hung_weight_force(log.channel("load_mass_kg"))) - estimate_force_with_uncertainty(cal, i, x).force


def _calibration_rows(cal: ForceCalibration, log: Log, vcm_truth: Mapping[str, float] | None) -> list[ResultRow]:
    residual = calibration_residuals(cal, log)
    p, se = cal.params, dict(zip(cal.parameter_names, cal.standard_errors, strict=True))
    thesis = THESIS["calibration_abck"].value
    truth = vcm_truth or {}
    held_out = cal.gain_error is not None
    rows = [
        ResultRow("calibration_residual_max", "calibration", "III.B, Fig. 12",
                  "calibration residual max |true - estimated| (0/50/100 g)"
                  + (", each row predicted from the other rows" if held_out else ""), "N", 1.0,
                  THESIS["force_residual_band"].value, THESIS["force_residual_band"].published,
                  float(np.max(np.abs(residual))), lower_is_better=True,
                  note="true force: the hung weight m g (what the calibration is fitted to)"
                  + ("; kriging calibration (gain error of the current reading), leave-one-out" if held_out else "")),
        ResultRow("calibration_residual_std", "calibration", "III.B", "calibration residual, standard deviation", "N",
                  1.0, None, "-", cal.residual_std),
    ]
    if cal.residual_band_eq20 is not None and held_out:
        rows.insert(1, ResultRow("calibration_residual_max_eq20", "calibration", "III.B, Fig. 12",
                                 "the same rows by the thesis's eq 20 least squares (in-sample)", "N", 1.0,
                                 THESIS["force_residual_band"].value, THESIS["force_residual_band"].published,
                                 cal.residual_band_eq20, lower_is_better=True,
                                 note="the thesis's own method on the twin's rows"))
    names = (("a", "a (eq 19)", "N/(A mm^2)", MM**-2), ("b", "b (eq 19)", "N/(A mm)", MM**-1),
             ("c", "c (eq 19)", "N/A", 1.0), ("k", "K, guide stiffness (eq 19)", "N/mm", MM**-1))
    for (name, words, unit, scale), th in zip(names, thesis, strict=True):
        rows.append(ResultRow(f"calibration_{name}", "calibration", "5.5.5", f"calibrated {words}", unit, float(scale),
                              float(th), f"{th / scale:g} {unit} (published fit)", float(getattr(p, name)),
                              sigma=se.get(name), truth=truth.get(name),
                              note="truth: the twin's VCM polynomial and guide stiffness"))
    return rows


def _repeatability_rows(rep: RepeatabilityResult, runs: list[Log], analysis94: AnalysisResult | None,
                        truth94: Mapping[str, float | None] | None) -> list[ResultRow]:
    xt = [r.ground_truth("true_x_act_m") for r in runs]
    n = min(a.size for a in xt)
    true_spread = float(np.max(0.5 * np.ptp(np.array([a[:n] for a in xt]), axis=0)))
    x04, f04 = rep.at_current[0.4]
    rows = [
        ResultRow("repeat_spread_x", "repeatability", "III.A, Fig. 11b",
                  f"spread of X over {len(runs)} runs, 94 mm: max (max - min) / 2", "mm", MM,
                  THESIS["repeat_spread_x"].value, THESIS["repeat_spread_x"].published, rep.max_position_spread,
                  truth=true_spread, note="truth: the spread of the true slider position (the encoder's per-run offset "
                  "and noise are the rest)"),
        ResultRow("repeat_spread_x_04", "repeatability", "III.A", "spread of X at 0.4 A", "mm", MM, None, "-", x04),
        ResultRow("repeat_spread_force_04", "repeatability", "III.A", "spread of the force estimate at 0.4 A", "N",
                  1.0, THESIS["repeat_spread_force_04"].value, THESIS["repeat_spread_force_04"].published, f04),
    ]
    for pose, key, ref in ((Pose.HALF_CONTACT, "proximal", "onset_proximal_94"),
                           (Pose.FULL_CONTACT, "distal", "onset_distal_94")):
        onset = None if analysis94 is None else analysis94.pose.onset(pose, Path.CLAMPING)
        truth = None if truth94 is None else _pose_onset_truth(truth94, pose, "clamping")
        rows.append(ResultRow(f"fig11_onset_{key}_94", "repeatability", "III.A, Fig. 11a",
                              f"{key} contact on 94 mm, clamping (first finger)", "mm", MM, THESIS[ref].value,
                              THESIS[ref].published, None if onset is None else onset.x,
                              sigma=None if onset is None else onset.uncertainty, truth=truth,
                              note="" if onset is not None else "not detected"))
    return rows


def fig13_window(analysis: AnalysisResult) -> tuple[np.ndarray, float]:
    """Samples of Fig. 13's window: the clamping half of the analysed period up to the margin
    before the detected proximal contact (or its end), from X = 0 on; and the window's end X [m]."""
    clamp = analysis.pose.path > 0
    onset = analysis.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    x = analysis.position
    x_end = (onset.x - FIG13_MARGIN) if onset is not None else float(np.max(x[clamp]))
    return np.flatnonzero(clamp), x_end


def stiffness_bands(force: np.ndarray, x: np.ndarray, x_end: float, interval: float) -> tuple[float, float]:
    """Fig. 13 bands (max - min) of eq 21 and of the local regression on ``[0, x_end]`` [N/m]."""
    eq = drive_stiffness(force, x, interval, direction=BranchDirection.CLAMPING)
    keep = (x[eq.index_a] >= 0.0) & (x[eq.index_b] <= x_end)
    loc = local_drive_stiffness(force, x, interval, direction=BranchDirection.CLAMPING)
    inside = (loc.x - 0.5 * interval >= 0.0) & (loc.x + 0.5 * interval <= x_end)
    return stiffness_bandwidth(eq.k[keep]), stiffness_bandwidth(loc.k[inside])


def _stiffness_rows(analysis90: AnalysisResult, grasp90: Log, k_model_free: float,
                    analyses: Mapping[float, AnalysisResult], scale_truth: float | None) -> list[ResultRow]:
    idx, x_end = fig13_window(analysis90)
    f, x = analysis90.force.force[idx], analysis90.position[idx]
    ft, xt = grasp90.ground_truth("true_f_act_n")[idx], grasp90.ground_truth("true_x_act_m")[idx]
    rows = []
    for interval, band in zip(THESIS["fig13_intervals"].value, THESIS["fig13_bands"].value, strict=True):
        eq21, local = stiffness_bands(f, x, x_end, interval)
        eq21_true, _ = stiffness_bands(ft, xt, x_end, interval)
        mm = interval / MM
        rows.append(ResultRow(f"fig13_band_eq21_{mm:g}mm", "stiffness", "III.C, Fig. 13",
                              f"band of eq 21 over {mm:g} mm, 90 mm, no contact (max - min)", "N/m", 1.0, band,
                              f"{band:g} N/m", eq21, truth=eq21_true,
                              note="truth: eq 21 on the true force and position"))
        rows.append(ResultRow(f"fig13_band_local_{mm:g}mm", "stiffness", "III.C, Fig. 13",
                              f"band of sensgrip's local regression over {mm:g} mm (max - min)", "N/m", 1.0, band,
                              f"{band:g} N/m (eq 21)", local, lower_is_better=True,
                              note="the same window and interval as the eq 21 row above"))
    free = [a.stiffness_median.get(Pose.NO_CONTACT) for a in analyses.values()]
    free = [k for k in free if k is not None]
    k_free = float(np.median(free)) if free else None
    rows.append(ResultRow("stiffness_offset", "stiffness", "III.D",
                          "drive stiffness without contact over the model's (median over the disks) - 1", "%", 0.01,
                          THESIS["stiffness_offset"].value, THESIS["stiffness_offset"].published,
                          None if k_free is None else k_free / k_model_free - 1.0,
                          truth=None if scale_truth is None else scale_truth - 1.0,
                          note="truth: the twin's hinge-stiffness factor; the drive stiffness also holds "
                          "the slider's own parts, so the two need not agree exactly"))
    return rows


def _pose_rows(analyses: Mapping[float, AnalysisResult], truths: Mapping[float, Mapping[str, float | None]]
               ) -> list[ResultRow]:
    rows = []
    thesis_i = dict(zip(TABLE_5_DISKS_MM, THESIS["transition_I"].value, strict=True))
    thesis_ii = dict(zip(TABLE_5_DISKS_MM, THESIS["transition_II"].value, strict=True))
    widths: dict[str, list[float]] = {"I": [], "II": []}
    for d, res in analyses.items():
        tr = truths[d]
        regions = {r.pose: r.width for r in res.pose.transition_regions if r.path == Path.CLAMPING}
        for pose, name, thesis, kind in ((Pose.HALF_CONTACT, "I", thesis_i, "proximal"),
                                         (Pose.FULL_CONTACT, "II", thesis_ii, "distal")):
            value = regions.get(pose)
            if value is not None:
                widths[name].append(value)
            th = thesis.get(d)
            rows.append(ResultRow(f"transition_{name}_{d:.0f}", "poses", "III.D, Table 5",
                                  f"transition region {name} width, {d:g} mm, clamping", "mm", MM, th,
                                  "-" if th is None else f"{th / MM:.2f} mm (experiment)", value,
                                  truth=_width(tr[f"right_{kind}_clamping"], tr[f"left_{kind}_clamping"]),
                                  note="" if value is not None else "no transition region detected (the two fingers "
                                  "touch within the detector's resolution, or not at all)"))
    for name in ("I", "II"):
        ref = THESIS[f"transition_{name}_mean"]
        rows.append(ResultRow(f"transition_{name}_mean", "poses", "III.D, Table 5",
                              f"transition region {name}: mean width over the disks where detected", "mm", MM,
                              ref.value, ref.published, float(np.mean(widths[name])) if widths[name] else None,
                              note="" if widths[name] else "detected on none of the disks (see the rows above)"))
    for d, res in analyses.items():
        for pose, kind in ((Pose.HALF_CONTACT, "proximal"), (Pose.FULL_CONTACT, "distal")):
            onset = res.pose.onset(pose, Path.CLAMPING)
            rows.append(ResultRow(f"onset_{kind}_{d:.0f}", "poses", "III.D, Fig. 14",
                                  f"{kind} contact onset, {d:g} mm, clamping", "mm", MM, None, "curve only",
                                  None if onset is None else onset.x, sigma=None if onset is None else onset.uncertainty,
                                  truth=_pose_onset_truth(truths[d], pose, "clamping"),
                                  note="" if onset is not None else "not detected"))
    return rows


def _size_rows(analyses: Mapping[float, AnalysisResult], grasps: Mapping[float, Log]
               ) -> tuple[list[ResultRow], SizeModel | None]:
    onsets = {d: r.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING) for d, r in analyses.items()}
    found = {d: o for d, o in onsets.items() if o is not None}
    size_model = None
    if len(found) >= 3:  # a line and one residual
        size_model = fit_size_model([o.x for o in found.values()], [d * MM for d in found],
                                    [o.uncertainty for o in found.values()], design="nylon",
                                    source="sensgrip demo: Experiment 2 on the twin, one run per disk")
    rows: list[ResultRow] = []
    err_reg: list[float] = []
    err_model: list[float] = []
    for d, res in analyses.items():
        truth = float(grasps[d].ground_truth_metadata()["disk"]["effective_diameter_m"])
        o = onsets[d]
        reg = None if size_model is None or o is None else diameter_from_regression(o.x, o.uncertainty, size_model)
        model = res.diameter
        for method, est, errs in (("regression", reg, err_reg), ("model", model, err_model)):
            value = None if est is None else est.diameter
            if value is not None:
                errs.append(abs(value - truth))
            rows.append(ResultRow(f"diameter_{method}_{d:.0f}", "size", "III.E, Fig. 15b",
                                  f"diameter of the {d:g} mm disk, by {method}", "mm", MM, None,
                                  "0.13 mm error at 93 mm" if d == 93.0 else "-", value,
                                  sigma=None if est is None else est.uncertainty, truth=truth,
                                  note="truth: the twin disk's effective diameter (a printed disk is not perfectly "
                                  "round)"))
    ref = THESIS["diameter_error_max"]
    rows.append(ResultRow("diameter_error_max_regression", "size", "III.E, Fig. 15b",
                          "largest diameter error, regression (fitted on the same disks, like the thesis)", "mm", MM,
                          ref.value, ref.published, max(err_reg) if err_reg else None, lower_is_better=True,
                          note="sensgrip's error is against the true (effective) diameter; the thesis's against the "
                          "nominal one"))
    rows.append(ResultRow("diameter_error_max_model", "size", "III.E, Fig. 15b",
                          "largest diameter error, kinetostatic model (no calibration disks)", "mm", MM, ref.value,
                          ref.published, max(err_model) if err_model else None, lower_is_better=True))
    if size_model is not None:
        rows.append(ResultRow("diameter_regression_slope", "size", "III.E, Fig. 15a",
                              "regression slope d(diameter)/d(onset X)", "mm/mm", 1.0, None, "line only",
                              float(size_model.slope(float(np.mean(size_model.onset_x))))))
    return rows, size_model


def _contact_rows(res: AnalysisResult | None, grasp: Log | None) -> list[ResultRow]:
    cf = None if res is None else res.contact_forces_at_end_of_clamping()
    rows = []
    for kind, ref in (("proximal", "contact_force_proximal_92"), ("distal", "contact_force_distal_92")):
        value = sigma = truth = None
        if cf is not None and res is not None and res.end_of_clamping is not None and grasp is not None:
            value, sigma = cf[kind], cf[f"{kind}_sigma"]
            channel = "true_f_proximal_n" if kind == "proximal" else "true_f_distal_n"
            truth = float(grasp.ground_truth(channel)[res.end_of_clamping])
        rows.append(ResultRow(f"contact_force_{kind}", "contact", "III.F, Fig. 16",
                              f"{kind} contact force at the end of clamping, 92 mm", "N", 1.0, THESIS[ref].value,
                              THESIS[ref].published, value, sigma=sigma, truth=truth,
                              note="one finger (the right, the first to touch); at the largest X of the clamping path"))
        err = None if value is None or not truth else abs(value - truth) / truth
        rows.append(ResultRow(f"contact_force_{kind}_error", "contact", "III.F",
                              f"{kind} contact force: relative error against the twin's truth", "%", 0.01,
                              THESIS["contact_force_accuracy"].value, THESIS["contact_force_accuracy"].published, err,
                              lower_is_better=True, note="the thesis could not measure it (no force sensor)"))
    return rows


def _hysteresis_rows(res: AnalysisResult | None, truth: Mapping[str, float | None] | None) -> list[ResultRow]:
    shifts = {} if res is None else {s.pose: s for s in onset_shifts(res.onsets)}
    rows = []
    for (pose, name), th in zip(((Pose.HALF_CONTACT, "I"), (Pose.FULL_CONTACT, "II")),
                                THESIS["release_shift"].value, strict=True):
        s = shifts.get(pose)
        t_shift = None
        if truth is not None:
            a = _pose_onset_truth(truth, pose, "releasing")
            b = _pose_onset_truth(truth, pose, "clamping")
            t_shift = None if a is None or b is None else a - b
        rows.append(ResultRow(f"release_shift_{name}", "hysteresis", "III.H, Fig. 18",
                              f"releasing minus clamping contact position, region {name}, 92 mm", "mm", MM, th,
                              THESIS["release_shift"].published, None if s is None else s.shift,
                              sigma=None if s is None else s.uncertainty, truth=t_shift,
                              note="" if s is not None else "no clamping/releasing pair of onsets detected"))
    return rows


def _natural_rows() -> list[ResultRow]:
    return [ResultRow("natural_grasp", "natural", "III.G, Fig. 17", "natural grasp (object free to move)", "N/m", 1.0,
                      None, "drive stiffness fluctuating from +1000 to -500 N/m", None,
                      note="not run: the twin's disk is fixed in x and y (no stick-slip, no free object)")]


# -- the whole analysis -----------------------------------------------------------------------------

ProgressFn = Callable[[str], None]


def analyse_logs(logs: Mapping[str, Log], settings: DemoSettings, *, vcm_truth: Mapping[str, float] | None = None,
                 progress: ProgressFn | None = None) -> DemoAnalysis:
    """Every number of the demo from its logs (module notes).

    Parameters
    ----------
    logs : mapping
        Log name (:func:`demo_protocols`) -> Log, as run or as read back from the CSV files.
    settings : DemoSettings
        What was run.
    vcm_truth : mapping, optional
        The twin's true eq 19 parameters ``{"a", "b", "c", "k"}`` in SI, for the truth column only.
    progress : callable, optional
        Called with a short label before each step.

    Returns
    -------
    DemoAnalysis
    """
    say = progress or (lambda label: None)
    protocols = demo_protocols(settings)
    missing = [n for n in protocols if n not in logs]
    if missing:
        raise InputError(f"analyse_logs: the demo's logs lack {', '.join(missing)}")
    say("calibration")
    # the recommended calibration: the encoder's periodic error found in a grasp of the same rig
    cal = calibrate_log(logs["calibration"], stage="twin stage", source_path="calibration.csv",
                        periods_from=logs[grasp_log_name(settings.disks_mm[0])])
    model = GripperModel(load_design("nylon"))
    say("model sweep")
    sweep = model.sweep(np.linspace(0.0, SWEEP_X_MAX, SWEEP_POINTS), Disk(FORCE_DISK_MM * MM), f_max=SWEEP_F_MAX)
    model_rows, k_model_free = _model_rows(sweep)
    analyses: dict[float, AnalysisResult] = {}
    grasps: dict[float, Log] = {}
    truths: dict[float, dict[str, float | None]] = {}
    for d in settings.disks_mm:
        say(f"analyse {d:g} mm")
        name = grasp_log_name(d)
        protocol = protocols[name]
        part = analysed_part(logs[name], protocol.angular_frequency)  # type: ignore[union-attr]
        grasps[d] = part
        analyses[d] = analyze(part, cal, model)
        truths[d] = true_onsets(part)
    say("repeatability")
    runs = split_runs(logs["repeatability_094mm"])
    forces = [estimate_force_with_uncertainty(cal, r.channel("i_vcm_a"), r.channel("x_act_m")).force for r in runs]
    rep = repeatability(runs[0].channel("i_cmd_a"), [r.channel("x_act_m") for r in runs], forces, currents=(0.4,))
    say("stage")
    frf = estimate_frf(logs["chirp"])
    frf_fit = fit_second_order(frf)
    say("tables")
    first = logs[grasp_log_name(settings.disks_mm[0])]
    scale = first.ground_truth_metadata().get("imperfections", {}) if first.metadata.has_truth else {}
    scale_truth = float(scale["hinge_stiffness_scale"]) if isinstance(scale, Mapping) and scale else None
    rows: list[ResultRow] = []
    rows += model_rows
    rows += _stage_rows(frf_fit, logs["voltage_step"])
    rows += _calibration_rows(cal, logs["calibration"], vcm_truth)
    rows += _repeatability_rows(rep, runs, analyses.get(REPEAT_DISK_MM), truths.get(REPEAT_DISK_MM))
    rows += _stiffness_rows(analyses[FIG13_DISK_MM], grasps[FIG13_DISK_MM], k_model_free, analyses, scale_truth)
    rows += _pose_rows(analyses, truths)
    size_rows, size_model = _size_rows(analyses, grasps)
    rows += size_rows
    rows += _contact_rows(analyses.get(FORCE_DISK_MM), grasps.get(FORCE_DISK_MM))
    rows += _natural_rows()
    rows += _hysteresis_rows(analyses.get(FORCE_DISK_MM), truths.get(FORCE_DISK_MM))
    keys = [r.key for r in rows]
    if len(set(keys)) != len(keys):
        raise RuntimeError(f"analyse_logs: duplicate row keys {sorted(k for k in keys if keys.count(k) > 1)}")
    return DemoAnalysis(settings=settings, calibration=cal, analyses=analyses, grasps=grasps, size_model=size_model,
                        frf=frf, frf_fit=frf_fit, repeatability=rep, sweep=sweep, voltage_step=logs["voltage_step"],
                        calibration_log=logs["calibration"], rows=tuple(rows))
