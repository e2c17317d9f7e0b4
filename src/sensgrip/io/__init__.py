"""The :class:`Log` type shared by the digital twin and the rig, and its readers and writers.

``read_*`` functions take a path, ``parse_*`` a text or bytes buffer, ``write_*`` a log and a
path; :func:`read_log` / :func:`write_log` choose the format by extension.  Every file sensgrip
writes goes through :mod:`sensgrip.io._atomic` (whole or not at all: temporary file, then
rename).  Readers rename a file's own channel names to sensgrip's when given ``channels=``
(:mod:`sensgrip.io.channel_map`, the CLI's ``--channels``).  Readers check that
magnitudes fit the units the channel names state unless called with ``check_units=False``.
"""

from __future__ import annotations

from sensgrip.io._atomic import check_output_path, write_bytes_atomic, write_outputs_atomic, write_text_atomic
from sensgrip.io.channel_map import ChannelMap, ChannelMapEntry, rename_channels
from sensgrip.io.checks import RANGE_RULES, RangeRule, check_unit_plausibility, unit_problems
from sensgrip.io.csv import format_csv, parse_csv, read_csv, write_csv
from sensgrip.io.formats import ENCODERS, READERS, WRITERS, encode_log, read_log, write_log
from sensgrip.io.log import (
    DIMENSIONLESS_NAMES,
    TIME,
    TIME_ALIASES,
    TRUE_PREFIX,
    UNIT_SUFFIXES,
    Log,
    is_ground_truth,
    unit_from_name,
)
from sensgrip.io.mat import read_mat, write_mat
from sensgrip.io.npz import read_npz, write_npz

__all__ = [
    "DIMENSIONLESS_NAMES",
    "ENCODERS",
    "RANGE_RULES",
    "READERS",
    "TIME",
    "TIME_ALIASES",
    "TRUE_PREFIX",
    "UNIT_SUFFIXES",
    "WRITERS",
    "ChannelMap",
    "ChannelMapEntry",
    "Log",
    "RangeRule",
    "check_output_path",
    "check_unit_plausibility",
    "encode_log",
    "format_csv",
    "is_ground_truth",
    "parse_csv",
    "read_csv",
    "read_log",
    "read_mat",
    "read_npz",
    "rename_channels",
    "unit_from_name",
    "unit_problems",
    "write_csv",
    "write_log",
    "write_mat",
    "write_bytes_atomic",
    "write_npz",
    "write_outputs_atomic",
    "write_text_atomic",
]
