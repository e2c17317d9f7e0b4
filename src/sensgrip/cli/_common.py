"""What every command does with its outputs and its size, in one place.

* :func:`check_outputs` runs on every output path before a command computes anything, so a
  missing folder, an empty name, ``/dev/full`` or a wrong extension fails at once (exit 2) and
  no output is touched (``--plot nodir/p.png`` used to overwrite the CSV before failing).
* :func:`commit_outputs` writes a command's files whole or not at all and renames them into
  place together (:func:`sensgrip.io._atomic.write_outputs_atomic`); :func:`figure_png` renders
  a matplotlib figure to PNG bytes for it.
* :data:`CHANNELS` (``--channels Icmd=i_cmd_a,Pos*1e-6=x_act_m``), :func:`use_channels` and
  :func:`read_log`: the commands that read logs name a lab's channels as sensgrip's on reading
  (:mod:`sensgrip.io.channel_map`), and refuse a LOG without the channels they read in a message
  that names them and the option.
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
import dataclasses
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import click

from sensgrip.errors import InputError, LogFormatError
from sensgrip.units import MM
from sensgrip.io._atomic import check_output_path, write_outputs_atomic
from sensgrip.io.channel_map import READ_CHANNELS, ChannelMap
from sensgrip.io.formats import read_log as read_log_file
from sensgrip.io.log import TIME, Log

__all__ = [
    "CHANNELS",
    "FORCE_LARGE",
    "LARGE_RUN_NOTE_SAMPLES",
    "MAX_SWEEP_STEPS",
    "MAX_TWIN_SAMPLES",
    "OUTPUT_PATH",
    "check_outputs",
    "commit_outputs",
    "figure_png",
    "read_log",
    "require_run_size",
    "use_channels",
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


def check_outputs(paths: Mapping[str, tuple[Path | None, Collection[str]]],
                  inputs: Mapping[str, Any] | None = None) -> None:
    """Check every output path before anything runs (:func:`sensgrip.io._atomic.check_output_path`).

    Parameters
    ----------
    paths : mapping
        Option name (``"--out"``) -> (path or None when not given, the lower-case extensions the option
        writes, ``{".toml"}``).  Every option names its extensions: one that took any (``None``) let
        ``simulate --out s.txt`` write CSV and ``tolerance --out t.csv`` write Parquet into a .csv file.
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
    read: dict[str, str] = {}  # real path of an input -> what names it
    for option, value in (inputs or {}).items():
        for path in value if isinstance(value, (list, tuple)) else (value,):
            if path is not None and os.path.isfile(path):
                read.setdefault(os.path.realpath(path), f"{option} {path} (an input)")
    written: dict[str, str] = {}  # real path of an output checked -> its option
    for option, (path, suffixes) in paths.items():
        if suffixes is None or isinstance(suffixes, str) or not suffixes:
            # a programming error of the command, not the user's: raised whether or not the option was given
            raise TypeError(f"check_outputs: {option} must name the extensions it writes (a set like "
                            f"{{'.csv'}}), got {suffixes!r}")
        if path is None:
            continue
        key = os.path.realpath(path)
        # an input named as an output is refused before the output's extension: that the input would be
        # replaced is the message to give (calibrate cal.npz --out cal.npz: not ".npz unsupported")
        clash = read.get(key)
        if clash is None:
            check_output_path(path, suffixes=suffixes, option=option)
            clash = written.get(key)
        if clash is not None:
            raise InputError(f"{option} {path}: is also the file of {clash}; give two different files")
        written[key] = option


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


def _channel_map(ctx: click.Context, param: click.Parameter, value: str | None) -> ChannelMap | None:
    if value is None:
        return None
    try:
        return ChannelMap.parse(value)
    except LogFormatError as exc:
        raise InputError(f"--channels {value!r}: {exc}") from None


