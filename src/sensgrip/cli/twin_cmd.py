"""``sensgrip twin ...`` runs an experiment on the digital twin; ``sensgrip frf`` identifies the stage.

::

    sensgrip twin calibration|grasp|repeatability|session|chirp|step [--diameter-mm 92] [--seed N]
        [--rate-hz HZ] [--design nylon|steel|FILE] [--current-sensor perfect|shunt] [--ideal]
        --out LOG [--plot PNG] [--quiet]
    sensgrip frf LOG [--json] [--input CHANNEL] [--channels SRC=NAME,...]

The extension of LOG chooses the format (.csv, .mat, .npz).  Long runs show a progress bar on
stderr when it is a terminal (``--quiet`` turns it off).  ``--plot`` draws the main channels
against time with matplotlib's Agg canvas (no window, no pyplot state).  Library errors (bad
diameter, unknown design, unsupported extension) become one-line messages with exit code 2 in
:func:`sensgrip.cli.main.main`.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from sensgrip.cli._common import (
    CHANNELS,
    FORCE_LARGE,
    MAX_TWIN_SAMPLES,
    OUTPUT_PATH,
    check_outputs,
    commit_outputs,
    diameters_mm as parse_diameters_mm,
    figure_png,
    read_log,
    require_channels,
    require_run_size,
    stderr_is_terminal,
    use_channels,
)
from sensgrip.devices.current_sensor import CURRENT_SENSORS
from sensgrip.errors import InputError
from sensgrip.units import GRAM, MM

__all__ = ["frf", "twin"]


def _common(func: Callable[..., Any]) -> Callable[..., Any]:
    """Options every ``twin`` sub-command shares."""
    options = [
        click.option("--out", "out", required=True, type=OUTPUT_PATH,
                     help="Log file to write; the extension chooses the format (.csv, .mat, .npz, .mcap)."),
        click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
                     help="Seed of every random draw (same seed, same log)."),
        click.option("--rate-hz", "rate_hz", default=None, type=float,
                     help="Command and sampling rate [Hz] (default: the protocol's, 1000 Hz; 10 Hz for step)."),
        click.option("--design", "design", default="nylon", show_default=True, metavar="NAME|FILE",
                     help="Gripper design preset (nylon, steel) or design .toml file."),
        click.option("--current-sensor", "current_sensor", default="perfect", show_default=True,
                     type=click.Choice(sorted(CURRENT_SENSORS)),
                     help="'perfect': the reading is the commanded current (thesis II.F); 'shunt': measured."),
        click.option("--ideal", is_flag=True, help="Switch every gripper imperfection off (nominal model)."),
        click.option("--plot", "plot", default=None, type=OUTPUT_PATH,
                     help="Also draw the main channels against time into this PNG."),
        click.option("--quiet", is_flag=True, help="No progress bar."),
        FORCE_LARGE,
    ]
    for option in reversed(options):
        func = option(func)
    return func


def _diameter(diameter_mm: float) -> float:
    """--diameter-mm in metres, checked at the edge so the message names the flag."""
    if not (math.isfinite(diameter_mm) and diameter_mm > 0):
        raise InputError(f"--diameter-mm must be a positive number of millimetres, got {diameter_mm:g}")
    return diameter_mm * MM


@click.group()
def twin() -> None:
    """Run an experiment of the thesis on the digital twin and write its log."""


def planned_samples(protocol: Any) -> float:
    """Samples ``protocol`` will produce, from its durations and rates alone (no array is built).

    A float, so an absurd request (``--periods 1e6 --rate-hz 1e7``) is a big number here
    rather than a MemoryError in the protocol's command arrays.
    """
    from sensgrip.experiments.protocols import Calibration, Chirp, Grasp, Repeatability, Session, VoltageStep

    if isinstance(protocol, Calibration):
        return float(len(protocol.masses) * len(protocol.currents)) * max(protocol.dwell * protocol.rate_hz, 2.0)
    if isinstance(protocol, Grasp):
        return protocol.duration * protocol.rate_hz + 1.0
    if isinstance(protocol, Repeatability):
        return protocol.repetitions * planned_samples(protocol.grasp)
    if isinstance(protocol, Session):
        return len(protocol.diameters) * (protocol.grasp_duration * protocol.rate_hz)
    if isinstance(protocol, Chirp | VoltageStep):
        return protocol.duration * protocol.rate_hz + 1.0
    raise TypeError(f"planned_samples: unknown protocol {protocol!r}")  # pragma: no cover


def _execute(protocol: Any, out: Path, seed: int, design: str, current_sensor: str, ideal: bool,
             plot: Path | None, quiet: bool, force_large: bool) -> None:
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.experiments.runner import run, total_samples
    from sensgrip.io.formats import WRITERS, encode_log
    from sensgrip.twin.imperfections import Imperfections

    # every output is checked before the twin runs, and written only when everything is ready
    check_outputs({"--out": (out, WRITERS), "--plot": (plot, {".png"})}, inputs={"--design": design})
    require_run_size(f"twin {protocol.name}", planned_samples(protocol), MAX_TWIN_SAMPLES, force_large, quiet=quiet)
    backend = TwinBackend(design=design, imperfections=Imperfections.none() if ideal else None,
                          current_sensor=current_sensor)
    if not quiet and stderr_is_terminal():
        with click.progressbar(length=total_samples(protocol), label=f"twin {protocol.name}", file=sys.stderr) as bar:
            log = run(protocol, backend, seed=seed, progress=bar.update)
    else:
        log = run(protocol, backend, seed=seed)
    outputs: dict[Path, bytes] = {out: encode_log(log, out)}
    if plot is not None:
        outputs[plot] = _plot_log(log, title=f"twin {protocol.name} (design {backend.config.design.name}, seed {seed})")
    commit_outputs(outputs)
    click.echo(f"wrote {out} ({log.n_samples} samples, {len(log.channels)} channels)")


def _positive(option: str, value: float) -> float:
    """``value`` of ``option`` when it is a finite positive number; else the refusal names the option
    (the protocols' own checks name their fields: ``Grasp: rate_hz``)."""
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number, got {value!r}")
    return value


def _rate(kwargs: dict[str, Any], rate_hz: float | None) -> dict[str, Any]:
    if rate_hz is not None:
        kwargs["rate_hz"] = _positive("--rate-hz", rate_hz)
    return kwargs


@twin.command()
@click.option("--mass-g", "masses_g", multiple=True, type=float, default=(0.0, 50.0, 100.0), show_default=True,
              help="Hung weights [g] (repeat the option); the thesis also used 200 and 500 g.")
@click.option("--dwell-s", "dwell_s", default=6.0, show_default=True, type=float, help="Time per current step [s].")
@_common
def calibration(masses_g: tuple[float, ...], dwell_s: float, rate_hz: float | None, **common: Any) -> None:
    """Experiment 1: vertical stage, weights hung on it, current stepped 0.1-1.4 A (Table 8)."""
    from sensgrip.experiments.protocols import Calibration

    protocol = Calibration(**_rate({"masses": tuple(m * GRAM for m in masses_g), "dwell": _positive("--dwell-s", dwell_s)}, rate_hz))
    _execute(protocol, **common)


@twin.command()
@click.option("--diameter-mm", "diameter_mm", default=92.0, show_default=True, type=float, help="Disk diameter [mm].")
@click.option("--periods", default=1.0, show_default=True, type=float, help="Periods of the 0.3 rad/s sine.")
@_common
def grasp(diameter_mm: float, periods: float, rate_hz: float | None, **common: Any) -> None:
    """Experiment 2: disk fixed in the gripper, current 0.5 + 0.9 sin(0.3 t) A."""
    from sensgrip.experiments.protocols import Grasp

    _execute(Grasp(**_rate({"diameter": _diameter(diameter_mm), "periods": _positive("--periods", periods)}, rate_hz)),
             **common)


@twin.command()
@click.option("--diameter-mm", "diameter_mm", default=94.0, show_default=True, type=float, help="Disk diameter [mm].")
@click.option("--repetitions", default=14, show_default=True, type=int, help="Number of runs.")
@_common
def repeatability(diameter_mm: float, repetitions: int, rate_hz: float | None, **common: Any) -> None:
    """Experiment 2 repeated on one disk (14 x 94 mm in the thesis), runs concatenated in one log."""
    from sensgrip.experiments.protocols import Grasp, Repeatability

    grasp_ = Grasp(**_rate({"diameter": _diameter(diameter_mm)}, rate_hz))
    _execute(Repeatability(grasp=grasp_, repetitions=repetitions), **common)


@twin.command()
@click.option("--diameters-mm", "diameters_mm", default="88,92,94", show_default=True,
              help="Comma-separated disk diameters [mm], one grasp each, in order.")
@click.option("--closing-s", "closing_s", default=None, type=float,
              help="Time of each closing and each opening [s] (default pi / 0.3 = 10.47 s, Experiment 2's half period).")
@click.option("--dwell-s", "dwell_s", default=2.0, show_default=True, type=float,
              help="Time open before each grasp [s].")
@click.option("--hold-s", "hold_s", default=2.0, show_default=True, type=float, help="Time closed in each grasp [s].")
@_common
def session(diameters_mm: str, closing_s: float | None, dwell_s: float, hold_s: float, rate_hz: float | None,
            **common: Any) -> None:
    """A robot's session: one grasp of each disk in turn, the gripper opened between them (one log)."""
    from sensgrip.experiments.protocols import Session

    kwargs: dict[str, Any] = {"diameters": parse_diameters_mm("--diameters-mm", diameters_mm),
                              "dwell": _positive("--dwell-s", dwell_s), "hold": _positive("--hold-s", hold_s)}
    if closing_s is not None:
        kwargs["closing"] = _positive("--closing-s", closing_s)
    _execute(Session(**_rate(kwargs, rate_hz)), **common)


@twin.command()
@click.option("--duration-s", "duration_s", default=40.0, show_default=True, type=float, help="Chirp length [s].")
@click.option("--bias-a", "bias_a", default=0.1, show_default=True, type=float, help="Operating point [A].")
@click.option("--amplitude-a", "amplitude_a", default=0.015, show_default=True, type=float, help="Amplitude [A].")
@_common
def chirp(duration_s: float, bias_a: float, amplitude_a: float, rate_hz: float | None, **common: Any) -> None:
    """Frequency response of the bare stage (5.5.5): 2-25 Hz chirp, gripper decoupled."""
    from sensgrip.experiments.protocols import Chirp

    _execute(Chirp(**_rate({"duration": _positive("--duration-s", duration_s), "bias": bias_a,
                            "amplitude": amplitude_a}, rate_hz)), **common)


@twin.command()
@click.option("--voltage-v", "voltage_v", default=10.7, show_default=True, type=float, help="Step voltage [V].")
@click.option("--duration-s", "duration_s", default=2000.0, show_default=True, type=float,
              help="Time after the step [s] (thermal time constant 444 s).")
@_common
def step(voltage_v: float, duration_s: float, rate_hz: float | None, **common: Any) -> None:
    """Unloaded VCM under a voltage step in voltage mode (5.5.2): current peak and thermal settling."""
    from sensgrip.experiments.protocols import VoltageStep

    _execute(VoltageStep(**_rate({"voltage": voltage_v, "duration": _positive("--duration-s", duration_s)}, rate_hz)),
             **common)


@click.command()
@click.argument("log_path", metavar="LOG", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--input", "input_channel", default=None,
              help="Input channel (default: i_vcm_a, the measured current, else i_cmd_a, the commanded one, as "
                   "calibrate --frf reads it).")
@click.option("--output", "output_channel", default="x_act_m", show_default=True, help="Output channel.")
@CHANNELS
def frf(log_path: Path, as_json: bool, input_channel: str | None, output_channel: str, channel_map: Any) -> None:
    """Eigenfrequency and damping ratio of the stage from a chirp log (H1 FRF + second-order fit)."""
    from sensgrip.estimation.analyze import CURRENT_CHANNELS
    from sensgrip.estimation.frf import identify_stage

    use_channels(channel_map, log_path, needs=None)
    log = read_log(log_path)
    chosen = ""
    if input_channel is None:
        # the current calibrate --frf takes (calibration_file.dynamics_from_chirp): measured, else commanded
        require_channels(log, log_path, (CURRENT_CHANNELS,))
        input_channel = next(c for c in CURRENT_CHANNELS if c in log.measured_names)
        if input_channel != CURRENT_CHANNELS[0]:
            chosen = f" (the log has no {CURRENT_CHANNELS[0]}: its {input_channel} is the input)"
    elif input_channel not in log.channels and input_channel != "t_s":
        held = [c for c in CURRENT_CHANNELS if c in log.measured_names]
        other = f"; its current is {held[0]} (--input {held[0]})" if held else ""
        raise InputError(f"frf: --input {input_channel}: the log holds no such channel (it holds "
                         f"{', '.join(log.measured_names)}){other}")
    if log.metadata.get("rows") is not None:
        # an Experiment 1 log: one settled row per step, no time series to transform
        raise InputError(f"frf: {log_path} holds step averages (metadata 'rows'), not a chirp's samples; give a chirp "
                         "log of the stage (e.g. `sensgrip twin chirp`)")
    try:
        fit = identify_stage(log, input_channel, output_channel)
    except InputError as exc:
        # the band's and the clock's refusals say what is wrong with the FRF; a log that is no chirp is the
        # common cause
        raise InputError(f"{exc} (frf needs a chirp log sweeping through the stage's resonance, e.g. "
                         "`sensgrip twin chirp`)") from None
    if as_json:
        click.echo(json.dumps({**fit.to_dict(), "input_channel": input_channel, "output_channel": output_channel},
                              indent=2))
    else:
        click.echo(f"input           {input_channel} -> {output_channel}{chosen}\n"
                   f"eigenfrequency  {fit.eigenfrequency_hz:.4f} Hz\n"
                   f"damping ratio   {fit.damping_ratio:.5f}\n"
                   f"static gain     {fit.static_gain / MM:.5f} mm/A\n"
                   f"delay           {fit.delay * 1e3:.3f} +- {fit.delay_std * 1e3:.3f} ms (command to position)\n"
                   f"fit band        {fit.band[0]:.3f}-{fit.band[1]:.3f} Hz "
                   f"(rms relative residual {fit.rms_relative_residual:.3g})")


def _plot_log(log: Any, title: str = "") -> bytes:
    """Current, displacement and (ground-truth) actuator force against time, as PNG bytes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    panels: list[tuple[str, list[tuple[str, str, float]]]] = [
        ("current [A]", [("i_cmd_a", "commanded", 1.0), ("i_vcm_a", "measured", 1.0)]),
        ("displacement [mm]", [("x_act_m", "encoder", 1.0 / MM)]),
        ("true actuator force [N]", [("true_f_act_n", "true actuator force", 1.0)]),
        ("true contact force [N]", [("true_f_proximal_n", "proximal (right finger)", 1.0),
                                    ("true_f_distal_n", "distal (right finger)", 1.0)]),
    ]
    # keep the channels the log holds and that carry a signal (a decoupled run has no forces)
    panels = [(label, [c for c in chans if c[0] in log.channels and bool(log.channels[c[0]].any())])
              for label, chans in panels]
    panels = [p for p in panels if p[1]]
    if not panels:
        raise InputError("--plot: the log holds none of the channels the plot draws")
    fig = Figure(figsize=(8.0, 2.2 * len(panels) + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    marker = "o" if log.n_samples < 200 else None
    for ax, (label, chans) in zip(axes, panels):
        for name, legend, scale in chans:
            ax.plot(log.time, log.channels[name] * scale, label=legend, marker=marker, lw=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")  # one curve too: the legend says which channel it is
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return figure_png(fig, dpi=100)
