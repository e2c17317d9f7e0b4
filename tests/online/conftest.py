"""Twin logs, calibration and one closed-loop grasp shared by the online tests (seeded; once per session),
and the Robotiq emulator on the twin ticked by a test (``make_rig``)."""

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
from sensgrip.online.emulator import EmulatorSettings, RobotiqEmulator
from sensgrip.online.robotiq import EXTRAS, Obj, RobotiqRequest, RobotiqScale, encode_request, from_int16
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


def wrong_lag_size_model(lag: float):
    """A size line on both fingers' touches (SI: d = 0.0955 - 2 * mean) whose calibration disks lagged ``lag``
    [m] with 10 um of scatter: read on the first touch through that lag line it is wrong by the lag's
    error; read on both touches it is right."""
    from sensgrip.estimation.size import fit_size_model

    x1 = np.array([1.0, 1.5, 2.0, 2.5, 3.0]) * 1e-3
    lags = lag + np.array([10, -10, 5, -5, 0]) * 1e-6
    return fit_size_model(x1, 0.0955 - 2.0 * (x1 + 0.5 * lags), np.full(5, 2e-6), predictor="finger_mean",
                          second_x=x1 + lags)


def true_touch_mean(log) -> float:
    """The mean of the two fingers' first true proximal touches on the closing [m] (the twin's truth)."""
    xt = log.ground_truth("true_x_act_m")
    return 0.5 * sum(float(xt[log.ground_truth(ch) > 0].min()) for ch in ("true_f_proximal_n", "true_f_proximal_l_n"))


# -- the Robotiq emulator on the twin, ticked by a test (test_emulator.py, test_live_log.py) -------

#: register offsets of the extras by name
X = {name: off for off, name, _, _ in EXTRAS}


class Clock:
    """A wall clock the test moves."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@dataclass
class Rig:
    emu: RobotiqEmulator
    plant: StepTwin
    clock: Clock

    def status(self) -> dict[str, int]:
        r = self.emu.registers
        s = r[0] >> 8
        return {"act": s & 1, "gto": (s >> 3) & 1, "sta": (s >> 4) & 3, "obj": (s >> 6) & 3, "flt": r[1] >> 8,
                "gpr": r[1] & 0xFF, "gpo": r[2] >> 8, "gcu": r[2] & 0xFF}

    def extra(self, name: str, scale: float = 1.0) -> float | None:
        return from_int16(self.emu.extras[X[name]], scale)

    def run(self, seconds: float, until=None) -> bool:
        """Tick for up to ``seconds`` of twin time, the client polling (the watchdog stays quiet)."""
        for _ in range(round(seconds * 1000)):
            self.emu.tick()
            self.clock.now += 1e-3
            self.emu.touch()
            if until is not None and until(self.status()):
                return True
        return until is None

    def write(self, **request: int) -> None:
        self.emu.write(1000, encode_request(RobotiqRequest(**request)))

    def activate(self) -> None:
        self.write()  # reset, as every client does first
        self.run(0.01)
        self.write(act=1, gto=1)
        assert self.run(5.0, until=lambda s: s["sta"] == 3 and s["obj"] == Obj.AT_POSITION)


def _make_rig(calibration, gripper, diameter_mm: float | None = 92.0, plant=None, monitor_options=None,
              **settings) -> Rig:
    config = TwinConfig(load_design("nylon"))
    if plant is None:
        plant = StepTwin(config, None if diameter_mm is None else diameter_mm * MM, seed=3, initial_current=0.0)
    clock = Clock()
    monitor = Monitor(grasp_monitor_config(calibration, gripper, **(monitor_options or {})))
    emu = RobotiqEmulator(plant, monitor, EmulatorSettings(RobotiqScale(stroke=config.design.slider.stroke),
                                                           **settings), clock=clock)
    return Rig(emu, plant, clock)


@pytest.fixture
def make_rig(calibration, gripper):
    """``make_rig(diameter_mm=92, plant=None, monitor_options=None, **EmulatorSettings fields) -> Rig`` on
    seed 3; ``monitor_options`` go to grasp_monitor_config."""
    def make(diameter_mm: float | None = 92.0, plant=None, monitor_options=None, **settings) -> Rig:
        return _make_rig(calibration, gripper, diameter_mm, plant, monitor_options, **settings)
    return make
