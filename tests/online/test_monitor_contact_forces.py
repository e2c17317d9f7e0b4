"""The monitor's contact forces against the twin's truth at the end of a controller grasp's hold, and what the
estimate says it assumes (``model``, ``valid``; sensgrip.online.monitor module notes, "Contact forces").

The twin's default imperfections: the left finger is rotated and touches ~0.8 mm of slider travel after
the right one (the leading finger, the one the estimate stands for), the hinges are 1.2x the model's.
"""

from __future__ import annotations

import math

import pytest

from sensgrip.design.loader import load_design
from sensgrip.estimation.pose import ONSET_SYSTEMATIC_SIGMA
from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
from sensgrip.online.monitor import Monitor
from sensgrip.twin.simulate import TwinConfig
from sensgrip.twin.stepper import StepTwin
from sensgrip.units import MM


class _ReadingMonitor(Monitor):
    """Remembers the sample at which the controller read the contact forces (the end of the hold)."""

    def contact_forces(self):  # type: ignore[override]
        self.read_at = self.samples - 1
        return super().contact_forces()


def _grasp(calibration, gripper, diameter: float, force: float) -> tuple[dict, tuple[float, float]]:
    """The report's contact forces and the right (leading) finger's true proximal / distal force there [N]."""
    twin = StepTwin(TwinConfig(load_design("nylon")), diameter, seed=3, initial_current=-0.5)
    monitor = _ReadingMonitor(grasp_monitor_config(calibration, gripper))
    report = run_grasp(twin, monitor, GraspSettings(force=force))
    assert report.contact_forces is not None
    log, j = twin.log(), monitor.read_at
    return report.contact_forces, (float(log.ground_truth("true_f_proximal_n")[j]),
                                   float(log.ground_truth("true_f_distal_n")[j]))


@pytest.fixture(scope="module")
def half_92(calibration, gripper):
    """92 mm at 2 N: both fingers in half contact at the end of the hold."""
    return _grasp(calibration, gripper, 92.0 * MM, 2.0)


@pytest.fixture(scope="module")
def full_95(calibration, gripper):
    """95 mm at 3.5 N: the leading finger locked (full contact confirmed), the lagging one in half contact."""
    return _grasp(calibration, gripper, 95.0 * MM, 3.5)


def test_contact_forces_say_what_they_assume(half_92):
    """The dict keeps its forces and adds the model, the validity and the lag and hinge factor it used; the
    lag is the measured width of transition region I (the twin's ~0.8 mm; 0.6-1.0 mm allows the detector's
    and the twin's seed-to-seed spread, benchmarks/monitor_contact_forces.py)."""
    cf, _ = half_92
    for key in ("proximal", "distal", "proximal_sigma", "distal_sigma"):
        assert math.isfinite(cf[key])
    assert isinstance(cf["model"], str) and "leading finger" in cf["model"]
    assert cf["valid"] is True and cf["why"] == ""
    assert cf["finger_delay_source"] == "transition_region_i"
    assert 0.6 * MM <= cf["finger_delay_m"] <= 1.0 * MM
    assert cf["finger_delay_sigma_m"] > 0.0
    assert 1.0 < cf["hinge_scale"] < 1.4  # the twin's 1.2, read at this X (relaxed hinges read it lower)


def test_half_contact_force_is_within_its_stated_sigma(half_92):
    """The leading finger's proximal force within 2 stated sigma of the truth (the symmetric model stated
    0.6 % and was 2-3 % low: 3-4 sigma off on this grasp); its distal phalanx is free: the distal reading is
    the weight of a lock the detector did not see (the model's lies ~4 of its sigma ahead: a weight of ~5e-5)
    times the split it would carry, below 1 uN against a proximal force near 1 N."""
    cf, (p_true, d_true) = half_92
    assert d_true == 0.0 and 0.0 <= cf["distal"] < 1e-6
    assert abs(cf["proximal"] - p_true) <= 2.0 * cf["proximal_sigma"], (cf, p_true)


