"""A robot's fast release: the releasing onsets of a controller grasp (sensgrip.estimation.pose, "Fast releases").

The grasp controller (``run_grasp``: 2 mm/s to the touch, 2 N, open at -0.5 A) ramps the release at
1 A/s, and the slider leaves the contact at 4-7 mm/s, ringing with the stage: the detector's 0.2 mm
slope windows then held 40-60 samples of an F^ whose error swings +-10 mN at ~18 Hz, and the first
finger's lift-off (a 0.2 kN/m slope increase) stood 3-5 robust sigmas above the scan's scatter, below
its 6.  A locked grasp's lift-off from the lock stood out instead and was named the half-contact onset,
~2 mm above the true one (95 mm: 2.85 mm for 0.79 mm); an unlocked one had no releasing onset and no
note.  Each log here is one grasp, cut where the release has brought the slider back to where the
grasp started (as if logging stopped once the gripper was open again).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import dynamics_from_chirp
from sensgrip.estimation.force import estimate_force_with_uncertainty
from sensgrip.experiments import Chirp, run
from sensgrip.io.log import Log
from sensgrip.estimation.pose import Path, Pose, PoseResult, detect_contact_onsets
from sensgrip.mechanics import GripperModel
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.online.monitor import Monitor
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM

#: the channels that say a phalanx of either finger touches, per pose entered
TOUCH = {Pose.HALF_CONTACT: ("true_f_proximal_n", "true_f_proximal_l_n"),
         Pose.FULL_CONTACT: ("true_f_distal_n", "true_f_distal_l_n")}


@pytest.fixture(scope="module")
def robot_calibration(twin_backend, stage_calibration):
    """The stage's calibration with its dynamics from a chirp (the README's ``calibrate --frf``), as a robot's
    rig runs it (benchmarks/session_robot_grasps.py): without them F^ carries the stage's inertia force."""
    chirp = run(Chirp(), twin_backend, seed=3)
    return dataclasses.replace(stage_calibration, dynamics=dynamics_from_chirp(chirp, stage_calibration.params.k))


@pytest.fixture(scope="module")
def nylon():
    return GripperModel(load_design("nylon"))


def controller_grasp(twin_backend, calibration, gripper, diameter: float, release_rate: float) -> Log:
    """One controller grasp on the twin (seed 3) and the opening after it, cut where the slider is back
    at its starting X."""
    settings = GraspSettings(force=2.0, release_rate=release_rate)
    twin = StepTwin(twin_backend.config, diameter, seed=3, initial_current=settings.open_current)
    assert run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper)), settings).detected
    for _ in range(int(0.5 * settings.rate_hz)):  # the opening goes on after the grasp ends
        twin.step(settings.open_current)
    log = twin.log()
    x = log.channel("x_act_m")
    turn = int(np.argmax(x))
    back = turn + int(np.argmax(x[turn:] <= x[0]))
    assert back > turn, "the release never brought the slider back to its start"
    keep = slice(0, back + 1)
    return Log(log.time[keep], {name: values[keep] for name, values in log.channels.items()})


def poses(log: Log, calibration) -> PoseResult:
    """The detector on the log's F^ and X, as ``analyze`` runs it (without the rest of the analysis)."""
    t, x = log.time, log.channel("x_act_m")
    force = estimate_force_with_uncertainty(calibration, log.channel(calibration.current_channel), x, t).force
    return detect_contact_onsets(t, force, x)


def true_lift_off(log: Log, pose: Pose) -> float:
    """True X [m] of the last sample in which a phalanx of ``pose``'s kind touches after the turn."""
    turn = int(np.argmax(log.channel("x_act_m")))
    touch = np.zeros(log.time.size, dtype=bool)
    for name in TOUCH[pose]:
        touch |= log.ground_truth(name) > 0.0
    touch[:turn] = False
    assert touch.any()
    return float(np.min(log.ground_truth("true_x_act_m")[touch]))


def test_a_locked_grasps_fast_release_is_found_against_the_truth(twin_backend, robot_calibration, nylon):
    """95 mm, released at 1 A/s (the controller's default): the grasp locks, and both releasing onsets lie
    within 2 stated sigma of the twin's true lift-offs (the 95 % the uncertainty claims; over the 20 rigs of
    benchmarks/session_robot_grasps.py all 79 found half-contact and 15 full-contact lift-offs did), with a
    stated sigma below 0.05 mm (the robot benchmark's half-contact median is 0.025 mm, its full-contact
    worst 0.023 mm: this grasp's are ~0.02 mm).  The old detector put the half-contact onset on the
    lock's lift-off, 2.1 mm above the true one."""
    log = controller_grasp(twin_backend, robot_calibration, nylon, 95.0 * MM, 1.0)
    res = poses(log, robot_calibration)
    assert res.onset(Pose.FULL_CONTACT, Path.CLAMPING) is not None  # the grasp locked
    for pose in (Pose.HALF_CONTACT, Pose.FULL_CONTACT):
        onset = res.onset(pose, Path.RELEASING)
        assert onset is not None, pose
        truth = true_lift_off(log, pose)
        assert onset.uncertainty < 0.05 * MM, pose
        assert abs(onset.x - truth) <= 2.0 * onset.uncertainty, (pose, onset.x - truth, onset.uncertainty)
    assert res.notes == ()


