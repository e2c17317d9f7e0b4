"""The encoder's periodic reading error fitted on a free path through F^'s own response, and the first
touch moved to where it lies on the corrected reading (sensgrip.estimation.reading_error; the pose
module's "The reading's own error")."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import InputError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import read_calibration
from sensgrip.estimation.pose import ONSET_SYSTEMATIC_SIGMA, Path, Pose, detect_contact_onsets, label_paths, path_runs
from sensgrip.estimation.reading_error import (
    BIN_STEP,
    CorrectedStretch,
    ReadingError,
    columns,
    corrected_stretch,
    fit_reading_error,
)
from sensgrip.experiments import Grasp, run

MM = 1e-3
UM = 1e-6
PERIODS = (0.25 * MM, 0.125 * MM)  # [m] the scale's two lines (the twin's and the thesis's, Fig. 13)
DATA = FilePath(__file__).resolve().parents[1] / "data"


def _free_path(coef: np.ndarray, beta: float, *, seed: int = 0, n: int = 8001):
    """A 2 mm free path: F^ = T(X) + sum_j c_j (B[phi_j] - k phi_j) + 0.2 mN of noise, with T a cubic
    (k = T'), a current rising along it, and F^'s response B[phi] = beta phi (a static response: eq 19's
    K_f' I - K less nothing).  Returns F^ [N], X [m], I [A], the response columns and the true e [m]."""
    rng = np.random.default_rng(seed)
    x = np.linspace(3.0 * MM, 5.0 * MM, n)
    f = 0.3 + 170.0 * (x - 3.0 * MM) + 2.0e4 * (x - 3.0 * MM) ** 2
    k = 170.0 + 4.0e4 * (x - 3.0 * MM)
    i = 0.5 + 100.0 * (x - 3.0 * MM)
    phi = columns(x, i, PERIODS)
    response = beta * phi
    force = f + (response - k[:, None] * phi) @ coef + rng.normal(0.0, 0.2e-3, n)
    return force, x, i, response, phi @ coef


COEF = np.array([0.0, 2.0 * UM, 3.0 * UM, 6.0 * UM])  # [m/A] (cos, sin) per line


@pytest.mark.parametrize("beta", [0.0, -650.0, 400.0])
def test_the_fit_recovers_the_error_whatever_f_hat_s_own_response(beta):
    # beta 0: F^ blind to the error (the thesis's speed on the twin, where the dynamics term cancels eq 19's
    # -K e); -650 N/m: eq 19's static response; +400: the dynamics term's over a faster pass
    force, x, i, response, e = _free_path(COEF, beta)
    fit = fit_reading_error(force, x, i, response, PERIODS)
    z = (fit.coefficients - COEF) / np.sqrt(np.diag(fit.covariance))
    # |z| < 4 for four estimates whose stated sigma holds the noise (chance ~2.5e-4 of a false failure)
    assert np.max(np.abs(z)) < 4.0
    # the error itself to a small fraction of its ~7 um peak
    assert np.max(np.abs(fit.error(x, i) - e)) < 0.5 * UM
    assert np.all(fit.error_sigma(x, i) > 0.0)


def test_ignoring_f_hat_s_response_misreads_the_error():
    # the model's reason to carry B: with eq 19's static response in F^ and the fit told it is zero, the
    # error reads scaled by k / (k - beta), here about a fifth: the mapping alone is not the bend
    force, x, i, response, e = _free_path(COEF, -650.0)
    blind = fit_reading_error(force, x, i, np.zeros_like(response), PERIODS)
    assert np.max(np.abs(blind.error(x, i) - e)) > 2.0 * UM


def test_the_fit_does_not_depend_on_the_sampling_rate():
    force, x, i, response, _ = _free_path(COEF, -650.0, n=16001)
    fine = fit_reading_error(force, x, i, response, PERIODS)
    coarse = fit_reading_error(force[::4], x[::4], i[::4], response[::4], PERIODS)
    # one stretch on one 2 um grid: the coarse log's quarter of the samples doubles its noise; the estimates
    # agree within twice the coarse one's 1-sigma
    sigma = np.sqrt(np.diag(coarse.covariance))
    assert np.max(np.abs(fine.coefficients - coarse.coefficients) / sigma) < 2.0


@pytest.mark.parametrize(("edit", "match"), [
    (lambda f, x, i, r: (f, x[:-1], i, r, PERIODS), "one length"),
    (lambda f, x, i, r: (f, x, i, r[:, :3], PERIODS), "one length"),
    (lambda f, x, i, r: (f, x, i, r, (0.125 * MM, -1.0)), "periods must be"),
    (lambda f, x, i, r: (f, x, i, r[:, :0], ()), "periods must be"),
    (lambda f, x, i, r: (f, x, 0.0 * i, r, PERIODS), "current is zero"),
    (lambda f, x, i, r: (f[:300], x[:300], i[:300], r[:300], PERIODS), "less than 4 periods"),
    (lambda f, x, i, r: (np.where(np.arange(f.size) == 7, np.nan, f), x, i, r, PERIODS), "force must be finite"),
])
def test_a_fit_it_cannot_make_is_refused_with_the_reason(edit, match):
    force, x, i, response, _ = _free_path(COEF, 0.0)
    with pytest.raises(InputError, match=match):
        fit_reading_error(*edit(force, x, i, response))


def test_a_reading_error_refuses_coefficients_of_the_wrong_shape():
    with pytest.raises(InputError, match="coefficients must be 4 finite values"):
        ReadingError(periods=PERIODS, coefficients=np.zeros(3), covariance=np.zeros((3, 3)), residual_rms=0.0)


def _kinked_log(passes: int = 3):
    """Clamping and releasing passes over one kink at 2 mm, no noise (the pose hook's plumbing)."""
    x = np.linspace(0.0, 4.0 * MM, 4001)
    f = 200.0 * x + 300.0 * np.clip(x - 2.0 * MM, 0.0, None)
    xx = np.concatenate([x, x[::-1]] * passes)
    ff = np.concatenate([f, f[::-1]] * passes)
    return np.arange(xx.size) * 1e-3, ff, xx


def test_the_pose_moves_the_first_touch_onto_the_corrected_reading_and_holds_the_move():
    t, f, x = _kinked_log()
    plain = detect_contact_onsets(t, f, x, interval=0.2 * MM)
    calls = []
    shift = 7.0 * UM  # the corrected reading lies 7 um above the reading about the touch

    def reading(a, b, x_onset, window):
        calls.append((a, b))
        return CorrectedStretch(start=0, force=f[a:b], position=x[a:b] + shift, error_sigma=3.0 * UM,
                                error=ReadingError(PERIODS, np.zeros(4), np.zeros((4, 4)), 0.0))

    moved = detect_contact_onsets(t, f, x, interval=0.2 * MM, reading=reading)
    for p in (Path.CLAMPING, Path.RELEASING):
        before, after = plain.onset(Pose.HALF_CONTACT, p), moved.onset(Pose.HALF_CONTACT, p)
        # every pass's touch moved by the shift (one 5 um bin of the grid: the stretch's kink is located anew)
        assert after.x - before.x == pytest.approx(shift, abs=BIN_STEP * 2.5)
        # the error's 1-sigma enters the onset's systematic part in quadrature: at least the detector's own
        # offset and it (the profile's part is the relocated kink's, on noise-free data its grid floor)
        assert after.uncertainty >= math.hypot(ONSET_SYSTEMATIC_SIGMA, 3.0 * UM)
        assert after.uncertainty > before.uncertainty
    # read once per path, on its first pass that shows a touch, and held for the other passes
    assert len(calls) == 2


def test_a_correction_that_does_not_apply_leaves_the_onsets_as_they_were():
    t, f, x = _kinked_log()
    plain = detect_contact_onsets(t, f, x, interval=0.2 * MM)
    assert detect_contact_onsets(t, f, x, interval=0.2 * MM, reading=lambda *args: None).onsets == plain.onsets
    # the threshold method locates no kink: the correction is never asked for
    thr = detect_contact_onsets(t, f, x, method="threshold", interval=0.2 * MM)
    assert detect_contact_onsets(t, f, x, method="threshold", interval=0.2 * MM,
                                 reading=lambda *args: pytest.fail("called")).onsets == thr.onsets
    with pytest.raises(InputError, match="reading must be a callable"):
        detect_contact_onsets(t, f, x, interval=0.2 * MM, reading=3)


def test_on_the_twin_the_corrected_touches_of_an_85_mm_grasp_are_within_the_detector_s_own_offset():
    # the default twin's seed 2 on an 85 mm disk: the touches lie at 5.6-6.2 mm, at ~0.9 A, where the
    # encoder's ripple (its phases the twin's fixed ones) read the releasing touch 44 um late; the committed
    # calibration of the design reference (seed 0's rig, the twin's encoder)
    cal = read_calibration(DATA / "analyze_reference_design.toml")
    log = run(Grasp(diameter=85.0 * MM, periods=1.5), TwinBackend(), seed=2)
    res = analyze(log, cal)
    plain = detect_contact_onsets(log.time, res.force.force, res.position, path=res.pose.path)
    xt, x = log.ground_truth("true_x_act_m"), log.channel("x_act_m")
    codes = label_paths(x)
    # the passes the detector reads: those from the open gripper (the log's first clamping pass starts
    # part-way, from rested hinges, and touches elsewhere)
    from_open = np.zeros(x.size, dtype=bool)
    for a, b, _ in path_runs(codes):
        from_open[a:b] = float(np.min(x[a:b])) <= float(np.min(x)) + 0.2 * MM
    touch = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    for p, code in ((Path.CLAMPING, 1), (Path.RELEASING, -1)):
        m = touch & (codes == code) & from_open
        k = np.flatnonzero(m)[int(np.argmin(xt[m]))]  # the first true touch on the path's passes
        got, before = res.pose.onset(Pose.HALF_CONTACT, p), plain.onset(Pose.HALF_CONTACT, p)
        # within 15 um: the detector's own offset (ONSET_SYSTEMATIC_SIGMA, 6 um) and the profile's noise
        # (the 20-rig benchmark's worst on 85 mm: 12-13 um); and within 2 stated sigma
        assert abs(got.x - xt[k]) < 15 * UM
        assert abs(got.x - xt[k]) < 2.0 * got.uncertainty
        if p == Path.RELEASING:
            assert abs(before.x - xt[k]) > 30 * UM  # the reading as measured: the ripple's bend


@pytest.mark.parametrize(("edit", "match"), [
    ({"calibration": "stage.toml"}, "calibration must be a ForceCalibration"),
    ({"position": np.zeros(5)}, "one value per sample"),
    ({"x_onset": float("nan")}, "x_onset"),
    ({"window": 0.0}, "window"),
])
def test_corrected_stretch_refuses_bad_arguments(edit, match):
    n = 50
    args = {"calibration": read_calibration(DATA / "analyze_reference_design.toml"), "t": np.arange(n) * 1e-3,
            "current": np.full(n, 0.5), "position": np.linspace(0.0, 1.0 * MM, n), "force": np.zeros(n),
            "x_onset": 0.5 * MM, "window": 0.2 * MM}
    with pytest.raises(InputError, match=match):
        corrected_stretch(**{**args, **edit})


def test_analyze_says_when_the_calibration_holds_no_scale_lines(grasp_log_92, stage_calibration):
    # the first touches stay on the raw reading without the scale's lines; the user is told how to get them.
    # The premise: calibrate_log's defaults hold no lines, the committed design-reference calibration does
    from sensgrip.estimation.analyze import NO_SCALE_LINES_NOTE

    with_lines = read_calibration(DATA / "analyze_reference_design.toml")
    assert not stage_calibration.gain_error.encoder_periods and with_lines.gain_error.encoder_periods
    assert NO_SCALE_LINES_NOTE in analyze(grasp_log_92, stage_calibration).notes
    assert NO_SCALE_LINES_NOTE not in analyze(grasp_log_92, with_lines).notes
    # the threshold method never reads the correction, and a grasp with no touch has no first touch to move
    assert NO_SCALE_LINES_NOTE not in analyze(grasp_log_92, stage_calibration, method="threshold").notes
    free = analyze(run(Grasp(diameter=60.0 * MM, periods=1.5), TwinBackend(), seed=3), stage_calibration)
    assert not free.pose.onsets and NO_SCALE_LINES_NOTE not in free.notes
