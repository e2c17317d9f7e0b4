"""LM13 encoder reading model (paper II.D, III.A; thesis 5.5.4-5.5.6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.devices.encoder import (
    EncoderParams,
    EncoderRunState,
    draw_encoder_run_state,
    measure_position,
    periodic_error,
    quantise,
)
from sensgrip.errors import InputError

UM = 1e-6
DEFAULT = EncoderParams()


def test_default_coil_field_error_stays_at_the_accuracy_of_5_6() -> None:
    """Module notes: at the 1.45 A limit the periodic error is at most 1.45 A x 9 um/A = 13 um, the
    order of the "accuracy of 10 um" of 5.6, and it reaches most of that bound (the two harmonics
    align within the period): max over a 1 um grid of one 0.5 mm period between 60 % and 100 %."""
    x = np.arange(0.0, 0.5e-3, 1e-6)
    worst = float(np.max(np.abs(periodic_error(x, 1.45, DEFAULT))))
    bound = 1.45 * sum(DEFAULT.periodic_amplitudes)
    assert bound == pytest.approx(13.05e-6, rel=1e-12)  # 1.45 x (2 + 7) um
    assert 0.6 * bound < worst <= bound


def test_quantisation_step_is_one_micrometre() -> None:
    """Quantised-only encoder: readings are whole micrometres within half a count of the truth."""
    params = EncoderParams.ideal(resolution=1e-6)
    x = np.linspace(-0.5e-3, 0.5e-3, 10001)  # 0.1 um spacing: finer than a count
    reading = measure_position(x, 1.0, params)
    counts = reading / 1e-6
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # float rounding of k * 1e-6
    assert np.max(np.abs(reading - x)) <= 0.5e-6 + 1e-15
    assert np.unique(np.round(np.diff(np.unique(reading)) / 1e-6)).tolist() == [1.0]  # steps of one count


def test_quantise_rounds_halves_up() -> None:
    assert quantise(1.5e-6, 1e-6) == pytest.approx(2e-6, rel=1e-12)
    assert quantise(-1.5e-6, 1e-6) == pytest.approx(-1e-6, rel=1e-12)
    assert quantise(1.2345e-6, 0.0) == 1.2345e-6  # resolution 0: off


@settings(max_examples=50, deadline=None)
@given(st.floats(-0.01, 0.01))
def test_quantised_reading_within_half_a_count(x: float) -> None:
    assert abs(measure_position(x, 0.5, EncoderParams.ideal(resolution=1e-6)) - x) <= 0.5e-6 + 1e-15


def test_ideal_encoder_is_transparent() -> None:
    x = np.array([0.0, 1.234567e-3, -3e-3])
    np.testing.assert_array_equal(measure_position(x, 1.2, EncoderParams.ideal()), x)
    assert measure_position(1.234567e-3, 1.2, EncoderParams.ideal()) == 1.234567e-3


def test_periodic_error_hand_calculation() -> None:
    """At x = p/16 the 2nd harmonic has phase pi/4 and the 4th pi/2:
    error = |I| (2.0 sin(pi/4) + 7.0 sin(pi/2)) um = 0.8 * 8.41421 um at I = -0.8 A."""
    x = DEFAULT.periodic_period / 16
    expected = 0.8 * (2.0 * math.sin(math.pi / 4) + 7.0) * UM
    assert periodic_error(x, -0.8, DEFAULT) == pytest.approx(expected, rel=1e-12)
    assert periodic_error(x, 0.8, DEFAULT) == pytest.approx(expected, rel=1e-12)  # scales with |I|
    assert periodic_error(x, 0.0, DEFAULT) == 0.0  # no coil field, no error
    np.testing.assert_allclose(periodic_error(np.array([x, x]), np.array([0.8, 1.6]), DEFAULT),
                               [expected, 2 * expected], rtol=1e-12)


def test_periodic_error_repeats_with_the_period() -> None:
    """Every harmonic divides 0.5 mm, so the error over a 0.5 mm finite difference cancels."""
    x = np.linspace(0.0, 5e-3, 101)
    np.testing.assert_allclose(periodic_error(x + 0.5e-3, 1.0, DEFAULT), periodic_error(x, 1.0, DEFAULT),
                               atol=1e-18)  # sin of arguments ~ 60 rad: rounding ~ 1e-20 m


def test_seeded_noise_is_reproducible() -> None:
    x = np.linspace(0.0, 5e-3, 1000)
    a = measure_position(x, 1.0, DEFAULT, np.random.default_rng(1))
    b = measure_position(x, 1.0, DEFAULT, np.random.default_rng(1))
    c = measure_position(x, 1.0, DEFAULT, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert measure_position(1e-3, 1.0, DEFAULT, np.random.default_rng(4)) == \
        measure_position(1e-3, 1.0, DEFAULT, np.random.default_rng(4))


def test_white_noise_rms() -> None:
    """Noise only, no quantisation: RMS of 20000 samples within 3 % (std error 0.5 %)."""
    params = dataclasses.replace(EncoderParams.ideal(), noise_rms=0.5e-6)
    reading = measure_position(np.zeros(20000), 0.0, params, np.random.default_rng(0))
    assert np.std(reading) == pytest.approx(0.5e-6, rel=0.03)


def test_run_state_offset_and_scale() -> None:
    """reading = (1 + s) x + o: x = 2 mm, s = 1e-3, o = 5 um -> 2.007 mm."""
    params = EncoderParams.ideal()
    state = EncoderRunState(offset=5e-6, scale_error=1e-3)
    assert measure_position(2e-3, 0.0, params, run_state=state) == pytest.approx(2.007e-3, rel=1e-12)


def test_run_states_are_seeded_with_the_set_spread() -> None:
    """Offsets of 4000 runs: std within 5 % of 10.57 um (std error 1.1 %); scale off by default."""
    s1 = draw_encoder_run_state(DEFAULT, np.random.default_rng(9))
    assert s1 == draw_encoder_run_state(DEFAULT, np.random.default_rng(9))
    assert s1.scale_error == 0.0
    rng = np.random.default_rng(10)
    offsets = [draw_encoder_run_state(DEFAULT, rng).offset for _ in range(4000)]
    assert np.std(offsets) == pytest.approx(DEFAULT.repeat_offset_std, rel=0.05)


def test_each_imperfection_switches_off() -> None:
    x = np.linspace(0.0, 2e-3, 50)
    no_periodic = dataclasses.replace(EncoderParams.ideal(), periodic_amplitudes=(0.0,), periodic_phases=(0.0,))
    np.testing.assert_array_equal(measure_position(x, 1.0, no_periodic), x)
    no_noise = dataclasses.replace(DEFAULT, noise_rms=0.0)
    assert measure_position(1e-3, 1.0, no_noise) == measure_position(1e-3, 1.0, no_noise)  # no rng needed
    no_repeat = dataclasses.replace(DEFAULT, repeat_offset_std=0.0)
    assert draw_encoder_run_state(no_repeat, np.random.default_rng(0)) == EncoderRunState()


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"resolution": -1e-6}, r"EncoderParams: resolution must be a non-negative finite number \[m\], got -1e-06"),
        ({"periodic_period": 0.0}, r"periodic_period must be a positive finite number \[m\], got 0.0"),
        ({"periodic_phases": (0.0,)}, r"periodic_phases must have one phase per amplitude \(4\), got 1 phases"),
        ({"periodic_amplitudes": [1e-6], "periodic_phases": [0.0]}, r"must be tuples, got list and list"),
        ({"periodic_amplitudes": (-1e-6,), "periodic_phases": (0.0,)},
         r"periodic_amplitudes\[harmonic 1\] must be a non-negative finite number \[m/A\], got -1e-06"),
        ({"periodic_amplitudes": (1e-6,), "periodic_phases": (float("nan"),)},
         r"periodic_phases\[harmonic 1\] must be a finite number \[rad\], got nan"),
        ({"repeat_scale_std": -0.1}, r"repeat_scale_std must be a non-negative finite number \[-\], got -0.1"),
    ],
)
def test_encoder_params_validation(changes, match) -> None:
    with pytest.raises(InputError, match=match):
        EncoderParams(**changes)


def test_measure_position_needs_a_generator_for_noise() -> None:
    with pytest.raises(InputError, match=r"measure_position: rng must be a numpy.random.Generator .* got None"):
        measure_position(1e-3, 1.0, DEFAULT)


def test_run_state_validation() -> None:
    with pytest.raises(InputError, match=r"EncoderRunState: scale_error must be above -1 \[-\], got -2.0"):
        EncoderRunState(scale_error=-2.0)
    with pytest.raises(InputError, match=r"EncoderRunState: offset must be a finite number \[m\], got inf"):
        EncoderRunState(offset=float("inf"))


def _drive_stiffness_bands(params: EncoderParams, seed: int) -> dict[float, float]:
    """Band (max - min) of the drive-stiffness estimate per interval, encoder alone on a linear spring.

    Quasi-static current ramp 0-0.55 A (the current range of the Fig. 13 path: Experiment 2 on the
    90 mm disk from X = 0 to before the contact), no contact: the coil sits where
    K_f(x) I = (K + K_g) x with the stage K = 616.2 N/m and a gripper drive stiffness K_g = 200 N/m
    (Fig. 13 is ~200 N/m mean).  The estimate is dF/dX over each interval, F = K_f(X) I - K X
    evaluated on the encoder reading X.
    """
    from sensgrip.devices.vcm import VcmParams, force_constant, vcm_force

    vcm = VcmParams()
    k_stage, k_gripper = 616.2, 200.0
    current = np.linspace(0.0, 0.55, 20000)
    x = np.zeros_like(current)
    for _ in range(30):  # contraction factor ~ |dK_f/dx| I / K ~ 1e-4: converged to rounding
        x = force_constant(x, vcm.kf_a, vcm.kf_b, vcm.kf_c) * current / (k_stage + k_gripper)
    reading = measure_position(x, current, params, np.random.default_rng(seed))
    force = vcm_force(reading, current, vcm) - k_stage * reading
    bands = {}
    for interval in (0.05e-3, 0.1e-3, 0.5e-3):
        inside = (reading - interval / 2 > reading[0]) & (reading + interval / 2 < reading[-1])
        lo = np.searchsorted(reading, reading[inside] - interval / 2)
        hi = np.searchsorted(reading, reading[inside] + interval / 2)
        k_hat = (force[hi] - force[lo]) / (reading[hi] - reading[lo])
        bands[interval] = float(np.ptp(k_hat))
    return bands


def test_default_periodic_error_gives_fig_13_bands() -> None:
    """Paper III.C / Fig. 13: bands of 242 and 95 N/m for 0.05 and 0.1 mm intervals, 8 N/m at 0.5 mm.

    The defaults are tuned by benchmarks/twin_figures.py on full twin logs (encoder, amplifier
    and gripper together); the encoder alone on this ramp gives about 259 / 96 / 5 N/m.  Within
    20 % of the thesis at 0.05 and 0.1 mm (seed-to-seed scatter of a max - min band is a few
    per cent here: the periodic error dominates), and below the thesis's 8 N/m at 0.5 mm,
    where the periodic error cancels and the amplifier's gain scatter takes the rest of the band.
    """
    bands = _drive_stiffness_bands(EncoderParams(), seed=1)
    for interval, thesis in ((0.05e-3, 242.0), (0.1e-3, 95.0)):
        assert bands[interval] == pytest.approx(thesis, rel=0.2), (interval, bands)
    assert bands[0.5e-3] < 8.0, bands
    ideal = _drive_stiffness_bands(EncoderParams.ideal(), seed=1)
    assert max(ideal.values()) < 1e-6  # no imperfection: the estimate is exactly K_g everywhere
