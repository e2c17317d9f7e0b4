"""The end of clamping, where ``analyze`` reports the contact forces, lies on the pass they were read on.

A 1.5-period Experiment-2 log starts at the bias current: its first clamping pass starts part-way
(in contact on a 93 mm disk, with hinges that rested before the run) and reaches the same end of the
stroke as the full pass from the open gripper, which holds the detected touch and lock.  The end of
clamping used to be the first sample of largest X over every clamping pass, so on the twin's seed 23
it fell on the part-way pass, and the forces there were split by the lock and hinge factor of the
other pass (proximal 4.9 % off its truth against 3 % at the lock's own pass).
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.estimation.analyze import _end_of_clamping, analyze
from sensgrip.estimation.pose import Path, Pose, path_runs
from sensgrip.design.loader import load_design
from sensgrip.experiments import Grasp, run
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM

#: the twin seed and disk of the case found by benchmarks/estimation_figures.py (stop 26)
SEED, DIAMETER_MM = 23, 93.0


def test_the_pass_holding_the_given_sample_sets_the_end_of_clamping() -> None:
    # two clamping passes to the same largest X (the first one part-way), a releasing pass between
    x = np.r_[np.linspace(2.0, 4.0, 5), np.linspace(3.9, -1.0, 5), np.linspace(-0.9, 4.0, 7)] * MM
    codes = np.r_[np.ones(5), -np.ones(5), np.ones(7)].astype(np.int8)
    assert _end_of_clamping(x, codes) == 4  # no sample given: the first of largest X, as before
    assert _end_of_clamping(x, codes, within=12) == 16  # the second pass's end, where sample 12 lies
    assert _end_of_clamping(x, codes, within=7) == 4  # a releasing sample names no pass: the plain rule
    assert _end_of_clamping(x, -np.ones(x.size, dtype=np.int8)) is None


@pytest.fixture(scope="module")
def result(twin_backend, stage_calibration):
    log = run(Grasp(diameter=DIAMETER_MM * MM, periods=1.5), twin_backend, seed=SEED)
    return analyze(log, stage_calibration, design=GripperModel(load_design("nylon")))


def test_the_contact_forces_are_reported_at_the_end_of_the_locks_pass(result) -> None:
    x, codes = result.position, result.pose.path
    lock = result.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    assert lock is not None, result.notes
    clamping = [(a, b) for a, b, c in path_runs(codes) if c > 0]
    held = next((a, b) for a, b in clamping if a <= lock.index < b)
    others = [(a, b) for a, b in clamping if (a, b) != held]
    # the case needs an earlier pass reaching the same end of the stroke (to the encoder's count),
    # or the old rule would have picked the lock's pass anyway and this test could not fail
    assert any(a < held[0] and float(x[a:b].max()) >= float(x[held[0]:held[1]].max()) for a, b in others)
    k = result.end_of_clamping
    assert held[0] <= k < held[1]
    assert x[k] == x[held[0]:held[1]].max()
    assert result.contact_forces_at_end_of_clamping() is not None
