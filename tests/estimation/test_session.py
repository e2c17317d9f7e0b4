"""A session log of several grasps cut into grasps, each analysed on its own (sensgrip.estimation.session)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.analyze import analyze, analyze_arrays, measured_inputs
from sensgrip.estimation.pose import BRANCH_HYSTERESIS
from sensgrip.estimation.session import HINGE_CHECK_TAIL, OPEN_MARGIN, analyze_grasps, hinge_factor_check, split_grasps
from sensgrip.experiments import Session, run
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM

#: three disks: a proximal-only grasp, and two that lock; closing in 7 s, not Experiment 2's 10.5 s,
#: to keep the log short (48 s): 2.2 mm/s at the touch
SESSION = Session(diameters=(89.0 * MM, 92.0 * MM, 94.0 * MM), closing=7.0, dwell=1.0, hold=1.0)


@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


@pytest.fixture(scope="module")
def session_log(twin_backend):
    return run(SESSION, twin_backend, seed=3)


@pytest.fixture(scope="module")
def nylon():
    return GripperModel(load_design("nylon"))


def _pulses(n_grasps: int, back_off: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """X of ``n_grasps`` closings from -2 mm to 6 mm with 1 s waits open, at 1 kHz; ``back_off`` [m]: the
    second grasp backs off that far at its closed end and closes again (a re-grasp in contact)."""
    rate = 1000.0
    wait = np.full(1000, -2.0e-3)
    ramp = -2.0e-3 + 8.0e-3 * 0.5 * (1 - np.cos(np.linspace(0, np.pi, 3000)))
    parts = []
    for k in range(n_grasps):
        closing = ramp
        if k == 1 and back_off:
            dip = ramp[-1] - back_off * np.sin(np.linspace(0, np.pi, 800))
            closing = np.concatenate([ramp, dip])
        parts += [wait, closing, closing[::-1][-3000:]]
    x = np.concatenate(parts + [wait])
    return np.arange(x.size) / rate, x


def test_grasps_start_where_the_slider_arrives_open():
    """Three closings with 1 s waits: three grasps, each from its wait's first sample (within the
    50 um that confirms a turn: the wait is flat here), the first from the log's start."""
    t, x = _pulses(3)
    spans, notes = split_grasps(t, x)
    assert len(spans) == 3 and not notes
    assert spans[0].start == 0 and spans[-1].stop == x.size
    assert all(a.stop == b.start for a, b in zip(spans, spans[1:]))  # every sample in one grasp
    for s in spans[1:]:
        # the wait starts 1000 samples before its closing, right after the previous opening, which
        # comes within 50 um of the open end a few samples before it
        assert x[s.start] <= -2.0e-3 + BRANCH_HYSTERESIS
        assert x[s.start - 1] > -2.0e-3 + BRANCH_HYSTERESIS
        assert s.opens_from == pytest.approx(-2.0e-3, abs=BRANCH_HYSTERESIS)


def test_a_back_off_in_contact_stays_inside_its_grasp():
    """A 0.5 mm back-off at 6 mm (far from the open end) is no new grasp, and is said in a note."""
    t, x = _pulses(3, back_off=0.5e-3)
    spans, notes = split_grasps(t, x)
    assert len(spans) == 3
    assert len(notes) == 1 and "1 time(s)" in notes[0] and "re-grasp" in notes[0]
    # the same back-off deeper than the margin reopens the gripper: a grasp of its own
    deep, _ = split_grasps(t, x, open_margin=8.0e-3)  # the turn at 5.5 mm, 7.5 mm from the open end
    assert len(deep) == 4


def test_split_grasps_refuses_a_bad_margin():
    t, x = _pulses(2)
    with pytest.raises(InputError, match="open_margin"):
        split_grasps(t, x, open_margin=0.0)


def test_each_grasp_of_a_session_reads_its_own_disk(session_log, calibration, nylon):
    """The session's three disks, each grasp analysed on its own samples: its diameter within 3 stated
    sigma of its disk's effective diameter (3, not 2: three readings, each a 95 % claim; the 20-seed
    coverage is benchmarks/session_grasps.py's)."""
    grasps, notes = analyze_grasps(session_log, calibration, design=nylon)
    assert len(grasps) == len(SESSION.diameters) and not notes
    truth = session_log.ground_truth_metadata()["runs"]
    for g, run_truth in zip(grasps, truth):
        assert g.error is None
        d = g.result.diameter
        eff = run_truth["disk"]["effective_diameter_m"]
        assert abs(d.diameter - eff) <= 3.0 * d.uncertainty, (g.span, d.diameter / MM, eff / MM)


