"""Object diameter: the kinetostatic inverse, the III.E regression and the size file."""

from __future__ import annotations

import os

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError, ObjectSizeError
from sensgrip.estimation.size import (
    ONSET_MATCH_TOL,
    X_ZERO_REPEATABILITY,
    DiameterEstimate,
    SizeModel,
    diameter_from_model,
    diameter_from_regression,
    fit_size_model,
    extrapolation_note,
    model_onset,
    read_size_model,
    write_size_model,
)
from sensgrip.mechanics import GripperModel
from sensgrip.twin import scale_hinge_stiffness
from sensgrip.units import MM


@pytest.fixture(scope="module")
def gripper() -> GripperModel:
    return GripperModel(load_design("nylon"))


@pytest.mark.parametrize("d_mm", [82.0, 85.0, 88.0, 90.5, 92.0, 94.0, 96.0])
def test_model_inverse_recovers_the_diameter(gripper: GripperModel, d_mm: float) -> None:
    """The model's own exact onset inverts to its diameter.  Tolerance 1e-9 m: the secant stops
    when the onsets match to ONSET_MATCH_TOL (1e-10 m), times |dd/dX| <= 2.2 is 2.2e-10 m."""
    x = model_onset(gripper, d_mm * MM)
    est = diameter_from_model(x, 2e-6, gripper, model_sigma_x=0.0)
    assert est.method == "model"
    assert est.diameter == pytest.approx(d_mm * MM, abs=1e-9)
    assert abs(model_onset(gripper, est.diameter) - x) <= 10 * ONSET_MATCH_TOL


def test_model_inverse_uncertainty_is_the_slope_times_sigma(gripper: GripperModel) -> None:
    """sigma_d = |dd/dX| hypot(sigma_X, model_sigma_x); dd/dX checked by a central difference of
    exact onsets (0.1 mm step; the curve's curvature keeps that within 1e-3 relative)."""
    d, h = 91.0 * MM, 0.1 * MM
    slope_fd = 2 * h / (model_onset(gripper, d + h) - model_onset(gripper, d - h))
    est = diameter_from_model(model_onset(gripper, d), 3e-6, gripper, model_sigma_x=4e-6)
    assert est.sensitivity == pytest.approx(slope_fd, rel=1e-3)
    assert est.uncertainty == pytest.approx(abs(est.sensitivity) * 5e-6, rel=1e-12)
    default = diameter_from_model(model_onset(gripper, d), 3e-6, gripper)
    assert default.uncertainty == pytest.approx(abs(est.sensitivity) * np.hypot(3e-6, X_ZERO_REPEATABILITY), rel=1e-9)


def test_uniform_hinge_stiffness_does_not_move_the_onset(gripper: GripperModel) -> None:
    """A common factor on every hinge scales all spring torques: the free closing path and the
    touch are unchanged (to the event solver's precision, 1e-12 m)."""
    stiff = GripperModel(scale_hinge_stiffness(load_design("nylon"), 1.2))
    for d in (84.0 * MM, 92.0 * MM):
        assert model_onset(stiff, d) == pytest.approx(model_onset(gripper, d), abs=1e-12)


def test_model_inverse_refuses_an_onset_outside_the_graspable_range(gripper: GripperModel) -> None:
    with pytest.raises(ObjectSizeError, match="outside the model's proximal onsets"):
        diameter_from_model(-1.0 * MM, 1e-6, gripper)
    with pytest.raises(ObjectSizeError, match="graspable range"):
        diameter_from_model(10.5 * MM, 1e-6, gripper)


