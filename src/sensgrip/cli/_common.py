"""What every command does with its outputs and its size, in one place.

* :func:`check_outputs` runs on every output path before a command computes anything, so a
  missing folder, an empty name, ``/dev/full`` or a wrong extension fails at once (exit 2) and
  no output is touched (``--plot nodir/p.png`` used to overwrite the CSV before failing).
* :func:`commit_outputs` writes a command's files whole or not at all and renames them into
  place together (:func:`sensgrip.io._atomic.write_outputs_atomic`); :func:`figure_png` renders
  a matplotlib figure to PNG bytes for it.
* :func:`require_run_size` bounds the size of a run: more than :data:`MAX_TWIN_SAMPLES` twin
  samples or :data:`MAX_SWEEP_STEPS` sweep steps is refused unless ``--force-large`` is given
  (``--periods 1e6`` or ``--rate-hz 1e7`` used to run for minutes without a word, or die with a
  MemoryError); a large run that is allowed says so on stderr before it starts.
"""

from __future__ import annotations

import io
import math
import os
import sys
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import Any

import click

from sensgrip.errors import InputError
from sensgrip.units import MM
from sensgrip.io._atomic import check_output_path, write_outputs_atomic

__all__ = [
    "FORCE_LARGE",
    "LARGE_RUN_NOTE_SAMPLES",
    "MAX_SWEEP_STEPS",
    "MAX_TWIN_SAMPLES",
    "OUTPUT_PATH",
    "check_outputs",
    "commit_outputs",
    "figure_png",
    "require_run_size",
]

#: twin samples a run may produce without --force-large: 2e6 samples x 17 channels x 8 bytes is
#: about 0.3 GB in memory and 20-30 s of twin time (``time sensgrip twin repeatability --out r.npz``:
#: 0.29 M samples in 3.8 s, on the 2-core machine under load); the longest default run
#: (repeatability, 14 x 21 s at 1 kHz) has 0.29 M
MAX_TWIN_SAMPLES = 2_000_000
#: slider positions a sweep may have without --force-large (401 by default; 1e5 rows take seconds)
MAX_SWEEP_STEPS = 100_000
#: runs at least this large announce themselves on stderr (even when stderr is not a terminal)
LARGE_RUN_NOTE_SAMPLES = 200_000

#: the option that lifts the limits, shared by the commands that have it
FORCE_LARGE = click.option("--force-large", "force_large", is_flag=True,
                           help=f"Allow runs above the size limits ({MAX_TWIN_SAMPLES:,} twin samples, "
                                f"{MAX_SWEEP_STEPS:,} sweep steps, 100,000 study samples).")


class OutputPath(click.Path):
    """The type of an output-file option: ``click.Path(dir_okay=False)`` that refuses an empty name.

    click turns ``--out ''`` into ``Path("")``, which is ``.``, the current folder.
    """

    def __init__(self) -> None:
        super().__init__(dir_okay=False, path_type=Path)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and not value.strip():
            self.fail("the output file name is empty", param, ctx)
        return super().convert(value, param, ctx)


#: the one instance the commands' output options use
OUTPUT_PATH = OutputPath()


def check_outputs(paths: Mapping[str, tuple[Path | None, Collection[str] | None]],
                  inputs: Mapping[str, Any] | None = None) -> None:
    """Check every output path before anything runs (:func:`sensgrip.io._atomic.check_output_path`).

    Parameters
    ----------
    paths : mapping
        Option name (``"--out"``) -> (path or None when not given, allowed extensions or None).
    inputs : mapping, optional
        Option name -> input path(s) the command reads (a preset name that is no file is
        ignored); an output may not be one of them (``calibrate cal.npz --out cal.npz`` would
        replace the log by its calibration).

    Raises
    ------
    OutputFileError
        For the first unusable path, naming the option; InputError when two options name one
        file or an output is an input.
    """
    seen: dict[str, str] = {}
    for option, value in (inputs or {}).items():
        for path in value if isinstance(value, (list, tuple)) else (value,):
            if path is not None and os.path.isfile(path):
                seen.setdefault(os.path.realpath(path), f"{option} {path} (an input)")
    for option, (path, suffixes) in paths.items():
        if path is None:
            continue
        target = check_output_path(path, suffixes=suffixes, option=option)
        key = os.path.realpath(target)
        if key in seen:
            raise InputError(f"{option} {path}: is also the file of {seen[key]}; give two different files")
        seen[key] = option


#: what a gripper's disk in millimetres may be [mm]: a unit check only (metres or micrometres given), far
#: wider than any design's graspable range (76.8-96.5 mm on the nylon preset)
DIAMETER_MM_RANGE = (1.0, 1000.0)


def diameters_mm(option: str, text: str) -> tuple[float, ...]:
    """A comma-separated list of disk diameters in millimetres, in metres [m].

    Refused in one line naming ``option``: not numbers, none, or one outside
    :data:`DIAMETER_MM_RANGE` (0.09 "mm" is a 90 mm disk given in metres: a fit would run and
    analyze print 0.092 mm)."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"{option} must be numbers separated by commas (e.g. 90,92,94), got {text!r}") from None
    if not values:
        raise InputError(f"{option} must name at least one diameter [mm], got {text!r}")
    lo, hi = DIAMETER_MM_RANGE
    odd = [d for d in values if not (math.isfinite(d) and lo <= d <= hi)]
    if odd:
        raise InputError(f"{option} {odd[0]:g}: a disk of {odd[0]:g} mm is outside {lo:g}-{hi:g} mm; give the "
                         "diameters in millimetres (metres or micrometres?)")
    return tuple(d * MM for d in values)


def figure_png(fig: Any, dpi: int) -> bytes:
    """Render a matplotlib figure to PNG bytes (nothing touches the disk)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def commit_outputs(outputs: Mapping[Path, bytes | Callable[[Path], None]]) -> None:
    """Write every output whole and rename them into place together (see the module notes)."""
    write_outputs_atomic(outputs)


def require_run_size(what: str, count: float, limit: int, force_large: bool, *, unit: str = "samples",
                     quiet: bool = False) -> int:
    """Refuse a run larger than ``limit`` unless ``force_large``; announce a large one.

    Parameters
    ----------
    what : str
        The run, for messages (``"twin grasp"``).
    count : float
        Its planned size (a float: computed from durations and rates, possibly huge or inf).
    limit : int
        The documented bound.
    force_large : bool
        ``--force-large`` was given.
    unit : str
        What is counted.
    quiet : bool
        Do not announce a large run.

    Returns
    -------
    int
        ``count`` as an integer.

    Raises
    ------
    InputError
        If ``count`` exceeds the limit without ``force_large``, or is not finite at all.
    """
    if not math.isfinite(count):
        raise InputError(f"{what}: the run would have {count} {unit}; check the duration and rate options")
    if count > limit and not force_large:
        raise InputError(f"{what}: the run would have {count:.3g} {unit}, above the limit of {limit:,}; "
                         "shorten it or give --force-large")
    if count >= LARGE_RUN_NOTE_SAMPLES and not quiet:
        click.echo(f"{what}: {count:,.0f} {unit}; this takes a while", err=True)
    return int(count)


def stderr_is_terminal() -> bool:
    """Whether progress bars make sense (stderr is a terminal)."""
    return sys.stderr.isatty()
