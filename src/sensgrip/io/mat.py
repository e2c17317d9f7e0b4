"""MATLAB ``.mat`` logs, in the shapes Simulink exports.

Reading (:func:`read_mat`) handles MATLAB v5/v7 files through :func:`scipy.io.loadmat` and v7.3
(HDF5) files through h5py (optional, ``pip install 'sensgrip[hdf5]'``).  A v7.3 file is
recognised by the HDF5 signature after MATLAB's 512-byte text header (or at offset 0 for a bare
HDF5 file).  Three shapes of content are understood, tried in this order:

(b) **Structure with time** (Scope / To Workspace blocks): one or more struct variables with
    fields ``time`` and ``signals``; ``signals`` is a struct (array) whose elements hold
    ``values`` (one column) and ``label`` (the channel name; Simulink's ``<name>`` bus-label
    brackets are removed) or, when the label is empty, ``blockName`` whose last path segment is
    the channel name.  An empty ``time`` (format "Structure") takes the time from ``tout``.
    Several such structs must share the same time vector.
(c) **Array**: exactly one matrix variable (samples in rows) plus a ``channel_names`` (or
    ``names``) cell array of strings (a matrix without names and no channel vectors beside it
    is an error that asks for the names).  With one name per column the first name is the time
    (``t_s``, ``tout``, ``time`` or ``t``) and the first column holds it; with one name fewer
    than columns the first column is time too; with one name per column and none of them a
    time name, the time comes from a separate ``t_s``/``tout``/``time``/``t`` vector.
(a) **One vector per channel**: variables named like channels (``x_act_m``), row or column
    vectors, and a time vector ``t_s`` (or ``tout``, ``time``, ``t``).  Scalars (parameters)
    and matrices without ``channel_names`` (Simulink's state log ``xout``) are skipped; a
    vector of another length is an error.

Variables ``sensgrip_metadata`` and ``sensgrip_units`` (JSON strings) carry metadata and units.
:func:`write_mat` writes v5 in shape (a): those two JSON strings first, then ``t_s`` and every
channel as ``N x 1`` columns in the log's order.  A channel that ``sensgrip_units`` lists but the
file does not hold is an error (a file cut at a variable boundary reads otherwise as whole).  scipy stamps the header with the current time; it is
replaced by a fixed text, so the same log always gives the same bytes.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Mapping

import numpy as np
import scipy.io
from scipy.io.matlab import MatlabFunction, MatlabOpaque, MatReadError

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
from sensgrip.io._matv73 import Opaque, load_v73
from sensgrip.io.channel_map import ChannelMapArg, as_channel_map
from sensgrip.io.log import TIME, TIME_ALIASES, Log, unit_from_name

#: names a time vector may have, in order of preference (the one list every reader takes)
TIME_NAMES = TIME_ALIASES
#: variables holding the JSON metadata and units
METADATA_VARIABLE = "sensgrip_metadata"
UNITS_VARIABLE = "sensgrip_units"
#: variables that may name the columns of an Array-format matrix
NAMES_VARIABLES = ("channel_names", "names")

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
# HDF5 looks for its superblock at 0 and at powers of two from 512; MATLAB uses 512
_HDF5_OFFSETS = (0, 512, 1024, 2048)
# MATLAB variable names are at most namelengthmax = 63 characters
_MAX_NAME = 63
# fixed text of the 116-byte v5 header (MATLAB pads it with spaces)
_V5_HEADER = f"MATLAB 5.0 MAT-file, written by sensgrip ({MAGIC} v{FORMAT_VERSION})".encode("ascii").ljust(116)
# what scipy raises for truncated or corrupt v5 files; wrapped to name the file
_V5_ERRORS = (MatReadError, ValueError, TypeError, OSError, EOFError, IndexError, KeyError, zlib.error, struct.error)

_OPAQUE_HINT = (
    "MATLAB objects (timeseries, Simulink.SimulationData.Dataset) cannot be read outside MATLAB; "
    "in Simulink set the logging 'Save format' to 'Structure With Time' or 'Array'"
)


def is_hdf5(data: bytes) -> bool:
    """Return whether ``data`` holds an HDF5 file (as MATLAB v7.3 ``.mat`` files are)."""
    return any(data[k : k + len(_HDF5_SIGNATURE)] == _HDF5_SIGNATURE for k in _HDF5_OFFSETS)


def _plain(value: object) -> object:
    """Turn what ``loadmat(simplify_cells=True)`` returns into the plain types of ``_matv73``."""
    if isinstance(value, (MatlabOpaque, MatlabFunction)):
        return Opaque(type(value).__name__)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "U":
            # an empty char array ('' in MATLAB) comes back as a (0,) unicode array
            return "".join(value.ravel().tolist())
        if value.dtype.kind == "O":
            return [_plain(v) for v in value.ravel(order="F")]
        return value
    if isinstance(value, (int, float, bool, np.generic)):
        return np.asarray(value)  # squeeze_me turns 1 x 1 arrays into scalars
    return value


def _load_v5(data: bytes, source: str) -> dict[str, object]:
    try:
        raw = scipy.io.loadmat(io.BytesIO(data), simplify_cells=True)
    except NotImplementedError:
        # scipy's answer for v7.3 files the signature test missed: "Please use HDF reader"
        return load_v73(data, source)
    except _V5_ERRORS as exc:
        raise LogFormatError(f"{source}: not a readable MATLAB .mat file (truncated or corrupt?): {exc}") from exc
    return {k: _plain(v) for k, v in raw.items() if not k.startswith("__")}


def _vector(value: object) -> np.ndarray | None:
    """Return a numeric row or column vector as 1-D, or ``None`` for anything else."""
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "iufb":
        return None
    if value.ndim <= 1:
        return value.reshape(-1)
    if value.ndim == 2 and 1 in value.shape:
        return value.reshape(-1)
    return None


def _matrix(value: object) -> bool:
    return isinstance(value, np.ndarray) and value.dtype.kind in "iufb" and value.ndim == 2 and min(value.shape) > 1


def _find_time(variables: Mapping[str, object], source: str) -> tuple[str, np.ndarray] | None:
    found = [(n, v) for n in TIME_NAMES if (v := _vector(variables.get(n))) is not None and v.size > 0]
    for name, vec in found[1:]:
        if not np.array_equal(vec, found[0][1]):
            raise LogFormatError(
                f"{source}: time vectors {found[0][0]!r} and {name!r} differ; keep one (sensgrip reads {TIME_NAMES})"
            )
    return found[0] if found else None


def _names(value: object, variable: str, source: str) -> list[str]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise LogFormatError(f"{source}: variable {variable!r} must be a cell array of strings, got {value!r}")
    return [n.strip() for n in names]


def _signal_name(signal: Mapping[str, object], index: int, struct_name: str, source: str) -> str:
    label = signal.get("label")
    if isinstance(label, str) and label.strip():
        # Simulink shows propagated bus-signal labels as "<name>"
        return label.strip().removeprefix("<").removesuffix(">")
    block = signal.get("blockName")
    if isinstance(block, str) and block.strip():
        return block.strip().rsplit("/", 1)[-1]
    raise LogFormatError(
        f"{source}: {struct_name}.signals({index + 1}) has neither a label nor a blockName to name its channel"
    )


def _from_structs(
    structs: Mapping[str, Mapping[str, object]], variables: Mapping[str, object], source: str
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    time: np.ndarray | None = None
    time_from = ""
    channels: dict[str, np.ndarray] = {}
    for struct_name, sim in structs.items():
        t = _vector(sim["time"])
        if t is None or t.size == 0:  # "Structure" format: time is in tout
            fallback = _find_time(variables, source)
            if fallback is None:
                raise LogFormatError(f"{source}: {struct_name}.time is empty and there is no {TIME_NAMES} vector")
            t = fallback[1]
        if time is None:
            time, time_from = t, struct_name
        elif not np.array_equal(t, time):
            raise LogFormatError(f"{source}: {struct_name} and {time_from} have different time vectors")
        signals = sim["signals"]
        signals = [signals] if isinstance(signals, dict) else signals
        if not isinstance(signals, list) or not all(isinstance(s, dict) for s in signals):
            raise LogFormatError(f"{source}: {struct_name}.signals must be a struct array, got {signals!r}")
        for k, signal in enumerate(signals):
            name = _signal_name(signal, k, struct_name, source)
            values = signal.get("values")
            vec = _vector(values)
            if vec is None:
                shape = getattr(values, "shape", type(values).__name__)
                raise LogFormatError(
                    f"{source}: {struct_name}.signals({k + 1}) ({name!r}) values have shape {shape}; "
                    "sensgrip channels are single columns (split multi-line signals)"
                )
            if name in channels:
                raise LogFormatError(f"{source}: channel {name!r} appears in more than one signal")
            channels[name] = vec
    assert time is not None  # structs is not empty
    return time, channels


def _from_matrix(
    matrix_name: str, variables: Mapping[str, object], source: str
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    matrix = np.asarray(variables[matrix_name])
    n_rows, n_cols = matrix.shape
    names_var = next((n for n in NAMES_VARIABLES if n in variables), None)
    if names_var is None:
        raise LogFormatError(
            f"{source}: matrix variable {matrix_name!r} ({n_rows} x {n_cols}) has no 'channel_names' cell "
            "array naming its columns; add e.g. channel_names = {'t_s', 'i_vcm_a', 'x_act_m'}"
        )
    names = _names(variables[names_var], names_var, source)
    if len(names) == n_cols and names[0] in TIME_NAMES:
        return matrix[:, 0], dict(zip(names[1:], matrix[:, 1:].T, strict=True))
    if len(names) == n_cols - 1:
        return matrix[:, 0], dict(zip(names, matrix[:, 1:].T, strict=True))
    if len(names) == n_cols:
        found = _find_time(variables, source)
        if found is not None:
            return found[1], dict(zip(names, matrix.T, strict=True))
        raise LogFormatError(
            f"{source}: {names_var} names all {n_cols} columns of {matrix_name!r} and none is a time "
            f"{TIME_NAMES}; put the time first or save a separate time vector"
        )
    transposed = " (the matrix looks transposed: sensgrip expects samples in rows)" if len(names) in (
        n_rows, n_rows - 1) else ""
    raise LogFormatError(
        f"{source}: {names_var} has {len(names)} names but {matrix_name!r} has {n_cols} columns{transposed}"
    )


def _from_vectors(variables: Mapping[str, object], source: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    found = _find_time(variables, source)
    if found is None:
        opaque = [n for n, v in variables.items() if isinstance(v, Opaque)]
        hint = f"; variables {opaque} are objects: {_OPAQUE_HINT}" if opaque else ""
        raise LogFormatError(
            f"{source}: no time vector (a variable named one of {TIME_NAMES}), no Structure-with-time "
            f"variable and no matrix with channel_names; variables are {sorted(variables)}{hint}"
        )
    time_name, time = found
    channels: dict[str, np.ndarray] = {}
    for name, value in variables.items():
        if name in TIME_NAMES:
            continue
        _refuse_unreadable_channel(name, value, time.size, source)
        vec = _vector(value)
        if vec is None or vec.size <= 1:
            continue  # strings, structs, scalars (model parameters) are not channels
        if vec.size != time.size:
            raise LogFormatError(
                f"{source}: variable {name!r} has {vec.size} samples but time {time_name!r} has {time.size}"
            )
        channels[name] = vec
    return time, channels


def _looks_like_channel(name: str) -> bool:
    try:
        unit_from_name(name)
    except LogFormatError:
        return False
    return True


def _refuse_unreadable_channel(name: str, value: object, n_samples: int, source: str) -> None:
    """Refuse a variable that is meant as a channel but cannot be one, rather than drop it.

    A variable is meant as a channel when its name carries a unit suffix (``x_act_m``) or when
    it is a complex array (a channel of complex numbers has no meaning in a log).  Such a
    variable must be a real number vector; a string, a complex array or a matrix of several
    columns would otherwise be skipped and the log read as if the channel never existed.
    """
    what = None
    if isinstance(value, np.ndarray) and value.dtype.kind == "c":
        what = f"complex ({value.dtype}); sensgrip channels are real (save real() and imag() as two channels)"
    elif not _looks_like_channel(name):
        return
    elif isinstance(value, str):
        what = f"a string ({value[:40]!r}); a channel holds numbers"
    elif isinstance(value, np.ndarray) and value.dtype.kind in "iufb" and _vector(value) is None:
        what = (f"a {' x '.join(map(str, value.shape))} array; sensgrip channels are single columns of "
                f"{n_samples} samples (split the columns into channels)")
    elif not isinstance(value, np.ndarray) and not isinstance(value, (int, float)):
        what = f"a {type(value).__name__}, not a number vector"
    elif isinstance(value, np.ndarray) and value.dtype.kind not in "iufb":
        what = f"of type {value.dtype}, not a number vector"
    if what is not None:
        raise LogFormatError(f"{source}: variable {name!r} is {what}")


def _json_variable(variables: dict[str, object], name: str, source: str) -> dict[str, object]:
    value = variables.pop(name, None)
    if value is None:
        return {}
    if not isinstance(value, str):
        raise LogFormatError(f"{source}: variable {name!r} must be a JSON string, got {type(value).__name__}")
    return loads_json_object(value, name, source)


def interpret_variables(
    variables: Mapping[str, object], source: str
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, object], dict[str, object]]:
    """Find the time, channels, units and metadata in the variables of a ``.mat`` file.

    Parameters
    ----------
    variables : Mapping[str, object]
        Variable name -> plain value (as :mod:`sensgrip.io._matv73` describes).
    source : str
        File name for messages.

    Returns
    -------
    time, channels, units, metadata
        Ready for :class:`~sensgrip.io.log.Log`.
    """
    variables = dict(variables)
    metadata = _json_variable(variables, METADATA_VARIABLE, source)
    units = _json_variable(variables, UNITS_VARIABLE, source)
    structs = {
        n: v for n, v in variables.items() if isinstance(v, dict) and "time" in v and "signals" in v
    }
    matrices = [n for n, v in variables.items() if _matrix(v)]
    named = any(n in variables for n in NAMES_VARIABLES)
    if structs:
        time, channels = _from_structs(structs, variables, source)
    elif matrices and (named or not _has_channel_vectors(variables)):
        if len(matrices) > 1:
            raise LogFormatError(
                f"{source}: several matrix variables {matrices}; sensgrip reads one matrix with channel_names"
            )
        time, channels = _from_matrix(matrices[0], variables, source)
    else:
        # matrices next to channel vectors are ignored: Simulink saves its state log 'xout' so
        time, channels = _from_vectors(variables, source)
    return time, channels, units, metadata


def _has_channel_vectors(variables: Mapping[str, object]) -> bool:
    """Return whether there are vectors (of more than one sample) besides the time vectors."""
    return any(
        n not in TIME_NAMES and (v := _vector(value)) is not None and v.size > 1 for n, value in variables.items()
    )


def read_mat(path: PathArg, *, check_units: bool = True, channels: ChannelMapArg | None = None) -> Log:
    """Read a MATLAB ``.mat`` log (v5/v7, or v7.3 with h5py); see the module docstring.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    check_units : bool, optional
        Check that magnitudes fit the units the names state (:mod:`sensgrip.io.checks`).
    channels : ChannelMap, str or dict, optional
        Rename (and scale) channels on reading: ``"Icmd=i_cmd_a,Pos*1e-3=x_act_m"``
        (:mod:`sensgrip.io.channel_map`); a Simulink signal's name is its label.

    Returns
    -------
    Log

    Raises
    ------
    LogFormatError
        For an empty, truncated or corrupt file (the library error is chained), content in none
        of the understood shapes, or any structural or unit problem of the data.
    ImportError
        For a v7.3 file when h5py is not installed.
    FileNotFoundError
        If the file does not exist.
    """
    source = source_name(path)
    data = read_file_bytes(path)
    variables = load_v73(data, source) if is_hdf5(data) else _load_v5(data, source)
    time, found, units, metadata = interpret_variables(variables, source)
    missing = [n for n in units if n != TIME and n not in found]
    if missing:
        raise LogFormatError(f"{source}: {UNITS_VARIABLE} lists channel(s) {missing} that the file does not hold "
                             "(truncated, or variables deleted?)")
    return build_log(time, found, units, metadata, source=source, check_units=check_units,
                     channel_map=as_channel_map(channels))


def encode_mat(log: Log) -> bytes:
    """Return the bytes of ``log`` as a MATLAB v5 ``.mat`` file, one ``N x 1`` variable per column.

    Parameters
    ----------
    log : Log
        The log to encode (ground-truth channels included).

    Raises
    ------
    LogFormatError
        If a channel name is longer than MATLAB's 63-character limit.
    """
    too_long = [n for n in log.channels if len(n) > _MAX_NAME]
    if too_long:
        raise LogFormatError(f"channel names {too_long} exceed MATLAB's {_MAX_NAME}-character limit")
    variables: dict[str, object] = {TIME: log.time.reshape(-1, 1)}
    variables.update((n, a.reshape(-1, 1)) for n, a in log.channels.items())
    variables[METADATA_VARIABLE] = dumps_json(log.metadata.with_truth())
    variables[UNITS_VARIABLE] = dumps_json(dict(log.units))

    # the JSON variables first: a file cut at a variable boundary then still lists, in its units,
    # every channel it should hold, and the reader refuses it instead of reading fewer channels
    variables = {k: variables[k] for k in (METADATA_VARIABLE, UNITS_VARIABLE)} | variables
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, variables, format="5", do_compression=True, oned_as="column")
    data = bytearray(buffer.getvalue())
    data[: len(_V5_HEADER)] = _V5_HEADER  # the header's creation time breaks determinism
    return bytes(data)


def write_mat(log: Log, path: PathArg) -> None:
    """Write ``log`` as a MATLAB v5 ``.mat`` file (:func:`encode_mat`), whole or not at all.

    Parameters
    ----------
    log : Log
        The log to write (ground-truth channels included).
    path : str or os.PathLike
        Destination; replaced whole or not at all (:mod:`sensgrip.io._atomic`).

    Raises
    ------
    LogFormatError
        If a channel name is longer than MATLAB's 63-character limit.
    """
    write_bytes_atomic(path, encode_mat(log))
