"""A hardware backend skeleton on an NI DAQ (``nidaqmx``): the :class:`~sensgrip.backends.base.Backend` protocol on a rig.

**Untested on hardware.**  The code path that talks to the DAQ (:meth:`NidaqBackend.execute`)
needs NI's NI-DAQmx driver (``libnidaqmx``), which the ``nidaqmx`` Python package only wraps;
the driver is not installable on the development machine or in CI, so not even NI-DAQmx's
simulated devices run here (``tests/backends/test_nidaq.py`` skips that test and says why).
What is tested without the driver: the channel configuration (:func:`load_nidaq_config`), the
conversion of a profile into the output voltages, and the assembly of the measured samples into
the lab's :class:`~sensgrip.io.Log` (:func:`log_from_samples`).

Channel configuration (a TOML file; voltages in V, SI elsewhere, each with the source of its
number in a comment of the file)::

    [device]
    name = "Dev1"                      # NI MAX device name
    confirm_setup = true               # execute() asks the operator to confirm the set-up

    [command]                          # amplifier command input (TA105 via the DAQ's AO)
    channel = "Dev1/ao0"
    min_v = -10.0
    max_v = 10.0

    [current]                          # the amplifier's current monitor (or a shunt amplifier)
    channel = "Dev1/ai0"
    terminal = "differential"          # rse | nrse | differential | pseudo_differential
    min_v = -10.0
    max_v = 10.0
    a_per_v = 0.150                    # 150 mA/V, App. B
    offset_a = 0.0

    [position]                         # LM13 quadrature encoder on a counter
    channel = "Dev1/ctr0"
    decoding = "x4"                    # x1 | x2 | x4
    m_per_count = 1.0e-6               # 1 um per count after decoding (LM13, thesis 5.5.2)

    [amplifier]                        # how a desired current becomes a command voltage
    current_a_per_v = 0.150            # App. B; sensgrip.devices.amplifier.AmplifierParams
    voltage_v_per_v = 1.0

Timing (``execute``): one analog-output task writes the profile's command voltages on the DAQ's
sample clock at ``profile.rate_hz`` (finite, ``n`` samples); the analog-input task (current) and
the counter task (position) take their sample clock from the output's (``/DEV/ao/SampleClock``)
and are started first, so sample k of every channel is the same clock edge; the first encoder
count is the zero of ``x_act_m`` (the stage rests at its guide's zero before a run, as in the
thesis).  The log has exactly the measured channels of :mod:`sensgrip.backends.base` and
``metadata["seed"] = None``; set-up fields the DAQ cannot change (``gripper_coupled``,
``disk_diameter``, ``hung_mass``, ``tilt``) go to the operator's ``confirm`` callback, and a refusal
is an error, never ignored.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sensgrip.commands import CommandProfile, ProgressCallback
from sensgrip.errors import InputError, MissingDependencyError
from sensgrip.io.log import Log
from sensgrip.validation import require_choice, require_number, require_positive

__all__ = ["NidaqBackend", "NidaqConfig", "command_voltages", "load_nidaq_config", "log_from_samples",
           "require_nidaqmx"]

TERMINALS = ("rse", "nrse", "differential", "pseudo_differential")
DECODINGS = ("x1", "x2", "x4")
#: what a set-up confirmation receives and must accept
SETUP_FIELDS = ("gripper_coupled", "disk_diameter", "hung_mass", "tilt")


def require_nidaqmx() -> Any:
    """The nidaqmx package, or :class:`MissingDependencyError` naming the extra (the driver is separate)."""
    try:
        import nidaqmx
    except ImportError as exc:
        raise MissingDependencyError("the NI DAQ backend needs nidaqmx: pip install 'sensgrip[hw]' "
                                     "(and NI's NI-DAQmx driver)") from exc
    return nidaqmx


@dataclass(frozen=True, slots=True)
class NidaqConfig:
    """Validated channel configuration (module notes; voltages [V], ``a_per_v`` [A/V], ``m_per_count`` [m])."""

    device: str
    command_channel: str
    command_range: tuple[float, float]
    current_channel: str
    current_terminal: str
    current_range: tuple[float, float]
    current_a_per_v: float
    current_offset_a: float
    position_channel: str
    position_decoding: str
    m_per_count: float
    amp_current_a_per_v: float
    amp_voltage_v_per_v: float
    confirm_setup: bool = True
    source: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data (for ``describe`` and log metadata)."""
        return {name: (list(v) if isinstance(v, tuple) else v)
                for name in self.__slots__ for v in [getattr(self, name)]}


def _section(raw: Mapping[str, Any], name: str, where: str) -> Mapping[str, Any]:
    sec = raw.get(name)
    if not isinstance(sec, Mapping):
        raise InputError(f"{where}: missing table [{name}]")
    return sec


def _str(sec: Mapping[str, Any], key: str, where: str) -> str:
    v = sec.get(key)
    if not isinstance(v, str) or not v:
        raise InputError(f"{where}: {key} must be a non-empty string, got {v!r}")
    return v


