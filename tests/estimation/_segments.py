"""Twin logs for the detector's tests, as the estimation benchmark reads its rigs (used by the test files
that write their own ``tests/data`` segments when run as scripts; never at test time)."""

from __future__ import annotations

import os
import sys
from pathlib import Path as FilePath
from typing import Any

import numpy as np

BENCHMARKS = FilePath(__file__).resolve().parents[2] / "benchmarks"


def benchmark_grasp(seed: int, diameter_mm: float, *, periods: float = 1.5, angular_frequency: float = 0.3,
                    backend: Any = None) -> tuple[Any, np.ndarray, np.ndarray]:
    """(log, F^ [N], X [m]) of Experiment 2 on a rig calibrated as ``benchmarks/estimation_figures.py``
    does (``calibrate_rig``, the default twin's); ``backend`` default that benchmark's default twin."""
    sys.path.insert(0, str(BENCHMARKS))
    from estimation_figures import backend_for, calibrate_rig

    from sensgrip.estimation.force import estimate_force_with_uncertainty
    from sensgrip.experiments import Grasp, run
    from sensgrip.units import MM

    backend = backend_for("default") if backend is None else backend
    cal = calibrate_rig("default", backend, seed)
    log = run(Grasp(diameter=diameter_mm * MM, periods=periods, angular_frequency=angular_frequency), backend,
              seed=seed)
    x = log.channel("x_act_m")
    return log, estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), x, log.time).force, x


def open_pass(x: np.ndarray, code: int) -> tuple[int, int]:
    """The first and end sample of the path's (``code`` +1 clamping, -1 releasing) first pass from the open
    gripper: its smallest X within the detector's 0.2 mm interval of the log's."""
    from sensgrip.estimation.pose import label_paths, path_runs

    x_open = float(x.min()) + 0.2e-3
    return next((a, b) for a, b, c in path_runs(label_paths(x)) if c == code and float(x[a:b].min()) <= x_open)


def smallest_true_x(xt: np.ndarray, touching: np.ndarray, a: int, b: int) -> int:
    """The sample of samples ``a..b`` with the smallest true X ``xt`` among those ``touching``: a pass's first
    contact on clamping, its last on releasing."""
    on = np.flatnonzero(touching[a:b]) + a
    return int(on[int(np.argmin(xt[on]))])


def write_npz(out: FilePath, **arrays: Any) -> None:
    """The arrays into ``out``, whole or not at all (a temporary file, then renamed)."""
    tmp = out.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, out)
