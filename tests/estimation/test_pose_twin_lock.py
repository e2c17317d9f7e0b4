"""A releasing lock of the twin whose F^ stays flat before the lift-off: located on F^(X), not refined.

The hinges creep while the grasp is locked, and on the releasing path F^ then rises by a few mN
over the 0.2 mm before the distal lift-off, less than its own scatter (5-6 mN).  Refined on X(F^)
(:func:`sensgrip.estimation.pose.lock_on_force`) such a lock has no grid to stand on: on this
segment (twin seed 4, 92 mm, the releasing pass that comes from the open gripper; the estimation
benchmark's worst onset) the refinement put it 43.5 um early with a stated 52 um.  Kept on F^(X)
it is within 1 um of the twin's lift-off; this test holds it within 10 um (two encoder periodic-
error amplitudes at full current would be 26 um: 10 um is the half of the issue's 20 um target).

The segment (``tests/data/releasing_lock_92mm_seed4.npz``: F^ and X of that whole pass - the bins' grid
starts at its smallest X -, and the twin's true slider position at the lift-off) is written by this file
run as a script::

    python tests/estimation/test_pose_twin_lock.py
"""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path as FilePath

import numpy as np

from sensgrip.estimation.pose import (
    FULL_CONTACT_RATIO,
    ONSET_SYSTEMATIC_SIGMA,
    UNREFINED_LOCK_SIGMA,
    Path,
    Pose,
    detect_contact_onsets,
    lock_on_force,
    path_breakpoints,
)

SEGMENT = FilePath(__file__).resolve().parents[1] / "data" / "releasing_lock_92mm_seed4.npz"
SEED, DIAMETER_MM, PERIODS = 4, 92.0, 1.5  # as benchmarks/estimation_figures.py runs the onset disks


def test_a_releasing_lock_with_a_flat_approach_is_kept_on_f_of_x():
    data = np.load(SEGMENT)
    f, x, x_true = data["force_n"], data["x_act_m"], float(data["true_lift_off_x_m"])
    contacts, k_free = path_breakpoints(f, x)
    lock = next(bp for bp in contacts if bp[3] > FULL_CONTACT_RATIO * k_free)
    assert 0.0 < lock[2] * 0.2e-3 < 5e-3  # F^ rises < 5 mN over the approach: the case at stake
    x_lock, sigma, _, _ = lock_on_force(f, x, lock)
    assert (x_lock, sigma) == (lock[0], max(lock[1], UNREFINED_LOCK_SIGMA))  # not refined
    assert abs(x_lock - x_true) <= 10e-6
    # on the pass as detect_contact_onsets reads it: the same location, the unrefined lock's
    # systematic 1-sigma with the profile's in quadrature (at least UNREFINED_LOCK_SIGMA)
    res = detect_contact_onsets(np.arange(x.size) * 1e-3, f, x, path=-np.ones(x.size, dtype=np.int64))
    full = res.onset(Pose.FULL_CONTACT, Path.RELEASING)
    assert full is not None and abs(full.x - x_true) <= 10e-6
    assert full.uncertainty >= UNREFINED_LOCK_SIGMA > ONSET_SYSTEMATIC_SIGMA


def make_segment() -> None:
    """Run the twin (calibration as ``benchmarks/estimation_figures.py``'s ``calibrate_rig``) and write the segment."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp, encoder_periods_from_log
    from sensgrip.estimation.force import COMMANDED_CURRENT_REL_UNCERTAINTY, estimate_force_with_uncertainty
    from sensgrip.estimation.pose import label_paths, path_runs
    from sensgrip.experiments import Calibration, Chirp, Grasp, run
    from sensgrip.units import MM

    backend = TwinBackend()
    cal_log = run(Calibration(), backend, seed=SEED)
    first = calibrate_log(cal_log, current_rel_uncertainty=COMMANDED_CURRENT_REL_UNCERTAINTY)
    periods = encoder_periods_from_log(run(Grasp(diameter=92.0 * MM, periods=PERIODS), backend, seed=SEED), first)
    cal = calibrate_log(cal_log, current_rel_uncertainty=COMMANDED_CURRENT_REL_UNCERTAINTY, encoder_periods=periods)
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), backend, seed=SEED), cal.params.k))
    log = run(Grasp(diameter=DIAMETER_MM * MM, periods=PERIODS), backend, seed=SEED)
    x = log.channel("x_act_m")
    f = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), x, log.time).force
    codes = label_paths(x)
    a, b, _ = next(r for r in path_runs(codes) if r[2] < 0 and float(x[r[0]:r[1]].min()) <= float(x.min()) + 0.2e-3)
    distal = (log.ground_truth("true_f_distal_n") > 0) | (log.ground_truth("true_f_distal_l_n") > 0)
    xt = log.ground_truth("true_x_act_m")
    on = np.flatnonzero(distal[a:b]) + a
    x_true = float(xt[on[int(np.argmin(xt[on]))]])  # the last distal contact of the pass (its smallest X)
    keep = np.arange(a, b)  # the whole pass: the bins' grid starts at its smallest X
    tmp = SEGMENT.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, force_n=f[keep], x_act_m=x[keep], true_lift_off_x_m=x_true)
    os.replace(tmp, SEGMENT)
    print(f"wrote {SEGMENT} ({keep.size} samples, lift-off at {x_true * 1e3:.4f} mm)")


if __name__ == "__main__":
    make_segment()
    sys.exit(0)
