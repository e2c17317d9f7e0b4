"""analyze(): the whole chain reads only t_s, current and x_act_m; a plain CSV gives identical results."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.cli.estimate_cmd import analysis_summary
from sensgrip.errors import LogFormatError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.pose import Path, Pose
from sensgrip.io.csv import read_csv
from sensgrip.io.log import Log


@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


def test_twin_log_and_plain_csv_give_identical_results(tmp_path, calibration, grasp_log_92):
    """Three columns, no metadata, no truth: every reported number is the same (bit for bit)."""
    path = tmp_path / "plain.csv"
    cols = np.column_stack([grasp_log_92.time, grasp_log_92.channel("i_vcm_a"), grasp_log_92.channel("x_act_m")])
    np.savetxt(path, cols, delimiter=",", header="t_s,i_vcm_a,x_act_m", comments="", fmt="%.17g")
    plain = read_csv(path)
    assert plain.channel_names == ("i_vcm_a", "x_act_m") and not plain.metadata
    a = analysis_summary(analyze(grasp_log_92, calibration))
    b = analysis_summary(analyze(plain, calibration))
    assert a == b
    assert a["contact_detected"] and a["object_diameter_m"] is None  # no design, no size model given


def test_onsets_on_the_twin_match_its_truth(calibration, grasp_log_92):
    """Half-contact onset on both paths against the first true proximal touch, within 0.05 mm.

    (The figure, <= 0.02 mm median over seeds, is measured by benchmarks/estimation_figures.py.)"""
    res = analyze(grasp_log_92, calibration)
    xt = grasp_log_92.ground_truth("true_x_act_m")
    touch = (grasp_log_92.ground_truth("true_f_proximal_n") > 0) | (grasp_log_92.ground_truth("true_f_proximal_l_n") > 0)
    for path, code in ((Path.CLAMPING, 1), (Path.RELEASING, -1)):
        onset = res.pose.onset(Pose.HALF_CONTACT, path)
        assert onset is not None
        true_x = float(xt[(res.pose.path == code) & touch].min())
        assert abs(onset.x - true_x) <= 0.05e-3
    assert res.stiffness_median[Pose.NO_CONTACT] < res.stiffness_median[Pose.HALF_CONTACT]


def test_log_without_needed_channels_or_with_truth_only_is_refused(calibration, grasp_log_92):
    truth_only = Log(grasp_log_92.time, {"true_i_vcm_a": grasp_log_92.ground_truth("true_i_vcm_a"),
                                         "true_x_act_m": grasp_log_92.ground_truth("true_x_act_m")})
    with pytest.raises(LogFormatError, match=r"lacks i_vcm_a \(or i_cmd_a\) and x_act_m .* only as ground truth"):
        analyze(truth_only, calibration)
    no_x = Log(grasp_log_92.time, {"i_cmd_a": grasp_log_92.channel("i_cmd_a")})
    with pytest.raises(LogFormatError, match=r"lacks x_act_m \(it holds i_cmd_a\)"):
        analyze(no_x, calibration)


@pytest.mark.parametrize("method", ["breakpoint", "threshold"])
def test_no_false_contact_where_the_free_gripper_stiffens(method, calibration, twin_backend):
    """90 mm, seed 107 (issue 7): the thesis's rule applied sample by sample fires at X = -2.15 mm, where the
    opening gripper stiffens above 400 N/m without touching; no onset may lie near the open end."""
    from sensgrip.experiments import Grasp, run
    from sensgrip.units import MM

    log = run(Grasp(diameter=90.0 * MM), twin_backend, seed=107)
    res = analyze(log, calibration, method=method)
    assert res.onsets  # the disk is touched (releasing pass from 1.4 A)
    assert all(o.x > 2.0e-3 for o in res.onsets)  # every true touch of this disk lies beyond 3 mm
    free = log.channel("x_act_m") < 0.0
    assert np.all(res.pose.pose[free] == Pose.NO_CONTACT)


def test_a_model_that_cannot_tabulate_the_grasp_gives_a_note_not_a_traceback(monkeypatch, calibration, grasp_log_92):
    """A linkage the model cannot follow to a lock (e.g. a disk the distal phalanx alone blocks) costs the contact
    forces, with the solver's reason in the notes; the rest of the analysis stands."""
    import sensgrip.estimation.analyze as analyze_module
    from sensgrip.design.loader import load_design
    from sensgrip.errors import LinkageClosureError
    from sensgrip.mechanics import GripperModel

    def blocked(*args, **kwargs):
        raise LinkageClosureError("design 'nylon': the rigid object blocks the slider at X = 2.75 mm")

    monkeypatch.setattr(analyze_module, "estimate_contact_forces", blocked)
    monkeypatch.setattr(analyze_module, "hinge_scale_from_lock", blocked)
    res = analyze(grasp_log_92, calibration, design=GripperModel(load_design("nylon")))
    assert res.contact_forces is None and res.diameter is not None
    assert any(n.startswith("no contact forces: design 'nylon': the rigid object blocks") for n in res.notes)


