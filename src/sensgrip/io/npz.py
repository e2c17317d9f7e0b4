"""Compressed binary logs for long runs: NumPy ``.npz``.

Layout written by :func:`write_npz`: a ZIP archive (deflate) holding one ``.npy`` member per
column, ``t_s.npy`` first and the channels in the log's order, then ``__sensgrip__.npy``, a 0-d
unicode array holding one JSON object::

    {"format": "sensgrip-log", "version": 1, "channels": [...], "units": {...}, "metadata": {...}}

Everything is plain arrays, so ``numpy.load(path, allow_pickle=False)`` opens the file without
sensgrip.  :func:`numpy.savez_compressed` stamps each member with the current time, so the same
log would give different bytes on every write; :func:`write_npz` builds the archive with
:mod:`zipfile` and a fixed member date (1980-01-01, the earliest ZIP can store) instead, so the
same log always gives the same bytes.

:func:`read_npz` also accepts a plain ``numpy.savez`` file with a ``t_s`` member and 1-D channel
members (units then come from the name suffixes, metadata is empty).
"""

from __future__ import annotations

import io
import zipfile
import zlib

import numpy as np

from sensgrip.errors import LogFormatError
from sensgrip.io._atomic import write_bytes_atomic
from sensgrip.io._common import (
    FORMAT_VERSION,
    MAGIC,
    PathArg,
    build_log,
    dumps_json,
    loads_json_object,
    read_file_bytes,
    source_name,
)
from sensgrip.io.channel_map import ChannelMapArg, as_channel_map
from sensgrip.io.log import TIME, Log

#: name of the member holding the JSON header (channel order, units, metadata)
HEADER_MEMBER = "__sensgrip__"

# ZIP cannot store dates before 1980; any fixed date makes the bytes reproducible.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
# Errors numpy and zipfile raise for a damaged archive; wrapped so the message names the file.
_ARCHIVE_ERRORS = (zipfile.BadZipFile, zlib.error, ValueError, OSError, EOFError, KeyError)


def _add_member(archive: zipfile.ZipFile, name: str, array: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.create_system = 3  # "Unix" on every platform, so the bytes do not depend on the OS
    info.external_attr = 0o644 << 16
    archive.writestr(info, buffer.getvalue())


def encode_npz(log: Log) -> bytes:
    """Return the bytes of ``log`` as a compressed ``.npz`` (the same log, the same bytes).

    Parameters
    ----------
    log : Log
        The log to encode (ground-truth channels included).
    """
    header = {
        "format": MAGIC,
        "version": FORMAT_VERSION,
        "channels": list(log.channels),
        "units": dict(log.units),
        "metadata": log.metadata.with_truth(),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, mode="w", compression=zipfile.ZIP_DEFLATED) as archive:
        _add_member(archive, TIME, log.time)
        for name, values in log.channels.items():
            _add_member(archive, name, values)
        _add_member(archive, HEADER_MEMBER, np.array(dumps_json(header)))
    return buffer.getvalue()


def write_npz(log: Log, path: PathArg) -> None:
    """Write ``log`` as a compressed ``.npz`` (byte-for-byte deterministic).

    Parameters
    ----------
    log : Log
        The log to write (ground-truth channels included).
    path : str or os.PathLike
        Destination; replaced whole or not at all (:mod:`sensgrip.io._atomic`): the archive is
        built in memory, so an interrupted write (SIGINT between members) never leaves an empty
        or partial archive in place of the old file.
    """
    write_bytes_atomic(path, encode_npz(log))


def _read_header(text: str, source: str) -> tuple[list[str], dict[str, str], dict[str, object]]:
    header = loads_json_object(text, HEADER_MEMBER, source)
    if header.get("format") != MAGIC or header.get("version") != FORMAT_VERSION:
        raise LogFormatError(
            f"{source}: {HEADER_MEMBER} announces format {header.get('format')!r} "
            f"v{header.get('version')!r}; this sensgrip reads {MAGIC} v{FORMAT_VERSION}"
        )
    channels, units, metadata = header.get("channels"), header.get("units"), header.get("metadata")
    if not (isinstance(channels, list) and all(isinstance(c, str) for c in channels)):
        raise LogFormatError(f"{source}: {HEADER_MEMBER}['channels'] must be a list of names, got {channels!r}")
    if not isinstance(units, dict) or not isinstance(metadata, dict):
        raise LogFormatError(f"{source}: {HEADER_MEMBER} needs 'units' and 'metadata' objects")
    return channels, units, metadata


def read_npz(path: PathArg, *, check_units: bool = True, channels: ChannelMapArg | None = None) -> Log:
    """Read a ``.npz`` log.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    check_units : bool, optional
        Check that magnitudes fit the units the names state (:mod:`sensgrip.io.checks`).
    channels : ChannelMap, str or dict, optional
        Rename (and scale) members on reading (:mod:`sensgrip.io.channel_map`).

    Returns
    -------
    Log

    Raises
    ------
    LogFormatError
        For an empty, truncated or corrupt archive (the underlying error is chained), a missing
        ``t_s`` member, a member that is not a 1-D number array, a malformed header, or any
        structural or unit problem of the data.
    FileNotFoundError
        If the file does not exist.
    """
    source = source_name(path)
    data = read_file_bytes(path)
    try:
        # reading from memory: np.load keeps no file handle open
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            members = {name: archive[name] for name in archive.files}
    except _ARCHIVE_ERRORS as exc:
        raise LogFormatError(f"{source}: not a readable .npz archive (truncated or corrupt?): {exc}") from exc
    if TIME not in members:
        raise LogFormatError(f"{source}: no {TIME!r} member (the time axis); members are {sorted(members)}")
    if HEADER_MEMBER in members:
        text = members.pop(HEADER_MEMBER)
        if text.dtype.kind != "U" or text.ndim != 0:
            raise LogFormatError(f"{source}: {HEADER_MEMBER} must be a JSON string, got {text.dtype} {text.shape}")
        order, units, metadata = _read_header(str(text), source)
        missing = [n for n in order if n not in members]
        extra = [n for n in members if n != TIME and n not in order]
        if missing or extra:
            raise LogFormatError(
                f"{source}: {HEADER_MEMBER} lists channels {order}, but the archive is missing {missing} "
                f"and has unlisted members {extra}"
            )
    else:
        order, units, metadata = [n for n in members if n != TIME], {}, {}
    for name, array in members.items():
        if array.ndim != 1 or array.dtype.kind not in "iuf":
            raise LogFormatError(
                f"{source}: member {name!r} must be a 1-D number array, got dtype {array.dtype} shape {array.shape}"
            )
    found = {name: members[name] for name in order}
    return build_log(members[TIME], found, units, metadata, source=source, check_units=check_units,
                     channel_map=as_channel_map(channels))
