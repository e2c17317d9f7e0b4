"""The monitor's onsets: refined by the breakpoint detector once the branch allows it (or it says why
not), and the threshold's equal to the offline analysis's with a calibration that holds stage dynamics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import dynamics_from_chirp
from sensgrip.estimation.pose import Path, Pose
from sensgrip.experiments import Chirp, Grasp, run
from sensgrip.online import EventKind, Monitor, MonitorConfig
from sensgrip.units import MM

from .conftest import feed


def _inputs(log):
    return log.time, log.channel("i_vcm_a"), log.channel("x_act_m")


def _kinds(events, kind):
    return [e for e in events if e.kind == kind]


@pytest.fixture(scope="module")
def calibration_dyn(calibration, twin_backend):
    """The conftest calibration with the stage dynamics identified on the same rig's chirp (seed 3): a
    calibration as `sensgrip calibrate --frf` writes it (inertia, damping and the 1 ms current delay)."""
    dyn = dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), calibration.params.k)
    assert dyn.delay > 0.5e-3  # the premise: the logged current leads the position by about a sample
    return dataclasses.replace(calibration, dynamics=dyn)


def test_an_experiment_2_onset_is_refined_once_the_branch_allows_it(grasp_log_92, calibration, gripper):
    """Experiment 2, 92 mm: at the threshold's confirmation the branch reaches only 0.15 mm past the onset,
    short of the interval of contact the breakpoint fit needs, so the event is the threshold's and says the
    refinement is pending; an interval further on the branch (samples seen so far only) the onset is
    located again: an ONSET_REFINED event, the onset's method 'breakpoint', the offline breakpoint onset
    within two of its sigma plus one 1 um count (the windows differ), before the threshold's, and the
    diameter read from it."""
    offline = analyze(grasp_log_92, calibration, method="breakpoint").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    monitor = Monitor(MonitorConfig(calibration, gripper=gripper, starts_open=False))
    events = feed(monitor, *_inputs(grasp_log_92))
    (half,) = _kinds(events, EventKind.HALF_CONTACT)
    assert "refinement is pending" in half.detail and "threshold" in half.detail
    (refined,) = _kinds(events, EventKind.ONSET_REFINED)
    assert half.value < refined.value  # decided later, on more samples ...
    assert refined.index <= refined.value  # ... never on samples after the deciding one
    assert refined.x < half.x
    (onset,) = [o for o in monitor.onsets if o.pose == Pose.HALF_CONTACT]
    assert onset.method == "breakpoint" and onset.x == refined.x and onset.index == refined.index
    assert abs(onset.x - offline.x) <= 2.0 * offline.uncertainty + 1e-6
    assert monitor.diameter().onset_x == pytest.approx(onset.x, abs=1e-15)  # the cache was cleared
    assert not _kinds(events, EventKind.REFINE_SKIPPED)


def test_a_refinement_that_cannot_be_made_is_an_event_that_says_why(grasp_log_92, calibration):
    """The same approach reversed a few samples after the threshold's confirmation (the slider retraces
    its path): the branch ends before the breakpoint fit has its interval of contact, so a REFINE_SKIPPED
    event says so and the onset stays the threshold's, its method saying which detector located it."""
    t, i, x = _inputs(grasp_log_92)
    (half,) = _kinds(feed(Monitor(MonitorConfig(calibration, starts_open=False)), t, i, x), EventKind.HALF_CONTACT)
    cut = int(half.value) + 5
    back = np.arange(cut - 1, cut - 2001, -1)  # the approach retraced, 2 s
    dt = float(t[1] - t[0])
    tt = np.r_[t[:cut], t[cut - 1] + dt * np.arange(1, back.size + 1)]
    monitor = Monitor(MonitorConfig(calibration, starts_open=False))
    events = feed(monitor, tt, np.r_[i[:cut], i[back]], np.r_[x[:cut], x[back]])
    assert not _kinds(events, EventKind.ONSET_REFINED)
    (skipped,) = _kinds(events, EventKind.REFINE_SKIPPED)
    assert "clamping branch ended" in skipped.detail and "stays the threshold's" in skipped.detail
    assert skipped.x == half.x and skipped.index == half.index
    assert [e.kind for e in events if e.kind != EventKind.TURN][:3] == [EventKind.HALF_CONTACT,
                                                                          EventKind.REFINE_SKIPPED,
                                                                          EventKind.LIFT_OFF]


