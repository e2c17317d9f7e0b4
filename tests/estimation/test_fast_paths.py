"""The throughput fast paths of issue 7 against their plain forms.

Each fast path replaces a computation by a cheaper one with the same result: the hinge profile of
the breakpoint search by a Schur-complement pass over several segments at once, the short window's
x' of the stage-dynamics correction by dot products at the few samples that blend it in, a
releasing branch's speed by a bound when even its fastest lag is slow.  Each is checked here
against the plain computation (a least-squares fit per candidate, the convolution over the whole
log, the sort), on seeded data.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.estimation import force as force_module
from sensgrip.estimation import pose as pose_module
from sensgrip.estimation.clock import fit_log_clock


def _hinge_by_lstsq(u: np.ndarray, y: np.ndarray, w: np.ndarray, lo: int, hi: int, degree: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """RSS and coefficients of ``polynomial + delta (u - c)+`` per candidate c, each by its own lstsq (the oracle)."""
    us, ys, sw = u[lo:hi], y[lo:hi], np.sqrt(w[lo:hi])
    cand = np.arange(pose_module.MIN_SEGMENT_BINS, us.size - pose_module.MIN_SEGMENT_BINS)
    rss, coefs = [], []
    for j in cand:
        a = np.column_stack([us**k for k in range(degree + 1)] + [np.maximum(us - us[j], 0.0)])
        beta, *_ = np.linalg.lstsq(a * sw[:, None], ys * sw, rcond=None)
        rss.append(float(np.sum(((ys - a @ beta) * sw) ** 2)))
        coefs.append(beta)
    return np.array(rss), np.array(coefs)


def _path_bins(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A kinked force on a displacement grid, as the breakpoint search bins one: (u [-], F [N], counts)."""
    rng = np.random.default_rng(seed)
    u = np.sort(rng.uniform(0.0, 1.0, n))
    y = 0.3 * u + 2.0 * np.maximum(u - 0.55, 0.0) + rng.normal(0.0, 2e-3, n)
    return u, y, rng.integers(1, 12, n).astype(float)


@pytest.mark.parametrize("degree", [1, 2])
def test_hinge_profiles_are_the_least_squares_fits(monkeypatch, degree) -> None:
    """Every candidate's RSS and coefficients equal those of its own least-squares fit.

    Tolerances: the oracle's lstsq and the Schur complement differ by round-off amplified by the
    normal equations' condition (~1e4 for a line on a segment of 0.05 of [0, 1]): 1e-7 relative on
    the RSS (itself a difference of sums ~1e3 times larger), 1e-6 absolute on coefficients of order 1.
    Degree 2 takes the general solve (the straight line's 2 x 2 block is inverted by its adjugate)."""
    monkeypatch.setattr(pose_module, "POLY_DEGREE", degree)
    u, y, w = _path_bins(3, 400)
    segments = [(0, 60), (100, 180), (170, 250), (330, 400), (390, 400)]  # the last too short for a candidate
    profiles = pose_module._hinge_profiles(u, y, w, segments)
    for (lo, hi), (cand, rss, delta, coef) in zip(segments, profiles, strict=True):
        want_rss, want_coef = _hinge_by_lstsq(u, y, w, lo, hi, degree)
        assert np.array_equal(cand, lo + np.arange(pose_module.MIN_SEGMENT_BINS, hi - lo - pose_module.MIN_SEGMENT_BINS))
        np.testing.assert_allclose(rss, want_rss, rtol=1e-7)
        np.testing.assert_allclose(coef, want_coef.reshape(coef.shape), rtol=0, atol=1e-6)
        np.testing.assert_array_equal(delta, coef[:, -1])


def test_hinge_profiles_of_a_batch_are_those_of_each_segment() -> None:
    """Profiling segments together gives each segment's profile alone (the padding weighs nothing).

    Tolerance: the suffix sums are the same, but a segment padded to a longer one's width has its
    totals summed in another grouping (numpy's pairwise sum), ~1e-16 relative; the RSS is a
    difference ~1e3 times smaller than its terms and passes through a 2 x 2 block of condition
    ~1e3, so 1e-9 relative (seen: 7e-12)."""
    u, y, w = _path_bins(5, 300)
    segments = [(0, 80), (40, 120), (200, 300), (150, 231)]
    together = pose_module._hinge_profiles(u, y, w, segments)
    for seg, batch in zip(segments, together, strict=True):
        alone = pose_module._hinge_profile(u, y, w, *seg)
        for a, b in zip(alone, batch, strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12)


def test_singular_segment_gets_no_fit() -> None:
    """A segment whose bins all sit at one position has a singular polynomial block: no candidate is
    fitted (RSS inf, coefficients 0), as the batched solve of the whole systems refused one, and
    the other segments of the batch keep their fits."""
    u, y, w = _path_bins(7, 200)
    u = u.copy()
    u[100:150] = 0.5
    flat, fine = pose_module._hinge_profiles(u, y, w, [(100, 150), (0, 60)])
    assert np.all(np.isinf(flat[1])) and not np.any(flat[3])
    assert np.all(np.isfinite(fine[1]))


