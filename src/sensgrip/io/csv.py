"""CSV logs: a commented header a spreadsheet still opens, then one row per sample.

Layout written by :func:`write_csv` (``\\n`` line endings, UTF-8/ASCII)::

    # sensgrip-log v1
    # metadata: {"design": "nylon", "seed": 7}
    # units: t_s=s,i_vcm_a=A,x_act_m=m
    # rows: 2
    t_s,i_vcm_a,x_act_m
    0.0,0.125,-0.0015
    0.001,0.12503,-0.00149

* metadata is one line of JSON with sorted keys and ASCII escapes (so it never spans lines);
* units list every column, ``name=unit`` separated by commas, in column order;
* rows is the number of data rows: a file cut at a row boundary still ends with a newline,
  so the reader compares the count (files without the line, e.g. hand exports, are not checked);
* a cell is a plain decimal or exponent number: ``1_0`` (which Python's ``float`` would read as
  10) is refused;
* floats are written with :func:`repr`, the shortest string that reads back to the same
  float64, so a round trip is exact; channel order is the log's order.  The same log therefore
  always gives the same bytes.

:func:`parse_csv` also reads what a user exports by hand: no comment lines at all (units then
come from the name suffixes, metadata is empty), comma, semicolon or tab delimiter (detected from
the header row), an optional UTF-8 byte-order mark, CRLF line endings, blank lines and trailing
whitespace.  The first column must be the time in seconds, named ``t_s`` or, as in a ``.mat`` file,
``tout``, ``time`` or ``t`` (:data:`sensgrip.io.log.TIME_ALIASES`).  ``#`` comment lines that are
not ``metadata:`` / ``units:`` are ignored, so a note at the top of a file is harmless.
"""

from __future__ import annotations

import re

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
from sensgrip.io.log import TIME, TIME_ALIASES, Log, first_non_increasing, non_finite_report

#: delimiters a header row may use, in the order they are tried
DELIMITERS = (",", ";", "\t")

_MAGIC_RE = re.compile(rf"{MAGIC}\s+v(\d+)\s*")


class _Header:
    """What the ``#`` comment lines said: format version, metadata and units (if any)."""

    __slots__ = ("version", "metadata", "units", "rows", "source")

    def __init__(self, source: str) -> None:
        self.source = source
        self.version: int | None = None
        self.metadata: dict[str, object] | None = None
        self.units: dict[str, str] | None = None
        self.rows: int | None = None

    def read_comment(self, body: str, lineno: int) -> None:
        key, sep, value = body.partition(":")
        key = key.strip()
        magic = _MAGIC_RE.fullmatch(body)
        if magic is not None:
            self.version = int(magic.group(1))
            if self.version != FORMAT_VERSION:
                raise LogFormatError(
                    f"{self.source}: line {lineno}: {MAGIC} format v{self.version} is not supported; "
                    f"this sensgrip reads v{FORMAT_VERSION}"
                )
        elif sep and key == "metadata":
            self._once("metadata", lineno)
            self.metadata = loads_json_object(value.strip(), f"line {lineno} (metadata)", self.source)
        elif sep and key == "units":
            self._once("units", lineno)
            self.units = self._parse_units(value, lineno)
        elif sep and key == "rows":
            self._once("rows", lineno)
            count = value.strip().rstrip(",;\t")
            if not count.isascii() or not count.isdigit():
                raise LogFormatError(f"{self.source}: line {lineno}: '# rows:' must be a whole number, got {count!r}")
            self.rows = int(count)
        # any other comment is a note for humans

    def _once(self, key: str, lineno: int) -> None:
        if getattr(self, key) is not None:
            raise LogFormatError(f"{self.source}: line {lineno}: a second '# {key}:' line")

    def _parse_units(self, text: str, lineno: int) -> dict[str, str]:
        units: dict[str, str] = {}
        # a spreadsheet that re-saves the file pads the comment row with empty cells
        for item in text.strip().rstrip(",;\t").split(","):
            name, eq, unit = item.partition("=")
            name, unit = name.strip(), unit.strip()
            if not eq or not name or not unit:
                raise LogFormatError(
                    f"{self.source}: line {lineno}: units entry {item.strip()!r} is not name=unit"
                )
            if name in units:
                raise LogFormatError(f"{self.source}: line {lineno}: unit of {name!r} given twice")
            units[name] = unit
        return units