def test_second_finger_touch_and_the_finger_mean_size_model(monkeypatch, calibration, grasp_log_92):
    """The end of clamping region I is the lagging (left) finger's true first touch within 0.05 mm (as
    the onsets above), with a sigma; a finger-mean size model reads the two touches' mean, and the
    first touch plus half its lag line, with a note and a larger sigma, when the second is missing."""
    import sensgrip.estimation.analyze as analyze_module
    from sensgrip.estimation.size import fit_size_model, regression_touches

    res = analyze(grasp_log_92, calibration)
    first, second = regression_touches(res.pose)
    assert first is not None and second is not None and second[1] > 0
    xt = grasp_log_92.ground_truth("true_x_act_m")
    left = (grasp_log_92.ground_truth("true_f_proximal_l_n") > 0) & (res.pose.path == 1)
    assert abs(second[0] - float(xt[left].min())) <= 0.05e-3
    # a model whose calibration disks lagged 0.8 mm with 20 um of scatter (synthetic, SI)
    x1 = np.array([1.6, 1.8, 2.0, 2.2, 2.4]) * 1e-3
    lag = 0.8e-3 + np.array([20, -20, 10, -10, 0]) * 1e-6
    model = fit_size_model(x1, 0.0955 - 2.0 * (x1 + 0.5 * lag), np.full(5, 2e-6), predictor="finger_mean",
                           second_x=x1 + lag)
    both = analyze(grasp_log_92, calibration, size_model=model)
    assert both.diameter.onset_x == pytest.approx(0.5 * (first[0] + second[0]), abs=1e-15)
    assert not any("second finger" in n for n in both.notes)
    monkeypatch.setattr(analyze_module, "regression_touches", lambda pose: (regression_touches(pose)[0], None))
    one = analyze(grasp_log_92, calibration, size_model=model)
    assert any("second finger's touch was not detected" in n for n in one.notes)
    assert one.diameter.uncertainty > both.diameter.uncertainty  # the lag's scatter (the placement) added


def test_a_size_model_read_beyond_its_calibration_disks_says_so(calibration, grasp_log_92):
    """A regression read outside its calibration disks' onsets extrapolates, and its sigma does not hold how
    the curve bends there (benchmarks/size_extrapolation.py): the note says so and names the distance; a
    reading inside them gets no such note."""
    from sensgrip.estimation.size import fit_size_model, regression_touches

    first = regression_touches(analyze(grasp_log_92, calibration).pose)[0]
    assert first is not None
    d_of = lambda x: 0.0955 - 2.0 * x  # noqa: E731  a synthetic line (SI), its scatter 1 um
    # calibration onsets around the log's first touch, then all of them 1 mm below it
    around, below = np.array([-0.4, -0.2, 0.0, 0.2, 0.4]), np.array([-1.8, -1.6, -1.4, -1.2, -1.0])
    for offsets, noted in ((around, False), (below, True)):
        x1 = first[0] + offsets * 1e-3
        model = fit_size_model(x1, d_of(x1) + np.array([1, -1, 0, 1, -1]) * 1e-6, design="nylon")
        res = analyze(grasp_log_92, calibration, size_model=model)
        notes = [n for n in res.notes if "beyond its calibration" in n]
        assert bool(notes) == noted, res.notes
        if noted:  # 1.000 mm beyond the largest calibration onset
            assert "1.000 mm beyond" in notes[0]


