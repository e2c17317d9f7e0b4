"""A frozen encoder reading in an offline log (sensgrip.estimation.encoder_faults, analyze).

A stuck reader repeats its last X while the current (and the slider) go on; when it recovers
the reading jumps.  Before these tests' fix, ``analyze`` read the stale X as true: a 300 ms
freeze on the free path gave a false onset (and, with a design, an error blaming the object's
size), and a 1 s freeze over the first touch gave the second finger's touch as the first with
a 0.018 mm sigma and contact forces 50 % off.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.estimation.analyze import analyze, analyze_arrays
from sensgrip.estimation.encoder_faults import (
    FROZEN_JUMP_FLOOR,
    FROZEN_MIN_SAMPLES,
    fill_frozen,
    find_frozen_readings,
)
from sensgrip.estimation.pose import Path, Pose
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.units import MM

COUNT = 1e-6  # [m] the thesis's encoder resolution (II.F)


def _ramp(rate_hz: float, speed: float = 1e-3, duration: float = 2.0):
    """A slider moving at ``speed`` [m/s] read by a 1 um encoder, the current rising with it."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    x = np.round(speed * t / COUNT) * COUNT
    i = 0.2 + 0.3 * t
    return t, i, x


def test_a_freeze_is_found_where_it_was_put():
    t, i, x = _ramp(1000.0)
    xs = x.copy()
    xs[800:1100] = xs[800]  # 300 ms frozen, the slider moved 0.3 mm meanwhile
    (span,) = find_frozen_readings(t, i, xs)
    assert (span.start, span.stop) == (800, 1100)
    # the jump is the travel hidden: 300 samples at 1 um/sample, to the count
    assert span.jump == pytest.approx(300 * COUNT, abs=1.5 * COUNT)
    assert span.frozen_samples == 299
    filled = fill_frozen(t, xs, (span,))
    # the line in time between the true readings is the true ramp here, to the quantisation
    assert np.max(np.abs(filled - x)) <= 1.0 * COUNT
    assert not filled.flags.writeable


@pytest.mark.parametrize("rate_hz", [10.0, 1000.0])
def test_a_slider_standing_in_a_lock_is_not_a_freeze(rate_hz):
    """X truly constant while the current ramps (a lock), then moving on one step at a time: the
    recovery is one step, whatever the sampling rate (at 10 Hz a step is 100 counts)."""
    t, i, x = _ramp(rate_hz, duration=20.0)
    k = np.searchsorted(t, 5.0)
    locked = x.copy()
    locked[k:] = np.concatenate((np.full(int(3.0 * rate_hz), x[k]), x[k:-int(3.0 * rate_hz)]))
    assert np.ptp(i[k:k + int(3.0 * rate_hz)]) > 0.5  # the current moved (the rule's first half holds)
    assert find_frozen_readings(t, i, locked) == ()


def test_a_slip_at_constant_current_and_a_freeze_at_the_end_are_not_freezes():
    t, i, x = _ramp(1000.0)
    held = x.copy()
    held[500:900] = held[500]  # the object holds the slider...
    cur = i.copy()
    cur[500:900] = cur[500]  # ...at a constant current, then slips
    assert find_frozen_readings(t, cur, held) == ()
    tail = x.copy()
    tail[-200:] = tail[-200]  # frozen to the end: no recovery confirms it
    assert find_frozen_readings(t, i, tail) == ()
    short = x.copy()
    short[500:500 + FROZEN_MIN_SAMPLES - 1] = short[500]  # shorter than the rule's least run
    assert find_frozen_readings(t, i, short) == ()
    assert FROZEN_JUMP_FLOOR > 3 * COUNT  # a creeping slider's one-count step never confirms one


@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


@pytest.fixture(scope="module")
def nylon():
    return GripperModel(load_design("nylon"))


@pytest.fixture(scope="module")
def clean(calibration, grasp_log_92, nylon):
    return analyze(grasp_log_92, calibration, nylon)


def _frozen(log, start: int, samples: int):
    t = log.time
    i = log.channel("i_vcm_a")
    x = np.array(log.channel("x_act_m"))
    x[start:start + samples] = x[start]
    return t, i, x


def test_a_freeze_on_the_free_path_changes_nothing(calibration, grasp_log_92, nylon, clean):
    clamp = clean.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    x = grasp_log_92.channel("x_act_m")
    # 300 ms on the clamping free path of the branch that reaches the touch, 2.5 mm before it
    start = int(np.flatnonzero(x[:clamp.index] < clamp.x - 2.5 * MM)[-1])
    assert np.all(clean.pose.path[start:clamp.index] == 1)
    t, i, xs = _frozen(grasp_log_92, start, 300)
    assert xs[start + 300] - xs[start] > 0.1 * MM  # the freeze hid a real stretch of travel
    res = analyze_arrays(t, i, xs, calibration, gripper=nylon)
    assert len(res.frozen_readings) == 1
    assert any("froze" in n for n in res.notes)
    # the same onsets and diameter: the filled samples lie on the free path, and only the hinges'
    # relaxation fit reads them (its result moved by < 1 um on this log)
    assert [(o.pose, o.path) for o in res.onsets] == [(o.pose, o.path) for o in clean.onsets]
    for a, b in zip(res.onsets, clean.onsets):
        assert a.x == pytest.approx(b.x, abs=2e-6)
    assert res.diameter.diameter == pytest.approx(clean.diameter.diameter, abs=2e-6)
    cf, ref = res.contact_forces_at_end_of_clamping(), clean.contact_forces_at_end_of_clamping()
    # 5 mN: a tenth of the readings' stated 1-sigma (12-18 mN)
    assert cf["proximal"] == pytest.approx(ref["proximal"], abs=5e-3)
    assert cf["distal"] == pytest.approx(ref["distal"], abs=5e-3)


def test_a_freeze_over_the_first_touch_widens_the_onset_and_withholds_the_contact_forces(
        calibration, grasp_log_92, nylon, clean):
    clamp = clean.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    t, i, xs = _frozen(grasp_log_92, clamp.index - 500, 1000)  # 1 s around the touch
    res = analyze_arrays(t, i, xs, calibration, gripper=nylon)
    got = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    # the clean log's onset lies within the stated 2-sigma (a touch the freeze hid)
    assert abs(got.x - clamp.x) <= 2.0 * got.uncertainty
    assert got.uncertainty > 10 * clamp.uncertainty
    assert res.contact_forces is None
    assert any("no contact forces: the frozen encoder may have hidden" in n for n in res.notes)
    # the diameter is still stated, and the clean one lies within its 2-sigma
    assert abs(res.diameter.diameter - clean.diameter.diameter) <= 2.0 * res.diameter.uncertainty
