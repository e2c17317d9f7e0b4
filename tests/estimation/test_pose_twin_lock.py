"""Releasing locks of the twin located on X(F^) on the grid of the approach's own stiffness.

On the releasing path the distal lift-off is located on X(F^) (:func:`sensgrip.estimation.pose.lock_on_force`),
binned on a grid of F^ that is one displacement bin of the approach.  That grid used to be set by the
breakpoint's stiffness before the kink, the hinge fit's local slope, which the encoder's periodic error
swings over a 0.125 mm line; it is now the slope of F^'s straight line over the window of approach.  The
segments (the releasing pass from the open gripper of the default twin's 1.5-period 92 mm grasp, the
estimation benchmark's calibration; ``tests/data/releasing_lock_92mm_seed{4,37,39}.npz``), against the
twin's true X at the lift-off, ``lock_on_force`` before and after the change:

* seed 4: the hinges crept while the grasp was locked and F^ stays flat over the last ~0.1 mm before the
  lift-off (local slope 14 N/m), though it rises ~90 mN over the window: the old rule kept the F^(X)
  location (+0.6 um); refined on the approach's grid, -3.5 um (stated 32 um).  (Refined on the old
  local-slope grid it came out 43.5 um early, which is why the rule had kept it.)
* seed 37: local slope 150 N/m, a grid too fine to reach past the lock: the profile sat on the ripple,
  -50.1 um (stated 60 um); now -4.7 um.
* seed 39: local slope -2960 N/m on a ~500 N/m approach: the lock was not refined and the F^(X) location
  stood at -19.9 um; now +6.7 um.

Each must be within 10 um of the twin's lift-off (half the issue's 20 um target) and within 2 stated sigma.
The segment of a seed is written by this file run as a script::

    python tests/estimation/test_pose_twin_lock.py SEED
"""

from __future__ import annotations

import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.estimation.pose import (
    FULL_CONTACT_RATIO,
    ONSET_SYSTEMATIC_SIGMA,
    Path,
    Pose,
    detect_contact_onsets,
    lock_on_force,
    path_breakpoints,
)

DATA = FilePath(__file__).resolve().parents[1] / "data"
DIAMETER_MM, PERIODS = 92.0, 1.5  # as benchmarks/estimation_figures.py runs the onset disks
SEEDS = (4, 37, 39)


def segment_path(seed: int) -> FilePath:
    return DATA / f"releasing_lock_92mm_seed{seed}.npz"


@pytest.mark.parametrize("seed", SEEDS)
def test_a_releasing_lock_is_located_on_the_approach_s_own_grid(seed):
    data = np.load(segment_path(seed))
    f, x, x_true = data["force_n"], data["x_act_m"], float(data["true_lift_off_x_m"])
    contacts, k_free = path_breakpoints(f, x)
    lock = next(bp for bp in contacts if bp[3] > FULL_CONTACT_RATIO * k_free)
    x_lock, sigma, _, _ = lock_on_force(f, x, lock)
    assert x_lock != lock[0]  # refined on X(F^)
    assert abs(x_lock - x_true) <= 10e-6 and abs(x_lock - x_true) <= 2.0 * sigma
    # on the pass as detect_contact_onsets reads it: the same location, the refined lock's systematic
    # 1-sigma (the detector's own offset) with the profile's in quadrature
    res = detect_contact_onsets(np.arange(x.size) * 1e-3, f, x, path=-np.ones(x.size, dtype=np.int64))
    full = res.onset(Pose.FULL_CONTACT, Path.RELEASING)
    assert full is not None and abs(full.x - x_true) <= 10e-6
    assert full.uncertainty >= ONSET_SYSTEMATIC_SIGMA


def make_segment(seed: int) -> None:
    """Run the twin, calibrate its rig as the estimation benchmark does, and write the segment."""
    from _segments import benchmark_grasp, open_pass, smallest_true_x, write_npz

    log, f, x = benchmark_grasp(seed, DIAMETER_MM, periods=PERIODS)
    a, b = open_pass(x, -1)
    distal = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
    xt = log.ground_truth("true_x_act_m")
    x_true = float(xt[smallest_true_x(xt, distal, a, b)])  # the last distal contact of the pass (its smallest X)
    out = segment_path(seed)
    # the whole pass: the bins' grid starts at its smallest X
    write_npz(out, force_n=f[a:b], x_act_m=x[a:b], true_lift_off_x_m=x_true)
    print(f"wrote {out} ({b - a} samples, lift-off at {x_true * 1e3:.4f} mm)")


if __name__ == "__main__":
    make_segment(int(sys.argv[1]))
    sys.exit(0)