def test_an_unlocked_grasps_fast_release_is_found_against_the_truth(twin_backend, robot_calibration, nylon):
    """91 mm, released at 1 A/s: no lock, and the first finger's lift-off, which the old detector did not
    report (its slope increase stood at 3.6 robust sigmas on 0.2 mm windows), lies within 2 stated sigma
    (below 0.05 mm, as above) of the truth."""
    log = controller_grasp(twin_backend, robot_calibration, nylon, 91.0 * MM, 1.0)
    onset = poses(log, robot_calibration).onset(Pose.HALF_CONTACT, Path.RELEASING)
    assert onset is not None
    truth = true_lift_off(log, Pose.HALF_CONTACT)
    assert onset.uncertainty < 0.05 * MM
    assert abs(onset.x - truth) <= 2.0 * onset.uncertainty, (onset.x - truth, onset.uncertainty)


def test_a_release_too_fast_to_resolve_has_no_onset_and_a_note(twin_backend, robot_calibration, nylon):
    """91 mm, released at 10 A/s: the slider leaves the contact in ~60 samples at > 7 mm/s, and 0.1 s of
    travel (the time F^'s ringing error needs to average out) spans more than the 0.7 mm of the first
    finger's half contact.  No releasing half-contact onset, and the result's notes say why (before: no
    onset either, and nothing said; on the same grasp logged 0.5 s longer, past its start, the old
    detector put one 0.68 mm below the true lift-off at +-0.11 mm).  Read through ``analyze``, whose notes
    carry the detector's."""
    log = controller_grasp(twin_backend, robot_calibration, nylon, 91.0 * MM, 10.0)
    res = analyze(log, robot_calibration, nylon)
    assert res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING) is not None
    assert res.pose.onset(Pose.HALF_CONTACT, Path.RELEASING) is None
    assert any(n.startswith("no releasing half-contact onset") and "too fast to resolve" in n for n in res.notes)


def true_second_lift_off(log: Log) -> float:
    """True X [m] where the release leaves only one proximal phalanx touching: the smallest true X after the
    turn with both fingers' proximal phalanges in contact."""
    turn = int(np.argmax(log.channel("x_act_m")))
    both = (log.ground_truth("true_f_proximal_n") > 0.0) & (log.ground_truth("true_f_proximal_l_n") > 0.0)
    both[:turn] = False
    assert both.any()
    return float(np.min(log.ground_truth("true_x_act_m")[both]))


#: benchmarks/second_touch.py --controller-speed-mm-s 2's worst: rig 0's 85 mm controller grasp (its own
#: calibration, estimation_figures.calibrate_rig), F^ as analyze estimates it, X, t and the true second lift-off
FAST_RELEASE_85 = FilePath(__file__).resolve().parents[1] / "data" / "fast_release_85mm_seed0.npz"


def test_a_fast_releases_second_lift_off_is_no_kink_inside_the_first_ones_window():
    """85 mm, released at 1 A/s: the releasing window widens with the speed (0.1 s of travel, 0.5-0.7 mm
    here), and the scan read a second kink 0.04 mm above the first finger's lift-off as the second finger's,
    at a 0.2 mm sigma, 0.62 mm short of the truth (16 of 20 rigs at 85 mm, benchmarks/second_touch.py
    --controller-speed-mm-s 2).  A kink within one window of the first lies in the first's own response:
    the region's end, where one is reported, lies more than a window above the lift-off and within 2 stated
    sigma of the truth.  (Regenerate the data: ``python tests/estimation/test_pose_fast_release.py``.)"""
    data = np.load(FAST_RELEASE_85)
    res = detect_contact_onsets(data["t_s"], data["force_n"], data["x_act_m"])
    onset = res.onset(Pose.HALF_CONTACT, Path.RELEASING)
    assert onset is not None and abs(onset.x - float(data["true_first_lift_off_x_m"])) <= 2.0 * onset.uncertainty
    region = next((r for r in res.transition_regions if r.pose == Pose.HALF_CONTACT and r.path == Path.RELEASING),
                  None)
    if region is not None:
        truth = float(data["true_second_lift_off_x_m"])
        assert abs(region.x_end - truth) <= 2.0 * region.end_uncertainty, (region.x_end - truth,
                                                                              region.end_uncertainty)


def _write_fast_release_85() -> None:
    """The data of the test above, from the twin (the benchmark's rig 0 and its calibration)."""
    import sys

    sys.path.insert(0, str(FilePath(__file__).resolve().parents[2] / "benchmarks"))
    import estimation_figures as ef

    from sensgrip.twin.simulate import TwinConfig

    gripper = GripperModel(load_design("nylon"))
    cal = ef.calibrate_rig("default", ef.backend_for("default"), 0)
    twin = StepTwin(TwinConfig(load_design("nylon")), 85.0 * MM, seed=0, initial_current=-0.5)
    run_grasp(twin, Monitor(grasp_monitor_config(cal, gripper)), GraspSettings(force=2.0))
    log = twin.log()
    res = analyze(log, cal)
    turn = int(np.argmax(log.channel("x_act_m")))
    xt, x = log.ground_truth("true_x_act_m"), log.channel("x_act_m")
    right = log.ground_truth("true_f_proximal_n") > 0.0
    both = right & (log.ground_truth("true_f_proximal_l_n") > 0.0)
    one = (right | (log.ground_truth("true_f_proximal_l_n") > 0.0))
    one[:turn] = both[:turn] = False
    # the truths as the benchmark reads them: the encoder's reading at the smallest true X in contact
    np.savez_compressed(FAST_RELEASE_85, t_s=log.time, force_n=res.force.force, x_act_m=x,
                        true_first_lift_off_x_m=float(x[np.flatnonzero(one)[np.argmin(xt[one])]]),
                        true_second_lift_off_x_m=float(x[np.flatnonzero(both)[np.argmin(xt[both])]]))
    print(f"wrote {FAST_RELEASE_85}")


if __name__ == "__main__":
    _write_fast_release_85()
