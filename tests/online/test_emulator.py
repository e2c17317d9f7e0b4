"""The Robotiq emulator on the twin, ticked by the test (no server, no wall clock): the register
scenario of a grasp, and every fault that must leave the twin safe (current off)."""

from __future__ import annotations

import logging

import pytest

from sensgrip.errors import InputError, StrokeError
from sensgrip.online import Monitor
from sensgrip.online.emulator import EmulatorSettings, RobotiqEmulator, SafeStop
from sensgrip.online.robotiq import EXTRAS, Fault, Obj, RobotiqRequest, RobotiqScale

from .conftest import true_touch_mean, wrong_lag_size_model

X = {name: off for off, name, _, _ in EXTRAS}
#: the thesis's force accuracy, 2 % of its 4 N full scale (III.B) [N]
FORCE_ACCURACY = 0.08


@pytest.fixture
def rig(make_rig):
    return make_rig()


def test_grasp_92mm_through_the_registers(rig):
    """Activate, close on the 92 mm disk: gOBJ = 2, diameter and force in the extras; open: gOBJ = 3 at 0."""
    assert rig.status()["act"] == 0 and rig.emu.command == 0.0  # current off before activation
    rig.activate()
    assert rig.status()["gpo"] <= 1  # position 0 is the open rest found by the activation
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    st = rig.status()
    assert st["obj"] == Obj.MOVING and st["gpr"] == 255  # acknowledged in the same write
    assert rig.run(5.0, until=lambda s: s["obj"] != Obj.MOVING)
    st = rig.status()
    assert st["obj"] == Obj.CONTACT_CLOSING
    assert 20 < st["gpo"] < 255  # stopped on the object, short of the end
    rig.run(3.0)  # regulate to the target and hold
    d, d_sigma = rig.extra("diameter_10um", 1e-5), rig.extra("diameter_sigma_um", 1e-6)
    true_d = rig.plant.disk.diameter
    # the monitor's 1-sigma; 3 sigma covers 99.7 % of a Gaussian estimate
    assert abs(d - true_d) < 3 * d_sigma, (d, d_sigma, true_d)
    target = RobotiqScale(stroke=10e-3).force_of(128)
    assert rig.extra("force_target_mn", 1e-3) == pytest.approx(target, abs=1e-3)  # one count of 1 mN
    assert abs(rig.extra("force_mn", 1e-3) - target) < FORCE_ACCURACY
    flags = int(rig.emu.extras[X["flags"]])
    assert flags & 1 and flags & 8  # in contact, diameter valid
    assert not flags & 128  # the design's model, no size model: never read beyond a calibration
    assert rig.extra("f_proximal_mn", 1e-3) > 0.0
    rig.write(act=1, gto=1, position=0, speed=255, force=128)
    assert rig.status()["obj"] == Obj.MOVING
    assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING)
    st = rig.status()
    assert st["obj"] == Obj.AT_POSITION
    assert st["gpo"] <= 2  # back at the open rest within 2 counts (78 um: the printed hinges' creep)
    assert not rig.emu.monitor.in_contact


def test_close_empty_to_a_position_reports_at_position(make_rig):
    """No object: rPR = 100 is reached, gOBJ = 3, the position within 3 counts (the ramp's lag)."""
    rig = make_rig(diameter_mm=None)
    rig.activate()
    rig.write(act=1, gto=1, position=100, speed=128, force=50)
    assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING)
    rig.run(0.5)
    st = rig.status()
    assert st["obj"] == Obj.AT_POSITION and abs(st["gpo"] - 100) <= 3, st


def _assert_safe(rig, flt: int, code: int) -> None:
    st = rig.status()
    assert (st["act"], st["sta"], st["flt"]) == (0, 0, flt)
    assert rig.extra("sensgrip_fault") == code
    rig.run(0.5)  # 5 A/s from at most 1.4 A: off within 0.28 s
    assert rig.emu.command == 0.0 and rig.emu.mode == "off"


def _grip(rig) -> None:
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] == Obj.CONTACT_CLOSING)


