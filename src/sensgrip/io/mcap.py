"""Logs as MCAP (Foxglove's container): one JSON message per sample, streamed or written whole.

Layout (written by :class:`McapStreamWriter` and :func:`write_mcap`, read by :func:`read_mcap`):

* one channel, topic :data:`TOPIC` (``/sensgrip/log``), message encoding ``json``, with a JSON
  schema (encoding ``jsonschema``) listing the fields as numbers, so Foxglove's plot panel offers
  each of them;
* one message per sample: ``{"t_s": t, "<channel>": value, ...}``; a value the writer does not
  have (a NaN, e.g. the drive stiffness before its first interval) is ``null``; nested objects are
  annotations (e.g. the Robotiq status of a live log), not channels; the message's log time is
  ``t_s`` in nanoseconds;
* one metadata record :data:`HEADER_NAME` holding ``{"format": "sensgrip-log", "version": 1,
  "channels": [...], "units": {...}, "metadata": {...}, "sparse": [...], "annotations": "annotations"}``
  as JSON under the key ``header`` (``sparse``: the channels the writer may leave null).

:func:`read_mcap` turns the messages of :data:`TOPIC` back into a :class:`~sensgrip.io.Log`:
``t_s`` is the time axis, and every top-level field that is a finite number in every message is
a channel (a :class:`Log` channel is finite at every sample).  No field is left out without a
word: every other one - ``null`` or absent in some message (a live log's drive stiffness before
its first interval, at each new session), not a number, not a channel name, an annotation (a
field of a nested object, ``annotations.gobj``), a header channel no message holds - is named
with its reason in ``metadata["mcap"]["skipped"]`` and in one :class:`UserWarning`, and
:func:`read_mcap_field` reads it at the messages that hold a value.  What the writer declared is
not warned of: a field it named ``sparse`` (the header's ``"sparse"`` list: a live log's drive
stiffness, null until the monitor's first interval) that is only null or absent, and the
annotations of a sensgrip writer (its header's ``"annotations"`` key, the nested object's name).
They stay named in ``metadata["mcap"]["skipped"]`` and are listed in ``metadata["mcap"]["declared"]``:
a user reading sensgrip's own live logs had a warning on every read, about what the format says.  The reader had taken its
fields from the header (or the first message) and named only the channels with a ``null``: a
live log's gOBJ, gFLT and mode, and any field a foreign writer added later, vanished unsaid.
A log written by :func:`write_mcap` reads back equal (JSON keeps every float64 exactly).

Files are written whole or not at all: the stream goes to ``NAME.partial`` in the same folder,
renamed to ``NAME`` by :meth:`McapStreamWriter.close`.  The ``mcap`` package is an optional
dependency (``pip install 'sensgrip[mcap]'``), imported when a file is read or written.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sensgrip.errors import InputError, LogFormatError, MissingDependencyError
from sensgrip.io._common import FORMAT_VERSION, MAGIC, PathArg, build_log, dumps_json, loads_json_object, source_name
from sensgrip.io.channel_map import ChannelMapArg, as_channel_map
from sensgrip.io.log import TIME, Log, first_non_increasing, unit_from_name

__all__ = ["HEADER_NAME", "TOPIC", "McapStreamWriter", "read_mcap", "read_mcap_field", "write_mcap"]

#: topic of the samples
TOPIC = "/sensgrip/log"
#: name of the metadata record holding the header
HEADER_NAME = "sensgrip"
#: schema name of the sample messages
SCHEMA_NAME = "sensgrip.Sample"
#: key of a message's nested annotations object
ANNOTATIONS = "annotations"


def _require_mcap() -> Any:
    try:
        import mcap.reader
        import mcap.writer
    except ImportError as exc:
        raise MissingDependencyError("MCAP logs need the mcap package: pip install 'sensgrip[mcap]'") from exc
    return mcap


def _schema(fields: Iterable[str]) -> bytes:
    props: dict[str, Any] = {TIME: {"type": "number", "description": "sample time [s]"}}
    for name in fields:
        props[name] = {"type": ["number", "null"]}
    return json.dumps({"type": "object", "title": SCHEMA_NAME, "properties": props}, sort_keys=True).encode()


def _number(value: Any) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


class McapStreamWriter:
    """Write samples to an MCAP file as they come (module notes).

    Parameters
    ----------
    path : str or os.PathLike
        Destination; written as ``path + ".partial"`` until :meth:`close`.
    fields : iterable of str
        The channel names of the messages (besides ``t_s``), for the schema.
    units : mapping or None
        Channel -> unit for the header (None: from the name suffixes when read).
    metadata : mapping or None
        Plain-JSON metadata for the header.
    sparse : iterable of str
        Fields of ``fields`` that may have no value in some messages (null): declared in the header,
        so that reading the file names them without a warning (module notes).
    """

    def __init__(self, path: PathArg, fields: Iterable[str], units: Mapping[str, str] | None = None,
                 metadata: Mapping[str, object] | None = None, sparse: Iterable[str] = ()) -> None:
        self.fields = tuple(fields)
        self.sparse = tuple(sparse)
        unknown = [n for n in self.sparse if n not in self.fields]
        if unknown:
            raise InputError(f"McapStreamWriter: sparse fields must be among fields {list(self.fields)}, "
                             f"got {unknown}")
        mcap = _require_mcap()
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self._file = open(self.partial, "wb")  # noqa: SIM115 - closed by close()
        self._writer = mcap.writer.Writer(self._file)
        self._writer.start(profile="", library="sensgrip")
        header = {"format": MAGIC, "version": FORMAT_VERSION, "channels": list(self.fields),
                  "units": dict(units or {}), "metadata": dict(metadata or {}), "sparse": list(self.sparse),
                  "annotations": ANNOTATIONS}
        self._writer.add_metadata(HEADER_NAME, {"header": dumps_json(header)})
        schema = self._writer.register_schema(SCHEMA_NAME, "jsonschema", _schema(self.fields))
        self._channel = self._writer.register_channel(TOPIC, "json", schema)
        self.messages = 0
        self._closed = False

    def write(self, t: float, values: Mapping[str, Any], annotations: Mapping[str, Any] | None = None) -> None:
        """Add one sample at time ``t`` [s]: ``values`` by channel name (NaN -> null), optional nested annotations."""
        t = float(t)
        msg: dict[str, Any] = {TIME: t}
        for name in self.fields:
            msg[name] = _number(values[name]) if name in values and values[name] is not None else None
        if annotations:
            msg[ANNOTATIONS] = dict(annotations)
        stamp = round(t * 1e9) if math.isfinite(t) and t >= 0 else 0
        self._writer.add_message(self._channel, log_time=stamp, publish_time=stamp,
                                 data=json.dumps(msg, allow_nan=False).encode(), sequence=self.messages)
        self.messages += 1

    def close(self) -> None:
        """Finish the file and move it into place (whole or not at all)."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._file.close()
        os.replace(self.partial, self.path)

    def __enter__(self) -> McapStreamWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if exc[0] is None:
            self.close()
        else:  # an error while writing: leave the partial file for inspection, never a final name
            self._closed = True
            self._file.close()


