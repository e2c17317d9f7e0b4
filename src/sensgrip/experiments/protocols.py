"""The thesis's experiments as data: frozen, self-validating protocols and the profiles they imply.

A protocol holds only what the experimenter chooses (currents, weights, disk, durations, rates);
:meth:`profiles` turns it into the :class:`~sensgrip.commands.CommandProfile` s a backend
executes, and :func:`sensgrip.experiments.runner.run` assembles the result.  Defaults cite the
thesis.

* :class:`Calibration` - Experiment 1 (paper II.G1, thesis 5.5.5): stage vertical, gripper
  decoupled, weights hung on the stage, current stepped through Table 8's values; the result is
  one settled row per (weight, current).
* :class:`Grasp` - Experiment 2 (II.G2): disk fixed in the gripper, current
  ``0.5 + 0.9 sin(0.3 t)`` A for at least one period (20.94 s).
* :class:`Repeatability` - Experiment 2 on the 94 mm disk repeated 14 times (II.G, III.A).
* :class:`Chirp` - frequency response of the bare stage (5.5.5, Fig. 22): a small linear chirp
  about an operating point, gripper decoupled.
* :class:`Session` - not the thesis's: a robot's session, one grasp of each disk in turn with the
  gripper opened between them (the log ``sensgrip analyze --per-grasp`` reads).
* :class:`VoltageStep` - the unloaded VCM under a 10.7 V step in voltage mode (5.5.2, Figs. 7-8),
  long enough to see the coil's thermal settling (R_T C_T = 444 s).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from sensgrip.commands import CommandProfile
from sensgrip.errors import InputError
from sensgrip.units import GRAM, MM
from sensgrip.validation import require_integer, require_number

__all__ = [
    "PROTOCOLS",
    "TABLE_8_CURRENTS",
    "Calibration",
    "Chirp",
    "Grasp",
    "Protocol",
    "Repeatability",
    "Session",
    "VoltageStep",
]

#: current steps of Table 8 (5.5.5) [A]
TABLE_8_CURRENTS = (0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4)


def _samples(duration: float, rate_hz: float) -> int:
    """Number of samples covering at least ``duration`` at ``rate_hz`` (first at t = 0)."""
    return math.ceil(duration * rate_hz - 1e-9) + 1


def _as_dict(protocol: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"name": protocol.name}
    for f in dataclasses.fields(protocol):
        value = getattr(protocol, f.name)
        if dataclasses.is_dataclass(value):
            value = _as_dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.metadata.get("key", f.name)] = value
    return out


def _unit(key: str) -> dict[str, str]:
    """Field metadata: the key the field has in the JSON description (with its unit suffix)."""
    return {"key": key}


@dataclass(frozen=True, slots=True)
class Calibration:
    """Experiment 1: calibration of the actuator-force estimate (II.G1, 5.5.5).

    The stage stands vertical (+X upwards), the gripper is decoupled, and each weight is hung on
    the stage in turn; the current is stepped through ``currents`` and held ``dwell`` at each
    step.  The result (:func:`~sensgrip.experiments.runner.run`) has one settled row per weight
    and current: the mean of the last ``average`` seconds of each dwell, time-stamped at the end
    of the dwell (one row per step is what the thesis logged, Table 8, and what the
    least-squares fit of eq 20 needs).

    Parameters
    ----------
    currents : tuple of float
        Current steps [A] (Table 8).
    masses : tuple of float
        Hung weights [kg]: 0, 50, 100 g (II.G1); 5.5.5 also used 200 and 500 g.
    dwell : float
        Time at each current step [s]: the bare stage's ringing decays as exp(-zeta w t) with
        1 / (zeta w) = 0.56 s (zeta = 0.03, 9.5 Hz), 0.9 s with 100 g hung.
    average : float
        Final part of each dwell averaged into the settled row [s].
    rate_hz : float
        Command and sampling rate [Hz].
    """

    name: ClassVar[str] = "calibration"
    currents: tuple[float, ...] = field(default=TABLE_8_CURRENTS, metadata=_unit("currents_a"))
    masses: tuple[float, ...] = field(default=(0.0, 50.0 * GRAM, 100.0 * GRAM), metadata=_unit("masses_kg"))
    dwell: float = field(default=6.0, metadata=_unit("dwell_s"))
    average: float = field(default=1.0, metadata=_unit("average_s"))
    rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        owner = "Calibration"
        for name in ("currents", "masses"):
            values = getattr(self, name)
            if not isinstance(values, tuple) or not values:
                raise InputError(f"{owner}: {name} must be a non-empty tuple, got {values!r}")
        for k, c in enumerate(self.currents):
            require_number(owner, f"currents[{k}]", c, "A", low=-1.45, high=1.45)
        for k, m in enumerate(self.masses):
            require_number(owner, f"masses[{k}]", m, "kg", low=0.0, high=1.0)
        if len(set(self.masses)) != len(self.masses):
            raise InputError(f"{owner}: masses must be distinct, got {self.masses!r}")
        require_number(owner, "rate_hz", self.rate_hz, "Hz", low=0.0, low_inclusive=False)
        require_number(owner, "dwell", self.dwell, "s", low=0.0, low_inclusive=False)
        require_number(owner, "average", self.average, "s", low=0.0, high=self.dwell, low_inclusive=False)
        if self.average * self.rate_hz < 1.0:
            raise InputError(f"{owner}: average = {self.average!r} s holds no sample at {self.rate_hz!r} Hz")

    @property
    def samples_per_step(self) -> int:
        """Samples per current step."""
        return max(round(self.dwell * self.rate_hz), 2)

    @property
    def samples_averaged(self) -> int:
        """Samples averaged into each settled row."""
        return max(round(self.average * self.rate_hz), 1)

    def profiles(self) -> tuple[CommandProfile, ...]:
        """One profile per weight; segments follow each other in time."""
        n_step = self.samples_per_step
        command = np.repeat(np.asarray(self.currents, dtype=float), n_step)
        span = command.size / self.rate_hz
        desc = self.to_dict()
        return tuple(
            CommandProfile(self.name, "current", self.rate_hz, command, gripper_coupled=False, hung_mass=m,
                           tilt=0.5 * math.pi, t0=k * span, description=desc)
            for k, m in enumerate(self.masses)
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


@dataclass(frozen=True, slots=True)
class Grasp:
    """Experiment 2: grasp of a fixed disk under a sine current (II.G2).

    Parameters
    ----------
    diameter : float
        Disk diameter [m] (90-94 mm in the thesis).
    bias, amplitude : float
        Current ``bias + amplitude sin(w t)`` [A] (0.5 and 0.9 A, II.G2).
    angular_frequency : float
        w [rad/s] (0.3 rad/s, II.G2).
    periods : float
        Number of periods, >= 1 ("logged for at least 1 period").
    rate_hz : float
        Command and sampling rate [Hz].
    """

    name: ClassVar[str] = "grasp"
    diameter: float = field(default=92.0 * MM, metadata=_unit("diameter_m"))
    bias: float = field(default=0.5, metadata=_unit("bias_a"))
    amplitude: float = field(default=0.9, metadata=_unit("amplitude_a"))
    angular_frequency: float = field(default=0.3, metadata=_unit("angular_frequency_rad_per_s"))
    periods: float = 1.0
    rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        owner = "Grasp"
        require_number(owner, "diameter", self.diameter, "m", low=0.0, high=0.5, low_inclusive=False)
        require_number(owner, "bias", self.bias, "A", low=-1.45, high=1.45)
        require_number(owner, "amplitude", self.amplitude, "A", low=0.0, high=1.45)
        require_number(owner, "angular_frequency", self.angular_frequency, "rad/s", low=0.0, low_inclusive=False)
        require_number(owner, "periods", self.periods, "-", low=0.0, low_inclusive=False)
        require_number(owner, "rate_hz", self.rate_hz, "Hz", low=0.0, low_inclusive=False)

    @property
    def period(self) -> float:
        """One period ``2 pi / w`` [s] (20.94 s)."""
        return 2.0 * math.pi / self.angular_frequency

    @property
    def duration(self) -> float:
        """Logged duration [s]."""
        return self.periods * self.period

    def command(self) -> np.ndarray:
        """Desired current per sample [A]."""
        t = np.arange(_samples(self.duration, self.rate_hz)) / self.rate_hz
        return self.bias + self.amplitude * np.sin(self.angular_frequency * t)

    def profile(self, t0: float = 0.0, repetition: int = 0, description: dict[str, Any] | None = None) -> CommandProfile:
        """The profile of one run."""
        return CommandProfile(self.name, "current", self.rate_hz, self.command(), gripper_coupled=True,
                              disk_diameter=self.diameter, t0=t0, repetition=repetition,
                              description=self.to_dict() if description is None else description)

    def profiles(self) -> tuple[CommandProfile, ...]:
        """A single profile."""
        return (self.profile(),)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


@dataclass(frozen=True, slots=True)
class Repeatability:
    """Experiment 2 repeated on one disk (II.G: 14 times on 94 mm; III.A).

    Each repetition starts cold from rest (the rig paused between runs) and draws its own
    encoder offset and noise; the disk and the amplifier are the same hardware in every run.
    The result is one concatenated Log: repetition r occupies ``[r T, (r + 1) T)`` with
    ``T = grasp.duration + pause`` and ``metadata["runs"]`` lists each run's start time;
    :func:`~sensgrip.experiments.runner.split_runs` cuts it back into one Log per run.

    Parameters
    ----------
    grasp : Grasp
        The repeated experiment (94 mm disk by default).
    repetitions : int
        Number of runs (14, II.G).
    pause : float
        Gap between runs on the time axis [s].
    """

    name: ClassVar[str] = "repeatability"
    grasp: Grasp = field(default_factory=lambda: Grasp(diameter=94.0 * MM))
    repetitions: int = 14
    pause: float = field(default=1.0, metadata=_unit("pause_s"))

    def __post_init__(self) -> None:
        owner = "Repeatability"
        if not isinstance(self.grasp, Grasp):
            raise InputError(f"{owner}: grasp must be a Grasp protocol, got {self.grasp!r}")
        require_integer(owner, "repetitions", self.repetitions, low=1, high=1000)
        require_number(owner, "pause", self.pause, "s", low=0.0, low_inclusive=False)

    @property
    def run_span(self) -> float:
        """Time from one run's start to the next [s]."""
        return self.grasp.profile().duration + self.pause

    def profiles(self) -> tuple[CommandProfile, ...]:
        """One profile per repetition."""
        desc = self.to_dict()
        return tuple(self.grasp.profile(t0=r * self.run_span, repetition=r, description=desc)
                     for r in range(self.repetitions))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