def test_bad_write_mid_grasp_is_refused_logged_and_stops_safe(rig, caplog):
    _grip(rig)
    with caplog.at_level(logging.ERROR, logger="sensgrip.online.emulator"):
        with pytest.raises(InputError, match=r"register 1000 = 0x0940 sets reserved bits"):
            rig.emu.write(1000, [0x0940, 255, 0xFFFF])
    assert "gripper stopped safe: rejected write of [2368, 255, 65535] at register 1000" in caplog.text
    _assert_safe(rig, Fault.INTERNAL, SafeStop.BAD_WRITE)
    # a go-to without the reset does nothing; reset + activate clears the fault
    rig.write(act=1, gto=1, position=255)
    rig.run(0.1)
    assert rig.emu.mode == "off"
    rig.activate()
    assert rig.status()["flt"] == 0 and rig.extra("sensgrip_fault") == 0


def test_client_lost_mid_grasp_stops_safe_but_not_when_idle(rig, caplog):
    rig.activate()
    with caplog.at_level(logging.INFO, logger="sensgrip.online.emulator"):
        rig.emu.client_lost("client went away")
    assert rig.emu.mode == "at_position" and "nothing to stop" in caplog.text
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] == Obj.CONTACT_CLOSING)
    rig.emu.client_lost("client went away")
    _assert_safe(rig, Fault.NO_COMMUNICATION, SafeStop.CLIENT_LOST)


def test_watchdog_stops_a_motion_without_requests(make_rig):
    rig = make_rig(watchdog=1.0)
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    for _ in range(1200):  # 1.2 s of wall clock without a request, during the closing
        rig.emu.tick()
        rig.clock.now += 1e-3
    _assert_safe(rig, Fault.NO_COMMUNICATION, SafeStop.WATCHDOG)


def test_goto_without_activation_is_the_manuals_fault_07(rig):
    rig.write(gto=1, position=255)
    rig.run(0.01)
    st = rig.status()
    assert (st["flt"], st["act"]) == (Fault.NOT_ACTIVATED, 0) and rig.emu.command == 0.0
    rig.activate()
    assert rig.status()["flt"] == 0


def test_a_safe_stop_waits_for_the_reset(rig):
    """After a safe stop with rACT still 1, a go-to does nothing and the fault stays until the reset."""
    rig.activate()
    rig.emu.stop_safe(SafeStop.CLIENT_LOST, "test")
    rig.write(act=1, gto=1, position=255)
    rig.run(0.1)
    assert rig.emu.mode == "off" and rig.status()["flt"] == Fault.NO_COMMUNICATION
    rig.write()
    rig.run(0.01)
    assert rig.status()["flt"] == 0


def test_automatic_release_opens_and_needs_a_reset(rig):
    _grip(rig)
    rig.write(act=1, gto=1, atr=1, position=255, speed=255, force=128)
    rig.run(0.01)
    assert rig.status()["flt"] == Fault.RELEASE_IN_PROGRESS
    assert rig.run(5.0, until=lambda s: s["flt"] == Fault.RELEASE_COMPLETED)
    assert rig.emu.mode == "off"


class FailingPlant:
    """A plant whose slider leaves the stroke at the third sample."""

    def __init__(self) -> None:
        self.k = 0

    def step(self, command: float):
        from sensgrip.twin.stepper import StepSample

        self.k += 1
        if self.k > 2:
            raise StrokeError("slider beyond the tabulated stroke (test)")
        return StepSample(t=(self.k - 1) * 1e-3, current=command, position=0.0)


def test_plant_error_halts_and_stops_safe(make_rig, caplog):
    rig = make_rig(plant=FailingPlant())
    with caplog.at_level(logging.ERROR, logger="sensgrip.online.emulator"):
        rig.run(0.01)
    assert rig.emu.halted and rig.emu.samples == 2
    assert "the plant failed at t = 0.001 s: slider beyond the tabulated stroke (test)" in caplog.text
    assert rig.extra("sensgrip_fault") == SafeStop.PLANT_ERROR


