"""The streaming monitor agrees with the offline analysis, restores exactly, and reports faults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.force import estimate_actuator_force, estimate_force_with_uncertainty
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.size import diameter_from_model, fit_size_model
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness
from sensgrip.design import load_design
from sensgrip.online import EventKind, Monitor, MonitorConfig
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.online.monitor import SATURATION_CURRENT
from sensgrip.online.tables import SIGMA_GRID_REACH, SigmaTable

from .conftest import feed, true_touch_mean, wrong_lag_size_model


def _inputs(log):
    return log.time, log.channel("i_vcm_a"), log.channel("x_act_m")


def _kinds(events, kind):
    return [e for e in events if e.kind == kind]


def test_onsets_and_diameter_agree_with_offline_analyze(grasp_log_92, calibration, gripper):
    """Experiment 2, 92 mm, ``refine=False``: the clamping half-contact onset equals analyze(method='threshold')'s
    within one sample, and the stream's diameter from it agrees with offline's within the stream's stated 1 sigma.
    (Offline, the model's chain reads the breakpoint detector's onsets whatever the reported method, and locks on
    the full-contact onset: a more certain estimate than the stream's threshold proximal onset, so the stream's
    sigma is the one under test.)  (The log starts at the bias current part-way into contact, so the stream does
    not start open: starts_open=False, as offline.)"""
    offline = analyze(grasp_log_92, calibration, gripper, method="threshold")
    ref = offline.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert ref is not None
    monitor = Monitor(MonitorConfig(calibration, gripper=gripper, starts_open=False, refine=False))
    diameter = None
    found = []
    for a, b, c in zip(*(v.tolist() for v in _inputs(grasp_log_92)), strict=True):
        for e in monitor.update(a, b, c):
            if e.kind == EventKind.HALF_CONTACT:
                found.append(e)
                diameter = monitor.diameter()
    assert len(found) == 1
    onset = found[0]
    assert abs(onset.index - ref.index) <= 1  # the contract: same onset within one sample
    assert onset.x == pytest.approx(ref.x, abs=1.0e-6)  # one encoder count
    assert onset.value > onset.index  # confirmed after the onset: the detection latency is >= 0
    d_off = offline.diameter
    assert abs(diameter.diameter - d_off.diameter) <= diameter.uncertainty


def test_a_finger_mean_size_model_reads_the_first_touch_through_its_lag_line(grasp_log_92, calibration):
    """The monitor confirms the first finger's touch only: a size model on both fingers' touches must
    read it as first + half the calibration's lag (SizeModel.reading), not as the mean itself (which
    would put the diameter off by the lag's slope share, ~0.8 mm here)."""
    from sensgrip.estimation.size import diameter_from_regression, fit_size_model

    x1 = np.array([1.6, 1.8, 2.0, 2.2, 2.4]) * 1e-3
    lag = 0.8e-3 + np.array([20, -20, 10, -10, 0]) * 1e-6
    model = fit_size_model(x1, 0.0955 - 2.0 * (x1 + 0.5 * lag), np.full(5, 2e-6), predictor="finger_mean",
                           second_x=x1 + lag)
    monitor = Monitor(MonitorConfig(calibration, size_model=model, starts_open=False, refine=False))
    onset = None
    for a, b, c in zip(*(v.tolist() for v in _inputs(grasp_log_92)), strict=True):
        for e in monitor.update(a, b, c):
            if e.kind == EventKind.HALF_CONTACT and onset is None:
                onset = e
    assert onset is not None
    est = monitor.diameter()
    half = next(o for o in monitor.onsets if o.pose == Pose.HALF_CONTACT)
    x, _, from_lag = model.reading((half.x, half.uncertainty), None)
    assert from_lag and est.onset_x == pytest.approx(x, abs=1e-15)  # first + half the lag line
    want = diameter_from_regression(half.x, half.uncertainty, model)
    assert est.diameter == pytest.approx(want.diameter, abs=1e-12)  # the same arithmetic, round-off only
    assert abs(est.diameter - float(model.predict(half.x))) > 0.5e-3  # not read as the mean: 2 x 0.4 mm off