def test_full_contact_forces_follow_the_leading_finger(full_95):
    """With a lagging finger the leading one carries far more than half of F^ once it locks: the symmetric
    model read its distal force ~48 % low (1.2 N against 2.35 N).  With the measured lag and the hinge factor
    read at the lock both are within 2 stated sigma, the distal within 3 % (the benchmark's worst at 3.5 N,
    with margin for the seed)."""
    cf, (p_true, d_true) = full_95
    assert abs(cf["distal"] - d_true) <= 0.03 * d_true, (cf, d_true)
    assert abs(cf["distal"] - d_true) <= 2.0 * cf["distal_sigma"], (cf, d_true)
    assert abs(cf["proximal"] - p_true) <= 2.0 * cf["proximal_sigma"], (cf, p_true)
    assert cf["valid"] is True and cf["finger_delay_source"] == "transition_region_i"


def test_the_lag_sigma_counts_both_ends_of_region_i(full_95):
    """The lag is region I's width, and both its ends are located kinks each carrying at least the
    detector's systematic sigma: its sigma is their quadrature sum (PoseResult.transition_width, the one
    the offline analysis reads), so at least sqrt(2) of that floor.  The monitor once took the end's
    sigma alone (6.4 um on this grasp)."""
    cf, _ = full_95
    assert cf["finger_delay_source"] == "transition_region_i"
    assert cf["finger_delay_sigma_m"] >= math.sqrt(2.0) * ONSET_SYSTEMATIC_SIGMA


def test_an_unseen_lock_is_marked_not_valid(calibration, gripper):
    """95 mm at 2 N: the leading finger locks, but no full-contact onset is confirmed before the hold ends; the
    split between its phalanges is not known, and the estimate says so instead of a number to trust (the old
    one read the distal force 0.41 +- 0.08 N where the truth was 0.70 N)."""
    cf, (_, d_true) = _grasp(calibration, gripper, 95.0 * MM, 2.0)
    assert d_true > 0.0  # the twin's leading finger is locked
    assert cf["valid"] is False and "lock" in cf["why"]


def test_fingers_that_touch_together_read_their_lag_from_the_slope(calibration, gripper):
    """Both fingers printed alike (no region I: no second touch to locate), 88 mm at 2 N: the lag is offline's
    unseen rule, narrowed by F^'s slope either side of the touch (contact_forces.unseen_lag) to [0, 2 m + 0.15 mm],
    m two of the onset's sigma.  Uniform over the travel (the rule before) it read 1.0-1.3 +- 0.6-0.7 mm and the
    leading proximal force +6.7 to +7.1 % at a 7-9 % sigma (86 / 88 / 90 mm, this seed); now 0.09-0.19 +-
    0.05-0.11 mm and +2.4 to +3.4 % at 2.0-2.2 %.  Bounds: a lag below 0.25 mm (a quarter of the old one), the
    proximal force within 2 stated sigma."""
    import dataclasses

    cfg = TwinConfig(load_design("nylon"))
    cfg = dataclasses.replace(cfg, imperfections=dataclasses.replace(cfg.imperfections, finger_onset_spread=0.0))
    twin = StepTwin(cfg, 88.0 * MM, seed=3, initial_current=-0.5)
    monitor = _ReadingMonitor(grasp_monitor_config(calibration, gripper))
    report = run_grasp(twin, monitor, GraspSettings(force=2.0))
    cf, log, j = report.contact_forces, twin.log(), monitor.read_at
    right, left = log.ground_truth("true_f_proximal_n"), log.ground_truth("true_f_proximal_l_n")
    truth = float((right if (right > 0).argmax() <= (left > 0).argmax() else left)[j])  # the leading finger
    assert cf["finger_delay_source"] == "unseen" and 0.0 < cf["finger_delay_m"] < 0.25 * MM
    assert abs(cf["proximal"] - truth) <= 2.0 * cf["proximal_sigma"], (cf, truth)
