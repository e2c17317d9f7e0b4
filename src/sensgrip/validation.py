"""Validation of numbers and arrays: one module, one behaviour, one error style.

Every public entry point of sensgrip (dataclass ``__post_init__``, pure functions called by
users, file loaders) checks its inputs with these helpers, so that the same value is accepted
or refused the same way everywhere and every message reads alike::

    <owner>: <name> must be <what was expected> [<unit>], got <value>

What counts as a number
-----------------------
A *real number* is a Python ``int`` or ``float`` or a numpy integer or floating scalar
(``np.int64(2)`` and ``np.float32(0.5)`` are numbers).  ``bool`` and ``np.bool_`` are refused
although Python treats them as integers: ``True`` for a stiffness is a bug in the caller, not a
value of 1.  Complex numbers, strings and ``None`` are refused.  Nothing is clamped, rounded or
repaired; a value is returned converted (``float``/``int``) or the call raises.

The error type is :class:`sensgrip.errors.InputError` (a ``ValueError``) unless the caller
passes a subclass with ``error=`` (design files raise :class:`~sensgrip.errors.DesignError`,
logs :class:`~sensgrip.errors.LogFormatError`).

This module is a leaf: it imports only :mod:`sensgrip.errors`, so every layer may use it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from sensgrip.errors import InputError

__all__ = [
    "as_finite",
    "as_finite_array",
    "as_positive_array",
    "as_real_array",
    "as_signal",
    "is_real",
    "readonly",
    "readonly_index",
    "readonly_owned",
    "require_below",
    "require_bool",
    "require_choice",
    "require_finite",
    "require_integer",
    "require_non_negative",
    "require_number",
    "require_point",
    "require_positive",
    "require_rng",
    "require_same_length",
]


def is_real(value: Any) -> bool:
    """True for a real scalar number (int, float, numpy integer/floating), never for a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _prefix(owner: str, name: str) -> str:
    return f"{owner}: {name}" if owner else name


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def require_number(owner: str, name: str, value: Any, unit: str, *, low: float | None = None,
                   high: float | None = None, low_inclusive: bool = True, high_inclusive: bool = True,
                   why: str = "", error: type[InputError] = InputError) -> float:
    """Return ``value`` as a float, or raise unless it is a finite real number within bounds.

    Parameters
    ----------
    owner, name : str
        Who checks (class or function) and which argument, for the message.
    value : Any
        The value to check [unit].
    unit : str
        Unit of the value, for the message ("" for a dimensionless count).
    low, high : float or None
        Bounds; None leaves that side open.
    low_inclusive, high_inclusive : bool
        Whether the bound itself is accepted.
    why : str
        Reason for the bounds, appended to the message in parentheses.
    error : type
        Error class raised (a subclass of :class:`~sensgrip.errors.InputError`).
    """
    ok = is_real(value) and math.isfinite(value)
    if ok and low is not None:
        ok = value >= low if low_inclusive else value > low
    if ok and high is not None:
        ok = value <= high if high_inclusive else value < high
    if not ok:
        conditions = []
        if low is not None:
            conditions.append(f"{'>=' if low_inclusive else '>'} {low:g}")
        if high is not None:
            conditions.append(f"{'<=' if high_inclusive else '<'} {high:g}")
        bounds = f" {' and '.join(conditions)}" if conditions else ""
        reason = f" ({why})" if why else ""
        raise error(f"{_prefix(owner, name)} must be a finite number{bounds}{_unit(unit)}{reason}, got {value!r}")
    return float(value)


def require_finite(owner: str, name: str, value: Any, unit: str, *,
                   error: type[InputError] = InputError) -> float:
    """Return ``value`` as a float, or raise unless it is a finite real number."""
    if not (is_real(value) and math.isfinite(value)):
        raise error(f"{_prefix(owner, name)} must be a finite number{_unit(unit)}, got {value!r}")
    return float(value)


def require_positive(owner: str, name: str, value: Any, unit: str, *,
                     error: type[InputError] = InputError) -> float:
    """Return ``value`` as a float, or raise unless it is a finite real number > 0."""
    if not (is_real(value) and math.isfinite(value) and value > 0):
        raise error(f"{_prefix(owner, name)} must be a positive finite number{_unit(unit)}, got {value!r}")
    return float(value)


def require_non_negative(owner: str, name: str, value: Any, unit: str, *,
                         error: type[InputError] = InputError) -> float:
    """Return ``value`` as a float, or raise unless it is a finite real number >= 0."""
    if not (is_real(value) and math.isfinite(value) and value >= 0):
        raise error(f"{_prefix(owner, name)} must be a non-negative finite number{_unit(unit)}, got {value!r}")
    return float(value)


