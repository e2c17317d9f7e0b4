"""The lock: the load's kink crossed without energy entering through the integration.

When the distal phalanges lock on the disk the drive stiffness jumps ~70x (425 -> 31,000 N/m on
the symmetric twin's 92 mm disk).  The loop's stage step takes the load's mean force over the
step (its discrete gradient, :func:`sensgrip.twin.integrate.step_across_segments`), so the
mechanical energy balance closes to round-off whatever the step: the tests pin that balance
on an undamped stage, the decay of the lock's ring with the guide's damping, and a result
that does not change with the substep (benchmarks/twin_lock_ringdown.py measures the figures
over 20 seeds).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import Any

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.commands import CommandProfile
from sensgrip.devices.vcm import VcmParams
from sensgrip.errors import InputError, StrokeError
from sensgrip.experiments import Grasp
from sensgrip.design.loader import load_design
from sensgrip.mechanics.contact import Disk
from sensgrip.twin.gripper_load import GripperLoad, WireLoad, tabulate_gripper_load
from sensgrip.twin.integrate import step_across_segments
from sensgrip.units import MM

simulate_module = importlib.import_module("sensgrip.twin.simulate")


def _symmetric(**fields: Any) -> TwinBackend:
    """The default twin with both fingers printed alike (finger_onset_spread 0), and ``fields``."""
    config = TwinBackend().config
    imp = dataclasses.replace(config.imperfections, finger_onset_spread=0.0, **fields.pop("imperfections", {}))
    return TwinBackend.from_config(dataclasses.replace(config, imperfections=imp, **fields))


def _run(backend: TwinBackend, profile: Any, seed: int) -> tuple[Any, tuple, dict]:
    seen: dict[str, Any] = {}
    original = simulate_module.integrate

    def spy(*args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
        seen["args"], seen["state"] = args, original(*args, **kwargs)
        return seen["state"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(simulate_module, "integrate", spy)
        log = backend.execute(profile, seed=seed)
    return log, seen["args"], seen["state"]


def test_wire_load_is_the_table_behind_a_series_spring() -> None:
    """x = u + F(u) / k_w at every grid point; the series slope; the work is the force's integral
    (the trapezoid on a grid 150x finer than the table: exact on the linear pieces)."""
    load = tabulate_gripper_load(load_design("nylon"), Disk(92 * MM, stiffness=3e4), x_min=4 * MM, x_max=7 * MM,
                                 step=20e-6)
    kw = 1.914e6
    wire = WireLoad(load, kw)
    np.testing.assert_allclose(wire.y, load.x + load.force / kw, rtol=0, atol=1e-18)
    j = int(np.argmax(load.slope))
    assert wire.slope[j] == pytest.approx(1.0 / (1.0 / load.slope[j] + 1.0 / kw), rel=1e-12)
    y0, y1 = float(wire.y[3]) + 1e-6, float(wire.y[-4]) - 3e-6
    fine = np.linspace(y0, y1, 200_001)
    f = wire.force(fine)
    assert f[0] == wire.force(y0) and f[-1] == wire.force(y1)  # vectorised = scalar
    # the trapezoid on a grid much finer than the table: exact on its linear pieces, off by
    # (max slope jump) x (fine step)^2 at each kink (~3e4 N/m x (15 nm)^2 ~ 1e-11 J in all)
    assert wire.work(y0, y1) == pytest.approx(float(np.trapezoid(f, fine)), abs=1e-9)
    assert wire.work(y1, y0) == -wire.work(y0, y1)
    with pytest.raises(StrokeError, match=r"outside the tabulated load"):
        wire.force(float(wire.y[-1]) + 1e-3)


def test_wire_load_refuses_what_has_no_unique_slider_position() -> None:
    """A segment falling faster than the wire is stiff would give two slider positions for one stage
    position; a wire without stiffness none."""
    x = np.linspace(0.0, 1e-3, 11)
    force = np.where(x < 0.5e-3, 0.0, -3e6 * (x - 0.5e-3))  # -3e6 N/m: steeper than the 1.9e6 N/m wire
    load = GripperLoad(x=x, force=force, stiffness=np.gradient(force, x), pose=np.zeros(11, dtype=np.int64),
                       contact_force=np.zeros((11, 2, 2)), design_name="snap", disk=None,
                       onset_proximal=math.inf, onset_distal=math.inf)
    with pytest.raises(InputError, match=r"WireLoad: a segment of the table falls faster \(-3e\+06 N/m\) than the "
                                         r"wire is stiff \(1\.914e\+06 N/m\)"):
        WireLoad(load, 1.914e6)
    with pytest.raises(InputError, match=r"WireLoad: wire_stiffness must be a positive finite number \[N/m\], got 0"):
        WireLoad(load, 0.0)
    with pytest.raises(InputError, match=r"WireLoad: load must be a GripperLoad, got ndarray"):
        WireLoad(x, 1.914e6)


def test_a_step_across_segments_balances_the_load_work() -> None:
    """The kernel's displacement solves p d + h W(d)/d = q on a kinked load (0 -> 3e4 N/m), from either
    side and across many segments: the residual is round-off of the largest term (1e-12 relative)."""
    kw = 1.914e6
    x = np.linspace(0.0, 1e-3, 101)  # 10 um grid
    force = np.where(x < 0.5e-3, 400.0 * x, 400.0 * 0.5e-3 + 3e4 * (x - 0.5e-3))
    load = GripperLoad(x=x, force=force, stiffness=np.gradient(force, x), pose=np.zeros(101, dtype=np.int64),
                       contact_force=np.zeros((101, 2, 2)), design_name="kink", disk=None,
                       onset_proximal=math.inf, onset_distal=math.inf)
    wire = WireLoad(load, kw)
    wy, wf, wk = wire.y.tolist(), load.force.tolist(), wire.slope.tolist()
    h, m = 1e-3, 0.173
    p = 2.0 * m / h
    for y0, v in ((0.45e-3, 0.05), (0.52e-3, -0.05), (0.2e-3, 0.4), (0.8e-3, -0.4)):
        j = wire.segment(y0)
        f0 = wire.force(y0)
        q = p * h * v  # no other force: the stage coasts into (or out of) the kink
        d_trial = (q - h * f0) / (p + 0.5 * h * wk[j])
        d, jj, f1 = step_across_segments(y0, d_trial, f0, p, q, h, j, wy, wf, wk, load, kw)
        assert jj == wire.segment(y0 + d) and jj != j  # the step did leave its segment
        assert f1 == pytest.approx(wire.force(y0 + d), rel=1e-12, abs=1e-12)
        residual = p * d + h * wire.work(y0, y0 + d) / d - q
        assert abs(residual) < 1e-12 * abs(q)


def test_energy_balance_closes_through_the_lock_on_an_undamped_stage() -> None:
    """Undamped guide, constant force constant, no creep, symmetric fingers on 92 mm: a ramp into the
    lock (1.0 -> 1.45 A in 2 s, held 1 s) rings on the lock for ever, and
    E = m v^2/2 + K (x - x0)^2/2 + W_load(x) equals the motor's work sum K_f (i_k + i_k+1)/2 dx at
    every sample to 1e-9 of the energy exchanged (round-off of ~3000 steps is ~1e-13 of it).  The
    linearised trapezoid that carried the start segment's tangent across the kink missed it by
    7e-5 (0.3 uJ) on this ramp, an error at every crossing; over a grasp's locked phase it fed the
    lock's chatter (0.2 mJ on seed 13 of the grasp)."""
    vcm = dataclasses.replace(VcmParams(), kf_a=0.0, kf_b=0.0)
    base = TwinBackend().config
    backend = _symmetric(vcm=vcm, stage=dataclasses.replace(base.stage, damping_ratio=0.0),
                         imperfections={"creep_fraction": 0.0})
    rate = 1000.0
    t = np.arange(3001) / rate
    profile = CommandProfile("ramp", "current", rate, 1.0 + 0.45 * np.minimum(t / 2.0, 1.0), gripper_coupled=True,
                             disk_diameter=92 * MM)
    log, args, st = _run(backend, profile, seed=13)
    stage, load = args[3], args[4]
    assert log.metadata["twin"]["substeps_per_sample"] == 1  # a sample is a loop step
    x, v, i = st["x"], st["v"], st["i"]
    distal = log.ground_truth("true_f_distal_n") > 0.0
    assert distal[-1] and not distal[0]  # the ramp locks the fingers
    wire = WireLoad(load, stage.wire_stiffness)
    y = x - st["s"]  # no creep: the shift is the (zero) start offset
    w_load = np.concatenate([[0.0], np.cumsum([wire.work(float(a), float(b)) for a, b in zip(y[:-1], y[1:])])])
    energy = 0.5 * stage.total_mass * v ** 2 + 0.5 * stage.stiffness * (x - stage.rest_position) ** 2 + w_load
    w_motor = np.concatenate([[0.0], np.cumsum(vcm.kf_c * 0.5 * (i[1:] + i[:-1]) * np.diff(x))])
    scale = float(np.max(np.abs(w_motor)))
    assert scale > 1e-3  # millijoules pass through the lock
    np.testing.assert_allclose(energy - energy[0], w_motor, rtol=0, atol=1e-9 * scale)


