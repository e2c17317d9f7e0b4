"""FRF estimate and second-order fit: a known system recovered, the twin's 9.5 Hz stage found."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lsim

from sensgrip.errors import InputError, ProtectedChannelError
from sensgrip.estimation.frf import estimate_frf, fit_second_order, identify_stage
from sensgrip.experiments import Chirp, run
from sensgrip.io.log import Log


def _synthetic_log(fn=12.0, zeta=0.05, gain=2e-3, fs=1000.0, seconds=60.0, seed=0) -> Log:
    """A known mass-spring-damper H = G wn^2 / (s^2 + 2 zeta wn s + wn^2) driven by seeded white
    noise (exact lsim response, first-order hold), plus 0.1 um output noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fs)) / fs
    u = 0.1 + 0.02 * rng.standard_normal(t.size)
    wn = 2 * np.pi * fn
    _, y, _ = lsim(([gain * wn**2], [1.0, 2 * zeta * wn, wn**2]), u, t)
    y = y + 1e-7 * rng.standard_normal(t.size)
    return Log(t, {"i_vcm_a": u, "x_act_m": y, "true_x_act_m": y})


def test_known_system_is_recovered() -> None:
    """Random input, 60 s: fn within 0.3 %, zeta within 10 %, G within 2 % (Welch variance and
    window bias of a lightly damped peak)."""
    fit = identify_stage(_synthetic_log())
    assert fit.eigenfrequency_hz == pytest.approx(12.0, rel=3e-3)
    assert fit.damping_ratio == pytest.approx(0.05, rel=0.1)
    assert fit.static_gain == pytest.approx(2e-3, rel=0.02)
    assert fit.rms_relative_residual < 0.2


def test_estimators_cannot_read_ground_truth() -> None:
    log = _synthetic_log(seconds=5.0)
    with pytest.raises(ProtectedChannelError, match=r"'true_x_act_m' is ground truth"):
        estimate_frf(log, output_channel="true_x_act_m")


def test_constant_input_is_refused() -> None:
    t = np.arange(1000) / 1000.0
    with pytest.raises(InputError, match=r"is constant; it excites nothing"):
        estimate_frf(Log(t, {"i_vcm_a": np.full(t.size, 0.2), "x_act_m": np.zeros(t.size)}))


def test_a_log_with_missing_samples_is_refused_naming_the_gap() -> None:
    """A 40 ms dropout: Welch's segments would join samples 41 ms apart as if 1 ms."""
    log = _synthetic_log(seconds=5.0)
    keep = (log.time < 2.0) | (log.time >= 2.04)
    with pytest.raises(InputError, match=r"^estimate_frf: the log misses samples from t = 1\.999 s to 2\.04 s "
                                         r"\(40 missing, 1 gap\(s\) in all\): an FRF needs one unbroken record"):
        estimate_frf(Log(log.time[keep], {"i_vcm_a": log.channel("i_vcm_a")[keep],
                                          "x_act_m": log.channel("x_act_m")[keep]}))


def test_steps_of_two_sizes_are_refused_as_no_sampling() -> None:
    t = np.cumsum(np.r_[0.0, np.full(99, 1e-3), np.full(100, 2e-3)])
    with pytest.raises(InputError, match=r"^estimate_frf: the log's time t_s is no uniform sampling: .* an FRF needs "
                                         r"one unbroken record"):
        estimate_frf(Log(t, {"i_vcm_a": np.sin(t), "x_act_m": np.zeros(t.size)}))


def test_jittered_stamps_are_read_on_their_fitted_clock() -> None:
    """+-0.2 ms arrival jitter on a 1 kHz log (a rig stamping on arrival; lab walkthrough, stop 23): the
    same samples give the clean log's FRF.  Before, the chirp was refused as not uniformly sampled.
    The fitted step differs from 1 ms by the mean of the jitter over 60 s, ~1e-9 relative, so the
    frequencies, and the fit, agree to 1e-6 relative."""
    clean = _synthetic_log()
    jitter = np.random.default_rng(1).uniform(-0.2e-3, 0.2e-3, clean.time.size)
    stamped = Log(clean.time + jitter, {"i_vcm_a": clean.channel("i_vcm_a"), "x_act_m": clean.channel("x_act_m")})
    a, b = identify_stage(clean), identify_stage(stamped)
    assert b.eigenfrequency_hz == pytest.approx(a.eigenfrequency_hz, rel=1e-6)
    assert b.damping_ratio == pytest.approx(a.damping_ratio, rel=1e-6)
    assert b.static_gain == pytest.approx(a.static_gain, rel=1e-6)


def test_twin_chirp_gives_the_thesis_eigenfrequency() -> None:
    """5.5.5 / Fig. 22: 9.5 Hz +- 0.3 Hz from the twin's chirp (gripper decoupled); the twin's stage
    is built on 9.5 Hz, the force-constant gradient shifts it by +0.4 %.  Damping: the stage's
    assumed zeta = 0.03 within 20 % (short 20 s chirp: window bias)."""
    log = run(Chirp(duration=20.0, rate_hz=500.0), seed=4)
    fit = fit_second_order(estimate_frf(log))
    assert fit.eigenfrequency_hz == pytest.approx(9.5, abs=0.3)
    assert fit.damping_ratio == pytest.approx(0.03, rel=0.2)


def test_the_frf_plot_draws_excited_frequencies_only():
    """A frequency the chirp does not excite (input power below EXCITATION_FLOOR of the peak) is noise even
    where its coherence, estimated from a few segments, passes 0.5 by chance (the demo's 23.7 Hz point,
    1e5 um/A): the plot leaves it out, as the fit does."""
    import matplotlib

    matplotlib.use("Agg")
    from sensgrip.estimation.frf import EXCITATION_FLOOR, FrequencyResponse
    from sensgrip.plots.stage import plot_frf

    f = np.linspace(0.1, 30.0, 300)
    power = np.where(f < 21.0, 1.0, 1e-4)
    frf = FrequencyResponse(frequency=f, response=np.full(f.size, 8e-3 + 0j), coherence=np.full(f.size, 0.9),
                            input_power=power, sample_rate=1000.0, input_channel="i_vcm_a", output_channel="x_act_m")
    drawn = plot_frf(frf)["estimate"][0].get_xdata()
    assert drawn.size == int(np.count_nonzero((f >= 0.5) & (power >= EXCITATION_FLOOR)))
    assert drawn.max() < 21.0