def write_mcap(log: Log, path: PathArg) -> None:
    """Write ``log`` as MCAP, one message per sample (module notes)."""
    names = list(log.channels)
    with McapStreamWriter(path, names, units={n: log.units[n] for n in names}, metadata=dict(log.metadata)) as w:
        columns = [log.channels[n] for n in names]
        for k, t in enumerate(log.time):
            w.write(float(t), {n: float(c[k]) for n, c in zip(names, columns, strict=True)})


def _read_messages(path: PathArg) -> tuple[str, dict[str, object], list[float], list[dict[str, Any]]]:
    """The file's name for messages, its header and the times and JSON objects of its :data:`TOPIC` messages."""
    mcap = _require_mcap()
    source = source_name(path)
    header: dict[str, object] = {}
    times: list[float] = []
    rows: list[dict[str, Any]] = []
    try:
        with open(path, "rb") as f:
            reader = mcap.reader.make_reader(f)
            for record in reader.iter_metadata():
                if record.name == HEADER_NAME and "header" in record.metadata:
                    header = loads_json_object(record.metadata["header"], "MCAP metadata 'sensgrip'", source)
            f.seek(0)
            reader = mcap.reader.make_reader(f)
            for _, channel, message in reader.iter_messages(topics=[TOPIC]):
                if channel.message_encoding != "json":
                    raise LogFormatError(f"{source}: topic {TOPIC} has message encoding "
                                         f"{channel.message_encoding!r}, expected 'json'")
                try:
                    msg = json.loads(message.data)
                except ValueError as exc:
                    raise LogFormatError(f"{source}: message {len(rows)} is not JSON: {exc}") from None
                if not isinstance(msg, dict):
                    raise LogFormatError(f"{source}: message {len(rows)} is not a JSON object")
                t = msg.get(TIME)
                if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
                    raise LogFormatError(f"{source}: message {len(rows)} has {TIME} = {t!r}; expected a finite number")
                times.append(float(t))
                rows.append(msg)
    except LogFormatError:
        raise
    except OSError as exc:
        raise LogFormatError(f"{source}: cannot read: {exc}") from None
    except Exception as exc:  # the mcap package's own errors (bad magic, truncated records, CRC)
        raise LogFormatError(f"{source}: not a readable MCAP file: {type(exc).__name__}: {exc}") from None
    if not rows:
        raise LogFormatError(f"{source}: no message on topic {TOPIC}")
    return source, header, times, rows