def test_a_reading_just_beyond_the_range_edge_extends_the_inverse(gripper: GripperModel) -> None:
    """A disk at the edge of the graspable range (96.4 mm touches at ~+0.02 mm) can read a little below the
    model's first onset: within EXTRAPOLATION_SIGMAS of its sigma the inverse is extended linearly from its
    end (its slope, its end point), said in ``beyond_range``; a reading 3 sigma further is refused."""
    from sensgrip.estimation.size import EXTRAPOLATION_SIGMAS, _onset_table

    table = _onset_table(gripper)
    x_end, d_end = float(table.onsets[-1]), float(table.diameters[-1])
    inside = diameter_from_model(x_end + 1e-9, 1e-5, gripper)
    assert inside.beyond_range == 0.0
    est = diameter_from_model(x_end - 20e-6, 10e-6, gripper, model_sigma_x=0.0)
    assert est.beyond_range == pytest.approx(20e-6, rel=1e-9)
    # the end's slope continues the exact inverse: the table's PCHIP end derivative against the secant of
    # exact solves just inside (measured 3.4e-8 relative; 1e-6 leaves room for another design's table)
    assert est.sensitivity == pytest.approx(inside.sensitivity, rel=1e-6)
    assert est.diameter == pytest.approx(d_end + est.sensitivity * (-20e-6), rel=1e-12)
    assert est.diameter > d_end and est.uncertainty == pytest.approx(abs(est.sensitivity) * 10e-6, rel=1e-12)
    with pytest.raises(ObjectSizeError, match=f"by more than {EXTRAPOLATION_SIGMAS:g} sigma"):
        diameter_from_model(x_end - 31e-6, 10e-6, gripper, model_sigma_x=0.0)


def test_no_onset_gives_no_number(gripper: GripperModel) -> None:
    for est in (diameter_from_model(None, None, gripper), diameter_from_regression(None, None, _line_model())):
        assert est.diameter is None and est.uncertainty is None


def test_estimate_validates() -> None:
    with pytest.raises(InputError, match="both be set or both be None"):
        DiameterEstimate(0.09, None, "model")
    with pytest.raises(InputError, match="method must be one of"):
        DiameterEstimate(0.09, 1e-5, "guess")


# -- regression ---------------------------------------------------------------------------------

def _line_model() -> SizeModel:
    x = np.array([2.0, 2.5, 3.0, 3.5]) * MM
    return fit_size_model(x, 0.097 - 1.9 * x + np.array([1, -1, -1, 1]) * 1e-6, design="nylon")


def test_regression_recovers_exact_coefficients() -> None:
    """Noise-free onsets on a known line: coefficients exact (1e-12 relative: the centred,
    scaled solve is well conditioned) and zero scatter."""
    x = np.array([1.0, 2.0, 3.0, 4.5]) * MM
    d = 0.0965 - 1.85 * x
    model = fit_size_model(x, d)
    assert model.coefficients == pytest.approx([0.0965, -1.85], rel=1e-12)
    assert model.residual_std == pytest.approx(0.0, abs=1e-15)
    est = diameter_from_regression(2.2 * MM, 0.0, model)
    assert est.diameter == pytest.approx(0.0965 - 1.85 * 2.2 * MM, rel=1e-12)


def test_beyond_calibration_is_the_distance_outside_the_calibration_readings() -> None:
    """0 inside the calibration onsets (2.0-3.5 mm), the distance to the nearer end outside them
    (exact: a difference of floats), and a clear error for a reading that is not a number."""
    model = _line_model()
    assert model.beyond_calibration(2.7 * MM) == 0.0
    assert model.beyond_calibration(2.0 * MM) == 0.0
    assert model.beyond_calibration(1.5 * MM) == pytest.approx(0.5 * MM, abs=1e-15)
    assert model.beyond_calibration(5.9 * MM) == pytest.approx(2.4 * MM, abs=1e-15)
    with pytest.raises(InputError, match="reading"):
        model.beyond_calibration(float("nan"))


