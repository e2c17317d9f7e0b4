"""The second finger's lag when no second touch was located (contact_forces.unseen_lag): F^'s slope either
side of the first touch tells fingers that touch together from a finger that lags."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.contact_forces import (
    SECOND_TOUCH_SCAN_STEP,
    SECOND_TOUCH_SPAN,
    contact_force_table,
    unseen_lag,
)
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM

D = 88.0 * MM
#: the scan's step [m]: a bracket's ends keep half of it as tolerance (module notes of unseen_lag)
STEP = SECOND_TOUCH_SCAN_STEP * SECOND_TOUCH_SPAN


@pytest.fixture(scope="module")
def gripper() -> GripperModel:
    return GripperModel(load_design("nylon"))


def _pass(gripper: GripperModel, delay: float, scale: float, seed: int = 0, end: float = 2.5 * MM):
    """A clamping pass of the model's two fingers, the second ``delay`` behind the first: X from 1 mm before the
    touch to ``end`` after it in 1 um steps, F^ = s (leading + lagging finger's share) + 3 mN of white noise (the
    twin's F^ scatter per sample)."""
    table = contact_force_table(gripper, D)
    x = np.arange(table.x_touch - 1.0 * MM, table.x_touch + end, 1.0e-6)
    force = 2.0 * (table.finger_force(x, scale) + table.lagging_finger_force(x, delay, scale)) / 2.0
    force = force + np.random.default_rng(seed).normal(0.0, 3e-3, x.size)
    return x, force, table.x_touch, float(x[-1])


@pytest.mark.parametrize("scale", [1.0, 1.2])
def test_fingers_that_touch_together_read_a_lag_within_half_the_span(gripper, scale):
    """No lag: the slope after the touch is both fingers' (q near 1), and the lag is put within [0, span / 2]
    and half a step (the old rule: uniform over the 2.5 mm of travel, 1.25 +- 0.72 mm); a hinge factor cancels
    from q."""
    x, f, on, end = _pass(gripper, 0.0, scale)
    found = unseen_lag(x, f, on, end, D, gripper)
    # q within 0.1 of 1: the model's own curves, 3 mN noise over 300 samples a side
    assert found.verdict == "with_first_touch" and abs(found.slope_fraction - 1.0) < 0.1
    assert (found.low, found.high) == (0.0, 0.5 * SECOND_TOUCH_SPAN + 0.5 * STEP)
    assert found.sigma == pytest.approx(found.high / np.sqrt(12.0), rel=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1.2])
def test_a_finger_lagging_as_table_5s_reads_as_one_finger(gripper, scale):
    """A lag of 0.78 mm (Table 5's region I), beyond the span: q near 0; the sliding span brackets the second
    touch to two steps (0.15 mm: a 1-sigma of 43 um, where [span / 2, travel] before the scan stated 0.68 mm)."""
    x, f, on, end = _pass(gripper, 0.78 * MM, scale)
    found = unseen_lag(x, f, on, end, D, gripper)
    assert found.verdict == "after_span" and abs(found.slope_fraction) < 0.1
    assert found.low <= 0.78 * MM <= found.high and found.high - found.low == pytest.approx(2.0 * STEP)


@pytest.mark.parametrize("lag_mm", [0.2, 0.3, 0.5, 1.2, 2.0])
def test_the_sliding_span_brackets_the_second_touch(gripper, lag_mm):
    """Every lag from two thirds of the span to 2 mm of a 2.5 mm travel within its two-step bracket, on two
    noise seeds (the brackets' half-step tolerance holds q = 1/2 at half the span: 0.49-0.54 there)."""
    for seed in (0, 1):
        x, f, on, end = _pass(gripper, lag_mm * MM, 1.2, seed)
        found = unseen_lag(x, f, on, end, D, gripper)
        assert found.low <= lag_mm * MM <= found.high, (seed, found)
        assert found.high - found.low == pytest.approx(2.0 * STEP)


def test_a_finger_that_never_touches_keeps_the_first_spans_verdict(gripper):
    """A lag of 3 mm on 2.5 mm of travel: no span reads both fingers, and the lag stays within [span / 2,
    travel], the first span's verdict alone (the second touch may lie within the last span, where the
    modelled lagging share is least sure: module notes; a lag past the travel splits F^ as one at it)."""
    x, f, on, end = _pass(gripper, 3.0 * MM, 1.2)
    found = unseen_lag(x, f, on, end, D, gripper)
    assert (found.low, found.high) == (pytest.approx(0.5 * SECOND_TOUCH_SPAN), pytest.approx(end - on))


