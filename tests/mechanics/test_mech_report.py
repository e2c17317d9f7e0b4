"""mechanics.report: every finger's state, compliant-disk touches, and what force control cannot reach.

Cases (nylon preset, grid 0..8 mm in 401 rows unless said):
* 92 mm disk 1 mm off the centre line: the right finger touches at 0.70 mm, the left at 3.40 mm, the right
  finger's distal phalanx touches and locks the grasp at 4.92 mm (the left finger still in half contact);
* 92 mm centred, f_max 9 N: the locked grasp's proximal phalanx lifts off at 5.78 N, then the sweep follows X in
  the distal-only pose where the force peaks (16.4 N) and dF/dX turns negative;
* compliant 92 mm disks: the solver has no events; the touches come from the gap columns.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import ObjectSizeError
from sensgrip.mechanics.contact import Disk, Pose
from sensgrip.mechanics.report import (
    INTRUSION_TOLERANCE,
    LOCATED_EXACT,
    LOCATED_FROM_GAPS,
    describe_events,
    fingers_differ,
    force_limit_excess,
    format_sweep_csv,
    gap_events,
    link_intrusions,
    negative_stiffness,
    sweep_summary,
    sweep_table,
)
from sensgrip.mechanics.result import EventKind
from sensgrip.mechanics.sweep import GripperModel

MM = 1e-3
GRID = np.linspace(0.0, 8 * MM, 401)


@pytest.fixture(scope="module")
def model():
    return GripperModel(load_design("nylon"))


@pytest.fixture(scope="module")
def off_centre(model):
    return model.sweep(GRID, Disk(92 * MM, center=(46 * MM, 1 * MM)), f_max=4.0)


@pytest.fixture(scope="module")
def past_lift_off(model):
    return model.sweep(GRID, Disk(92 * MM), f_max=9.0)


def test_pose_right_is_the_right_fingers_own_pose(off_centre):
    """``pose`` stays the gripper's (the lesser finger); ``pose_right`` is the right finger's: no contact before its
    touch at 0.70 mm is wrong for it, and at the lock it is in full contact while the gripper is in half."""
    table = sweep_table(off_centre)
    np.testing.assert_array_equal(table["pose_right"], off_centre.finger_pose[:, 0])
    np.testing.assert_array_equal(table["pose"], off_centre.pose)
    touch_r = off_centre.onsets("proximal", "r")[0]
    touch_l = off_centre.onsets("proximal", "l")[0]
    between = (off_centre.x > touch_r) & (off_centre.x < touch_l)
    assert between.any()
    assert set(table["pose_right"][between]) == {Pose.HALF_CONTACT}
    assert set(table["pose"][between]) == {Pose.NO_CONTACT}
    locked = off_centre.force_controlled
    assert set(table["pose_right"][locked]) == {Pose.FULL_CONTACT} and set(table["pose"][locked]) == {Pose.HALF_CONTACT}
    header, first = format_sweep_csv(off_centre).splitlines()[:2]
    assert header.split(",")[-1] == "pose_right" and first.split(",")[-1] == "no_contact"


def test_describe_events_lists_every_finger_when_they_differ(off_centre, model):
    """Off centre: one line per event of either finger, each naming its finger (the left touch at 3.40 mm was
    missing). Centred: one line per event, no finger named (the left mirrors the right)."""
    assert fingers_differ(off_centre)
    lines = describe_events(off_centre)
    assert len(lines) == len(off_centre.events) == 4
    left = [line for line in lines if "left finger's proximal phalanx touches" in line]
    assert len(left) == 1 and f"X = {off_centre.onsets('proximal', 'l')[0] / MM:8.4f} mm" in left[0]
    assert any("right finger locks the slider" in line for line in lines)
    centred = model.sweep(GRID, Disk(92 * MM), f_max=4.0)
    assert not fingers_differ(centred)
    lines = describe_events(centred)
    assert len(lines) == len(centred.events_of(finger="r")) and not any("left" in line for line in lines)
    assert any("gripper locks the slider" in line for line in lines)


def test_summary_holds_each_fingers_final_state(off_centre):
    final = sweep_summary(off_centre)["final"]
    assert final["pose"] == "half_contact"  # the gripper's, as before
    assert final["fingers"]["right"]["pose"] == "full_contact"
    assert final["fingers"]["left"]["pose"] == "half_contact"
    assert final["fingers"]["right"]["f_distal_n"] == final["f_distal_n"] == off_centre.contact_force[-1, 0, 1]
    assert final["fingers"]["left"]["f_proximal_n"] == off_centre.contact_force[-1, 1, 0]
    assert {e["located"] for e in sweep_summary(off_centre)["events"]} == {LOCATED_EXACT}


@pytest.mark.parametrize("stiffness", [1e12, 1e5, 3000.0])
def test_compliant_first_touch_from_the_gaps_matches_the_rigid_onset(model, stiffness):
    """Up to the first touch the compliant and rigid sweeps are the same free motion, so the first proximal touch
    read from the gaps must equal the rigid event solve's onset. Tolerance 1e-10 m: the quadratic extrapolation
    over three 20 um rows errs by ~h^3 times the gap's third derivative (measured 3.6e-13 m on this grid,
    2.8e-10 N, 4e-12 rad); a linear interpolation across the crossing erred by up to 17.5 um (a stiff disk
    holds the gap near zero past it)."""
    rigid = model.sweep(GRID, Disk(92 * MM), f_max=4.0)
    soft = model.sweep(GRID, Disk(92 * MM, stiffness=stiffness))
    assert soft.events == ()  # the solver of a force law has none: that is why gap_events exists
    events = gap_events(soft)
    touch = [e for e in events if e.kind is EventKind.TOUCH and e.contact == "proximal" and e.finger == "r"][0]
    exact = rigid.events_of(EventKind.TOUCH, "r", "proximal")[0]
    assert touch.x == pytest.approx(exact.x, abs=1e-10)
    assert touch.force == pytest.approx(exact.force, abs=1e-8)  # 1e-10 m of a ~170 N/m free stiffness, and margin
    assert touch.theta_p == pytest.approx(exact.theta_p, abs=1e-10)
    # every phalanx touches once, and the summary and text say how they were located
    assert {(e.finger, str(e.contact)) for e in events if e.kind is EventKind.TOUCH} == {
        (f, c) for f in "rl" for c in ("proximal", "distal")}
    summary = sweep_summary(soft)
    assert summary["events"] and {e["located"] for e in summary["events"]} == {LOCATED_FROM_GAPS}
    assert all("located from the rows' gaps" in line for line in describe_events(soft))


def test_gap_events_lift_off_is_the_gap_turning_positive(model):
    """A 3000 N/m disk: after the distal touch the proximal phalanx is unloaded and lifts off (the gap turns
    positive at one X); the rows before it press (negative gap), those after do not."""
    soft = model.sweep(GRID, Disk(92 * MM, stiffness=3000.0))
    (lift,) = [e for e in gap_events(soft) if e.kind is EventKind.LIFT_OFF and e.finger == "r"]
    assert lift.contact == "proximal"
    g = soft.gap[:, 0, 0]
    assert np.all(g[soft.x > lift.x] >= 0) and g[soft.x < lift.x][-1] < 0
    assert gap_events(model.sweep(GRID, Disk(92 * MM), f_max=4.0)) == ()  # rigid: the solver's events


@pytest.mark.parametrize("stiffness", [1e12, 3000.0])
def test_compliant_indentation_is_not_a_link_intrusion(model, stiffness):
    """The distal body's edge H4-tip shares the tip with the distal contact segment: when the contact rolls to the
    tip it enters a soft disk as deep as the contact does (1.52 mm at 3000 N/m, 4.5 nm at 1e12 N/m), which is the
    modelled indentation, not an interference; before, both were warned of."""
    soft = model.sweep(GRID, Disk(92 * MM, stiffness=stiffness))
    assert link_intrusions(soft) == []
    assert -soft.segment_gap.min() > INTRUSION_TOLERANCE  # the contact does indent the disk (the case is real)


def test_compliant_disk_still_reports_a_real_intrusion():
    """Family P (test_mech_sweep.test_links_through_the_disk_are_reported) runs its coupler ~8 mm through the disk;
    the coupler shares no point with a contact segment, so a compliant disk's indentation excuses none of it."""
    import tomllib
    from importlib import resources

    from sensgrip.design.loader import parse_design

    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    raw["points"].update({"H2": [-43.8, 20.7], "H3": [-7.8, 16.4], "H4": [43.5, 41.2], "H6": [-31.3, 5.1],
                          "H7": [-22.2, 54.2]})
    raw.pop("checks")
    res = GripperModel(parse_design(raw, "family P")).sweep(np.linspace(0, 4 * MM, 41), Disk(92 * MM, stiffness=1e4))
    coupler = [item for item in link_intrusions(res) if item[0] == "coupler@r"]
    assert coupler and 5 * MM < coupler[0][2] < 12 * MM


