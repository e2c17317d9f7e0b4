"""The twin's fixed-step integration loop: stage, coil, drive, gripper load and creep.

The plant and the integration scheme are specified in :mod:`sensgrip.twin.simulate` (module
notes); this module holds the loop that carries them out, the static equilibrium it starts
from and the choice of the substep.

The loop is a composition of the device models: every formula it evaluates is the unchecked
kernel of a device function (:mod:`sensgrip.devices`) or of an imperfection
(:mod:`sensgrip.twin.imperfections`), bound to a local name and called with plain floats::

    R(T)            coil_resistance_unchecked        (eq 6)      -> coil_resistance
    I, u per step   DriveStep of the drive mode      (App. B, 5) -> current_mode_step / coil_current_step
    P over a step   step_joule_power_unchecked       (eq 7)      -> step_joule_power
    T per step      coil_temperature_step_unchecked  (eq 7)      -> coil_temperature_step
    K_f(x), dK_f/dx force_constant(_slope)_unchecked (eq 12)     -> force_constant, vcm_force
    net stage force stage_net_force_unchecked        (5.5.5)     -> stage_acceleration
    creep           creep_step, creep_weight         (imperfections (c))

so a public device function called with the loop's state returns the loop's next state to the
last bit (tests/twin/test_twin_composition.py pins this sample by sample).  What is the twin's
own is the integrator: the trapezoidal stage step, the load's discrete gradient on a step that
crosses a kink of its table (:func:`step_across_segments`), the massless slider behind the wire
and the lookup in the load table through the wire (:class:`~sensgrip.twin.gripper_load.WireLoad`).  Tables and constants are Python floats and
lists held in locals, because attribute and numpy-scalar access would cost more than the
arithmetic (benchmarks/twin_loop_speed.py measures the loop).

One sample step is the generator :func:`sample_stepper`: :func:`integrate` sends it a whole
command sequence, :class:`sensgrip.twin.stepper.StepTwin` one command per sample from a
controller, so the batch run and the closed loop integrate with the same code (the batch logs
stayed byte-identical when the loop became a generator; one ``send`` per sample costs ~3 % of
the loop here).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Callable, Generator, Sequence
from typing import Any

import numpy as np

from sensgrip.devices.amplifier import DriveStep
from sensgrip.devices.stage import StageParams, stage_net_force_unchecked
from sensgrip.devices.vcm import (
    VcmParams,
    coil_resistance_unchecked,
    coil_temperature_step_unchecked,
    force_constant_slope_unchecked,
    force_constant_unchecked,
    step_joule_power_unchecked,
    thermal_decay,
)
from sensgrip.errors import InputError, StrokeError
from sensgrip.twin.gripper_load import GripperLoad, WireLoad
from sensgrip.twin.imperfections import Imperfections, creep_step, creep_weight
from sensgrip.units import MM

__all__ = [
    "PROGRESS_EVERY",
    "STATE_NAMES",
    "integrate",
    "sample_stepper",
    "slider_on_table",
    "static_equilibrium",
    "step_across_segments",
    "substeps_per_sample",
]

#: samples between two progress callbacks
PROGRESS_EVERY = 500

#: the state arrays :func:`integrate` returns, one value per sample: stage position x [m] and
#: velocity v [m/s], coil current i [A], coil temperature rise temp [K], gripper slider xg [m],
#: position on the load table u [m], creep offset s [m], mean terminal voltage u_coil [V]
STATE_NAMES = ("x", "v", "i", "temp", "xg", "u", "s", "u_coil")


def substeps_per_sample(h_sample: float, stage: StageParams, vcm: VcmParams, load: GripperLoad | None,
                        current_bound: float, back_emf_explicit: bool, max_omega_h: float) -> int:
    """Substeps per sample so that ``omega_max h <= max_omega_h`` and the back-EMF stays small.

    Parameters
    ----------
    h_sample : float
        Sample period [s].
    stage : StageParams
        Stage in the experiment's set-up.
    vcm : VcmParams
        Motor (force-constant bounds over twice the stroke).
    load : GripperLoad or None
        Gripper load table (its stiffest segment); None for the bare stage.
    current_bound : float
        Largest coil current the drive can deliver [A].
    back_emf_explicit : bool
        Whether the drive leaves the back-EMF coupling to the coil (voltage mode): then
        ``c_e h / m <= 0.5`` with ``c_e = K_f K_b / R`` bounds the substep too.
    max_omega_h : float
        Largest ``omega h`` per substep [-].

    Returns
    -------
    int
        Number of substeps, >= 1.
    """
    m_t = stage.total_mass
    kw = stage.wire_stiffness
    k_grip_max = 0.0
    if load is not None:
        s_max = float(np.max(load.slope))
        k_grip_max = max(s_max, 0.0) * kw / (max(s_max, 0.0) + kw)
    # |K_f| and |dK_f/dx| over |x| <= 2 x stroke by the triangle inequality on the eq 12 polynomial
    reach = vcm.stroke
    dkf_max = force_constant_slope_unchecked(reach, abs(vcm.kf_a), abs(vcm.kf_b))
    omega_max = math.sqrt((stage.stiffness + k_grip_max + dkf_max * current_bound) / m_t)
    kf_top = force_constant_unchecked(reach, abs(vcm.kf_a), abs(vcm.kf_b), vcm.kf_c)
    c_emf = kf_top * vcm.back_emf_constant / vcm.resistance if back_emf_explicit else 0.0
    return max(1, math.ceil(omega_max * h_sample / max_omega_h), math.ceil(c_emf * h_sample / (0.5 * m_t)))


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


def _table_position(x: float, load: GripperLoad, kw: float, shift: Callable[[float], float]) -> float:
    """Position u on the load table of the slider behind the wire with the stage at ``x``:
    ``u + shift(u) + F(u) / k_w = x`` (``shift``: the creep offset the loop applies at u) [m].

    Raises
    ------
    StrokeError
        If the slider would lie outside the table.
    """
    # u + w(u) s - x + F(u) / k_w is increasing in u (k_w >> |dF/dX|, |s dw/du| << 1): bracket in the table
    lo, hi = load.x_min, load.x_max
    g = lambda u: u + shift(u) - x + load.locate(u)[0] / kw
    if g(lo) > 0 or g(hi) < 0:
        raise StrokeError(
            f"the stage position X = {x / MM:.4g} mm puts the gripper slider outside its tabulated stroke "
            f"[{lo / MM:.4g}, {hi / MM:.4g}] mm"
        )
    return _bisect(g, lo, hi)


def slider_on_table(x: float, load: GripperLoad, wire_stiffness: float, creep: float,
                    imperfections: Imperfections) -> float:
    """The gripper slider position x_g with the stage at ``x`` on ``load`` and the creep offset ``creep``
    (the loop's wire and creep law, as :func:`static_equilibrium` solves it) [m].

    For a plant that continues a running state on another load table
    (:meth:`sensgrip.twin.stepper.StepTwin.give_way`): the stage keeps its position, the slider
    behind the wire takes the new table's.
    """
    blocked = imperfections.creep_blocked_fraction
    on_p, on_d = load.onset_proximal, load.onset_distal

    def shift(u: float) -> float:
        return 0.0 if creep == 0.0 else creep * creep_weight(u, on_p, on_d, blocked)

    u = _table_position(x, load, wire_stiffness, shift)
    return u + shift(u)


def static_equilibrium(i0: float, stage: StageParams, vcm: VcmParams,
                       load: GripperLoad | None, creep: float = 0.0,
                       imperfections: Imperfections | None = None) -> tuple[float, float]:
    """Stage and slider positions at rest under coil current ``i0`` with the hinges' creep offset ``creep``.

    Solves ``K_f(x) i0 - K (x - x0) - F_grip(u) - m_t g sin(tilt) = 0`` with the slider behind
    the wire, ``x_g = x - F_grip(u) / k_w``, and the load read at ``u = x_g - w(u) s`` (the loop's
    creep law, :func:`~sensgrip.twin.imperfections.creep_weight`; ``u = x_g`` without creep).

    Parameters
    ----------
    creep : float
        Creep offset s the run starts with [m] (0: rested hinges).
    imperfections : Imperfections or None
        Supplies the creep weight's blocked fraction; needed when ``creep`` is not 0.

    Returns
    -------
    x, x_g : float
        Stage and slider positions [m].

    Raises
    ------
    StrokeError
        If no equilibrium lies within the stroke (or the slider leaves the load table).
    """
    kw = stage.wire_stiffness
    if creep != 0.0 and (load is None or imperfections is None):
        raise InputError("static_equilibrium: a creep offset needs the load table and the imperfections")

    def shift(u: float) -> float:
        """x_g - u: the creep offset as the loop applies it at table position u."""
        if creep == 0.0:
            return 0.0
        return creep * creep_weight(u, load.onset_proximal, load.onset_distal, imperfections.creep_blocked_fraction)

    def table_position(x: float) -> float:
        if load is None:
            return x
        return _table_position(x, load, kw, shift)

    def residual(x: float) -> float:
        f_vcm = force_constant_unchecked(x, vcm.kf_a, vcm.kf_b, vcm.kf_c) * i0
        f_load = load.locate(table_position(x))[0] if load is not None else 0.0
        return stage_net_force_unchecked(x, 0.0, f_vcm, f_load, stage.stiffness, stage.rest_position,
                                         stage.damping, stage.gravity_force)

    if load is not None:
        margin = 1e-9 * (load.x_max - load.x_min)  # keeps the slider strictly inside the table
        lo = load.x_min + shift(load.x_min) + load.locate(load.x_min)[0] / kw + margin
        hi = load.x_max + shift(load.x_max) + load.locate(load.x_max)[0] / kw - margin
    else:
        lo, hi = -5.0 * vcm.stroke, 5.0 * vcm.stroke
    r_lo, r_hi = residual(lo), residual(hi)
    if not (r_lo >= 0 >= r_hi):
        raise StrokeError(
            f"no static equilibrium of the stage under {i0:.4g} A within [{lo / MM:.4g}, {hi / MM:.4g}] mm "
            "(the first command drives the stage beyond its stroke)"
        )
    x = _bisect(residual, lo, hi)
    if load is None:
        return x, x
    u = table_position(x)
    return x, u + shift(u)


def step_across_segments(y0: float, d_trial: float, f0: float, p: float, q: float, h: float, j: int,
                         wy: list[float], wf: list[float], wk: list[float], load: GripperLoad,
                         wire_stiffness: float) -> tuple[float, int, float]:
    """The stage's displacement over a substep that leaves the load's segment ``j`` (discrete gradient).

    Solves ``p d + h W(d) / d - q = 0`` for the displacement ``d``, where ``W(d)`` is the exact work
    the load stores from ``y0`` to ``y0 + d`` (:meth:`~sensgrip.twin.gripper_load.WireLoad.work`):
    the trapezoidal stage step with the load's mean force over the step in place of its
    end-point mean (the two agree within a segment, where the load is linear).  Multiplied by
    ``d``, the equation is a quadratic on each segment, ``a e^2 + b e + g = 0`` in the distance
    ``e`` into the segment, with ``g = D (p D + h W(D) / D - q)`` at the segment's entry ``D``:
    ``g < 0`` while the root lies further on, so the quadratic has one root on each side of the
    entry and the one in the direction of motion is taken; the walk goes on while it lies beyond
    the segment's end.

    Parameters
    ----------
    y0 : float
        Start of the substep, stage position less the creep shift [m].
    d_trial : float
        The displacement of the linear step on segment ``j`` [m]: its sign is the direction of
        motion (``p d + h W(d)/d - q`` has the same value at d = 0 for both).
    f0 : float
        Load at ``y0`` [N].
    p, q : float
        ``p = 2 (m + c h/2 + K_o h^2/4) / h`` [N s/m] and ``q = p h v + h F_mid - K_o h^2 v / 2``
        [N s] of the stage step (module notes of :mod:`sensgrip.twin.simulate`).
    h : float
        Substep [s].
    j : int
        Segment holding ``y0``.
    wy, wf, wk : list of float
        The load through the wire (:class:`~sensgrip.twin.gripper_load.WireLoad`): breakpoints
        [m], forces [N], segment slopes [N/m].
    load : GripperLoad
        For the stroke error.
    wire_stiffness : float
        k_w [N/m], for the slider position in the stroke error.

    Returns
    -------
    d : float
        Displacement over the substep [m].
    j : int
        Segment holding ``y0 + d``.
    force : float
        Load at ``y0 + d`` [N].

    Raises
    ------
    StrokeError
        If the step leaves the table.
    """
    last = len(wk) - 1
    if d_trial > 0.0:
        m, entry = j + 1, wy[j + 1] - y0  # the next segment and the distance to it
    else:
        m, entry = j - 1, wy[j] - y0  # the previous segment and the (negative) distance back to it
    work = 0.5 * (f0 + wf[j + 1 if d_trial > 0.0 else j]) * entry  # the load's work up to it, exact
    y_out, f_out = y0 + d_trial, f0 + wk[j] * d_trial  # where a step that leaves the table ends, for the error
    while 0 <= m <= last:
        k = wk[m]
        fb = wf[m + 1] if d_trial < 0.0 else wf[m]  # the force at the entry
        a, b, g = p + 0.5 * h * k, 2.0 * p * entry - q + h * fb, entry * (p * entry - q) + h * work
        root = math.sqrt(b * b - 4.0 * a * g)  # g < 0: two real roots, one on each side of the entry
        if d_trial > 0.0:
            e = -2.0 * g / (b + root) if b >= 0.0 else (root - b) / (2.0 * a)  # the root >= 0, no cancellation
            length = wy[m + 1] - wy[m]
        else:
            e = -2.0 * g / (b - root) if b <= 0.0 else -(root + b) / (2.0 * a)  # the root <= 0
            length = wy[m] - wy[m + 1]  # negative
        if abs(e) <= abs(length):
            return entry + e, m, fb + k * e
        y_out, f_out = y0 + entry + e, fb + k * e
        work += 0.5 * (fb + (wf[m + 1] if d_trial > 0.0 else wf[m])) * length
        entry += length
        m += 1 if d_trial > 0.0 else -1
    # beyond the table: the slider position on the last segment's extension, for the message
    load.check_range(y_out - f_out / wire_stiffness)
    raise StrokeError(f"the gripper slider left the tabulated load of design {load.design_name!r} "
                      f"(stage at {y_out / MM:.6g} mm less the creep shift)")


def sample_stepper(drive: DriveStep, vcm: VcmParams, stage: StageParams, load: GripperLoad | None,
                   imperfections: Imperfections, n_sub: int, h: float, x: float, xg: float, i: float,
                   u_coil: float, temp: float = 0.0, creep_offset: float = 0.0,
                   v: float = 0.0) -> Generator[tuple[float, ...], float, None]:
    """The loop's one sample step, as a generator: the batch run and a closed loop share it.

    The generator first yields the state at ``t_0`` (the given rest state); each ``send(command)``
    then holds ``command`` over one sample (``n_sub`` substeps of ``h``) and yields the state at
    the next sample.  States are tuples in the order of :data:`STATE_NAMES`.  :func:`integrate`
    drives it with a whole command sequence; :class:`sensgrip.twin.stepper.StepTwin` sends one
    command per sample from a controller.  The constants live in the generator's locals, so a
    sample costs one ``send`` on top of the arithmetic (benchmarks/twin_loop_speed.py).

    Parameters
    ----------
    drive, vcm, stage, load, imperfections, n_sub, h, x, xg, i, u_coil, temp, creep_offset
        As for :func:`integrate` (``creep_offset`` is its ``creep``).
    v : float
        Stage velocity at ``t_0`` [m/s]: 0 for a run from rest (:func:`integrate`); a plant that
        continues a running state on another load table (:meth:`sensgrip.twin.stepper.StepTwin.give_way`)
        passes its velocity.

    Yields
    ------
    tuple of float
        ``(x, v, i, temp, xg, u, s, u_coil)`` at the current sample (units of :data:`STATE_NAMES`).

    Raises
    ------
    InputError
        If the drive step is bound to another substep than ``h``.
    StrokeError
        If the gripper slider leaves its tabulated stroke.
    """
    if drive.dt != h:
        raise InputError(f"integrate: the drive step is bound to dt = {drive.dt!r} s, the loop steps h = {h!r} s")
    # device kernels and constants as locals (global and attribute lookups cost more than the arithmetic)
    resistance_of = coil_resistance_unchecked
    step_power = step_joule_power_unchecked
    heat = coil_temperature_step_unchecked
    kf_of = force_constant_unchecked
    dkf_of = force_constant_slope_unchecked
    net_force = stage_net_force_unchecked
    # the drive's kernel called with its constants from locals (a bound call costs twice as much)
    drive_kernel = drive.kernel
    d_h, d_w, d_ind, d_emf, d_rail = drive.dt, drive.loop_rate, drive.inductance, drive.back_emf_constant, drive.rail
    ka, kb, kc = vcm.kf_a, vcm.kf_b, vcm.kf_c
    r0, alpha = vcm.resistance, vcm.temperature_coefficient
    rt = vcm.thermal_resistance
    dec_t = thermal_decay(h, vcm)
    k_guide, x_rest, damp, f_grav = stage.stiffness, stage.rest_position, stage.damping, stage.gravity_force
    m_t = stage.total_mass
    kw = stage.wire_stiffness
    coupled = load is not None
    if coupled:
        on_p, on_d = load.onset_proximal, load.onset_distal
    beta = imperfections.creep_fraction
    dec_c = math.exp(-h / imperfections.creep_time_constant)
    blocked = imperfections.creep_blocked_fraction
    creep = coupled and beta > 0.0

    v = float(v)
    s = creep_offset if coupled else 0.0
    w = 1.0
    ue = xg
    if coupled and s != 0.0:
        # the run starts with the creep the previous run left: u = x_g - w(u) s, as static_equilibrium solved it
        ue = _bisect(lambda u: u + s * creep_weight(u, on_p, on_d, blocked) - xg, load.x_min, load.x_max)
        w = creep_weight(ue, on_p, on_d, blocked)
    # the load through the wire (WireLoad): segment j holds y = x - s w in [y_lo, y_hi), force
    # fg = wf[j] + ks (y - y_lo); outside the table it is a StrokeError
    fg = ks = 0.0
    if coupled:
        load.check_range(ue)
        wire = WireLoad(load, kw)
        wy, wk = wire.y.tolist(), wire.slope.tolist()
        wf = load.force.tolist()
        j = wire.segment(x - s * w)
        y_lo, y_hi, ks = wy[j], wy[j + 1], wk[j]
    substeps = range(n_sub)
    while True:
        command = yield (x, v, i, temp, xg, ue, s, u_coil)
        for _ in substeps:
            r = resistance_of(temp, r0, alpha)
            # coil current and terminal voltage (exact for the substep)
            i1, u_coil = drive_kernel(command, i, v, r, d_h, d_w, d_ind, d_emf, d_rail)
            # coil temperature (exact for the substep's mean power)
            temp = heat(temp, step_power(i, i1, r), rt, dec_t)
            kf = kf_of(x, ka, kb, kc)
            k_o = k_guide - dkf_of(x, ka, kb) * i1  # tangent stiffness of guide and motor
            if coupled:
                shift = s * w
                y0 = x - shift
                if not y_lo <= y0 < y_hi:  # the creep shift or the last step's end moved the segment
                    j = wire.segment(y0)
                    y_lo, y_hi, ks = wy[j], wy[j + 1], wk[j]
                fg = wf[j] + ks * (y0 - y_lo)
            # stage: trapezoidal step, the load's segment as the tangent (linear within a segment)
            f0 = net_force(x, v, kf * i, fg, k_guide, x_rest, damp, f_grav)
            f_mid = f0 + 0.5 * kf * (i1 - i)  # the net force with the new current's half step
            k_t = k_o + ks
            dv = (h * f_mid - 0.5 * k_t * h * h * v) / (m_t + 0.5 * damp * h + 0.25 * k_t * h * h)
            d = h * (v + 0.5 * dv)
            i = i1
            if coupled:
                y1 = y0 + d
                if y_lo <= y1 < y_hi:
                    fg = fg + ks * d
                else:
                    # the step leaves the segment: the load's work is the discrete gradient (module notes)
                    p = 2.0 * (m_t + 0.5 * damp * h + 0.25 * k_o * h * h) / h
                    q = p * h * v + h * (f_mid + fg) - 0.5 * k_o * h * h * v
                    d, j, fg = step_across_segments(y0, d, fg, p, q, h, j, wy, wf, wk, load, kw)
                    dv = 2.0 * (d / h - v)
                    y_lo, y_hi, ks = wy[j], wy[j + 1], wk[j]
                # the slider behind the wire, exactly: x_g = x - F / k_w, u = x_g - s w
                xg = x + d - fg / kw
                ue = xg - shift
                if creep:
                    s = creep_step(s, xg, beta, dec_c)
                    w = creep_weight(ue, on_p, on_d, blocked)
            x += d
            v += dv


def integrate(commands: Sequence[float], drive: DriveStep, vcm: VcmParams, stage: StageParams,
              load: GripperLoad | None, imperfections: Imperfections, n_sub: int, h: float,
              x: float, xg: float, i: float, u_coil: float,
              progress: Callable[[int], None] | None = None, *, temp: float = 0.0,
              creep: float = 0.0) -> dict[str, np.ndarray]:
    """Run the fixed-step loop from a state at rest (module notes of :mod:`sensgrip.twin.simulate`).

    Parameters
    ----------
    commands : sequence of float
        Drive input per sample, held over the sample (zero-order hold): the current set-point [A]
        in current mode, the output voltage [V] in voltage mode; its length is the number of samples.
    drive : DriveStep
        Step of the drive mode (:func:`sensgrip.devices.amplifier.make_drive_step` with ``h``).
    vcm : VcmParams
        Motor.
    stage : StageParams
        Stage in the experiment's set-up (tilt, hung mass, rest position).
    load : GripperLoad or None
        Gripper load table; None for the bare stage.
    imperfections : Imperfections
        Supplies the creep parameters.
    n_sub : int
        Substeps per sample.
    h : float
        Substep [s].
    x, xg, i, u_coil : float
        Initial stage position [m], slider position [m], coil current [A] and terminal voltage
        [V]; the stage is at rest.
    progress : callable or None
        Called with the number of samples completed since the last call.
    temp : float
        Coil temperature rise the run starts with [K] (0: cold coil).
    creep : float
        Creep offset the run starts with [m] (0: rested hinges; the slider position ``xg`` must
        be the static equilibrium's with this offset).

    Returns
    -------
    dict
        One float64 array per name of :data:`STATE_NAMES`, sample k holding the state at ``t_k``.
    """
    n = len(commands)
    cmd_list = commands.tolist() if isinstance(commands, np.ndarray) else list(commands)
    step = sample_stepper(drive, vcm, stage, load, imperfections, n_sub, h, x, xg, i, u_coil, temp, creep)
    state = next(step)
    send = step.send
    # samples go to C double arrays: their item assignment is cheaper than a numpy array's, and
    # numpy views them without a copy at the end
    out = {name: array("d", bytes(8 * n)) for name in STATE_NAMES}
    out_x, out_v, out_i, out_t = out["x"], out["v"], out["i"], out["temp"]
    out_xg, out_u, out_s, out_uc = out["xg"], out["u"], out["s"], out["u_coil"]
    done = 0
    for k in range(n):
        out_x[k], out_v[k], out_i[k], out_t[k], out_xg[k], out_u[k], out_s[k], out_uc[k] = state
        if k == n - 1:
            break
        state = send(cmd_list[k])
        done += 1
        if progress is not None and done >= PROGRESS_EVERY:
            progress(done)
            done = 0
    if progress is not None:
        progress(done + 1)  # the last sample
    return {name: np.frombuffer(values, dtype=float) for name, values in out.items()}
