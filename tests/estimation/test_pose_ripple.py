"""The first touch's ripple shift: how far the encoder's position-periodic error pulls a kink of F^(X),
read on F^ less that error, and carried in the onset's systematic 1-sigma (sensgrip.estimation.pose
module notes, "The encoder's ripple")."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.pose import ONSET_SYSTEMATIC_SIGMA, Path, Pose, detect_contact_onsets, ripple_shift

MM = 1e-3
UM = 1e-6
K_GUIDE = 616.0  # [N/m] the flexure guide's stiffness (thesis Table 7's K), the -K e term of eq 19
K_FREE, K_HALF = 200.0, 500.0  # [N/m] drive stiffness before and after the touch (twin: ~200 / 400-1100)
X_TOUCH = 2.0 * MM  # [m]
INTERVAL = 0.2 * MM  # [m] the thesis's 0.2 mm
PASSES = 6  # clamping passes (each followed by its release) over the same X


def _log(phase: float, reading_error: float, *, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grasp log of PASSES clamping and releasing passes over one kink, F^ bent by an encoder error
    e(X) of two lines (0.125 and 0.25 mm, amplitude ``reading_error`` and 0.3 of it), entering as
    -(k + K) e(X) (sensgrip.estimation.periodic_error module notes) and repeating on every pass."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 5.0 * MM, 15001)
    k = np.where(x < X_TOUCH, K_FREE, K_HALF)
    e = reading_error * (np.sin(2 * np.pi * x / (0.125 * MM) + phase)
                         + 0.3 * np.sin(2 * np.pi * x / (0.25 * MM) + 1.3 * phase))
    f = K_FREE * x + (K_HALF - K_FREE) * np.clip(x - X_TOUCH, 0.0, None) - (k + K_GUIDE) * e
    xx = np.concatenate([x, x[::-1]] * PASSES)
    ff = np.concatenate([f, f[::-1]] * PASSES) + rng.normal(0.0, 0.1e-3, xx.size)  # 0.1 mN per sample
    return np.arange(xx.size) * 1e-3, ff, xx


PHASES = np.linspace(0.0, 2.0 * np.pi, 6, endpoint=False)


def test_the_ripple_shift_reads_how_far_the_ripple_pulled_the_touch_and_the_sigma_holds_it():
    errors, shifts, z = [], [], []
    for phase in PHASES:
        t, f, x = _log(phase, 6.0 * UM)
        onset = detect_contact_onsets(t, f, x, method="breakpoint", interval=INTERVAL).onset(
            Pose.HALF_CONTACT, Path.CLAMPING)
        n = x.size // (2 * PASSES)
        errors.append(onset.x - X_TOUCH)
        shifts.append(ripple_shift(f[:n], x[:n], onset.x, window=INTERVAL))
        z.append((onset.x - X_TOUCH) / onset.uncertainty)
    errors, shifts, z = np.array(errors), np.array(shifts), np.array(z)
    # the ripple pulls the touch by up to ~50 um here (the profile, which reads the repeating ripple as
    # noise that six passes average down, stated 11-30 um: |z| up to 1.8 before the shift was added)
    assert np.max(np.abs(errors)) > 20 * UM
    # the de-rippled profile finds the touch to within a 5 um bin (the detector's grid, BIN_STEP) on this
    # ripple, whose form the removal fits exactly: the shift is the error's size
    np.testing.assert_allclose(shifts, np.abs(errors), atol=1.0 * UM)
    # the shift is in the 1-sigma, so every error lies within it
    assert np.max(np.abs(z)) < 1.0


def test_no_ripple_no_shift_and_the_sigma_is_as_before():
    t, f, x = _log(0.0, 0.0)
    n = x.size // (2 * PASSES)
    onset = detect_contact_onsets(t, f, x, method="breakpoint", interval=INTERVAL).onset(Pose.HALF_CONTACT,
                                                                                        Path.CLAMPING)
    # no periodic line in the branch: nothing removed, nothing moved (exactly)
    assert ripple_shift(f[:n], x[:n], onset.x, window=INTERVAL) == 0.0
    assert abs(onset.x - X_TOUCH) <= 5 * UM  # one bin
    # the systematic part is the detector's own offset alone; the statistical part, six passes of 0.1 mN
    # noise, is below it
    assert ONSET_SYSTEMATIC_SIGMA <= onset.uncertainty < 1.5 * ONSET_SYSTEMATIC_SIGMA


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"x_onset": float("nan")}, "x_onset"),
    ({"x_onset": 1e-3, "window": -1.0}, "window"),
])
def test_ripple_shift_refuses_bad_arguments(kwargs, match):
    x = np.linspace(0.0, 5.0 * MM, 1001)
    with pytest.raises(InputError, match=match):
        ripple_shift(200.0 * x, x, **kwargs)


def test_the_shift_is_read_on_passes_at_the_detectors_interval_only(monkeypatch):
    """A fast release is profiled over a widened window (0.1 s of its travel; module notes, "Fast
    releases"), over which the encoder's lines average out; the shift is not added there."""
    import sensgrip.estimation.pose as pose

    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 5.0 * MM, 15001)
    f = K_FREE * x + (K_HALF - K_FREE) * np.clip(x - X_TOUCH, 0.0, None)
    back = x[::-1][::3]  # the release at 1 mm/s on a 1 kHz clock: 0.1 s is 0.1 mm, the interval holds
    fast = x[::-1][::15]  # at 5 mm/s: 0.1 s is 0.5 mm, the window widens
    for release, widened in ((back, False), (fast, True)):
        xx = np.r_[x, release]
        ff = np.r_[f, K_FREE * release + (K_HALF - K_FREE) * np.clip(release - X_TOUCH, 0.0, None)]
        ff = ff + rng.normal(0.0, 0.1e-3, ff.size)
        t = np.r_[np.arange(x.size) * 3e-3, x.size * 3e-3 + np.arange(release.size) * 1e-3]  # clamping at 1/9 mm/s
        monkeypatch.setattr(pose, "_ripple_shift", lambda *a: 1.0)  # a shift no profile states: where it is added
        res = detect_contact_onsets(t, ff, xx, method="breakpoint", interval=INTERVAL)
        assert res.onset(Pose.HALF_CONTACT, Path.CLAMPING).uncertainty >= 1.0
        assert (res.onset(Pose.HALF_CONTACT, Path.RELEASING).uncertainty < 1.0) is widened