@dataclass(frozen=True, slots=True)
class Chirp:
    """Frequency response of the bare stage (5.5.5, Fig. 22): linear chirp about an operating point.

    The default operating point 0.1 A (0.67 V command, above the amplifier's low-gain region
    below 0.5 V, App. B) holds the stage 0.8 mm from its rest, near mid-stroke; the 15 mA
    amplitude moves it +-24 um off resonance and about +-2 mm at the 9.5 Hz resonance (Q = 17).

    Parameters
    ----------
    bias, amplitude : float
        Current ``bias + amplitude chirp(t)`` [A].
    f_start, f_stop : float
        Chirp frequency range [Hz], around the 9.5 Hz eigenfrequency.
    duration : float
        Chirp length [s].
    rate_hz : float
        Command and sampling rate [Hz].
    """

    name: ClassVar[str] = "chirp"
    bias: float = field(default=0.1, metadata=_unit("bias_a"))
    amplitude: float = field(default=0.015, metadata=_unit("amplitude_a"))
    f_start: float = field(default=2.0, metadata=_unit("f_start_hz"))
    f_stop: float = field(default=25.0, metadata=_unit("f_stop_hz"))
    duration: float = field(default=40.0, metadata=_unit("duration_s"))
    rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        owner = "Chirp"
        require_number(owner, "bias", self.bias, "A", low=-1.45, high=1.45)
        require_number(owner, "amplitude", self.amplitude, "A", low=0.0, high=1.45, low_inclusive=False)
        require_number(owner, "rate_hz", self.rate_hz, "Hz", low=0.0, low_inclusive=False)
        require_number(owner, "f_start", self.f_start, "Hz", low=0.0, low_inclusive=False)
        require_number(owner, "f_stop", self.f_stop, "Hz", low=self.f_start, high=0.5 * self.rate_hz,
                       low_inclusive=False)
        require_number(owner, "duration", self.duration, "s", low=0.0, low_inclusive=False)

    def command(self) -> np.ndarray:
        """Desired current per sample [A]."""
        from scipy.signal import (
            chirp as _chirp,  # imported here: scipy.signal is slow to import
        )

        t = np.arange(_samples(self.duration, self.rate_hz)) / self.rate_hz
        return self.bias + self.amplitude * _chirp(t, self.f_start, self.duration, self.f_stop, method="linear",
                                                   phi=-90.0)

    def profiles(self) -> tuple[CommandProfile, ...]:
        """A single profile (gripper decoupled, stage horizontal)."""
        return (CommandProfile(self.name, "current", self.rate_hz, self.command(), gripper_coupled=False,
                               description=self.to_dict()),)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