def require_below(owner: str, name: str, value: float, bound: float, unit: str, why: str, *,
                  error: type[InputError] = InputError) -> None:
    """Raise unless ``value < bound`` (``why`` explains the bound)."""
    if not value < bound:
        raise error(f"{_prefix(owner, name)} must be below {bound!r}{_unit(unit)} ({why}), got {value!r}")


def require_integer(owner: str, name: str, value: Any, *, low: int | None = None, high: int | None = None,
                    error: type[InputError] = InputError) -> int:
    """Return ``value`` as an int, or raise unless it is an integer (numpy integers too) in bounds.

    A float with an integral value (``2.0``) is refused: a count given as a float is usually a
    unit or a parsing mistake upstream.
    """
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if ok and low is not None:
        ok = value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        conditions = []
        if low is not None:
            conditions.append(f">= {low}")
        if high is not None:
            conditions.append(f"<= {high}")
        bounds = f" {' and '.join(conditions)}" if conditions else ""
        raise error(f"{_prefix(owner, name)} must be an integer{bounds}, got {value!r}")
    return int(value)


def require_bool(owner: str, name: str, value: Any, *, error: type[InputError] = InputError) -> bool:
    """Return ``value``, or raise unless it is a ``bool`` (or ``np.bool_``)."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{_prefix(owner, name)} must be True or False, got {value!r}")
    return bool(value)


def require_choice(owner: str, name: str, value: Any, choices: Iterable[Any], *,
                   error: type[InputError] = InputError) -> Any:
    """Return ``value``, or raise unless it is one of ``choices`` (listed in the message)."""
    options = list(choices)
    try:
        found = value in options
    except TypeError:  # unhashable or uncomparable value: it is not one of the choices
        found = False
    if not found:
        listed = ", ".join(repr(c) for c in sorted(options, key=str))
        raise error(f"{_prefix(owner, name)} must be one of {listed}, got {value!r}")
    return value


def require_point(owner: str, name: str, value: Any, unit: str = "m", *,
                  error: type[InputError] = InputError) -> tuple[float, float]:
    """Return ``value`` as two floats, or raise unless it is a pair of finite real coordinates."""
    try:
        coords = tuple(value)
    except TypeError:
        coords = ()
    if len(coords) != 2 or not all(is_real(v) and math.isfinite(v) for v in coords):
        raise error(f"{_prefix(owner, name)} must be two finite coordinates{_unit(unit)}, got {value!r}")
    return float(coords[0]), float(coords[1])


def require_rng(owner: str, rng: Any) -> np.random.Generator:
    """Return ``rng``, or raise unless it is a :class:`numpy.random.Generator`."""
    if not isinstance(rng, np.random.Generator):
        raise InputError(
            f"{_prefix(owner, 'rng')} must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), "
            f"got {rng!r}"
        )
    return rng


def as_real_array(owner: str, name: str, values: Any, unit: str, *,
                  error: type[InputError] = InputError) -> np.ndarray:
    """Return ``values`` as a float64 array of any shape; raise on bools, strings or complex values.

    No check of shape or finiteness (callers with richer context, e.g. a log naming the time of
    a NaN sample, check those themselves); :func:`as_signal`, :func:`as_finite_array` and
    :func:`as_positive_array` build on it.  Integer arrays are converted, nothing is rounded.
    """
    raw = np.asarray(values)
    if np.iscomplexobj(raw):
        raise error(f"{_prefix(owner, name)} holds complex values; expected real numbers{_unit(unit)}")
    if raw.dtype == np.bool_ or raw.dtype.kind not in "iuf":
        raise error(f"{_prefix(owner, name)} must hold numbers{_unit(unit)}, got dtype {raw.dtype}")
    return raw.astype(np.float64, copy=False)


def as_signal(owner: str, name: str, values: Any, unit: str, *, min_samples: int = 1,
              error: type[InputError] = InputError) -> np.ndarray:
    """Return ``values`` as a float64 1-D array; raise on a bad dtype, shape, length or NaN/inf.

    Parameters
    ----------
    owner, name : str
        Function and argument, for the message.
    values : array_like
        The samples [unit].
    unit : str
        Unit of the samples, for the message.
    min_samples : int
        Fewest samples accepted.
    error : type
        Error class raised.
    """
    arr = as_real_array(owner, name, values, unit, error=error)
    if arr.ndim != 1:
        raise error(f"{_prefix(owner, name)} must be 1-D (one value per sample){_unit(unit)}, got shape {arr.shape}")
    # a finite sum proves every sample finite (NaN and inf propagate) in one pass and no temporary;
    # only a non-finite sum (a bad sample, or an overflow of finite ones) looks sample by sample
    with np.errstate(over="ignore", invalid="ignore"):  # inf - inf or an overflow: the slow look decides
        total = float(np.sum(arr))
    bad = np.empty(0, dtype=np.intp) if math.isfinite(total) else np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        k = int(bad[0])
        raise error(
            f"{_prefix(owner, name)} holds {float(arr[k])!r} at sample {k} ({bad.size} non-finite sample(s) in all); "
            f"every sample must be finite{_unit(unit)}"
        )
    if arr.size < min_samples:
        raise error(f"{_prefix(owner, name)} needs at least {min_samples} samples, got {arr.size}")
    return arr


def as_positive_array(owner: str, name: str, values: Any, unit: str, *,
                      error: type[InputError] = InputError) -> np.ndarray:
    """Return ``values`` (a scalar or an array of any shape) as float64; raise unless all > 0 and finite."""
    arr = as_real_array(owner, name, values, unit, error=error)
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise error(f"{_prefix(owner, name)} must be positive and finite{_unit(unit)}, got {values!r}")
    return arr


def as_finite_array(owner: str, name: str, values: Any, unit: str, *,
                    error: type[InputError] = InputError) -> np.ndarray:
    """Return ``values`` (a scalar or an array of any shape) as float64; raise unless all are finite.

    Unlike :func:`as_signal` the shape is free (formulas broadcast); like it, bools, strings and
    complex values are refused rather than converted.
    """
    arr = as_real_array(owner, name, values, unit, error=error)
    if arr.ndim == 0 or arr.size == 0:
        if arr.size == 0 or not np.isfinite(arr):
            raise error(f"{_prefix(owner, name)} must be finite{_unit(unit)}, got {values!r}")
        return arr
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        k = int(bad[0])
        where = f"sample {k}" if arr.ndim == 1 else f"index {tuple(int(j) for j in np.unravel_index(k, arr.shape))}"
        raise error(
            f"{_prefix(owner, name)} holds {float(arr.flat[k])!r} at {where} ({bad.size} non-finite value(s) in all); "
            f"every value must be finite{_unit(unit)}"
        )
    return arr


def require_same_length(owner: str, **arrays: np.ndarray) -> None:
    """Raise unless all ``arrays`` have the same length, listing each length."""
    lengths = {name: arr.shape[0] for name, arr in arrays.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{name} has {n}" for name, n in lengths.items())
        raise InputError(f"{owner}: arrays must have one value per sample, but {listed} samples")


def readonly(arr: Any) -> np.ndarray:
    """Return a read-only float64 copy of ``arr`` (results never alias caller arrays)."""
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def readonly_index(arr: Any) -> np.ndarray:
    """Return a read-only int64 copy of an index array."""
    out = np.array(arr, dtype=np.int64, copy=True)
    out.setflags(write=False)
    return out


def readonly_owned(arr: Any, dtype: type = np.float64) -> np.ndarray:
    """:func:`readonly` (``dtype`` float64) or a read-only copy in an integer ``dtype``, except that
    an array of that dtype which is already read-only and owns its memory is returned as is.

    For a result built from arrays its producer made and froze (``setflags(write=False)``): they
    alias nothing of a caller's, and on a 1e7-sample log the copy would cost 80 MB each.  An
    integer copy must hold the values exactly: a code that does not fit the narrower dtype is
    refused, never wrapped.
    """
    if isinstance(arr, np.ndarray) and arr.dtype == dtype and arr.base is None and not arr.flags.writeable:
        return arr
    if not np.issubdtype(dtype, np.integer):
        return readonly(arr)
    src = np.asarray(arr)
    if src.size and not np.issubdtype(src.dtype, np.integer) and not np.all(np.isfinite(src)):
        raise InputError(f"readonly_owned: integer codes expected, got non-finite values in an array of shape "
                         f"{src.shape}")
    out = src.astype(dtype, copy=True)
    if src.size and not np.array_equal(out, src):
        info = np.iinfo(dtype)
        raise InputError(f"readonly_owned: integer codes in [{info.min}, {info.max}] expected ({np.dtype(dtype).name}), "
                         f"got values from {float(src.min()):.6g} to {float(src.max()):.6g}")
    out.setflags(write=False)
    return out


def as_finite(owner: str, name: str, values: Any, unit: str, *,
              error: type[InputError] = InputError) -> float | np.ndarray:
    """Return a real scalar as a float and anything else as a float64 array (any shape); raise on NaN/inf.

    The entry check of the device functions that take a scalar or an array: a scalar stays a
    Python float (scalar callers keep scalar results), an array-like becomes float64.

    Parameters
    ----------
    owner, name : str
        Function and argument, for the message.
    values : float or array_like
        The value(s) [unit].
    unit : str
        Unit, for the message.
    error : type
        Error class raised.
    """
    if is_real(values):
        return require_finite(owner, name, values, unit, error=error)
    return as_finite_array(owner, name, values, unit, error=error)