def _split_header(line: str, lineno: int, source: str) -> tuple[str, list[str]]:
    found = [d for d in DELIMITERS if d in line]
    if len(found) > 1:
        shown = " and ".join(repr(d) for d in found)
        raise LogFormatError(
            f"{source}: line {lineno}: header row {line!r} mixes the delimiters {shown}; use one"
        )
    delimiter = found[0] if found else ","
    # spreadsheets may quote header cells; names themselves never contain quotes
    names = [cell.strip().strip('"').strip() for cell in line.split(delimiter)]
    for j, name in enumerate(names):
        if not name:
            raise LogFormatError(f"{source}: line {lineno}: header column {j + 1} has no name")
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise LogFormatError(f"{source}: line {lineno}: duplicated column name(s) {duplicated}")
    if names[0] not in TIME_ALIASES:
        raise LogFormatError(
            f"{source}: line {lineno}: the first column must be the time in seconds, named "
            f"{' or '.join(map(repr, TIME_ALIASES))}, got {names[0]!r}"
        )
    return delimiter, names


def _bad_cell_message(cells: list[str], names: list[str], lineno: int, delimiter: str, source: str) -> str:
    for j, cell in enumerate(cells):
        try:
            float(cell)
        except ValueError:
            where = f"{source}: line {lineno}, column {j + 1} ({names[j]!r})"
            if not cell.strip():
                return f"{where}: empty cell"
            hint = ""
            if delimiter != "," and "," in cell:
                hint = " (decimal comma? sensgrip reads '.' as the decimal separator)"
            return f"{where}: cannot read {cell.strip()!r} as a number{hint}"
    raise AssertionError("unreachable: some cell failed to parse")  # pragma: no cover


def _decode(data: str | bytes, source: str) -> str:
    if isinstance(data, str):
        return data.removeprefix("\ufeff")
    try:
        # utf-8-sig drops the byte-order mark that spreadsheet programs write
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise LogFormatError(f"{source}: not UTF-8 text (byte {exc.start}): {exc.reason}") from exc


def parse_csv(data: str | bytes, *, source: str = "<csv buffer>", check_units: bool = True,
              channels: ChannelMapArg | None = None) -> Log:
    """Parse a CSV log from a text or bytes buffer.

    Parameters
    ----------
    data : str or bytes
        The file contents (bytes are decoded as UTF-8).
    source : str, optional
        Name used in error messages (the file name when called by :func:`read_csv`).
    check_units : bool, optional
        Check that magnitudes fit the units the names state (:mod:`sensgrip.io.checks`).
    channels : ChannelMap, str or dict, optional
        Rename (and scale) columns on reading: ``"Icmd=i_cmd_a,Pos*1e-3=x_act_m"``
        (:mod:`sensgrip.io.channel_map`).

    Returns
    -------
    Log

    Raises
    ------
    LogFormatError
        For an empty file, a missing or malformed header, a non-numeric or empty cell (line,
        column, value), a short row (a truncated last row is called so), NaN/inf (line, column),
        non-increasing time (line, values), unknown unit suffixes or implausible magnitudes.
    """
    text = _decode(data, source)
    if not text.strip():
        raise LogFormatError(f"{source}: file is empty")
    lines = text.splitlines()
    header = _Header(source)
    lineno = 0
    names: list[str] | None = None
    delimiter = ","
    for lineno, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            header.read_comment(stripped[1:].strip(), lineno)
            continue
        delimiter, names = _split_header(line.strip(), lineno, source)
        break
    if names is None:
        raise LogFormatError(f"{source}: no header row of column names (only comments)")

    if header.version is not None and not text.endswith("\n"):
        # write_csv always ends with a newline, so its absence means the file was cut short
        raise LogFormatError(
            f"{source}: a {MAGIC} file must end with a newline; the last line "
            f"{lines[-1][:60]!r} looks truncated"
        )
    rows: list[list[float]] = []
    row_lines: list[int] = []  # file line of each data row, for messages
    body = [(n, ln) for n, ln in enumerate(lines[lineno:], start=lineno + 1) if ln.strip()]
    for k, (n, line) in enumerate(body):
        cells = line.rstrip().split(delimiter)
        if len(cells) != len(names):
            truncated = " - the file looks truncated" if k == len(body) - 1 and len(cells) < len(names) else ""
            raise LogFormatError(
                f"{source}: line {n} has {len(cells)} cell(s), the header has {len(names)} "
                f"columns{truncated}"
            )
        if not line.isascii():
            # float() reads Unicode digits ("\u0661" is 1.0) and other scripts; a log is ASCII
            j = next(j for j, c in enumerate(cells) if not c.isascii())
            raise LogFormatError(f"{source}: line {n}, column {j + 1} ({names[j]!r}): cannot read "
                                 f"{cells[j].strip()!r} as a number (non-ASCII characters)")
        if "_" in line:
            # Python's float() reads "1_0" as 10 (PEP 515 digit grouping); no CSV writer means that
            j = next(j for j, c in enumerate(cells) if "_" in c)
            raise LogFormatError(f"{source}: line {n}, column {j + 1} ({names[j]!r}): cannot read "
                                 f"{cells[j].strip()!r} as a number (underscore)")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise LogFormatError(_bad_cell_message(cells, names, n, delimiter, source)) from None
        row_lines.append(n)
    if not rows:
        raise LogFormatError(f"{source}: header row {names} but no data rows")
    if header.rows is not None and header.rows != len(rows):
        # a file cut at a row boundary still ends with a newline; the declared count catches it
        raise LogFormatError(f"{source}: the header declares {header.rows} data rows but the file holds {len(rows)}"
                             + (" - the file looks truncated" if len(rows) < header.rows else ""))

    table = np.array(rows, dtype=np.float64)
    # check here rather than leaving it to Log: a CSV user wants the line number, not a sample
    report = non_finite_report(table[:, 0], {name: table[:, j] for j, name in enumerate(names)})
    if report is not None:
        name, k, text = report
        j = names.index(name)
        raise LogFormatError(
            f"{source}: line {row_lines[k]} (sample {k}), column {j + 1} ({name!r}) holds "
            f"{float(table[k, j])!r}; values must be finite; {text}"
        )
    k = first_non_increasing(table[:, 0])
    if k is not None:
        t_prev, t_k = float(table[k - 1, 0]), float(table[k, 0])
        what = "a duplicated time stamp" if t_k == t_prev else "time goes backwards"
        raise LogFormatError(
            f"{source}: line {row_lines[k]} (sample {k}): {TIME} = {t_k!r} does not exceed {t_prev!r} "
            f"on line {row_lines[k - 1]} ({what}); time must be strictly increasing"
        )
    units = header.units if header.units is not None else {}
    unknown = [n for n in units if n not in names]
    if unknown:
        raise LogFormatError(f"{source}: '# units:' names column(s) {unknown} that the header row lacks")
    if names[0] in units:
        units = {TIME if n == names[0] else n: u for n, u in units.items()}  # the time column by its alias
    columns = {name: table[:, j] for j, name in enumerate(names) if j > 0}
    metadata = header.metadata if header.metadata is not None else {}
    return build_log(table[:, 0], columns, units, metadata, source=source, check_units=check_units,
                     channel_map=as_channel_map(channels))


