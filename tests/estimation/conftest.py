"""Twin logs shared by the estimation tests (seeded; generated once per session)."""

from __future__ import annotations

import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.experiments import Calibration, Grasp, run
from sensgrip.units import MM


@pytest.fixture(scope="session")
def twin_backend() -> TwinBackend:
    return TwinBackend()


@pytest.fixture(scope="session")
def calibration_log(twin_backend):
    """Experiment 1 (0 / 50 / 100 g, 8 currents), seed 3."""
    return run(Calibration(), twin_backend, seed=3)


@pytest.fixture(scope="session")
def grasp_log_92(twin_backend):
    """Experiment 2 on 92 mm, 1.5 periods (a clamping pass from the open gripper past the contact), seed 3."""
    return run(Grasp(diameter=92.0 * MM, periods=1.5), twin_backend, seed=3)


@pytest.fixture(scope="session")
def stage_calibration(calibration_log):
    """The kriging calibration of :func:`calibration_log` (``calibrate_log`` with its defaults): one
    fit per session for every test that reads it (a ForceCalibration is frozen: nothing can change it)."""
    from sensgrip.estimation.calibration_file import calibrate_log

    return calibrate_log(calibration_log)
