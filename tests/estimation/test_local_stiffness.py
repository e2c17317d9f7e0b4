"""Local-regression drive stiffness against eq 21 on analytic fixtures (and one twin log)."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.force import estimate_force_with_uncertainty
from sensgrip.estimation.local_stiffness import (
    KERNEL_SUPPORT_PER_INTERVAL,
    KERNELS,
    branch_periods,
    kernel_support,
    local_drive_stiffness,
    pooled_drive_stiffness,
    without_periodic_error,
)
from sensgrip.estimation.periodic_error import confirmed_lines, find_periods, pool_periods
from sensgrip.estimation.pose import label_paths
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness

INTERVAL = 0.2e-3
X = np.linspace(0.0, 4e-3, 40_000)  # 4 mm at 0.1 um per sample, like a slow Experiment-2 pass


@pytest.mark.parametrize("kernel", KERNELS)
def test_quadratic_force_gives_the_exact_tangent_slope(kernel):
    """F = 250 X + 3e4 X^2: the local line through a symmetric window has the tangent slope 250 + 6e4 X."""
    f = 250.0 * X + 3.0e4 * X**2
    res = local_drive_stiffness(f, X, INTERVAL, kernel=kernel)
    # binning on 5 um cells and the kernel's asymmetry at bin level leave < 0.1 N/m inside; at the
    # branch's end the outermost bin can hold a single sample (a lopsided window): 0.15 N/m measured
    np.testing.assert_allclose(res.k, 250.0 + 6.0e4 * res.x, rtol=0, atol=0.2)
    step = INTERVAL / 40  # the default grid
    a = (round(kernel_support(INTERVAL, kernel) / step - 0.5) + 0.5) * step  # the support in whole bins
    # a grid point is reported only with its whole window on the branch's bins (the last bin reaches
    # one step beyond the last sample)
    assert res.x.min() >= X.min() + a - 1e-9 and res.x.max() <= X.max() + step - a + 1e-9


def test_white_noise_matches_the_analytic_variance_ratio_against_eq21():
    """White force noise sigma on n samples per metre: eq 21's variance is 2 sigma^2 / L^2 (two samples
    L apart); the local line with the Epanechnikov kernel K = 1 - (u / a)^2 has
    sigma^2 int K^2 u^2 / (n (int K u^2)^2) = 15 sigma^2 / (7 n a^3).  So the std ratio is
    sqrt(14 n a^3 / (15 L^2)), ~30 here, far above the issue's 3x."""
    xs = np.linspace(0.0, 20e-3, 200_000)  # 20 mm at 0.1 um: ~100 independent local estimates
    n_per_m = (xs.size - 1) / (xs[-1] - xs[0])
    rng = np.random.default_rng(1)
    f = 400.0 * xs + rng.normal(0.0, 5e-3, xs.size)
    local = local_drive_stiffness(f, xs, INTERVAL)
    eq21 = drive_stiffness(f, xs, INTERVAL, direction=BranchDirection.CLAMPING)
    a = (round(kernel_support(INTERVAL) / (INTERVAL / 40) - 0.5) + 0.5) * INTERVAL / 40  # the binned support
    analytic = np.sqrt(14.0 * n_per_m * a**3 / (15.0 * INTERVAL**2))
    ratio = np.std(eq21.k - 400.0) / np.std(local.k - 400.0)
    # ~100 independent local values: their std is known to ~7 %; 20 % leaves 3 sigma
    assert ratio == pytest.approx(analytic, rel=0.2)
    assert np.median(local.sigma) == pytest.approx(np.std(local.k - 400.0), rel=0.2)  # sigma tracks the spread


def _kink_width(x, k, low=200.0, step=800.0):
    return x[np.argmax(k > low + 0.9 * step)] - x[np.argmax(k > low + 0.1 * step)]


@pytest.mark.parametrize("kernel", KERNELS)
def test_a_kink_is_spread_as_eq21_spreads_it(kernel):
    """Slope 200 -> 1000 N/m at 2 mm: eq 21's 10-90 % rise is 0.8 L (a ramp over L); the kernel's support is
    set so that the local slope's rise is the same (KERNEL_SUPPORT_PER_INTERVAL), far inside the issue's
    eq 21 + 0.05 mm."""
    f = 200.0 * X + 800.0 * np.maximum(X - 2e-3, 0.0)
    local = local_drive_stiffness(f, X, INTERVAL, kernel=kernel)
    eq21 = drive_stiffness(f, X, INTERVAL, direction=BranchDirection.CLAMPING)
    w_eq21 = _kink_width(eq21.x_centre, eq21.k)
    assert w_eq21 == pytest.approx(0.8 * INTERVAL, abs=1e-6)  # eq 21 on 0.1 um samples
    # the support rounded to whole 5 um bins and the width read on the 5 um grid: two grid steps
    assert abs(_kink_width(local.x, local.k) - w_eq21) <= 2 * INTERVAL / 40
    assert _kink_width(local.x, local.k) <= w_eq21 + 0.05e-3


