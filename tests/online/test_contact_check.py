"""The controller's contact check (sensgrip.online.controller, "Contact check"; user report F1).

Closing at >= 4 mm/s, the monitor's quasi-static F^ holds the stage's inertial force and its
stiffness read swings past the 400 N/m level mid-air: on the twin, nearly every grasp of a disk the
fingers never reach confirmed an 84 mm "object" (``sensgrip grasp --speed-mm-s 5``; ``serve`` at
rSP = 255 answered gOBJ = 2).  Rig: the conftest's (calibration and twin on seed 3).
"""

from __future__ import annotations

import pytest

from sensgrip.design.loader import load_design
from sensgrip.online import Monitor
from sensgrip.online.controller import VERIFY_FRACTION, GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.online.robotiq import Obj
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: true contact-force channels of the twin (any positive sample: a finger touched)
CONTACT = ("true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n", "true_f_distal_l_n")


def _grasp(calibration, gripper, diameter_mm: float, speed_mm_s: float):
    twin = StepTwin(TwinConfig(load_design("nylon")), diameter_mm * MM, seed=3, initial_current=-0.5)
    report = run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper)),
                       GraspSettings(force=2.0, speed=speed_mm_s * MM))
    return report, twin.log()


@pytest.mark.parametrize("speed_mm_s", [5.0, 10.0])
def test_closing_fast_on_nothing_reports_no_object(calibration, gripper, speed_mm_s):
    """70 mm disk (the nylon gripper grasps from 76.8 mm): no finger ever touches it, so the grasp
    must report no object; before the check it said "detected", ~84 mm, and held "it" at 1.65 N."""
    report, log = _grasp(calibration, gripper, 70.0, speed_mm_s)
    assert not any((log.ground_truth(name) > 0.0).any() for name in CONTACT)  # the premise: never touched
    assert not report.detected and report.diameter is None and report.contact_forces is None
    # the monitor did confirm an onset mid-air; the check took it back and says why
    assert report.retracted, report.notes
    r = report.retracted[0]
    assert r.level == pytest.approx(VERIFY_FRACTION * report.contact_level)
    assert any("retracted" in n for n in report.notes)
    assert report.stop_reason == "current_limit"  # then closed again to the limit, as at 2 mm/s


def test_a_real_disk_closed_fast_is_still_found_and_sized(calibration, gripper):
    """86 mm at 10 mm/s: detected, the diameter within 3 sigma of the twin's disk (3 sigma: the
    estimate's stated 1-sigma, a 0.3 % chance of a false failure per run); a false onset before
    the touch, checked against the contact that followed it, had read 87.0 mm (+6 sigma)."""
    report, log = _grasp(calibration, gripper, 86.0, 10.0)
    truth = log.ground_truth_metadata()["disk"]["effective_diameter_m"]
    assert report.detected and report.diameter is not None
    assert abs(report.diameter - truth) <= 3.0 * report.diameter_sigma, (report.diameter, truth, report.notes)


def test_serve_closing_at_full_speed_on_nothing_answers_no_object(make_rig):
    """The emulator at rSP = 255 (5 mm/s, what close() of a Robotiq client sends) on a 70 mm disk:
    gOBJ must end 3 (no object), never 2; before the check it answered gOBJ = 2 and an 85 mm diameter."""
    rig = make_rig(diameter_mm=70.0)
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    seen = set()
    assert rig.run(15.0, until=lambda s: seen.add(s["obj"]) or s["obj"] not in (Obj.MOVING,))
    assert Obj.CONTACT_CLOSING not in seen and rig.status()["obj"] == Obj.AT_POSITION
    assert not int(rig.extra("flags")) & 1  # no contact bit
    assert rig.extra("diameter_10um") is None