def test_negative_stiffness_after_the_lift_off(past_lift_off):
    """Beyond the distal-only peak dF/dX < 0 to the end: one range, starting at the row of largest force (the fold,
    to the grid's resolution), ending at 8 mm; only the rows before it are followable under force control."""
    neg = negative_stiffness(past_lift_off)
    assert neg is not None and len(neg.x_ranges) == 1
    (x0, x1), = neg.x_ranges
    assert x1 == pytest.approx(8 * MM) and 6.0 * MM < x0 < 6.4 * MM
    assert neg.fold_force == pytest.approx(float(past_lift_off.force.max()), rel=0)  # the peak, 16.4 N
    assert neg.min_stiffness < -1e4  # about -17000 N/m just past the fold
    k = past_lift_off.stiffness
    assert np.all(k[neg.followable] > 0) and not neg.followable[past_lift_off.x >= x0].any()
    assert negative_stiffness(GripperModel(load_design("nylon")).sweep(GRID, Disk(92 * MM), f_max=4.0)) is None


def test_force_limit_excess_after_the_lift_off(past_lift_off):
    """f_max 9 N: the force crosses 9 N after the proximal lift-off, between two moving rows; the crossing is their
    linear interpolation (exact for the straight line through them, to round-off 1e-12 N)."""
    ex = force_limit_excess(past_lift_off, 9.0)
    assert ex is not None and ex.after_lift_off is not None and ex.after_lift_off.contact == "proximal"
    i = int(np.argmax(past_lift_off.force > 9.0))
    x, f = past_lift_off.x, past_lift_off.force
    assert x[i - 1] < ex.x < x[i]
    assert f[i - 1] + (ex.x - x[i - 1]) * (f[i] - f[i - 1]) / (x[i] - x[i - 1]) == pytest.approx(9.0, abs=1e-12)
    assert ex.peak_force == pytest.approx(16.4, abs=0.05)  # the walkthrough's figure
    assert force_limit_excess(past_lift_off, 20.0) is None
    summary = sweep_summary(past_lift_off, f_max=9.0)
    assert summary["f_max_n"] == 9.0 and summary["force_limit_exceeded"]["x_m"] == ex.x
    assert sweep_summary(past_lift_off)["force_limit_exceeded"] is None  # no limit given, none to exceed


def test_off_centre_overlap_names_the_offset(model):
    """A 92 mm disk fits the open gripper centred (76.8-96.5 mm) but not 5 mm off the centre line: the message
    blames the offset, not the size."""
    with pytest.raises(ObjectSizeError, match=r"5 mm off the centre line, overlaps the open gripper .* at that "
                                              r"offset.*centred, the same disk clears it"):
        model.sweep(GRID, Disk(92 * MM, center=(46 * MM, 5 * MM)))
    with pytest.raises(ObjectSizeError, match="even centred the disk overlaps it"):
        model.sweep(GRID, Disk(100 * MM, center=(50 * MM, 5 * MM)))
