"""Slip: the twin's object gives way (StepTwin.give_way), and the monitor flags it in both holds.

The contract (sensgrip.online.monitor module notes, "Slip"): in contact, with the hold's command
unchanged - the force target of a regulated hold, the current of an open-loop one - a travel of X
beyond the hold's own drift is a SLIP; a clean hold, whose slider creeps, raises none.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.online import EventKind, Monitor, MonitorConfig
from sensgrip.online.controller import GraspController, GraspSettings, Phase, grasp_monitor_config, run_grasp
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

from .conftest import X

#: the give-way of the tests: the disk's diameter shrinks by 0.1 mm (crushed, still against the palm)
GIVE_WAY = 0.1 * MM
#: a 0.1 mm give-way is flagged within this [s]: benchmarks/slip_detection.py's worst latency is
#: 44 ms over 20 seeds, both designs, 88-95 mm disks at 3 and 30 kN/m (regulated hold; median 14 ms)
LATENCY = 0.06


def _smaller(disk, step: float):
    centre = None if disk.center is None else (disk.center[0] - 0.5 * step, disk.center[1])
    return dataclasses.replace(disk, diameter=disk.diameter - step, center=centre, law=None)


def _regulated_hold(calibration, gripper, give_way_after: float | None, hold_s: float = 2.5):
    """Close on the 92 mm disk (seed 3), hold 2 N regulated for ``hold_s``; the disk gives way
    ``give_way_after`` s into the hold (None: a clean hold).  Fed as run_grasp feeds the monitor."""
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(calibration, gripper))
    ctl = GraspController(monitor, GraspSettings(force=2.0), hold=True)
    command, t_hold, t_gw = ctl.command, None, None
    events, travel = [], []
    for _ in range(20000):
        s = twin.step(command)
        new = monitor.update(s.t, s.current, s.position, force_target=ctl.force_target)
        events += [(s.t, e) for e in new]
        command = ctl.next_command(s.t, new)
        if t_hold is None and ctl.phase == Phase.HOLD:
            t_hold = s.t
        if t_hold is None:
            continue
        travel.append(monitor.hold_travel)
        if give_way_after is not None and t_gw is None and s.t >= t_hold + give_way_after:
            t_gw = twin.time
            twin.give_way(t_gw, _smaller(twin.disk, GIVE_WAY))
        if s.t >= t_hold + hold_s:
            break
    return {"events": events, "t_hold": t_hold, "t_gw": t_gw, "travel": np.array(travel), "monitor": monitor}


@pytest.fixture(scope="module")
def clean_hold(calibration, gripper):
    return _regulated_hold(calibration, gripper, None)


@pytest.fixture(scope="module")
def slipping_hold(calibration, gripper):
    return _regulated_hold(calibration, gripper, 1.5)


def _slips(run):
    return [(t, e) for t, e in run["events"] if e.kind == EventKind.SLIP]


def test_a_clean_regulated_hold_raises_no_slip(clean_hold):
    """2.5 s at 2 N regulated: the current moves (the controller follows the creeping hinges) and the
    slider creeps, yet no SLIP; the slip test's statistic stays under half the threshold (the benchmark's
    worst clean hold: 6.5 um of the 15 um)."""
    assert clean_hold["t_hold"] is not None
    assert not _slips(clean_hold)
    cfg = clean_hold["monitor"].config
    watched = clean_hold["travel"][np.isfinite(clean_hold["travel"])]
    assert watched.size > 1500  # the test ran over most of the hold (after settle_samples + slip_window)
    assert float(np.max(np.abs(watched))) < 0.5 * cfg.slip_travel


def test_a_give_way_under_regulation_is_one_slip(slipping_hold, clean_hold):
    """The disk gives way by 0.1 mm 1.5 s into the regulated hold: one SLIP within LATENCY, the slider moving
    on (closing); nothing before it, where the run is the clean one event for event."""
    t_gw = slipping_hold["t_gw"]
    slips = _slips(slipping_hold)
    assert len(slips) == 1  # one slip, one event (the regulated slider's tail is the same slip)
    t, e = slips[0]
    assert t_gw <= t <= t_gw + LATENCY
    assert e.value > slipping_hold["monitor"].config.slip_travel  # closing: the fingers follow the object
    assert "unchanged force target of 2 N" in e.detail
    before = [(tt, ee) for tt, ee in slipping_hold["events"] if tt < t_gw]
    assert before == [(tt, ee) for tt, ee in clean_hold["events"] if tt < t_gw]


def test_the_grasp_report_says_slip(calibration, gripper):
    """run_grasp on a twin whose disk gives way during the hold: the report's slips and JSON ``slip``;
    stop_reason stays "done" (a slip does not end the grasp)."""
    class GivingWay:
        def __init__(self, twin, monitor):
            self.twin, self.monitor, self.t_contact = twin, monitor, None

        def step(self, command):
            s = self.twin.step(command)
            if self.t_contact is None and self.monitor.in_contact:
                self.t_contact = s.t
                # the 2 N reference is reached ~1.3 s after the confirmation on this rig; 2 s: in the hold
                self.twin.give_way(s.t + 2.0, _smaller(self.twin.disk, GIVE_WAY))
            return s

    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(calibration, gripper))
    report = run_grasp(GivingWay(twin, monitor), monitor, GraspSettings(force=2.0, hold_time=1.5))
    assert report.stop_reason == "done" and report.target_t < report.slips[0].t < report.target_t + 1.5
    d = report.to_dict()
    assert d["slip"] is True and d["slips"][0]["travel_m"] > 0.0


def test_the_clean_grasp_report_has_no_slip(closed_loop_92):
    assert closed_loop_92.report.slips == ()
    assert closed_loop_92.report.to_dict()["slip"] is False


def test_a_changing_force_target_is_no_hold(closed_loop_92, calibration):
    """Replaying the closed-loop grasp with a 0.1 mm creep of the slider in 20 ms during the hold: a SLIP
    when the replay's force target is the unchanged 2 N; none when the target moves by twice the
    ``steady_force`` band every sample (a reference ramp, not a hold)."""
    log, report = closed_loop_92.log, closed_loop_92.report
    t, i, x = log.time, log.channel("i_vcm_a"), log.channel("x_act_m").copy()
    k0 = int(round((report.target_t + 0.6) * 1000.0))
    x[k0:] += np.minimum(np.arange(x.size - k0), 20) * 5.0e-6
    hold = (t >= report.target_t) & (t < report.target_t + 1.0)
    for moving, expect in ((0.0, True), (1.0, False)):
        monitor = Monitor(MonitorConfig(calibration))
        slips = []
        for k in range(t.size):
            target = 2.0 + moving * 2.0 * monitor.config.steady_force * (k % 2) if hold[k] else None
            slips += [e for e in monitor.update(float(t[k]), float(i[k]), float(x[k]), force_target=target)
                      if e.kind == EventKind.SLIP]
        assert bool(slips) == expect, moving
        if expect:
            assert k0 <= slips[0].index <= k0 + 60


def test_slip_settings_and_targets_are_validated(calibration):
    with pytest.raises(InputError, match=r"drift_samples \(400\) must be at most settle_samples \(200\)"):
        MonitorConfig(calibration, drift_samples=400)
    with pytest.raises(InputError, match="steady_force"):
        MonitorConfig(calibration, steady_force=0.0)
    monitor = Monitor(MonitorConfig(calibration))
    with pytest.raises(InputError, match="force_target must be a finite force"):
        monitor.update(0.0, 0.0, 0.0, force_target=math.nan)
    assert math.isnan(monitor.hold_travel)  # nothing watched before a contact


# -- the twin's object that gives way ------------------------------------------------------------------

def _held(twin, current: float, n: int) -> np.ndarray:
    for _ in range(n):
        twin.step(current)
    return twin.log().ground_truth("true_x_act_m")


def test_a_give_way_to_the_same_disk_changes_nothing():
    """give_way to the very disk the twin holds: the run continues on an equal table from the same state,
    so the true stage position stays that of the uninterrupted run within 1e-10 m: only the slider behind
    the wire is solved again (by bisection, where the loop carries the creep weight of the substep before:
    ~2e-11 m apart), a perturbation the lightly damped stage carries at ~1e-11 m."""
    config = TwinConfig(load_design("nylon"))
    a = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.6)
    b = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.6)
    b.give_way(0.2, b.disk)
    xa, xb = _held(a, 0.6, 600), _held(b, 0.6, 600)
    np.testing.assert_array_equal(xb[:200], xa[:200])
    np.testing.assert_allclose(xb, xa, rtol=0.0, atol=1e-10)
    assert b.log().ground_truth_metadata()["disk_changes"][0]["t_s"] == pytest.approx(0.2)


def test_a_smaller_disk_lets_the_fingers_close_at_a_held_current():
    """At a held 0.9 A on the 92 mm disk (half contact), the disk giving way by 0.1 mm: before it the run is
    the uninterrupted one bit for bit; after it the contact force drops at once (the object yielded under
    the fingers) and the slider closes further, by less than the first touch moved (the smaller disk's
    onset: the guide takes part of the force back as the slider closes)."""
    config = TwinConfig(load_design("nylon"))
    a = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.9)
    b = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.9)
    b.give_way(0.5, _smaller(b.disk, GIVE_WAY))
    xa, xb = _held(a, 0.9, 1500), _held(b, 0.9, 1500)
    np.testing.assert_array_equal(xb[:500], xa[:500])
    f = sum(b.log().ground_truth(n) for n in ("true_f_proximal_n", "true_f_proximal_l_n"))
    assert f[500] < f[499] - 0.01  # a step of the load: 27 mN of the 1.16 N on both proximal phalanges
    closed = float(np.mean(xb[1200:]) - np.mean(xa[1200:]))  # after most of the ringing
    shift = b.load.onset_proximal - a.load.onset_proximal  # 40 um on the 10 um table grid
    assert 0.25 * shift < closed < shift
    meta = b.log().ground_truth_metadata()
    assert meta["disk"]["effective_diameter_m"] == a.disk.diameter  # the disk as made; the change apart
    assert meta["disk_changes"][0]["effective_diameter_m"] == pytest.approx(a.disk.diameter - GIVE_WAY)


def test_give_way_refuses_what_it_cannot_do():
    config = TwinConfig(load_design("nylon"))
    with pytest.raises(InputError, match="no object that could give way"):
        StepTwin(config, None, seed=1).give_way(0.1, None)
    twin = StepTwin(config, 92.0 * MM, seed=1)
    twin.step(0.0)
    with pytest.raises(InputError, match="t"):
        twin.give_way(0.0, twin.disk)  # already past: the next sample is at 1 ms
    with pytest.raises(InputError, match="disk must be a Disk"):
        twin.give_way(0.1, 92.0 * MM)
    twin.give_way(0.1, twin.disk)
    with pytest.raises(InputError, match="already scheduled"):
        twin.give_way(0.2, twin.disk)


def test_the_emulator_flags_a_slip_in_a_regulated_grip(make_rig, caplog):
    """The emulator gripping the 92 mm disk (F^ regulated to the request's force, no stop): the disk gives
    way by 0.1 mm; the extras' slip bit (bit 6) rises, as the monitor's slip warning is logged; none before."""
    import logging

    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=0.0)
    rig = make_rig(plant=twin)
    with caplog.at_level(logging.WARNING, logger="sensgrip.online.emulator"):
        rig.activate()
        rig.write(act=1, gto=1, position=255, speed=255, force=128)
        rig.run(4.0)  # contact, the force ramp and the regulated hold
        assert rig.emu.mode == "gripping" and rig.emu.monitor.in_contact
        assert "slip" not in caplog.text and not int(rig.emu.extras[X["flags"]]) & 64
        twin.give_way(twin.time + 0.01, _smaller(twin.disk, GIVE_WAY))
        rig.run(0.3)
    assert "monitor: slip at t =" in caplog.text
    assert int(rig.emu.extras[X["flags"]]) & 64  # bit 6: a slip during the present grasp
