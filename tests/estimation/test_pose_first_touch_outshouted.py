"""The first finger's touch of a robot's grasp whose second touch sits inside its neighbourhood.

The mirror of ``test_pose_second_touch.py``.  On a grasp the Modbus server ran (``sensgrip serve --twin``,
92 mm, seed 0, a pymodbus client closing at rSP 255, rFR 128: the docs' robot workflow), the first
finger touches at 1.938 mm and the second at 2.754 mm.  The first touch's slope increase (2.54, in the
scan's units) is the larger, so it was tried first, when the second touch's response (1.87, 0.75 mm
on) was still part of its neighbourhood: the local level came out 2.58 and the first touch was
rejected; the second finger's was reported as the first touch, and ``analyze --per-grasp`` read the
disk as 90.42 +- 0.33 mm (5 sigma).  A candidate rejected so is now asked again once a kink it had
been outshouted by is taken, with that kink's window left out.

The pass (``tests/data/first_touch_outshouted_92mm_serve.npz``: F^ by the session's calibration and X
of the clamping pass, and the twin's true X at each finger's first touch) was cut from the finder's
session log (stop 23; serve's timing is wall-clock, so the session cannot be re-run bit for bit).
"""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np

from sensgrip.estimation.pose import Path, Pose, detect_contact_onsets

SEGMENT = FilePath(__file__).resolve().parents[1] / "data" / "first_touch_outshouted_92mm_serve.npz"


def test_the_first_touch_next_to_a_smaller_second_one_is_found():
    data = np.load(SEGMENT)
    f, x = data["force_n"], data["x_act_m"]
    first_true, second_true = float(data["true_first_touch_x_m"]), float(data["true_second_touch_x_m"])
    res = detect_contact_onsets(np.arange(x.size) * 1e-3, f, x, path=np.ones(x.size, dtype=np.int64))
    onset = res.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    # within 3 stated sigma of the first finger's true touch (before: the second finger's, 10 sigma off)
    assert onset is not None and abs(onset.x - first_true) <= 3 * onset.uncertainty, (onset, first_true)
    region = next((r for r in res.transition_regions if r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING),
                  None)
    assert region is not None and abs(region.x_end - second_true) <= 3 * region.end_uncertainty
