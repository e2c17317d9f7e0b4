"""sensgrip.backends: where experiments run - one interface, the twin and the rig.

:mod:`~sensgrip.backends.base` defines :class:`Backend` (:class:`CommandProfile` lives in
:mod:`sensgrip.commands`, below the twin and the backends);
:class:`~sensgrip.backends.twin.TwinBackend` is the digital twin and
:class:`~sensgrip.backends.nidaq.NidaqBackend` a skeleton for a rig on an NI DAQ (untested on
hardware, see its module notes).  Backends are imported lazily (``sensgrip.backends.TwinBackend``
imports the twin on first access), so importing this package loads no simulation and no
hardware driver.
"""

from __future__ import annotations

from typing import Any

from sensgrip.backends.base import Backend
from sensgrip.commands import MODES, CommandProfile, ProgressCallback

__all__ = ["MODES", "Backend", "CommandProfile", "NidaqBackend", "ProgressCallback", "TwinBackend"]


def __getattr__(name: str) -> Any:
    if name == "TwinBackend":
        from sensgrip.backends.twin import TwinBackend

        return TwinBackend
    if name == "NidaqBackend":
        from sensgrip.backends.nidaq import NidaqBackend

        return NidaqBackend
    raise AttributeError(f"module 'sensgrip.backends' has no attribute {name!r}")