@pytest.fixture(scope="module")
def grasp_log_92_seed2(twin_backend):
    """Experiment 2 on 92 mm, 1.5 periods, seed 2: a log on which eq 19's quasi-static force put the
    threshold's half-contact onset 23 samples before the offline one (benchmarks/monitor_vs_offline.py)."""
    return run(Grasp(diameter=92.0 * MM, periods=1.5), twin_backend, seed=2)


@pytest.mark.parametrize("which", ["seed3", "seed2"])
def test_with_stage_dynamics_the_threshold_onsets_are_offline_s_within_one_sample(
        which, grasp_log_92, grasp_log_92_seed2, calibration_dyn):
    """``refine=False`` with a calibration that holds the stage dynamics: offline, analyze's force removes the
    inertia and damping and pairs each position with the current 1 ms earlier; the monitor's detector reads
    that force on its window (estimate_force_with_uncertainty with the samples' times), so its half- and
    full-contact onsets are analyze(method='threshold')'s within one sample.  (With the quasi-static force
    the half contact's came out 23 samples early on seed 2, and 8 late on the walkthrough's log.)"""
    log = grasp_log_92 if which == "seed3" else grasp_log_92_seed2
    offline = analyze(log, calibration_dyn, method="threshold").pose
    monitor = Monitor(MonitorConfig(calibration_dyn, starts_open=False, refine=False))
    events = feed(monitor, *_inputs(log))
    for pose, kind in ((Pose.HALF_CONTACT, EventKind.HALF_CONTACT), (Pose.FULL_CONTACT, EventKind.FULL_CONTACT)):
        ref = offline.onset(pose, Path.CLAMPING)
        got = _kinds(events, kind)
        if ref is None:
            assert not got
            continue
        (e,) = got
        assert abs(e.index - ref.index) <= 1, (pose, e.index, ref.index)  # the README's contract: one sample
        assert e.x == pytest.approx(ref.x, abs=1.0e-6)  # one encoder count
    assert offline.onset(Pose.HALF_CONTACT, Path.CLAMPING) is not None


