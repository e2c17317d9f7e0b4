"""Unit plausibility checks for logs read from files.

A channel name states its unit (``x_act_m`` is metres), but a user exporting by hand can put
millimetres under that name.  The numbers then still form a valid log, and every estimate made
from it is silently off by 1000.  The readers therefore compare magnitudes against what the
gripper can physically produce and reject values that fit a common unit mistake.

Each rule is one row of :data:`RANGE_RULES` (or the time rule :func:`_check_time_axis`); a row
states the channels it applies to, the plausible range, the likely mistake, the fix and why the
range is what it is.  Rules are deliberately loose (several times the physical range): they are
meant to catch factors of 1000, not to police physics.  Pass ``check_units=False`` to a reader
to skip them for a log that legitimately exceeds a range.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import LogFormatError
from sensgrip.io.log import TIME, Log, is_ground_truth, mapping_hint


@dataclass(frozen=True, slots=True)
class RangeRule:
    """A plausible range of values for channels matched by name or unit.

    Parameters
    ----------
    pattern : str
        Regular expression that must match the whole channel name; ``None`` matches any name.
    unit : str or None
        Unit the channel must have (from its suffix), or ``None`` for any.
    low, high : float
        Plausible range, inclusive [unit of the channel].
    mistake : str
        What the numbers most likely are, e.g. ``"millimetres"``.
    expected : str
        What sensgrip expects, e.g. ``"metres"``.
    fix : str
        How to convert, e.g. ``"divide by 1000"``.
    reason : str
        Why the range is plausible (the physical bound it is derived from).
    factor : str or None, optional
        The fix as a channel map's factor (``"1e-3"``), so the message can show it applied on
        reading (``--channels x_act_m*1e-3=x_act_m``); ``None`` for a fix that is no factor.
    counts : bool, optional
        Values beyond the range that are all whole numbers reaching :data:`COUNTS_MIN` are read as
        a position encoder's raw counts rather than :attr:`mistake` (lengths only).
    """

    pattern: str | None
    unit: str | None
    low: float
    high: float
    mistake: str
    expected: str
    fix: str
    reason: str
    factor: str | None = None
    counts: bool = False

    def applies_to(self, name: str, unit: str) -> bool:
        """Return whether this rule covers channel ``name`` with unit ``unit``."""
        if self.unit is not None and unit != self.unit:
            return False
        return self.pattern is None or re.fullmatch(self.pattern, name) is not None


#: the range rules; for each channel the FIRST rule that applies is used, so specific rules
#: (slider displacement ``x_act*_m`` / ``x_cmd*_m``) come before the generic rule for their
#: unit (any other length, e.g. a fingertip coordinate, which reaches about 0.09 m)
RANGE_RULES: tuple[RangeRule, ...] = (
    RangeRule(
        r"(true_)?x_(act|cmd)\w*_m", "m", -0.05, 0.05, "millimetres", "metres", "divide by 1000",
        "actuator (slider) stroke is +-15 mm (project issue; presets use 10 mm): |x| > 0.05 m is 3x beyond it",
        "1e-3", True,
    ),
    RangeRule(
        None, "m", -1.0, 1.0, "millimetres", "metres", "divide by 1000",
        "the whole gripper spans about 0.2 m (design presets): no length reaches 1 m", "1e-3", True,
    ),
    RangeRule(
        None, "A", -20.0, 20.0, "milliamperes", "amperes", "divide by 1000",
        "the VCM drive runs at a few A; 20 A is far beyond any coil or amplifier sensgrip models", "1e-3",
    ),
    RangeRule(
        None, "V", -100.0, 100.0, "millivolts", "volts", "divide by 1000",
        "the VCM amplifier supply is tens of volts at most", "1e-3",
    ),
    RangeRule(
        None, "kg", -10.0, 10.0, "grams", "kilograms", "divide by 1000",
        "calibration loads and held objects weigh well under 10 kg", "1e-3",
    ),
    RangeRule(
        None, "degC", -50.0, 200.0, "kelvin", "degrees Celsius", "subtract 273.15",
        "coil insulation fails far below 200 degC; a lab is above -50 degC",
    ),
    RangeRule(
        None, "rad", -2.0 * np.pi, 2.0 * np.pi, "degrees", "radians", "multiply by pi/180",
        "flexure hinges and linkage angles turn far less than one revolution",
    ),
    RangeRule(
        None, "N", -1.0e4, 1.0e4, "millinewtons or a corrupted value", "newtons", "divide millinewtons by 1000",
        "the VCM gives a few N (4 N full scale, thesis II.G1) and the fingers a few N more; 1e4 N would "
        "crush any gripper sensgrip models",
    ),
    RangeRule(
        r"(true_)?pose", "1", 0.0, 3.0, "not a pose code",
        "0 (no contact), 1 (half), 2 (full contact) or 3 (distal phalanx only)", "use the Pose enum values",
        # the mechanics' Pose has four codes: the twin writes 3 on disks the fingertips reach first
        # (a 96 mm grasp was refused by analyze, although analyze never reads true_pose)
        "pose is stored as its float code",
    ),
)

#: the time rule: a log with more than this many samples ...
TIME_RULE_MIN_SAMPLES = 1000
#: ... and a median spacing at least this large [s] was most likely written in milliseconds.
#: The twin and the rig sample at 100 Hz or faster; 1000 samples at >= 0.5 s would be a
#: quarter-hour experiment at <= 2 Hz.  A genuinely slow log (a thermal soak) needs
#: ``check_units=False``.
TIME_RULE_MIN_SPACING = 0.5


#: ... or a median spacing at most this [s] (a rate of 100 kHz or more) is not in seconds either:
#: the rig's real-time loop runs at 1 kHz (5.5.5) and no sensor sensgrip models is read faster;
#: a 1 kHz log with its time in kiloseconds has a 1e-6 s spacing
TIME_RULE_MAX_SPACING_FINE = 1e-5


#: ... and no time stamp reaches this magnitude [s] (31,700 years; a Unix-epoch clock is 1.8e9 s)
TIME_RULE_MAX_ABS = 1e12


def _check_time_axis(log: Log) -> str | None:
    return _time_axis_problem(log.time)


def _time_axis_problem(time: np.ndarray, ends_only: bool = False) -> str | None:
    """The time rule's message, or None; ``ends_only``: a time axis known to increase, read at its ends
    (its largest magnitude at an end, its mean spacing): O(1) on a 1e7-sample array, where the median of
    the differences takes ~1 s."""
    if ends_only and time.size:
        extreme = max(abs(float(time[0])), abs(float(time[-1])))
    else:
        extreme = float(np.max(np.abs(time)))
    if extreme > TIME_RULE_MAX_ABS:
        return (f"{TIME} reaches {extreme!r} s (plausible |t| <= {TIME_RULE_MAX_ABS:g} s) — that is no clock "
                "sensgrip knows; sensgrip expects seconds")
    if time.size < 2:
        return None
    spacing = (float(time[-1] - time[0]) / (time.size - 1) if ends_only else float(np.median(np.diff(time))))
    if time.size > TIME_RULE_MIN_SAMPLES and spacing >= TIME_RULE_MIN_SPACING:
        return (
            f"{TIME} has {time.size} samples spaced {spacing!r} apart ({'mean' if ends_only else 'median'}) — that "
            "looks like "
            "milliseconds; sensgrip expects seconds (divide by 1000)"
        )
    if spacing <= TIME_RULE_MAX_SPACING_FINE:
        return (
            f"{TIME} has samples spaced {spacing!r} s apart ({'mean' if ends_only else 'median'}), a rate of {1 / spacing:.3g} Hz — that looks "
            "like kiloseconds or another unit; sensgrip expects seconds"
        )
    return None


#: a length channel beyond its range whose values are all whole numbers reaching this magnitude [counts]
#: is read as raw encoder counts: a slider's 10-15 mm stroke is 1e3-1.5e4 counts at 1-10 um per count
#: (1e4 on the rig's 1 um encoder), while whole millimetres stop at 15 (the stroke) and whole metres at 1
COUNTS_MIN = 100.0


def _looks_like_counts(values: np.ndarray) -> bool:
    finite = values[np.isfinite(values)]
    return bool(finite.size) and float(np.max(np.abs(finite))) >= COUNTS_MIN and bool(
        np.all(finite == np.round(finite)))


def _check_range(name: str, values: np.ndarray, rule: RangeRule) -> str | None:
    outside = np.flatnonzero((values < rule.low) | (values > rule.high))
    if outside.size == 0:
        return None
    # report the most extreme value: it is the one a user will recognise in the file
    k = int(outside[np.argmax(np.abs(values[outside]))])
    # a channel map renames measured channels only (ground truth is the twin's, never a rig's)
    mappable = not is_ground_truth(name)
    if rule.counts and _looks_like_counts(values):
        on_reading = f" {mapping_hint(f'{name}*1e-6={name}')}" if mappable else ""
        return (f"{name} looks like encoder counts (integers up to {float(np.max(np.abs(values))):.0f}, at sample "
                f"{k}); sensgrip expects {rule.expected}: multiply by the encoder's resolution (1 um per count:"
                f"{on_reading or ' 1e-6'})")
    # the reason stays in RANGE_RULES: the message must fit on one line of a terminal
    on_reading = (f"; on reading: {mapping_hint(f'{name}*{rule.factor}={name}')}"
                  if rule.factor is not None and mappable else "")
    return (
        f"{name} reaches {float(values[k])!r} at sample {k} (plausible range [{rule.low:g}, {rule.high:g}]) — "
        f"that looks like {rule.mistake}; sensgrip expects {rule.expected} ({rule.fix}){on_reading}"
    )


def unit_problems(log: Log) -> list[str]:
    """Return one message per channel whose magnitudes suggest a unit mistake.

    Parameters
    ----------
    log : Log
        The log to check (ground-truth channels included).

    Returns
    -------
    list of str
        Empty when every channel is plausible.
    """
    problems = []
    time_problem = _check_time_axis(log)
    if time_problem is not None:
        problems.append(time_problem)
    for name, values in log.channels.items():
        unit = log.units[name]
        rule = next((r for r in RANGE_RULES if r.applies_to(name, unit)), None)
        if rule is not None:
            problem = _check_range(name, values, rule)
            if problem is not None:
                problems.append(problem)
    return problems


def array_unit_problems(time: np.ndarray, channels: dict[str, np.ndarray], units: dict[str, str]) -> list[str]:
    """:func:`unit_problems` of arrays that are no :class:`Log` (a caller of the estimators' array API):
    the time axis and each named channel against :data:`RANGE_RULES`.

    Parameters
    ----------
    time : array
        Sample times [s], increasing (the caller has checked it): read at its ends.
    channels, units : dict
        Channel name -> values, and name -> unit (the log channel names the rules know).
    """
    problems = []
    time_problem = _time_axis_problem(np.asarray(time, dtype=float), ends_only=True)
    if time_problem is not None:
        problems.append(time_problem)
    for name, values in channels.items():
        rule = next((r for r in RANGE_RULES if r.applies_to(name, units[name])), None)
        if rule is not None:
            problem = _check_range(name, np.asarray(values, dtype=float), rule)
            if problem is not None:
                problems.append(problem)
    return problems


def check_unit_plausibility(log: Log, source: str = "<log>") -> None:
    """Raise if any channel's magnitudes suggest a unit mistake (see :data:`RANGE_RULES`).

    Parameters
    ----------
    log : Log
        The log to check.
    source : str, optional
        File name or description to put in the message.

    Raises
    ------
    LogFormatError
        Naming the source, every implausible channel, its extreme value and the likely fix.
    """
    problems = unit_problems(log)
    if problems:
        # one line: a CLI prints it as "error: ..." and scripts grep it
        raise LogFormatError(
            f"{source}: implausible magnitude: {'; '.join(problems)} (in Python, read_log(..., check_units=False) "
            "reads it anyway)"
        )
