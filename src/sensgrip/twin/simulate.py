"""Time-domain simulation of the stage, the coil, the amplifier, the sensors and the gripper load.

:func:`simulate` executes one :class:`~sensgrip.backends.base.CommandProfile` and returns a
:class:`~sensgrip.io.Log`.  Plant (all SI, X > 0 closes the gripper)::

    (m + m_h) dv/dt = K_f(x) i - K (x - x0) - c v - F_grip(x_g) - (m + m_h) g sin(tilt)   stage, 5.5.5
    x_g = x - F_grip(x_g) / k_w                          gripper slider behind the wire, 5.5.3
    L di/dt = u - R(T) i - K_b v                          coil, eq 5 (u from the amplifier, App. B)
    C_T dT/dt = R(T) i^2 - T / R_T                        coil temperature rise, eqs 6-7
    ds/dt = (beta x_g - s) / tau                          hinge creep, imperfections (c)

with ``F_grip`` the tabulated quasi-static gripper load (:mod:`sensgrip.twin.gripper_load`)
evaluated at ``x_g - w s``.

Integration scheme (fixed step; ``n_sub`` equal substeps per sample)
------------------------------------------------------------------
* Coil current: exact exponential step with voltage, velocity and resistance held over the
  substep (:func:`sensgrip.devices.amplifier.current_mode_step` in current mode - the 2 kHz
  current loop piecewise-analytically, rail included - or the solution of eq 5 at the amplifier
  voltage in voltage mode).  The electrical time constant L/R = 0.257 ms is shorter than the
  1 ms sample, so explicit Euler would be unstable; the exact step is stable for any step.
* Coil temperature: exact exponential step of eq 7 with the substep's mean Joule power.
* Stage: linearised trapezoidal rule (Newmark average acceleration, implicit midpoint for the
  linearised system): the velocity increment solves
  ``(m + c h/2 + K_t h^2/4) dv = h (F_0 + dF_i/2) - K_t h^2 v_0/2`` with the local tangent
  stiffness ``K_t = K + k_series - dK_f/dx i`` (guide, gripper through the wire, force-constant
  gradient) and ``dF_i = K_f (i_1 - i_0)`` the force change of the new current.  It is
  A-stable and does not damp the lightly damped 9.5 Hz mode numerically (a 3 % damping ratio
  would be swamped by the numerical damping of backward Euler).  ``n_sub`` is chosen once per
  run so that ``omega_max h <= max_omega_h`` (default 0.5: period error < 2 %) with omega_max
  from the stiffest segment of the load table, and so that the back-EMF coupling, which is
  explicit (velocity held in the coil step), stays small: ``c_e h / m <= 0.5`` with
  ``c_e = K_f K_b / R``.  With a 3e4 N/m disk at 1 kHz one substep suffices.
* Wire: the axial stiffness 1.914e6 N/m is 100-10,000x the gripper's drive stiffness, so the
  gripper slider is a massless node behind a series spring: ``x_g`` follows from one Newton step
  (predictor with the series tangent, corrector ``x_g = x - F_grip / k_w``), giving the exact
  series stiffness to the stage and the wire stretch (a few um) to the ground truth.
* Creep: exact exponential step with x_g held.

All random draws come from :func:`numpy.random.SeedSequence` streams derived from the one seed
with fixed spawn keys per purpose (:data:`STREAMS`) and repetition, so the same seed gives the
same log byte for byte, and a new repetition changes only the per-run draws (encoder offset and
noise, sensor noise), not the hardware (amplifier gain scatter, disk shape; each nominal disk
diameter is its own disk with its own shape error).  Sensors do not
feed back (the rig is open loop), so they are applied to the recorded true signals after the
loop, vectorised.

Sampling: sample k holds the state at ``t_k`` and the command applied over ``[t_k, t_k+1)``
(zero-order hold).  The loop is scalar float math on locals and Python lists (no numpy per
step): about 2.5 us per substep here, so one Experiment-2 period (21,000 samples at 1 kHz)
integrates in about 0.05 s; tabulating the load (0.1 s) and solving the finger rotation
(0.07 s) dominate, and both are cached by :class:`~sensgrip.backends.twin.TwinBackend`.
The contact has no damping (as in Appendix A: "the damping coefficient of the wall is
neglected"), so a contact onset rings at the coupled frequency for about a second.  The wire's
buckling (59 N, 5.5.3) is far from any force the gripper pushes back with; a run that would
exceed it warns with :class:`~sensgrip.devices.stage.BucklingWarning`.

Initial state: static equilibrium under the first command, cold coil (ambient), no creep.
The encoder is zeroed with the stage at rest, unloaded, at zero current, in the orientation of
the experiment (5.5.5: X0 = 0), so a vertical stage's own-weight sag is not in the reading.
Ground-truth temperature ``true_temp_coil_c`` is the absolute coil temperature with a 20 degC
ambient (``ambient_temperature_c``).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np
import scipy

from sensgrip.commands import CommandProfile, ProgressCallback
from sensgrip.design.model import GripperDesign
from sensgrip.design.stage import FlexureStage, load_stage
from sensgrip.devices.amplifier import (
    AmplifierParams,
    command_for_current,
    current_mode_setpoint,
    current_mode_step,
    draw_gain_ripple,
    voltage_mode_output,
)
from sensgrip.devices.current_sensor import ShuntSensorParams, shunt_measurement
from sensgrip.devices.encoder import (
    EncoderParams,
    draw_encoder_run_state,
    measure_position,
)
from sensgrip.devices.stage import STAGE_EIGENFREQUENCY, BucklingWarning, StageParams
from sensgrip.devices.vcm import VcmParams
from sensgrip.errors import InputError, StrokeError
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Disk
from sensgrip.twin.gripper_load import (
    DEFAULT_TABLE_STEP,
    GripperLoad,
    tabulate_gripper_load,
)
from sensgrip.twin.imperfections import (
    Imperfections,
    draw_disk_diameter_error,
    finger_rotation_for_onset_delay,
    rotate_finger,
    scale_hinge_stiffness,
)
from sensgrip.units import MM

__all__ = [
    "CURRENT_SENSOR_NAMES",
    "STREAMS",
    "TWIN_VOLTAGE_GAIN",
    "Fingers",
    "TwinConfig",
    "prepare_fingers",
    "seed_entropy",
    "simulate",
    "stage_params_from_design",
    "stream",
    "twin_disk",
]

#: purpose -> spawn key of its random stream (never renumber: logs would change)
STREAMS = {"amplifier": 1, "disk": 2, "encoder_run": 3, "encoder_noise": 4, "current_noise": 5}

#: current measurements the twin offers: the thesis's 'perfect source' (the reading is the
#: commanded current) and a shunt in series with the coil (sensgrip.devices.current_sensor)
CURRENT_SENSOR_NAMES = ("perfect", "shunt")

#: voltage-mode gain of the twin's drive [V/V].  Assumed: the thesis never used voltage mode, and
#: the devices default of 1 V/V cannot reach the 10.7 V step of 5.5.2 from the +-10 V command range
TWIN_VOLTAGE_GAIN = 2.0

#: samples between two progress callbacks
PROGRESS_EVERY = 500


def stage_params_from_design(stage: FlexureStage, eigenfrequency: float = STAGE_EIGENFREQUENCY) -> StageParams:
    """Device parameters of the stage from its static design (``sensgrip.design.stage``).

    Guide stiffness, leaf length and the wire come from the design file (one place for each
    number); the moving mass follows from the measured bare-stage eigenfrequency (5.5.5, 9.5 Hz).

    Parameters
    ----------
    stage : FlexureStage
        Static stage design (``load_stage()``).
    eigenfrequency : float
        First eigenfrequency of the bare stage [Hz].
    """
    k = stage.guide.measured_stiffness
    return StageParams(
        stiffness=k,
        mass=k / (2.0 * math.pi * eigenfrequency) ** 2,
        guide_length=stage.guide.length,
        wire_youngs_modulus=stage.wire.material.youngs_modulus,
        wire_diameter=stage.wire.diameter,
        wire_length=stage.wire.length,
    )


@dataclass(frozen=True, slots=True)
class TwinConfig:
    """Everything the twin needs besides the profile and the seed.

    Parameters
    ----------
    design : GripperDesign
        Nominal gripper design (imperfections are applied by the twin).
    stage : StageParams
        Horizontal, unloaded stage (the profile sets tilt and hung mass); by default from the
        stage design file (:func:`stage_params_from_design` of ``load_stage()``).
    imperfections : Imperfections
        Departures of the gripper from its model.
    vcm, amplifier : VcmParams, AmplifierParams
        Motor and drive (voltage-mode gain :data:`TWIN_VOLTAGE_GAIN` by default).
    encoder : EncoderParams
        Encoder reading model.
    current_sensor : str
        One of :data:`CURRENT_SENSOR_NAMES`.
    shunt : ShuntSensorParams
        Shunt parameters (used when ``current_sensor == "shunt"``).
    ambient_temperature_c : float
        Ambient and initial coil temperature [degC].
    table_step : float
        Grid step of the gripper load table [m].
    max_omega_h : float
        Largest ``omega h`` per substep [-] (see the module notes).
    """

    design: GripperDesign
    stage: StageParams = field(default_factory=lambda: stage_params_from_design(load_stage()))
    imperfections: Imperfections = field(default_factory=Imperfections)
    vcm: VcmParams = field(default_factory=VcmParams)
    amplifier: AmplifierParams = field(default_factory=lambda: AmplifierParams(voltage_gain=TWIN_VOLTAGE_GAIN))
    encoder: EncoderParams = field(default_factory=EncoderParams)
    current_sensor: str = "perfect"
    shunt: ShuntSensorParams = field(default_factory=ShuntSensorParams)
    ambient_temperature_c: float = 20.0  # [degC] assumed lab temperature
    table_step: float = DEFAULT_TABLE_STEP
    max_omega_h: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.design, GripperDesign):
            raise InputError(f"TwinConfig: design must be a GripperDesign (load_design(...)), got {self.design!r}")
        if self.current_sensor not in CURRENT_SENSOR_NAMES:
            raise InputError(
                f"TwinConfig: current_sensor must be one of {list(CURRENT_SENSOR_NAMES)}, got {self.current_sensor!r}"
            )
        if not (isinstance(self.ambient_temperature_c, (int, float)) and -50 <= self.ambient_temperature_c <= 100):
            raise InputError(
                f"TwinConfig: ambient_temperature_c must lie in [-50, 100] [degC], got {self.ambient_temperature_c!r}"
            )
        if not (isinstance(self.max_omega_h, (int, float)) and 0 < self.max_omega_h <= 2.0):
            raise InputError(f"TwinConfig: max_omega_h must lie in (0, 2] [-], got {self.max_omega_h!r}")
        if self.stage.tilt != 0.0 or self.stage.hung_mass != 0.0:
            raise InputError(
                "TwinConfig: stage must be horizontal and unloaded (tilt = 0, hung_mass = 0); the profile sets "
                f"the experiment's set-up, got tilt={self.stage.tilt!r}, hung_mass={self.stage.hung_mass!r}"
            )


@dataclass(frozen=True, slots=True)
class Fingers:
    """The two as-built fingers: right design, left design (or None) and the left rotation.

    Parameters
    ----------
    right : GripperDesign
        Right finger (hinge stiffness imperfection applied).
    left : GripperDesign or None
        Left finger, None if it mirrors the right one.
    left_rotation : float
        Rotation of the left finger about H1 [rad].
    """

    right: GripperDesign
    left: GripperDesign | None
    left_rotation: float


def prepare_fingers(design: GripperDesign, imperfections: Imperfections) -> Fingers:
    """Apply imperfections (a) and (b) to ``design`` (see :mod:`sensgrip.twin.imperfections`)."""
    right = scale_hinge_stiffness(design, imperfections.hinge_stiffness_scale)
    if imperfections.finger_onset_spread == 0.0:
        return Fingers(right, None, 0.0)
    angle = finger_rotation_for_onset_delay(right, imperfections.spread_reference_diameter,
                                            imperfections.finger_onset_spread)
    return Fingers(right, rotate_finger(right, angle), angle)


def stream(entropy: int, purpose: str, *key: int) -> np.random.Generator:
    """The random generator of one purpose (:data:`STREAMS`), refined by further integer keys
    (the repetition for per-run draws, the disk's nominal diameter in um for its shape error)."""
    return np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(STREAMS[purpose], *key)))