def test_settings_are_validated():
    with pytest.raises(InputError, match=r"EmulatorSettings: open_current must be a finite number >= -1.4 and <= 0"):
        EmulatorSettings(RobotiqScale(stroke=10e-3), open_current=0.5)
    with pytest.raises(InputError, match=r"RobotiqEmulator: plant must have a step\(command\) method"):
        RobotiqEmulator(object(), None, None)


def test_watchdog_is_off_by_default(rig):
    """A Robotiq client may stay silent while it holds: no safe stop without a watchdog."""
    _grip(rig)
    for _ in range(2000):
        rig.emu.tick()
        rig.clock.now += 1e-3
    assert rig.emu.mode == "gripping"


def test_an_internal_error_stops_safe_once_and_ramps_the_current_off(rig, caplog, monkeypatch):
    _grip(rig)

    def broken(*args, **kwargs):
        raise ValueError("a bug in the monitor (test)")

    monkeypatch.setattr(Monitor, "update", broken)  # the class: a Monitor has slots
    with caplog.at_level(logging.ERROR, logger="sensgrip.online.emulator"):
        rig.run(0.5)
    assert caplog.text.count("the emulator failed at t =") == 1  # logged once, not every sample
    assert "ValueError: a bug in the monitor (test)" in caplog.text
    assert rig.emu.command == 0.0 and rig.extra("sensgrip_fault") == SafeStop.INTERNAL


def test_a_reset_written_before_leaving_is_not_a_fault(rig):
    """The commander resets and disconnects within one sample: the reset wins, no safe stop."""
    _grip(rig)
    rig.write()
    rig.emu.client_lost("client went away")
    rig.run(0.5)
    assert rig.emu.mode == "off" and rig.status()["flt"] == 0 and rig.extra("sensgrip_fault") == 0
    assert rig.emu.command == 0.0


def test_a_new_force_while_gripping_regulates_to_it_without_letting_go(rig):
    """rFR changed during a grip: the write acknowledges (gOBJ 0), then gOBJ 2 again and F^ at the new target."""
    _grip(rig)
    rig.run(2.0)
    rig.write(act=1, gto=1, position=255, speed=255, force=200)
    assert rig.status()["obj"] == Obj.MOVING
    rig.run(0.01)
    assert rig.status()["obj"] == Obj.CONTACT_CLOSING and rig.emu.mode == "gripping"
    rig.run(3.0)
    target = RobotiqScale(stroke=10e-3).force_of(200)
    assert abs(rig.extra("force_mn", 1e-3) - target) < FORCE_ACCURACY
    assert rig.emu.monitor.in_contact


def test_repeated_grasps_are_each_detected(rig):
    """Three grasps with 3 s holds at 2.3 N: the printed hinges creep the open rest up (~0.08 mm
    a grasp on the twin), yet each closing stops on the disk (the monitor restarts at each opening)."""
    rig.activate()
    for _ in range(3):
        rig.write(act=1, gto=1, position=255, speed=255, force=200)
        assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING)
        assert rig.status()["obj"] == Obj.CONTACT_CLOSING
        rig.run(3.0)
        rig.write(act=1, gto=1, position=0, speed=255, force=200)
        assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING)
        assert rig.status()["obj"] == Obj.AT_POSITION


