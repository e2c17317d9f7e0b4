"""Contact levels per design (sensgrip.estimation.levels) and the grasp report's stop reason."""

from __future__ import annotations

import json
import math

import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.cli.main import main
from sensgrip.design import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.pose import CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD
from sensgrip.experiments import Calibration, run
from sensgrip.io import read_log
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor, MonitorConfig
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.estimation.levels import FREE_MARGIN, TOUCH_MARGIN, ContactLevels, design_contact_levels
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM


@pytest.fixture(scope="module")
def steel_levels() -> ContactLevels:
    return design_contact_levels(GripperModel(load_design("steel")))


def test_nylon_keeps_the_thesis_levels():
    """The rule is proportional to the free stiffness relative to the nylon gripper: exactly 400 N/m and 2 kN/m."""
    levels = design_contact_levels(GripperModel(load_design("nylon")))
    assert levels.rule == "proportional"
    assert levels.pair == (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD)  # scale 1.0 by construction, bit for bit


def test_steel_level_lies_between_its_free_and_touch_stiffness(steel_levels):
    """Steel's free gripper is above 400 N/m (the reported bug); its level clears it and stays below the first touch."""
    assert steel_levels.free_stiffness > CONTACT_THRESHOLD  # the cause of the bug: 400 N/m is never crossed from below
    assert steel_levels.rule == "proportional"
    assert FREE_MARGIN * steel_levels.free_stiffness <= steel_levels.half <= steel_levels.touch_stiffness / TOUCH_MARGIN
    assert steel_levels.full == pytest.approx(FULL_CONTACT_THRESHOLD * steel_levels.scale, rel=1e-12)


def test_levels_are_validated(calibration):
    with pytest.raises(InputError, match=r"levels must rise from half to full contact"):
        MonitorConfig(calibration, levels=(2000.0, 400.0))
    with pytest.raises(InputError, match=r"levels must be a \(half, full\) pair"):
        MonitorConfig(calibration, levels=400.0)
    with pytest.raises(InputError, match=r"levels\[0\]"):
        MonitorConfig(calibration, levels=(-1.0, 400.0))
    with pytest.raises(InputError, match=r"model must be a GripperModel"):
        design_contact_levels("steel")


def test_grasp_monitor_config_takes_the_design_levels(calibration, steel_levels):
    config = grasp_monitor_config(calibration, GripperModel(load_design("steel")))
    assert config.levels == steel_levels.pair
    assert grasp_monitor_config(calibration).levels == (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD)  # no design: thesis


@pytest.fixture(scope="module")
def steel_run():
    """The reported case: steel, 92 mm, 2 N, seed 0, calibrated on the same rig."""
    backend = TwinBackend(design="steel")
    calibration = calibrate_log(run(Calibration(), backend, seed=0))
    settings = GraspSettings(force=2.0, timeout=10.0)
    gripper = GripperModel(backend.config.design)
    plant = StepTwin(backend.config, 92.0 * MM, seed=0, initial_current=settings.open_current)
    report = run_grasp(plant, Monitor(grasp_monitor_config(calibration, gripper)), settings)
    return report, plant.log(), calibration, gripper, backend, settings


def test_steel_grasp_detects_the_first_touch(steel_run):
    """The steel 92 mm disk is detected near the twin's first touch (t = 3.125 s, X = 2.006 mm) and held at 2 N."""
    report, log, *_ = steel_run
    assert report.detected and report.force_reached and report.stop_reason == "done"
    touched = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    j = int(touched.argmax())
    # the breakpoint refinement's onset is ~6 ms / ~14 um after the touch on nylon (benchmarks/
    # grasp_controller.py); 50 um is ten encoder counts, far below the 0.5 mm a wrong onset is off
    assert abs(report.onset_x - log.ground_truth("true_x_act_m")[j]) < 50e-6
    assert abs(report.diameter - 92.0 * MM) < 0.5 * MM  # disk tolerance + model, as for nylon
    assert abs(report.force - 2.0) < 0.08  # the thesis's 2 % FS


