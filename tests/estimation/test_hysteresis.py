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


def test_onset_shifts_pair_each_release_with_the_clamp_before_it() -> None:
    """Two periods with known shifts 0.5 mm (region I) and 0.05 mm (region II); a release at
    the start (log began in contact) has no clamp before it and is skipped."""
    on = [
        _Onset(Pose.HALF_CONTACT, "releasing", 2.9e-3, 0.5, 1e-6),  # no clamp before: skipped
        _Onset(Pose.HALF_CONTACT, "clamping", 2.0e-3, 3.0, 3e-6),
        _Onset(Pose.FULL_CONTACT, "clamping", 5.0e-3, 5.0, 4e-6),
        _Onset(Pose.FULL_CONTACT, "releasing", 5.05e-3, 9.0, 3e-6),
        _Onset(Pose.HALF_CONTACT, "releasing", 2.5e-3, 12.0, 4e-6),
        _Onset(Pose.HALF_CONTACT, "clamping", 2.1e-3, 24.0, 3e-6),
        _Onset(Pose.HALF_CONTACT, "releasing", 2.6e-3, 33.0, 4e-6),
    ]
    shifts = onset_shifts(reversed(on))  # order of the input does not matter
    assert [s.pose for s in shifts] == [Pose.FULL_CONTACT, Pose.HALF_CONTACT, Pose.HALF_CONTACT]
    assert [s.shift for s in shifts] == pytest.approx([0.05e-3, 0.5e-3, 0.5e-3], abs=1e-12)
    assert shifts[1].uncertainty == pytest.approx(5e-6, rel=1e-12)  # 3 and 4 um in quadrature
    assert shifts[2].x_clamp == 2.1e-3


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
