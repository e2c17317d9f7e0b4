"""What a target commands: the :class:`CommandProfile` type shared by experiments, twin and backends.

An experiment (:mod:`sensgrip.experiments`) turns into one or more :class:`CommandProfile` s:
plain data saying what the real-time target commands at every sample (a desired coil current in
current mode, an amplifier command voltage in voltage mode), at which rate, and how the rig is set
up (gripper coupled or not, which disk, stage tilt, hung weight).  A backend
(:mod:`sensgrip.backends`) executes a profile and returns a log; the digital twin
(:mod:`sensgrip.twin`) simulates one.  The type sits below both so that neither imports the
other (the layering: README, "Repository"); :mod:`sensgrip.backends.base` re-exports it with the
:class:`~sensgrip.backends.base.Backend` protocol.

Sample k holds the state at ``t_k = t0 + k / rate_hz`` and the command the target applies from
``t_k`` to ``t_{k+1}`` (zero-order hold, as a real-time loop does).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from sensgrip.errors import InputError
from sensgrip.metadata import normalise_metadata
from sensgrip.validation import (
    as_signal,
    readonly,
    require_bool,
    require_choice,
    require_finite,
    require_integer,
    require_non_negative,
    require_number,
    require_positive,
)

__all__ = ["MAX_DISK_DIAMETER", "MODES", "CommandProfile", "ProgressCallback"]

#: amplifier modes and the unit of ``CommandProfile.command`` in each
MODES: Mapping[str, str] = MappingProxyType({"current": "A", "voltage": "V"})

#: called by a backend with the number of samples it has just completed
ProgressCallback = Callable[[int], None]

#: largest disk diameter a profile accepts [m]: a plausibility bound that catches millimetres
#: passed as metres (the nylon gripper grasps disks of about 80-97 mm: mechanics.sweep.graspable_diameters)
MAX_DISK_DIAMETER = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class CommandProfile:
    """What to command, at which rate, with which set-up (data only; see the module notes).

    Parameters
    ----------
    name : str
        Name of the experiment that made the profile (for metadata).
    mode : str
        Amplifier mode, a key of :data:`MODES`: ``"current"`` or ``"voltage"``.
    rate_hz : float
        Command update and logging rate [Hz].
    command : numpy.ndarray
        Command per sample, zero-order hold, shape (n,), n >= 2: desired coil current [A] in
        current mode, desired terminal voltage [V] in voltage mode.  The target converts it to
        the amplifier's input voltage with the drive's nominal gain (150 mA/V, App. B; the
        voltage gain in voltage mode), as the rig does.
    gripper_coupled : bool
        Whether the wire couples the gripper slider to the stage.
    disk_diameter : float or None
        Nominal diameter of the disk fixed in the gripper [m]; None for no object.
    hung_mass : float
        Weight hung on the stage (Experiment 1) [kg].
    tilt : float
        Angle by which +X points upwards from horizontal [rad] (pi/2: Experiment 1, vertical).
    t0 : float
        Time of the first sample [s].
    repetition : int
        Index of this run within a repeated experiment (selects the per-run random streams).
    description : Mapping
        The experiment as plain JSON data (stored as ``metadata["protocol"]``).

    Notes
    -----
    The initial state is the static equilibrium under ``command[0]`` with a cold coil, so a
    profile starts with the samples of the state before the experiment (e.g. 0 V before a step).
    """

    name: str
    mode: str
    rate_hz: float
    command: np.ndarray
    gripper_coupled: bool = False
    disk_diameter: float | None = None
    hung_mass: float = 0.0
    tilt: float = 0.0
    t0: float = 0.0
    repetition: int = 0
    description: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = "CommandProfile"
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"{owner}: name must be a non-empty string, got {self.name!r}")
        require_choice(owner, "mode", self.mode, MODES)
        require_positive(owner, "rate_hz", self.rate_hz, "Hz")
        command = as_signal(owner, "command", self.command, MODES[self.mode], min_samples=2)
        object.__setattr__(self, "command", readonly(command))  # a copy: the caller's array may change
        require_bool(owner, "gripper_coupled", self.gripper_coupled)
        if self.disk_diameter is not None:
            require_number(owner, "disk_diameter", self.disk_diameter, "m", low=0.0, low_inclusive=False,
                           high=MAX_DISK_DIAMETER, why="a diameter in metres, or None for no object")
            if not self.gripper_coupled:
                raise InputError(f"{owner}: a disk needs the gripper coupled (gripper_coupled=True)")
        require_non_negative(owner, "hung_mass", self.hung_mass, "kg")
        require_number(owner, "tilt", self.tilt, "rad", low=-math.pi, high=math.pi)
        require_finite(owner, "t0", self.t0, "s")
        require_integer(owner, "repetition", self.repetition, low=0)
        object.__setattr__(self, "description", MappingProxyType(normalise_metadata(dict(self.description))))

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.command.size)

    @property
    def unit(self) -> str:
        """Unit of :attr:`command` (``"A"`` or ``"V"``)."""
        return MODES[self.mode]

    @property
    def time(self) -> np.ndarray:
        """Sample times ``t0 + k / rate_hz`` [s]."""
        return self.t0 + np.arange(self.n_samples) / self.rate_hz

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return (self.n_samples - 1) / self.rate_hz