def test_the_monitors_size_model_diameter_says_when_it_extrapolates(grasp_log_92, calibration):
    """A size model calibrated on onsets all 1 mm below the grasp's touch: the monitor's diameter carries
    the distance beyond the calibration (DiameterEstimate.beyond_calibration), as analyze's note does
    offline; one calibrated around the touch carries none."""
    from sensgrip.estimation.size import fit_size_model

    distances = []
    for offsets in (np.array([-0.4, -0.2, 0.0, 0.2, 0.4]), np.array([-1.8, -1.6, -1.4, -1.2, -1.0])):
        monitor = Monitor(MonitorConfig(calibration, starts_open=False, refine=False))
        feed(monitor, *_inputs(grasp_log_92))
        half = next(o for o in monitor.onsets if o.pose == Pose.HALF_CONTACT)
        x1 = half.x + offsets * 1e-3
        model = fit_size_model(x1, 0.0955 - 2.0 * x1 + np.array([1, -1, 0, 1, -1]) * 1e-6)
        monitor = Monitor(MonitorConfig(calibration, size_model=model, starts_open=False, refine=False))
        feed(monitor, *_inputs(grasp_log_92))
        distances.append(monitor.diameter().beyond_calibration)
    assert distances[0] == 0.0
    assert distances[1] == pytest.approx(1.0e-3, abs=1e-12)  # the largest calibration onset is 1 mm below


def test_closed_loop_onset_is_located_by_the_breakpoint_detector(closed_loop_92, calibration, gripper):
    """Inside the controller the threshold triggers and the breakpoint detector locates (``refine``): the
    onset agrees with the offline breakpoint analysis of the run's log and lies at or before the offline
    threshold's; the diameter is the model's inverse at that onset."""
    log = closed_loop_92.log
    thr = analyze(log, calibration, gripper, method="threshold").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    bp = analyze(log, calibration, gripper, method="breakpoint").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    report = closed_loop_92.report
    assert report.detected and thr is not None and bp is not None
    assert report.onset_x <= thr.x
    # the monitor's window ends at the confirming sample, the offline fit sees the whole path: the
    # two breakpoint fits agree within two of the offline onset's stated sigma plus one 1 um encoder
    # count (not bit for bit: the windows, and so the fits' noise levels, differ)
    assert abs(report.onset_x - bp.x) <= 2.0 * bp.uncertainty + 1e-6
    # the twin's first proximal touch (either finger) on the approach: 30 um is the breakpoint
    # detector's worst onset error over the estimation benchmark's seeds
    touch = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    x_true = float(log.ground_truth("true_x_act_m")[int(np.argmax(touch))])
    assert abs(report.onset_x - x_true) <= 30e-6
    plain = diameter_from_model(report.onset_x, report.onset_sigma, gripper)
    assert report.diameter == pytest.approx(plain.diameter, abs=1e-9)
    # its 1-sigma carries the unmodelled relaxation (RELAXATION_SIGMA) besides the onset's and the zero's
    assert report.diameter_sigma > plain.uncertainty


def test_closed_loop_without_refine_is_the_threshold_detector(calibration, gripper):
    """``refine=False``: the monitor's onset inside the controller is the offline threshold analysis's, within
    one sample (on this run the threshold fires at the second finger's touch: the reason refine exists)."""
    config = dataclasses.replace(grasp_monitor_config(calibration, gripper), refine=False)
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    report = run_grasp(twin, Monitor(config), GraspSettings(force=2.0))
    ref = analyze(twin.log(), calibration, gripper, method="threshold").pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert report.detected and ref is not None
    assert abs(report.onset_t - ref.t) <= 1.0e-3 + 1e-12  # one sample at 1 kHz
    plain = diameter_from_model(ref.x, ref.uncertainty, gripper)
    assert abs(report.diameter - plain.diameter) <= report.diameter_sigma


def test_trailing_stiffness_is_eq21_of_drive_stiffness(calibration):
    """A uniform clamping ramp of 1 um steps: the trailing estimate at sample j is drive_stiffness's
    estimate of the centre sample whose far endpoint is j (same first-passage endpoints), to rounding."""
    n = 1500
    x = -1.0e-3 + 1.0e-6 * np.arange(n)
    current = 0.2 + 0.3 * np.sin(np.linspace(0.0, 3.0, n))
    monitor = Monitor(MonitorConfig(calibration))
    force = _monitor_force(monitor, calibration, current, x)
    trailing = np.full(n, np.nan)
    for j in range(n):
        monitor.update(j * 1e-3, float(current[j]), float(x[j]))
        trailing[j] = monitor.reading().stiffness
    res = drive_stiffness(force, x, 0.2e-3, direction=BranchDirection.CLAMPING)
    # the monitor's branch starts once X moved by the hysteresis; compare where both are defined
    ok = ~np.isnan(trailing[res.index_b])
    assert ok.sum() > 1000
    np.testing.assert_allclose(trailing[res.index_b][ok], res.k[ok], rtol=1e-9, atol=1e-6)  # rounding of the quotient


