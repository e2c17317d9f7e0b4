"""Read and write a log by file extension, through a registry of formats."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType

from sensgrip.errors import LogFormatError
from sensgrip.io._common import PathArg, source_name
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


def read_log(path: PathArg, *, check_units: bool = True) -> Log:
    """Read a log, choosing the format by extension (``.csv``, ``.mat``, ``.npz``).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    check_units : bool, optional
        Check that magnitudes fit the units the names state (:mod:`sensgrip.io.checks`).

    Raises
    ------
    LogFormatError
        For an unsupported extension or any problem the format's reader finds.
    """
    reader = _lookup(READERS, path, "read")
    return reader(path, check_units=check_units)  # type: ignore[no-any-return]


def write_log(log: Log, path: PathArg) -> None:
    """Write a log, choosing the format by extension (``.csv``, ``.mat``, ``.npz``).

    Parameters
    ----------
    log : Log
        The log to write.
    path : str or os.PathLike
        Destination; overwritten if it exists.

    Raises
    ------
    LogFormatError
        For an unsupported extension.
    """
    _lookup(WRITERS, path, "write")(log, path)
