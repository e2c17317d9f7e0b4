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
  "channels": [...], "units": {...}, "metadata": {...}}`` as JSON under the key ``header``.

:func:`read_mcap` turns the messages of :data:`TOPIC` back into a :class:`~sensgrip.io.Log`:
``t_s`` is the time axis, and every top-level field that is a finite number in every message is
a channel (a :class:`Log` channel is finite at every sample); a field that is ``null`` or missing
in some message is left out and named in ``metadata["mcap"]["dropped"]``.  A log written by
:func:`write_mcap` reads back equal (JSON keeps every float64 exactly).

Files are written whole or not at all: the stream goes to ``NAME.partial`` in the same folder,
renamed to ``NAME`` by :meth:`McapStreamWriter.close`.  The ``mcap`` package is an optional
dependency (``pip install 'sensgrip[mcap]'``), imported when a file is read or written.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sensgrip.errors import LogFormatError, MissingDependencyError
from sensgrip.io._common import FORMAT_VERSION, MAGIC, PathArg, build_log, dumps_json, loads_json_object, source_name
from sensgrip.io.log import TIME, Log

__all__ = ["HEADER_NAME", "TOPIC", "McapStreamWriter", "read_mcap", "write_mcap"]

#: topic of the samples
TOPIC = "/sensgrip/log"
#: name of the metadata record holding the header
HEADER_NAME = "sensgrip"
#: schema name of the sample messages
SCHEMA_NAME = "sensgrip.Sample"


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
    """

    def __init__(self, path: PathArg, fields: Iterable[str], units: Mapping[str, str] | None = None,
                 metadata: Mapping[str, object] | None = None) -> None:
        mcap = _require_mcap()
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.fields = tuple(fields)
        self._file = open(self.partial, "wb")  # noqa: SIM115 - closed by close()
        self._writer = mcap.writer.Writer(self._file)
        self._writer.start(profile="", library="sensgrip")
        header = {"format": MAGIC, "version": FORMAT_VERSION, "channels": list(self.fields),
                  "units": dict(units or {}), "metadata": dict(metadata or {})}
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
            msg["annotations"] = dict(annotations)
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


def read_mcap(path: PathArg, *, check_units: bool = True) -> Log:
    """Read an MCAP log written by :func:`write_mcap` or a live log (module notes).

    Raises
    ------
    LogFormatError
        Not an MCAP file, no message on :data:`TOPIC`, a message that is not a JSON object with a
        finite ``t_s``, time not increasing; the message names the file.
    MissingDependencyError
        The ``mcap`` package is not installed.
    """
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
    order = header.get("channels")
    candidates = list(order) if isinstance(order, list) else [k for k in rows[0] if k != TIME]
    channels: dict[str, np.ndarray] = {}
    dropped: list[str] = []
    for name in candidates:
        if not isinstance(name, str) or name == TIME:
            continue
        values = [row.get(name) for row in rows]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            channels[name] = np.array(values, dtype=float)
        elif all(isinstance(v, (int, float, type(None))) and not isinstance(v, bool) for v in values):
            dropped.append(name)
    units = header.get("units")
    units = {k: v for k, v in units.items() if k in channels} if isinstance(units, dict) else {}
    metadata = header.get("metadata")
    metadata = dict(metadata) if isinstance(metadata, dict) else {}
    if dropped:
        metadata["mcap"] = {"dropped": dropped, "why": "not a finite number in every message"}
    return build_log(np.array(times, dtype=float), channels, units, metadata, source=source,
                     check_units=check_units)