def test_sigma_table_follows_the_force_uncertainty(calibration):
    """Bilinear interpolation of the estimator's own band: within 1e-3 of it, or 1e-4 N where the band is
    smallest (the square root bends near I = 0, and a kriging band has a kink there: currents of opposite
    sign are uncorrelated; the grid is four times finer in I for it), inside the grid; the function itself outside."""
    table = SigmaTable(calibration, SATURATION_CURRENT, 129)
    rng = np.random.default_rng(7)
    i = rng.uniform(-1.4, 1.4, 200)
    x = rng.uniform(-0.9 * SIGMA_GRID_REACH, 0.9 * SIGMA_GRID_REACH, 200)
    exact = estimate_force_with_uncertainty(calibration, i, x).sigma
    approx = np.array([table(a, b) for a, b in zip(i.tolist(), x.tolist(), strict=True)])
    np.testing.assert_allclose(approx, exact, rtol=1e-3, atol=1e-4)  # 1e-4 N: 0.1 % of the 0.08 N band
    outside = estimate_force_with_uncertainty(calibration, [0.3], [2.0 * SIGMA_GRID_REACH]).sigma[0]
    assert table(0.3, 2.0 * SIGMA_GRID_REACH) == outside


def _monitor_force(monitor, calibration, current, position):
    """Eq 19 plus the calibration's gain correction, by the monitor's formula (module notes)."""
    p = calibration.params
    f = estimate_actuator_force(p, current, position)
    m = (np.array([monitor.gain_correction(float(c)) for c in np.ravel(current)]) if np.ndim(current)
         else monitor.gain_correction(current))
    return f + (f + p.k * (np.asarray(position) - p.x0) - p.offset) * m


def test_monitor_force_is_the_offline_estimate(calibration):
    """The monitor's F^ (eq 19 + tabulated gain correction) is the offline estimate to the table's
    interpolation error: 1e-5 N (module notes of sensgrip.estimation.gain_error: <= 6e-6 N)."""
    monitor = Monitor(MonitorConfig(calibration))
    rng = np.random.default_rng(11)
    i = rng.uniform(-1.4, 1.4, 300)
    x = rng.uniform(-10e-3, 10e-3, 300)
    offline = estimate_force_with_uncertainty(calibration, i, x).force
    np.testing.assert_allclose(_monitor_force(monitor, calibration, i, x), offline, rtol=0, atol=1e-5)
    assert calibration.gain_model == "kriging"  # the default calibration carries a correction to check


def _readings_equal(a, b) -> bool:
    return repr(a) == repr(b)  # NaN fields compare unequal in ==; their repr is the same


def test_snapshot_restore_gives_identical_output(grasp_log_92, calibration):
    """Snapshot half-way (before the searched clamping pass); the restored monitor's events and readings
    for the rest of the log are those of the original."""
    t, i, x = _inputs(grasp_log_92)
    cut = 12000
    config = MonitorConfig(calibration, starts_open=False)
    original = Monitor(config)
    feed(original, t[:cut], i[:cut], x[:cut])
    snap = original.snapshot()
    with pytest.raises(AttributeError):
        snap.scalars = {}  # frozen
    restored = Monitor.restore(config, snap)
    for a, b, c in zip(t[cut:].tolist(), i[cut:].tolist(), x[cut:].tolist(), strict=True):
        assert original.update(a, b, c) == restored.update(a, b, c)
        assert _readings_equal(original.reading(), restored.reading())
    assert list(original.events) == list(restored.events)
    assert any(e.kind == EventKind.HALF_CONTACT for e in restored.events)
    other = MonitorConfig(calibration, buffer_size=1024)
    with pytest.raises(InputError, match="buffer_size"):
        Monitor.restore(other, snap)


# -- faults ------------------------------------------------------------------------------------------

def _onset_index(events):
    return [e.index for e in events if e.kind in (EventKind.HALF_CONTACT, EventKind.FULL_CONTACT)]