def test_the_kernel_is_wider_than_the_interval_and_the_support_is_checked():
    """The support a is 0.789 L (Epanechnikov): the estimate reads 1.58 L of travel, more than eq 21's L."""
    assert kernel_support(INTERVAL) == pytest.approx(KERNEL_SUPPORT_PER_INTERVAL["epanechnikov"] * INTERVAL)
    assert 2.0 * kernel_support(INTERVAL) > INTERVAL
    with pytest.raises(InputError, match=r"kernel must be one of"):
        kernel_support(INTERVAL, "gauss")


def test_releasing_branch_gives_the_same_stiffness():
    f = 300.0 * X
    res = local_drive_stiffness(f[::-1], X[::-1], INTERVAL)
    assert res.direction == BranchDirection.RELEASING
    np.testing.assert_allclose(res.k, 300.0, rtol=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(InputError, match=r"spans only .* less than the window's support"):
        local_drive_stiffness(X[:100], X[:100], INTERVAL)
    short = X[X < 1.5 * INTERVAL]  # longer than the interval, shorter than the 1.58-interval support
    with pytest.raises(InputError, match=r"spans only .* support .*1.58 x interval"):
        local_drive_stiffness(short, short, INTERVAL)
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


def test_the_removal_keeps_helping_just_before_a_kink():
    """Slope +800 N/m at 3 mm under the periodic error: on the 0.5 mm before the kernel reaches the kink,
    the sliding periodic fit's windows that hold the kink are not fitted (MISFIT_RATIO), so their
    coefficients come from the fitted neighbours; the rms error there stays well below the plain
    regression's.  Measured 4.1 vs 22 N/m (0.18); without that guard the kink leaks into the
    sinusoids and the removal gives 16.7 N/m (0.75)."""
    rng = np.random.default_rng(0)
    f_hat, x_read = _periodic_log(rng)
    f_hat = f_hat + 800.0 * np.maximum(X6 - 3e-3, 0.0)
    a = kernel_support(INTERVAL)

    def rms_before_kink(res):
        near = (res.x > 3e-3 - a - 0.5e-3) & (res.x < 3e-3 - a)
        return float(np.sqrt(np.mean((res.k[near] - (250.0 + 4.0e4 * res.x[near])) ** 2)))

    auto = rms_before_kink(local_drive_stiffness(f_hat, x_read, INTERVAL))
    plain = rms_before_kink(local_drive_stiffness(f_hat, x_read, INTERVAL, periodic="none"))
    assert auto <= 0.4 * plain  # halfway between the guarded 0.18 and the unguarded 0.75


def test_a_smooth_spectral_bump_is_not_taken_for_a_line():
    """Noise-free contact physics (a kink at 6 mm, a quadratic stiffening from 7 mm): the moving trend's
    side lobes leave a broad bump near 0.43 mm in the periodogram that stands 20x over its local floor
    but is as high 1.5 lobes beside its top; LINE_SHOULDER_RATIO rejects it (before that test it was
    taken for a line, as on the twin's logs at 0.37-0.48 mm)."""
    step = 5e-6
    c = (np.arange(1600) + 0.5) * step  # 8 mm
    f = 250.0 * c + 800.0 * np.maximum(c - 6e-3, 0.0) + 3e4 * np.maximum(c - 7e-3, 0.0) ** 2
    periods = find_periods(c, f, np.ones(c.size, dtype=bool), step, min_period=0.05e-3, max_period=0.5e-3,
                           window=1e-3)
    assert not np.any((periods > 0.3e-3) & (periods < 0.5e-3))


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


def test_without_periodic_error_over_a_span_removes_it_there_only():
    """``span``: the periods found on the whole branch, the ripple removed from the stretch alone."""
    smooth = 250.0 * X6 + 2.0e4 * X6**2
    ripple = 2e-3 * (0.5 + X6 / 4e-3) * np.sin(2 * np.pi * X6 / 0.27e-3)
    noise = np.random.default_rng(5).normal(0.0, 0.2e-3, X6.size)
    f = smooth + ripple + noise
    lo, hi = 2.0e-3, 4.0e-3
    cleaned = without_periodic_error(f, X6, INTERVAL, span=(lo, hi))
    outside = (X6 < lo) | (X6 > hi)
    np.testing.assert_array_equal(cleaned[outside], f[outside])  # untouched, exactly
    # a whole 1 mm fit window of the span about each sample: the same >= 10x as the whole branch's removal
    inner = (X6 > lo + 0.5e-3) & (X6 < hi - 0.5e-3)
    assert np.std((cleaned - smooth - noise)[inner]) <= 0.1 * np.std(ripple[inner])


@pytest.mark.parametrize("span", [(4e-3, 2e-3), (float("nan"), 1e-3), (1e-3,), "ab"])
def test_without_periodic_error_refuses_a_bad_span(span):
    with pytest.raises(InputError, match="span"):
        without_periodic_error(250.0 * X6, X6, INTERVAL, span=span)


# -- a twin log: the figure on one rig ------------------------------------------------------

def test_on_a_twin_log_the_noise_is_three_times_lower_than_eq21(stage_calibration, grasp_log_92):
    """Issue 7's figure on one seed (benchmarks/estimation_figures.py scores 20): each method on the log
    against itself on the noise-free reference log (true X, the same noise-free commanded current), so
    the true stiffness's shape and F^'s own slope error cancel and what is left is the measurement
    noise's effect.  Window: the no-contact clamping pass, X from 0 to the first touch - 0.3 mm."""
    cal = stage_calibration
    log = grasp_log_92
    x, xt = log.channel("x_act_m"), log.ground_truth("true_x_act_m")
    i = log.channel(cal.current_channel)
    codes = label_paths(x)
    cut = np.flatnonzero(np.diff(codes)) + 1
    runs = [(a, e) for a, e in zip(np.r_[0, cut], np.r_[cut, codes.size]) if codes[a] == 1]
    a, e = max(runs, key=lambda r: float(np.ptp(x[r[0]:r[1]])))
    touch = (log.ground_truth("true_f_proximal_n")[a:e] > 0) | (log.ground_truth("true_f_proximal_l_n")[a:e] > 0)
    x_end = float(x[a:e][np.argmax(touch)]) - 0.3e-3
    f = estimate_force_with_uncertainty(cal, i, x, log.time).force[a:e]
    xr = xt[a:e] + float(np.median(x[a:e] - xt[a:e]))  # the reference in the reading's coordinate
    fr = estimate_force_with_uncertainty(cal, i, xt, log.time).force[a:e]
    eq = drive_stiffness(f, x[a:e], INTERVAL, direction=BranchDirection.CLAMPING)
    eq_ref = drive_stiffness(fr, xr, INTERVAL, direction=BranchDirection.CLAMPING)
    loc = local_drive_stiffness(f, x[a:e], INTERVAL)
    loc_ref = local_drive_stiffness(fr, xr, INTERVAL, periodic="none")
    m1 = (eq.x_centre - INTERVAL / 2 >= 0.0) & (eq.x_centre + INTERVAL / 2 <= x_end)
    m2 = (loc.x - INTERVAL / 2 >= 0.0) & (loc.x + INTERVAL / 2 <= x_end)
    noise_eq = np.std(eq.k[m1] - np.interp(eq.x_centre[m1], eq_ref.x_centre, eq_ref.k))
    noise_loc = np.std(loc.k[m2] - loc_ref.at(loc.x[m2]))
    # measured 2.4 vs 0.3 N/m (8x; 20-seed worst in the benchmark 7x): 3x is the target
    assert noise_eq / noise_loc >= 3.0


def test_confirmed_lines_need_two_branches_and_merge_within_rtol():
    """A line is confirmed by two branches (its period their median); one branch's line is not."""
    per_branch = [np.array([0.125e-3, 0.2498e-3, 0.0715e-3]), np.array([0.1251e-3, 0.2506e-3]), np.array([0.125e-3])]
    lines = confirmed_lines(per_branch)
    # 0.125 mm on three branches first, 0.25 mm on two; 0.0715 mm (one branch) left out
    np.testing.assert_allclose(lines, [0.125e-3, 0.2502e-3], rtol=0, atol=1e-12)


def test_pool_periods_keeps_the_branch_own_lines_first_and_adds_no_duplicate():
    own = np.array([0.125e-3, 0.0626e-3])
    pooled = pool_periods(own, np.array([0.1252e-3, 0.25e-3]))  # 0.1252 is the branch's 0.125 within 2 %
    np.testing.assert_array_equal(pooled, [0.125e-3, 0.0626e-3, 0.25e-3])
    assert pool_periods(np.arange(1, 7) * 1e-4, np.array([0.9e-3])).size == 6  # capped at MAX_COMPONENTS


def test_given_periods_are_fitted_as_the_branch_own_would_be():
    """periods=[P] removes a reading error of period P from the stiffness; periods=[] leaves it.

    F = k X + A sin(2 pi X / P) on a 3 mm branch (k = 200 N/m, A = 2 mN, P = 0.25 mm: the twin's
    coil-field line): the sinusoid's slope 2 pi A / P ~ 50 N/m survives a 0.2 mm window as a ripple
    of several N/m; fitted, only the sinusoid's leakage into the cubic trend is left.  Bounds: the
    removal takes the ripple's rms down at least 10x (measured ~100x) and the mean stays 200 N/m.
    """
    x = np.linspace(0.0, 3e-3, 6001)
    f = 200.0 * x + 2e-3 * np.sin(2 * np.pi * x / 0.25e-3)
    bare = local_drive_stiffness(f, x, 0.2e-3, periods=np.zeros(0))
    fitted = local_drive_stiffness(f, x, 0.2e-3, periods=np.array([0.25e-3]))
    assert np.std(fitted.k - 200.0) < 0.1 * np.std(bare.k - 200.0)
    assert np.mean(fitted.k) == pytest.approx(200.0, abs=0.5)
    with pytest.raises(InputError, match="periods are fitted with periodic='auto' only"):
        local_drive_stiffness(f, x, 0.2e-3, periodic="none", periods=np.array([0.25e-3]))
    with pytest.raises(InputError, match="periods must be positive finite lengths"):
        local_drive_stiffness(f, x, 0.2e-3, periods=np.array([-0.25e-3]))


def test_a_harmonic_next_to_its_target_is_not_refined_off_the_spectrum() -> None:
    """The binned branch of a twin grasp (seed 12, symmetric fingers, 92 mm; tests/data/README.md) whose
    harmonic stage took a bin that is not a local maximum of the spectrum: the parabolic refinement put
    that line at -78 um (a negative frequency) and analyze failed in the stiffness fit.  Every period
    found must lie in the searched band (a refined line moves by at most half a bin)."""
    from pathlib import Path

    data = np.load(Path(__file__).parents[1] / "data" / "periodic_harmonic_edge_bin.npz")
    periods = find_periods(data["centres"], data["mean_f"], data["occupied"], float(data["step"]),
                           min_period=float(data["min_period"]), max_period=float(data["max_period"]),
                           window=float(data["window"]), mean_x=data["mean_x"])
    assert periods.size >= 1
    # the band in frequency, widened by one bin of the padded periodogram either side
    assert np.all(np.isfinite(periods)) and np.all(periods > 0.9 * float(data["min_period"]))
    assert np.all(periods < 1.1 * float(data["max_period"]))


def _write_harmonic_edge_bin() -> None:
    """Regenerate tests/data/periodic_harmonic_edge_bin.npz: the first branch analyze bins on that grasp."""
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(here / "benchmarks"))
    import estimation_figures as ef  # the benchmark's rig: its calibration and symmetric-finger twin

    import sensgrip.estimation.local_stiffness as ls
    from sensgrip.estimation.analyze import analyze
    from sensgrip.experiments import Grasp, run

    cal = ef.calibrate_rig("default", ef.backend_for("default"), 12)
    log = run(Grasp(diameter=92 * 1e-3, periods=ef.PERIODS), ef.symmetric_backend(ef.backend_for("default")), seed=12)
    calls = []
    real = ls.find_periods
    ls.find_periods = lambda *a, **k: calls.append((a, k)) or real(*a, **k)
    try:
        analyze(log, cal)
    finally:
        ls.find_periods = real
    (centres, mean_f, occupied, step), k = calls[0]
    np.savez_compressed(here / "tests" / "data" / "periodic_harmonic_edge_bin.npz", centres=centres, mean_f=mean_f,
                        occupied=occupied, mean_x=k["mean_x"], step=step, min_period=k["min_period"],
                        max_period=k["max_period"], window=k["window"])


