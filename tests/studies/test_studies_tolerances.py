"""Tolerance studies without Dask: perturbation, evaluation, reproducibility, sensitivities."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from sensgrip.design.loader import load_design, load_tolerances_table
from sensgrip.errors import DesignError, InputError
from sensgrip.mechanics import GripperModel
from sensgrip.studies import (
    STATUS_FAILED,
    STATUS_OK,
    StudySetup,
    ToleranceSpec,
    draw_perturbation,
    evaluate_batch,
    finger_designs,
    evaluate_gripper,
    evaluate_sample,
    nominal_onset_curve,
    perturbed_design,
    sample_rng,
    sensitivities,
    tolerance_spec_from_table,
)
from sensgrip.studies.study import summarize_study, tolerance_setup  # noqa: F401  (import check)
from sensgrip.units import MM

D92 = 92 * MM
DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def nylon():
    return load_design("nylon")


@pytest.fixture(scope="module")
def nominal(nylon):
    return nominal_onset_curve(nylon)


def _setup(nylon, nominal, sigma=0.1 * MM, cv=0.1, n=6, diameters=(D92,), seed=3):
    return StudySetup(nylon, (ToleranceSpec(sigma, cv),), diameters, seed, n, nominal)


def test_zero_tolerance_is_the_nominal_gripper(nylon, nominal):
    """Unperturbed fingers touch together (transition I = 0) and the nominal inverse returns the
    true diameter: the curve is a monotone cubic through exact onsets, within ~1 um of the exact
    inverse (estimation.size's figure), so 2 um bounds the error."""
    right = perturbed_design(nylon, {}, {})
    out = evaluate_gripper(right, right, (D92,), nominal)
    assert out["x_prox_r_d92_m"] == pytest.approx(out["x_prox_l_d92_m"], abs=1e-12)  # solver round-off
    assert out["transition_i_d92_m"] == pytest.approx(0.0, abs=1e-12)
    assert abs(out["diameter_error_d92_m"]) < 2e-6
    free = GripperModel(nylon).sweep(np.array([0.0])).stiffness[0]
    assert out["k_free_n_per_m"] == pytest.approx(free, rel=1e-9)  # same model, two-finger vs mirrored solve


def test_perturbed_design_moves_points_hinges_contacts_together(nylon):
    shift = (0.2 * MM, -0.1 * MM)
    moved = perturbed_design(nylon, {"H5": shift}, {"H3": 1.5})
    h5 = moved.points["H5"]
    assert h5 == pytest.approx((nylon.points["H5"][0] + shift[0], nylon.points["H5"][1] + shift[1]), abs=1e-15)
    assert moved.hinge("H5").position == h5
    prox = next(c for c in moved.contacts if c.role == "proximal")
    assert prox.end == h5  # the proximal surface runs H1 -> H5 and follows its end point
    assert moved.proximal.end == h5 and moved.distal.start == h5
    assert moved.hinge("H3").stiffness == pytest.approx(1.5 * nylon.hinge("H3").stiffness, rel=1e-15)
    assert moved.hinge("H2").stiffness == nylon.hinge("H2").stiffness
    # link length H1-H5 changes by the shift's component along the link (first order)
    u = np.subtract(nylon.points["H5"], nylon.points["H1"])
    u /= np.linalg.norm(u)
    change = math.dist(moved.points["H1"], h5) - math.dist(nylon.points["H1"], nylon.points["H5"])
    # second order: (perpendicular part)^2 / (2 L) = (0.22 mm)^2 / 120 mm = 0.4 um at most
    assert change == pytest.approx(float(u @ shift), abs=1e-6)


def test_perturbed_design_refuses_unknown_names(nylon):
    with pytest.raises(DesignError, match=r"points \['H99'\] are not points"):
        perturbed_design(nylon, {"H99": (0.0, 0.0)}, {})
    with pytest.raises(DesignError, match=r"hinges \['tip'\] are not hinges"):
        perturbed_design(nylon, {}, {"tip": 1.1})


def test_stiffness_factors_have_mean_one_and_the_stated_cv(nylon):
    """Log-normal factors: mean 1 and CV 0.2 by construction; 20 000 x 14 draws put the sample
    mean within 5 sigma = 5 * 0.2 / sqrt(280000) = 2e-3 and the CV within ~1e-2."""
    spec = ToleranceSpec(0.0, 0.2)
    rng = np.random.default_rng(0)
    f = np.concatenate([draw_perturbation(spec, nylon, rng).stiffness_factors(spec).ravel() for _ in range(20000)])
    assert f.min() > 0
    assert f.mean() == pytest.approx(1.0, abs=2e-3)
    assert f.std() / f.mean() == pytest.approx(0.2, abs=1e-2)


def test_sample_draws_depend_on_seed_and_index_only(nylon, nominal):
    """Sample i's draws are SeedSequence(seed).spawn(n)[i]'s, for any n, and a batch's rows do
    not depend on where the batch starts."""
    children = np.random.SeedSequence(7).spawn(5)
    for i in (0, 4):
        assert np.array_equal(sample_rng(7, i).standard_normal(3), np.random.default_rng(children[i]).standard_normal(3))
    setup = _setup(nylon, nominal, n=4)
    whole = evaluate_batch(setup, 0, 0, 4)
    tail = evaluate_batch(setup, 0, 2, 4)
    for name, values in tail.items():
        np.testing.assert_array_equal(np.array(whole[name][2:]), np.array(values), err_msg=name)


def test_a_failing_disk_fails_only_its_own_outputs(nylon, nominal):
    """A 96.4 mm disk is 0.1 mm below the largest the nominal open gripper clears (96.5 mm): with 0.3 mm
    scatter some perturbed grippers overlap it when open.  That disk fails alone (status_d96p4 'failed', its
    reason, its outputs empty); the sample's free stiffness and its 92 mm disk are kept and equal, value for
    value, those of a study without the 96.4 mm disk (F1: the whole sample used to fail, censoring the worst
    grippers from every output)."""
    both = _setup(nylon, nominal, sigma=0.3 * MM, n=12, diameters=(D92, 96.4 * MM))
    alone = _setup(nylon, nominal, sigma=0.3 * MM, n=12, diameters=(D92,))
    rows = [evaluate_sample(both, 0, i) for i in range(both.n_samples)]
    ref = [evaluate_sample(alone, 0, i) for i in range(alone.n_samples)]
    failed = [i for i, r in enumerate(rows) if r["status_d96p4"] == "failed"]
    assert failed and len(failed) < len(rows)
    for i in failed:
        r = rows[i]
        assert r["status"] == STATUS_OK and r["reason"] == ""  # the sample is kept
        assert "too large" in r["reason_d96p4"] and "ObjectSizeError" in r["reason_d96p4"]
        assert math.isnan(r["transition_i_d96p4_m"]) and math.isnan(r["diameter_error_d96p4_m"])
        for col in ("k_free_n_per_m", "transition_i_d92_m", "diameter_error_d92_m", "k_half_d92_n_per_m"):
            assert r[col] == ref[i][col], col  # the same pure evaluation: bit-identical
    assert all(r["reason_d96p4"] == "" and np.isfinite(r["transition_i_d96p4_m"]) for r in rows
               if r["status_d96p4"] == "ok")


def test_a_gripper_that_cannot_be_evaluated_fails_the_sample(nylon, nominal, monkeypatch):
    """When the gripper itself fails (here: its free stiffness raises), the sample is failed with the reason and
    every disk says so."""
    import sensgrip.studies.evaluate as ev
    from sensgrip.errors import LinkageClosureError

    def boom(*args, **kwargs):
        raise LinkageClosureError("loop does not close")

    monkeypatch.setattr(ev, "evaluate_gripper", boom)
    row = evaluate_sample(_setup(nylon, nominal), 0, 0)
    assert row["status"] == STATUS_FAILED and row["reason"] == "LinkageClosureError: loop does not close"
    assert row["status_d92"] == "failed" and math.isnan(row["k_free_n_per_m"])
    assert row["dx_H1_r_m"] != 0.0  # the perturbation is recorded with the failure


def test_a_censored_disk_keeps_its_first_touch_and_bounds_transition_i(tmp_path, nylon, nominal):
    """vegrip (the field test's design, tests/data/vegrip.toml) on a 78 mm disk: with sigma 0.15 mm / cv 0.15,
    one finger touches near the stroke's end and the other not by the end (F1: 97 of 200 samples).  Such a disk
    is 'censored': the first finger's touch and the diameter error exist, transition I does not and its lower bound
    is the travel left after the first touch (stroke 10 mm - first touch)."""
    design = load_design(DATA / "vegrip.toml")
    setup = StudySetup(design, (ToleranceSpec(0.15 * MM, 0.15),), (78 * MM,), 11, 12, nominal_onset_curve(design))
    rows = [evaluate_sample(setup, 0, i) for i in range(12)]
    cens = [r for r in rows if r["status_d78"] == "censored"]
    assert cens, "seed 11 gives censored samples on 78 mm (field test: 97 of 200)"
    for r in cens:
        touched = [x for x in (r["x_prox_r_d78_m"], r["x_prox_l_d78_m"]) if np.isfinite(x)]
        assert len(touched) == 1 and math.isnan(r["transition_i_d78_m"]) and np.isfinite(r["diameter_error_d78_m"])
        # the bound is the travel left: exact arithmetic on the same floats
        assert r["transition_i_censored_d78_m"] == pytest.approx(design.slider.stroke - touched[0], abs=1e-15)
        assert "censored" in r["reason_d78"]


def test_summary_takes_censored_transitions_as_lower_bounds():
    """Transition I of 10 samples: 6 exact (0.1 .. 0.6 mm), 4 censored.  Bounds at 0.05 mm (below every exact
    value): every quantile may rise with the true values, all three are flagged lower bounds.  Bounds at 1 mm
    (above every exact value): the 5 % and 50 % quantiles' order statistics (indices 1 and 5 of 10) are exact
    values, the censored ones rank above them whatever their true value; the 95 % one (index 9) is a bound."""
    from sensgrip.studies import summarize

    exact = np.r_[np.arange(1, 7) * 1e-4, [np.nan] * 4]
    for bound, median_bounded in ((0.5e-4, True), (1e-3, False)):
        cols = {"status": np.array(["ok"] * 10, dtype=object), "reason": np.array([""] * 10, dtype=object),
                "status_d92": np.array(["ok"] * 6 + ["censored"] * 4, dtype=object),
                "reason_d92": np.array([""] * 6 + ["censored: ..."] * 4, dtype=object),
                "transition_i_d92_m": exact, "transition_i_censored_d92_m": np.r_[[np.nan] * 6, [bound] * 4]}
        s = summarize(cols, [], ["transition_i_d92_m", "transition_i_censored_d92_m"], [D92])
        o = s.output("transition_i_d92_m")
        assert o.n == 10 and o.n_censored == 4 and not o.conditional
        assert o.bounded == ((True, True, True) if median_bounded else (False, False, True))
        text = "\n".join(s.lines())
        assert "4 censored = 40%, at their lower bound" in text and "d92: 4 censored" in text
        assert "transition_i_censored" not in text  # folded into transition I, never its own output


def test_summary_marks_an_output_conditional_on_the_disks_grasped():
    """Disk outputs missing on part of the evaluated samples (the disk failed there) are CONDITIONAL: the line says
    so with the counts and why; the free stiffness keeps every sample."""
    from sensgrip.studies import summarize

    cols = {"status": np.array(["ok"] * 4, dtype=object), "reason": np.array([""] * 4, dtype=object),
            "status_d78": np.array(["ok", "failed", "failed", "ok"], dtype=object),
            "reason_d78": np.array(["", "ObjectSizeError: x", "ObjectSizeError: y", ""], dtype=object),
            "k_free_n_per_m": np.array([1.0, 2.0, 3.0, 4.0]), "diameter_error_d78_m": np.array([1e-4, np.nan, np.nan, 3e-4])}
    s = summarize(cols, [], ["k_free_n_per_m", "diameter_error_d78_m"], [78 * MM])
    assert s.output("k_free_n_per_m").n == 4 and not s.output("k_free_n_per_m").conditional
    err = s.output("diameter_error_d78_m")
    assert err.n == 2 and err.conditional and err.missing == {"ObjectSizeError": 2}
    text = "\n".join(s.lines())
    assert "diameter_error_d78_m: median 0.2 mm" in text and "n = 2 of 4; CONDITIONAL" in text
    assert "d78: 2 failed on this disk alone, ObjectSizeError" in text


def test_k_half_does_not_depend_on_the_slider_grid(nylon, nominal):
    """k_half is solved at the half-contact stretch's midpoint itself: a 21- and a 401-point slider grid give the
    same value within 1e-6 relative (Newton's tolerance on the equilibrium; the old interpolation between grid rows
    differed by up to 3 %, F7), on 92 mm and on 95.5 mm, where the stretch is shorter than a 21-point grid step."""
    spec = ToleranceSpec(0.1 * MM, 0.1)
    for i in range(4):
        right, left = finger_designs(nylon, draw_perturbation(spec, nylon, sample_rng(5, i)), spec)
        a = evaluate_gripper(right, left, (D92, 95.5 * MM), nominal, n_grid=21)
        b = evaluate_gripper(right, left, (D92, 95.5 * MM), nominal, n_grid=401)
        for col in ("k_half_d92_n_per_m", "k_half_d95p5_n_per_m"):
            if np.isfinite(a[col]) or np.isfinite(b[col]):
                assert a[col] == pytest.approx(b[col], rel=1e-6), (i, col)
        assert a["transition_i_d92_m"] == pytest.approx(b["transition_i_d92_m"], abs=1e-12)  # exact events


def test_tolerances_table_of_a_design_file(tmp_path, nylon):
    text = (load_design.__globals__["resources"].files("sensgrip.design") / "data" / "nylon.toml").read_text()
    path = tmp_path / "tol.toml"
    path.write_text(text + '\n[tolerances]\nposition_sigma_mm = 0.05\nstiffness_cv = 0.2\npoints = ["H2", "H7"]\n'
                           'source = "test"\n')
    design = load_design(path)  # the design ignores the table: same geometry as the preset
    assert design.points == nylon.points
    table, origin = load_tolerances_table(path)
    spec = tolerance_spec_from_table(table, origin, position_sigma=0.1 * MM, stiffness_cv=0.1)
    assert spec.position_sigma == pytest.approx(0.05 * MM, rel=1e-12)
    assert spec.stiffness_cv == 0.2 and spec.points == ("H2", "H7")
    setup = tolerance_setup(path, samples=2, diameters=(D92,), stiffness_cv=0.0)  # the command line overrides
    assert setup.grid[0].stiffness_cv == 0.0 and setup.grid[0].position_sigma == pytest.approx(0.05 * MM)
    assert load_tolerances_table("nylon")[0] == {}  # presets without the table load unchanged
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "\n[tolerances]\nsigma = 0.1\n")
    with pytest.raises(DesignError, match=r"tolerances: unknown key\(s\) \['sigma'\]"):
        tolerance_spec_from_table(*load_tolerances_table(bad), position_sigma=0.1 * MM, stiffness_cv=0.1)
    with pytest.raises(InputError, match=r"points \['H99'\] are not points"):
        ToleranceSpec(0.1 * MM, 0.1, points=("H99",)).point_names(nylon)


