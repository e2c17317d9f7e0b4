"""Output files written whole or not at all: the one place sensgrip writes a file.

Every writer (logs, calibration and size files, JSON, HTML, PNG figures, Parquet parts) goes
through :func:`atomic_output`: the content goes to a temporary file in the destination's own
folder (same file system, so the final :func:`os.replace` is an atomic rename), is flushed and
fsync'ed, and only then replaces the destination.  A failure at any point before the rename -
an exception, a full disk (``ENOSPC``), a file-size limit (``ulimit -f``, ``EFBIG``; Python
ignores ``SIGXFSZ`` so the write raises), SIGINT (``KeyboardInterrupt``), or SIGTERM once the
CLI has turned it into an exception - removes the temporary file and leaves the old
destination untouched.  A SIGKILL can leave a hidden ``.NAME.*.tmp`` file beside the
destination, never a truncated destination.

:func:`check_output_path` is the check a command runs on every output path *before* it starts
computing, so that ``--plot nodir/p.png`` fails at once and no other output is touched.
:func:`write_outputs_atomic` stages several files and renames them only when all are written,
so a command with two outputs replaces none of them when the second fails.

OS errors while writing become :class:`~sensgrip.errors.OutputFileError` (a one-line message
naming the file and the reason); nothing else is caught.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Collection, Iterator, Mapping
from pathlib import Path
from typing import TypeAlias

from sensgrip.errors import OutputFileError

__all__ = [
    "atomic_output",
    "check_output_path",
    "write_bytes_atomic",
    "write_outputs_atomic",
    "write_text_atomic",
]

PathLike: TypeAlias = str | os.PathLike[str]

#: infix of the temporary files (``.NAME.<random>.tmp``), so a stale one is recognisable
TEMP_SUFFIX = ".tmp"


def _describe(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_output_path(path: PathLike, *, suffixes: Collection[str] | None = None, option: str = "--out") -> Path:
    """Check that ``path`` can be written as an output file; return it as a :class:`Path`.

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    suffixes : collection of str, optional
        Allowed lower-case extensions (``".csv"``); ``None`` allows any.
    option : str
        The command-line option or argument that gave the path, for messages.

    Raises
    ------
    OutputFileError
        For an empty name, a folder that does not exist or is not writable, a destination that
        is a folder or not a regular file (``/dev/full``), or an unsupported extension.
    """
    text = os.fspath(path)
    if not isinstance(text, str) or not text.strip():
        raise OutputFileError(f"{option}: the output file name is empty")
    target = Path(text)
    folder = target.parent
    if not folder.is_dir():
        raise OutputFileError(f"{option} {text}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputFileError(f"{option} {text}: folder {str(folder)!r} is not writable")
    try:
        mode: int | None = target.stat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise OutputFileError(f"{option} {text}: cannot inspect the destination ({_describe(exc)})") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise OutputFileError(f"{option} {text}: is a folder; give a file name")
    if mode is not None and not stat.S_ISREG(mode):
        # a device or a pipe cannot be replaced by a rename, and /dev/full would fail half-way
        raise OutputFileError(f"{option} {text}: is not a regular file; sensgrip writes regular files only")
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise OutputFileError(f"{option} {text}: unsupported extension {target.suffix!r}; "
                              f"supported: {', '.join(sorted(suffixes))}")
    return target


def _file_mode(target: Path) -> int:
    """The permissions the file would get from a plain ``open(path, "w")``: the old file's, or
    0o666 less the umask (mkstemp creates 0o600, which would make every output private)."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _temp_in(target: Path) -> Path:
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=TEMP_SUFFIX)
    except OSError as exc:
        raise OutputFileError(f"{target}: cannot create a file in {str(folder)!r} ({_describe(exc)})") from None
    try:
        os.fchmod(fd, _file_mode(target))
    finally:
        os.close(fd)
    return Path(tmp)


def _fsync(path: Path) -> None:
    # data on disk before the rename: a crash must not leave a renamed but empty file
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        tmp.unlink()


def _refuse_special(target: Path) -> None:
    try:
        mode = target.stat().st_mode
    except OSError:
        return
    if not stat.S_ISREG(mode):
        raise OutputFileError(f"{target}: is not a regular file; sensgrip writes regular files only")


@contextlib.contextmanager
def atomic_output(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, else it is removed.

    Write the content to the yielded path (by name: ``fig.savefig(tmp)``, ``zipfile``,
    ``pyarrow``); when the ``with`` block ends without an exception the file is fsync'ed and
    renamed over ``path``.

    Raises
    ------
    OutputFileError
        For an OS error while creating, writing or renaming (the temporary file is removed).
    """
    target = Path(path)
    _refuse_special(target)
    tmp = _temp_in(target)
    try:
        try:
            yield tmp
            _fsync(tmp)
            os.replace(tmp, target)
        except OutputFileError:
            raise
        except OSError as exc:
            raise OutputFileError(f"{target}: cannot write ({_describe(exc)}); the previous file, if any, "
                                  "is unchanged") from exc
    except BaseException:
        _discard(tmp)
        raise


def write_bytes_atomic(path: PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def write_text_atomic(path: PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` kept as is) to ``path`` whole or not at all."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_outputs_atomic(outputs: Mapping[PathLike, bytes | Callable[[Path], None]]) -> None:
    """Write several files and rename them into place only once every one is written.

    Parameters
    ----------
    outputs : mapping
        Destination -> its bytes, or a function that writes the file at the path it is given.

    Raises
    ------
    OutputFileError
        For an OS error; then no destination has been replaced and no temporary file is left.
    """
    staged: list[tuple[Path, Path]] = []
    try:
        for path, content in outputs.items():
            target = Path(path)
            _refuse_special(target)
            tmp = _temp_in(target)
            staged.append((tmp, target))
            try:
                if callable(content):
                    content(tmp)
                else:
                    tmp.write_bytes(content)
                _fsync(tmp)
            except OSError as exc:
                raise OutputFileError(f"{target}: cannot write ({_describe(exc)}); no output was "
                                      "replaced") from exc
        for tmp, target in staged:
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise OutputFileError(f"{target}: cannot rename into place ({_describe(exc)})") from exc
    except BaseException:
        for tmp, _ in staged:
            _discard(tmp)
        raise