@pytest.fixture(scope="module")
def clean_onset(grasp_log_92, calibration):
    events = feed(Monitor(MonitorConfig(calibration, starts_open=False)), *_inputs(grasp_log_92))
    (idx,) = _onset_index(events)
    return idx


@pytest.mark.parametrize("fault", ["gap", "glitch", "saturation", "stuck", "jump"])
def test_injected_faults_are_events_not_contacts(fault, grasp_log_92, calibration, clean_onset):
    """Faults injected on the searched clamping pass (X rising through the free gripper) are reported, and no
    contact is found earlier than the clean log's onset: a fault never becomes a contact."""
    t, i, x = (np.array(v) for v in _inputs(grasp_log_92))
    at = clean_onset - 2500  # on the free-closing part of the pass
    expected = {"gap": EventKind.DROPPED_SAMPLES, "glitch": EventKind.ENCODER_GLITCH,
                "saturation": EventKind.CURRENT_SATURATION, "stuck": EventKind.STUCK_ENCODER,
                "jump": EventKind.ENCODER_JUMP}[fault]
    if fault == "gap":
        keep = np.ones(t.size, bool)
        keep[at:at + 20] = False
        t, i, x = t[keep], i[keep], x[keep]
    elif fault == "glitch":
        x[at] += 2.0e-3
    elif fault == "saturation":
        i[at:at + 30] = SATURATION_CURRENT
    elif fault == "stuck":
        i[at:at + 400] += np.linspace(0.0, 0.3, 400)  # current moves, reading frozen
        x[at:at + 400] = x[at]
    else:
        x[at:] += 1.0e-3  # a lost-count jump that stays
    events = feed(Monitor(MonitorConfig(calibration, starts_open=False)), t, i, x)
    assert _kinds(events, expected), f"no {expected} event"
    fault_index = min(e.index for e in _kinds(events, expected))
    # reported where it happened; a stuck reading once the current has moved by stuck_current (0.05 A at
    # the injected 0.75 mA per sample plus the log's own ramp: within 70 samples; a jump once jump_confirm = 3
    # readings agree)
    assert at <= fault_index <= at + {"stuck": 70, "jump": 2}.get(fault, 0)
    shift = 20 if fault == "gap" else 0  # the gap removed samples before the onset
    assert all(k >= clean_onset - shift - 1 for k in _onset_index(events)), "a contact before the real one"


def test_faults_on_an_empty_gripper_give_no_contact(twin_backend, calibration):
    """An empty gripper closing and opening (no disk) with every fault injected: faults, no contact."""
    from sensgrip.commands import CommandProfile
    from sensgrip.twin.simulate import simulate

    n = 12000
    tt = np.arange(n) * 1e-3
    command = -0.5 + 0.9 * (1.0 - np.cos(2.0 * np.pi * tt / 12.0))  # open -> closed -> open, 12 s
    profile = CommandProfile(name="empty", mode="current", rate_hz=1000.0, command=command, gripper_coupled=True)
    log = simulate(profile, twin_backend.config, seed=5)
    t, i, x = (np.array(v) for v in _inputs(log))
    clean = feed(Monitor(MonitorConfig(calibration)), t, i, x)
    assert not _onset_index(clean)
    x[2000] -= 1.0e-3
    i[3000:3050] = -SATURATION_CURRENT
    i[4000:4300] += np.linspace(0.0, 0.2, 300)
    x[4000:4300] = x[4000]
    keep = np.ones(n, bool)
    keep[5000:5050] = False
    x[7000:] += 0.8e-3
    events = feed(Monitor(MonitorConfig(calibration)), t[keep], i[keep], x[keep])
    kinds = {e.kind for e in events}
    assert {EventKind.ENCODER_GLITCH, EventKind.CURRENT_SATURATION, EventKind.STUCK_ENCODER,
            EventKind.DROPPED_SAMPLES, EventKind.ENCODER_JUMP} <= kinds
    assert not _onset_index(events)
    assert all(e.is_fault for e in events if e.kind not in (EventKind.TURN,))