#: a field a message does not hold (None is JSON null: the writer had no value)
_ABSENT = object()


def _fields(value: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    """The leaves of one message as (dotted name, value): ``{"annotations": {"gobj": 2}}`` is ``annotations.gobj``."""
    for key, v in value.items():
        name = f"{prefix}{key}"
        if isinstance(v, dict) and v:
            yield from _fields(v, name + ".")
        else:
            yield name, v


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _why_not_a_channel(name: str, values: list[Any], times: list[float], *, named: bool = False) -> str | None:
    """Why the field ``name`` (one value per message, ``_ABSENT`` where a message lacks it) is no
    :class:`Log` channel, or None when it is one; ``named``: a channel map renames it, so its own
    name needs no unit suffix."""
    n = len(values)

    def count(what: str, hits: list[int]) -> str:
        return f"{what} in {len(hits)} of {n} messages (first at {TIME} = {times[hits[0]]!r})"

    if "." in name:
        return "an annotation (a field of a nested object): not a channel"
    absent = [k for k, v in enumerate(values) if v is _ABSENT]
    if len(absent) == n:
        return "listed in the header's channels but in no message"
    other = [k for k, v in enumerate(values) if v is not _ABSENT and v is not None and not _is_number(v)]
    if other:
        return count(f"not a number ({type(values[other[0]]).__name__} {values[other[0]]!r})", other)
    reasons = []
    for what, hits in (("null (no value)", [k for k, v in enumerate(values) if v is None]), ("absent", absent),
                       ("not finite", [k for k, v in enumerate(values) if _is_number(v) and not math.isfinite(v)])):
        if hits:
            reasons.append(count(what, hits))
    if reasons:
        return "; ".join(reasons) + ": a channel needs a finite number in every message"
    if named:
        return None
    try:
        unit_from_name(name)
    except LogFormatError as exc:
        return f"not a channel name: {exc}"
    return None


def _declared_by(header: Mapping[str, object]) -> tuple[set[str], str | None]:
    """The header's sparse fields and the prefix of its annotations' fields (module notes); none
    from a file that is not sensgrip's."""
    if header.get("format") != MAGIC:
        return set(), None
    sparse = header.get("sparse")
    nested = header.get("annotations")
    return ({n for n in sparse if isinstance(n, str)} if isinstance(sparse, list) else set(),
            f"{nested}." if isinstance(nested, str) and nested else None)


def read_mcap(path: PathArg, *, check_units: bool = True, channels: ChannelMapArg | None = None) -> Log:
    """Read an MCAP log written by :func:`write_mcap` or a live log (module notes).

    ``channels`` renames (and scales) fields to sensgrip's channels as the other readers do
    (:mod:`sensgrip.io.channel_map`).  Every field of the messages that is not read as a channel is named, with the reason, in
    ``metadata["mcap"]["skipped"]`` and in one :class:`UserWarning`; :func:`read_mcap_field`
    reads any of them.

    Raises
    ------
    LogFormatError
        Not an MCAP file, no message on :data:`TOPIC`, a message that is not a JSON object with a
        finite ``t_s``, time not increasing; the message names the file.
    MissingDependencyError
        The ``mcap`` package is not installed.
    """
    source, header, times, rows = _read_messages(path)
    order = header.get("channels")
    # every field of every message, the header's channels first: a field missing from the first
    # message, or one the header does not list, had been left out without a word
    flat = [dict(_fields(row)) for row in rows]
    names = dict.fromkeys(n for n in (order if isinstance(order, list) else []) if isinstance(n, str) and n != TIME)
    for row in flat:
        names.update(dict.fromkeys(n for n in row if n != TIME))
    found: dict[str, np.ndarray] = {}
    skipped: dict[str, str] = {}
    declared: list[str] = []
    sparse, nested = _declared_by(header)
    mapping = as_channel_map(channels)
    # a field the map renames needs no sensgrip name of its own (a foreign writer's "Pos")
    renamed = set() if mapping is None else {e.source for e in mapping.entries}
    for name in names:
        values = [row.get(name, _ABSENT) for row in flat]
        why = _why_not_a_channel(name, values, times, named=name in renamed)
        if why is None:
            found[name] = np.array(values, dtype=float)
            continue
        skipped[name] = why
        # declared by the writer: an annotation, or a sparse field whose values are finite where it has any
        if (nested is not None and name.startswith(nested)) or (name in sparse and all(
                v is None or v is _ABSENT or (_is_number(v) and math.isfinite(v)) for v in values)):
            declared.append(name)
    units = header.get("units")
    units = {k: v for k, v in units.items() if k in found} if isinstance(units, dict) else {}
    metadata = header.get("metadata")
    metadata = dict(metadata) if isinstance(metadata, dict) else {}
    if skipped:
        metadata["mcap"] = {"skipped": skipped, "declared": declared,
                            "read_with": "sensgrip.io.mcap.read_mcap_field(path, name)"}
        unsaid = [n for n in skipped if n not in declared]
        if unsaid:
            warnings.warn(f"{source}: {len(unsaid)} field(s) of the messages not read as channels: "
                          f"{', '.join(unsaid)} (why: the log's metadata['mcap']['skipped']; "
                          f"sensgrip.io.mcap.read_mcap_field(path, name) reads each)", UserWarning, stacklevel=2)
    return build_log(np.array(times, dtype=float), found, units, metadata, source=source,
                     check_units=check_units, channel_map=mapping)


def read_mcap_field(path: PathArg, name: str) -> tuple[np.ndarray, np.ndarray]:
    """One field of the messages of an MCAP log, at the messages that hold a value for it.

    For what :func:`read_mcap` cannot make a channel: a channel with no value in some messages
    (a live log's drive stiffness before its first interval), an annotation (``annotations.gobj``).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file.
    name : str
        The field; a field of a nested object by its dotted path (``annotations.mode``).

    Returns
    -------
    t : numpy.ndarray
        ``t_s`` of the messages holding a value (not null, not absent) [s].
    values : numpy.ndarray
        The values there: float64 when all are numbers [unit of the name's suffix], else an
        object array of the JSON values (e.g. strings).

    Raises
    ------
    LogFormatError
        As :func:`read_mcap`; also no message holding a value for ``name``.
    """
    source, _, times, rows = _read_messages(path)
    t: list[float] = []
    values: list[Any] = []
    for time, row in zip(times, rows, strict=True):
        v = dict(_fields(row)).get(name)
        if v is not None:
            t.append(time)
            values.append(v)
    if not values:
        known = sorted({n for row in rows for n, _ in _fields(row)} - {TIME})
        raise LogFormatError(f"{source}: no message holds a value for field {name!r}; fields: {', '.join(known)}")
    stamps = np.array(t, dtype=float)
    k = first_non_increasing(stamps)
    if k is not None:
        raise LogFormatError(f"{source}: {TIME} must be strictly increasing: message {k} of those holding {name!r} "
                             f"(t = {t[k]!r} s) does not exceed the one before it (t = {t[k - 1]!r} s)")
    if all(_is_number(v) for v in values):
        return stamps, np.array(values, dtype=float)
    out = np.empty(len(values), dtype=object)
    for k, v in enumerate(values):  # one by one: a slice assignment would unpack equal-length lists
        out[k] = v
    return stamps, out
