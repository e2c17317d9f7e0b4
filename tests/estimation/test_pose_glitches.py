"""A glitch or a bump of the encoder reading is no turning point of the slider (estimation.pose.label_paths).

User walkthrough: one encoder sample 60 um high before the touch (or a 40 ms, 50 um bump) split the
clamping pass there; the pass after it did not start from the open gripper, was never searched, and the
grasp's clamping onsets were silently lost.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.pose import MIN_PASS_TRAVEL, Path, Pose, label_paths, path_runs
from sensgrip.estimation.stiffness import split_branches


@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


def _with_x(log, x):
    return log.with_channels(x_act_m=x)


def _sample_at(log, x_target):
    """First clamping sample of the first clamping pass from the open end at X >= x_target."""
    x = log.channel("x_act_m")
    codes = label_paths(x)
    a, e, _ = next(r for r in path_runs(codes) if r[2] > 0 and x[r[0]:r[1]].min() < x.min() + 1e-4)
    return a + int(np.argmax(x[a:e] >= x_target))


@pytest.mark.parametrize("spike_um", [60.0, 300.0])
def test_a_one_sample_spike_before_the_touch_keeps_the_clamping_onsets(calibration, grasp_log_92, spike_um):
    clean = analyze(grasp_log_92, calibration)
    x = grasp_log_92.channel("x_act_m").copy()
    k = _sample_at(grasp_log_92, 1.2e-3)  # before the 92 mm touch at ~2 mm
    x[k] += spike_um * 1e-6
    res = analyze(_with_x(grasp_log_92, x), calibration)
    for pose in (Pose.HALF_CONTACT, Pose.FULL_CONTACT):
        a, b = clean.pose.onset(pose, Path.CLAMPING), res.pose.onset(pose, Path.CLAMPING)
        assert a is not None and b is not None
        # one sample among the ~5 of its 5 um bin, 0.8 mm before the kink: the located onset moves by
        # far less than its 1-sigma (here it does not move at all)
        assert abs(b.x - a.x) <= 0.25 * a.uncertainty


def test_a_short_bump_before_the_touch_keeps_the_clamping_onsets(calibration, grasp_log_92):
    clean = analyze(grasp_log_92, calibration)
    x = grasp_log_92.channel("x_act_m").copy()
    k = _sample_at(grasp_log_92, 1.2e-3)
    x[k:k + 40] += 50e-6  # 40 ms at 1 kHz, the branch hysteresis high
    res = analyze(_with_x(grasp_log_92, x), calibration)
    a, b = clean.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING), res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert b is not None
    assert abs(b.x - a.x) <= 0.25 * a.uncertainty  # 0.8 mm from the kink: outside its fit window


def test_a_vibrating_approach_is_one_pass_and_a_real_reversal_two():
    """The arm shaking the slider by +-40 um at 20 Hz while it closes: one clamping pass (the reversals
    travel less than MIN_PASS_TRAVEL); a deliberate partial open of 0.3 mm stays a releasing pass."""
    t = np.arange(8000) * 1e-3
    ramp = 1e-3 * t  # 1 mm/s closing
    shake = 40e-6 * np.sin(2 * np.pi * 20.0 * t)
    x = np.round((ramp + shake) * 1e6) * 1e-6  # 1 um counts
    assert len(split_branches(x, 50e-6)) > 10  # the reversals the plain split takes as passes
    runs = path_runs(label_paths(x))
    # one clamping pass; the log may end inside a last reversal, which no later pass follows
    assert runs[0][2] == 1 and all(float(np.ptp(x[a:e])) < MIN_PASS_TRAVEL for a, e, _ in runs[1:])
    assert len(runs) <= 2
    back = np.concatenate([ramp[:4000], ramp[3999] - np.linspace(0, 0.3e-3, 300), ramp[3999] - 0.3e-3 + ramp[:4000]])
    assert 0.3e-3 > MIN_PASS_TRAVEL
    assert [c for _, _, c in path_runs(label_paths(back))] == [1, -1, 1]