def test_slip_at_steady_current(closed_loop_92, calibration, gripper):
    """Replaying the closed-loop grasp: no slip while held; a 0.1 mm creep of the slider within 20 ms during
    the hold, at the held current, is a SLIP."""
    log, report = closed_loop_92.log, closed_loop_92.report
    t, i, x = (np.array(v) for v in _inputs(log))
    clean = feed(Monitor(MonitorConfig(calibration)), t, i, x)
    assert not _kinds(clean, EventKind.SLIP)
    k0 = int(round((report.target_t + 0.6) * 1000.0))
    x[k0:] += np.minimum(np.arange(x.size - k0), 20) * 5.0e-6
    events = feed(Monitor(MonitorConfig(calibration)), t, i, x)
    slips = _kinds(events, EventKind.SLIP)
    assert slips and k0 <= slips[0].index <= k0 + 60


def test_bad_samples_and_settings_are_refused(calibration):
    monitor = Monitor(MonitorConfig(calibration))
    with pytest.raises(InputError, match="must be finite"):
        monitor.update(0.0, math.nan, 0.0)
    monitor.update(0.0, 0.0, 0.0)
    with pytest.raises(InputError, match="t must increase"):
        monitor.update(0.0, 0.0, 0.0)
    with pytest.raises(InputError, match="method must be one of"):
        MonitorConfig(calibration, method="breakpoint")
    with pytest.raises(InputError, match="power of two"):
        MonitorConfig(calibration, buffer_size=1000)
    with pytest.raises(InputError, match="calibration must be a ForceCalibration"):
        MonitorConfig("cal.toml")


def test_reading_holds_the_estimators_values(grasp_log_92, calibration):
    """After each sample the reading's F^ is eq 19 of that sample and its 1-sigma the estimator's band (the
    sigma grid: within 1e-3 or 1e-4 N); the pose is HALF_CONTACT once the onset is confirmed and the
    branch's travel is past it."""
    t, i, x = _inputs(grasp_log_92)
    monitor = Monitor(MonitorConfig(calibration, starts_open=False))
    seen_half = False
    for k in range(t.size):
        events = monitor.update(float(t[k]), float(i[k]), float(x[k]))
        if any(e.kind == EventKind.HALF_CONTACT for e in events):
            seen_half = True
            assert monitor.pose == Pose.HALF_CONTACT
        if k % 5000 == 0 or seen_half and k % 500 == 0:
            r = monitor.reading()
            assert r.force == _monitor_force(monitor, calibration, float(i[k]), float(x[k]))
            band = estimate_force_with_uncertainty(calibration, [i[k]], [x[k]]).sigma[0]
            assert r.force_sigma == pytest.approx(band, rel=1e-3, abs=1e-4)
    assert seen_half


def test_event_history_is_bounded(calibration):
    """A zig-zag of 1 mm strokes raises a TURN per reversal; the history keeps the last `history` only."""
    x = np.tile(np.r_[np.linspace(-1e-3, 0.0, 200), np.linspace(0.0, -1e-3, 200)], 10)
    monitor = Monitor(MonitorConfig(calibration, history=4))
    events = feed(monitor, np.arange(x.size) * 1e-3, np.full(x.size, 0.1), x)
    assert len(_kinds(events, EventKind.TURN)) >= 18
    assert len(monitor.events) == 4
    assert list(monitor.events) == events[-4:]


def test_a_long_lived_monitor_searches_a_grasp_that_opens_less_than_an_earlier_one(calibration, gripper, twin_backend):
    """Two grasps in one stream, the second opening 1.5 mm less than the first (0.5 - 0.6 A at the bottom
    of its sine instead of 0.5 - 0.9 A): the open end is the lowest X since the last lift-off, not the
    lowest ever, so the second grasp's clamping branch is searched and its onset found."""
    from sensgrip.experiments import Grasp, run

    first = run(Grasp(diameter=92.0 * MM, periods=1.5), twin_backend, seed=3)
    second = run(Grasp(diameter=92.0 * MM, amplitude=0.6, periods=1.5), twin_backend, seed=3)  # the same rig
    t1, i1, x1 = _inputs(first)
    t2, i2, x2 = _inputs(second)
    assert float(np.min(x2)) > float(np.min(x1)) + 1e-3  # the premise: the second opens far less
    monitor = Monitor(MonitorConfig(calibration, gripper=gripper, starts_open=False))
    t = np.r_[t1, t1[-1] + (t1[1] - t1[0]) + t2]
    events = feed(monitor, t, np.r_[i1, i2], np.r_[x1, x2])
    halves = _kinds(events, EventKind.HALF_CONTACT)
    lifts = _kinds(events, EventKind.LIFT_OFF)
    # first log: its second clamping pass (from its open end); the second log's first releasing pass
    # lifts that grasp off, then its second clamping pass comes from the new, higher open end
    assert len(halves) == 2 and len(lifts) == 1 and halves[0].t < lifts[0].t < halves[1].t
    # the monitor refines with the breakpoint detector on the branch; offline it sees the whole path:
    # within two of the offline onset's sigma plus one encoder count, as inside the controller
    offline = analyze(second, calibration, gripper).pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert offline is not None
    assert abs(halves[1].x - offline.x) <= 2.0 * offline.uncertainty + 1e-6


