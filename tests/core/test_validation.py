"""The one validation module: the same value is accepted or refused the same way everywhere."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensgrip.errors import DesignError, InputError
from sensgrip.validation import (
    as_finite_array,
    as_positive_array,
    as_real_array,
    as_signal,
    readonly_owned,
    require_choice,
    require_integer,
    require_number,
    require_point,
    require_positive,
)


@pytest.mark.parametrize("value", [2, 2.5, np.int64(2), np.float32(0.5), np.float64(3.0)])
def test_numpy_scalars_are_numbers(value: object) -> None:
    """np.int64(2) and friends are numbers (the drift issue 6 names: one module rejected them)."""
    assert require_positive("Owner", "k", value, "N/m") == pytest.approx(float(value))  # exact conversion


@pytest.mark.parametrize("value", [True, np.bool_(True), "1", None, 1 + 0j, math.nan, math.inf, 0, -1])
def test_non_numbers_and_non_positive_are_refused(value: object) -> None:
    with pytest.raises(InputError, match=r"^Owner: k must be a positive finite number \[N/m\], got "):
        require_positive("Owner", "k", value, "N/m")


def test_error_class_is_the_callers() -> None:
    with pytest.raises(DesignError, match="hinge H1: length must be a finite number > 0 \\[m\\]"):
        require_number("hinge H1", "length", -1.0, "m", low=0.0, low_inclusive=False, error=DesignError)


def test_bounds_and_reason_in_message() -> None:
    assert require_number("P", "tilt", 1.0, "rad", low=-math.pi, high=math.pi) == 1.0
    with pytest.raises(InputError, match=r"tilt must be a finite number >= -3.14159 and <= 3.14159 \[rad\] \(a turn\), got 4"):
        require_number("P", "tilt", 4, "rad", low=-math.pi, high=math.pi, why="a turn")


def test_integer_rules() -> None:
    assert require_integer("P", "n", np.int64(3), low=1) == 3
    for bad in (2.0, True, "3", 0):
        with pytest.raises(InputError, match=r"P: n must be an integer >= 1, got "):
            require_integer("P", "n", bad, low=1)


def test_choice_lists_the_options() -> None:
    assert require_choice("P", "mode", "current", ("voltage", "current")) == "current"
    with pytest.raises(InputError, match=r"mode must be one of 'current', 'voltage', got 'amps'"):
        require_choice("P", "mode", "amps", ("voltage", "current"))
    with pytest.raises(InputError, match="must be one of"):
        require_choice("P", "mode", ["unhashable"], ("voltage",))


def test_point() -> None:
    assert require_point("H", "at", (1, np.float64(2.0))) == (1.0, 2.0)
    for bad in ((1.0,), (1.0, math.nan), "ab", 3.0):
        with pytest.raises(InputError, match=r"H: at must be two finite coordinates \[m\]"):
            require_point("H", "at", bad)


def test_signal_names_first_bad_sample() -> None:
    with pytest.raises(InputError, match=r"f: x holds nan at sample 2 \(1 non-finite sample\(s\) in all\)"):
        as_signal("f", "x", [0.0, 1.0, math.nan], "m")
    with pytest.raises(InputError, match="must be 1-D"):
        as_signal("f", "x", np.zeros((2, 2)), "m")
    with pytest.raises(InputError, match="needs at least 3 samples, got 2"):
        as_signal("f", "x", [0.0, 1.0], "m", min_samples=3)
    out = as_signal("f", "x", np.arange(3, dtype=np.int32), "m")
    assert out.dtype == np.float64


def test_positive_array_any_shape() -> None:
    assert as_positive_array("", "E", [[1.0, 2.0]], "Pa").shape == (1, 2)
    with pytest.raises(InputError, match=r"^E must be positive and finite \[Pa\]"):
        as_positive_array("", "E", [1.0, 0.0], "Pa")


def test_finite_array_any_shape_names_the_first_bad_element() -> None:
    """Formulas that broadcast take any shape; the message points at the first NaN/inf."""
    assert as_finite_array("f", "x", [[1.0, -2.0]], "m").shape == (1, 2)  # negative is fine
    assert as_finite_array("f", "x", np.int64(3), "m") == 3.0
    with pytest.raises(InputError, match=r"^f: x must be finite \[m\], got nan$"):
        as_finite_array("f", "x", math.nan, "m")
    with pytest.raises(InputError, match=r"^f: x holds inf at sample 2 \(1 non-finite value\(s\) in all\)"):
        as_finite_array("f", "x", [0.0, 1.0, math.inf], "m")
    with pytest.raises(InputError, match=r"^f: x holds nan at index \(1, 0\) \(2 non-finite"):
        as_finite_array("f", "x", [[0.0, 1.0], [math.nan, math.nan]], "m")
    with pytest.raises(InputError, match=r"^f: x must be finite \[m\], got \[\]$"):
        as_finite_array("f", "x", [], "m")


@pytest.mark.parametrize("value", [True, [True, False], "1", ["1", "2"], [1 + 2j], None])
def test_real_array_refuses_bools_strings_complex_and_objects(value: object) -> None:
    """np.asarray(value, dtype=float) would turn True and '1' into 1.0; the shared check refuses them."""
    with pytest.raises(DesignError, match=r"^f: x (must hold numbers \[m\], got dtype|holds complex values)"):
        as_real_array("f", "x", value, "m", error=DesignError)


def test_real_array_keeps_shape_and_non_finite_values() -> None:
    """No shape or finiteness rule: the caller (e.g. Log, which names the time of a NaN) adds them."""
    out = as_real_array("f", "x", np.array([[1, 2], [3, 4]], dtype=np.int32), "m")
    assert out.dtype == np.float64 and out.shape == (2, 2)
    assert np.isnan(as_real_array("f", "x", [math.nan], "m")[0])


def test_as_signal_tells_a_bad_sample_from_an_overflowing_sum() -> None:
    """The finite-sum shortcut must not refuse finite samples whose sum overflows, and must still
    name the first bad sample and count them all."""
    huge = np.full(4, 1e308)  # finite, but their sum is inf
    assert as_signal("f", "x", huge, "m") is huge  # not copied either
    with pytest.raises(InputError, match=r"^f: x holds inf at sample 1 \(2 non-finite sample\(s\) in all\)"):
        as_signal("f", "x", [1e308, math.inf, 0.0, -math.inf], "m")
    with pytest.raises(InputError, match=r"holds nan at sample 2 \(1 non-finite"):
        as_signal("f", "x", [1.0, 2.0, math.nan], "m")


def test_readonly_owned_keeps_only_frozen_arrays_nobody_else_holds() -> None:
    """A frozen array that owns its memory is kept; a caller's writeable array, a view, or another
    dtype is copied (results never alias a caller's array)."""
    frozen = np.arange(5.0)
    frozen.setflags(write=False)
    assert readonly_owned(frozen) is frozen
    writeable = np.arange(5.0)
    out = readonly_owned(writeable)
    assert out is not writeable and not out.flags.writeable and np.array_equal(out, writeable)
    view = frozen[1:]
    assert readonly_owned(view) is not view  # a view shares another array's memory
    codes = np.ones(3, dtype=np.int64)
    codes.setflags(write=False)
    assert readonly_owned(codes, np.int64) is codes
    assert readonly_owned(codes).dtype == np.float64  # another dtype: converted, so copied


def test_readonly_owned_narrows_integer_codes_only_when_exact() -> None:
    """Pose and path codes are stored as int8 (pose.CODE_DTYPE): a code that fits is narrowed, one
    that would wrap (300 -> 44) or a fractional or NaN code is refused, naming the range."""
    out = readonly_owned(np.array([-1, 0, 2], dtype=np.int64), np.int8)
    assert out.dtype == np.int8 and not out.flags.writeable and out.tolist() == [-1, 0, 2]
    with pytest.raises(InputError, match=r"integer codes in \[-128, 127\].*got values from 0 to 300"):
        readonly_owned(np.array([0, 300]), np.int8)
    with pytest.raises(InputError, match="integer codes"):
        readonly_owned(np.array([0.0, 1.5]), np.int8)
    with pytest.raises(InputError, match="non-finite"):
        readonly_owned(np.array([0.0, math.nan]), np.int8)
