"""One runner for every protocol on any backend: ``run(protocol, backend) -> Log``.

The runner executes each :class:`~sensgrip.commands.CommandProfile` the protocol implies on
the backend and assembles one Log; how the pieces are assembled is looked up per protocol type
in :data:`ASSEMBLERS` (no string dispatch):

* Calibration: one settled row per (weight, current) step (:func:`settled_rows`);
* Repeatability, Session: the runs concatenated on one time axis, ``metadata["runs"]`` holding each
  run's start (:func:`split_runs` undoes it);
* the others: the single run's Log.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sensgrip.backends.base import Backend
from sensgrip.commands import CommandProfile, ProgressCallback
from sensgrip.errors import InputError, LogFormatError
from sensgrip.experiments.protocols import (
    Calibration,
    Chirp,
    Grasp,
    Protocol,
    Repeatability,
    Session,
    VoltageStep,
)
from sensgrip.io.log import Log
from sensgrip.metadata import TRUTH_KEY

__all__ = ["ASSEMBLERS", "run", "settled_rows", "split_runs", "total_samples"]


def total_samples(protocol: Protocol) -> int:
    """Samples the backend will produce for ``protocol`` (to size a progress bar)."""
    return sum(p.n_samples for p in protocol.profiles())


def run(protocol: Protocol, backend: Backend | None = None, *, seed: int | None = 0,
        progress: ProgressCallback | None = None) -> Log:
    """Run ``protocol`` on ``backend`` and return its Log.

    Parameters
    ----------
    protocol : Calibration, Grasp, Repeatability, Chirp or VoltageStep
        The experiment.
    backend : Backend or None
        Where to run it; None is the digital twin with its defaults
        (:class:`sensgrip.backends.twin.TwinBackend`).
    seed : int or None
        Seed of the backend's random draws (every profile of the protocol uses the same seed;
        repetitions differ through ``CommandProfile.repetition``).
    progress : callable or None
        Called with the number of samples just completed (total: :func:`total_samples`).

    Returns
    -------
    Log
    """
    assemble = ASSEMBLERS.get(type(protocol))
    if assemble is None:
        raise InputError(f"run: protocol must be one of {[c.__name__ for c in ASSEMBLERS]}, got {protocol!r}")
    if backend is None:
        from sensgrip.backends.twin import (
            TwinBackend,  # the default; imported only when used
        )

        backend = TwinBackend()
    if not isinstance(backend, Backend):
        raise InputError(f"run: backend must implement execute() and describe(), got {backend!r}")
    profiles = protocol.profiles()
    logs = [backend.execute(p, seed=seed, progress=progress) for p in profiles]
    return assemble(protocol, profiles, logs)


def _single(protocol: Protocol, profiles: Sequence[CommandProfile], logs: Sequence[Log]) -> Log:
    return logs[0]


def _combined_metadata(logs: Sequence[Log]) -> dict[str, Any]:
    """The first log's metadata (a deep copy) with the truth of every run under ``truth["runs"]``.

    Each run of the twin has its own truth (the disk's placement, the coil's temperature, the
    hinges' creep state); a log built from several keeps all of them, in run order.
    """
    meta = logs[0].metadata.with_truth()  # a deep copy: never mutate a Log's metadata
    if any(log.metadata.has_truth for log in logs):
        meta[TRUTH_KEY] = {"runs": [log.ground_truth_metadata() if log.metadata.has_truth else {} for log in logs]}
    return meta


def _runs(protocol: Protocol, profiles: Sequence[CommandProfile], logs: Sequence[Log]) -> Log:
    meta = _combined_metadata(logs)
    meta["runs"] = [{"repetition": p.repetition, "t_start_s": p.t0, "n_samples": p.n_samples} for p in profiles]
    meta.get("protocol", {}).pop("profile", None)  # per-run details live in "runs"
    return Log.concat(logs, metadata=meta)


def settled_rows(protocol: Calibration, profiles: Sequence[CommandProfile], logs: Sequence[Log]) -> Log:
    """One row per current step: channel means over the last ``protocol.average`` of each dwell.

    The row's time is the time of the dwell's last sample; ``true_pose`` is averaged like the
    other channels (it is 0 throughout: the gripper is decoupled).  The average is
    :func:`sensgrip.estimation.calibration.settled_means`, the one a raw lab log is reduced with.
    """
    from sensgrip.estimation.calibration import settled_means  # the experiments layer stays light to import

    n_step, n_avg = protocol.samples_per_step, protocol.samples_averaged
    times: list[np.ndarray] = []
    columns: dict[str, list[np.ndarray]] = {}
    for log in logs:
        windows = [((k + 1) * n_step - n_avg, (k + 1) * n_step) for k in range(log.n_samples // n_step)]
        t, rows = settled_means(log.time, dict(log.channels), windows)
        times.append(t)
        for name, values in rows.items():
            columns.setdefault(name, []).append(values)
    meta = _combined_metadata(logs)
    meta.get("protocol", {}).pop("profile", None)
    meta["rows"] = "one settled row per (weight, current) step: mean over the last average_s of each dwell"
    return Log(np.concatenate(times), {n: np.concatenate(v) for n, v in columns.items()}, {}, meta)


def split_runs(log: Log) -> list[Log]:
    """Cut a repeatability Log back into one Log per run (uses ``metadata["runs"]``); each run gets
    its own truth back (``truth["runs"][k]``)."""
    runs = log.metadata.get("runs")
    if not isinstance(runs, list) or not runs:
        raise LogFormatError("split_runs: the log has no metadata['runs'] (not a repeatability log)")
    starts = [float(r["t_start_s"]) for r in runs]
    ends = starts[1:] + [float("inf")]
    truths = log.ground_truth_metadata().get("runs") if log.metadata.has_truth else None
    out = []
    for k, (r, t0, t1) in enumerate(zip(runs, starts, ends)):
        part = log.slice(t0, t1)
        meta: dict[str, Any] = dict(part.metadata)  # the truth is left out here, and set per run below
        meta.pop("runs", None)
        meta["repetition"] = r["repetition"]
        if isinstance(truths, list) and k < len(truths):
            meta[TRUTH_KEY] = truths[k]
        out.append(Log(part.time, dict(part.channels), {}, meta))
    return out


#: protocol type -> how its runs' logs become one Log
ASSEMBLERS: dict[type, Callable[..., Log]] = {
    Calibration: settled_rows,
    Grasp: _single,
    Repeatability: _runs,
    Session: _runs,
    Chirp: _single,
    VoltageStep: _single,
}