def test_the_lock_rings_down_with_the_guide_damping_and_the_substep_does_not_matter() -> None:
    """Symmetric twin, 92 mm, seed 13 (the lead's case: the old loop chattered +-0.1 mm on this lock
    for seconds, at ~18 mm/s): after the lock the stage follows the quasi-static path, whose speed
    is <= K_f di/dt / k_lock = 5 N/A x 0.27 A/s / 31,600 N/m = 0.04 mm/s, plus the lock's ring,
    ~2 um x 430 rad/s = 0.9 mm/s at the lock decaying with 2 m / c = 0.56 s: 0.03 mm/s two seconds
    on.  So |v| < 0.2 mm/s from 2 s after the lock to 0.3 s before the release.

    The run with five times the substeps (max_omega_h 0.1) follows the same path: within 1 um (one
    encoder count) outside the lock's first second, within 6 um inside it, where the stage, arriving
    at ~0.8 mm/s, bounces on the lock a few times before the quasi-static press holds it and the
    trapezoid's O(h^2) phase error at omega h = 0.43 shows (measured 4.4 um; 1.4 um at omega h 0.25,
    0.3 um at 0.1 against 0.02: second order)."""
    profile = Grasp(diameter=92 * MM, periods=0.4).profile()  # the first lock of the 1.5-period grasp
    (log, _, st), (_, _, fine) = (_run(_symmetric(**fields), profile, seed=13) for fields in ({}, {"max_omega_h": 0.1}))
    t = log.time
    distal = np.flatnonzero(log.ground_truth("true_f_distal_n") > 0.0)
    lock, release = t[distal[0]], t[distal[-1]]
    assert release - lock > 3.0  # a lock held for seconds
    late = (t > lock + 2.0) & (t < release - 0.3)
    assert float(np.max(np.abs(st["v"][late]))) < 0.2e-3
    apart = np.abs(st["x"] - fine["x"])
    first = (t >= lock) & (t < lock + 1.0)
    assert float(np.max(apart[first])) < 6e-6
    assert float(np.max(apart[~first])) < 1e-6