@pytest.mark.parametrize("how", ["safe stop", "reset"])
def test_going_off_from_the_open_rest_raises_no_slip(rig, caplog, how):
    """The current ramps off at 5 A/s from the open rest and the stage rings at 0 A (~3 mm of travel):
    no contact there, so no slip (a monitor fed through the ramp confirmed a contact in the ring and then
    warned of a slip every 50 ms, 27 times, at the steady 0 A).  While off the status and the extras still
    follow the slider: gPO, X and F^ (its 1-sigma) from the encoder, the contact estimates not available."""
    rig.activate()
    rig.run(1.0)
    x_rest = rig.extra("position_um", 1e-6)
    with caplog.at_level(logging.WARNING, logger="sensgrip.online.emulator"):
        if how == "safe stop":
            rig.emu.stop_safe(SafeStop.BAD_WRITE, "test")
        else:
            rig.write()
        rig.run(4.0)
    assert "slip" not in caplog.text
    assert rig.emu.mode == "off" and rig.emu.command == 0.0
    flags = int(rig.emu.extras[X["flags"]])
    assert flags == 0, bin(flags)  # not in contact, pose none, no diameter, no sensor fault, no slip
    assert not rig.emu.monitor.in_contact
    x_off = rig.extra("position_um", 1e-6)
    assert x_off > x_rest + 1e-3  # the slider went to its 0 A rest, > 1 mm closed from -0.5 A's, and X says so
    assert rig.status()["gpo"] > 25  # gPO follows it (1 mm is 25.5 counts of the 10 mm stroke)
    assert abs(x_off - rig.plant.log().channel("x_act_m")[-1]) <= 1e-6  # the encoder's last reading, to 1 count
    assert rig.extra("force_mn") is not None and rig.extra("force_sigma_mn") is not None
    for name in ("stiffness_10n_per_m", "diameter_10um", "onset_um", "f_proximal_mn"):
        assert rig.extra(name) is None, name
    rig.activate()  # a new session: the next grasp is detected as before
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING)
    assert rig.status()["obj"] == Obj.CONTACT_CLOSING


class CreepingPlant:
    """The twin, whose slider reading creeps by ``travel`` within ``duration`` from ``t_start``: the
    object sliding in the fingers during a hold (the twin's disk cannot slip itself)."""

    def __init__(self, twin, t_start: float, travel: float = 0.1e-3, duration: float = 0.02) -> None:
        self.twin, self.t_start, self.travel, self.duration = twin, t_start, travel, duration

    def step(self, command: float):
        from dataclasses import replace

        s = self.twin.step(command)
        u = min(max((s.t - self.t_start) / self.duration, 0.0), 1.0)
        return replace(s, position=s.position + u * self.travel)

    def log(self):
        return self.twin.log()


def test_a_slip_during_a_grasp_is_flagged(make_rig, caplog):
    """Holding the 92 mm disk at a held current (rGTO = 0 after the grip: the command stays), the slider
    creeps 0.1 mm in 20 ms: a slip warning and the extras' slip bit (bit 6); none before it, during the
    closing, the force regulation or the held current."""
    from sensgrip.design.loader import load_design
    from sensgrip.twin.simulate import TwinConfig
    from sensgrip.twin.stepper import StepTwin
    from sensgrip.units import MM

    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=0.0)
    plant = CreepingPlant(twin, t_start=float("inf"))
    rig = make_rig(plant=plant)
    with caplog.at_level(logging.WARNING, logger="sensgrip.online.emulator"):
        _grip(rig)
        rig.run(2.0)  # F^ regulated to the target
        rig.write(act=1, gto=0, position=255, speed=255, force=128)  # stop: the current is held from here
        rig.run(1.0)  # the monitor's settle_samples (0.2 s) and more
        assert rig.emu.mode == "stopped" and rig.emu.monitor.in_contact
        assert "slip" not in caplog.text and not int(rig.emu.extras[X["flags"]]) & 64
        plant.t_start = rig.emu.t + 0.01
        rig.run(0.5)
    assert "monitor: slip at t =" in caplog.text
    assert int(rig.emu.extras[X["flags"]]) & 64  # bit 6: a slip during the present grasp


