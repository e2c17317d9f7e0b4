"""Reading a lab's channel names as sensgrip's: ``Icmd=i_cmd_a,Pos*1e-6=x_act_m``.

A rig's logger names its signals as its author chose (a Simulink model's ``Icmd`` and ``Pos``, an
encoder's raw ``EncCounts``), while sensgrip reads a channel by a name whose suffix states its SI
unit (:mod:`sensgrip.io.log`).  A :class:`ChannelMap` renames channels as a file is read, before
the :class:`~sensgrip.io.log.Log` is built, and may scale them on the way: ``SOURCE*FACTOR=NAME``
multiplies by ``FACTOR`` (millimetres to metres ``*1e-3``; encoder counts to metres ``*`` the
resolution, ``*1e-6`` for 1 um per count; a negative factor turns a reversed encoder round).
``SOURCE=-`` drops a channel sensgrip has no name for (a status flag).

Validated twice: the map on its own (each target a sensgrip channel name: a unit suffix, not
``t_s`` and not ground truth; no source or target twice; a finite non-zero factor) and against each
log it is applied to (every source must be a channel of the log, the message listing the log's; a
map with ``required=False``, for a command's other logs of the same rig, skips the sources a log
lacks).  :func:`check_channel_names` refuses what no map named yet, all names in one message that
says what sensgrip reads and how to name them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from sensgrip.errors import LogFormatError
from sensgrip.io.log import TIME, TIME_ALIASES, UnnamedChannelError, is_ground_truth, unit_from_name

__all__ = ["DROP", "READ_CHANNELS", "ChannelMap", "ChannelMapArg", "ChannelMapEntry", "as_channel_map",
           "check_channel_names", "rename_channels"]

#: the target that drops a channel
DROP = "-"

#: the channels sensgrip's estimators read, as the messages name them (the estimators' own rule:
#: sensgrip.estimation.analyze.CURRENT_CHANNELS prefers the measured current)
READ_CHANNELS = "t_s, i_vcm_a (or i_cmd_a), x_act_m (and load_mass_kg to calibrate)"


@dataclass(frozen=True, slots=True)
class ChannelMapEntry:
    """One renamed channel.

    Parameters
    ----------
    source : str
        The channel's name in the file.
    target : str
        Its sensgrip name (unit suffix), or :data:`DROP`.
    factor : float
        Multiplies the values on reading [target unit per source unit]; 1.0 renames only.
    """

    source: str
    target: str
    factor: float = 1.0

    def __post_init__(self) -> None:
        where = f"channel map entry {self.text()!r}"
        if not isinstance(self.source, str) or not self.source.strip() or self.source != self.source.strip():
            raise LogFormatError(f"{where}: the source name must be a channel name of the file, got {self.source!r}")
        if isinstance(self.factor, bool) or not isinstance(self.factor, (int, float)) or not (
                math.isfinite(self.factor) and self.factor != 0.0):
            raise LogFormatError(f"{where}: the factor must be a finite non-zero number, got {self.factor!r}")
        object.__setattr__(self, "factor", float(self.factor))
        if self.target == DROP:
            if self.factor != 1.0:
                raise LogFormatError(f"{where}: a dropped channel takes no factor")
            return
        if self.target == TIME or self.target in TIME_ALIASES:
            raise LogFormatError(f"{where}: {self.target!r} is the time axis, which sensgrip finds by its name "
                                 f"(one of {', '.join(TIME_ALIASES)}); map only channels")
        if isinstance(self.target, str) and is_ground_truth(self.target):
            raise LogFormatError(f"{where}: {self.target!r} is a ground-truth name; a rig's channel is measured")
        try:
            unit_from_name(self.target)
        except LogFormatError as exc:
            raise LogFormatError(f"{where}: the target is no sensgrip channel name: {exc}; sensgrip reads "
                                 f"{READ_CHANNELS}") from None

    def text(self) -> str:
        """The entry as written on the command line."""
        factor = "" if self.factor == 1.0 else f"*{self.factor!r}"
        return f"{self.source}{factor}={self.target}"


@dataclass(frozen=True, slots=True)
class ChannelMap:
    """Channels to rename (and scale, or drop) as a log is read.

    Parameters
    ----------
    entries : tuple of ChannelMapEntry
        No source twice, no target twice (dropped channels aside).
    required : bool, optional
        Every source must be a channel of the log (a misspelt name is refused, listing the log's);
        ``False`` for the other logs of the same rig that a command reads (a chirp log holds no
        load mass): sources a log lacks are skipped there.
    """

    entries: tuple[ChannelMapEntry, ...]
    required: bool = True

    def __post_init__(self) -> None:
        entries = tuple(self.entries)
        if not entries or not all(isinstance(e, ChannelMapEntry) for e in entries):
            raise LogFormatError(f"a channel map needs at least one SOURCE=NAME entry, got {self.entries!r}")
        for attr in ("source", "target"):
            names = [getattr(e, attr) for e in entries if attr == "source" or e.target != DROP]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise LogFormatError(f"channel map names the {attr} {twice[0]!r} twice: "
                                     f"{', '.join(e.text() for e in entries if getattr(e, attr) == twice[0])}")
        object.__setattr__(self, "entries", entries)

    @classmethod
    def parse(cls, text: str) -> ChannelMap:
        """Read ``"SOURCE[*FACTOR]=NAME,..."`` (``NAME`` may be ``-``: drop the channel).

        Raises
        ------
        LogFormatError
            Naming the malformed entry and the expected form.
        """
        if not isinstance(text, str) or not text.strip():
            raise LogFormatError(f"channel map must be SOURCE=NAME entries separated by commas, got {text!r}")
        entries = []
        for item in text.split(","):
            left, eq, target = item.partition("=")
            source, star, factor_text = left.partition("*")
            source, target, factor_text = source.strip(), target.strip(), factor_text.strip()
            if not eq or not source or not target or (star and not factor_text):
                raise LogFormatError(f"channel map entry {item.strip()!r} is not SOURCE=NAME or SOURCE*FACTOR=NAME "
                                     "(e.g. Icmd=i_cmd_a,Pos*1e-3=x_act_m)")
            try:
                factor = float(factor_text) if star else 1.0
            except ValueError:
                raise LogFormatError(f"channel map entry {item.strip()!r}: the factor {factor_text!r} is not a "
                                     "number") from None
            entries.append(ChannelMapEntry(source, target, factor))
        return cls(tuple(entries))

    @classmethod
    def coerce(cls, value: ChannelMap | str | Mapping[str, str]) -> ChannelMap:
        """A map from itself, its text (:meth:`parse`) or a plain ``{source: target}`` dict."""
        if isinstance(value, ChannelMap):
            return value
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, Mapping):
            return cls(tuple(ChannelMapEntry(s, t) for s, t in value.items()))
        raise LogFormatError(f"channels must be a ChannelMap, its text or a dict of source -> name, got "
                             f"{type(value).__name__}")

    def text(self) -> str:
        """The map as written on the command line."""
        return ",".join(e.text() for e in self.entries)


#: what the readers' ``channels=`` takes: a map, its text, or ``{source: target}``
ChannelMapArg: TypeAlias = ChannelMap | str | Mapping[str, str]


def as_channel_map(value: ChannelMapArg | None) -> ChannelMap | None:
    """``None`` or the :class:`ChannelMap` a reader's ``channels=`` argument stands for."""
    return None if value is None else ChannelMap.coerce(value)


def rename_channels(channels: Mapping[str, np.ndarray], units: Mapping[str, str], mapping: ChannelMap, *,
                    source: str) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Apply ``mapping`` to a file's channels, keeping their order.

    Parameters
    ----------
    channels : Mapping[str, numpy.ndarray]
        The file's channel name -> values (the time axis apart).
    units : Mapping[str, str]
        Units the file declares, by the file's names; a mapped channel's declared unit is the
        source's, so it is dropped (the target's suffix states the unit).
    mapping : ChannelMap
        The renames.
    source : str
        File name for messages.

    Returns
    -------
    channels, units
        Renamed, scaled and without the dropped channels.

    Raises
    ------
    LogFormatError
        A source the file does not hold (listing the channels it holds; unless the map is not
        ``required``), or a target the file already holds under that name.
    """
    by_source = {e.source: e for e in mapping.entries if mapping.required or e.source in channels}
    unknown = [s for s in by_source if s not in channels]
    if unknown:
        time_named = [s for s in unknown if s in TIME_ALIASES]
        why = f" ({time_named[0]!r} is the time axis, found by name)" if time_named else ""
        raise LogFormatError(f"{source}: the channel map (--channels) names {', '.join(map(repr, unknown))}, "
                             f"which the log does not hold{why}; it holds {', '.join(channels) or 'no channel'} "
                             "(and the time axis)")
    clash = [e.target for e in by_source.values() if e.target in channels and e.target not in by_source]
    if clash:
        raise LogFormatError(f"{source}: the channel map (--channels) maps a channel to {clash[0]!r}, which the log "
                             f"already holds; rename or drop that one too ({clash[0]}=-)")
    renamed: dict[str, np.ndarray] = {}
    for name, values in channels.items():
        entry = by_source.get(name)
        if entry is None:
            renamed[name] = values
        elif entry.target != DROP:
            # the factor is the user's unit conversion; float64 as the Log stores it
            arr = np.asarray(values)
            # scale numbers only: anything else reaches Log, which refuses it naming the channel
            scaled = entry.factor != 1.0 and arr.dtype.kind in "iufb"
            renamed[entry.target] = arr.astype(np.float64) * entry.factor if scaled else values
    kept_units = {n: u for n, u in units.items() if n not in by_source}
    return renamed, kept_units


def check_channel_names(channels: Mapping[str, object], source: str) -> None:
    """Refuse a file's channel names sensgrip cannot read, all of them in one message.

    A name with a non-SI suffix (``x_act_mm``) gets its conversion as a channel map; names without
    any unit suffix (a Simulink model's ``Icmd``, ``Pos``) are listed together with the channels
    sensgrip reads and the option that names them.

    Raises
    ------
    LogFormatError
        Naming the file, every unreadable channel and the fix.
    """
    unnamed, other = [], []
    for name in channels:
        try:
            unit_from_name(name)
        except UnnamedChannelError:
            unnamed.append(name)
        except LogFormatError as exc:
            other.append(str(exc))
    if other:
        raise LogFormatError(f"{source}: {'; '.join(other)}")
    if unnamed:
        known = [n for n in channels if n not in unnamed]
        holds = f" (its other channels: {', '.join(known)})" if known else ""
        raise LogFormatError(
            f"{source}: {_channels_have(unnamed)} no unit suffix (sensgrip channel names end in one such as _a or "
            f"_m, the unit){holds}; sensgrip reads {READ_CHANNELS}: name yours on reading with --channels "
            f"{_example(unnamed)} (SOURCE*1e-3=NAME also scales, e.g. millimetres to metres; SOURCE={DROP} drops "
            "a channel; read_log's channels= in Python)"
        )


def _channels_have(names: list[str]) -> str:
    listed = ", ".join(map(repr, names))
    return f"channel {listed} has" if len(names) == 1 else f"channels {listed} have"


def _example(unnamed: list[str]) -> str:
    """A map of the file's own names for a message: Icmd=NAME,Pos=NAME."""
    return ",".join(f"{n}=NAME" for n in unnamed[:3])