def twin_disk(profile: CommandProfile, config: TwinConfig, entropy: int) -> Disk | None:
    """The disk of a run: nominal diameter plus its drawn shape error, compliant (imperfections (b), (d))."""
    if profile.disk_diameter is None:
        return None
    imp = config.imperfections
    # one error per physical disk: the stream is keyed by the nominal diameter (um), not the run
    error = draw_disk_diameter_error(imp.disk_diameter_tolerance,
                                     stream(entropy, "disk", round(profile.disk_diameter * 1e6)))
    return Disk(profile.disk_diameter + error, stiffness=imp.disk_stiffness, transition=imp.disk_transition)


def _versions() -> dict[str, str]:
    try:
        own = version("sensgrip")
    except PackageNotFoundError:  # pragma: no cover - source tree
        own = "0+unknown"
    return {"sensgrip": own, "numpy": np.__version__, "scipy": scipy.__version__}


def seed_entropy(seed: int | None) -> int:
    """The root entropy of a run: ``seed`` itself, or fresh entropy for None (recorded in the log)."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)  # fresh, but recorded: the run stays reproducible
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"simulate: seed must be a non-negative integer or None, got {seed!r}")
    return int(seed)


def simulate(profile: CommandProfile, config: TwinConfig, *, seed: int | None = 0,
             fingers: Fingers | None = None, load: GripperLoad | None = None,
             progress: ProgressCallback | None = None) -> Log:
    """Simulate one command profile on the twin.

    Parameters
    ----------
    profile : CommandProfile
        What to command (see :mod:`sensgrip.backends.base`).
    config : TwinConfig
        Twin parameters.
    seed : int or None
        Seed of all random draws; None draws fresh entropy (recorded in the metadata).
    fingers : Fingers or None
        Pre-built fingers (:func:`prepare_fingers`); None builds them (costs a few sweeps).
    load : GripperLoad or None
        Pre-tabulated load for this run's disk (:func:`twin_disk`); None tabulates it.
    progress : callable or None
        Called with the number of samples completed since the last call.

    Returns
    -------
    Log
        Measured channels ``i_cmd_a, v_cmd_v, i_vcm_a, x_act_m, load_mass_kg`` and ground truth
        ``true_f_act_n`` (force the stage delivers to its load: wire tension plus the hung
        weight), ``true_x_act_m``, ``true_i_vcm_a``, ``true_pose``, ``true_temp_coil_c``,
        ``true_f_proximal_n``, ``true_f_distal_n`` (right finger), ``true_f_proximal_l_n``,
        ``true_f_distal_l_n`` (left finger), ``true_x_slider_m`` (gripper slider),
        ``true_v_coil_v`` (terminal voltage), ``true_creep_m`` (creep offset).

    Raises
    ------
    InputError
        Bad profile or a command beyond the amplifier's input range.
    StrokeError
        The gripper slider leaves its tabulated stroke.
    """
    if not isinstance(profile, CommandProfile):
        raise InputError(f"simulate: profile must be a CommandProfile, got {type(profile).__name__}")
    entropy = seed_entropy(seed)
    rep = profile.repetition
    vcm, amp, imp = config.vcm, config.amplifier, config.imperfections
    n = profile.n_samples
    h_sample = 1.0 / profile.rate_hz

    # -- hardware drawn once per seed (not per repetition) -------------------------------------
    ripple = draw_gain_ripple(amp, stream(entropy, "amplifier"))
    disk = twin_disk(profile, config, entropy)

    # -- gripper ---------------------------------------------------------------------------------
    if profile.gripper_coupled:
        if fingers is None:
            fingers = prepare_fingers(config.design, imp)
        if load is None:
            load = tabulate_gripper_load(fingers.right, disk, left=fingers.left, step=config.table_step)
        elif load.disk != disk:
            raise InputError(f"simulate: the given load table is for {load.disk!r}, this run's disk is {disk!r}")
    else:
        load = None

    # -- stage in the experiment's set-up; encoder zero at the unloaded rest ---------------------
    base = config.stage
    sag = base.mass * base.gravity * math.sin(profile.tilt) / base.stiffness
    stage = dataclasses.replace(base, tilt=profile.tilt, hung_mass=profile.hung_mass,
                                rest_position=base.rest_position + sag)

    # -- commands --------------------------------------------------------------------------------
    cmd = profile.command
    if profile.mode == "current":
        v_cmd = np.asarray(command_for_current(cmd, amp), dtype=float)
        i_set = np.asarray(current_mode_setpoint(v_cmd, amp, ripple), dtype=float)
        i_cmd = np.array(cmd, dtype=float)
        u_hold = None
    else:
        # the target writes E / voltage_gain to the drive input, as it writes I / 150 mA/V in current mode
        v_cmd = np.array(cmd, dtype=float) / amp.voltage_gain
        u_hold = np.asarray(voltage_mode_output(v_cmd, amp), dtype=float)
        i_set = None
        i_cmd = u_hold / vcm.resistance  # Ohm's-law current of the cold stalled coil (no current command)

    # -- substeps --------------------------------------------------------------------------------
    m_t = stage.total_mass
    kw = stage.wire_stiffness
    k_grip_max = 0.0
    if load is not None:
        s_max = float(np.max(load.slope))
        k_grip_max = max(s_max, 0.0) * kw / (max(s_max, 0.0) + kw)
    i_max = max(amp.current_limit, amp.supply_voltage / vcm.resistance) if profile.mode == "voltage" else amp.current_limit
    half = 0.5 * vcm.stroke
    dkf_max = abs(2.0 * vcm.kf_a * 2.0 * half) + abs(vcm.kf_b)
    omega_max = math.sqrt((stage.stiffness + k_grip_max + dkf_max * i_max) / m_t)
    kf_top = abs(vcm.kf_a) * (2.0 * half) ** 2 + abs(vcm.kf_b) * 2.0 * half + vcm.kf_c
    c_emf = kf_top * vcm.back_emf_constant / vcm.resistance if profile.mode == "voltage" else 0.0
    n_sub = max(1, math.ceil(omega_max * h_sample / config.max_omega_h), math.ceil(c_emf * h_sample / (0.5 * m_t)))
    h = h_sample / n_sub

    # -- initial static equilibrium --------------------------------------------------------------
    if profile.mode == "current":
        i0 = float(np.clip(i_set[0], -amp.supply_voltage / vcm.resistance, amp.supply_voltage / vcm.resistance))
    else:
        i0 = float(u_hold[0]) / vcm.resistance
    x0, xg0 = _static_equilibrium(i0, stage, vcm, load)

    state = _integrate(profile, config, stage, load, i_set, u_hold, n_sub, h, x0, xg0, i0, progress)

    # -- sensors (open loop: applied to the recorded truth) ---------------------------------------
    x_true, i_true = state["x"], state["i"]
    run_state = draw_encoder_run_state(config.encoder, stream(entropy, "encoder_run", rep))
    x_read = np.asarray(measure_position(x_true, i_true, config.encoder, stream(entropy, "encoder_noise", rep),
                                         run_state), dtype=float)
    noise_rng = stream(entropy, "current_noise", rep)
    if config.current_sensor == "shunt":
        i_meas = np.asarray(shunt_measurement(i_true, config.shunt, noise_rng), dtype=float)
    elif profile.mode == "current":
        i_meas = i_cmd.copy()  # 'perfect source' (II.F): the reading is the commanded current
    else:
        i_meas = i_true.copy()  # voltage mode has no commanded current: an exact ammeter (5.5.2 used a multimeter)

    # -- ground truth -----------------------------------------------------------------------------
    weight = profile.hung_mass * stage.gravity * math.sin(profile.tilt)
    if load is not None:
        truth = load.evaluate(state["u"])
        f_grip = truth["force"]
        if float(np.min(f_grip)) < -stage.wire_buckling_load:
            warnings.warn(f"simulate: the wire is compressed by {-float(np.min(f_grip)):.4g} N, beyond its buckling "
                          f"load {stage.wire_buckling_load:.4g} N (5.5.3); the twin keeps it straight",
                          BucklingWarning, stacklevel=2)
        cf = truth["contact_force"]
        pose = truth["pose"].astype(float)
    else:
        f_grip = np.zeros(n)
        cf = np.zeros((n, 2, 2))
        pose = np.zeros(n)
    channels = {
        "i_cmd_a": i_cmd,
        "v_cmd_v": v_cmd,
        "i_vcm_a": i_meas,
        "x_act_m": x_read,
        "load_mass_kg": np.full(n, profile.hung_mass),
        "true_f_act_n": f_grip + weight,
        "true_x_act_m": x_true,
        "true_i_vcm_a": i_true,
        "true_pose": pose,
        "true_temp_coil_c": config.ambient_temperature_c + state["temp"],
        "true_f_proximal_n": cf[:, 0, 0],
        "true_f_distal_n": cf[:, 0, 1],
        "true_f_proximal_l_n": cf[:, 1, 0],
        "true_f_distal_l_n": cf[:, 1, 1],
        "true_x_slider_m": state["xg"],
        "true_v_coil_v": state["u_coil"],
        "true_creep_m": state["s"],
    }
    metadata = _metadata(profile, config, entropy, disk, fingers, load, n_sub, h)
    return Log(profile.time, channels, {}, metadata)


def _bisect(func: Any, lo: float, hi: float) -> float:
    """Root of a monotonic ``func`` bracketed by [lo, hi], to the last bit (scipy.optimize is not
    imported for this: it would double the start-up time of a short CLI run)."""
    f_lo = func(lo)
    if f_lo == 0.0:
        return lo
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        f_mid = func(mid)
        if f_mid == 0.0:
            return mid
        if (f_mid > 0.0) == (f_lo > 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _static_equilibrium(i0: float, stage: StageParams, vcm: VcmParams,
                        load: GripperLoad | None) -> tuple[float, float]:
    """Stage and slider positions at rest under coil current ``i0`` (no creep)."""
    kw = stage.wire_stiffness

    def slider(x: float) -> float:
        if load is None:
            return x
        # x_g - x + F(x_g) / k_w is increasing in x_g (k_w >> |dF/dX|): bracket inside the table
        lo, hi = load.x_min, load.x_max
        g = lambda xg: xg - x + load.locate(xg)[0] / kw
        if g(lo) > 0 or g(hi) < 0:
            raise StrokeError(
                f"the stage position X = {x / MM:.4g} mm puts the gripper slider outside its tabulated stroke "
                f"[{lo / MM:.4g}, {hi / MM:.4g}] mm"
            )
        return _bisect(g, lo, hi)

    def residual(x: float) -> float:
        kf = (vcm.kf_a * x + vcm.kf_b) * x + vcm.kf_c
        f_load = load.locate(slider(x))[0] if load is not None else 0.0
        return kf * i0 - stage.stiffness * (x - stage.rest_position) - f_load - stage.gravity_force

    if load is not None:
        margin = 1e-9 * (load.x_max - load.x_min)  # keeps the slider strictly inside the table
        lo = load.x_min + load.locate(load.x_min)[0] / kw + margin
        hi = load.x_max + load.locate(load.x_max)[0] / kw - margin
    else:
        lo, hi = -5.0 * vcm.stroke, 5.0 * vcm.stroke
    r_lo, r_hi = residual(lo), residual(hi)
    if not (r_lo >= 0 >= r_hi):
        raise StrokeError(
            f"no static equilibrium of the stage under {i0:.4g} A within [{lo / MM:.4g}, {hi / MM:.4g}] mm "
            "(the first command drives the stage beyond its stroke)"
        )
    x = _bisect(residual, lo, hi)
    return x, slider(x)


def _integrate(profile: CommandProfile, config: TwinConfig, stage: StageParams, load: GripperLoad | None,
               i_set: np.ndarray | None, u_hold: np.ndarray | None, n_sub: int, h: float,
               x: float, xg: float, i: float, progress: ProgressCallback | None) -> dict[str, np.ndarray]:
    """The fixed-step loop (module notes).  Scalar float math only; tables are Python lists."""
    vcm, amp, imp = config.vcm, config.amplifier, config.imperfections
    n = profile.n_samples
    current_mode = profile.mode == "current"
    cmd_list = (i_set if current_mode else u_hold).tolist()
    # constants as locals (attribute lookups cost more than the arithmetic)
    ka, kb, kc = vcm.kf_a, vcm.kf_b, vcm.kf_c
    k_emf = vcm.back_emf_constant
    r0, alpha = vcm.resistance, vcm.temperature_coefficient
    ind = vcm.inductance
    rt = vcm.thermal_resistance
    dec_t = math.exp(-h / (rt * vcm.thermal_capacitance))
    k_guide, x_rest, damp, f_grav = stage.stiffness, stage.rest_position, stage.damping, stage.gravity_force
    m_t = stage.total_mass
    kw = stage.wire_stiffness
    coupled = load is not None
    if coupled:
        grid0, inv_step = load.x_min, 1.0 / load.step
        gx = load.x.tolist()
        gf = load.force.tolist()
        gk = load.slope.tolist()
        n_seg = len(gk)
        on_p, on_d = load.onset_proximal, load.onset_distal
    beta = imp.creep_fraction
    dec_c = math.exp(-h / imp.creep_time_constant)
    blocked = imp.creep_blocked_fraction
    creep = coupled and beta > 0.0

    out_x = np.empty(n)
    out_v = np.empty(n)
    out_i = np.empty(n)
    out_t = np.empty(n)
    out_xg = np.empty(n)
    out_u = np.empty(n)
    out_s = np.empty(n)
    out_uc = np.empty(n)

    v = 0.0
    temp = 0.0
    s = 0.0
    w = 1.0
    ue = xg
    # load at the slider
    fg = kg = 0.0
    if coupled:
        load.check_range(ue)
        j = min(int((ue - grid0) * inv_step), n_seg - 1)
        kg = gk[j]
        fg = gf[j] + kg * (ue - gx[j])
    u_coil = r0 * i if current_mode else cmd_list[0]
    done = 0
    for k in range(n):
        out_x[k] = x
        out_v[k] = v
        out_i[k] = i
        out_t[k] = temp
        out_xg[k] = xg
        out_u[k] = ue
        out_s[k] = s
        out_uc[k] = u_coil
        if k == n - 1:
            break
        command = cmd_list[k]
        for _ in range(n_sub):
            r = r0 * (1.0 + alpha * temp)
            # coil current (exact for the substep)
            if current_mode:
                i1, u_coil = current_mode_step(command, i, v, r, h, amp, vcm)
            else:
                i_inf = (command - k_emf * v) / r
                i1 = i_inf + (i - i_inf) * math.exp(-r * h / ind)
                u_coil = command
            # coil temperature (exact for the substep's mean power)
            p_target = r * 0.5 * (i * i + i1 * i1) * rt
            temp = p_target + (temp - p_target) * dec_t
            # stage: linearised trapezoidal step with the local tangent stiffness
            kf = (ka * x + kb) * x + kc
            dkf = 2.0 * ka * x + kb
            k_series = kg * kw / (kg + kw) if coupled else 0.0
            f0 = kf * i - k_guide * (x - x_rest) - damp * v - fg - f_grav
            k_t = k_guide + k_series - dkf * i1
            dv = (h * (f0 + 0.5 * kf * (i1 - i)) - 0.5 * k_t * h * h * v) / (m_t + 0.5 * damp * h + 0.25 * k_t * h * h)
            x_new = x + h * (v + 0.5 * dv)
            v += dv
            i = i1
            if coupled:
                # gripper slider behind the wire: series predictor, then x_g = x - F / k_w
                xg_pred = xg + (x_new - x) * kw / (kw + kg)
                ue = xg_pred - s * w
                t_grid = (ue - grid0) * inv_step
                if t_grid < 0.0 or t_grid >= n_seg:
                    load.check_range(ue)  # raises unless ue is the last grid point
                    t_grid = n_seg - 1
                j = int(t_grid)
                kg = gk[j]
                fg = gf[j] + kg * (ue - gx[j])
                xg = x_new - fg / kw
                if creep:
                    target = beta * xg
                    s = target + (s - target) * dec_c
                    w = 1.0 if ue <= on_p else (blocked if ue >= on_d else
                                                1.0 + (blocked - 1.0) * (ue - on_p) / (on_d - on_p))
            x = x_new
        done += 1
        if progress is not None and done >= PROGRESS_EVERY:
            progress(done)
            done = 0
    if progress is not None:
        progress(done + 1)  # the last sample
    return {"x": out_x, "v": out_v, "i": out_i, "temp": out_t, "xg": out_xg, "u": out_u, "s": out_s,
            "u_coil": out_uc}


def _metadata(profile: CommandProfile, config: TwinConfig, entropy: int, disk: Disk | None,
              fingers: Fingers | None, load: GripperLoad | None, n_sub: int, h: float) -> dict[str, Any]:
    design = config.design
    design_meta: dict[str, Any] = {"name": design.name, "gripper_coupled": profile.gripper_coupled}
    if fingers is not None:
        design_meta["hinge_stiffness_scale"] = config.imperfections.hinge_stiffness_scale
        design_meta["left_finger_rotation_rad"] = fingers.left_rotation
    if "geometry" in design.sources:
        design_meta["geometry_source"] = design.sources["geometry"]
    if disk is None:
        disk_meta: Any = "none"
    else:
        disk_meta = {"diameter_m": profile.disk_diameter, "effective_diameter_m": disk.diameter,
                     "stiffness_n_per_m": disk.stiffness, "transition_m": disk.transition}
    protocol = dict(profile.description)
    protocol.setdefault("name", profile.name)
    protocol["profile"] = {"mode": profile.mode, "rate_hz": profile.rate_hz, "t0_s": profile.t0,
                           "n_samples": profile.n_samples, "repetition": profile.repetition,
                           "tilt_rad": profile.tilt, "hung_mass_kg": profile.hung_mass}
    twin: dict[str, Any] = {
        "integrator": "exact exponential coil current/temperature + linearised trapezoidal stage",
        "substeps_per_sample": n_sub, "substep_s": h, "current_sensor": config.current_sensor,
        "ambient_temperature_c": config.ambient_temperature_c,
        "stage": {"stiffness_n_per_m": config.stage.stiffness, "mass_kg": config.stage.mass,
                  "damping_ratio": config.stage.damping_ratio, "wire_stiffness_n_per_m": config.stage.wire_stiffness},
    }
    if load is not None:
        twin["load_table"] = {"step_m": load.step, "x_min_m": load.x_min, "x_max_m": load.x_max,
                              "onset_proximal_m": load.onset_proximal if math.isfinite(load.onset_proximal) else None,
                              "onset_distal_m": load.onset_distal if math.isfinite(load.onset_distal) else None}
    return {
        "design": design_meta,
        "disk": disk_meta,
        "protocol": protocol,
        "seed": entropy,
        "imperfections": config.imperfections.to_dict(),
        "twin": twin,
        "versions": _versions(),
    }
