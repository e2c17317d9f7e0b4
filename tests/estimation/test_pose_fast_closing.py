"""A fast closing's first touch, located over the slider's travel in 0.1 s (pose module notes, "Fast closings").

With the stage dynamics, F^ removes ``m x'' + c x'`` read through the 51 ms derivative window, which
spreads the slider's slowing at the touch over ~v x 51 ms of travel: at 4-5 mm/s F^(X) bends over
~0.25 mm about the kink, and the detector's 0.2 mm hinge profile read the bend as the kink, 40-60 um
late, beyond its stated 2 sigma.  The segments are the clamping pass from the open gripper of the
default twin's 1.5-period Experiment-2 grasp at 1 rad/s (the estimation benchmark's calibration, with
its stage dynamics; ``tests/data/fast_closing_{88,92,94}mm_seed0.npz``), scored against the encoder's
reading at the twin's first true touch and at its second finger's (the detector reads the reading: its
run-to-run zero cancels).
Before the change (f1d31f7) the first touches were +55, +39 and +61 um off (scratch run of this file's
assertions on that tree); now +17, +6 and +9 um at a stated 37, 21 and 21 um.  Each must be within
20 um (the issue's onset target) and 2 stated sigma.

The segment of a disk is written by this file run as a script::

    python tests/estimation/test_pose_fast_closing.py DIAMETER_MM
    python tests/estimation/test_pose_fast_closing.py lock   # the 1.5 rad/s pass whose first kink is the lock
"""

from __future__ import annotations

import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.pose import (
    CLOSING_WINDOW_TIME,
    ONSET_SYSTEMATIC_SIGMA,
    Path,
    Pose,
    closing_window,
    detect_contact_onsets,
)

DATA = FilePath(__file__).resolve().parents[1] / "data"
SEED, PERIODS, ANGULAR_FREQUENCY = 0, 1.5, 1.0  # rad/s: ~4-5 mm/s at the touch
DISKS_MM = (88, 92, 94)


def segment_path(diameter_mm: int) -> FilePath:
    return DATA / f"fast_closing_{diameter_mm}mm_seed{SEED}.npz"


@pytest.mark.parametrize("diameter_mm", DISKS_MM)
def test_a_fast_closing_s_first_touch_is_not_read_late(diameter_mm):
    data = np.load(segment_path(diameter_mm))
    t, f, x = data["t_s"], data["force_n"], data["x_act_m"]
    x_touch = float(data["reading_at_first_touch_m"])
    res = detect_contact_onsets(t, f, x, path=np.ones(x.size, dtype=np.int64))
    got = res.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert got is not None
    err = got.x - x_touch
    # 20 um: the onset target; 2 sigma: the stated uncertainty must hold the error
    assert abs(err) <= 20e-6 and abs(err) <= 2.0 * got.uncertainty, (err, got.uncertainty)
    assert got.uncertainty >= ONSET_SYSTEMATIC_SIGMA


@pytest.mark.parametrize("diameter_mm", DISKS_MM)
def test_a_fast_closing_s_second_touch_is_located_as_the_first(diameter_mm):
    # the second finger's touch (transition region I's end) is a change of speed too: at bfbb9b9 (the first
    # touch alone widened) +5, -37.5 and +48 um at a stated 39, 16 and 38 um (88 / 92 / 94 mm); now +5, -12
    # and -16 um at 24, 18 and 33 um.  20 um and 2 sigma as the first touch's
    data = np.load(segment_path(diameter_mm))
    t, f, x = data["t_s"], data["force_n"], data["x_act_m"]
    res = detect_contact_onsets(t, f, x, path=np.ones(x.size, dtype=np.int64))
    (region,) = [r for r in res.transition_regions if r.pose == Pose.HALF_CONTACT]
    err = region.x_end - float(data["reading_at_second_touch_m"])
    assert abs(err) <= 20e-6 and abs(err) <= 2.0 * region.end_uncertainty, (err, region.end_uncertainty)


def test_the_same_pass_read_slowly_keeps_the_detector_s_window():
    # the same samples on a clock 5x slower (~1 mm/s): CLOSING_WINDOW_TIME v is below the 0.2 mm interval,
    # so the touch is the detector's own, located over the interval as every slow pass (identical to a
    # read at any slower clock: the location does not depend on the time axis below the widening speed)
    data = np.load(segment_path(92))
    f, x = data["force_n"], data["x_act_m"]
    slow = detect_contact_onsets(data["t_s"] * 5.0, f, x, path=np.ones(x.size, dtype=np.int64))
    slower = detect_contact_onsets(data["t_s"] * 10.0, f, x, path=np.ones(x.size, dtype=np.int64))
    a, b = slow.onset(Pose.HALF_CONTACT, Path.CLAMPING), slower.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert a is not None and b is not None
    assert a.x == b.x and a.uncertainty == b.uncertainty
    speed = float(np.ptp(x)) / float(np.ptp(data["t_s"] * 5.0))
    assert CLOSING_WINDOW_TIME * speed < 0.2e-3


