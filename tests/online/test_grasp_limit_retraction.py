"""A false onset retracted at the current limit ends the grasp as "no object" (user7 report 3).

Twin seed 0 with the calibration of twin seed 1's rig, a 70 mm disk the nylon fingers never reach
(graspable from 76.8 mm): the monitor confirms an onset at X = 7.8 mm with the command at its
1.4 A limit, and the contact check retracts it there (the limit stopped the slider before the
check's travel).  The controller used to reopen and close again to the same limit, confirming and
retracting the same false onset every ~12 s, so the stall release never ran: the run timed out in
"reopen" after 20 s and ``sensgrip grasp`` exited 4 (timed out) instead of 3 (no object).
"""

from __future__ import annotations

import json

import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.cli.main import main
from sensgrip.cli.online_cmd import EXIT_NO_OBJECT, _exit_code
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.experiments import Calibration, run
from sensgrip.mechanics import GripperModel
from sensgrip.online import Monitor
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: true contact-force channels of the twin (any positive sample: a finger touched)
CONTACT = ("true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n", "true_f_distal_l_n")


@pytest.fixture(scope="module")
def other_rig_calibration():
    """Experiment 1 on twin seed 1: another rig than the grasp's (seed 0)."""
    return calibrate_log(run(Calibration(), TwinBackend(), seed=1))


def _grasp(calibration, **settings):
    backend = TwinBackend()
    twin = StepTwin(backend.config, 70.0 * MM, seed=0, initial_current=-0.5)
    monitor = Monitor(grasp_monitor_config(calibration, GripperModel(backend.config.design)))
    return run_grasp(twin, monitor, GraspSettings(force=2.0, **settings)), twin.log()


def test_a_retraction_at_the_current_limit_ends_in_the_stall_release(other_rig_calibration):
    report, log = _grasp(other_rig_calibration)
    assert not any((log.ground_truth(name) > 0.0).any() for name in CONTACT)  # the premise: never touched
    # the premise: a false onset retracted at the limit (the check judged there, no stiffness to tell a contact by)
    assert report.retracted and "current limit" in report.retracted[0].why, report.notes
    assert not report.detected and not report.timed_out
    assert report.stop_reason == "current_limit", report.notes
    # released by the stall rule, not reopened: one retraction, the run ends well inside the 20 s timeout
    assert len(report.retracted) == 1 and any("stall_time" in n for n in report.notes)
    assert _exit_code(report) == EXIT_NO_OBJECT


@pytest.mark.parametrize("timeout_s", [6.52, 9.0])
def test_a_timeout_after_the_limit_with_nothing_found_is_still_no_object(other_rig_calibration, timeout_s):
    """The run's timeout cut short: 6.52 s lands in the closing against the limit after the retraction
    (6.48 s; the command there dips below the limit and returns, so the limit stretch the report names may
    be the one before the retraction), 9.0 s in the release after the stall (8.5 s).  Nothing was confirmed
    at the limit either way: stop_reason current_limit and exit 3, with timed_out and the note saying the
    rest (before: "timeout" in "reopen" at 6.52 s, and exit 4 at 9.0 s although stop_reason said
    current_limit)."""
    report, _ = _grasp(other_rig_calibration, timeout=timeout_s)
    assert report.retracted and report.timed_out and not report.detected  # the premise
    assert report.stop_reason == "current_limit", report.notes
    assert report.current_limit_t is not None and report.current_limit_t < timeout_s
    assert _exit_code(report) == EXIT_NO_OBJECT


def test_cli_exits_3_and_names_the_other_rigs_calibration(tmp_path, capsys):
    """The finder's command line: exit 3 with stop_reason current_limit, and a note that the calibration's
    source log is twin seed 1's while the grasp runs seed 0; with --seed 1 no such note."""
    cal_log, cal = tmp_path / "cal.npz", tmp_path / "stage.toml"
    assert main(["twin", "calibration", "--seed", "1", "--out", str(cal_log), "--quiet"]) == 0
    assert main(["calibrate", str(cal_log), "--out", str(cal)]) == 0
    capsys.readouterr()
    code = main(["grasp", "--twin", "--diameter-mm", "70", "--force-n", "2", "--calibration", str(cal), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert report["retracted"], report["notes"]  # the premise: the false onset at the limit
    assert (code, report["stop_reason"], report["timed_out"]) == (EXIT_NO_OBJECT, "current_limit", False)
    assert any("a log of twin seed 1, and this grasp runs twin seed 0" in n for n in report["notes"])
    code = main(["grasp", "--twin", "--diameter-mm", "70", "--force-n", "2", "--calibration", str(cal), "--seed", "1",
                 "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == EXIT_NO_OBJECT and not any("twin seed" in n for n in report["notes"])
