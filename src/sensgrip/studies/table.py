"""The study table on disk: Parquet part files per batch, one combined file, CSV on request.

A study writes each finished batch as its own part file (``part-g<grid>-<start>-<stop>.parquet``
in ``<out>.parts/``), written whole or not at all (temporary file, then :func:`os.replace`), so
a stopped study keeps every finished batch and ``--resume`` can skip them.  At the end
:func:`combine_parts` streams the parts, in grid and sample order, into one Parquet file (row groups of
:data:`ROW_GROUP_ROWS` rows, so memory holds one row group at a time) and moves it into place.

Columns are SI with the unit in the name (``_m``, ``_n_per_m``; ``kf_*`` and ``stiffness_cv`` are
dimensionless); ``status`` is ``ok`` or ``failed`` and ``reason`` says why a sample failed.  A
missing number (an output of a failed sample, a distal touch that does not happen) is a null.

pyarrow is an optional dependency (``pip install 'sensgrip[dask]'``): it is imported by the
functions here, never at module import.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sensgrip.errors import InputError
from sensgrip.io._atomic import atomic_output

__all__ = ["METADATA_KEY", "PART_PATTERN", "combine_parts", "part_name", "read_columns", "read_study_metadata",
           "to_arrow", "write_csv", "write_part"]

#: key of the study's fingerprint in the Parquet schema metadata of every part and of the table (JSON:
#: fingerprint, settings, n_samples; sensgrip.studies.engine.study_settings)
METADATA_KEY = b"sensgrip.study"

#: integer and text columns; every other column is float64
_INT_COLUMNS = {"grid_index": "int32", "sample": "int64"}
_TEXT_PREFIXES = ("status", "reason")  # status, reason and the disks' status_D, reason_D
#: rows per row group of the combined table: a fixed bound on what the combine holds (about 50
#: parts of 20 rows and their pyarrow overhead, ~20 MB), reached at N = 1000 already
ROW_GROUP_ROWS = 1000
#: part file name: grid point, first and one-past-last sample
PART_PATTERN = re.compile(r"^part-g(\d{4})-(\d{9})-(\d{9})\.parquet$")


def _is_text(name: str) -> bool:
    return name.split("_", 1)[0] in _TEXT_PREFIXES


def _pa() -> Any:
    from sensgrip.studies.engine import require_pyarrow

    return require_pyarrow()


def part_name(grid_index: int, start: int, stop: int) -> str:
    """File name of the part holding samples ``start`` to ``stop - 1`` of grid point ``grid_index``."""
    return f"part-g{grid_index:04d}-{start:09d}-{stop:09d}.parquet"


def to_arrow(columns: dict[str, Sequence[Any]], names: Sequence[str], metadata: dict[str, Any] | None = None) -> Any:
    """A pyarrow Table of ``columns`` in the order ``names``, with the study's column types.

    NaN in a float column becomes a null (a value that does not exist, module notes).
    ``metadata`` (JSON-able) goes into the schema metadata under :data:`METADATA_KEY`.
    """
    pa = _pa()
    missing = [n for n in names if n not in columns]
    if missing:
        raise InputError(f"study table: columns {missing} are missing")
    arrays, fields = [], []
    for name in names:
        values = columns[name]
        if name in _INT_COLUMNS:
            typ = getattr(pa, _INT_COLUMNS[name])()
            arr = pa.array(np.asarray(values, dtype=_INT_COLUMNS[name]), type=typ)
        elif _is_text(name):
            typ = pa.string()
            arr = pa.array([str(v) for v in values], type=typ)
        else:
            typ = pa.float64()
            v = np.asarray(values, dtype=float)
            arr = pa.array(v, type=typ, mask=~np.isfinite(v))
        arrays.append(arr)
        fields.append(pa.field(name, typ))
    schema = pa.schema(fields, metadata=None if metadata is None else {METADATA_KEY: json.dumps(metadata).encode()})
    return pa.Table.from_arrays(arrays, schema=schema)


def read_study_metadata(path: Path) -> tuple[dict[str, Any] | None, int]:
    """The study metadata of a part or table (None when it has none) and its row count.

    Reads the footer only.

    Raises
    ------
    InputError
        The file is no readable Parquet file (truncated: its footer is at the end).
    """
    import pyarrow.parquet as pq

    pa = _pa()
    try:
        meta = pq.read_metadata(path)
        raw = (pq.read_schema(path).metadata or {}).get(METADATA_KEY)
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"not a readable Parquet file, truncated? ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
    try:
        return (None if raw is None else json.loads(raw)), int(meta.num_rows)
    except ValueError:
        return None, int(meta.num_rows)


def _parent(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def write_part(path: Path, table: Any) -> None:
    """Write a pyarrow Table to ``path`` whole or not at all."""
    import pyarrow.parquet as pq

    with atomic_output(_parent(path)) as tmp:
        pq.write_table(table, tmp)


def combine_parts(parts: Iterable[Path], out: Path, row_group_rows: int = ROW_GROUP_ROWS,
                  metadata: dict[str, Any] | None = None) -> int:
    """Stream ``parts`` (in the given order) into one Parquet file ``out``; return the row count.

    ``metadata`` replaces the parts' schema metadata in ``out`` (the study's fingerprint).

    Parts are gathered into row groups of about ``row_group_rows`` rows: memory holds one row
    group (a fixed size, whatever the number of samples), and the file's metadata grows with
    the number of row groups, not of parts (a row group per 20-sample part made the writer and
    every later reader hold metadata proportional to N).
    """
    import pyarrow.parquet as pq

    pa = _pa()
    rows = 0
    writer = None
    pending: list[Any] = []
    pending_rows = 0

    def flush() -> None:
        nonlocal pending, pending_rows
        if pending:
            writer.write_table(pa.concat_tables(pending).combine_chunks(), row_group_size=row_group_rows)
            pending, pending_rows = [], 0

    with atomic_output(_parent(out)) as tmp:
        try:
            for part in parts:
                table = pq.read_table(part, use_threads=False)
                if metadata is not None:
                    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(metadata).encode()})
                if writer is None:
                    writer = pq.ParquetWriter(tmp, table.schema)
                pending.append(table)
                pending_rows += table.num_rows
                rows += table.num_rows
                if pending_rows >= row_group_rows:
                    flush()
            if writer is None:
                raise InputError(f"study table: no part files to combine into {out}")
            flush()
        finally:
            if writer is not None:
                writer.close()
    return rows


def write_csv(parquet: Path, csv: Path) -> None:
    """Write the study table as CSV (header line, one row per sample), row group by row group."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    _pa()
    source = pq.ParquetFile(parquet)
    with atomic_output(_parent(csv)) as tmp, pcsv.CSVWriter(tmp, source.schema_arrow) as writer:
        for i in range(source.num_row_groups):
            writer.write_table(source.read_row_group(i))

def read_columns(path: Path, names: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """Columns of a study table as numpy arrays (nulls as NaN in float columns)."""
    import pyarrow.parquet as pq

    _pa()
    # one thread: pyarrow's thread pool gives each thread its own allocator arena (client RSS)
    table = pq.read_table(path, columns=list(names) if names is not None else None, use_threads=False)
    out: dict[str, np.ndarray] = {}
    for name in table.column_names:
        col = table.column(name)
        if _is_text(name):
            out[name] = np.array(col.to_pylist(), dtype=object)
        elif name in _INT_COLUMNS:
            out[name] = col.to_numpy()
        else:
            out[name] = col.to_numpy(zero_copy_only=False).astype(float)
    return out
