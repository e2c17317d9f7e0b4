"""The twin one sample at a time equals the batch loop; the grasp controller holds its force."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.commands import CommandProfile
from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.online import Monitor, MonitorConfig
from sensgrip.online.controller import GraspSettings, run_grasp
from sensgrip.twin.simulate import TwinConfig, simulate
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: the thesis's force accuracy, 2 % of the 4 N full scale (III.B, +-0.08 N)
FORCE_ACCURACY = 0.08


def test_stepper_states_equal_the_batch_loop():
    """The same current commands sent one by one give the batch run's true states bit for bit (both drive
    the one per-sample generator of twin.integrate), on a 92 mm disk through the contact."""
    config = TwinConfig(load_design("nylon"))
    n = 4000
    command = -0.5 + 1.5 * np.arange(n) / n
    profile = CommandProfile(name="ramp", mode="current", rate_hz=1000.0, command=command, gripper_coupled=True,
                             disk_diameter=92.0 * MM)
    batch = simulate(profile, config, seed=3)
    twin = StepTwin(config, 92.0 * MM, seed=3, initial_current=float(command[0]))
    for c in command.tolist():
        twin.step(c)
    stepped = twin.log()
    for name in ("true_x_act_m", "true_i_vcm_a", "true_x_slider_m", "true_f_act_n", "true_creep_m"):
        np.testing.assert_array_equal(stepped.ground_truth(name), batch.ground_truth(name), err_msg=name)
    assert np.any(stepped.ground_truth("true_pose") > 0)  # the ramp reaches the contact


def test_stepper_refuses_bad_commands():
    twin = StepTwin(TwinConfig(load_design("nylon")), None, seed=1)
    with pytest.raises(InputError, match="command must be a finite current"):
        twin.step(float("nan"))
    with pytest.raises(InputError, match="a log needs at least 2 samples"):
        twin.log()


def test_controller_holds_the_target_force(closed_loop_92):
    """92 mm, 2 N: contact detected, the twin's true actuator force at the end of the hold within the thesis's
    2 % FS of the target, no overshoot beyond it, released (lift-off seen) before the timeout."""
    report, log = closed_loop_92.report, closed_loop_92.log
    assert report.detected and report.force_reached and not report.timed_out
    assert report.diameter == pytest.approx(92.0 * MM, abs=0.5 * MM)  # disk tolerance + model: well inside 0.5 mm
    assert report.lift_off_t is not None and report.lift_off_t > report.target_t
    f_true = log.ground_truth("true_f_act_n")
    t = log.time
    hold = (t >= report.target_t + 0.5) & (t <= report.target_t + 1.0)
    assert np.all(np.abs(f_true[hold] - report.force_target) <= FORCE_ACCURACY)
    after = t >= report.confirm_t
    assert float(np.max(f_true[after])) <= report.force_target + FORCE_ACCURACY
    assert report.contact_forces is not None and report.contact_forces["proximal"] > 0.0
    assert report.to_dict()["force_target_n"] == 2.0


def test_controller_settings_are_validated(calibration):
    with pytest.raises(InputError, match="force"):
        GraspSettings(force=-1.0)
    with pytest.raises(InputError, match="open_current"):
        GraspSettings(force=2.0, open_current=-2.0)
    with pytest.raises(InputError, match="plant must have a step"):
        run_grasp(object(), Monitor(MonitorConfig(calibration)), GraspSettings(force=2.0))


def test_stepper_without_history_reads_the_same_and_keeps_nothing():
    """history=False (a long-running server) changes no reading; only log() is refused."""
    config = TwinConfig(load_design("nylon"))
    a = StepTwin(config, 92.0 * MM, seed=5, initial_current=-0.5)
    b = StepTwin(config, 92.0 * MM, seed=5, initial_current=-0.5, history=False)
    for k in range(300):
        cmd = -0.5 + 0.004 * k
        assert a.step(cmd) == b.step(cmd)  # bit for bit: the history is bookkeeping only
    assert b.samples == 300
    with pytest.raises(InputError, match=r"StepTwin.log: this plant was built with history=False"):
        b.log()