def _short_filter(t: np.ndarray, x: np.ndarray) -> force_module._Motion:
    return force_module._motion_filter(t, x, force_module.DYNAMICS_SHORT_WINDOW, fit_log_clock(t),
                                       force_module.DYNAMICS_SHORT_ORDER)


def _dot_roundoff(t: np.ndarray, x: np.ndarray) -> float:
    """Round-off bound of a window's x' [m/s]: 10 ulps of its largest terms, sum |taps| max |X| (the
    terms cancel to x', so its own size is no measure)."""
    taps = _short_filter(t, x).blocks[0][2].taps_v
    return 10.0 * np.finfo(float).eps * float(np.sum(np.abs(taps))) * float(np.max(np.abs(x)))


@pytest.mark.parametrize("gaps", [False, True])
def test_velocity_at_samples_is_the_convolutions(gaps) -> None:
    """x' at chosen samples (interior, within a half-window of the log's and of each gap's ends, a
    block shorter than the window) equals the whole log's convolution to round-off: the same dot
    products summed in another order (:func:`_dot_roundoff`)."""
    rng = np.random.default_rng(2)
    t = np.arange(20000) * 1e-3
    if gaps:
        keep = np.ones(t.size, dtype=bool)
        keep[[*range(5000, 5100), *range(9000, 9003), *range(12000, 12010), *range(12015, 12030)]] = False
        t = t[keep]
    x = np.cumsum(rng.normal(0.0, 1e-6, t.size))
    motion = _short_filter(t, x)
    assert len(motion.blocks) == (5 if gaps else 1)
    full = force_module._motion_block(x, motion, 0, x.size, acceleration=False)[0]
    samples = np.unique(np.r_[rng.choice(x.size, 3000, replace=False), np.arange(15), np.arange(x.size - 15, x.size),
                              np.arange(4980, 5020), np.arange(11990, 12040)])
    got = force_module._velocity_at(x, motion, samples)
    np.testing.assert_allclose(got, full[samples], rtol=0, atol=_dot_roundoff(t, x))


def test_resolved_motion_blends_alike_window_by_window_and_by_convolution(monkeypatch) -> None:
    """The short window's x' formed at the blended samples only (the sparse path) and by its
    convolution over the block (the dense one) give the same motion to round-off
    (:func:`_dot_roundoff`), and the same x'', unresolved motion and weights exactly (not read from x')."""
    rng = np.random.default_rng(4)
    t = np.arange(30000) * 1e-3
    x = 2e-3 * np.sin(0.5 * t) + 5e-6 * np.sin(2 * np.pi * 50 * t) * (t > 12) * (t < 14)
    x = np.round((x + rng.normal(0.0, 0.2e-6, t.size)) / 1e-6) * 1e-6  # the 1 um count
    level = np.full(t.size, 0.05)
    calls = []
    plain = force_module._velocity_at
    monkeypatch.setattr(force_module, "_velocity_at", lambda *a: calls.append(a[2].size) or plain(*a))
    monkeypatch.setattr(force_module, "_DENSE_BLEND", 2.0)  # never dense
    sparse = force_module.resolved_motion(t, x, level)
    assert calls  # the blended samples' windows were read
    monkeypatch.setattr(force_module, "_DENSE_BLEND", -1.0)  # always dense
    dense = force_module.resolved_motion(t, x, level)
    assert len(calls) == 1  # not on the dense path
    share = np.count_nonzero(dense.weight) / t.size
    assert 0.0 < share < 0.5  # both paths have samples to blend, and samples left alone
    np.testing.assert_allclose(sparse.velocity, dense.velocity, rtol=0, atol=_dot_roundoff(t, x))
    for name in ("acceleration", "unresolved", "weight", "at_rest"):
        np.testing.assert_array_equal(getattr(sparse, name), getattr(dense, name))


@pytest.mark.parametrize("speed_mm_s", [0.5, 1.5, 2.5, 6.0, 20.0])
def test_release_window_is_the_median_speeds(speed_mm_s) -> None:
    """The release window with its no-sort bound equals the rule's own form, ``interval`` or the
    travel of RELEASE_WINDOW_TIME at the travel-weighted median speed, capped (identical: the bound
    only skips the sort when the rule's maximum is the interval whatever the median)."""
    rng = np.random.default_rng(int(speed_mm_s * 10))
    t = np.arange(4000) * 1e-3
    x = -speed_mm_s * 1e-3 * t + np.round(rng.normal(0.0, 0.3e-6, t.size) / 1e-6) * 1e-6
    x[1500:1700] = x[1500]  # a stand, which travels nothing
    for interval in (0.1e-3, 0.2e-3, 0.8e-3):
        window = max(interval, pose_module.RELEASE_WINDOW_TIME * pose_module._pass_speed(t, x))
        want = (min(window, pose_module.RELEASE_MAX_WINDOW), window > pose_module.RELEASE_MAX_WINDOW)
        assert pose_module._release_window(t, x, interval) == want