def test_a_grasp_reads_as_its_samples_logged_alone(session_log, calibration):
    """Every grasp's analysis is, bit for bit, that of its samples given as a log of their own (no
    design: the slicing is what is tested, and the design's chain reads the same arrays)."""
    grasps, _ = analyze_grasps(session_log, calibration)
    t, i, x, _ = measured_inputs(session_log)
    for g in grasps:
        s = g.span.samples
        alone = analyze_arrays(t[s], i[s], x[s], calibration)
        assert alone.onsets == g.result.onsets and alone.notes == g.result.notes
        assert np.array_equal(alone.force.force, g.result.force.force)


def test_the_whole_session_read_as_one_object_warns_and_names_per_grasp(session_log, calibration):
    """Without --per-grasp, the passes of three disks are combined: the note is a WARNING and says how
    to analyse each grasp."""
    res = analyze(session_log, calibration)
    note = next(n for n in res.notes if "passes from the open gripper" in n)
    assert note.startswith("WARNING") and "--per-grasp" in note


def test_a_grasp_that_cannot_be_analysed_is_reported_not_raised(session_log, calibration):
    """The log ends 0.3 mm into a new closing: that piece moves less than two intervals; it is
    returned with its reason, and the grasps before it are read."""
    t, i, x, _ = measured_inputs(session_log)
    extra = 300
    x_tail = x[-1] + np.linspace(0.0, 0.3e-3, extra)  # > 50 um: the turn is confirmed
    dt = t[1] - t[0]
    log = Log(np.r_[t, t[-1] + dt * np.arange(1, extra + 1)], {"i_vcm_a": np.r_[i, np.full(extra, i[-1])],
                                                                 "x_act_m": np.r_[x, x_tail]})
    grasps, _ = analyze_grasps(log, calibration)
    assert len(grasps) == len(SESSION.diameters) + 1
    assert all(g.error is None for g in grasps[:-1])
    assert grasps[-1].result is None and "slider moved only" in grasps[-1].error
    assert grasps[-1].error.startswith(f"grasp {len(grasps)}:")


def test_analyze_grasps_checks_what_every_grasp_shares(session_log, calibration):
    with pytest.raises(InputError, match="calibration must be a ForceCalibration"):
        analyze_grasps(session_log, object())
    with pytest.raises(InputError, match="method"):
        analyze_grasps(session_log, calibration, method="level")