def read_csv(path: PathArg, *, check_units: bool = True, channels: ChannelMapArg | None = None) -> Log:
    """Read a CSV log file (see the module docstring for the layout).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    check_units : bool, optional
        Check that magnitudes fit the units the names state.
    channels : ChannelMap, str or dict, optional
        Rename (and scale) columns on reading (:mod:`sensgrip.io.channel_map`).

    Returns
    -------
    Log

    Raises
    ------
    LogFormatError
        As :func:`parse_csv`, with the file name in the message.
    FileNotFoundError
        If the file does not exist.
    """
    return parse_csv(read_file_bytes(path), source=source_name(path), check_units=check_units, channels=channels)


def format_csv(log: Log) -> str:
    """Return the CSV text of ``log``; the same log always gives the same string.

    Parameters
    ----------
    log : Log
        The log to format (ground-truth channels included).
    """
    names = [TIME, *log.channels]
    lines = [
        f"# {MAGIC} v{FORMAT_VERSION}",
        f"# metadata: {dumps_json(log.metadata.with_truth())}",
        "# units: " + ",".join(f"{n}={log.units[n]}" for n in names),
        f"# rows: {log.n_samples}",
        ",".join(names),
    ]
    table = np.column_stack([log.time, *log.channels.values()])
    # tolist() gives Python floats, whose repr is the shortest exact round-trip string
    # (numpy 2 scalars would repr as "np.float64(...)")
    lines.extend(",".join(map(repr, row)) for row in table.tolist())
    return "\n".join(lines) + "\n"


def write_csv(log: Log, path: PathArg) -> None:
    """Write ``log`` as CSV with ``\\n`` line endings (byte-for-byte deterministic).

    Parameters
    ----------
    log : Log
        The log to write.
    path : str or os.PathLike
        Destination; replaced whole or not at all (:mod:`sensgrip.io._atomic`).
    """
    write_bytes_atomic(path, encode_csv(log))


def encode_csv(log: Log) -> bytes:
    """Return the UTF-8 bytes of :func:`format_csv` (what :func:`write_csv` writes)."""
    # bytes, not text mode: text mode would turn "\n" into "\r\n" on Windows and break determinism
    return format_csv(log).encode("utf-8")
