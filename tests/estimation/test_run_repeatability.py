"""The run-repeatability term measured from repeated runs (sensgrip.estimation.run_repeatability).

Synthetic runs of a stage with a constant force constant (a = b = 0, so eq 19's F^ moves by exactly
-K delta when the reading X is off by delta) driving a piecewise-linear gripper: a free spring below
the contact, a stiff one above (the contact moment drawn per run where a test says so).  The drive is
one command repeated, 1.5 periods at 1 kHz, so sample k is the same phase in every run.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from sensgrip.errors import InputError, LogFormatError
from sensgrip.estimation.calibration_file import format_calibration, parse_calibration
from sensgrip.estimation.force import (
    RUN_REPEATABILITY_STD,
    ActuatorForceParams,
    ForceCalibration,
    RunTermSource,
)
from sensgrip.estimation.run_repeatability import run_repeatability_from_runs
from sensgrip.io.log import Log
from sensgrip.units import MM, UM

C = 5.0  # [N/A] force constant (a = b = 0)
K = 625.0  # [N/m] guide stiffness
K_FREE = 200.0  # [N/m] the free gripper
K_CONTACT = 3000.0  # [N/m] in contact
RATE = 1000.0  # [Hz]
PERIOD = 10.0  # [s]
NOISE = 0.2 * UM  # encoder-like white read noise [m]


def _calibration() -> ForceCalibration:
    return ForceCalibration(params=ActuatorForceParams(a=0.0, b=0.0, c=C, k=K), parameter_names=("a", "b", "c", "k"),
                            covariance=np.zeros((4, 4)), residual_std=0.0, residual_band=0.0,
                            current_rel_uncertainty=0.0, n_samples=24, current_channel="i_cmd_a")


def _run(offset: float, x_contact: float, rng: np.random.Generator, periods: float = 1.5) -> Log:
    """One run: X solves C I - K X = F_gripper(X) (exact for the piecewise-linear gripper), read with
    a constant offset and white noise."""
    t = np.arange(int(periods * PERIOD * RATE)) / RATE
    i = 0.5 + 0.4 * np.sin(2.0 * math.pi * t / PERIOD)
    x = C * i / (K + K_FREE)
    above = x > x_contact
    x[above] = (C * i[above] - K_FREE * x_contact + K_CONTACT * x_contact) / (K + K_CONTACT)
    reading = x + offset + NOISE * rng.standard_normal(t.size)
    return Log(t, {"i_cmd_a": i, "x_act_m": reading})


def _runs(offsets, x_contacts=None, seed=0, periods=1.5):
    rng = np.random.default_rng(seed)
    x_contacts = [4.0 * MM] * len(offsets) if x_contacts is None else x_contacts
    return [_run(o, xc, rng, periods) for o, xc in zip(offsets, x_contacts)]


def test_recovers_an_injected_run_offset():
    """Reading offsets delta_r shift F^ by exactly -K delta_r on every sample, so the term is K times
    the offsets' sample std (ddof 1, the estimator's).  Tolerance 2 %: the block means' noise
    (0.125 mN per sample / sqrt(500 samples) ~ 6 uN) against a 0.9 mN term is ~0.2 % per block, below
    0.1 % over the blocks; 2 % leaves room without letting a wrong factor (sqrt(R/(R-1)) = 12 %) pass.
    The first run is a warm-up with a much larger offset: not counted, its offset reported."""
    deltas = np.array([2.0, -1.0, 0.5, 1.5, -2.5, 0.0]) * UM
    warm = 20.0 * UM
    res = run_repeatability_from_runs(_runs([warm, *deltas]), _calibration())
    expected = K * float(np.std(deltas, ddof=1))
    assert res.resolved and res.n_runs == 6 and res.dof == 5 and res.n_warmup == 1
    assert res.std == pytest.approx(expected, rel=0.02)
    assert res.term == res.std
    # each counted run's mean deviation: -K (delta_r - mean delta), to the block noise (~0.1 % of the term)
    assert np.allclose(res.run_offsets, -K * (deltas - deltas.mean()), atol=0.02 * expected)
    assert res.warmup_offsets[0] == pytest.approx(-K * (warm - deltas.mean()), rel=0.01)
    # white noise: 0.2 um through K, measured from first differences (rel 5 %: 1e5 differences)
    assert res.white_std == pytest.approx(K * NOISE, rel=0.05)
    assert res.upper_95 > res.std and res.std_uncertainty == pytest.approx(res.std / math.sqrt(10.0))
    # the contact (X above 4 mm, less the 0.2 mm guard) is left out: the region stays below it
    assert res.region_x[1] < 3.85 * MM
    assert "from 6 runs after 1 warm-up run" in res.summary and "mN" in res.summary


def test_zero_offset_runs_give_a_term_consistent_with_zero():
    """Runs that differ by white read noise only: the point value lies within its resolution (the
    95 % point of noise alone), the result says 'not resolved', and the term for the band is that
    resolution, a few uN (a block mean of 500 samples of 0.125 mN noise is ~6 uN), never negative or NaN."""
    res = run_repeatability_from_runs(_runs([0.0] * 6, seed=4), _calibration())
    assert not res.resolved
    assert 0.0 <= res.std <= res.resolution
    assert res.term == res.resolution
    assert 0.0 < res.resolution < 10e-6  # [N]; a term of 4.6 mN (the thesis's) would be 500x this
    assert "below the resolution" in res.summary


def test_contact_that_moves_from_run_to_run_is_not_counted():
    """The disk mounted again moves the contact moment (here by up to 40 um): the true force in contact
    differs between runs and F^ follows it, which is no error of F^.  With no reading offset the term
    must stay at the noise level (< 10 uN; the contact's force differences reach K_CONTACT * 40 um = 0.1 N)."""
    xc = np.array([4.0, 4.02, 3.98, 4.04, 4.01, 3.99]) * MM
    res = run_repeatability_from_runs(_runs([0.0] * 6, list(xc), seed=5), _calibration())
    assert res.term < 10e-6


def test_calibration_file_round_trip_of_a_measured_term():
    """Format 7 keeps the term's source; reading it back gives the same record."""
    res = run_repeatability_from_runs(_runs([0.0, 1.0 * UM, -1.0 * UM, 0.5 * UM]), _calibration())
    cal = dataclasses.replace(_calibration(), run_repeatability_std=res.term,
                              run_repeatability_source=res.source("rep.npz", "ab" * 32))
    back = parse_calibration(format_calibration(cal))
    assert back.run_repeatability_std == res.term
    assert back.run_repeatability_source == cal.run_repeatability_source
    assert back.run_repeatability_origin.label == "measured from rep.npz (3 runs)"


@pytest.mark.parametrize("value, kind", [(RUN_REPEATABILITY_STD, "thesis"), (0.002, "given")])
def test_calibration_file_round_trip_of_thesis_and_given(value, kind):
    cal = dataclasses.replace(_calibration(), run_repeatability_std=value)
    back = parse_calibration(format_calibration(cal))
    assert back.run_repeatability_origin.kind == kind and back.run_repeatability_std == value


@pytest.mark.parametrize("value, kind", [(RUN_REPEATABILITY_STD, "thesis"), (0.002, "unknown")])
def test_format_6_files_still_read(value, kind):
    """A file before format 7 has no [run_repeatability]: the thesis's default when its value is the
    thesis's, else 'unknown'."""
    text = format_calibration(dataclasses.replace(_calibration(), run_repeatability_std=value))
    old = re.sub(r"\n\[run_repeatability\]\n(.+\n)*", "\n", text).replace("format_version = 8", "format_version = 6")
    assert "source = " not in old
    back = parse_calibration(old)
    assert back.run_repeatability_origin.kind == kind and back.run_repeatability_std == value


def test_a_thesis_source_needs_the_thesis_value():
    with pytest.raises(InputError, match=r"run_repeatability_source says the thesis III.A default"):
        dataclasses.replace(_calibration(), run_repeatability_std=0.001,
                            run_repeatability_source=RunTermSource(kind="thesis"))
    text = format_calibration(_calibration()).replace(
        f"run_repeatability_std_n = {RUN_REPEATABILITY_STD!r}", "run_repeatability_std_n = 0.001")
    with pytest.raises(InputError, match=r"run_repeatability.source is 'thesis' but run_repeatability_std_n is 0.001"):
        parse_calibration(text)


def test_one_run_is_refused():
    with pytest.raises(InputError, match=r"runs holds 2 run\(s\); the spread between runs needs at least 3 "
                                         r"\(1 warm-up run left out \+ 2 counted\)"):
        run_repeatability_from_runs(_runs([0.0, 0.0]), _calibration())
    with pytest.raises(InputError, match=r"runs must be a sequence of Logs"):
        run_repeatability_from_runs(_runs([0.0])[0], _calibration())


def test_runs_that_never_leave_contact_are_refused():
    """A contact below the whole stroke (0.6-5.5 mm): no onset, and a drive stiffness of 3 kN/m
    throughout; a contact from 0.9 mm on, left only at the stroke's open end: too little free path."""
    with pytest.raises(InputError, match=r"runs\[0\] shows no contact onset but a drive stiffness of 3000 N/m.*"
                                         r"seems never to leave contact"):
        run_repeatability_from_runs(_runs([0.0] * 3, [-1.0 * MM] * 3), _calibration())
    with pytest.raises(InputError, match=r"the runs share \d+ contact-free sample\(s\).*fewer than two 0.5 s blocks"):
        run_repeatability_from_runs(_runs([0.0] * 3, [0.9 * MM] * 3), _calibration())


def test_wrong_channels_and_unlike_runs_are_refused():
    runs = _runs([0.0] * 3)
    bad = Log(runs[1].time, {"i_vcm_a": runs[1].channel("i_cmd_a"), "x_act_m": runs[1].channel("x_act_m")})
    with pytest.raises(LogFormatError, match=r"runs\[1\]: .*i_cmd_a.*\(the calibration reads i_cmd_a\)"):
        run_repeatability_from_runs([runs[0], bad, runs[2]], _calibration())
    other = Log(runs[2].time, {"i_cmd_a": 1.2 * runs[2].channel("i_cmd_a"), "x_act_m": runs[2].channel("x_act_m")})
    with pytest.raises(InputError, match=r"runs\[2\] is not driven as runs\[1\]"):
        run_repeatability_from_runs([runs[0], runs[1], other], _calibration())
    slow = Log(2.0 * runs[2].time, {"i_cmd_a": runs[2].channel("i_cmd_a"), "x_act_m": runs[2].channel("x_act_m")})
    with pytest.raises(InputError, match=r"runs\[2\] is not sampled as runs\[0\]"):
        run_repeatability_from_runs([runs[0], runs[1], slow], _calibration())
    with pytest.raises(InputError, match=r"window must be"):
        run_repeatability_from_runs(runs, _calibration(), window=0.0)


def test_run_term_source_is_validated():
    with pytest.raises(InputError, match=r"RunTermSource: kind must be one of"):
        RunTermSource(kind="guessed")
    with pytest.raises(InputError, match=r"a measured term needs n_runs >= 2, got 1"):
        RunTermSource(kind="measured", n_runs=1)
    with pytest.raises(InputError, match=r"run_repeatability_source must be a RunTermSource or None, got str"):
        dataclasses.replace(_calibration(), run_repeatability_source="thesis")
    # not recorded: read from the value (dataclasses.replace of the value alone stays consistent)
    assert _calibration().run_repeatability_origin.label == "thesis III.A default"
    assert dataclasses.replace(_calibration(), run_repeatability_std=0.001).run_repeatability_origin.kind == "given"
