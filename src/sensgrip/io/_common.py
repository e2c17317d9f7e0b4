"""Helpers shared by the readers and writers: paths, JSON, building a Log with file context."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TypeAlias

import numpy as np

from sensgrip.errors import LogFormatError
from sensgrip.io.channel_map import ChannelMap, check_channel_names, rename_channels
from sensgrip.io.checks import check_unit_plausibility
from sensgrip.io.log import Log

#: what the ``read_*`` and ``write_*`` functions accept as a file name
PathArg: TypeAlias = str | os.PathLike[str]

#: first line of every sensgrip-written text header, and the format version it announces
MAGIC = "sensgrip-log"
FORMAT_VERSION = 1


def source_name(path: PathArg) -> str:
    """Return the file name as it should appear in error messages."""
    return os.fspath(path)


def read_file_bytes(path: PathArg) -> bytes:
    """Return the bytes of ``path``; an empty file is a :class:`LogFormatError`.

    A missing file raises :class:`FileNotFoundError` unchanged: that is not a format problem.
    """
    data = Path(path).read_bytes()
    if not data:
        raise LogFormatError(f"{source_name(path)}: file is empty")
    return data


def dumps_json(value: object) -> str:
    """Serialise deterministically: sorted keys, ASCII only (so one line), no NaN."""
    return json.dumps(value, sort_keys=True, ensure_ascii=True, allow_nan=False)


def loads_json_object(text: str, what: str, source: str) -> dict[str, object]:
    """Parse a JSON object stored in a file, naming the file and the entry on failure."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LogFormatError(f"{source}: {what} is not valid JSON ({exc}): {text[:80]!r}") from exc
    if not isinstance(value, dict):
        raise LogFormatError(f"{source}: {what} must be a JSON object, got {type(value).__name__}")
    return value


def build_log(
    time: np.ndarray,
    channels: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    metadata: Mapping[str, object],
    *,
    source: str,
    check_units: bool,
    channel_map: ChannelMap | None = None,
) -> Log:
    """Construct a :class:`Log` from file contents, prefixing any error with the file name.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times [s].
    channels, units, metadata
        As for :class:`Log`, by the file's names.
    source : str
        File name for messages.
    check_units : bool
        Run :func:`sensgrip.io.checks.check_unit_plausibility` (files come from users).
    channel_map : ChannelMap, optional
        Renames applied first (:func:`sensgrip.io.channel_map.rename_channels`).
    """
    if channel_map is not None:
        channels, units = rename_channels(channels, units, channel_map, source=source)
    check_channel_names(channels, source)
    try:
        log = Log(time, channels, units, metadata)
    except LogFormatError as exc:
        raise LogFormatError(f"{source}: {exc}") from exc
    if check_units:
        check_unit_plausibility(log, source)
    return log