def test_a_regression_estimate_says_how_far_it_extrapolates() -> None:
    """The estimate carries the reading's distance beyond the calibration onsets (2.0-3.5 mm), counted
    only past the reading's own 1-sigma (a reading at the edge is no extrapolation); the note words it
    in mm; a model estimate cannot carry it."""
    model = _line_model()
    inside = diameter_from_regression(2.7 * MM, 5e-6, model)
    at_edge = diameter_from_regression(3.504 * MM, 5e-6, model)  # 4 um beyond, within its 5 um sigma
    beyond = diameter_from_regression(1.5 * MM, 5e-6, model)
    assert inside.beyond_calibration == 0.0 and at_edge.beyond_calibration == 0.0
    assert beyond.beyond_calibration == pytest.approx(0.5 * MM, abs=1e-15)  # a difference of floats
    note = extrapolation_note(model, beyond)
    assert "the onset at 1.500 mm, 0.500 mm beyond its calibration disks' 2.000 to 3.500 mm" in note
    with pytest.raises(InputError, match="does not extrapolate"):
        extrapolation_note(model, inside)
    with pytest.raises(InputError, match="beyond_calibration is the regression's"):
        DiameterEstimate(0.09, 1e-5, "model", beyond_calibration=1e-3)
    with pytest.raises(InputError, match="beyond_calibration"):
        DiameterEstimate(0.09, 1e-5, "regression", beyond_calibration=-1e-3)


def test_regression_covariance_is_honest() -> None:
    """Seeded synthetic calibrations (3 disks x 4 runs, onset noise 5 um): over 400 fits the
    standardised errors of the prediction at a new disk have unit spread (0.85-1.15 covers the
    sampling error of 400 draws) and the coefficients scatter as their covariance says."""
    rng = np.random.default_rng(7)
    c0, c1 = 0.0966, -1.88
    d = np.repeat(np.array([90.0, 92.0, 94.0]) * MM, 4)
    x_true = (d - c0) / c1
    x_new = (88.5 * MM - c0) / c1
    z, slopes = [], []
    for _ in range(400):
        x = x_true + rng.normal(0.0, 5e-6, d.size)
        model = fit_size_model(x, d, np.full(d.size, 5e-6))
        x_obs = x_new + rng.normal(0.0, 5e-6)
        est = diameter_from_regression(x_obs, 5e-6, model)
        z.append((est.diameter - 88.5 * MM) / est.uncertainty)
        slopes.append(model.coefficients[1])
    assert 0.85 <= np.std(z) <= 1.15
    assert abs(np.mean(slopes) - c1) < 4 * np.std(slopes) / np.sqrt(400)


def test_regression_quadratic() -> None:
    """degree=2 recovers a known curvature exactly from noise-free onsets."""
    x = np.linspace(0.5, 9.5, 6) * MM
    d = 0.0965 - 2.1 * x + 40.0 * x**2
    model = fit_size_model(x, d, degree=2)
    assert model.coefficients == pytest.approx([0.0965, -2.1, 40.0], rel=1e-9)
    assert float(model.slope(1e-3)) == pytest.approx(-2.1 + 80.0e-3, rel=1e-9)


@pytest.mark.parametrize(("x", "d", "match"), [
    ([2e-3, 3e-3], [0.092, 0.090], "needs at least 3 onsets"),
    ([2e-3, 2.1e-3, 1.9e-3], [0.092, 0.092, 0.092], "diameters holds 1 distinct"),
    ([2e-3, 2e-3, 2e-3], [0.090, 0.092, 0.094], "onset_x holds 1 distinct"),
    ([2e-3, 3e-3, 4e-3], [0.092, 0.090], "one value per disk"),
    ([2e-3, 3e-3, float("nan")], [0.092, 0.090, 0.088], "every sample must be finite"),
    # the diameters in the reverse order of the onsets: a larger disk touched later is no closing gripper
    ([2e-3, 3e-3, 4e-3], [0.090, 0.092, 0.094], r"the fitted diameter rises with the onset \(dd/dX = \+2 m/m"),
])
def test_regression_refuses_degenerate_data(x: list[float], d: list[float], match: str) -> None:
    with pytest.raises(InputError, match=match):
        fit_size_model(x, d)


# -- size file --------------------------------------------------------------------------------------