@dataclass(frozen=True, slots=True)
class VoltageStep:
    """The unloaded VCM under a voltage step in voltage mode (5.5.2, Figs. 7-8).

    The current peaks near ``E / R0 = 1.047 A`` (10.7 V / 10.22 ohm) once the stage has stopped
    moving and then falls as the coil heats, towards ``E / (R0 (1 + alpha dT))`` with the
    steady rise of eqs 6-7 (about 135 K, 0.68 A); the thermal time constant is 444 s, so the
    default 2000 s run shows 99 % of the settling.  The default 10 Hz log rate keeps the run at
    20,000 samples; the twin substeps the mechanics internally.

    Parameters
    ----------
    voltage : float
        Terminal voltage E after the step [V] (10.7 V, 5.5.2).
    duration : float
        Time after the step [s].
    pre : float
        Time at 0 V before the step [s].
    rate_hz : float
        Command and sampling rate [Hz].
    """

    name: ClassVar[str] = "step"
    voltage: float = field(default=10.7, metadata=_unit("voltage_v"))
    duration: float = field(default=2000.0, metadata=_unit("duration_s"))
    pre: float = field(default=1.0, metadata=_unit("pre_s"))
    rate_hz: float = 10.0

    def __post_init__(self) -> None:
        owner = "VoltageStep"
        require_number(owner, "voltage", self.voltage, "V", low=-40.88, high=40.88, low_inclusive=False)
        require_number(owner, "duration", self.duration, "s", low=0.0, low_inclusive=False)
        require_number(owner, "pre", self.pre, "s", low=0.0)
        require_number(owner, "rate_hz", self.rate_hz, "Hz", low=0.0, low_inclusive=False)

    def command(self) -> np.ndarray:
        """Terminal voltage per sample [V]."""
        n_pre = max(round(self.pre * self.rate_hz), 1)
        n = _samples(self.duration, self.rate_hz)
        return np.concatenate([np.zeros(n_pre), np.full(n, float(self.voltage))])

    def profiles(self) -> tuple[CommandProfile, ...]:
        """A single profile (voltage mode, gripper decoupled, stage horizontal)."""
        n_pre = max(round(self.pre * self.rate_hz), 1)
        return (CommandProfile(self.name, "voltage", self.rate_hz, self.command(), gripper_coupled=False,
                               t0=-n_pre / self.rate_hz, description=self.to_dict()),)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


