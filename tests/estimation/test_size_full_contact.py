"""The model's inverse at the full-contact (distal) onset, the combination with the proximal one, and analyze's use of both."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError, ObjectSizeError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.size import (
    DiameterEstimate,
    combined_diameter,
    diameter_from_model,
    model_onset,
    onset_range,
)
from sensgrip.experiments import Grasp, run
from sensgrip.mechanics import Disk, GripperModel
from sensgrip.units import MM, UM

#: the twin's disk (3e4 N/m) against its 1.2x hinges, as the nominal model sees it [N/m]
TWIN_DISK = 2.5e4


@pytest.fixture(scope="module")
def gripper() -> GripperModel:
    return GripperModel(load_design("nylon"))


def _distal_gap(gripper: GripperModel, disk: Disk, x: float) -> float:
    """The smallest distal gap of either finger at X, from an independent fine sweep [m]."""
    result = gripper.sweep(np.linspace(0.0, x, 101), disk)
    cols = [c.index for c in result.contacts if c.role == "distal"]
    return float(np.min(result.gap[-1][:, cols]))


@pytest.mark.parametrize("d_mm", [89.0, 92.0, 95.0])
def test_rigid_distal_onset_is_where_the_distal_gap_closes(gripper: GripperModel, d_mm: float) -> None:
    """Rigid disk: 0.5 um before the model's distal onset the distal phalanx is still clear of the disk
    (gap > 0), and the sweep locks there (a rigid grasp stops the slider).  0.5 um: half an encoder count."""
    x = model_onset(gripper, d_mm * MM, "distal")
    assert model_onset(gripper, d_mm * MM) < x  # the proximal phalanx first
    assert _distal_gap(gripper, Disk(d_mm * MM), x - 0.5 * UM) > 0.0
    swept = gripper.sweep(np.linspace(0.0, gripper.design.slider.stroke, 201), Disk(d_mm * MM))
    lock = [e.x for e in swept.events if e.kind == "lock"]
    assert lock and min(lock) == pytest.approx(x, abs=1e-9)  # the event solver's precision, another grid


@pytest.mark.parametrize("d_mm", [89.0, 92.0, 95.0])
def test_compliant_distal_onset_is_the_gap_zero_on_the_exact_sweep(gripper: GripperModel, d_mm: float) -> None:
    """Compliant disk: the distal gap changes sign across the onset +-0.5 um on an independent sweep
    (101 grid points, another path to X), and the onset is earlier than on the rigid disk, the proximal
    phalanx being pressed into it."""
    disk = Disk(d_mm * MM, stiffness=TWIN_DISK)
    x = model_onset(gripper, d_mm * MM, "distal", contact_stiffness=TWIN_DISK)
    assert _distal_gap(gripper, disk, x - 0.5 * UM) > 0.0 > _distal_gap(gripper, disk, x + 0.5 * UM)
    assert abs(_distal_gap(gripper, disk, x)) < 1e-9  # Brent to 1e-10 m of X; |dgap/dX| < 1
    assert x < model_onset(gripper, d_mm * MM, "distal")


def test_indentation_shift_scales_with_the_compliance(gripper: GripperModel) -> None:
    """The distal onset moves by ~c F_p / k (the proximal indentation): doubling k halves the shift
    (within 10 %: the 1 um quadratic transition of the penalty law adds a part that does not scale),
    and a near-rigid disk (1e8 N/m) is within 0.1 um of the rigid onset."""
    d = 90.0 * MM
    rigid = model_onset(gripper, d, "distal")
    soft = model_onset(gripper, d, "distal", contact_stiffness=TWIN_DISK) - rigid
    stiff = model_onset(gripper, d, "distal", contact_stiffness=2 * TWIN_DISK) - rigid
    assert soft < stiff < 0.0
    assert soft / stiff == pytest.approx(2.0, rel=0.1)
    assert abs(model_onset(gripper, d, "distal", contact_stiffness=1e8) - rigid) < 0.1 * UM
    # the proximal touch is at zero penetration: the disk's stiffness does not move it
    assert model_onset(gripper, d, "proximal", contact_stiffness=TWIN_DISK) == model_onset(gripper, d)


@pytest.mark.parametrize("stiffness", [None, TWIN_DISK])
@pytest.mark.parametrize("d_mm", [88.5, 91.0, 94.0, 96.0])
def test_distal_inverse_recovers_the_diameter(gripper: GripperModel, d_mm: float, stiffness: float | None) -> None:
    """The model's own distal onset inverts to its diameter.  1e-9 m: the secant stops at onsets
    matching to 1e-10 m, times |dd/dX| ~ 1."""
    x = model_onset(gripper, d_mm * MM, "distal", contact_stiffness=stiffness)
    est = diameter_from_model(x, 2e-6, gripper, contact="distal", contact_stiffness=stiffness, model_sigma_x=0.0)
    assert est.diameter == pytest.approx(d_mm * MM, abs=1e-9)
    assert est.contact == "distal" and est.label == "model:distal"
    assert est.uncertainty == pytest.approx(abs(est.sensitivity) * 2e-6, rel=1e-12)


def test_distal_onset_moves_about_half_as_much_per_diameter(gripper: GripperModel) -> None:
    """Why the full-contact onset: |dd/dX| there is about half the proximal one's (92 mm: 1.0 against
    2.1 mm/mm), so an onset error costs half the diameter."""
    x_p, x_d = model_onset(gripper, 92.0 * MM), model_onset(gripper, 92.0 * MM, "distal")
    g_p = diameter_from_model(x_p, 0.0, gripper).sensitivity
    g_d = diameter_from_model(x_d, 0.0, gripper, contact="distal").sensitivity
    assert g_p < 0 and g_d < 0
    assert 0.4 < g_d / g_p < 0.6


def test_distal_range_starts_where_the_distal_phalanx_reaches_the_end_of_the_stroke(gripper: GripperModel) -> None:
    """The smallest disk of the distal inverse is touched at the end of the stroke (within 5 um: 1 um of
    diameter inset at |dX/dd| ~ 1.2), and lies inside the proximal range."""
    d_lo, d_hi = onset_range(gripper, "distal")
    p_lo, p_hi = onset_range(gripper)
    assert p_lo < d_lo < d_hi == p_hi
    stroke = gripper.design.slider.stroke
    assert 0.0 <= stroke - model_onset(gripper, d_lo, "distal") < 5 * UM


def test_out_of_range_disks_and_onsets_are_refused(gripper: GripperModel) -> None:
    with pytest.raises(ObjectSizeError, match=r"distal phalanx of design 'nylon' does not touch a 85 mm disk"):
        model_onset(gripper, 85.0 * MM, "distal")
    with pytest.raises(ObjectSizeError, match="outside the model's distal onsets .* the range of disks its distal "
                                              "phalanx reaches"):
        diameter_from_model(10.5 * MM, 1e-6, gripper, contact="distal")
    with pytest.raises(ObjectSizeError, match="outside the model's distal onsets"):
        diameter_from_model(0.5 * MM, 1e-6, gripper, contact="distal")
    with pytest.raises(InputError, match="contact must be one of 'distal', 'proximal', got 'middle'"):
        diameter_from_model(5.0 * MM, 1e-6, gripper, contact="middle")
    with pytest.raises(InputError, match="contact_stiffness must be"):
        model_onset(gripper, 92.0 * MM, "distal", contact_stiffness=-1.0)


def test_combination_is_the_inverse_variance_mean_with_the_correlation() -> None:
    """Uncorrelated: weights 1/v (v = 1, 4 um^2: 0.8 / 0.2, variance 0.8).  With the covariance equal to
    the smaller variance the other estimate adds nothing: the weight is 1 and the variance that of the
    better one (BLUE algebra, exact to round-off)."""
    a = DiameterEstimate(92.000e-3, 1e-6, "model", contact="proximal")
    b = DiameterEstimate(92.010e-3, 2e-6, "model", contact="distal")
    c = combined_diameter(a, b)
    assert c.diameter == pytest.approx(0.8 * a.diameter + 0.2 * b.diameter, abs=1e-15)
    assert c.uncertainty == pytest.approx(np.sqrt(0.8) * 1e-6, rel=1e-12)
    assert c.contact == "proximal+distal" and c.label == "model:proximal+distal"
    same = combined_diameter(a, b, covariance=1e-12)
    assert same.diameter == pytest.approx(a.diameter, abs=1e-15)
    assert same.uncertainty == pytest.approx(1e-6, rel=1e-9)
    with pytest.raises(InputError, match="correlation of 1.5; it must lie strictly inside"):
        combined_diameter(a, b, covariance=3e-12)
    with pytest.raises(InputError, match="first must be a model DiameterEstimate"):
        combined_diameter(DiameterEstimate(0.092, 1e-6, "regression"), b)
    with pytest.raises(InputError, match="a regression estimate has none"):
        DiameterEstimate(0.092, 1e-6, "regression", contact="distal")


# -- analyze ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


def test_analyze_reads_the_full_contact_onset_when_the_grasp_locks(calibration, twin_backend, gripper) -> None:
    """A 94 mm grasp locks on the twin: the model diameter is the full-contact onset's, the proximal one
    kept beside it; its sigma is below the proximal one's (half the dd/dX, the same reading zero) and
    the estimate is within 3 of its sigmas of the twin's effective diameter (the benchmark's coverage
    is 100 % at 2 sigma over 160 logs)."""
    log = run(Grasp(diameter=94.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, calibration, design=gripper)
    d, p = res.diameter, res.diameter_proximal
    assert d is res.diameter_distal and d.label == "model:distal"
    assert p.contact == "proximal"
    assert d.uncertainty < p.uncertainty
    eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
    assert abs(d.diameter - eff) < 3 * d.uncertainty
    assert not any("proximal onset alone" in n for n in res.notes)
    # the contact forces were computed at the diameter reported
    assert res.contact_forces is not None


def test_analyze_falls_back_to_the_proximal_onset_without_full_contact(calibration, twin_backend, gripper) -> None:
    """A 90 mm grasp of the thesis's current amplitude stops before the distal phalanx touches: the
    proximal onset alone, and the notes say so."""
    log = run(Grasp(diameter=90.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, calibration, design=gripper)
    assert res.diameter is res.diameter_proximal and res.diameter.label == "model:proximal"
    assert res.diameter_distal is None
    assert any(n == "no clamping full-contact onset detected: the model's diameter reads the proximal onset alone"
               for n in res.notes)


def test_analyze_falls_back_when_the_branch_gives_no_stiffness(monkeypatch, calibration, twin_backend,
                                                               gripper) -> None:
    """A grasp that locks but whose full-contact branch gives no fit (too little indentation to tell from
    the noise) has no disk stiffness and relaxation weight to read the lock with: the proximal onset,
    and the note says why."""
    import sensgrip.estimation.analyze as analyze_module

    monkeypatch.setattr(analyze_module, "fit_full_contact_branch", lambda *args, **kwargs: None)
    log = run(Grasp(diameter=94.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, calibration, design=gripper)
    assert res.diameter is res.diameter_proximal and res.diameter.label == "model:proximal"
    assert res.diameter_distal is None
    assert ("the full-contact branch gave no disk stiffness and relaxation weight: the model's diameter reads the "
            "proximal onset alone") in res.notes


def test_analyze_reports_the_proximal_onset_when_the_lock_is_less_certain(monkeypatch, calibration, twin_backend,
                                                                          gripper) -> None:
    """A lock reached only at the end of the current range can give a full-contact diameter with a wider
    sigma than the proximal one (stress twin seed 21, 91 mm: 0.104 mm): the estimate with the smaller
    stated sigma is reported, the other kept beside it, and the note says so.  Forced here by widening
    the full-contact estimate's sigma to 10x the proximal one's."""
    import dataclasses

    import sensgrip.estimation.analyze as analyze_module

    real = analyze_module._full_contact_diameter

    def widened(*args, **kwargs):
        d = real(*args, **kwargs)
        return None if d is None else dataclasses.replace(d, uncertainty=1e-3)

    monkeypatch.setattr(analyze_module, "_full_contact_diameter", widened)
    log = run(Grasp(diameter=94.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, calibration, design=gripper)
    assert res.diameter is res.diameter_proximal and res.diameter.label == "model:proximal"
    assert res.diameter_distal is not None and res.diameter_distal.uncertainty == 1e-3
    assert any("is less certain than the proximal onset's" in n and "the proximal one is reported" in n
               for n in res.notes)
