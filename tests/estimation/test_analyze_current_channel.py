"""``analyze`` reads the current the calibration was fitted on (lab walkthrough: a calibration of the
commanded current applied to a log holding both readings read the measured one, with no word, and put a
92 mm grasp's distal force at 0.48 N for 1.04 N, 67 sigma)."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import LogFormatError
from sensgrip.estimation.analyze import analyze, measured_inputs
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.experiments import Calibration, Grasp, run
from sensgrip.io.log import Log
from sensgrip.units import MM


def _only(log: Log, *names: str) -> Log:
    """The log with only ``names`` of its measured channels (what a lab log that recorded them holds)."""
    return Log(log.time, {n: log.channel(n) for n in names}, {}, {k: v for k, v in log.metadata.items() if k == "rows"})


@pytest.fixture(scope="module")
def shunt_rig():
    """A rig whose measured current (shunt) differs from the commanded one by the amplifier's gain error."""
    backend = TwinBackend(current_sensor="shunt")
    cal_log = run(Calibration(), backend, seed=4)
    grasp = run(Grasp(diameter=92.0 * MM, periods=1.5), backend, seed=4)
    return cal_log, grasp


def test_a_log_with_both_currents_is_read_on_the_calibrations(shunt_rig):
    """Calibrated on i_cmd_a: the log with both readings gives, bit for bit, what the log with i_cmd_a alone
    gives; read on i_vcm_a it would differ (the readings differ by the gain error: checked, so that the
    test can fail)."""
    cal_log, grasp = shunt_rig
    cal = calibrate_log(_only(cal_log, "i_cmd_a", "x_act_m", "load_mass_kg"))
    assert cal.current_channel == "i_cmd_a"
    assert not np.allclose(grasp.channel("i_cmd_a"), grasp.channel("i_vcm_a"), rtol=1e-3)
    both = analyze(_only(grasp, "i_cmd_a", "i_vcm_a", "x_act_m"), cal)
    alone = analyze(_only(grasp, "i_cmd_a", "x_act_m"), cal)
    assert np.array_equal(both.force.force, alone.force.force) and both.onsets == alone.onsets
    assert measured_inputs(_only(grasp, "i_cmd_a", "i_vcm_a", "x_act_m"))[3] == "i_vcm_a"  # no calibration: preferred


@pytest.mark.parametrize("fitted, held", [("i_cmd_a", "i_vcm_a"), ("i_vcm_a", "i_cmd_a")])
def test_a_log_without_the_calibrations_current_is_refused(shunt_rig, fitted, held):
    cal_log, grasp = shunt_rig
    cal = calibrate_log(_only(cal_log, fitted, "x_act_m", "load_mass_kg"))
    with pytest.raises(LogFormatError, match=f"fitted on {fitted} and the log holds {held}, not {fitted}"):
        analyze(_only(grasp, held, "x_act_m"), cal)
