"""Read and write a log by file extension, through a registry of formats."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType

from sensgrip.errors import LogFormatError
from sensgrip.io import csv as csv_format, mat as mat_format, npz as npz_format  # their encoders
from sensgrip.io._common import PathArg, source_name
from sensgrip.io.channel_map import ChannelMapArg, as_channel_map
from sensgrip.io.csv import read_csv, write_csv
from sensgrip.io.log import Log
from sensgrip.io.mat import read_mat, write_mat
from sensgrip.io.mcap import read_mcap, write_mcap  # the mcap package is imported when a file is read or written
from sensgrip.io.npz import read_npz, write_npz

#: lower-case extension -> reader(path, *, check_units) -> Log
READERS: Mapping[str, Callable[..., Log]] = MappingProxyType({".csv": read_csv, ".mat": read_mat, ".npz": read_npz,
                                                              ".mcap": read_mcap})
#: lower-case extension -> writer(log, path) -> None
WRITERS: Mapping[str, Callable[[Log, PathArg], None]] = MappingProxyType(
    {".csv": write_csv, ".mat": write_mat, ".npz": write_npz, ".mcap": write_mcap}
)


def _lookup(registry: Mapping[str, Callable[..., object]], path: PathArg, action: str) -> Callable[..., object]:
    suffix = Path(path).suffix.lower()
    try:
        return registry[suffix]
    except KeyError:
        raise LogFormatError(
            f"{source_name(path)}: cannot {action} a log with extension {suffix!r}; "
            f"supported: {', '.join(sorted(registry))}"
        ) from None


#: lower-case extension -> encoder(log) -> bytes (what the writer would put in the file); a
#: format with a writer only is encoded through a scratch file (:func:`encode_log`)
ENCODERS: Mapping[str, Callable[[Log], bytes]] = MappingProxyType(
    {".csv": csv_format.encode_csv, ".mat": mat_format.encode_mat, ".npz": npz_format.encode_npz}
)


#: the extensions whose readers take ``channels=``
MAPPED_READERS = frozenset({".csv", ".mat", ".npz", ".mcap"})


def read_log(path: PathArg, *, check_units: bool = True, channels: ChannelMapArg | None = None) -> Log:
    """Read a log, choosing the format by extension (``.csv``, ``.mat``, ``.npz``).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    check_units : bool, optional
        Check that magnitudes fit the units the names state (:mod:`sensgrip.io.checks`).
    channels : ChannelMap, str or dict, optional
        Rename (and scale) the file's channels to sensgrip's on reading, e.g.
        ``"Icmd=i_cmd_a,Pos*1e-6=x_act_m"`` (:mod:`sensgrip.io.channel_map`); every source name
        must be a channel of the file.

    Raises
    ------
    LogFormatError
        For an unsupported extension, a channel map the file does not fit, or any problem the
        format's reader finds.
    """
    reader = _lookup(READERS, path, "read")
    if channels is None:
        return reader(path, check_units=check_units)  # type: ignore[no-any-return]
    mapping = as_channel_map(channels)  # a malformed map is refused before the file is read
    suffix = Path(path).suffix.lower()
    if suffix not in MAPPED_READERS:
        raise LogFormatError(f"{source_name(path)}: renaming channels on reading (--channels, channels=) is not "
                             f"supported for {suffix} logs; supported: {', '.join(sorted(MAPPED_READERS))}")
    return reader(path, check_units=check_units, channels=mapping)  # type: ignore[no-any-return]


def write_log(log: Log, path: PathArg) -> None:
    """Write a log, choosing the format by extension (``.csv``, ``.mat``, ``.npz``).

    Parameters
    ----------
    log : Log
        The log to write.
    path : str or os.PathLike
        Destination; replaced whole or not at all (:mod:`sensgrip.io._atomic`).

    Raises
    ------
    LogFormatError
        For an unsupported extension.
    OutputFileError
        If the file cannot be written (the previous file, if any, is unchanged).
    """
    _lookup(WRITERS, path, "write")(log, path)


def encode_log(log: Log, path: PathArg) -> bytes:
    """Return the bytes :func:`write_log` would write to ``path`` (format by extension).

    For commands that stage several outputs and rename them together
    (:func:`sensgrip.io._atomic.write_outputs_atomic`).

    Raises
    ------
    LogFormatError
        For an unsupported extension.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in ENCODERS and suffix in WRITERS:
        # a format registered with a writer only: let it write a scratch file and take its bytes
        import tempfile

        with tempfile.TemporaryDirectory(prefix="sensgrip-encode-") as folder:
            scratch = Path(folder) / f"log{suffix}"
            WRITERS[suffix](log, scratch)
            return scratch.read_bytes()
    return _lookup(ENCODERS, path, "write")(log)  # type: ignore[no-any-return]