def test_the_array_api_refuses_millimetres_and_milliseconds(calibration, grasp_log_92):
    """analyze_arrays has no log reader in front of it: positions in mm (F^ read 4246 N, "never touched") or a
    time axis in ms (the stage dynamics silently 1e6 / 1e3 too small) are refused as the readers refuse them."""
    from sensgrip.errors import InputError
    from sensgrip.estimation.analyze import analyze_arrays

    t, i, x = grasp_log_92.time, grasp_log_92.channel("i_vcm_a"), grasp_log_92.channel("x_act_m")
    with pytest.raises(InputError, match=r"analyze: implausible magnitude .*x_act_m reaches .* millimetres"):
        analyze_arrays(t, i, x * 1e3, calibration)
    with pytest.raises(InputError, match=r"analyze: implausible magnitude .*t_s has \d+ samples spaced 1\.0\d* apart "
                                         r"\(mean\) — that looks like milliseconds"):
        analyze_arrays(t * 1e3, i, x, calibration)
    assert analyze_arrays(t, i, x, calibration).onsets  # the same arrays in SI pass


def test_a_log_that_starts_in_contact_gets_no_diameter(calibration, grasp_log_92):
    """A log cut after the first touch never reaches the open gripper: the detector's first kink on its
    clamping pass is the full-contact onset, which the model read as a 85 mm disk (92 mm, 69 sigma off).  The
    detector names a lock-stiff first kink the lock and says the pass shows no first touch before it (since
    stop 36; before, analyze's free-path check said its "contact-free" path reads ~3x the design's free
    stiffness, FREE_PATH_RATIO_LIMIT 2): no diameter, no contact forces, and a note that says why; the whole
    log still gets its diameter (neither note fires)."""
    from sensgrip.design.loader import load_design
    from sensgrip.mechanics import GripperModel

    model = GripperModel(load_design("nylon"))
    t = grasp_log_92.time
    first = analyze(grasp_log_92, calibration, model)
    # from t = 21 s: past the last clamping pass's first touch (~20 s), in contact, and it never opens again
    assert first.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING).t < 21.0
    keep = t >= 21.0
    part = Log(t[keep] - t[keep][0], {"i_vcm_a": grasp_log_92.channel("i_vcm_a")[keep],
                                      "x_act_m": grasp_log_92.channel("x_act_m")[keep]})
    res = analyze(part, calibration, model)
    assert res.diameter is None or res.diameter.diameter is None
    assert res.contact_forces is None
    why = ("does not start from the open gripper", "no first touch before it")
    assert any(w in n for n in res.notes for w in why)
    assert res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING) is None
    assert res.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING) is not None  # the lock, named as one
    assert first.diameter.diameter == pytest.approx(0.092, abs=0.5e-3)
    assert not any(w in n for n in first.notes for w in why)


def test_the_model_chain_reads_the_breakpoint_onsets_whatever_the_reported_method(calibration, twin_backend):
    """With --method threshold the threshold's full-contact onset lies ~80 um ahead of the lock, and the lock's
    fits read half-contact samples: the distal force came out at half the truth (92 mm: 0.63 against 1.27 N).
    The diameter and the contact forces now read the breakpoint detector's onsets (a note says so), so both
    methods give the same numbers (exactly: the same computation); the onsets reported stay the threshold's."""
    from sensgrip.design.loader import load_design
    from sensgrip.experiments import Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.units import MM

    model = GripperModel(load_design("nylon"))
    log = run(Grasp(diameter=93.0 * MM, periods=1.5), twin_backend, seed=4)
    bp, th = analyze(log, calibration, model), analyze(log, calibration, model, method="threshold")
    assert th.diameter.diameter == bp.diameter.diameter and th.diameter.label == bp.diameter.label
    k = bp.end_of_clamping
    assert th.contact_forces.distal[k] == bp.contact_forces.distal[k]
    assert th.contact_forces.proximal[k] == bp.contact_forces.proximal[k]
    assert th.pose.method == "threshold" and th.onsets != bp.onsets
    assert any("read the breakpoint detector's onsets" in n for n in th.notes)