def _range(sec: Mapping[str, Any], where: str) -> tuple[float, float]:
    lo = require_number(where, "min_v", sec.get("min_v"), "V")
    hi = require_number(where, "max_v", sec.get("max_v"), "V", low=lo, low_inclusive=False, why="max_v > min_v")
    return lo, hi


def parse_nidaq_config(raw: Mapping[str, Any], source: str = "<config>") -> NidaqConfig:
    """A :class:`NidaqConfig` from the parsed TOML tables (module notes); errors name the file, table and key."""
    known = {"device", "command", "current", "position", "amplifier"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise InputError(f"{source}: unknown table(s) {unknown} (known: {sorted(known)})")
    dev = _section(raw, "device", source)
    cmd = _section(raw, "command", source)
    cur = _section(raw, "current", source)
    pos = _section(raw, "position", source)
    amp = raw.get("amplifier", {})
    if not isinstance(amp, Mapping):
        raise InputError(f"{source}: [amplifier] must be a table, got {amp!r}")
    confirm = dev.get("confirm_setup", True)
    if not isinstance(confirm, bool):
        raise InputError(f"{source} [device]: confirm_setup must be true or false, got {confirm!r}")
    where = f"{source} [current]"
    return NidaqConfig(
        device=_str(dev, "name", f"{source} [device]"),
        command_channel=_str(cmd, "channel", f"{source} [command]"),
        command_range=_range(cmd, f"{source} [command]"),
        current_channel=_str(cur, "channel", where),
        current_terminal=require_choice(where, "terminal", cur.get("terminal", "differential"), TERMINALS),
        current_range=_range(cur, where),
        current_a_per_v=require_positive(where, "a_per_v", cur.get("a_per_v"), "A/V"),
        current_offset_a=require_number(where, "offset_a", cur.get("offset_a", 0.0), "A"),
        position_channel=_str(pos, "channel", f"{source} [position]"),
        position_decoding=require_choice(f"{source} [position]", "decoding", pos.get("decoding", "x4"), DECODINGS),
        m_per_count=require_positive(f"{source} [position]", "m_per_count", pos.get("m_per_count"), "m"),
        amp_current_a_per_v=require_positive(f"{source} [amplifier]", "current_a_per_v",
                                             amp.get("current_a_per_v", 0.150), "A/V"),
        amp_voltage_v_per_v=require_positive(f"{source} [amplifier]", "voltage_v_per_v",
                                             amp.get("voltage_v_per_v", 1.0), "V/V"),
        confirm_setup=confirm,
        source=source,
    )


def load_nidaq_config(path: str | Path) -> NidaqConfig:
    """Read and validate a channel configuration file (module notes)."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{p}: cannot read the DAQ configuration: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from None
    return parse_nidaq_config(raw, str(p))


def command_voltages(profile: CommandProfile, config: NidaqConfig) -> np.ndarray:
    """The AO voltages for ``profile`` [V]: a desired current over the nominal gain (as the rig does).

    Raises
    ------
    InputError
        A voltage outside the configured output range (named with its sample).
    """
    gain = config.amp_current_a_per_v if profile.mode == "current" else config.amp_voltage_v_per_v
    v = np.asarray(profile.command, dtype=float) / gain
    lo, hi = config.command_range
    bad = np.flatnonzero((v < lo) | (v > hi))
    if bad.size:
        k = int(bad[0])
        raise InputError(f"NidaqBackend: command sample {k} needs {v[k]:.4g} V, outside the output range "
                         f"[{lo:g}, {hi:g}] V of {config.command_channel}")
    return v


def log_from_samples(profile: CommandProfile, config: NidaqConfig, v_cmd: np.ndarray, v_current: np.ndarray,
                     position: np.ndarray, describe: Mapping[str, Any]) -> Log:
    """The lab's log from the raw samples: ``t_s, i_cmd_a, v_cmd_v, i_vcm_a, x_act_m, load_mass_kg``.

    Parameters
    ----------
    v_cmd : array
        Command voltages written [V].
    v_current : array
        Current-monitor voltages read [V].
    position : array
        Encoder positions read (the linear-encoder channel scales counts to metres) [m]; the
        first is the zero of ``x_act_m``.
    """
    n = profile.command.size
    for name, arr in (("v_cmd", v_cmd), ("v_current", v_current), ("position", position)):
        if np.shape(arr) != (n,):
            raise InputError(f"NidaqBackend: {name} has shape {np.shape(arr)}, expected ({n},) like the profile")
    position = np.asarray(position, dtype=float)
    channels = {
        "i_cmd_a": np.asarray(profile.command, dtype=float) if profile.mode == "current"
        else np.asarray(v_cmd, dtype=float) * config.amp_current_a_per_v,
        "v_cmd_v": np.asarray(v_cmd, dtype=float),
        "i_vcm_a": np.asarray(v_current, dtype=float) * config.current_a_per_v + config.current_offset_a,
        "x_act_m": position - position[0],
        "load_mass_kg": np.full(n, profile.hung_mass),
    }
    t = profile.t0 + np.arange(n) / profile.rate_hz
    return Log(t, channels, {}, {"seed": None, "backend": dict(describe), "protocol": dict(profile.description)})


class NidaqBackend:
    """Run command profiles on a rig through an NI DAQ (module notes; untested on hardware).

    Parameters
    ----------
    config : NidaqConfig or str or Path
        The channel configuration or its file.
    confirm : callable or None
        ``confirm(setup) -> bool`` with the profile's :data:`SETUP_FIELDS`: the operator says the
        rig is set up so.  Required when ``config.confirm_setup``.
    """

    def __init__(self, config: NidaqConfig | str | Path,
                 confirm: Callable[[dict[str, Any]], bool] | None = None) -> None:
        self.config = config if isinstance(config, NidaqConfig) else load_nidaq_config(config)
        if self.config.confirm_setup and not callable(confirm):
            raise InputError("NidaqBackend: confirm must be a callable that asks the operator to confirm the set-up "
                             "(or set confirm_setup = false in [device])")
        self.confirm = confirm

    def describe(self) -> dict[str, Any]:
        """The rig's identification as plain JSON."""
        return {"backend": "nidaq", **self.config.to_dict()}

    def _check_setup(self, profile: CommandProfile) -> None:
        setup = {name: getattr(profile, name) for name in SETUP_FIELDS}
        if self.confirm is not None and not self.confirm(setup):
            raise InputError(f"NidaqBackend: the operator did not confirm the set-up {setup}")

    def execute(self, profile: CommandProfile, *, seed: int | None = None,
                progress: ProgressCallback | None = None) -> Log:
        """Stream ``profile`` to the amplifier and read current and position on the same clock (module notes)."""
        if not isinstance(profile, CommandProfile):
            raise InputError(f"NidaqBackend.execute: profile must be a CommandProfile, got {type(profile).__name__}")
        cfg = self.config
        v_cmd = command_voltages(profile, cfg)  # refuse a bad profile and an unconfirmed set-up before the DAQ
        self._check_setup(profile)
        nidaqmx = require_nidaqmx()
        from nidaqmx.constants import AcquisitionType, EncoderType, LengthUnits, TerminalConfiguration

        n = v_cmd.size
        clock = f"/{cfg.device}/ao/SampleClock"
        terminal = {"rse": TerminalConfiguration.RSE, "nrse": TerminalConfiguration.NRSE,
                    "differential": TerminalConfiguration.DIFF,
                    "pseudo_differential": TerminalConfiguration.PSEUDO_DIFF}[cfg.current_terminal]
        decoding = {"x1": EncoderType.X_1, "x2": EncoderType.X_2, "x4": EncoderType.X_4}[cfg.position_decoding]
        with nidaqmx.Task() as ao, nidaqmx.Task() as ai, nidaqmx.Task() as ci:
            ao.ao_channels.add_ao_voltage_chan(cfg.command_channel, min_val=cfg.command_range[0],
                                               max_val=cfg.command_range[1])
            ao.timing.cfg_samp_clk_timing(profile.rate_hz, sample_mode=AcquisitionType.FINITE, samps_per_chan=n)
            ai.ai_channels.add_ai_voltage_chan(cfg.current_channel, terminal_config=terminal,
                                               min_val=cfg.current_range[0], max_val=cfg.current_range[1])
            ai.timing.cfg_samp_clk_timing(profile.rate_hz, source=clock, sample_mode=AcquisitionType.FINITE,
                                          samps_per_chan=n)
            # NI's distance per pulse is per encoder cycle: x4 decoding counts 4 edges per cycle
            per_cycle = cfg.m_per_count * {"x1": 1, "x2": 2, "x4": 4}[cfg.position_decoding]
            ci.ci_channels.add_ci_lin_encoder_chan(cfg.position_channel, decoding_type=decoding,
                                                   units=LengthUnits.METERS, dist_per_pulse=per_cycle)
            ci.timing.cfg_samp_clk_timing(profile.rate_hz, source=clock, sample_mode=AcquisitionType.FINITE,
                                          samps_per_chan=n)
            ao.write(v_cmd.tolist(), auto_start=False)
            ai.start()
            ci.start()
            ao.start()  # its clock drives all three
            timeout = n / profile.rate_hz + 10.0
            v_current = np.asarray(ai.read(number_of_samples_per_channel=n, timeout=timeout), dtype=float)
            position = np.asarray(ci.read(number_of_samples_per_channel=n, timeout=timeout), dtype=float)
            ao.wait_until_done(timeout=timeout)
        if progress is not None:
            progress(n)
        return log_from_samples(profile, cfg, v_cmd, v_current, position, self.describe())
