"""Which encoder lines the kriging calibration correlates: the rows' likelihood test of candidate lines
(sensgrip.estimation.gain_error.select_encoder_lines, calibration_file.encoder_lines_from_log)."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation import gain_error
from sensgrip.estimation.calibration_file import (
    calibrate_log,
    encoder_lines_from_log,
    encoder_periods_from_log,
)
from sensgrip.estimation.gain_error import (
    LINE_TEST_LEVEL,
    GainErrorFit,
    fit_gain_error,
    line_test_threshold,
    select_encoder_lines,
)
from sensgrip.estimation.periodic_error import POOL_RTOL

from .test_gain_error import _gp_gain, _rows

#: a period no encoder error below has, far from 0.125 mm and its octaves and from the rows' 0.8 mm spacing [m]
FALSE_LINE = 0.0913e-3


def _reading(rng: np.random.Generator, amplitude: float, period: float = 0.125e-3):
    """Experiment 1 rows whose position reading carries |I| amplitude sin(2 pi x / period + phi) [m/A]."""
    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
    phase = rng.uniform(0.0, 2.0 * np.pi)
    return i, x + np.abs(i) * amplitude * np.sin(2.0 * np.pi * x / period + phase), f


def test_threshold_is_the_boundary_likelihood_ratio_quantile_bonferroni_corrected():
    """Under "no such line" twice the log-likelihood gain is a 50:50 mixture of chi^2_0 and chi^2_1, so the
    threshold t for m candidates at level alpha solves P(chi^2_1 > 2 t) = 2 alpha / m, i.e.
    t = z^2 / 2 with z the normal quantile of 1 - alpha / m (computed here without scipy; rtol 1e-9:
    two routes to the same quantile agree to rounding)."""
    for m in (1, 3, 10):
        z = NormalDist().inv_cdf(1.0 - LINE_TEST_LEVEL / m)
        assert line_test_threshold(m) == pytest.approx(0.5 * z * z, rel=1e-9)
    assert line_test_threshold(1) == pytest.approx(2.706, abs=1e-3)  # the printed figure of the docstring
    assert line_test_threshold(4) < line_test_threshold(10)  # more candidates, a higher bar
    with pytest.raises(InputError, match=r"n_candidates must be an integer >= 1, got 0"):
        line_test_threshold(0)
    with pytest.raises(InputError, match=r"level must be in \(0, 0.5\), got 0.7"):
        line_test_threshold(2, 0.7)


def test_log_restricted_likelihood_is_what_the_fit_maximises():
    """The fit's hyperparameters maximise the restricted log-likelihood plus the rho prior: moving rho,
    l or sigma by 20 % from the fitted values lowers it (a strict maximum on these rows; the margin
    asserted, 1e-6 log-units, is far above the search's ftol)."""
    rng = np.random.default_rng(3)
    i, x, f = _reading(rng, 7e-6)
    fit = fit_gain_error(i, x, f, rho=0.0133, encoder_periods=(0.125e-3,))

    def objective(g: GainErrorFit) -> float:
        prior = 0.5 * (math.log(g.rho / 0.0133) / math.log(gain_error.RHO_PRIOR_SPREAD)) ** 2
        return g.log_restricted_likelihood - prior

    best = objective(fit)
    assert math.isfinite(best)
    common = dict(current=fit.current, position=fit.position, force=fit.force, x0=fit.x0, fit_offset=fit.fit_offset,
                  current_noise=fit.current_noise, encoder_periods=fit.encoder_periods, row_positions=fit.row_positions)
    for name in ("rho", "length_scale", "white_std"):
        for factor in (0.8, 1.25):
            values = dict(rho=fit.rho, length_scale=fit.length_scale, white_std=fit.white_std)
            values[name] *= factor
            assert objective(GainErrorFit(**common, **values)) < best - 1e-6, (name, factor)


def test_a_line_the_rows_carry_is_kept_and_a_spurious_one_refused():
    """Rows read with the twin's main encoder line (7 um/A at 0.125 mm, random phase) and no period given
    as base: the rows' likelihood rises by 15-20 log-units with the 0.125 mm line (measured on 4 rigs)
    against a threshold of 3.3 for two candidates, and falls (-2.4 to -5.1) with a 0.0913 mm line the
    error does not have.  Asserted on 3 rigs: the true line kept with a gain of at least twice the
    threshold, the spurious one refused in both forward steps."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        i, x, f = _reading(rng, 7e-6)
        sel = select_encoder_lines(i, x, f, rho=0.0133, base=(), candidates=(FALSE_LINE, 0.125e-3))
        assert sel.periods == (0.125e-3,), sel.tests
        first = {t.period: t for t in sel.tests if t.step == 0}
        assert first[0.125e-3].accepted and first[0.125e-3].gain >= 2.0 * first[0.125e-3].threshold
        assert first[0.125e-3].threshold == pytest.approx(line_test_threshold(2))
        assert not any(t.accepted for t in sel.tests if t.period == FALSE_LINE)
        assert sel.fit is not None and sel.fit.encoder_periods == (0.125e-3,)


def test_rows_without_a_periodic_error_accept_no_line():
    """Rows whose position reading has no periodic error: neither candidate raises the likelihood past
    the threshold on any of 3 rigs (the test's level is 1 % per rig; P(any of 3 by chance) <= 3 %), so
    the selection returns the base unchanged, and a candidate within POOL_RTOL of a base line is the
    same line (tested once, i.e. not at all here)."""
    rng = np.random.default_rng(8)
    for _ in range(3):
        i, x, f = _reading(rng, 0.0)
        sel = select_encoder_lines(i, x, f, rho=0.0133, base=(0.25e-3,),
                                   candidates=(0.25e-3 * (1 + 0.5 * POOL_RTOL), FALSE_LINE, 0.125e-3))
        assert sel.periods == (0.25e-3,), sel.tests
        assert {t.period for t in sel.tests} == {FALSE_LINE, 0.125e-3}
        assert sel.base == (0.25e-3,)


def test_selection_validates_its_input():
    rng = np.random.default_rng(1)
    i, x, f = _reading(rng, 0.0)
    with pytest.raises(InputError, match=r"candidates must be positive and finite \[m\], got \(-1e-05,\)"):
        select_encoder_lines(i, x, f, rho=0.0133, base=(), candidates=(-1e-5,))
    with pytest.raises(InputError, match=r"level must be in \(0, 0.5\), got 0.9"):
        select_encoder_lines(i, x, f, rho=0.0133, base=(), candidates=(1e-4,), level=0.9)


def test_result_types_validate_their_fields():
    from sensgrip.estimation.gain_error import LineSelection, LineTest

    with pytest.raises(InputError, match=r"LineTest: gain must be a number or -inf \[log-units\], got nan"):
        LineTest(period=1e-4, step=0, gain=math.nan, threshold=2.7, accepted=False)
    with pytest.raises(InputError, match=r"LineTest: step must be an integer >= 0, got -1"):
        LineTest(period=1e-4, step=-1, gain=1.0, threshold=2.7, accepted=False)
    assert LineTest(period=1e-4, step=0, gain=-math.inf, threshold=2.7, accepted=False).gain == -math.inf
    with pytest.raises(InputError, match=r"LineSelection: periods must start with the base lines"):
        LineSelection(periods=(2e-4,), base=(1e-4,), tests=(), fit=None)


def test_grasp_lines_by_rule(calibration_log, stage_calibration, grasp_log_92):
    """On a twin grasp the default rule keeps every line two strokes confirm (the "confirmed" rule's result,
    in its order, first) and adds only candidates whose test it recorded as accepted; a constant-gain
    calibration has no rows' likelihood and gets the confirmed lines; an unknown rule is refused."""
    first = stage_calibration
    confirmed = encoder_periods_from_log(grasp_log_92, first, rule="confirmed")
    sel = encoder_lines_from_log(grasp_log_92, first)
    assert sel.periods[:len(confirmed)] == confirmed == sel.base
    assert sel.periods[len(confirmed):] == tuple(t.period for t in sel.tests if t.accepted)
    assert all(t.gain > t.threshold for t in sel.tests if t.accepted)
    assert encoder_periods_from_log(grasp_log_92, first) == sel.periods
    constant = calibrate_log(calibration_log, gain_model="constant")
    plain = encoder_lines_from_log(grasp_log_92, constant)
    assert plain.periods == plain.base and plain.tests == () and plain.fit is None
    with pytest.raises(InputError, match=r"encoder_periods_from_log: rule must be one of"):
        encoder_periods_from_log(grasp_log_92, first, rule="strongest")
    with pytest.raises(InputError, match=r"encoder_lines_from_log: log must be a sensgrip Log"):
        encoder_lines_from_log(np.zeros(3), first)


def test_calibration_from_a_grasp_records_the_line_tests_in_the_file(calibration_log, stage_calibration, grasp_log_92):
    """calibrate_log(periods_from=) chooses the periods by the likelihood rule and keeps how (format 6,
    [encoder_lines]): read back, the record and the parameters are the same (rtol 1e-12: the rebuild repeats
    the arithmetic on 17-digit reprs); the same text as format 5 without the table reads the same
    parameters with no record; a record whose columns disagree in length is refused, naming the field."""
    from sensgrip.estimation.calibration_file import CalibrationFileError, format_calibration, parse_calibration

    first = stage_calibration
    sel = encoder_lines_from_log(grasp_log_92, first)
    cal = calibrate_log(calibration_log, periods_from=grasp_log_92)
    g = cal.gain_error
    assert g.encoder_periods == sel.periods and g.line_base == sel.base and g.line_tests == sel.tests
    text = format_calibration(cal)
    assert "format_version = 8" in text and "[encoder_lines]" in text
    back = parse_calibration(text).gain_error
    assert back.line_base == g.line_base and back.line_tests == g.line_tests
    np.testing.assert_allclose(back.theta, g.theta, rtol=1e-12)
    lines = text.splitlines()
    a = lines.index("[encoder_lines]")
    b = lines.index("", a)
    v5 = "\n".join(lines[:a - 2] + lines[b + 1:]).replace("format_version = 8", "format_version = 5")
    old = parse_calibration(v5).gain_error
    assert old.line_tests == () and old.line_base == ()
    np.testing.assert_allclose(old.theta, g.theta, rtol=1e-12)
    # this grasp (seed 3) confirms 0.125, 0.0625 and 0.25 mm and shows one more line on one stroke, 73.6 um,
    # which the rows refuse (gain -7.6 against 2.71)
    assert [t.accepted for t in g.line_tests] == [False]
    bad = text.replace(f"step = [{', '.join(str(t.step) for t in g.line_tests)}]", "step = []")
    with pytest.raises(CalibrationFileError, match=r"encoder_lines.step must hold one entry per tested line"):
        parse_calibration(bad)
    # a calibration given its periods directly records no selection
    plain = calibrate_log(calibration_log, encoder_periods=sel.periods)
    assert "[encoder_lines]" not in format_calibration(plain)
    with pytest.raises(InputError, match=r"line_tests must be a tuple of LineTest"):
        GainErrorFit(current=g.current, position=g.position, force=g.force, x0=g.x0, fit_offset=g.fit_offset,
                     rho=g.rho, length_scale=g.length_scale, white_std=g.white_std, line_tests=(1.0,))