def test_the_threshold_method_takes_the_designs_contact_levels():
    """The thesis's 400 N/m is the nylon gripper's level: the steel preset's free path reads ~490 N/m, so
    with 400 N/m the threshold fired on the free path (clamping 'touch' at 1.70 mm, 0.37 mm before the
    breakpoint onset, a releasing one at -1.40 mm and a false full contact at 3.60 mm on a grasp that never
    locks).  With the design given, analyze takes the design's levels (sensgrip.estimation.levels: 985 N/m)."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.design.loader import load_design
    from sensgrip.experiments import Calibration, Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.units import MM

    steel = TwinBackend(design="steel")
    cal = calibrate_log(run(Calibration(), steel, seed=5))
    log = run(Grasp(diameter=92.0 * MM, periods=1.5), steel, seed=5)
    model = GripperModel(load_design("steel"))
    bp = analyze(log, cal, model)
    th = analyze(log, cal, model, method="threshold")
    assert [(o.pose, o.path) for o in th.onsets] == [(o.pose, o.path) for o in bp.onsets]
    for a, b in zip(th.onsets, bp.onsets):
        # the threshold's onset lies after the contact (its level is crossed as the stiffness rises through
        # the 0.2 mm interval), never ahead of it by more than the breakpoint's 3 sigma
        assert a.x >= b.x - 3.0 * b.uncertainty
    assert any("contact level 985 N/m" in n for n in th.notes)


@pytest.mark.parametrize("diameter_mm", [90.0, 91.0])
def test_half_contact_forces_take_the_free_paths_hinge_factor(calibration, twin_backend, diameter_mm):
    """A grasp that does not lock has no lock to read the hinge factor at.  It was taken as the model's
    (1, with no sigma) while the twin's print is 1.2x stiffer: where the second finger's touch is seen, the
    leading finger's proximal force came out ~17 % high at 20x its stated sigma (89 mm: 0.949 +- 0.006 N
    against 0.823 N).  The free path's relaxation fit measures that factor (F^ = g F_free), and the contact
    forces now take it with its sigma.  (Seed 3, the calibration's rig: both disks show the second touch.)"""
    from sensgrip.design.loader import load_design
    from sensgrip.experiments import Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.units import MM

    log = run(Grasp(diameter=diameter_mm * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, calibration, GripperModel(load_design("nylon")))
    k = res.end_of_clamping
    assert res.pose.pose[k] == Pose.HALF_CONTACT  # the case: no lock...
    assert any(r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING for r in res.pose.transition_regions)
    right, left = log.ground_truth("true_f_proximal_n"), log.ground_truth("true_f_proximal_l_n")
    lead = right if np.argmax(right > 0) <= np.argmax(left > 0) else left
    got = res.contact_forces_at_end_of_clamping()
    # within 2 stated sigma (the factor's own 3-6 % sigma is in it) and within 5 % of the reading
    assert abs(got["proximal"] - lead[k]) <= 2.0 * got["proximal_sigma"]
    assert got["proximal"] == pytest.approx(lead[k], rel=0.05)
    assert any("hinge factor from the free path" in n for n in res.notes)


def test_the_free_paths_hinge_factor_is_the_pairs_within_the_lagging_share_sigma():
    """The free path reads both fingers at once: its hinge factor is the pair's, g_lead (1 + lag) / 2, not
    the leading finger's own.  The twin's lagging finger (rotated about H1 to touch 0.78 mm later) closes
    ~4 % stiffer than the nominal one, so the pair's factor lies ~2 % above the leading finger's 1.2: on
    the stress twin, where the factor's own sigma is ~1 %, the 88 mm proximal forces read 2.2-2.5 % low at
    2.2-2.4 sigma.  The contact forces of a grasp that does not lock now carry LAGGING_SHARE_REL_SIGMA on
    the lagging share through the free path's factor; this checks that the twin's own cause lies within its
    2 sigma (lag = 2 g_pair / g_lead - 1)."""
    from sensgrip.design.loader import load_design
    from sensgrip.estimation.contact_forces import LAGGING_SHARE_REL_SIGMA
    from sensgrip.mechanics import GripperModel
    from sensgrip.twin.imperfections import Imperfections
    from sensgrip.twin.simulate import prepare_fingers

    design, imp = load_design("nylon"), Imperfections()
    fingers = prepare_fingers(design, imp)
    x = np.linspace(0.5e-3, 6.0e-3, 23)  # the closing free path the fit reads (positive force)
    nominal, lead, lag = (GripperModel(d).sweep(x, None).force for d in (design, fingers.right, fingers.left))
    g_lead = float(np.dot(lead, nominal) / np.dot(nominal, nominal))
    g_pair = float(np.dot(0.5 * (lead + lag), nominal) / np.dot(nominal, nominal))
    assert g_lead == pytest.approx(imp.hinge_stiffness_scale, rel=1e-9)  # the right finger: a pure factor
    share = 2.0 * g_pair / g_lead - 1.0
    assert share > 1.0  # the rotated finger closes stiffer: the free path's factor is the pair's, above the lead's
    assert abs(share - 1.0) <= 2.0 * LAGGING_SHARE_REL_SIGMA


@pytest.mark.parametrize("seed, diameter_mm, resolved", [(2, 88.0, False), (1, 88.0, False), (6, 92.0, True)])
def test_a_log_whose_hinges_do_not_creep_keeps_a_usable_diameter(seed, diameter_mm, resolved):
    """On the ideal twin (no creep) the relaxation fit may not resolve beta and tau: tau at its lower
    bound, where beta X trades against the hinge factor (the offset at the onset once came out +- 12 mm,
    the diameter 90.034 +- 25.3 mm, user walkthrough; seed 2, 88 mm: +- 1.2 mm), or beta ~ 0 at
    +- 0.41 mm (seed 1, 88 mm, with F̂'s shared errors fitted: the diameter +- 0.82 mm).  Such a fit is
    set aside (relaxation.UNRESOLVED_OFFSET_SIGMA): the onset keeps the unfitted relaxation's sigma, and
    the hinge factor comes from the free path alone.  A fit that does resolve "no creep" (seed 6, 92 mm:
    +- 39 um) is kept and states an offset within 2 sigma of nil."""
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.design.loader import load_design
    from sensgrip.estimation.relaxation import UNFITTED_RELAXATION_SIGMA, UNRESOLVED_OFFSET_SIGMA
    from sensgrip.experiments import Calibration, Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.twin.imperfections import Imperfections
    from sensgrip.units import MM

    ideal = TwinBackend(imperfections=Imperfections.none())
    cal = calibrate_log(run(Calibration(), ideal, seed=seed))
    log = run(Grasp(diameter=diameter_mm * MM, periods=1.5), ideal, seed=seed)
    res = analyze(log, cal, GripperModel(load_design("nylon")))
    if resolved:
        offset, sigma = res.relaxation_at_onset
        assert sigma <= UNRESOLVED_OFFSET_SIGMA and abs(offset) <= 2.0 * sigma
    else:
        assert res.relaxation is None and any("relaxation is not resolved" in n for n in res.notes)
    d = res.diameter
    # the sigma holds at most the unfitted relaxation (50 um of onset, ~0.1 mm of diameter), not millimetres
    assert d.uncertainty < 3.0 * UNFITTED_RELAXATION_SIGMA / abs(d.sensitivity) + 0.05e-3
    assert abs(d.diameter - diameter_mm * MM) <= 2.0 * d.uncertainty  # the ideal twin's disk is the nominal one


def test_the_free_paths_hinge_factor_alone_reads_the_prints(calibration, grasp_log_92):
    """fit_free_hinge_scale (F^ = g F_free(X), no relaxation) on the default twin, whose print is 1.2x the
    model's hinge stiffness (Imperfections.hinge_stiffness_scale): g within 3 of its sigma of 1.2 and of the
    relaxation fit's g, its sigma under 15 %.  (It serves the logs whose relaxation is not resolved.)"""
    from sensgrip.design.loader import load_design
    from sensgrip.estimation.relaxation import fit_free_hinge_scale
    from sensgrip.mechanics import GripperModel

    model = GripperModel(load_design("nylon"))
    res = analyze(grasp_log_92, calibration, model)
    free = res.pose.pose == Pose.NO_CONTACT
    g, sigma = fit_free_hinge_scale(res.t, res.position, res.force.force, free, model, res.pose.path)
    # F^'s shared errors (the calibration's parameters) dominate the sigma: 0.098 on this log, where the
    # four-parameter fit, which can lay part of them on beta and u_0, states 0.03-0.06
    assert 0.0 < sigma < 0.15
    # the relaxation's lag, left out here, moves g by a few % (beta 0.12 of a sine's travel)
    assert abs(g - 1.2) <= 3.0 * sigma + 0.05
    assert abs(g - res.relaxation.hinge_scale) <= 3.0 * sigma + 0.05


def test_a_design_other_than_the_logs_is_warned_of(calibration, grasp_log_92):
    """The log's metadata records which gripper the rig drove (design.name; not truth: a rig's log can say
    which gripper is mounted).  Analysed with another design, a 100 mm disk read as 89.97 mm without a word
    (user walkthrough); the notes now open with a warning.  The matching design gives none."""
    from sensgrip.design.loader import load_design
    from sensgrip.mechanics import GripperModel

    assert grasp_log_92.metadata["design"]["name"] == "nylon"
    other = analyze(grasp_log_92, calibration, GripperModel(load_design("steel")))
    assert other.notes[0].startswith("WARNING: the log records design 'nylon', the analysis reads design 'steel'")
    same = analyze(grasp_log_92, calibration, GripperModel(load_design("nylon")))
    assert not any(n.startswith("WARNING") for n in same.notes)


def test_no_contact_without_the_stage_dynamics_says_how_to_find_it(calibration, twin_backend):
    """An 85 mm disk is touched 1.9 mm before the closed end of the stroke, where the quasi-static F^
    (a calibration without --frf) carries the stage's inertia and damping force as it turns: the contact
    was reported as "never touched" with nothing else said (user walkthrough, 85-87 mm).  A log with no
    contact detected and no stage dynamics now names the missing dynamics and the fix.  The walkthrough's
    own log (seed 3) is found without the dynamics too since its two fingers' touches no longer shout each
    other down in the breakpoint scan (tests/estimation/test_pose_second_touch.py); with them as well."""
    import dataclasses

    from sensgrip.estimation.calibration_file import dynamics_from_chirp
    from sensgrip.estimation.pose import Path as PosePath
    from sensgrip.experiments import Chirp, Grasp, run
    from sensgrip.units import MM

    assert calibration.dynamics is None
    # the note's contract, on a grasp that touches nothing (a 74 mm disk lies inside the closed fingers)
    untouched = analyze(run(Grasp(diameter=74.0 * MM, periods=1.5), twin_backend, seed=3), calibration)
    assert not untouched.pose.onsets
    assert any("no contact detected" in n and "--frf" in n for n in untouched.notes)
    log = run(Grasp(diameter=85.0 * MM, periods=1.5), twin_backend, seed=3)
    touched = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    with_dynamics = dataclasses.replace(
        calibration, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), calibration.params.k))
    for cal in (calibration, with_dynamics):
        res = analyze(log, cal)
        onset = res.pose.onset(Pose.HALF_CONTACT, PosePath.CLAMPING)
        clamping = res.pose.path > 0
        true_x = float(log.channel("x_act_m")[touched & clamping].min())
        # within 0.1 mm: the benchmark's onset figure is 0.02 mm on 88-94 mm; here the first touch's kink
        # is small (~200 -> 400 N/m) and ripple-laden, and the first clamping pass may touch elsewhere
        assert onset is not None and abs(onset.x - true_x) < 0.1 * MM
        assert not any("no contact detected" in n for n in res.notes)


