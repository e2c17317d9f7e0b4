"""Twin logs, calibration and one closed-loop grasp shared by the online tests (seeded; once per session)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.experiments import Calibration, Grasp, run
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor
from sensgrip.online.controller import GraspReport, GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM


@pytest.fixture(scope="session")
def twin_backend() -> TwinBackend:
    return TwinBackend()


@pytest.fixture(scope="session")
def calibration(twin_backend):
    """The twin stage's calibration from Experiment 1, seed 3."""
    return calibrate_log(run(Calibration(), twin_backend, seed=3))


@pytest.fixture(scope="session")
def gripper() -> GripperModel:
    return GripperModel(load_design("nylon"))


@pytest.fixture(scope="session")
def grasp_log_92(twin_backend):
    """Experiment 2 on 92 mm, 1.5 periods (its second clamping pass starts from the open gripper), seed 3."""
    return run(Grasp(diameter=92.0 * MM, periods=1.5), twin_backend, seed=3)


@dataclass(frozen=True)
class ClosedLoopRun:
    report: GraspReport
    log: Log
    twin: StepTwin


@pytest.fixture(scope="session")
def closed_loop_92(calibration, gripper) -> ClosedLoopRun:
    """The grasp controller on the twin: 92 mm disk, 2 N, 2 mm/s, seed 3."""
    twin = StepTwin(TwinConfig(load_design("nylon")), 92.0 * MM, seed=3, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(calibration, gripper))
    report = run_grasp(twin, monitor, GraspSettings(force=2.0))
    return ClosedLoopRun(report, twin.log(), twin)


def feed(monitor: Monitor, t: np.ndarray, current: np.ndarray, position: np.ndarray) -> list:
    """Every sample into the monitor; all events in order."""
    events = []
    for a, b, c in zip(t.tolist(), current.tolist(), position.tolist(), strict=True):
        events.extend(monitor.update(a, b, c))
    return events