#: the option of the commands that read logs: the lab's channel names as sensgrip's, on reading
CHANNELS = click.option(
    "--channels", "channel_map", default=None, metavar="SRC=NAME,...", callback=_channel_map,
    help="Read the logs' channels under sensgrip's names: SRC=NAME renames, SRC*FACTOR=NAME also scales "
         "(Pos_mm*1e-3=x_act_m; encoder counts times the resolution, EncCounts*1e-6=x_act_m for 1 um), "
         "SRC=- drops a channel; e.g. --channels Icmd=i_cmd_a,Pos=x_act_m.  Every SRC must be a channel of "
         "LOG; the command's other logs (--frf, ...) are mapped by the names they hold.")

#: the channels besides a current (sensgrip.estimation.analyze.CURRENT_CHANNELS) a command's LOG must hold
_NEEDS = {"estimate": ("x_act_m",), "calibrate": ("x_act_m", "load_mass_kg")}
#: where a command's reading rules are kept for the run (click's meta: one dict per invocation)
_READING = "sensgrip.reading"


@dataclasses.dataclass(frozen=True, slots=True)
class _Reading:
    channel_map: ChannelMap | None
    logs: frozenset[str]  # real paths of the command's LOG arguments
    needs: str | None


def use_channels(channel_map: ChannelMap | None, logs: Path | Sequence[Path], needs: str | None = "estimate") -> None:
    """How this command's :func:`read_log` reads: ``--channels`` and what its LOG must hold.

    One line at the top of a command's body; every log the command reads after it, in the body or
    a helper, goes through :func:`read_log`.

    Parameters
    ----------
    channel_map : ChannelMap or None
        ``--channels``.
    logs : Path or sequence of Path
        The command's LOG argument(s): every source of the map must be a channel of each, and each
        must hold ``needs``.  Any other log the command reads (``--frf``, ``--encoder-periods-from``)
        is mapped by the sources it holds (a chirp has no load mass) and checked by its reader.
    needs : {"estimate", "calibrate"} or None
        The channels LOG must hold (a current, x_act_m; and load_mass_kg to calibrate); ``None``:
        the command checks them itself.
    """
    paths = [logs] if isinstance(logs, (str, os.PathLike)) else list(logs)
    click.get_current_context().meta[_READING] = _Reading(
        channel_map, frozenset(os.path.realpath(p) for p in paths), needs)


def read_log(path: Path) -> Log:
    """Read a log as the running command reads (:func:`use_channels`); plain :func:`sensgrip.io.read_log` outside one.

    Raises
    ------
    LogFormatError
        The reader's refusals, or a LOG without the channels the command reads (naming them, what
        the log holds, and ``--channels``).
    """
    ctx = click.get_current_context(silent=True)
    reading = None if ctx is None else ctx.meta.get(_READING)
    if reading is None:
        return read_log_file(path)
    is_log = os.path.realpath(path) in reading.logs
    mapping = reading.channel_map
    if mapping is not None and not is_log:
        mapping = dataclasses.replace(mapping, required=False)
    log = read_log_file(path, channels=mapping)
    if is_log and reading.needs is not None:
        from sensgrip.estimation.analyze import CURRENT_CHANNELS  # the estimators' rule, not a copy of it

        require_channels(log, path, (CURRENT_CHANNELS, *((n,) for n in _NEEDS[reading.needs])))
    return log


def require_channels(log: Log, path: Path, needs: Sequence[Sequence[str]]) -> None:
    """Refuse ``log`` unless it holds one channel of each entry of ``needs`` (a measured channel, not ``true_*``).

    Raises
    ------
    LogFormatError
        Naming what is missing, what sensgrip reads, what the log holds, and ``--channels``.
    """
    held = log.measured_names
    missing = [" or ".join(names) for names in needs if not any(n in held for n in names)]
    if missing:
        raise LogFormatError(
            f"{path}: the log lacks {', '.join(missing)}; sensgrip reads {READ_CHANNELS} and the log holds "
            f"{', '.join((TIME, *held))}: name its channels on reading with --channels SRC=NAME,... (e.g. "
            "--channels Icmd=i_cmd_a,Pos=x_act_m; SRC*1e-3=NAME also scales)")