@dataclass(frozen=True, slots=True)
class Session:
    """A robot's session: one grasp of each disk in turn, the gripper opened between them.

    Not one of the thesis's experiments: the log a gripper on a robot writes while it picks
    object after object (``sensgrip analyze --per-grasp``).  Each grasp starts at the open
    current, holds ``dwell`` there (the arm moving to the object), closes on a half-cosine to
    the closing current in ``closing`` (Experiment 2's half period by default, so the closing
    speed is the thesis's), holds ``hold`` (the object lifted) and opens the same way.  The
    grasps follow each other on one uniform clock with no gap (the rig logs while the arm
    moves).  Each grasp is a run of its own on the twin: it starts from rest with a cold coil and
    rested hinges, the disk placed anew; the hinges' creep of the grasp before is not carried
    over, so the true X steps by ~24 um in the open wait where one run meets the next (a rig's
    hinges would recover over seconds instead).

    Parameters
    ----------
    diameters : tuple of float
        Disk of each grasp, in order [m].
    open_current, close_current : float
        Currents of the open and the closed gripper [A] (Experiment 2's extremes, 0.5 -+ 0.9 A).
    closing : float
        Time of each closing and each opening [s] (pi / 0.3 rad/s, II.G2).
    dwell, hold : float
        Time open before each grasp and closed within it [s].
    rate_hz : float
        Command and sampling rate [Hz].
    """

    name: ClassVar[str] = "session"
    diameters: tuple[float, ...] = field(default=(88.0 * MM, 92.0 * MM, 94.0 * MM), metadata=_unit("diameters_m"))
    open_current: float = field(default=-0.4, metadata=_unit("open_current_a"))
    close_current: float = field(default=1.4, metadata=_unit("close_current_a"))
    closing: float = field(default=math.pi / 0.3, metadata=_unit("closing_s"))
    dwell: float = field(default=2.0, metadata=_unit("dwell_s"))
    hold: float = field(default=2.0, metadata=_unit("hold_s"))
    rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        owner = "Session"
        if not isinstance(self.diameters, tuple) or not self.diameters:
            raise InputError(f"{owner}: diameters must be a non-empty tuple, got {self.diameters!r}")
        for k, d in enumerate(self.diameters):
            require_number(owner, f"diameters[{k}]", d, "m", low=0.0, high=0.5, low_inclusive=False)
        require_number(owner, "open_current", self.open_current, "A", low=-1.45, high=1.45)
        require_number(owner, "close_current", self.close_current, "A", low=-1.45, high=1.45)
        if not self.close_current > self.open_current:
            raise InputError(f"{owner}: close_current ({self.close_current!r} A) must exceed open_current "
                             f"({self.open_current!r} A): +X closes the gripper")
        for name in ("closing", "dwell", "hold", "rate_hz"):
            require_number(owner, name, getattr(self, name), "Hz" if name == "rate_hz" else "s", low=0.0,
                           low_inclusive=False)

    @property
    def grasp_duration(self) -> float:
        """Time from one grasp's start to the next [s]."""
        return _samples(self.dwell + 2.0 * self.closing + self.hold, self.rate_hz) / self.rate_hz

    def command(self) -> np.ndarray:
        """Desired current per sample of one grasp [A] (every grasp is commanded alike)."""
        n = _samples(self.dwell + 2.0 * self.closing + self.hold, self.rate_hz)
        t = np.arange(n) / self.rate_hz
        # phase through the grasp: 0 open, 1 closed; half-cosines between (no step in the current)
        u = np.clip((t - self.dwell) / self.closing, 0.0, 1.0) - np.clip(
            (t - self.dwell - self.closing - self.hold) / self.closing, 0.0, 1.0)
        return self.open_current + (self.close_current - self.open_current) * 0.5 * (1.0 - np.cos(math.pi * u))

    def profiles(self) -> tuple[CommandProfile, ...]:
        """One profile per grasp, each starting where the one before ended."""
        desc = self.to_dict()
        command = self.command()
        span = self.grasp_duration
        return tuple(CommandProfile(self.name, "current", self.rate_hz, command, gripper_coupled=True,
                                    disk_diameter=d, t0=k * span, repetition=k, description=desc)
                     for k, d in enumerate(self.diameters))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (unit-suffixed keys)."""
        return _as_dict(self)


#: any protocol
Protocol = Calibration | Grasp | Repeatability | Chirp | VoltageStep | Session

#: protocol name (as on the command line) -> class
PROTOCOLS: dict[str, type] = {cls.name: cls for cls in (Calibration, Grasp, Repeatability, Chirp, VoltageStep,
                                                         Session)}