def test_a_fast_closing_without_the_stage_dynamics_is_noted(calibration, grasp_log_92):
    """A robot's grasp closing at 5 mm/s with a calibration without --frf read the second finger's touch
    as the first, 0.8 mm late, with nothing said (user walkthrough).  The same log played 4x faster
    (6 mm/s at the onset) gets the note; at Experiment 2's own 1.5 mm/s it does not."""
    from sensgrip.estimation.analyze import SPEED_WITHOUT_DYNAMICS

    assert calibration.dynamics is None
    slow = analyze(grasp_log_92, calibration)
    assert not any("closed at" in n for n in slow.notes)
    fast_log = Log(grasp_log_92.time / 4.0, {n: grasp_log_92.channel(n) for n in ("i_vcm_a", "x_act_m")})
    fast = analyze(fast_log, calibration)
    note = next(n for n in fast.notes if "closed at" in n)
    speed_mm_s = float(note.split("closed at ")[1].split(" mm/s")[0])
    assert speed_mm_s * 1e-3 > SPEED_WITHOUT_DYNAMICS and "--frf" in note


def test_a_fast_closing_with_the_stage_dynamics_is_noted(calibration, twin_backend):
    """With the stage dynamics, F^ reads more and more of the slider's motion through the long derivative window
    above 1 mm/s, which smears the touch's change of speed.  The detector's profile over 0.1 s of travel holds
    that up to ~5 mm/s (1 rad/s: the twin's clamping touches +3-5 um median, 98-100 % within 2 sigma); at
    1.5 rad/s (6-8 mm/s) 88-90 mm touches read +16 to +35 um late, 60-100 % within 2 sigma
    (benchmarks/onset_encoder_phase.py --angular-frequency W).  That grasp says so; Experiment 2's own speed
    (~1.5 mm/s) and 1 rad/s do not."""
    import dataclasses

    from sensgrip.estimation.analyze import SPEED_SMEARED
    from sensgrip.estimation.calibration_file import dynamics_from_chirp
    from sensgrip.experiments import Chirp, Grasp, run
    from sensgrip.units import MM

    with_dynamics = dataclasses.replace(
        calibration, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), calibration.params.k))
    for w, noted in ((0.3, False), (1.0, False), (1.5, True)):
        res = analyze(run(Grasp(diameter=92.0 * MM, periods=1.5, angular_frequency=w), twin_backend, seed=3),
                      with_dynamics)
        note = [n for n in res.notes if "smears the touch's change of speed" in n]
        assert bool(note) == noted
        if noted:
            assert float(note[0].split("closed at ")[1].split(" mm/s")[0]) * 1e-3 > SPEED_SMEARED
            assert not any("holds no stage dynamics" in n for n in res.notes)