def test_an_onset_refined_later_replaces_the_published_one(rig, monkeypatch):
    """The monitor may locate the half-contact onset again once the branch holds enough contact
    (ONSET_REFINED, sensgrip.online.monitor): the extras then publish that onset, and its diameter is
    solved again, as the grasp controller's report does; the emulator kept the first onset.  In the
    emulator's own grasps the force regulation stops the slider before a later refinement can be
    made, so the event is injected here, 1.5 s after the confirmation (after the controller's contact
    check has let gOBJ = 2 publish the first onset), 30 um further on."""
    import dataclasses

    from sensgrip.online.events import EventKind
    from sensgrip.online.monitor import Monitor

    original = Monitor.update
    injected: dict[str, object] = {}

    def update(self, t, current, position, force_target=None):
        events = original(self, t, current, position, force_target)
        for e in events:
            if e.kind == EventKind.HALF_CONTACT:
                injected["at"] = self.samples + 1500
                injected["event"] = dataclasses.replace(e, kind=EventKind.ONSET_REFINED, x=e.x + 30e-6)
        if injected.get("at") == self.samples:
            return (*events, injected["event"])
        return events

    rig.activate()
    monkeypatch.setattr(Monitor, "update", update)
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] != Obj.MOVING)
    first = rig.extra("onset_um", 1e-6)
    rig.run(3.0)
    # the published onset moved to the refined one, to the register's 1 um count
    assert rig.extra("onset_um", 1e-6) == pytest.approx(first + 30e-6, abs=1.5e-6)


def test_reset_and_activation_show_in_the_status_before_the_next_sample(rig):
    """The status a client reads right after a write, the loop not having run a sample since.

    The manual (2F-85, 4.4 "Robot input registers"): gACT is the echo of rACT and gGTO of rGTO;
    gSTA = 0 is the reset state, 1 "activation in progress" (its Modbus example, 4.7 step 2, reads
    0x11 - gACT = 1, gSTA = 1 - right after the activation request).  The emulator had applied a
    write only at the next sample, so a read just after the reset still showed the last session's
    gSTA = 3: pyrobotiqgripper's activate() took the gripper as active, skipped its wait for the
    activation, and its close() then read gSTA = 0 or 1 and raised "not activated" (1 run in 12
    of test_modbus_rate at the default request rate)."""
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] == Obj.CONTACT_CLOSING)
    rig.write()  # reset, no sample run after it
    st = rig.status()
    assert (st["act"], st["gto"], st["sta"], st["obj"], st["flt"]) == (0, 0, 0, Obj.MOVING, Fault.NONE), st
    rig.write(act=1, gto=1)  # activate, no sample run after it either
    st = rig.status()
    assert (st["act"], st["gto"], st["sta"], st["flt"]) == (1, 1, 1, Fault.NONE), st
    rig.run(0.001)  # one sample: the loop applies both, in order, and agrees with what was shown
    st = rig.status()
    assert (rig.emu.mode, st["act"], st["gto"], st["sta"]) == ("activating", 1, 1, 1), st
    assert rig.run(5.0, until=lambda s: s["sta"] == 3 and s["obj"] == Obj.AT_POSITION)
    assert rig.status()["act"] == 1


def test_a_reset_with_go_to_shows_the_missing_activation_at_once(rig):
    """rACT = 0 with rGTO = 1 reads gFLT 0x07 ("the activation bit must be set prior to the action")
    right after the write, as after the next sample."""
    rig.activate()
    rig.write(gto=1)
    st = rig.status()
    assert (st["act"], st["sta"], st["flt"]) == (0, 0, Fault.NOT_ACTIVATED), st
    rig.run(0.01)
    st = rig.status()
    assert (st["act"], st["sta"], st["flt"]) == (0, 0, Fault.NOT_ACTIVATED), st


def test_a_stop_shows_ggto_0_before_the_next_sample(rig):
    """rGTO = 0 while gripping: gGTO, the echo of rGTO (manual 4.4), reads 0 in the same transaction
    (pyrobotiqgripper's stop() reads the status back with the write, function 23, and its isStarted()
    trusts gGTO then), gOBJ and the grip unchanged; the next sample holds the current (stopped)."""
    _grip(rig)
    before = rig.status()
    rig.write(act=1, gto=0, position=255, speed=255, force=128)
    st = rig.status()
    assert (st["act"], st["gto"], st["sta"], st["obj"]) == (1, 0, 3, Obj.CONTACT_CLOSING), st
    command = rig.emu.command
    rig.run(0.001)
    st = rig.status()
    assert (rig.emu.mode, st["gto"], st["obj"]) == ("stopped", 0, before["obj"]), st
    rig.run(0.1)
    assert rig.emu.command == command  # stopped: the command is held


