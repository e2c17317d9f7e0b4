"""III.H clamp/release shifts and per-pose stiffness; III.A repeatability, on synthetic data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.hysteresis import onset_shifts, pose_stiffness, repeatability
from sensgrip.mechanics import Pose


@dataclass(frozen=True)
class _Onset:  # the fields of est's ContactOnset that onset_shifts reads
    pose: Pose
    path: str
    x: float
    t: float
    uncertainty: float


def test_onset_shifts_pair_each_release_with_the_nearest_clamp() -> None:
    """Two periods with known shifts 0.5 mm (region I) and 0.05 mm (region II); a distal release
    without any distal clamp in the log is skipped."""
    on = [
        _Onset(Pose.FULL_CONTACT, "releasing", 5.1e-3, 0.5, 1e-6),  # nearest distal clamp is at 5 s
        _Onset(Pose.HALF_CONTACT, "clamping", 2.0e-3, 3.0, 3e-6),
        _Onset(Pose.FULL_CONTACT, "clamping", 5.0e-3, 5.0, 4e-6),
        _Onset(Pose.FULL_CONTACT, "releasing", 5.05e-3, 9.0, 3e-6),
        _Onset(Pose.HALF_CONTACT, "releasing", 2.5e-3, 12.0, 4e-6),
        _Onset(Pose.HALF_CONTACT, "clamping", 2.1e-3, 24.0, 3e-6),
        _Onset(Pose.HALF_CONTACT, "releasing", 2.6e-3, 33.0, 4e-6),
    ]
    shifts = onset_shifts(reversed(on))  # order of the input does not matter
    assert [s.pose for s in shifts] == [Pose.FULL_CONTACT, Pose.FULL_CONTACT, Pose.HALF_CONTACT, Pose.HALF_CONTACT]
    assert [s.shift for s in shifts] == pytest.approx([0.1e-3, 0.05e-3, 0.5e-3, 0.5e-3], abs=1e-12)
    assert shifts[2].uncertainty == pytest.approx(5e-6, rel=1e-12)  # 3 and 4 um in quadrature
    assert shifts[3].x_clamp == 2.1e-3
    assert onset_shifts([_Onset(Pose.FULL_CONTACT, "releasing", 5e-3, 1.0, 1e-6)]) == ()


def test_onset_shifts_refuse_a_bad_onset() -> None:
    with pytest.raises(InputError, match="path must be 'clamping' or 'releasing'"):
        onset_shifts([_Onset(Pose.HALF_CONTACT, "sideways", 1e-3, 0.0, 1e-6)])
    with pytest.raises(InputError, match="needs pose, path, x, t and uncertainty"):
        onset_shifts([object()])


def test_pose_stiffness_recovers_known_slopes() -> None:
    """Piecewise-linear F(X) with 200/600/3000 N/m clamping and 180/550/3000 N/m releasing, plus
    seeded 2 mN noise: each slope within 1 % (least squares over >= 1 mm of travel: the slope
    error is ~noise / (span sqrt(n)) ~ 1e-3 relative)."""
    rng = np.random.default_rng(3)
    xs, fs, ps, cs = [], [], [], []
    for clamp, slopes in ((True, (200.0, 600.0, 3000.0)), (False, (180.0, 550.0, 3000.0))):
        for pose, k, (a, b) in zip(Pose, slopes, ((0.0, 2e-3), (2e-3, 5e-3), (5e-3, 6e-3))):
            x = np.linspace(a, b, 800)
            x = x if clamp else x[::-1]
            xs.append(x)
            fs.append(k * x + rng.normal(0.0, 2e-3, x.size))
            ps.append(np.full(x.size, int(pose)))
            cs.append(np.full(x.size, clamp))
    res = pose_stiffness(np.concatenate(xs), np.concatenate(fs), np.concatenate(ps), np.concatenate(cs))
    got = {(r.pose, r.path): r.stiffness for r in res}
    for (clamp, slopes) in (("clamping", (200.0, 600.0, 3000.0)), ("releasing", (180.0, 550.0, 3000.0))):
        for pose, k in zip(Pose, slopes):
            assert got[(pose, clamp)] == pytest.approx(k, rel=0.01)


def test_pose_stiffness_refuses_a_non_boolean_path() -> None:
    with pytest.raises(InputError, match="clamping must be a boolean array"):
        pose_stiffness(np.arange(4.0), np.arange(4.0), np.zeros(4, int), np.ones(4))


def test_repeatability_half_range_of_known_offsets() -> None:
    """14 runs = one curve + per-run offsets in [-18, +18] um and [-8, +8] mN: the half-ranges
    are 18 um and 8 mN at every sample (exact up to rounding)."""
    t = np.linspace(0.0, 21.0, 2001)
    command = 0.5 + 0.9 * np.sin(0.3 * t)
    base_x, base_f = 4e-3 * command, 0.5 * command
    off_x = np.linspace(-18e-6, 18e-6, 14)
    off_f = np.linspace(8e-3, -8e-3, 14)
    res = repeatability(command, [base_x + o for o in off_x], [base_f + o for o in off_f])
    assert res.runs == 14
    np.testing.assert_allclose(res.position_spread, 18e-6, rtol=1e-9)
    assert res.max_force_spread == pytest.approx(8e-3, rel=1e-9)
    assert res.at_current[0.4] == pytest.approx((18e-6, 8e-3), rel=1e-9)


def test_repeatability_errors() -> None:
    c = np.linspace(0.0, 1.0, 10)
    with pytest.raises(InputError, match="at least two runs"):
        repeatability(c, [c], [c])
    with pytest.raises(InputError, match="never comes within"):
        repeatability(c, [c, c], [c, c], currents=(2.0,))


# -- relaxation -----------------------------------------------------------------------------------

def _relaxing_log(x_b: float, beta: float, tau: float, amplitude: float, rng: np.random.Generator,
                  noise: float = 0.0):
    """A sine of the slider over three periods and the onsets of a boundary that relaxes by
    beta L_tau[X]: the onset is where X - beta L_tau[X] crosses x_b (found sample-exactly and
    then interpolated linearly), with optional seeded onset noise."""
    from sensgrip.estimation.hysteresis import _lowpass

    t = np.arange(0.0, 63.0, 1e-2)  # 10 ms steps: the low-pass is exact for any step
    x = 3e-3 + amplitude * np.sin(0.3 * t)
    u = x - beta * _lowpass(t, x, tau)  # the gripper's unrelaxed coordinate
    onsets = []
    for k in np.flatnonzero(np.diff(np.sign(u - x_b)) != 0):
        frac = (x_b - u[k]) / (u[k + 1] - u[k])
        tk = t[k] + frac * (t[k + 1] - t[k])
        xk = x[k] + frac * (x[k + 1] - x[k]) + (rng.normal(0.0, noise) if noise else 0.0)
        onsets.append(_Onset(Pose.HALF_CONTACT, "clamping" if u[k + 1] > u[k] else "releasing", xk, tk,
                             max(noise, 1e-7)))
    return t, x, onsets


def test_fit_relaxation_recovers_known_parameters() -> None:
    """Three logs (three boundaries, another amplitude each) relaxing with beta = 0.12, tau = 5 s:
    the joint fit returns them and each log's unrelaxed boundary.  Tolerances: the onsets are
    interpolated linearly between 10 ms samples (the sine's curvature makes that ~1e-9 m);
    beta and tau to 1e-3 relative and x_b to 0.1 um leave room for the optimiser's tolerance."""
    from sensgrip.estimation.hysteresis import fit_relaxation

    rng = np.random.default_rng(11)
    logs = [_relaxing_log(xb, 0.12, 5.0, amp, rng) for xb, amp in ((2.0e-3, 4e-3), (3.5e-3, 5e-3), (1.2e-3, 4.5e-3))]
    fit = fit_relaxation(logs)
    assert fit.fraction == pytest.approx(0.12, rel=1e-3)
    assert fit.time_constant == pytest.approx(5.0, rel=1e-3)
    assert fit.onset_x == pytest.approx((2.0e-3, 3.5e-3, 1.2e-3), abs=1e-7)
    # another log of the same gripper, one clamping onset only: beta and tau held
    t, x, onsets = _relaxing_log(2.7e-3, 0.12, 5.0, 4.2e-3, rng)
    x_b, sigma = fit.corrected_onset(t, x, [o for o in onsets if o.path == "clamping"][:1])
    assert x_b == pytest.approx(2.7e-3, abs=2e-7)
    assert sigma > 0


def test_fit_relaxation_uncertainty_covers_the_error() -> None:
    """Seeded 3 um onset noise on three logs: over 60 joint fits the unrelaxed boundary's error
    is within 2 sigma in 88-100 % of the fits (95 % expected; 60 draws scatter by +-3 %, so 88 %
    is more than 2 binomial sigma below) and never beyond 4 sigma.  (With two logs a fit now and
    then finds a spurious short tau: several disks are what pins tau down.)"""
    from sensgrip.estimation.hysteresis import fit_relaxation

    rng = np.random.default_rng(5)
    z = []
    for _ in range(60):
        logs = [_relaxing_log(xb, 0.12, 5.0, amp, rng, noise=3e-6)
                for xb, amp in ((2e-3, 4e-3), (3e-3, 5e-3), (1.5e-3, 4.5e-3))]
        fit = fit_relaxation(logs)
        z.append((fit.onset_x[0] - 2e-3) / fit.uncertainty[0])
    z = np.abs(np.array(z))
    assert np.mean(z <= 2.0) >= 0.88
    assert z.max() <= 4.0


def test_fit_relaxation_needs_both_paths() -> None:
    from sensgrip.estimation.hysteresis import fit_relaxation

    t, x, onsets = _relaxing_log(2e-3, 0.12, 5.0, 4e-3, np.random.default_rng(1))
    only_clamp = [o for o in onsets if o.path == "clamping"]
    with pytest.raises(InputError, match="on both paths"):
        fit_relaxation([(t, x, only_clamp)])
    with pytest.raises(InputError, match="uniformly spaced"):
        fit_relaxation([(t[::-1], x, onsets)])


def test_fit_relaxation_keeps_beta_non_negative() -> None:
    """No relaxation, but the releasing onsets read 20 um early (a detector's path bias): the
    fit must not call that a negative relaxation; beta stays 0 and the corrected clamping onset
    is the clamping onset itself (exact)."""
    from sensgrip.estimation.hysteresis import fit_relaxation

    rng = np.random.default_rng(2)
    logs = []
    for xb, amp in ((2e-3, 4e-3), (3e-3, 5e-3), (1.5e-3, 4.5e-3)):
        t, x, onsets = _relaxing_log(xb, 0.0, 5.0, amp, rng)
        onsets = [_Onset(o.pose, o.path, o.x - (20e-6 if o.path == "releasing" else 0.0), o.t, 2e-6)
                  for o in onsets]
        logs.append((t, x, onsets))
    fit = fit_relaxation(logs)
    assert fit.fraction == 0.0
    t, x, onsets = logs[0]
    clamp = next(o for o in onsets if o.path == "clamping")
    assert fit.corrected_onset(t, x, [clamp])[0] == clamp.x