def test_size_file_round_trip(tmp_path) -> None:
    model = fit_size_model(np.array([2.0, 2.4, 3.1, 3.5]) * MM, np.array([92.1, 91.3, 90.0, 89.1]) * MM,
                           np.full(4, 3e-6), design="nylon", source='logs "a.npz", b.npz')
    path = tmp_path / "size.toml"
    write_size_model(path, model)
    back = read_size_model(path)
    for name in ("coefficients", "covariance", "onset_x", "diameters", "onset_sigma"):
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name))  # repr() of floats is exact
    assert (back.residual_std, back.intrinsic_std, back.design, back.source) == (
        model.residual_std, model.intrinsic_std, model.design, model.source)
    assert os.listdir(tmp_path) == ["size.toml"]  # no temporary file left behind


@pytest.mark.parametrize(("text", "match"), [
    ("this is = = not toml", "not a valid TOML size file"),
    ('kind = "other"\n', "not a sensgrip size file"),
    ('kind = "sensgrip-size-model"\nversion = 1\n', "lacks the entry data"),
    ('kind = "sensgrip-size-model"\nversion = 9\n', "version must be one of 1, 2, 3, 4, got 9"),
])
def test_bad_size_files(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        read_size_model(path)


def _refused(path, text: str, old: str, new: str, match: str) -> None:
    """A size file with ``old`` edited to ``new`` is refused with ``match``."""
    assert old in text  # the edit takes
    path.write_text(text.replace(old, new))
    with pytest.raises(InputError, match=match):
        read_size_model(path)


def test_size_file_with_a_broken_entry(tmp_path) -> None:
    path = tmp_path / "size.toml"
    write_size_model(path, _line_model())
    text = path.read_text()
    _refused(path, text, "residual_std_m =", "residual_std_m_old =", "lacks the entry residual_std_m")
    _refused(path, text, "covariance = [[", "covariance = [[1.0, ", "entry covariance must be a rectangular array")
    _refused(path, text, "coefficients = [", "coefficients = [1.0, 2.0, 3.0, ",
             "coefficients must be 2 or 3 finite numbers")


# -- the model basis: the calibration disks on the model's curve ------------------------------------

def _shifted_onset(gripper: GripperModel, d: float) -> float:
    """A rig's onset: the model's, plus a 20 um reading zero, plus a creep share at the touch that
    falls by 20 um per mm of diameter (the twin: +104 um at 88 mm to -60 um at 95 mm)."""
    return model_onset(gripper, d) + 20e-6 - 0.02 * (d - 92.0 * MM)


def test_model_basis_extrapolates_where_the_line_cannot(gripper: GripperModel) -> None:
    """Fitted on 90-94 mm, read at 88 and 96 mm.  The line misses by ~0.1 mm there (the curve's
    dd/dX runs from -2.0 to -2.2 mm/mm); the model's curve under an affine map of X is exact for
    the zero, and the creep trend maps X affinely only to first order: within 6 um (measured 4 um;
    at 84 mm, 8 mm beyond the calibration, 16 um)."""
    dc = np.array([90.0, 91.0, 92.0, 93.0, 94.0]) * MM
    x = np.array([_shifted_onset(gripper, d) for d in dc])
    model = fit_size_model(x, dc, basis="model", gripper=gripper, design="nylon")
    line = fit_size_model(x, dc)
    assert model.basis == "model" and model.coefficients[1] == pytest.approx(1.0, abs=0.1)  # a1 near 1
    for d in (88.0 * MM, 96.0 * MM):
        xo = _shifted_onset(gripper, d)
        assert diameter_from_regression(xo, 0.0, model).diameter == pytest.approx(d, abs=6e-6)
        assert abs(diameter_from_regression(xo, 0.0, line).diameter - d) > 50e-6  # what the basis is for


def test_model_basis_slope_and_sigma_follow_the_model(gripper: GripperModel) -> None:
    """With the model's own onsets the map is the identity: a0 = 0, a1 = 1 (to the inverse's 1e-9 m),
    dd/dX is the model's sensitivity, and a new onset's sigma enters as |dd/dX| sigma_X."""
    dc = np.array([89.0, 91.0, 93.0, 95.0]) * MM
    x = np.array([model_onset(gripper, d) for d in dc])
    model = fit_size_model(x, dc, basis="model", gripper=gripper)
    assert model.coefficients == pytest.approx([0.0, 1.0], abs=1e-6)
    xo = model_onset(gripper, 92.0 * MM)
    est = diameter_from_regression(xo, 5e-6, model)
    inv = diameter_from_model(xo, 0.0, gripper, model_sigma_x=0.0)
    assert est.diameter == pytest.approx(92.0 * MM, abs=1e-8)
    assert est.sensitivity == pytest.approx(inv.sensitivity, rel=1e-6)
    # noise-free calibration: the coefficient and intrinsic terms vanish (below 1e-8 m), the onset's remains
    assert est.uncertainty == pytest.approx(abs(inv.sensitivity) * 5e-6, rel=1e-3)


def test_model_basis_size_file_round_trip(tmp_path, gripper: GripperModel) -> None:
    dc = np.array([90.0, 91.0, 92.0, 93.0, 94.0]) * MM
    x = np.array([_shifted_onset(gripper, d) for d in dc])
    model = fit_size_model(x, dc, np.full(dc.size, 3e-6), basis="model", gripper=gripper, design="nylon")
    path = tmp_path / "size.toml"
    write_size_model(path, model)
    text = path.read_text()
    assert 'basis = "model"' in text and "version = 2" in text
    back = read_size_model(path)  # the design loaded by its name
    assert back.basis == "model"
    xo = _shifted_onset(gripper, 88.0 * MM)
    a, b = diameter_from_regression(xo, 2e-6, model), diameter_from_regression(xo, 2e-6, back)
    assert (a.diameter, a.uncertainty) == pytest.approx((b.diameter, b.uncertainty), rel=1e-12)
    path.write_text(text.replace('basis = "model"\n', ""))
    with pytest.raises(InputError, match="lacks the entry basis"):
        read_size_model(path)
    path.write_text(text.replace('design = "nylon"', 'design = "no-such-design"'))
    with pytest.raises(InputError, match="needs its design 'no-such-design', which does not load"):
        read_size_model(path)


def test_model_basis_refuses_what_it_cannot_fit(gripper: GripperModel) -> None:
    x, d = np.array([2.0, 2.5, 3.0]) * MM, np.array([92.0, 91.0, 90.0]) * MM
    with pytest.raises(InputError, match="basis 'model' needs the design's GripperModel"):
        fit_size_model(x, d, basis="model")
    with pytest.raises(InputError, match=r"d = D_m\(a0 \+ a1 X\) \(two coefficients\), got degree 2"):
        fit_size_model(np.r_[x, 3.5 * MM], np.r_[d, 89.0 * MM], basis="model", gripper=gripper, degree=2)
    with pytest.raises(InputError, match="basis must be one of"):
        fit_size_model(x, d, basis="spline")


# -- (a'') both fingers' touches --------------------------------------------------------------------

def _placed_touches(rng: np.random.Generator, n: int, lag: float, shift: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centred-disk touches X_c of n disks, and the two fingers' touches with a lateral placement that
    moves them apart by +-shift (random per disk) and a print lag ``lag`` of the second finger."""
    xc = np.linspace(2.0, 3.6, n) * MM
    p = rng.normal(0.0, shift, n)
    return xc, xc - p, xc + lag + p


def test_finger_mean_cancels_a_placement_the_first_touch_carries() -> None:
    """Diameters exact on the centred touch; placement moves the fingers' touches oppositely: the
    mean's regression fits exactly (residual at round-off), the first touch's carries the placement."""
    rng = np.random.default_rng(5)
    xc, x1, x2 = _placed_touches(rng, 6, lag=0.8 * MM, shift=20e-6)
    d = 0.0955 - 2.0 * xc  # -2 mm/mm, the nylon design's slope
    first = fit_size_model(x1, d)
    mean = fit_size_model(x1, d, predictor="finger_mean", second_x=x2)
    assert mean.residual_std < 1e-12  # exact data: only round-off (1e-12 m, 1e-9 of the diameters)
    assert first.residual_std > 10e-6  # 2 mm/mm x 20 um of placement: ~40 um rms, far above 10 um
    np.testing.assert_allclose(mean.onset_x, 0.5 * (x1 + x2), rtol=0, atol=0)
    # the lag line: a constant 0.8 mm lag plus the placement's 2 p, which no line in x1 explains
    l0, l1 = mean.finger_lag
    assert abs(l0 + l1 * 2.8 * MM - 0.8 * MM) < 3 * mean.finger_lag_std
    assert 10e-6 < mean.finger_lag_std < 100e-6  # 2 p with p ~ 20 um: tens of um


def test_finger_mean_reading_with_and_without_the_second_touch() -> None:
    rng = np.random.default_rng(6)
    xc, x1, x2 = _placed_touches(rng, 5, lag=0.8 * MM, shift=10e-6)
    model = fit_size_model(x1, 0.0955 - 2.0 * xc, np.full(5, 2e-6), predictor="finger_mean", second_x=x2,
                           second_sigma=np.full(5, 4e-6))
    x, s, from_lag = model.reading((2.5 * MM, 3e-6), (3.3 * MM, 4e-6))
    assert (x, from_lag) == (pytest.approx(2.9 * MM, abs=1e-15), False)
    assert s == pytest.approx(0.5 * np.hypot(3e-6, 4e-6), rel=1e-12)  # independent breakpoints: halved in quadrature
    x, s, from_lag = model.reading((2.5 * MM, 3e-6), None)
    l0, l1 = model.finger_lag
    assert from_lag and x == pytest.approx(2.5 * MM + 0.5 * (l0 + l1 * 2.5 * MM), abs=1e-15)
    assert s >= 0.5 * model.finger_lag_std  # the lag's scatter (the placement) is in the sigma
    assert model.reading(None, (3.3 * MM, 4e-6)) == (None, None, False)
    # the first-touch model ignores a second touch
    plain = fit_size_model(x1, 0.0955 - 2.0 * xc)
    assert plain.reading((2.5 * MM, 3e-6), (3.3 * MM, 4e-6)) == (2.5 * MM, 3e-6, False)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"predictor": "finger_mean"}, "needs second_x"),
    ({"predictor": "finger_mean", "second_x": [2.1e-3, 2.6e-3, 3.2e-3, 3.5e-3]}, r"disk 3: first .* second"),
    ({"second_x": [2.9e-3, 3.3e-3, 3.9e-3, 4.4e-3]}, "belong to predictor 'finger_mean'"),
    ({"predictor": "last"}, "predictor must be one of"),
])
def test_finger_mean_refuses_what_it_cannot_fit(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        fit_size_model(np.array([2.0, 2.5, 3.1, 3.6]) * MM, np.array([92.0, 91.0, 90.0, 89.0]) * MM, **kwargs)


def test_finger_mean_size_file_round_trip(tmp_path) -> None:
    rng = np.random.default_rng(7)
    xc, x1, x2 = _placed_touches(rng, 5, lag=0.8 * MM, shift=10e-6)
    model = fit_size_model(x1, 0.0955 - 2.0 * xc, np.full(5, 2e-6), predictor="finger_mean", second_x=x2,
                           design="nylon")
    path = tmp_path / "size.toml"
    write_size_model(path, model)
    text = path.read_text()
    assert "version = 3" in text and 'predictor = "finger_mean"' in text
    back = read_size_model(path)
    assert (back.predictor, back.finger_lag, back.finger_lag_std) == (model.predictor, model.finger_lag,
                                                                       model.finger_lag_std)  # repr() is exact
    np.testing.assert_array_equal(back.onset_x, model.onset_x)
    broken = tmp_path / "broken.toml"
    _refused(broken, text, 'predictor = "finger_mean"\n', "", "lacks the entry predictor")
    _refused(broken, text, "finger_lag_std_m", "lag_std", "lacks the entry finger_lag_std_m")
    _refused(broken, text, "finger_lag = [", "finger_lag = [1.0, ", "needs finger_lag, two finite numbers")
    with pytest.raises(InputError, match="finger_lag and finger_lag_std belong to predictor 'finger_mean'"):
        SizeModel(coefficients=model.coefficients, covariance=model.covariance, residual_std=1e-6,
                  intrinsic_std=0.0, onset_x=x1, diameters=model.diameters, onset_sigma=np.zeros(5),
                  finger_lag=(1e-3, 0.0))


@pytest.mark.parametrize("predictor", ["first_onset", "finger_mean"])
def test_relaxed_frame_size_file_round_trip(tmp_path, predictor: str) -> None:
    """A model fitted on relaxed touches names its frame (format version 4, with its basis and predictor); the
    frame reads back, every older version reads as the reading frame, a version-4 file without it is refused
    and an unknown frame is refused by name."""
    rng = np.random.default_rng(9)
    xc, x1, x2 = _placed_touches(rng, 5, lag=0.8 * MM, shift=10e-6)
    extra = {"second_x": x2} if predictor == "finger_mean" else {}
    model = fit_size_model(x1, 0.0955 - 2.0 * xc, np.full(5, 2e-6), predictor=predictor, frame="relaxed",
                           design="nylon", **extra)
    path = tmp_path / "size.toml"
    write_size_model(path, model)
    text = path.read_text()
    assert "version = 4" in text and 'frame = "relaxed"' in text and f'predictor = "{predictor}"' in text
    back = read_size_model(path)
    assert (back.frame, back.predictor, back.finger_lag) == ("relaxed", predictor, model.finger_lag)
    np.testing.assert_array_equal(back.onset_x, model.onset_x)
    _refused(tmp_path / "broken.toml", text, 'frame = "relaxed"\n', "", "lacks the entry frame")
    _refused(tmp_path / "broken.toml", text, 'frame = "relaxed"', 'frame = "warm"', "frame must be one of")
    write_size_model(path, fit_size_model(x1, 0.0955 - 2.0 * xc, np.full(5, 2e-6), predictor=predictor, **extra))
    assert "frame" not in path.read_text() and read_size_model(path).frame == "reading"  # versions 1-3 unchanged


def test_diameter_from_regression_reads_the_touches_as_the_model_says() -> None:
    """A finger-mean model given both touches reads their mean, given the first only its lag line;
    a first-onset model ignores a second touch; a malformed second touch is refused."""
    rng = np.random.default_rng(8)
    xc, x1, x2 = _placed_touches(rng, 5, lag=0.8 * MM, shift=10e-6)
    mean = fit_size_model(x1, 0.0955 - 2.0 * xc, predictor="finger_mean", second_x=x2)
    both = diameter_from_regression(2.5 * MM, 3e-6, mean, second=(3.3 * MM, 4e-6))
    assert both.onset_x == pytest.approx(2.9 * MM, abs=1e-15)
    one = diameter_from_regression(2.5 * MM, 3e-6, mean)
    assert one.onset_x == pytest.approx(mean.reading((2.5 * MM, 3e-6), None)[0], abs=1e-15)
    plain = fit_size_model(x1, 0.0955 - 2.0 * xc)
    assert diameter_from_regression(2.5 * MM, 3e-6, plain, second=(3.3 * MM, 4e-6)).onset_x == 2.5 * MM
    with pytest.raises(InputError, match=r"second must be \(X, sigma\)"):
        diameter_from_regression(2.5 * MM, 3e-6, mean, second=3.3 * MM)
    with pytest.raises(InputError, match=r"second\[1\]"):
        diameter_from_regression(2.5 * MM, 3e-6, mean, second=(3.3 * MM, -1.0))
