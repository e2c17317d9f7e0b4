"""sensgrip.experiments: the thesis's experiments as data and one runner.

``run(Grasp(diameter=0.092))`` runs Experiment 2 on the digital twin and returns a
:class:`~sensgrip.io.Log`; pass ``backend=`` to run it elsewhere.  The stage FRF of a chirp log
is an estimator and lives in :mod:`sensgrip.estimation.frf`.
"""

from __future__ import annotations

from sensgrip.experiments.protocols import (
    PROTOCOLS,
    TABLE_8_CURRENTS,
    Calibration,
    Chirp,
    Grasp,
    Protocol,
    Repeatability,
    Session,
    VoltageStep,
)
from sensgrip.experiments.runner import (
    ASSEMBLERS,
    run,
    settled_rows,
    split_runs,
    total_samples,
)

__all__ = [
    "ASSEMBLERS",
    "PROTOCOLS",
    "TABLE_8_CURRENTS",
    "Calibration",
    "Chirp",
    "Grasp",
    "Protocol",
    "Repeatability",
    "Session",
    "VoltageStep",
    "run",
    "settled_rows",
    "split_runs",
    "total_samples",
]
