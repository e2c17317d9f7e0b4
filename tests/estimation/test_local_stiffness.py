"""Local-regression drive stiffness against eq 21 on analytic fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.local_stiffness import local_drive_stiffness
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness

INTERVAL = 0.2e-3
X = np.linspace(0.0, 4e-3, 40_000)  # 4 mm at 0.1 um per sample, like a slow Experiment-2 pass


def test_quadratic_force_gives_the_exact_tangent_slope():
    """F = 250 X + 3e4 X^2: the local line through a symmetric window has the tangent slope 250 + 6e4 X."""
    f = 250.0 * X + 3.0e4 * X**2
    res = local_drive_stiffness(f, X, INTERVAL)
    # binning on 5 um cells and the kernel's asymmetry at bin level leave < 0.1 N/m
    np.testing.assert_allclose(res.k, 250.0 + 6.0e4 * res.x, rtol=0, atol=0.1)
    assert res.x.min() >= X.min() + INTERVAL / 2 - 5e-6 and res.x.max() <= X.max() - INTERVAL / 2 + 5e-6


def test_white_noise_on_the_force_is_three_times_lower_than_eq21():
    """k = 400 N/m with 5 mN white force noise: the noise of the estimate drops >= 3x against eq 21."""
    rng = np.random.default_rng(1)
    f = 400.0 * X + rng.normal(0.0, 5e-3, X.size)
    local = local_drive_stiffness(f, X, INTERVAL)
    eq21 = drive_stiffness(f, X, INTERVAL, direction=BranchDirection.CLAMPING)
    ratio = np.std(eq21.k - 400.0) / np.std(local.k - 400.0)
    assert ratio >= 3.0
    assert np.median(local.sigma) == pytest.approx(np.std(local.k - 400.0), rel=0.5)  # sigma tracks the spread


def test_a_kink_is_spread_over_no_more_travel_than_eq21_plus_0p05_mm():
    """Slope 200 -> 1000 N/m at 2 mm: the 10-90 % rise of the estimate is no wider than eq 21's + 0.05 mm."""
    f = 200.0 * X + 800.0 * np.maximum(X - 2e-3, 0.0)

    def width(x, k):
        return x[np.argmax(k > 200 + 0.9 * 800)] - x[np.argmax(k > 200 + 0.1 * 800)]

    local = local_drive_stiffness(f, X, INTERVAL)
    eq21 = drive_stiffness(f, X, INTERVAL, direction=BranchDirection.CLAMPING)
    assert width(local.x, local.k) <= width(eq21.x_centre, eq21.k) + 0.05e-3


def test_releasing_branch_gives_the_same_stiffness():
    f = 300.0 * X
    res = local_drive_stiffness(f[::-1], X[::-1], INTERVAL)
    assert res.direction == BranchDirection.RELEASING
    np.testing.assert_allclose(res.k, 300.0, rtol=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(InputError, match=r"spans only .* less than interval"):
        local_drive_stiffness(X[:100], X[:100], INTERVAL)
    with pytest.raises(InputError, match=r"grid_step .* must be at most interval / 4"):
        local_drive_stiffness(X, X, INTERVAL, grid_step=INTERVAL)
    with pytest.raises(InputError, match=r"kernel must be one of"):
        local_drive_stiffness(X, X, INTERVAL, kernel="gauss")