def test_sensitivities_recover_the_variance_shares_of_a_linear_model():
    """y = 3 x1 + x2 (+ a parameter that does nothing): var shares 0.9, 0.1, 0; 20 000 seeded
    samples put each SRC^2 within 0.01 (sampling correlation ~ 1/sqrt(n) = 0.007)."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal((20000, 3)) * [1.0, 1.0, 5.0]
    y = 3.0 * x[:, 0] + x[:, 1]
    s = sensitivities(x, ["a", "b", "c"], y, "y")
    np.testing.assert_allclose(s.share, [0.9, 0.1, 0.0], atol=0.01)
    assert s.r2 == pytest.approx(1.0, abs=1e-12)  # exactly linear
    with pytest.raises(InputError, match="3 samples cannot fit 3 parameters"):
        sensitivities(x[:3], ["a", "b", "c"], y[:3], "y")


def test_an_output_on_a_selected_subset_reports_effects_not_shares():
    """An output that exists only where the inputs put it (a distal touch: only for the finger that locks
    first) is a selection: the inputs are dependent within it and SRC^2 summed to 1.30-1.54 on nylon's
    distal touches.  Synthetic: y = x1 - x2 exists only where x1 > x2; within that half x1 and x2 correlate
    (+0.47), and SRC^2 sum to ~1.9 against R^2 = 1.  The summary marks it and prints |SRC| effects."""
    from sensgrip.studies import summarize

    rng = np.random.default_rng(2)
    x = rng.standard_normal((4000, 2))
    exists = x[:, 0] > x[:, 1]
    y = np.where(exists, x[:, 0] - x[:, 1] + 0.01 * rng.standard_normal(4000), np.nan)
    cols = {"status": np.array(["ok"] * 4000, dtype=object), "reason": np.array([""] * 4000, dtype=object),
            "a": x[:, 0], "b": x[:, 1], "y": y, "z": x[:, 0] - 0.5 * x[:, 1]}
    s = summarize(cols, ["a", "b"], ["y", "z"], [])
    sel, whole = s.output("y").sensitivity, s.output("z").sensitivity
    # the selection's SRC^2 pass R^2 (a sum over 1.2 where independent inputs give R^2 within 0.01)
    assert sel.selected and float(np.sum(sel.share)) > sel.r2 + 0.2
    assert not whole.selected and float(np.sum(whole.share)) == pytest.approx(whole.r2, abs=0.01)
    text = "\n".join(s.lines())
    assert "standardized effects |SRC| (not variance shares: the output exists on" in text
    assert sel.measure == "effect" and whole.measure == "share"


def test_setup_refuses_bad_values(nylon, nominal):
    with pytest.raises(InputError, match="n_samples"):
        dataclasses.replace(_setup(nylon, nominal), n_samples=0)
    with pytest.raises(InputError, match="position_sigma"):
        ToleranceSpec(-1e-4, 0.1)
    with pytest.raises(InputError, match="diameters must be distinct"):
        _setup(nylon, nominal, diameters=(D92, D92))


def test_summary_groups_failures_by_error_type():
    """Failure messages differ in their numbers; the summary counts them per error type."""
    from sensgrip.studies import summarize

    cols = {"status": np.array(["ok", "failed", "failed", "ok"], dtype=object),
            "reason": np.array(["", "ObjectSizeError: by 0.1 mm", "ObjectSizeError: by 0.2 mm", ""], dtype=object),
            "y": np.array([1.0, np.nan, np.nan, 3.0])}
    s = summarize(cols, [], ["y"], [])
    assert s.n_failed == 2 and s.failures == {"ObjectSizeError": 2}
    assert s.output("y").median == 2.0 and s.output("y").n == 2
    assert "2 x ObjectSizeError (e.g. ObjectSizeError: by 0.1 mm)" in "\n".join(s.lines())


def test_grid_option_parses_one_parameter_and_refuses_others():
    from sensgrip.studies.study import parse_grid

    assert parse_grid("sigma-mm=0.05, 0.1") == ("sigma-mm", (0.05, 0.1))
    with pytest.raises(InputError, match=r"--grid must be NAME=v1,v2"):
        parse_grid("sigma=0.1")
    with pytest.raises(InputError, match="distinct non-negative"):
        parse_grid("stiffness-cv=0.1,0.1")


def test_shares_need_ten_samples_per_input_and_say_when_they_do_not_add_up():
    """y = x1 + 0.5 x2 + noise with 5 inputs: at n = 30 (< 10 x 5) the summary withholds the shares and prints R2
    with the adjusted R2; at n = 2000 it prints them.  Two strongly correlated inputs (a sample in which they are
    not independent) make the shares' sum pass R2 by more than 0.1: flagged."""
    from sensgrip.studies import summarize
    from sensgrip.studies.summary import MIN_SAMPLES_PER_INPUT

    rng = np.random.default_rng(4)
    names = [f"dx_H{j}_r_m" for j in range(1, 6)]

    def run(n, x=None):
        x = rng.standard_normal((n, 5)) if x is None else x
        y = x[:, 0] + 0.5 * x[:, 1] + 0.3 * rng.standard_normal(n)
        cols = {"status": np.array(["ok"] * n, dtype=object), "reason": np.array([""] * n, dtype=object), "y_m": y,
                **{nm: x[:, j] for j, nm in enumerate(names)}}
        return summarize(cols, names, ["y_m"], [])

    small = run(30)
    sens = small.output("y_m").sensitivity
    assert small.samples_needed == MIN_SAMPLES_PER_INPUT * 5 == 50 and not sens.reliable
    # adjusted R2 = 1 - (1 - R2)(n - 1)/(n - p - 1): below R2 by construction
    assert sens.adjusted_r2 == pytest.approx(1 - (1 - sens.r2) * 29 / 24, rel=1e-12) and sens.adjusted_r2 < sens.r2
    text = "\n".join(small.lines())
    assert "shares withheld (n = 30 < 50)" in text and "adjusted" in text and "position" not in text
    big = run(2000)
    assert big.output("y_m").sensitivity.reliable and "H1.r position" in "\n".join(big.lines())
    assert not big.output("y_m").sensitivity.shares_disagree  # independent draws: sum within 0.1 of R2
    z = rng.standard_normal((2000, 5))
    z[:, 1] = z[:, 0] + 0.3 * z[:, 1]  # x2 follows x1: correlated inputs
    corr = run(2000, z)
    assert corr.output("y_m").sensitivity.shares_disagree and "rough shares only" in "\n".join(corr.lines())


def test_a_study_without_scatter_says_so(nylon, nominal):
    """Zero tolerances (the nominal check, F18): every sample is the nominal gripper; the summary says 'no scatter',
    never 'R2 0.00: H1.r position 0%'."""
    from sensgrip.studies import summarize

    setup = _setup(nylon, nominal, sigma=0.0, cv=0.0, n=3)
    cols = {k: np.array(v, dtype=object if isinstance(v[0], str) else float)
            for k, v in evaluate_batch(setup, 0, 0, 3).items()}
    from sensgrip.studies import output_columns, perturbation_columns

    s = summarize(cols, perturbation_columns(nylon, setup.points), output_columns(setup.diameters), setup.diameters)
    text = "\n".join(s.lines())
    assert "no scatter" in text and "R2 0.00" not in text and " 0%" not in text
