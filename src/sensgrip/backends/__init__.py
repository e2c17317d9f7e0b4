"""sensgrip.backends: where experiments run - one interface, the twin and (later) the rig.

:mod:`~sensgrip.backends.base` defines :class:`Backend` (:class:`CommandProfile` lives in
:mod:`sensgrip.commands`, below the twin and the backends);
:class:`~sensgrip.backends.twin.TwinBackend` is the digital twin.  Backends are imported lazily
(``sensgrip.backends.TwinBackend`` imports the twin on first access), so importing this package
loads no simulation and no hardware driver.
"""

from __future__ import annotations

from typing import Any

from sensgrip.backends.base import Backend
from sensgrip.commands import MODES, CommandProfile, ProgressCallback

__all__ = ["MODES", "Backend", "CommandProfile", "ProgressCallback", "TwinBackend"]


def __getattr__(name: str) -> Any:
    if name == "TwinBackend":
        from sensgrip.backends.twin import TwinBackend

        return TwinBackend
    raise AttributeError(f"module 'sensgrip.backends' has no attribute {name!r}")