@pytest.mark.parametrize(("share", "low", "high"), [(1.0 / 3.0, 0.6, 0.9), (2.0 / 3.0, 0.1, 0.4)])
def test_a_lag_inside_the_span_lowers_q_through_one_half_at_half_the_span(gripper, share, low, high):
    """A lag of a third of the span reads q 0.73-0.78 and two thirds 0.25-0.29 (seeds 0 and 1; the slopes are
    least-squares lines through a kinked curve: q is 1/2 near half the span, 0.49-0.54 at exactly half), so the
    first stays with the first touch and the second does not (bands: +-0.1 around those for the seeds)."""
    x, f, on, end = _pass(gripper, share * SECOND_TOUCH_SPAN, 1.2)
    found = unseen_lag(x, f, on, end, D, gripper)
    assert low < found.slope_fraction < high
    assert found.verdict == ("with_first_touch" if share < 0.5 else "after_span")


def test_a_late_onset_keeps_its_sigmas_clear_of_the_free_slope(gripper):
    """An onset read 80 um late (the 85 / 86 mm first touch on the twin reads up to 92 um late at a stated
    20-80 um): without its sigma the span before it holds 80 um of contact, the free slope reads high and q
    0.13, one finger where both touched; with its 40 um sigma both spans stay 2 sigma clear, q is 0.99, and the
    interval widens by the margin to [0, 2 m + span / 2 + step / 2] = [0, 0.35 mm] (q bands +-0.1 as above)."""
    x, f, on, end = _pass(gripper, 0.0, 1.2)
    blind = unseen_lag(x, f, on + 80e-6, end, D, gripper)
    assert blind.verdict == "after_span" and blind.slope_fraction < 0.25
    found = unseen_lag(x, f, on + 80e-6, end, D, gripper, onset_sigma=40e-6)
    assert found.verdict == "with_first_touch" and abs(found.slope_fraction - 1.0) < 0.1
    assert found.high == pytest.approx(4 * 40e-6 + 0.5 * SECOND_TOUCH_SPAN + 0.5 * STEP, rel=1e-12)


def test_without_the_samples_the_lag_is_uniform_over_the_travel(gripper):
    """Travel shorter than the span, or no free path before the touch: no test, the old rule."""
    x, f, on, end = _pass(gripper, 0.0, 1.2, end=0.2 * MM)
    short = unseen_lag(x, f, on, end, D, gripper)
    assert short.verdict == "unknown" and (short.low, short.high) == (0.0, pytest.approx(end - on))
    x, f, on, end = _pass(gripper, 0.0, 1.2)
    after = x >= on
    none_before = unseen_lag(x[after], f[after], on, end, D, gripper)
    assert none_before.verdict == "unknown" and none_before.delay == pytest.approx(0.5 * (end - on))
    assert dataclasses.replace(none_before).sigma == pytest.approx((end - on) / np.sqrt(12.0))


def test_bad_arguments_are_named(gripper):
    x, f, on, end = _pass(gripper, 0.0, 1.2)
    with pytest.raises(InputError, match="span"):
        unseen_lag(x, f, on, end, D, gripper, span=0.0)
    with pytest.raises(InputError, match="onset_sigma"):
        unseen_lag(x, f, on, end, D, gripper, onset_sigma=-1e-6)
    with pytest.raises(InputError, match="onset_x"):
        unseen_lag(x, f, float("nan"), end, D, gripper)
    with pytest.raises(InputError, match="force"):
        unseen_lag(x, f[:-1], on, end, D, gripper)


def test_analyze_reads_a_symmetric_grippers_half_contact_force_with_its_fingers_together(twin_backend,
                                                                                        stage_calibration, gripper):
    """The twin with both fingers printed alike (no region I, so no second touch to locate), 88 mm: the old
    rule took the lag as half the travel since the touch (1.5 mm) and read the leading proximal force 15-17 %
    high at a 12 % sigma (benchmarks/half_contact_forces.py); the slope test puts both fingers' touches
    together.  Bounds: within 2 stated sigma, and a sigma below 4 % of the reading (the twin's grasps read
    1.5-1.7 %, benchmarks/half_contact_forces.py)."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.analyze import analyze
    from sensgrip.experiments import Grasp, run

    cfg = twin_backend.config
    sym = TwinBackend.from_config(dataclasses.replace(
        cfg, imperfections=dataclasses.replace(cfg.imperfections, finger_onset_spread=0.0)))
    log = run(Grasp(diameter=D, periods=1.5), sym, seed=3)
    res = analyze(log, stage_calibration, design=gripper)
    k = res.end_of_clamping
    forces = res.contact_forces_at_end_of_clamping()
    # the leading finger: the one the truth touches first (benchmarks/estimation_figures.py's scoring)
    right, left = log.ground_truth("true_f_proximal_n"), log.ground_truth("true_f_proximal_l_n")
    truth = float((right if np.argmax(right > 0) <= np.argmax(left > 0) else left)[k])
    assert abs(forces["proximal"] - truth) <= 2.0 * forces["proximal_sigma"], (forces, truth)
    assert forces["proximal_sigma"] < 0.04 * forces["proximal"]
    assert any("slope after the touch is both fingers'" in n for n in res.notes)