def test_the_touch_moves_continuously_where_the_widening_starts():
    # the 92 mm pass replayed on clocks that put its approach at 1.9-2.4 mm/s (a robot's 2 mm/s closing sits
    # there): at or below 2 mm/s the detector's own touch, above it a touch that moves by steps of at most 2 um
    # per 0.02 mm/s (the widened profile is blended in from 2 to 3 mm/s; at 98d02c1 a switch moved it by 6.5 um
    # at once).  2 um: a third of the detector's own 6 um offset
    data = np.load(segment_path(92))
    t, f, x = data["t_s"], data["force_n"], data["x_act_m"]
    path = np.ones(x.size, dtype=np.int64)
    base = detect_contact_onsets(t, f, x, path=path).onset(Pose.HALF_CONTACT, Path.CLAMPING)
    v_fast = closing_window(t, x, base.x) / CLOSING_WINDOW_TIME  # the approach's speed on the log's own clock
    onsets = []
    for v in np.arange(1.90e-3, 2.41e-3, 0.02e-3):
        got = detect_contact_onsets(t * (v_fast / v), f, x, path=path).onset(Pose.HALF_CONTACT, Path.CLAMPING)
        onsets.append((v, got.x))
    slow = [xo for v, xo in onsets if v <= 2.0e-3 - 1e-9]
    assert len(set(slow)) == 1
    steps = np.abs(np.diff([xo for _, xo in onsets]))
    assert steps.max() <= 2e-6 and onsets[-1][1] < onsets[0][1]  # it moves, earlier, in small steps


def test_closing_window_is_the_travel_of_0_1_s_beyond_2_mm_s():
    # a ramp at 5 mm/s: 0.1 s of it is 0.5 mm; at 1 mm/s 0.1 mm, below the interval, which then stands
    t = np.arange(2000) * 1e-3
    assert closing_window(t, 5e-3 * t, 5e-3, interval=0.2e-3) == pytest.approx(0.5e-3, rel=1e-9)
    assert closing_window(t, 1e-3 * t, 1e-3, interval=0.2e-3) == 0.2e-3
    with pytest.raises(InputError, match="x_onset"):
        closing_window(t, 5e-3 * t, float("nan"))
    with pytest.raises(InputError, match="position"):
        closing_window(t, t[:-1], 1e-3)


LOCK_FIRST = DATA / "fast_closing_lock_first_94mm_seed9.npz"  # 1.5 rad/s


def test_a_pass_whose_first_kink_is_a_lock_reads_no_first_touch():
    # the default twin's 94 mm grasp at 1.5 rad/s (~7 mm/s at the touch), seed 9: the first touch (1.17 mm
    # on the reading) does not stand out of the scan, and the first kink is the lock at 3.6 mm.  Before (and
    # at f1d31f7) the detector named it the half-contact onset, 2.4 mm late, and the model read an 88.8 mm
    # disk with no word; now it is the lock, no half-contact onset is read, and a note says why
    # (the whole log: the scan's level is the path's, over all its passes; the clamping pass alone shows its
    # touch, at a stated 52 um)
    data = np.load(LOCK_FIRST)
    t, f, x = data["t_s"], data["force_n"], data["x_act_m"]
    res = detect_contact_onsets(t, f, x)
    assert res.onset(Pose.HALF_CONTACT, Path.CLAMPING) is None
    lock = res.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    # 20 um: the onset target, on the lock the twin reaches
    assert lock is not None and abs(lock.x - float(data["reading_at_lock_m"])) <= 20e-6
    assert any("no first touch before it" in n for n in res.notes)


def make_lock_first_segment() -> None:
    """The 1.5 rad/s 94 mm segment of the test above (run as ``... test_pose_fast_closing.py lock``)."""
    from _segments import benchmark_grasp, open_pass, smallest_true_x, write_npz

    log, f, x = benchmark_grasp(9, 94.0, periods=PERIODS, angular_frequency=1.5)
    a, b = open_pass(x, 1)
    distal = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
    k = smallest_true_x(log.ground_truth("true_x_act_m"), distal, a, b)  # the open pass's first distal contact
    write_npz(LOCK_FIRST, t_s=log.time, force_n=f, x_act_m=x, reading_at_lock_m=float(x[k]))
    print(f"wrote {LOCK_FIRST} ({x.size} samples, lock read at {x[k] * 1e3:.4f} mm)")


def make_segment(diameter_mm: int) -> None:
    """Run the twin, calibrate its rig as the estimation benchmark does, and write the segment."""
    from _segments import benchmark_grasp, open_pass, smallest_true_x, write_npz

    log, f, x = benchmark_grasp(SEED, diameter_mm, periods=PERIODS, angular_frequency=ANGULAR_FREQUENCY)
    a, b = open_pass(x, 1)
    xt = log.ground_truth("true_x_act_m")
    right, left = log.ground_truth("true_f_proximal_n") > 0, log.ground_truth("true_f_proximal_l_n") > 0
    # the first finger's touch, the second's
    k, k2 = smallest_true_x(xt, right | left, a, b), smallest_true_x(xt, right & left, a, b)
    out = segment_path(diameter_mm)
    write_npz(out, t_s=log.time[a:b], force_n=f[a:b], x_act_m=x[a:b], reading_at_first_touch_m=float(x[k]),
              reading_at_second_touch_m=float(x[k2]))
    print(f"wrote {out} ({b - a} samples, first touch read at {x[k] * 1e3:.4f} mm)")


if __name__ == "__main__":
    if sys.argv[1] == "lock":
        make_lock_first_segment()
    else:
        make_segment(int(sys.argv[1]))
    sys.exit(0)
