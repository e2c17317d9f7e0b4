"""Local-regression drive stiffness against eq 21 on analytic fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.local_stiffness import local_drive_stiffness, without_periodic_error
from sensgrip.estimation.periodic_error import find_periods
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
    with pytest.raises(InputError, match=r"periodic must be one of"):
        local_drive_stiffness(X, X, INTERVAL, periodic="always")


# -- a position-periodic reading error (sensgrip.estimation.periodic_error) ------------------------

K_GUIDE = 600.0  # [N/m] order of the stage's guide stiffness: eq 19's F^ moves by -K e with X's error e
X6 = np.linspace(0.0, 6e-3, 30_000)  # a 6 mm pass at 0.2 um per sample


def _periodic_log(rng: np.random.Generator, periods: tuple[float, float] = (0.3e-3, 0.15e-3)):
    """F = 250 X + 2e4 X^2 read through a position error of two sinusoids whose amplitude drifts 3x.

    The periods are deliberately not the twin's (0.25 / 0.125 mm), so nothing here is tuned to it.
    """
    envelope = 0.5 + X6 / 4e-3  # amplitude grows along the stroke, as with a rising coil current
    e = envelope * (3e-6 * np.sin(2 * np.pi * X6 / periods[0] + 0.7) + 1.5e-6 * np.sin(2 * np.pi * X6 / periods[1] + 2.0))
    x_read = np.round((X6 + e + rng.normal(0.0, 0.2e-6, X6.size)) / 1e-6) * 1e-6  # 1 um counts
    f_hat = 250.0 * X6 + 2.0e4 * X6**2 - K_GUIDE * e
    return f_hat, x_read


def test_a_periodic_position_error_is_found_and_removed():
    """Periods found from the data; the noise about the true slope drops >= 3x against eq 21 (and the plain fit)."""
    rng = np.random.default_rng(7)
    f_hat, x_read = _periodic_log(rng)
    eq21 = drive_stiffness(f_hat, x_read, INTERVAL, direction=BranchDirection.CLAMPING)
    auto = local_drive_stiffness(f_hat, x_read, INTERVAL)
    plain = local_drive_stiffness(f_hat, x_read, INTERVAL, periodic="none")

    def noise(x, k):  # about the true tangent slope, away from the ends (window truncation)
        m = (x > 0.6e-3) & (x < 5.4e-3)
        return float(np.std(k[m] - (250.0 + 4.0e4 * x[m])))

    n_eq, n_auto, n_plain = noise(eq21.x_centre, eq21.k), noise(auto.x, auto.k), noise(plain.x, plain.k)
    # the figure, on a disturbance unlike the twin's (measured: 26 vs 0.06 N/m, a ratio of ~450)
    assert n_eq / n_auto >= 3.0
    # the removal does it, not the smoothing: a 0.3 mm ripple passes the plain 0.2 mm window (43 N/m,
    # worse than eq 21); 10x leaves room for another noise draw
    assert n_plain / n_auto >= 10.0


def test_find_periods_recovers_the_periods_and_rejects_a_smooth_curve():
    """Two lines in F^ on a 5 um grid: periods within 1 % (FFT x8 padding + interpolation); a kink gives none."""
    step = 5e-6
    c = (np.arange(1200) + 0.5) * step  # 6 mm
    occupied = np.ones(c.size, dtype=bool)
    rng = np.random.default_rng(3)
    f = 250.0 * c + 800.0 * np.maximum(c - 3e-3, 0.0) + 2e-3 * np.sin(2 * np.pi * c / 0.3e-3) \
        + 1.5e-3 * np.sin(2 * np.pi * c / 0.11e-3 + 1.0) + rng.normal(0.0, 0.3e-3, c.size)
    periods = find_periods(c, f, occupied, step, min_period=0.05e-3, max_period=0.5e-3, window=1e-3)
    assert periods.size >= 2
    np.testing.assert_allclose(np.sort(periods[:2]), [0.11e-3, 0.3e-3], rtol=0.01)
    kink = 250.0 * c + 800.0 * np.maximum(c - 3e-3, 0.0)  # contact physics: not periodic
    assert find_periods(c, kink, occupied, step, min_period=0.05e-3, max_period=0.5e-3, window=1e-3).size == 0


def test_periodic_removal_does_not_widen_a_kink():
    """Slope 200 -> 1000 N/m at 3 mm under the periodic error: the rise is still within eq 21's + 0.05 mm."""
    rng = np.random.default_rng(11)
    f_hat, x_read = _periodic_log(rng)
    kink = 800.0 * np.maximum(X6 - 3e-3, 0.0)
    f_true = 200.0 * X6 + kink

    def width(x, k):
        return x[np.argmax(k > 200 + 0.9 * 800)] - x[np.argmax(k > 200 + 0.1 * 800)]

    # noise-free: the removal must find nothing to remove in a kink
    local = local_drive_stiffness(f_true, X6, INTERVAL)
    eq21 = drive_stiffness(f_true, X6, INTERVAL, direction=BranchDirection.CLAMPING)
    assert width(local.x, local.k) <= width(eq21.x_centre, eq21.k) + 0.05e-3
    # with the periodic error the removed ripple must not eat the step: the level 0.3 mm after it holds
    res = local_drive_stiffness(f_hat - 250.0 * X6 - 2.0e4 * X6**2 + f_true, x_read, INTERVAL)
    after = (res.x > 3.3e-3) & (res.x < 3.6e-3)
    assert abs(float(np.median(res.k[after])) - 1000.0) < 30.0  # 3 % of the level: residual ripple + noise


def test_without_periodic_error_keeps_a_smooth_force_and_removes_a_ripple():
    """Contract for other consumers of F^(X): smooth in, the same out; a ripple in, >= 10x less ripple out."""
    quadratic = 250.0 * X6 + 2.0e4 * X6**2  # no periodic part: nothing found, the input returned
    np.testing.assert_array_equal(without_periodic_error(quadratic, X6, INTERVAL), quadratic)
    smooth = quadratic  # (a strong kink in the same branch can hide a ripple this weak: see periodic_error)
    ripple = 2e-3 * (0.5 + X6 / 4e-3) * np.sin(2 * np.pi * X6 / 0.27e-3)
    rng = np.random.default_rng(5)
    noise = rng.normal(0.0, 0.2e-3, X6.size)
    cleaned = without_periodic_error(smooth + ripple + noise, X6, INTERVAL)
    inner = (X6 > 0.6e-3) & (X6 < 5.4e-3)  # the sliding 1 mm fit is truncated at the ends
    left = cleaned - smooth - noise
    # measured ~0.02 mN rms left of a 1.8 mN rms ripple; 10x is the contract
    assert np.std(left[inner]) <= 0.1 * np.std(ripple[inner])