def test_several_clamping_passes_are_said_to_be_combined(calibration, twin_backend):
    """A log of several grasps is read as repeated grasps of one object (their onsets combined): said in
    a note, with a WARNING when the passes' onsets spread beyond what one object's creep moves them."""
    from sensgrip.estimation.analyze import PASS_SPREAD_WARNING
    from sensgrip.experiments import Grasp, run
    from sensgrip.units import MM

    log = run(Grasp(diameter=92.0 * MM, periods=2.5), twin_backend, seed=3)  # two clamping passes from the open end
    res = analyze(log, calibration)
    onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert onset.passes == 2
    note = next(n for n in res.notes if "passes from the open gripper" in n)
    assert note.startswith("WARNING") == (onset.spread > PASS_SPREAD_WARNING)
    assert not note.startswith("WARNING")  # one disk, two passes: within its creep


@pytest.fixture(scope="module")
def dynamics_calibration(calibration, twin_backend):
    """The module's calibration with the stage dynamics from a chirp of the same rig (seed 3)."""
    import dataclasses

    from sensgrip.estimation.calibration_file import dynamics_from_chirp
    from sensgrip.experiments import Chirp, run

    return dataclasses.replace(calibration, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3),
                                                                         calibration.params.k))


def _grasp_85(twin_backend, dynamics_calibration, amplitude: float):
    from sensgrip.design.loader import load_design
    from sensgrip.experiments import Grasp, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.units import MM

    log = run(Grasp(diameter=85.0 * MM, periods=1.5, amplitude=amplitude), twin_backend, seed=3)
    return log, analyze(log, dynamics_calibration, GripperModel(load_design("nylon")))