if __name__ == "__main__":
    _write_harmonic_edge_bin()


def test_pooled_drive_stiffness_is_the_per_branch_chain():
    """Three branches with a 0.25 mm ripple (two long enough to show it, one shorter that is given the
    pooled line): pooled_drive_stiffness bins each branch once, and must return exactly what
    local_drive_stiffness gives with the pooled periods (the same operations on the same bins)."""
    rng = np.random.default_rng(3)
    parts, runs, start = [], [], 0
    for lo, hi, n, code in ((0.0, 6e-3, 30_000, 1), (6e-3, 0.0, 30_000, -1), (0.0, 2.5e-3, 9_000, 1)):
        x = np.linspace(lo, hi, n)
        f = 250.0 * x + 2e-3 * np.sin(2 * np.pi * x / 0.25e-3) + rng.normal(0.0, 1e-3, n)
        parts.append((f, x))
        runs.append((start, start + n, code))
        start += n
    force = np.concatenate([p[0] for p in parts])
    position = np.concatenate([p[1] for p in parts])
    pooled = pooled_drive_stiffness(force, position, runs, INTERVAL)
    found = [branch_periods(force[a:b], position[a:b], INTERVAL) for a, b, _ in runs]
    lines = confirmed_lines(found)
    assert lines.size  # the fixture exercises the pooling
    for (a, b, code), own, res in zip(runs, found, pooled, strict=True):
        ref = local_drive_stiffness(force[a:b], position[a:b], INTERVAL, periods=pool_periods(own, lines),
                                    direction=BranchDirection.CLAMPING if code > 0 else BranchDirection.RELEASING)
        # bit for bit: one computation reached by two routes
        np.testing.assert_array_equal(res.x, ref.x)
        np.testing.assert_array_equal(res.k, ref.k)
        np.testing.assert_array_equal(res.sigma, ref.sigma)
        assert res.direction == ref.direction
    with pytest.raises(InputError, match="spans only"):
        pooled_drive_stiffness(force, position, [(0, 100, 1)], INTERVAL)