def test_the_grasp_report_takes_a_refinement_made_after_the_confirmation(calibration, gripper):
    """The controller on the twin, 92 mm, seed 2, calibrated on its own Experiment 1: the threshold confirms
    before the branch holds an interval of contact, the onset is refined during the force ramp; the report's
    onset and diameter are the refined ones (the monitor's), its confirmation time the threshold's."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.design import load_design
    from sensgrip.estimation.calibration_file import calibrate_log
    from sensgrip.experiments import Calibration
    from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
    from sensgrip.twin.simulate import TwinConfig
    from sensgrip.twin.stepper import StepTwin

    cal = calibrate_log(run(Calibration(), TwinBackend(), seed=2))
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=2, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(cal, gripper))
    report = run_grasp(twin, monitor, GraspSettings(force=2.0))
    half = _kinds(monitor.events, EventKind.HALF_CONTACT)[0]
    (refined,) = _kinds(monitor.events, EventKind.ONSET_REFINED)
    assert report.detected and refined.x < half.x  # the premise: refined later, to an earlier X
    assert report.onset_x == refined.x and report.onset_t == refined.t
    assert report.confirm_t == pytest.approx(twin.log().time[int(half.value)], abs=1e-12)
    from sensgrip.estimation.size import diameter_from_model

    want = diameter_from_model(refined.x, refined.uncertainty, gripper)  # the model's inverse at the refined onset
    assert report.diameter == pytest.approx(want.diameter, abs=1e-9)  # the solver's tolerance


def test_a_time_gap_in_the_window_keeps_the_stage_dynamics(grasp_log_92, calibration_dyn):
    """Ten samples dropped on the approach 0.3 mm before the onset: the derivative filter of the stage dynamics
    reads each uniform block between gaps on its own, as offline (sensgrip.estimation.clock), so the detector
    keeps the force on the load and finds the clean log's onset; the dropped samples are still reported.
    (Before the log clock, a gap fell back to eq 19's quasi-static force over the window.)"""
    t, i, x = (np.asarray(v) for v in _inputs(grasp_log_92))
    (half,) = _kinds(feed(Monitor(MonitorConfig(calibration_dyn, starts_open=False, refine=False)), t, i, x),
                     EventKind.HALF_CONTACT)
    at = int(np.argmax((np.arange(t.size) > 15000) & (x >= half.x - 0.3e-3)))
    keep = np.ones(t.size, bool)
    keep[at:at + 10] = False
    events = feed(Monitor(MonitorConfig(calibration_dyn, starts_open=False, refine=False)), t[keep], i[keep], x[keep])
    assert _kinds(events, EventKind.DROPPED_SAMPLES)
    (gapped,) = _kinds(events, EventKind.HALF_CONTACT)
    assert "quasi-static" not in gapped.detail and "quasi-static" not in half.detail
    # the same onset: the gap lies 0.3 mm before it, outside the detector's window of its kink
    assert gapped.x == pytest.approx(half.x, abs=1e-6)


def test_an_onset_no_kink_confirms_is_widened_over_the_window_searched(gripper):
    """The twin's 85 mm disk on a 2 N grasp (rig 1, seed 2): the first finger's kink is weak and the level's
    crossing came with the second finger's touch, ~1 mm after the first; the breakpoint detector found no
    kink and the report read the diameter 2.4 mm small at 16 sigma (user walkthrough: 82.90 +- 0.15 mm).
    Once an attempt that reads an interval of contact past the crossing finds no kink, the touch may lie
    anywhere in the CONFIRM_REACH searched before it: the onset's 1-sigma becomes half that window (the
    crossing kept), and the report's diameter is solved again with it."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.design import load_design
    from sensgrip.estimation.calibration_file import calibrate_log
    from sensgrip.experiments import Calibration
    from sensgrip.online.confirmation import CONFIRM_REACH
    from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
    from sensgrip.twin.simulate import TwinConfig
    from sensgrip.twin.stepper import StepTwin

    cal = calibrate_log(run(Calibration(), TwinBackend(), seed=1))
    twin = StepTwin(TwinConfig(load_design("nylon")), 85.0 * MM, seed=2, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(cal, gripper))
    report = run_grasp(twin, monitor, GraspSettings(force=2.0))
    (skipped,) = _kinds(monitor.events, EventKind.REFINE_SKIPPED)
    assert "widened" in skipped.detail and skipped.uncertainty == pytest.approx(0.5 * CONFIRM_REACH)
    eff = twin.log().ground_truth_metadata()["disk"]["effective_diameter_m"]
    assert report.diameter_sigma > 0.5e-3  # the diameter carries it (~0.95 mm at 85 mm)
    # within 3 sigma (2.5 here), where it was 16: the crossing lagged the touch by a little more than the
    # window, so 2 sigma does not hold on every rig (86 mm, seed 2: 3.2; python benchmarks/grasp_small_disks.py)
    assert abs(report.diameter - eff) <= 3.0 * report.diameter_sigma


def test_a_fast_closing_s_onset_is_located_as_offline(calibration_dyn, twin_backend):
    """Experiment 2 at 1 rad/s (~5 mm/s at the touch), 92 mm, seed 3: the detector locates a fast closing's
    touch over 0.1 s of travel either side (pose module notes, "Fast closings"), so the monitor refines it
    only once the branch holds that much past the touch and two attempts agree, and never onto a kink more
    than CONFIRM_REACH before the threshold's onset.  Before (f1d31f7) the monitor's onset was a kink of the
    free path its partial branch showed at the threshold's confirmation, -0.075 mm, for offline's 2.178 mm
    (2.25 mm off: a diameter far too large); now it is offline's (2.143 mm), within one 1 um count."""
    from sensgrip.online.confirmation import CONFIRM_REACH

    log = run(Grasp(diameter=92.0 * MM, periods=1.5, angular_frequency=1.0), twin_backend, seed=3)
    offline = analyze(log, calibration_dyn, method="breakpoint").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    monitor = Monitor(MonitorConfig(calibration_dyn, starts_open=False))
    events = feed(monitor, *_inputs(log))
    (half,) = _kinds(events, EventKind.HALF_CONTACT)
    (refined,) = _kinds(events, EventKind.ONSET_REFINED)
    assert half.x - CONFIRM_REACH <= refined.x <= half.x
    (onset,) = [o for o in monitor.onsets if o.pose == Pose.HALF_CONTACT]
    assert onset.method == "breakpoint"
    assert abs(onset.x - offline.x) <= 1e-6  # one count of the 1 um encoder: the windows' grids may differ by it
