"""The block-wise fast paths of issue 7's throughput work give the same numbers whatever the block size.

A result that changed with the internal chunking would be a bug: these tests run each block-wise
scan at block sizes from 1 sample up and require *identical* results (no tolerance: every block
size evaluates the same floating-point operations on the same samples).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.estimation import force as force_module
from sensgrip.estimation import pose as pose_module
from sensgrip.estimation import stiffness as stiffness_module
from sensgrip.estimation.force import StageDynamics, estimate_force_with_uncertainty, slider_motion
from sensgrip.estimation.stiffness import find_turning_points


def _zigzag_by_sample(y: np.ndarray, h: float) -> tuple[list[int], int]:
    """The turning-point rule of find_turning_points written sample by sample (the oracle)."""
    hi = lo = y[0]
    direction, i = 0, 1
    while i < y.size:
        hi, lo = max(hi, y[i]), min(lo, y[i])
        if y[i] - lo > h:
            direction, ext, ext_i = 1, y[i], i
            break
        if hi - y[i] > h:
            direction, ext, ext_i = -1, y[i], i
            break
        i += 1
    if direction == 0:
        return [], 0
    first, turns = direction, []
    for j in range(i + 1, y.size):
        v = y[j]
        if (v > ext) if direction > 0 else (v < ext):
            ext, ext_i = v, j
        elif (ext - v if direction > 0 else v - ext) > h:
            turns.append(ext_i)
            direction, ext, ext_i = -direction, v, j
    return turns, first


@pytest.mark.parametrize("block", [1, 2, 7, 4096])
def test_turning_points_match_the_sample_loop_at_any_block(monkeypatch, block) -> None:
    """Quantised random walks (ties everywhere, as on a 1 um encoder) and noisy sines, seeded."""
    monkeypatch.setattr(stiffness_module, "_ZIGZAG_BLOCK", block)
    rng = np.random.default_rng(11)
    for trial in range(150):
        n = int(rng.integers(2, 800))
        if trial % 2:
            y = np.cumsum(rng.integers(-2, 3, size=n)).astype(float)
            h = float(rng.integers(0, 5))
        else:
            y = np.round(30.0 * np.sin(np.linspace(0.0, rng.uniform(1.0, 30.0), n)) + rng.normal(0.0, 2.0, n))
            h = float(rng.integers(0, 8))
        assert stiffness_module._zigzag(y, h) == _zigzag_by_sample(y, h)
    y = np.array([0.0, 1.0, 1.0, 0.0, 0.0, 1.0])  # a tie at the top: the first sample of the maximum turns
    assert find_turning_points(y, 0.5).tolist() == [1, 3]


def test_force_estimate_with_dynamics_does_not_depend_on_the_block(monkeypatch, stage_calibration) -> None:
    """F^ and sigma with the stage dynamics: blocks of 1, 333 samples and the default, bit for bit;
    slider_motion is the same filter."""

    cal = dataclasses.replace(stage_calibration,
                              dynamics=StageDynamics(moving_mass=0.05, damping=3.0, rel_uncertainty=0.1))
    rng = np.random.default_rng(4)
    n = 5000
    t = np.arange(n) * 1e-3
    x = 1e-3 * np.sin(np.linspace(0.0, 12.0, n)) + np.round(rng.normal(0.0, 1e-6, n), 6)
    i = 0.3 + 0.1 * np.cos(np.linspace(0.0, 12.0, n))
    want = estimate_force_with_uncertainty(cal, i, x, t)
    v, a = slider_motion(t, x)
    for block in (1, 333):
        monkeypatch.setattr(force_module, "_STEP_BLOCK", block)
        got = estimate_force_with_uncertainty(cal, i, x, t)
        assert np.array_equal(got.force, want.force) and np.array_equal(got.sigma, want.sigma)
        v2, a2 = slider_motion(t, x)
        assert np.array_equal(v2, v) and np.array_equal(a2, a)


@pytest.mark.parametrize("block", [1, 3, 1 << 18])
def test_path_runs_and_the_path_check_do_not_depend_on_the_block(monkeypatch, block) -> None:
    monkeypatch.setattr(pose_module, "_SCAN_BLOCK", block)
    codes = np.repeat(np.array([1, -1, 1, 1, -1]), [3, 1, 4, 2, 5])
    assert pose_module.path_runs(codes) == [(0, 3, 1), (3, 4, -1), (4, 10, 1), (10, 15, -1)]
    assert pose_module.path_runs(np.array([-1])) == [(0, 1, -1)]
    assert pose_module._is_path_code(codes)
    bad = codes.copy()
    bad[-1] = 0
    assert not pose_module._is_path_code(bad)
