"""The twin one sample at a time: a closed loop (controller -> command -> twin -> sensors) at the sample rate.

:func:`sensgrip.twin.simulate.simulate` runs a whole command profile open loop.  A controller
decides each command from the readings so far, so :class:`StepTwin` advances the same plant one
sample per :meth:`StepTwin.step`:

* the plant is the loop of :mod:`sensgrip.twin.integrate`, driven through its per-sample
  generator :func:`~sensgrip.twin.integrate.sample_stepper` - the batch run calls the same one,
  so a command sequence sent here gives the states :func:`~sensgrip.twin.integrate.integrate`
  records, bit for bit (tests/online/test_stepper.py);
* the set-up (amplifier scatter, disk and its shape error, fingers, load table, initial static
  equilibrium, substep) is that of :func:`~sensgrip.twin.simulate.simulate` for a horizontal
  grasp in current mode, from the same seeded streams, so the disk of seed s is the disk of
  ``sensgrip twin grasp --seed s``;
* the sensors are read per sample through the same device functions
  (:func:`~sensgrip.devices.encoder.measure_position`, the current sensor's ``measure``) with
  the same per-run streams; per-sample draws are not promised to equal the batch run's
  vectorised draws, so readings (not states) may differ from a batch log.

Timing (zero-order hold, as in the batch run): :meth:`StepTwin.step` with the command ``u_k``
returns the readings of sample k - the state at ``t_k`` and, for a 'perfect source', ``u_k``
itself as the current reading - and then integrates over ``[t_k, t_k+1)``.  A controller that
computes ``u_k`` from the samples up to k-1 therefore has the one-sample delay of a real
read-compute-write loop.

**An object that gives way** (:meth:`StepTwin.give_way`): the twin's disk is fixed to the ground,
so a held object never moves by itself.  A slip - the object sliding in the fingers, or yielding
under them - is, for the gripper, a change of the object it closes on: a disk a little smaller or
softer, or placed further from the palm.  ``give_way(t, disk)`` tabulates that disk's load at once
and, from the first sample at or after ``t``, integrates on it, continuing the running state
(stage position and velocity, coil current and temperature, the hinges' creep; the slider behind
the wire takes the new table's position at the stage's).  It is a step: the object gives way
within a sample and the stage follows at its own dynamics.  Nothing else changes; a controller
and a monitor see only the readings.

The ground truth is recorded per sample (position on the load table, coil state) and turned into
the ``true_*`` channels of a batch log by :meth:`StepTwin.log`; it is for benchmarks and tests,
never for the controller.  The history grows with the run: a closed-loop grasp is seconds long.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensgrip.commands import CommandProfile
from sensgrip.devices.amplifier import Amplifier, command_for_current
from sensgrip.devices.encoder import draw_encoder_run_state, measure_position
from sensgrip.errors import InputError
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Disk
from sensgrip.metadata import TRUTH_KEY
from sensgrip.twin.gripper_load import GripperLoad, tabulate_gripper_load
from sensgrip.twin.integrate import (STATE_NAMES, sample_stepper, slider_on_table, static_equilibrium,
                                     substeps_per_sample)
from sensgrip.twin.simulate import (Fingers, TwinConfig, prepare_fingers, run_key, seed_entropy, stream, twin_disk,
                                    twin_load)
from sensgrip.validation import require_number, require_positive

__all__ = ["StepSample", "StepTwin"]

#: mode the stepper drives (a grasp controller commands current, as the thesis rig did)
MODE = "current"


@dataclass(frozen=True, slots=True)
class StepSample:
    """What the rig measures at one sample (what a controller and a monitor may read).

    Parameters
    ----------
    t : float
        Sample time [s].
    current : float
        Current reading [A] (``i_vcm_a``).
    position : float
        Encoder reading [m] (``x_act_m``).
    """

    t: float
    current: float
    position: float


class StepTwin:
    """The twin advanced one sample at a time by a controller (module notes).

    Parameters
    ----------
    config : TwinConfig
        Twin parameters (design, stage, imperfections, devices, current sensor).
    diameter : float or None
        Nominal disk diameter [m]; None for an empty gripper.
    seed : int
        Seed of every random draw (the same streams as :func:`~sensgrip.twin.simulate.simulate`).
    rate_hz : float
        Sample rate [Hz].
    initial_current : float
        Coil current the run starts at rest under [A] (e.g. a negative current: gripper open).
    fingers : Fingers or None
        Pre-built fingers; None builds them.
    load : GripperLoad or None
        Pre-tabulated load for this seed's disk; None tabulates it (the costly part of set-up).
    history : bool
        Keep every sample for :meth:`log` (~400 B per sample, 1.4 GB per hour at 1 kHz); False
        for a long-running plant (a server) that needs no log.
    """

    def __init__(self, config: TwinConfig, diameter: float | None, *, seed: int = 0, rate_hz: float = 1000.0,
                 initial_current: float = 0.0, fingers: Fingers | None = None,
                 load: GripperLoad | None = None, history: bool = True) -> None:
        owner = "StepTwin"
        self.history = bool(history)
        if not isinstance(config, TwinConfig):
            raise InputError(f"{owner}: config must be a TwinConfig, got {type(config).__name__}")
        if diameter is not None:
            diameter = require_positive(owner, "diameter", diameter, "m")
        rate_hz = require_positive(owner, "rate_hz", rate_hz, "Hz")
        i0 = require_number(owner, "initial_current", initial_current, "A")
        entropy = seed_entropy(seed)
        self.config = config
        self.rate_hz = rate_hz
        self.entropy = entropy
        vcm, imp = config.vcm, config.imperfections
        # the twin's own set-up, as simulate() does it for a horizontal current-mode grasp
        profile = CommandProfile(name="closed-loop", mode=MODE, rate_hz=rate_hz, command=np.full(2, i0),
                                 gripper_coupled=True, disk_diameter=diameter)
        self.amplifier = Amplifier.from_rng(stream(entropy, "amplifier"), config.amplifier)
        self.nominal_diameter = diameter
        self.disk = twin_disk(profile, config, entropy)
        self.fingers = prepare_fingers(config.design, imp) if fingers is None else fingers
        if load is None:
            load = twin_load(self.fingers, self.disk, diameter, config)
        elif load.disk != self.disk:
            raise InputError(f"{owner}: the given load table is for {load.disk!r}, this seed's disk is {self.disk!r}")
        self.load = load
        stage = config.stage
        amp = self.amplifier.params
        h_sample = 1.0 / rate_hz
        self.n_sub = substeps_per_sample(h_sample, stage, vcm, load, amp.current_limit, False, config.max_omega_h)
        h = h_sample / self.n_sub
        i_set0 = self._drive_input(i0)
        i_stall = amp.supply_voltage / vcm.resistance  # the rail caps the cold stalled coil's current
        i_start = min(max(i_set0, -i_stall), i_stall)
        x0, xg0 = static_equilibrium(i_start, stage, vcm, load)
        self._plant = sample_stepper(self.amplifier.drive_step(MODE, vcm, h), vcm, stage, load, imp, self.n_sub, h,
                                     x0, xg0, i_start, vcm.resistance * i_start)
        self._state = next(self._plant)
        #: (first sample, load table) of each object the run closed on (give_way appends)
        self._loads: list[tuple[int, GripperLoad]] = [(0, load)]
        self._give_way: tuple[float, Disk, GripperLoad] | None = None
        self._disks: list[dict[str, float]] = []
        run = run_key(profile)
        self._encoder_state = draw_encoder_run_state(config.encoder, stream(entropy, "encoder_run", 0, run))
        self._encoder_noise = stream(entropy, "encoder_noise", 0, run)
        self._current_noise = stream(entropy, "current_noise", 0, run)
        self._k = 0
        self._commands: list[float] = []
        self._readings: list[tuple[float, float]] = []
        self._states: list[tuple[float, ...]] = []

    def give_way(self, t: float, disk: Disk) -> None:
        """From the first sample at or after ``t`` [s], close on ``disk`` instead (module notes).

        Parameters
        ----------
        t : float
            Time the object gives way [s], not before the next sample.
        disk : Disk
            The object as it is after giving way (e.g. ``dataclasses.replace(twin.disk, diameter=...)``:
            crushed or slid out of the fingers), compliant like every twin disk.

        Raises
        ------
        InputError
            A run with no object, a time already past, a change already scheduled, a rigid disk.
        ObjectSizeError, LinkageClosureError
            From the load's tabulation (a disk the gripper cannot close on).
        """
        owner = "StepTwin.give_way"
        if self.disk is None:
            raise InputError(f"{owner}: this run has no object that could give way (diameter None)")
        t = require_number(owner, "t", t, "s", low=self.time)
        if not isinstance(disk, Disk):
            raise InputError(f"{owner}: disk must be a Disk, got {type(disk).__name__}")
        if self._give_way is not None:
            raise InputError(f"{owner}: a change of the object is already scheduled at t = {self._give_way[0]:.6g} s")
        load = tabulate_gripper_load(self.fingers.right, disk, left=self.fingers.left, step=self.config.table_step)
        self._give_way = (t, disk, load)

    def _switch_load(self) -> None:
        """Continue the running state on the scheduled object's load table (give_way)."""
        _, disk, load = self._give_way
        self._give_way = None
        config, stage, vcm, imp = self.config, self.config.stage, self.config.vcm, self.config.imperfections
        amp = self.amplifier.params
        h_sample = 1.0 / self.rate_hz
        # a finer substep if the new table is stiffer (the old one stays stable on a softer table)
        n_sub = max(self.n_sub, substeps_per_sample(h_sample, stage, vcm, load, amp.current_limit, False,
                                                    config.max_omega_h))
        self.n_sub = n_sub
        h = h_sample / n_sub
        x, v, i, temp, _, _, s, u_coil = self._state
        xg = slider_on_table(x, load, stage.wire_stiffness, s, imp)
        self._plant = sample_stepper(self.amplifier.drive_step(MODE, vcm, h), vcm, stage, load, imp, n_sub, h,
                                     x, xg, i, u_coil, temp, s, v=v)
        self._state = next(self._plant)
        self._loads.append((self._k, load))
        self.disk, self.load = disk, load
        self._disks.append({"t_s": self._k / self.rate_hz, "effective_diameter_m": disk.diameter,
                            "stiffness_n_per_m": disk.stiffness})

    def _drive_input(self, command: float) -> float:
        """Current set-point of the drive for a desired current, as the target writes it [A]."""
        return float(self.amplifier.setpoint(float(command_for_current(float(command), self.amplifier.params))))

    @property
    def samples(self) -> int:
        """Samples taken so far."""
        return self._k

    @property
    def time(self) -> float:
        """Time of the next sample [s]."""
        return self._k / self.rate_hz

    def step(self, command: float) -> StepSample:
        """Read sample k under ``command``, then hold it over ``[t_k, t_k+1)`` (module notes).

        Parameters
        ----------
        command : float
            Desired coil current over the coming sample [A], within the amplifier's command range.

        Returns
        -------
        StepSample
            The readings of sample k.

        Raises
        ------
        InputError
            A command that is not finite or beyond the amplifier's input range.
        StrokeError
            The gripper slider leaves its tabulated stroke.
        """
        if not isinstance(command, (int, float)) or not math.isfinite(command):
            raise InputError(f"StepTwin.step: command must be a finite current [A], got {command!r}")
        command = float(command)
        drive_input = self._drive_input(command)
        if self._give_way is not None and self._k / self.rate_hz >= self._give_way[0]:
            self._switch_load()  # sample k is read on the new table: the object gave way over the last sample
        state = self._state
        x_true, i_true = state[0], state[2]
        x_read = float(measure_position(x_true, i_true, self.config.encoder, self._encoder_noise, self._encoder_state))
        i_read = float(self.config.sensor.measure(command, i_true, self._current_noise))
        t = self._k / self.rate_hz
        if self.history:
            self._commands.append(command)
            self._readings.append((i_read, x_read))
            self._states.append(state)
        self._state = self._plant.send(drive_input)
        self._k += 1
        return StepSample(t=t, current=i_read, position=x_read)

    def log(self) -> Log:
        """The run so far as a :class:`~sensgrip.io.Log` with the batch run's channels (ground truth included)."""
        n = self._k
        if not self.history:
            raise InputError("StepTwin.log: this plant was built with history=False and kept no samples")
        if n < 2:
            raise InputError(f"StepTwin.log: a log needs at least 2 samples, the run has {n}")
        states = np.array(self._states, dtype=float)
        st = {name: states[:, j] for j, name in enumerate(STATE_NAMES)}
        readings = np.array(self._readings, dtype=float)
        i_cmd = np.array(self._commands, dtype=float)
        # each sample's truth on the table it was integrated on (give_way)
        ends = [k for k, _ in self._loads[1:]] + [n]
        parts = [load.evaluate(st["u"][k0:k1]) for (k0, load), k1 in zip(self._loads, ends, strict=True) if k1 > k0]
        truth = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
        cf = truth["contact_force"]
        channels: dict[str, Any] = {
            "i_cmd_a": i_cmd,
            "v_cmd_v": np.asarray(command_for_current(i_cmd, self.amplifier.params), dtype=float),
            "i_vcm_a": readings[:, 0],
            "x_act_m": readings[:, 1],
            "load_mass_kg": np.zeros(n),
            "true_f_act_n": truth["force"],
            "true_x_act_m": st["x"],
            "true_i_vcm_a": st["i"],
            "true_pose": truth["pose"].astype(float),
            "true_temp_coil_c": self.config.ambient_temperature_c + st["temp"],
            "true_f_proximal_n": cf[:, 0, 0],
            "true_f_distal_n": cf[:, 0, 1],
            "true_f_proximal_l_n": cf[:, 1, 0],
            "true_f_distal_l_n": cf[:, 1, 1],
            "true_x_slider_m": st["xg"],
            "true_v_coil_v": st["u_coil"],
            "true_creep_m": st["s"],
        }
        # what a rig could not know (the effective disk) is fenced off under "truth", as in a batch log
        metadata: dict[str, Any] = {"twin": {"mode": "closed-loop", "seed": self.entropy, "rate_hz": self.rate_hz,
                                             "n_sub": self.n_sub},
                                    "disk": "none" if self.nominal_diameter is None
                                    else {"diameter_m": self.nominal_diameter}}
        first = self._loads[0][1].disk
        if first is not None:
            metadata[TRUTH_KEY] = {"disk": {"effective_diameter_m": first.diameter,
                                            "stiffness_n_per_m": first.stiffness}}
            if self._disks:  # the object gave way (give_way): what it became, and when
                metadata[TRUTH_KEY]["disk_changes"] = [dict(d) for d in self._disks if d["t_s"] < n / self.rate_hz]
        return Log(np.arange(n) / self.rate_hz, channels, {}, metadata)