def test_a_second_touch_not_seen_leaves_the_lag_unknown(dynamics_calibration, twin_backend):
    """85 mm, a calibration with the stage dynamics, a peak current of 1.2 A: the grasp does not lock, and
    the second finger touches ~0.3 mm before the turn at the pass's closed end, too close to it to be
    detected.  The fingers were read as one, and the leading proximal force came out 3-6 % high at a ~1 %
    sigma (benchmarks/estimation_figures.py).  The lag is unknown between 0 and the travel since the first
    touch, said in a note, and the sigma holds the truth.  (At the default 1.4 A the second touch, 1 mm
    before the turn, is now found: the next test.)"""
    log, res = _grasp_85(twin_backend, dynamics_calibration, amplitude=0.7)
    assert np.any(log.ground_truth("true_f_proximal_l_n") > 0)  # the second finger did touch
    assert not any(r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING for r in res.pose.transition_regions)
    k = res.end_of_clamping
    assert res.pose.pose[k] == Pose.HALF_CONTACT
    assert any("no second finger's touch seen" in n for n in res.notes)
    got = res.contact_forces_at_end_of_clamping()
    truth = float(log.ground_truth("true_f_proximal_n")[k])  # the right finger leads on the twin
    assert abs(got["proximal"] - truth) <= 2.0 * got["proximal_sigma"]