def test_a_closed_loop_grasp_notes_a_size_model_read_beyond_its_calibration(closed_loop_92, calibration, gripper):
    """The same twin grasp as closed_loop_92, with a size model whose calibration onsets all lie 1-1.8 mm
    below its touch: the report's notes say the regression extrapolates (the words of
    sensgrip.estimation.size.extrapolation_note), and the gripper-model run says nothing of the kind."""
    from sensgrip.estimation.size import fit_size_model

    x1 = closed_loop_92.report.onset_x + np.array([-1.8, -1.6, -1.4, -1.2, -1.0]) * 1e-3
    model = fit_size_model(x1, 0.0955 - 2.0 * x1 + np.array([1, -1, 0, 1, -1]) * 1e-6)
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    report = run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper, size_model=model)),
                       GraspSettings(force=2.0))
    assert report.detected and report.onset_x == closed_loop_92.report.onset_x  # the same run, step for step
    noted = [n for n in report.notes if "beyond its calibration disks" in n]
    assert len(noted) == 1 and "1.000 mm beyond" in noted[0], report.notes
    assert not any("beyond its calibration" in n for n in closed_loop_92.report.notes)


def test_a_closed_loop_grasp_reads_both_fingers_touches_for_a_finger_mean_size_model(calibration, gripper):
    """92 mm, 2 N: the monitor confirms the first touch ~0.8 mm before the second finger's, so it first reads
    the lag line (here a calibration that lagged 0.5 mm: 0.16 mm of mean, 0.3 mm of diameter, wrong); at the
    hold's end the controller asks again and the monitor reads the second touch on its clamping branch
    (breakpoint detector, as offline).  The mean it reads agrees with offline analyze's on the same log
    within their stated 2 sigma, and lies near the twin's true touches' mean; the lag line's ~0.16 mm off."""
    model = wrong_lag_size_model(0.5e-3)
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    report = run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper, size_model=model)),
                       GraspSettings(force=2.0))
    assert report.detected and report.diameter is not None
    c0, c1 = model.coefficients
    mean = (report.diameter - c0) / c1  # the line read back: the mean of the touches the monitor read [m]
    offline = analyze(twin.log(), calibration, size_model=model).diameter
    assert offline.onset_x is not None
    # the diameters' sigmas in X (each at least its mean's own): two readings of one log's touches, on the
    # monitor's branch and on the whole log
    sigma = max(report.diameter_sigma, offline.uncertainty) / abs(c1)
    assert abs(mean - offline.onset_x) <= 2.0 * sigma, (mean, offline.onset_x, sigma)
    truth = true_touch_mean(twin.log())
    # 0.03 mm: the 0.02 mm onset target, plus the second touch's lateness at a 2 mm/s closing (10-35 um
    # on this rig's 90-94 mm grasps, benchmarks/monitor_size_model.py; the size model's fit absorbs its mean)
    assert abs(mean - truth) <= 0.03e-3, (mean, truth)
    line = model.reading((report.onset_x, report.onset_sigma), None)[0]  # first + half the 0.5 mm lag line
    assert abs(line - truth) > 0.1e-3  # what the monitor said before: 0.16 mm of travel off


def test_the_monitor_refuses_a_size_model_in_the_relaxed_frame(calibration):
    """A relaxed-frame size model reads touches less the hinges' relaxation, which a stream cannot fit: the
    configuration says so by name, rather than reading raw touches through it."""
    x1 = np.array([1.0, 1.5, 2.0, 2.5, 3.0]) * 1e-3
    model = fit_size_model(x1, 0.0955 - 2.0 * x1 + np.array([1, -1, 0, 1, -1]) * 1e-6, frame="relaxed")
    with pytest.raises(InputError, match=r"size_model reads the touches less the hinges' relaxation"):
        MonitorConfig(calibration, size_model=model)