def test_steel_at_the_thesis_level_stalls_at_the_limit_releases_and_says_why(steel_run):
    """At the fixed 400 N/m the steel grasp never detects (the bug); the report says the current limit stopped it.
    The grasp gives up stall_time (2 s) after the command reached the limit and releases, where it used to
    wait at the limit for the 20 s timeout."""
    _, _, calibration, gripper, backend, settings = steel_run
    plant = StepTwin(backend.config, 92.0 * MM, seed=0, initial_current=settings.open_current)
    config = grasp_monitor_config(calibration, gripper, levels=(CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD))
    report = run_grasp(plant, Monitor(config), settings)
    assert not report.detected and not report.timed_out  # released, not timed out
    assert report.force is None and report.last_force is not None and math.isfinite(report.last_force)
    assert report.stop_reason == "current_limit"
    assert report.current_limit_t is not None and report.current_limit_t < settings.timeout
    # ended within the stall time, the release ramp (1.4 + 0.5 A at 1 A/s) and a settle of the stage
    assert report.samples / settings.rate_hz < report.current_limit_t + settings.stall_time + 2.0 + 0.5
    assert any(f"released after {settings.stall_time:g} s at the 1.4 A limit" in n for n in report.notes)
    data = report.to_dict()
    assert data["stop_reason"] == "current_limit" and data["current_limit_x_m"] > 0.0


def test_report_refuses_an_unknown_stop_reason(steel_run):
    import dataclasses
    with pytest.raises(InputError, match=r"stop_reason must be one of"):
        dataclasses.replace(steel_run[0], stop_reason="tired")


def test_cli_report_never_prints_nan_and_names_the_stop(tmp_path, capsys):
    """82 mm on nylon (a 0.17 N touch at the end of the stroke, the current at its limit): no NaN, a reason."""
    out = tmp_path / "g82.npz"
    # exit 3: no object confirmed (sensgrip.cli.online_cmd.EXIT_NO_OBJECT; it exited 0 before, user F12)
    assert main(["grasp", "--twin", "--diameter-mm", "82", "--force-n", "2", "--log", str(out)]) == 3
    text = capsys.readouterr().out
    assert "nan" not in text.lower()
    assert "not regulated: no contact confirmed (last estimate" in text
    # the limit held the slider: released after stall_time, not left there until the timeout
    assert "STOPPED: current limit, released" in text and "the command stood there since t =" in text
    assert "after the release at the current limit" in text  # the last F^ is the open rest's, and says so
    # ended at the limit's t (6.15 s) + stall_time (2 s) + the release ramp (1.9 A at 1 A/s), not at 20 s
    assert 9000 < read_log(out).n_samples < 11000


def test_cli_json_names_the_stop(capsys):
    assert main(["grasp", "--twin", "--design", "steel", "--diameter-mm", "92", "--force-n", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["detected"] and report["stop_reason"] == "done" and report["notes"] == []


def test_detector_levels_are_validated_and_used(grasp_log_92, calibration):
    """detect_contact_onsets(levels=...): the thesis's pair by default; a level above the free gripper and the
    touch finds no half contact on the nylon 92 mm grasp (the steel bug in reverse), a bad pair is refused."""
    from sensgrip.estimation.force import estimate_actuator_force
    from sensgrip.estimation.pose import Path, Pose, detect_contact_onsets

    log = grasp_log_92
    t, x = log.time, log.channel("x_act_m")
    f = estimate_actuator_force(calibration.params, log.channel("i_vcm_a"), x)
    default = detect_contact_onsets(t, f, x, method="threshold")
    same = detect_contact_onsets(t, f, x, method="threshold", levels=(CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD))
    assert default.onsets == same.onsets and default.onset(Pose.HALF_CONTACT, Path.CLAMPING) is not None
    # 5 kN/m is above the nylon gripper's half-contact stiffness (<= 1.1 kN/m on 86-94 mm) and below 20 kN/m
    high = detect_contact_onsets(t, f, x, method="threshold", levels=(5.0e3, 2.0e4))
    half = high.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert half is None or half.x > default.onset(Pose.HALF_CONTACT, Path.CLAMPING).x + 0.3e-3
    with pytest.raises(InputError, match=r"detect_contact_onsets: levels must rise"):
        detect_contact_onsets(t, f, x, method="threshold", levels=(400.0, 400.0))
    with pytest.raises(InputError, match=r"levels\[1\]"):
        detect_contact_onsets(t, f, x, method="threshold", levels=(400.0, math.nan))
