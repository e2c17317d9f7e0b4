"""sensgrip.online: the estimators inside a 1 kHz loop, and a grasp controller on top of them.

* :mod:`~sensgrip.online.monitor` - :class:`Monitor`, fed one sample (t, I, X) at a time: force,
  drive stiffness, pose and onsets, diameter and contact forces on request, sensor faults;
* :mod:`~sensgrip.online.events` - the events it reports; :mod:`~sensgrip.online.snapshot` - its
  frozen, picklable state and the fingerprint of its config; :mod:`~sensgrip.online.tables` - its
  per-sample lookup tables (gain correction, F^'s sigma); :mod:`~sensgrip.online.confirmation` - its
  onset search (trigger, confirmation by the offline detector, refinement, on one schedule);
* :mod:`~sensgrip.online.controller` - :class:`GraspController`: close at a set speed until
  contact, regulate the estimated force to a target, release, report the object.

The monitor's contact levels for a design come from :mod:`sensgrip.estimation.levels` (the
thesis's 400 N/m is the nylon gripper's), which offline ``analyze --method threshold`` shares.

The plant is anything with a ``step(command) -> sample`` method (the twin's
:class:`sensgrip.twin.stepper.StepTwin`, or a rig); this package does not import the twin.
"""

from __future__ import annotations

from sensgrip.online.events import FAULTS, EventKind, MonitorEvent
from sensgrip.online.monitor import STREAM_METHODS, Monitor, MonitorConfig, MonitorReading, MonitorSnapshot

__all__ = [
    "FAULTS",
    "STREAM_METHODS",
    "EventKind",
    "Monitor",
    "MonitorConfig",
    "MonitorEvent",
    "MonitorReading",
    "MonitorSnapshot",
]