def test_cli_per_grasp_json_and_plot(tmp_path, session_log, calibration_log, capsys):
    """``sensgrip analyze --per-grasp --json --plot``: one entry per grasp with analyze's keys (no design:
    the onsets only, each grasp's own: a smaller disk touches later), the session's PNG; a margin that is
    no positive number is refused in one line (exit 2)."""
    from sensgrip.cli.main import main
    from sensgrip.io.formats import write_log

    log_path, cal_log = tmp_path / "session.npz", tmp_path / "cal.npz"
    write_log(session_log, log_path)
    write_log(calibration_log, cal_log)
    assert main(["calibrate", str(cal_log), "--out", str(tmp_path / "stage.toml")]) == 0
    capsys.readouterr()
    plot = tmp_path / "session.png"
    assert main(["analyze", str(log_path), "--calibration", str(tmp_path / "stage.toml"),
                 "--per-grasp", "--json", "--plot", str(plot)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["per_grasp"] and data["n_grasps"] == 3 and data["open_margin_m"] == OPEN_MARGIN
    first_touch = []
    for entry in data["grasps"]:
        assert entry["error"] is None and entry["contact_detected"] and entry["object_diameter_m"] is None
        onset = next(o for o in entry["contact_onsets"] if o["path"] == "clamping" and o["pose"] == "half_contact")
        assert onset["passes"] == 1 and entry["t_start_s"] <= onset["t_s"] <= entry["t_stop_s"]
        first_touch.append(onset["x_act_m"])
    # 89, 92, 94 mm: the larger disk is touched ~1-1.5 mm of X earlier (eq 18), far beyond an onset's
    # 0.02 mm sigma; combined passes would have given one X for all three
    assert first_touch[0] - first_touch[1] > 0.5 * MM and first_touch[1] - first_touch[2] > 0.5 * MM
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["analyze", str(log_path), "--calibration", str(tmp_path / "stage.toml"), "--per-grasp",
                 "--open-margin-mm", "-1"]) == 2
    assert "--open-margin-mm" in capsys.readouterr().err
    assert main(["analyze", str(log_path), "--calibration", str(tmp_path / "stage.toml"), "--open-margin-mm", "2"]) == 2
    assert "only with --per-grasp" in capsys.readouterr().err


def _robot_session(backend, calibration, gripper, diameters, seed):
    """A grasp controller's grasps on one StepTwin (the hinges' creep carried from grasp to grasp), the
    disk changed while open as the twin makes a run's disk; the log and each grasp's disk as made [m]."""
    from sensgrip.commands import CommandProfile
    from sensgrip.online.controller import GraspSettings, grasp_monitor_config, run_grasp
    from sensgrip.online.monitor import Monitor
    from sensgrip.twin.simulate import twin_disk
    from sensgrip.twin.stepper import StepTwin

    settings = GraspSettings(force=2.0)
    twin = StepTwin(backend.config, diameters[0], seed=seed, initial_current=settings.open_current)
    eff = []
    for k, d in enumerate(diameters):
        if k:
            profile = CommandProfile("closed-loop", "current", settings.rate_hz, np.zeros(2), gripper_coupled=True,
                                     disk_diameter=d, repetition=k)
            twin.give_way(twin.time, twin_disk(profile, backend.config, twin.entropy))
        assert run_grasp(twin, Monitor(grasp_monitor_config(calibration, gripper)), settings).detected
        eff.append(float(twin.disk.diameter))
    return twin.log(), eff


def test_a_robots_short_grasps_state_their_diameter_to_what_they_know(twin_backend, calibration, nylon):
    """Two controller grasps (2 mm/s closing, 1 A/s release: the detector sees no end of contact on the
    fast release): each grasp's diameter within 2 stated sigma of its disk, and that sigma below
    0.25 mm.  The old fit read the missed release's contact as free travel (g 1.4-1.6 against the
    twin's 1.2) and stated such grasps at +-0.375 mm median with errors of 0.064 mm.  0.25 mm: twice
    the median stated sigma over 20 robot sessions with the fix (0.115 mm; errors 0.054 mm median),
    above 70 of their 79 grasps' (benchmarks/session_robot_grasps.py; the old fit stated 47 of 79
    looser).  Not every grasp: a session's first grasp can leave beta and tau loose (seed 1 here: beta
    at its 0.9 bound, the second grasp +-0.37 mm, its error within 2 sigma; session.py's module notes);
    seed 2's fits fix them (beta 0.09-0.11, tau 1.5-2 s)."""
    log, eff = _robot_session(twin_backend, calibration, nylon, (92.0 * MM, 89.0 * MM), seed=2)
    grasps, _ = analyze_grasps(log, calibration, design=nylon)
    assert len(grasps) == 2
    for g, e in zip(grasps, eff):
        d = g.result.diameter
        assert d.uncertainty < 0.25 * MM, (g.span.index, d.uncertainty / MM)
        assert abs(d.diameter - e) <= 2.0 * d.uncertainty, (g.span.index, (d.diameter - e) / MM, d.uncertainty / MM)
        # the gripper's hinge factor, read on the grasp's free travel: the twin's 1.2 within 3 stated sigma
        fit = g.result.relaxation
        assert abs(fit.hinge_scale - 1.2) < 3.0 * np.sqrt(fit.covariance[0][0])


def _with_hinge_factor(index: int, g: float, sigma: float):
    """A grasp whose result holds only a relaxation fit of hinge factor ``g`` +- ``sigma`` (what the check reads)."""
    from types import SimpleNamespace

    from sensgrip.estimation.relaxation import FreeRelaxationFit
    from sensgrip.estimation.session import GraspAnalysis, GraspSpan

    cov = np.diag([sigma ** 2, 1e-4, 1e-8, 0.1])
    fit = FreeRelaxationFit(fraction=0.12, time_constant=5.0, initial_position=0.0, hinge_scale=g,
                            covariance=tuple(map(tuple, cov)), residual_rms=0.01, correlation_time=10.0,
                            samples=1000, t0=0.0)
    span = GraspSpan(index=index, start=index * 10, stop=index * 10 + 10, t_start=float(index), t_stop=index + 0.5,
                     opens_from=-2e-3)
    return GraspAnalysis(span, SimpleNamespace(relaxation=fit))


def test_grasps_whose_hinge_factors_disagree_are_said_in_the_session_notes():
    """One gripper, one hinge factor: 1.25 and 1.26 +- 0.05 agree (no note); 1.25 and 1.60 +- 0.05 lie
    7 sigma apart (chi-square 24.5 on 1 degree of freedom, tail 7e-7 < 1 %), and the note names both."""
    assert hinge_factor_check([_with_hinge_factor(1, 1.25, 0.05), _with_hinge_factor(2, 1.26, 0.05)]) is None
    assert hinge_factor_check([_with_hinge_factor(1, 1.25, 0.05)]) is None  # nothing to compare with
    note = hinge_factor_check([_with_hinge_factor(1, 1.25, 0.05), _with_hinge_factor(2, 1.60, 0.05)])
    assert note.startswith("WARNING") and "chi-square 24.5 on 1" in note
    assert "grasp 1 1.250 +- 0.050" in note and "grasp 2 1.600 +- 0.050" in note
    # the boundary: a chi-square whose tail is just above 1 % (6.6 on 1 degree of freedom) stays quiet
    gap = 0.05 * np.sqrt(2.0 * 6.6)
    assert hinge_factor_check([_with_hinge_factor(1, 1.25, 0.05), _with_hinge_factor(2, 1.25 + gap, 0.05)]) is None
    assert HINGE_CHECK_TAIL == 0.01