def test_window_sums_equal_the_direct_weighted_line_fits():
    """The regression's window sums (one FFT of the branch's bin rows, on F^ less the branch's straight
    line, local_stiffness._window_sums) give each grid point's weighted straight line through its bins:
    k and sigma as the module notes define them (step 2, the sandwich sigma), here summed window by
    window in long double.  A 20 N offset and an 800 N/m kink on 1 mN of noise: the residual sum of
    squares is ~1e-8 of the raw sums of F^2 there, the case the subtracted line is for."""
    rng = np.random.default_rng(7)
    xs = np.sort(rng.uniform(0.0, 6e-3, 30_000))
    f = 20.0 + 300.0 * xs + 800.0 * np.maximum(xs - 3e-3, 0.0) + rng.normal(0.0, 1e-3, xs.size)
    res = local_drive_stiffness(f, xs, INTERVAL, periodic="none")
    step = INTERVAL / 40
    half = round(kernel_support(INTERVAL) / step - 0.5)
    origin = xs.min()
    idx = np.floor((xs - origin) / step).astype(int)
    w = np.bincount(idx).astype(np.longdouble)
    mx = np.bincount(idx, weights=xs - origin) / np.maximum(w, 1)
    mf = np.bincount(idx, weights=f) / np.maximum(w, 1)
    offsets = np.arange(-half, half + 1)
    kern = (1.0 - (offsets / (half + 0.5)) ** 2).astype(np.longdouble)
    m = np.rint((res.x - origin) / step - 0.5).astype(int)  # the reported grid points' bins
    j = m[:, None] + offsets[None, :]
    kw = kern * w[j]
    xj, fj = mx[j].astype(np.longdouble), mf[j].astype(np.longdouble)
    xbar = np.sum(kw * xj, axis=1) / np.sum(kw, axis=1)
    fbar = np.sum(kw * fj, axis=1) / np.sum(kw, axis=1)
    dx = xj - xbar[:, None]
    sxx = np.sum(kw * dx * dx, axis=1)
    k = np.sum(kw * dx * (fj - fbar[:, None]), axis=1) / sxx
    rss = np.sum(kw * (fj - fbar[:, None] - k[:, None] * dx) ** 2, axis=1)
    s2 = rss / np.maximum(np.sum(kern * (w[j] > 0), axis=1) - 2.0, 1.0)
    sigma = np.sqrt(s2 * np.sum(kern * kern * w[j] * dx * dx, axis=1) / (sxx * sxx))
    # round-off only: the FFT's ~1e-16 of the branch's largest terms, 7e-12 N/m measured on k; sigma
    # (~0.34 N/m here) is a root of a residual sum ~1e-8 of the raw sums: 4e-9 relative measured (the
    # former direct sums on F^ itself, without the line taken out: 1e-5); a wrong term, a wrap-around
    # of the FFT or a missed bin would be off by far more
    np.testing.assert_allclose(res.k, k.astype(float), rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.sigma, sigma.astype(float), rtol=1e-7, atol=0)
