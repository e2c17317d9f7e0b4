"""A releasing kink far below the clamping onset is no lift-off (sensgrip.estimation.pose, "Fast releases").

The twin's 85 mm grasp at 1 rad/s (3.3x II.G2's 0.3 rad/s; the encoder's phases drawn per rig, seed 13,
as ``benchmarks/onset_encoder_phase.py --angular-frequency 1`` runs it) releases at ~5 mm/s, so the
releasing branch is read on the fast release's wide windows, and their first kink lay at X = -0.07 mm,
on the free path (which stiffens as the gripper opens), for a lift-off at 5.85 mm: the detector named it
the releasing half-contact onset, 5.92 mm off, with a stated 12.5 um and no note.  Two causes: the rule
that drops a releasing onset far from the clamping one looked above it only, and the log's first
release (the log starts part-way, at the bias current) was checked before any clamping pass from the
open end had shown the clamping onset, so it was not checked at all.

The log (``tests/data/release_below_85mm_1rads_seed13.npz``: time, F^ of the benchmark's calibration of
that rig, X, and the twin's true X at the first releasing pass's lift-off) is written by this file run as
a script::

    python tests/estimation/test_pose_release_below.py
"""

from __future__ import annotations

import sys
from pathlib import Path as FilePath

import numpy as np

from sensgrip.estimation.pose import Path, Pose, detect_contact_onsets

DATA = FilePath(__file__).resolve().parents[1] / "data" / "release_below_85mm_1rads_seed13.npz"
SEED, DIAMETER_MM, RATE = 13, 85.0, 1.0  # [-], [mm], [rad/s]


def test_a_releasing_kink_far_below_the_clamping_onset_is_not_the_lift_off():
    d = np.load(DATA)
    t, f, x, x_true = d["t_s"], d["force_n"], d["x_act_m"], float(d["true_lift_off_x_m"])
    res = detect_contact_onsets(t, f, x)
    clamp, release = res.onset(Pose.HALF_CONTACT, Path.CLAMPING), res.onset(Pose.HALF_CONTACT, Path.RELEASING)
    assert clamp is not None and release is not None
    # the lift-off sought near the clamping onset: within 2 stated sigma of the twin's (2.5 um off, sigma
    # 17.6 um when written), where the free path's kink stood 5.92 mm off
    assert abs(release.x - x_true) <= 2.0 * release.uncertainty
    assert abs(release.x - clamp.x) < 0.5e-3  # III.H's 0.5 mm between the paths' contacts at most


def make_log() -> None:
    """Run the twin, calibrate its rig as the benchmark does, and write the log."""
    from _segments import BENCHMARKS, benchmark_grasp, write_npz

    sys.path.insert(0, str(BENCHMARKS))
    from estimation_figures import _true_onsets
    from onset_encoder_phase import backend

    from sensgrip.estimation.pose import label_paths
    from sensgrip.units import MM

    log, f, x = benchmark_grasp(SEED, DIAMETER_MM, angular_frequency=RATE, backend=backend("random phases", SEED))
    x_true = _true_onsets(log, label_paths(x))[(Pose.HALF_CONTACT, Path.RELEASING)]
    write_npz(DATA, t_s=log.time, force_n=f, x_act_m=x, true_lift_off_x_m=x_true)
    print(f"wrote {DATA} ({x.size} samples, lift-off at {x_true / MM:.4f} mm)")


if __name__ == "__main__":
    make_log()
    sys.exit(0)
