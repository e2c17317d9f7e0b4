"""A live log of a running gripper as MCAP, for Foxglove: current, position, force, stiffness, pose.

:class:`LiveRecorder` takes the state of a :class:`~sensgrip.online.emulator.RobotiqEmulator`
(:meth:`~sensgrip.online.emulator.RobotiqEmulator.snapshot`) every ``every`` samples and streams
it to :class:`sensgrip.io.mcap.McapStreamWriter`: the channels :data:`FIELDS` (SI, suffixed as in
every sensgrip log; a value the monitor does not have yet is ``null``) and, as annotations, the
emulator's mode and the Robotiq gOBJ / gFLT.  The real-time loop calls :meth:`LiveRecorder.flush`
after each batch of samples (``GripperServer(on_batch=...)``), so it runs on the loop's thread;
:meth:`LiveRecorder.close` after the loop stopped puts the file in place.
``sensgrip.io.read_log`` reads it back: the channels finite in every message; the others (the
drive stiffness and its sigma, null until the monitor's first interval and again at each new
session) and the annotations are named in the log's ``metadata["mcap"]["skipped"]`` and read by
:func:`sensgrip.io.mcap.read_mcap_field`.  Both are declared in the file's header (:data:`SPARSE`,
the annotations), so that reading a live log warns only of what the format does not say.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sensgrip.errors import InputError
from sensgrip.io.mcap import McapStreamWriter
from sensgrip.validation import require_integer

__all__ = ["FIELDS", "SPARSE", "LiveRecorder"]

#: channels of a live log (SI; names as in the lab's logs where they exist)
FIELDS = ("i_cmd_a", "i_vcm_a", "x_act_m", "f_hat_n", "f_hat_sigma_n", "k_drive_n_per_m", "k_drive_sigma_n_per_m",
          "pose")
#: the channels with no value until the monitor's first stiffness interval (and at each new session):
#: declared in the file's header, so reading it back names them without a warning
SPARSE = ("k_drive_n_per_m", "k_drive_sigma_n_per_m")


class LiveRecorder:
    """Stream an emulator's state to an MCAP file (module notes).

    Parameters
    ----------
    source : object
        Anything with ``samples`` (int) and ``snapshot() -> dict`` (a :class:`RobotiqEmulator`).
    path : str or os.PathLike
        The ``.mcap`` file.
    every : int
        Samples between two records [-]: 10 is 100 Hz at the 1 kHz loop.
    metadata : dict or None
        Plain-JSON metadata for the file's header.
    """

    def __init__(self, source: Any, path: str | Path, every: int = 10, metadata: dict[str, Any] | None = None) -> None:
        if not callable(getattr(source, "snapshot", None)):
            raise InputError(f"LiveRecorder: source must have a snapshot() method, got {type(source).__name__}")
        self.source = source
        self.every = require_integer("LiveRecorder", "every", every, low=1)
        self.writer = McapStreamWriter(path, FIELDS, metadata=metadata or {"source": "sensgrip serve (live log)"},
                                       sparse=SPARSE)
        self._last = -self.every

    def flush(self) -> None:
        """Record the present state if ``every`` samples passed since the last record."""
        n = self.source.samples
        if n == 0 or n - self._last < self.every:
            return
        self._last = n
        snap = self.source.snapshot()
        self.writer.write(snap["t_s"], snap, annotations={"mode": snap["mode"], "gobj": snap["gobj"],
                                                          "gflt": snap["gflt"]})

    def close(self) -> None:
        """Finish the file (after the loop stopped)."""
        self.writer.close()
