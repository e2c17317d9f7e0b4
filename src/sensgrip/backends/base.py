"""The one interface every experiment target implements: execute a command profile, return a Log.

An experiment (:mod:`sensgrip.experiments`) turns into one or more
:class:`~sensgrip.commands.CommandProfile` s (defined in :mod:`sensgrip.commands`, re-exported here):
plain data saying what the real-time target commands at every sample (a desired coil current in
current mode, an amplifier command voltage in voltage mode), at which rate, and how the rig is set
up (gripper coupled or not, which disk, stage tilt, hung weight).  The target converts the
command into the amplifier's input voltage.  A :class:`Backend` executes a
profile and returns a :class:`sensgrip.io.Log` with the measured channels

* ``t_s`` sample time [s], ``i_cmd_a`` commanded current [A], ``v_cmd_v`` amplifier command
  voltage [V], ``i_vcm_a`` measured coil current [A], ``x_act_m`` encoder reading [m],
* ``load_mass_kg`` the hung weight (Experiment 1),

sampled at ``rate_hz``: sample k holds the state at ``t_k = t0 + k / rate_hz`` and the command the
target applies from ``t_k`` to ``t_{k+1}`` (zero-order hold, as a real-time loop does).

Backends
--------
* :class:`sensgrip.backends.twin.TwinBackend` - the digital twin (default); adds ``true_*``
  ground-truth channels that only benchmarks and tests read.
* :class:`sensgrip.backends.nidaq.NidaqBackend` - a rig on an NI DAQ (a skeleton, untested on
  hardware: the NI-DAQmx driver is not available here).
* A hardware backend plugs into the same interface without changing any experiment or
  estimator: put it in ``sensgrip/backends/<name>.py`` (imported lazily, never by this
  package's ``__init__``, its driver - e.g. ``nidaqmx`` or a Simulink Real-Time client - an
  optional dependency behind an extra), implement ``execute`` by streaming
  ``profile.command`` to the amplifier input at ``profile.rate_hz`` (convert a desired current
  with :func:`sensgrip.devices.amplifier.command_for_current`, as the rig does) while reading the
  encoder and the current sensor on the same clock, and return a Log with exactly the measured
  channel names above (no ``true_*`` channels), ``metadata["seed"] = None`` and the rig's
  identification in ``describe()``.  Set-up fields the hardware cannot change
  (``gripper_coupled``, ``disk_diameter``, ``tilt``, ``hung_mass``) are checked against what the
  operator confirms, not silently ignored.  Tests of that backend skip when the driver is absent.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from sensgrip.commands import MODES, CommandProfile, ProgressCallback
from sensgrip.io.log import Log

__all__ = ["MODES", "Backend", "CommandProfile", "ProgressCallback"]


@runtime_checkable
class Backend(Protocol):
    """An experiment target: the digital twin or a rig (see the module notes)."""

    def execute(self, profile: CommandProfile, *, seed: int | None = None,
                progress: ProgressCallback | None = None) -> Log:
        """Run ``profile`` and return its log.

        Parameters
        ----------
        profile : CommandProfile
            What to command.
        seed : int or None
            Seed of every random draw (the twin); hardware ignores it.
        progress : callable or None
            Called with the number of samples just completed, every few hundred samples.
        """
        ...

    def describe(self) -> dict[str, Any]:
        """Plain-JSON description of the target (for reports and log metadata)."""
        ...