def test_contact_forces_marked_not_valid_are_not_published(rig, monkeypatch):
    """Monitor.contact_forces marks an estimate not valid (valid False: the model puts the leading finger past a
    lock no onset confirmed); the extras must then say "not available", not publish its numbers as the grip."""
    from sensgrip.online.monitor import Monitor

    original = Monitor.contact_forces

    def not_valid(self):
        cf = original(self)
        return None if cf is None else {**cf, "valid": False, "why": "injected"}

    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] != Obj.MOVING)
    rig.run(3.0)
    assert rig.extra("f_proximal_mn", 1e-3) > 0.0  # a valid estimate is published (the 92 mm grasp's)
    monkeypatch.setattr(Monitor, "contact_forces", not_valid)
    rig.write(act=1, gto=1, position=255, speed=255, force=160)  # a new force: the forces are solved again
    rig.run(3.0)
    assert rig.extra("f_proximal_mn", 1e-3) is None and rig.extra("f_distal_mn", 1e-3) is None
    assert int(rig.emu.extras[X["flags"]]) & 1  # still in contact: only the forces are withheld


def test_a_size_model_read_beyond_its_calibration_sets_bit_7_and_warns(make_rig, caplog):
    """A size model whose calibration onsets (-3 to -2 mm) all lie far below the 92 mm touch (~2 mm): the
    diameter is valid (bit 3) and read beyond its calibration (bit 7), and the log says by how much; the
    default rig (the design's model) never sets bit 7 (test_grasp_92mm_through_the_registers)."""
    import numpy as np

    from sensgrip.estimation.size import fit_size_model

    x1 = np.array([-3.0, -2.75, -2.5, -2.25, -2.0]) * 1e-3
    model = fit_size_model(x1, 0.0955 - 2.0 * x1 + np.array([1, -1, 0, 1, -1]) * 1e-6)
    rig = make_rig(monitor_options={"size_model": model})
    rig.activate()
    with caplog.at_level(logging.WARNING, logger="sensgrip.online.emulator"):
        rig.write(act=1, gto=1, position=255, speed=255, force=128)
        assert rig.run(5.0, until=lambda s: s["obj"] != Obj.MOVING)
        rig.run(1.0)
    assert rig.status()["obj"] == Obj.CONTACT_CLOSING
    flags = int(rig.emu.extras[X["flags"]])
    assert flags & 8 and flags & 128, flags
    # one warning per diameter solved (the threshold's onset, then the breakpoint detector's, each extrapolates)
    assert caplog.text.count("beyond its calibration disks") >= 1, caplog.text


def test_a_finger_mean_size_models_diameter_register_reads_both_touches_in_the_hold(make_rig):
    """A size line on both fingers' touches whose calibration lagged 0.5 mm (the twin's fingers lag ~0.8 mm at
    92 mm): at the touch the register holds the lag line's diameter, ~0.3 mm large; during the hold, solved
    again with the contact forces, the second touch is read and the register moves to the both-touch
    reading, the line at the mean of the two true touches within 0.06 mm (twice the 0.03 mm the monitor's
    mean is held to in test_monitor.py, through the line's slope 2) and one 10 um count."""
    model = wrong_lag_size_model(0.5e-3)
    rig = make_rig(monitor_options={"size_model": model})
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] != Obj.MOVING)
    at_touch = rig.extra("diameter_10um", 1e-5)
    rig.run(3.0)  # regulate to the target and hold: the contact forces, and with them the diameter, solved again
    held = rig.extra("diameter_10um", 1e-5)
    want = float(model.predict(true_touch_mean(rig.plant.log())))
    assert abs(held - want) <= 0.06e-3 + 1e-5, (held, want)
    assert at_touch - want > 0.15e-3, (at_touch, want)  # the lag line's reading: the 0.5 mm lag, too short