def test_a_second_touch_in_the_encoders_ripple_gives_the_lag(dynamics_calibration, twin_backend):
    """The same grasp at the default 1.4 A peak: the second finger touches 0.75 mm after the first and 1 mm
    before the turn, inside the encoder's ripple, which hid it (the test above was this log).  It is found
    on F^ less its periodic error, near the twin's touch, and the contact forces read the lag from it."""
    log, res = _grasp_85(twin_backend, dynamics_calibration, amplitude=0.9)
    region = next((r for r in res.pose.transition_regions
                   if r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING), None)
    assert region is not None, "the second finger's touch was not found"
    x, codes = log.channel("x_act_m"), res.pose.path
    second = (log.ground_truth("true_f_proximal_n") > 0) & (log.ground_truth("true_f_proximal_l_n") > 0)
    full_pass = np.arange(x.size) >= int(np.flatnonzero((codes > 0) & (x <= x.min() + 0.2e-3))[0])
    true_end = float(x[np.flatnonzero((codes > 0) & second & full_pass)[0]])  # the reading at the true touch
    # within the stated 2 sigma of the reading at the twin's touch (the 20 um would hold on most
    # seeds; this one is 20-30 um late, at a stated ~45 um: the ripple's remains over the kink)
    assert abs(region.x_end - true_end) <= 2.0 * region.end_uncertainty
    assert not any("no second finger's touch seen" in n for n in res.notes)
    k = res.end_of_clamping
    got = res.contact_forces_at_end_of_clamping()
    truth = float(log.ground_truth("true_f_proximal_n")[k])  # the right finger leads on the twin
    assert abs(got["proximal"] - truth) <= 2.0 * got["proximal_sigma"]


def test_a_relaxed_size_model_reads_the_touches_less_the_hinges_relaxation(calibration, grasp_log_92):
    """A size model in the relaxed frame (fit-size --frame relaxed) reads each touch less the relaxation offset
    the free path's fit on the design gives there (analyze.relaxed_touches); each touch carries sqrt(2) times
    the offset's sigma so that their mean carries it once (the two offsets are one fit's).  Without a design
    analyze refuses it by name."""
    from sensgrip.design import load_design
    from sensgrip.errors import InputError
    from sensgrip.estimation.analyze import relaxed_touches
    from sensgrip.estimation.size import diameter_from_regression, fit_size_model, regression_touches
    from sensgrip.mechanics import GripperModel

    gripper = GripperModel(load_design("nylon"))
    plain = analyze(grasp_log_92, calibration, design=gripper)
    assert plain.relaxation is not None  # the premise: the log's relaxation is resolved
    (x1, s1), (x2, s2) = regression_touches(plain.pose)
    (r1, q1), (r2, q2) = relaxed_touches(plain)
    onset = plain.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    off, sigma = plain.relaxation.offset_at(plain.t, plain.position, onset.index)
    assert (r1, q1) == (x1 - off, float(np.hypot(s1, np.sqrt(2.0) * sigma)))
    # the second finger is free until its own touch: its offset is the free path's fit where the pass reaches
    # its touch, 0.8 mm later (the offset follows X's history: tens of um apart here), not the first's
    k = onset.index + int(np.argmax(plain.position[onset.index:] >= x2))
    assert plain.pose.path[k] == plain.pose.path[onset.index]  # the same clamping pass
    assert x2 - r2 == pytest.approx(plain.relaxation.offset_at(plain.t, plain.position, k)[0], abs=1e-15)
    assert abs((x2 - r2) - off) > 10e-6 and q2 >= s2
    with pytest.raises(InputError, match="relaxed_touches: result must be analyze's with the design"):
        relaxed_touches(analyze(grasp_log_92, calibration))  # no design: no relaxation fit, never read as 0
    x = np.array([1.6, 1.8, 2.0, 2.2, 2.4]) * 1e-3  # a synthetic line in the relaxed frame (SI)
    lag = 0.8e-3 + np.array([20, -20, 10, -10, 0]) * 1e-6
    model = fit_size_model(x, 0.0955 - 2.0 * (x + 0.5 * lag), np.full(5, 2e-6), predictor="finger_mean",
                           second_x=x + lag, frame="relaxed")
    with pytest.raises(InputError, match=r"frame 'relaxed'.*give the design"):
        analyze(grasp_log_92, calibration, size_model=model)
    from sensgrip.estimation.session import analyze_grasps

    with pytest.raises(InputError, match=r"analyze_grasps: .*frame 'relaxed'.*give the design"):
        analyze_grasps(grasp_log_92, calibration, size_model=model)  # refused once, not per grasp
    read = analyze(grasp_log_92, calibration, design=gripper, size_model=model).diameter
    want = diameter_from_regression(r1, q1, model, second=(r2, q2))
    assert (read.diameter, read.uncertainty) == (want.diameter, want.uncertainty)  # the same arithmetic
    assert read.onset_x == pytest.approx(0.5 * (r1 + r2), abs=1e-15)
