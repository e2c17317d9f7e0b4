"""The :class:`Log` type: one time axis and named, unit-suffixed channels.

One ``Log`` type is shared by the digital twin and any real rig, so every estimator reads the
same structure whatever produced it.  Time lives on axis 0 as the separate field
:attr:`Log.time` (channel name ``t_s``, unit ``s``); every other signal is a 1-D float64 channel
of the same length whose name ends in an SI unit suffix (``x_act_m``, ``i_vcm_a``), so a value is
never separated from its unit (see :data:`UNIT_SUFFIXES`).

Channels whose names start with ``true_`` hold ground truth (what the twin knows and a sensor
cannot measure).  They are stored next to the measured channels but :meth:`Log.channel` refuses
to return them: estimators read through :meth:`Log.channel`, benchmarks and tests read truth
through the explicit :meth:`Log.ground_truth`.  Truth in the metadata (``metadata["truth"]``)
is fenced the same way (:class:`sensgrip.metadata.LogMetadata`; read it with
:meth:`Log.ground_truth_metadata`).

The constructor validates structure only (shapes, finiteness, monotonic time, names, units);
the readers in :mod:`sensgrip.io` additionally check that magnitudes fit their units
(:mod:`sensgrip.io.checks`), because files come from users and the twin does not make unit
mistakes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from sensgrip.errors import InputError, LogFormatError, ProtectedChannelError
from sensgrip.metadata import LogMetadata
from sensgrip.validation import as_real_array, is_real, readonly, require_finite

#: name of the time axis; its unit is always seconds
TIME = "t_s"
#: names a file's time axis may have, in order of preference: sensgrip's, then Simulink's (``tout``,
#: a Structure-with-time's ``time``) and the bare ``t``; every reader takes this one list
TIME_ALIASES = (TIME, "tout", "time", "t")

#: prefix of ground-truth channels, which estimators may not read
TRUE_PREFIX = "true_"

#: unit implied by each channel-name suffix.  Matched longest first, so ``_n_per_m`` wins over
#: ``_m`` and ``_m_per_s`` over ``_s``.  Units are spelled as in the SI brochure, ASCII only.
UNIT_SUFFIXES: Mapping[str, str] = MappingProxyType(
    {
        "_s": "s",
        "_a": "A",
        "_m": "m",
        "_kg": "kg",
        "_n": "N",
        "_v": "V",
        "_c": "degC",
        "_k": "K",
        "_rad": "rad",
        "_n_per_m": "N/m",
        "_hz": "Hz",
        "_ohm": "ohm",
        "_w": "W",
        "_m_per_s": "m/s",
        "_rad_per_s": "rad/s",
    }
)

#: channels (after any ``true_`` prefix) that are dimensionless codes and so carry no suffix;
#: ``pose`` is the contact state as a float code 0 / 1 / 2 (no / half / full contact)
DIMENSIONLESS_NAMES: Mapping[str, str] = MappingProxyType({"pose": "1"})

# Suffixes that hold a non-SI unit: only used to make the "no unit suffix" error helpful.
# suffix -> (the conversion, the factor to SI as a channel map writes it, the SI suffix); encoder counts
# take the encoder's resolution: 1e-6 m for 1 um per count (the rig's encoder, the finder's lab logs)
_NON_SI_HINTS: Mapping[str, tuple[str, str, str]] = MappingProxyType(
    {
        "_mm": ("millimetres: divide by 1000 and rename to ..._m", "1e-3", "_m"),
        "_um": ("micrometres: divide by 1e6 and rename to ..._m", "1e-6", "_m"),
        "_counts": ("encoder counts: multiply by the resolution (1 um per count: 1e-6) and rename to ..._m",
                    "1e-6", "_m"),
        "_cnt": ("encoder counts: multiply by the resolution (1 um per count: 1e-6) and rename to ..._m",
                 "1e-6", "_m"),
        "_ma": ("milliamperes: divide by 1000 and rename to ..._a", "1e-3", "_a"),
        "_ms": ("milliseconds: divide by 1000 and rename to ..._s", "1e-3", "_s"),
        "_mv": ("millivolts: divide by 1000 and rename to ..._v", "1e-3", "_v"),
        "_g": ("grams: divide by 1000 and rename to ..._kg", "1e-3", "_kg"),
        "_deg": ("degrees: multiply by pi/180 and rename to ..._rad", "0.017453292519943295", "_rad"),
        "_mn": ("millinewtons: divide by 1000 and rename to ..._n", "1e-3", "_n"),
    }
)


def mapping_hint(example: str) -> str:
    """How to apply the channel map ``example`` on reading (:mod:`sensgrip.io.channel_map`), for messages."""
    return f"--channels {example} (read_log's channels= in Python)"


_SUFFIXES_LONGEST_FIRST = tuple(sorted(UNIT_SUFFIXES, key=len, reverse=True))

# Channel names go verbatim into CSV headers and MATLAB variable names, so keep them to
# identifiers: a letter first, then lower/upper letters, digits and underscores.
_NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


class UnnamedChannelError(LogFormatError):
    """A channel name that is no identifier or has no unit suffix at all (``Icmd``): a file's own name,
    which a channel map (:mod:`sensgrip.io.channel_map`) can turn into a sensgrip name."""


def unit_from_name(name: str) -> str:
    """Return the unit a channel name implies by its suffix.

    Parameters
    ----------
    name : str
        Channel name such as ``"x_act_m"`` or ``"true_f_act_n"``; a ``true_`` prefix is ignored.

    Returns
    -------
    str
        The unit, e.g. ``"m"``, ``"N/m"``, ``"degC"``; ``"1"`` for dimensionless codes
        (:data:`DIMENSIONLESS_NAMES`).

    Raises
    ------
    LogFormatError
        If the name is not an identifier or ends in no known unit suffix; the message names the
        suffixes sensgrip knows (and the conversion, for common non-SI suffixes such as ``_mm``).
    """
    if not isinstance(name, str) or _NAME_RE.fullmatch(name) is None:
        raise UnnamedChannelError(
            f"channel name {name!r} is not valid: use a letter followed by letters, digits and "
            "underscores, ending in a unit suffix such as _m or _a"
        )
    base = name.removeprefix(TRUE_PREFIX)
    if base in DIMENSIONLESS_NAMES:
        return DIMENSIONLESS_NAMES[base]
    for suffix in _SUFFIXES_LONGEST_FIRST:
        # the suffix must follow something: a channel called just "_m" names no quantity
        if base.endswith(suffix) and len(base) > len(suffix):
            return UNIT_SUFFIXES[suffix]
    lowered = base.lower()
    for suffix, (hint, factor, si) in _NON_SI_HINTS.items():
        if lowered.endswith(suffix):
            example = f"{name}*{factor}={name[: len(name) - len(suffix)]}{si}"
            raise LogFormatError(
                f"channel {name!r} has a non-SI unit suffix {suffix!r} ({hint}); sensgrip logs are SI: "
                f"convert it on reading with {mapping_hint(example)}"
            )
    known = ", ".join(sorted(UNIT_SUFFIXES))
    raise UnnamedChannelError(
        f"channel {name!r} has no unit suffix; sensgrip channel names end in one of {known} "
        f"(or are one of {', '.join(sorted(DIMENSIONLESS_NAMES))})"
    )


def is_ground_truth(name: str) -> bool:
    """Return whether ``name`` is a ground-truth channel (starts with ``true_``)."""
    return name.startswith(TRUE_PREFIX)


def first_non_finite(values: np.ndarray) -> int | None:
    """Return the index of the first NaN or infinity in ``values``, or ``None``."""
    bad = np.flatnonzero(~np.isfinite(values))
    return int(bad[0]) if bad.size else None


def non_finite_report(time: np.ndarray, columns: Mapping[str, np.ndarray]) -> tuple[str, int, str] | None:
    """The first non-finite value of ``columns`` and where the rest are, or ``None`` when all are finite.

    A logger's dropout (a buffer underrun, a sensor's timeout) writes NaN into every channel of the
    same rows; the report says how many rows, where the bad rows start and end, which other channels
    are hit, and the remedy: sensgrip fills no gap (an interpolated position would be data nobody
    measured), so the rows go or the log is cut.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, same length as each column [s].
    columns : Mapping[str, numpy.ndarray]
        Channel name -> values (1-D, float).

    Returns
    -------
    (name, k, text) or None
        The first channel holding a non-finite value, the sample of its first one, and the text
        that follows a message's "<name> holds <value> at sample <k>".
    """
    bad = {name: ~np.isfinite(values) for name, values in columns.items()}
    bad = {name: mask for name, mask in bad.items() if mask.any()}
    if not bad:
        return None
    first = next(iter(bad))
    k = int(np.flatnonzero(bad[first])[0])
    where = np.flatnonzero(np.logical_or.reduce(list(bad.values())))
    k0, k1 = int(where[0]), int(where[-1])
    stretches = 1 + int(np.count_nonzero(np.diff(where) > 1))
    others = [name for name in bad if name != first]
    also = f", also in {', '.join(map(repr, others))}" if others else ""
    span = (f"sample {k0} (t = {float(time[k0])!r} s)" if k0 == k1 else
            f"samples {k0} to {k1} (t = {float(time[k0])!r} to {float(time[k1])!r} s"
            f"{'' if stretches == 1 else f', in {stretches} stretches'})")
    return first, k, (f"{where.size} non-finite sample(s) in all, {span}{also}: a logger dropout? sensgrip fills "
                      "no gap: delete those rows (the time axis then has a gap) or keep only the samples before "
                      "or after them")


def first_non_increasing(time: np.ndarray) -> int | None:
    """Return the first index ``k`` with ``time[k] <= time[k - 1]``, or ``None``."""
    # compare rather than diff: a difference of two huge times can overflow to inf
    bad = np.flatnonzero(time[1:] <= time[:-1])
    return int(bad[0]) + 1 if bad.size else None


def _as_float_vector(name: str, values: object, unit: str) -> np.ndarray:
    """Return a read-only float64 1-D copy of ``values`` or raise naming the channel."""
    arr = as_real_array("", f"channel {name!r}", values, unit, error=LogFormatError)
    if arr.ndim != 1:
        raise LogFormatError(f"channel {name!r} must be 1-D (time on axis 0), got shape {arr.shape}")
    # copy: the caller's array must not alias a frozen Log
    return readonly(arr)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Log:
    """A time series of named channels with units and metadata.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, float64 1-D, finite, strictly increasing, at least 2 samples [s].
    channels : Mapping[str, numpy.ndarray]
        Channel name -> float64 1-D array of the same length as ``time``, finite.  Names end in a
        unit suffix (:func:`unit_from_name`); ``true_*`` names hold ground truth.  The order is
        kept (it is the column order of files).  Stored as read-only copies.
    units : Mapping[str, str], optional
        Channel name -> unit, plus ``"t_s": "s"``.  Missing entries are filled in from the name
        suffix; an entry that contradicts the suffix is an error.
    metadata : Mapping[str, object], optional
        JSON-able values.  Well-known keys: ``design`` (preset name or dict), ``disk``,
        ``protocol``, ``seed`` (int or None), ``versions`` (package -> version string) and
        ``truth`` (what a rig could not know; stored as a :class:`~sensgrip.metadata.LogMetadata`
        that fences it off).

    Raises
    ------
    LogFormatError
        On any structural problem; the message names the channel, the sample index and value.

    Notes
    -----
    Two logs are equal when their times, channel names (in order), values, units and metadata
    are exactly equal.  ``log.channels`` is a read-only mapping of every channel, ground truth
    included (writers need it); estimators must read through :meth:`channel`, which refuses
    ``true_*`` names.
    """

    time: np.ndarray
    channels: Mapping[str, np.ndarray]
    units: Mapping[str, str] = field(default_factory=dict)
    metadata: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        time = _as_float_vector(TIME, self.time, "s")
        if time.size < 2:
            raise LogFormatError(f"time {TIME!r} needs at least 2 samples, got {time.size}")
        k = first_non_finite(time)
        if k is not None:
            raise LogFormatError(f"time {TIME!r} holds {float(time[k])!r} at sample {k}; time must be finite")
        k = first_non_increasing(time)
        if k is not None:
            what = "a duplicated time stamp" if time[k] == time[k - 1] else "time goes backwards"
            raise LogFormatError(
                f"time {TIME!r} must be strictly increasing: sample {k} (t = {float(time[k])!r} s) does not "
                f"exceed sample {k - 1} (t = {float(time[k - 1])!r} s), {what}"
            )
        if not isinstance(self.channels, Mapping):
            raise LogFormatError(f"channels must be a mapping of name -> array, got {type(self.channels).__name__}")
        channels: dict[str, np.ndarray] = {}
        for name, values in self.channels.items():
            if name == TIME:
                raise LogFormatError(f"{TIME!r} is the time axis, pass it as time=, not as a channel")
            unit = unit_from_name(name)  # validates the name before it is used in messages
            arr = _as_float_vector(name, values, unit)
            if arr.size != time.size:
                raise LogFormatError(
                    f"channel {name!r} has {arr.size} samples but time {TIME!r} has {time.size}"
                )
            channels[name] = arr
        # after every channel is read: a dropout hits all of them, and the message says where in each
        report = non_finite_report(time, channels)
        if report is not None:
            name, k, text = report
            raise LogFormatError(f"channel {name!r} holds {float(channels[name][k])!r} at sample {k} "
                                 f"(t = {float(time[k])!r} s); {text}; channels must be finite")
        units = self._complete_units(channels)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "channels", MappingProxyType(channels))
        object.__setattr__(self, "units", MappingProxyType(units))
        object.__setattr__(self, "metadata", LogMetadata(self.metadata))

    def _complete_units(self, channels: Mapping[str, np.ndarray]) -> dict[str, str]:
        if not isinstance(self.units, Mapping):
            raise LogFormatError(f"units must be a mapping of name -> unit, got {type(self.units).__name__}")
        extra = [name for name in self.units if name != TIME and name not in channels]
        if extra:
            raise LogFormatError(f"units given for channels the log does not hold: {extra}")
        units = {TIME: "s"}
        for name in (TIME, *channels):
            implied = "s" if name == TIME else unit_from_name(name)
            declared = self.units.get(name, implied)
            if declared != implied:
                raise LogFormatError(
                    f"channel {name!r} is declared in {declared!r} but its name implies {implied!r}; "
                    "sensgrip logs are SI and the suffix states the unit"
                )
            units[name] = implied
        return units

    # -- comparison and display ---------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Log):
            return NotImplemented
        return (
            np.array_equal(self.time, other.time)
            and list(self.channels) == list(other.channels)
            and all(np.array_equal(self.channels[n], other.channels[n]) for n in self.channels)
            and dict(self.units) == dict(other.units)
            and self.metadata == other.metadata  # truth included
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays, like numpy: not hashable

    def __repr__(self) -> str:
        return (
            f"Log(n_samples={self.n_samples}, t=[{float(self.time[0])!r}, {float(self.time[-1])!r}] s, "
            f"channels={list(self.channels)}, metadata keys={sorted(self.metadata)})"
        )

    # -- size and timing ----------------------------------------------------------------

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time.size)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.time[-1]) - float(self.time[0])  # Python floats: no overflow warning

    @property
    def sample_rate(self) -> float:
        """Sample rate from the median sample spacing, robust to a few dropped samples [Hz]."""
        with np.errstate(over="ignore"):  # only absurd time spans overflow; inf is then right
            return float(1.0 / np.median(np.diff(self.time)))

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Names of all channels except time, in order, ground truth included."""
        return tuple(self.channels)

    @property
    def measured_names(self) -> tuple[str, ...]:
        """Names of the measured (not ``true_*``) channels, in order."""
        return tuple(n for n in self.channels if not is_ground_truth(n))

    @property
    def ground_truth_names(self) -> tuple[str, ...]:
        """Names of the ground-truth (``true_*``) channels, in order."""
        return tuple(n for n in self.channels if is_ground_truth(n))

    # -- access -------------------------------------------------------------------------

    def require(self, *names: str) -> None:
        """Raise unless every named channel is present.

        Parameters
        ----------
        *names : str
            Channel names (``t_s`` is always present).

        Raises
        ------
        LogFormatError
            Listing the missing channels and the channels the log holds.
        """
        missing = [n for n in names if n != TIME and n not in self.channels]
        if missing:
            raise LogFormatError(
                f"log is missing channel(s) {missing}; it holds {[TIME, *self.channels]}"
            )

    def channel(self, name: str) -> np.ndarray:
        """Return a measured channel (or the time axis ``t_s``) as a read-only array.

        Parameters
        ----------
        name : str
            Channel name, e.g. ``"i_vcm_a"`` [unit of its suffix].

        Raises
        ------
        ProtectedChannelError
            If ``name`` is a ground-truth ``true_*`` channel: estimators may not read truth.
        LogFormatError
            If the channel is missing (listing the channels present).
        """
        if is_ground_truth(name):
            raise ProtectedChannelError(
                f"channel {name!r} is ground truth; estimators may not read it "
                f"(benchmarks and tests use Log.ground_truth({name!r}))"
            )
        if name == TIME:
            return self.time
        self.require(name)
        return self.channels[name]

    def ground_truth(self, name: str) -> np.ndarray:
        """Return a ground-truth ``true_*`` channel; for benchmarks and tests only.

        Raises
        ------
        InputError
            If ``name`` does not start with ``true_`` (read measured channels with :meth:`channel`).
        LogFormatError
            If the channel is missing.
        """
        if not is_ground_truth(name):
            raise InputError(
                f"ground_truth() reads only {TRUE_PREFIX}* channels, got {name!r}; use channel({name!r})"
            )
        self.require(name)
        return self.channels[name]

    # -- derived logs -------------------------------------------------------------------

    def ground_truth_metadata(self) -> dict[str, object]:
        """Return the metadata's fenced ``truth`` entry (a deep copy); for benchmarks and tests only.

        Raises
        ------
        LogFormatError
            If the log holds no truth in its metadata (see :class:`sensgrip.metadata.LogMetadata`).
        """
        return self.metadata.ground_truth()

    def measured(self) -> Log:
        """Return a copy without the ground-truth ``true_*`` channels and the metadata's truth."""
        kept = {n: a for n, a in self.channels.items() if not is_ground_truth(n)}
        return Log(self.time, kept, {n: self.units[n] for n in kept}, dict(self.metadata))

    def with_channels(self, **arrays: np.ndarray) -> Log:
        """Return a new log with channels added, or replaced in place when the name exists.

        Parameters
        ----------
        **arrays : numpy.ndarray
            Name -> values, same length as :attr:`time` [unit of the name's suffix].
        """
        merged = dict(self.channels)
        merged.update(arrays)
        return Log(self.time, merged, {}, self.metadata)

    def slice(self, t0: float, t1: float | None = None) -> Log:
        """Return the samples with ``t0 <= t < t1`` (half-open, so slices tile without overlap).

        Parameters
        ----------
        t0 : float
            Start time, inclusive [s].
        t1 : float, optional
            End time, exclusive [s]; ``None`` (or ``inf``) keeps everything from ``t0`` on.

        Raises
        ------
        InputError
            If ``t0`` is not a finite number or ``t1`` neither finite, ``inf`` nor None.
        LogFormatError
            If fewer than 2 samples fall inside the interval.
        """
        t0 = require_finite("Log.slice", "t0", t0, "s")
        # +inf is "to the end" like None (callers compute open bounds); NaN, -inf and bools are refused
        open_end = t1 is None or (is_real(t1) and t1 == math.inf)
        end = math.inf if open_end else require_finite("Log.slice", "t1", t1, "s")
        keep = (self.time >= t0) & (self.time < end)
        count = int(np.count_nonzero(keep))
        if count < 2:
            raise LogFormatError(
                f"slice [{t0!r}, {end!r}) s holds {count} sample(s) of a log spanning "
                f"[{float(self.time[0])!r}, {float(self.time[-1])!r}] s; a Log needs at least 2"
            )
        return Log(self.time[keep], {n: a[keep] for n, a in self.channels.items()}, self.units, self.metadata)

    @staticmethod
    def concat(logs: Iterable[Log], metadata: Mapping[str, object] | None = None) -> Log:
        """Join logs end to end.

        Parameters
        ----------
        logs : sequence of Log
            Logs with the same channels in the same order; each must start after the previous
            one ends (time stays strictly increasing).
        metadata : Mapping[str, object], optional
            Metadata of the result.  ``None`` requires all logs to have equal metadata (it is
            not merged silently) and keeps it.

        Raises
        ------
        LogFormatError
            If the list is empty, the channels differ, the metadata differ with ``metadata=None``,
            or the times overlap.
        """
        logs = list(logs)
        if not logs:
            raise LogFormatError("concat needs at least one log, got none")
        first = logs[0]
        for k, other in enumerate(logs[1:], start=1):
            if list(other.channels) != list(first.channels):
                raise LogFormatError(
                    f"concat: log {k} has channels {list(other.channels)}, log 0 has {list(first.channels)}"
                )
            if metadata is None and other.metadata != first.metadata:
                raise LogFormatError(f"concat: log {k} has different metadata from log 0; pass metadata=")
        # the Log constructor reports any overlap with the sample index and times
        time = np.concatenate([log.time for log in logs])
        channels = {n: np.concatenate([log.channels[n] for log in logs]) for n in first.channels}
        return Log(time, channels, first.units, first.metadata if metadata is None else metadata)
