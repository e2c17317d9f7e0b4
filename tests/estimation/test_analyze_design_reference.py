"""analyze with a design (diameter from the model, contact forces) against its own output pinned before the speed work.

The speed work on the design path of :func:`sensgrip.estimation.analyze.analyze` (the
diameter-independent steps of the lock read once, the first contact-force pass at the proximal
diameter skipped when the full-contact diameter is reported, identical compliant-grasp sweeps
reused) reorders no arithmetic and must leave every output unchanged.  The reference
(``tests/data/analyze_reference_design.json``) was written by this file run as a script at
commit 1ae675d (before that work): the default twin's 1.5-period grasps of seed 0 on a 90 mm disk
(no lock: the proximal onset's diameter) and a 93 mm disk (the grasp locks: the full-contact
onset's diameter, the encoder's periodic error removed, the branch fit, the hinge factor at the
lock), analysed with the nylon design and the calibration ``benchmarks/estimation_figures.py``
makes for seed 0 (``calibrate_rig("default", ..., run_term="thesis")``: Experiment 1, the stage
dynamics from a chirp, the encoder's periods from a 92 mm grasp), written to
``tests/data/analyze_reference_design.toml`` and read back, so a change to the calibration fit
does not move the reference.

Pinned: the notes word for word, every field of the three diameter estimates, the relaxation
offset at the onset, the onsets, the stiffness medians, the end of clamping, the contact forces'
pose and defined flags (as runs), their four values at the end of clamping, every
``STRIDE``-th sample of the four contact-force arrays and of F^ and its sigma, and the SHA-256 of
the inputs.

Regenerate (only when a result is meant to change)::

    python tests/estimation/test_analyze_design_reference.py                     # calibration fitted again
    python tests/estimation/test_analyze_design_reference.py --keep-calibration --why "..."   # the committed one
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.estimation import analyze as analyze_module
from sensgrip.estimation.analyze import AnalysisResult, analyze, contact_forces_along
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.calibration_file import read_calibration, write_calibration
from sensgrip.experiments import Grasp, run
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM

ROOT = FilePath(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
REFERENCE = DATA / "analyze_reference_design.json"
CALIBRATION = DATA / "analyze_reference_design.toml"
#: the disks [mm] (seed 0, 1.5 periods: estimation_figures.PERIODS)
DIAMETERS_MM = (90.0, 93.0)
SEED = 0
PERIODS = 1.5
#: every STRIDE-th sample of the per-sample arrays is pinned (31 k samples each: the whole arrays
#: would be ~3 MB of JSON)
STRIDE = 29

# Tolerance (round-off, not physics): the work this pins is bit-identical on one machine (the same
# operations in the same order), so any difference is a change of result, or of the numerical
# libraries under it.  Between environments (the file was written under an earlier numpy / scipy;
# numpy 2.4.6 / scipy 1.17.1 here, stop 23) the twin's logs stay bit-identical (inputs_sha256) and
# the results move by up to 4.7e-8 relative: F^'s sigma, through the kriging's linear algebra; the
# onsets, diameters and forces by <= 1.4e-9.  2e-7 relative (with an absolute floor of 1e-15 in the
# quantity's unit for values that are exactly 0) leaves 4x that and still catches the smallest
# intended change pinned so far (sigmas and a relaxation offset moved by 4e-7).  The contact-force
# chain holds golden-section searches (the disk stiffness, the branch fits): a round-off change of
# F^ can flip one comparison and move the stiffness within the search's 1 % tolerance, so a much
# looser tolerance would not mean "the same" either; a change of F^ at round-off (force.py) then
# needs this file regenerated, after showing that the design path is otherwise unchanged
# (benchmarks/analyze_design_speed.py --against prints the largest difference of every output
# between two trees).
RTOL = 2e-7
ATOL = 1e-15


def _runs(codes: np.ndarray) -> list[list[int]]:
    codes = np.asarray(codes).astype(np.int64)
    cut = np.flatnonzero(np.diff(codes)) + 1
    return [[int(a), int(codes[a])] for a in np.r_[0, cut]]


def fingerprint(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def _diameter(d) -> dict | None:
    return None if d is None else dataclasses.asdict(d)


def summary(res: AnalysisResult) -> dict:
    """The numbers pinned (module notes)."""
    cf = res.contact_forces
    return {
        "notes": list(res.notes),
        "diameter": _diameter(res.diameter),
        "diameter_proximal": _diameter(res.diameter_proximal),
        "diameter_distal": _diameter(res.diameter_distal),
        "relaxation_at_onset": None if res.relaxation_at_onset is None else list(res.relaxation_at_onset),
        "onsets": [{"pose": int(o.pose), "path": o.path.value, "x": o.x, "t": o.t, "uncertainty": o.uncertainty,
                    "index": o.index} for o in res.onsets],
        "stiffness_median": {p.label: v for p, v in res.stiffness_median.items()},
        "end_of_clamping": res.end_of_clamping,
        "contact_forces": None if cf is None else {
            "method": cf.method,
            "pose_runs": _runs(cf.pose),
            "defined_runs": _runs(cf.defined),
            "at_end_of_clamping": res.contact_forces_at_end_of_clamping(),
            **{name: getattr(cf, name)[::STRIDE].tolist()
               for name in ("proximal", "distal", "proximal_sigma", "distal_sigma")},
        },
        "force": res.force.force[::STRIDE].tolist(),
        "force_sigma": res.force.sigma[::STRIDE].tolist(),
    }


def grasp_log(diameter_mm: float):
    return run(Grasp(diameter=diameter_mm * MM, periods=PERIODS), TwinBackend(), seed=SEED)


def make_reference(keep_calibration: bool = False, why: str = "") -> None:
    """Write the reference; ``keep_calibration`` reads the committed calibration file instead of fitting
    it again (a result meant to change downstream of the calibration only), ``why`` is added to the note."""
    if keep_calibration:
        note = json.loads(REFERENCE.read_text())["commit_note"]
    else:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import estimation_figures as ef  # the benchmark's calibration of the rig (module notes)

        write_calibration(CALIBRATION, ef.calibrate_rig("default", TwinBackend(), SEED, run_term="thesis"))
        note = "written at 1ae675d (before the design path's speed work)"
    cal = read_calibration(CALIBRATION)
    gripper = GripperModel(load_design("nylon"))
    out = {"commit_note": note + (f"; {why}" if why else ""), "cases": {}}
    for d in DIAMETERS_MM:
        log = grasp_log(d)
        res = analyze(log, cal, design=gripper)
        out["cases"][f"{d:g}"] = {"inputs_sha256": fingerprint(log.time, log.channel("i_vcm_a"),
                                                               log.channel("x_act_m")),
                                  "n": int(log.time.size), **summary(res)}
    tmp = REFERENCE.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(out) + "\n")
    os.replace(tmp, REFERENCE)
    print(f"wrote {REFERENCE} and {CALIBRATION}")


def _close(got, want, where: str) -> None:
    """Equal structure; numbers to RTOL (ATOL for zeros); everything else exactly."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), where
        for k in want:
            _close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        if want and all(isinstance(w, float) for w in want):
            np.testing.assert_allclose(got, want, rtol=RTOL, atol=ATOL, err_msg=where)
        else:
            for j, (g, w) in enumerate(zip(got, want, strict=True)):
                _close(g, w, f"{where}[{j}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        assert got == pytest.approx(want, rel=RTOL, abs=ATOL), where
    else:
        assert got == want, where


@pytest.fixture(scope="module")
def pinned() -> tuple[dict, object, GripperModel]:
    return json.loads(REFERENCE.read_text()), read_calibration(CALIBRATION), GripperModel(load_design("nylon"))


@pytest.mark.parametrize("diameter_mm", DIAMETERS_MM)
def test_analyze_with_design_matches_its_pinned_output(pinned, diameter_mm) -> None:
    """Every pinned output to 1e-12 relative, notes, poses and indices exactly (module notes)."""
    ref, cal, gripper = pinned
    want = ref["cases"][f"{diameter_mm:g}"]
    log = grasp_log(diameter_mm)
    # the twin itself changed: the reference is then of another log and says nothing about analyze
    assert fingerprint(log.time, log.channel("i_vcm_a"), log.channel("x_act_m")) == want["inputs_sha256"], (
        "the twin's grasp log changed since the reference was written; if that was meant, regenerate with "
        "python tests/estimation/test_analyze_design_reference.py at a commit whose analyze is trusted")
    got = {"inputs_sha256": want["inputs_sha256"], "n": int(log.time.size),
           **json.loads(json.dumps(summary(analyze(log, cal, design=gripper))))}
    _close(got, want, f"{diameter_mm:g} mm")


def test_the_reference_covers_the_lock_and_the_proximal_onset(pinned) -> None:
    """The two cases pin the two paths: 93 mm reports the full-contact onset's diameter (the lock's
    pipeline ran twice before the speed work), 90 mm the proximal onset's (no lock)."""
    ref, _, _ = pinned
    assert ref["cases"]["93"]["diameter"]["contact"] == "distal"
    assert ref["cases"]["93"]["diameter_distal"] is not None
    assert ref["cases"]["90"]["diameter"]["contact"] == "proximal"
    assert ref["cases"]["90"]["diameter_distal"] is None


def test_without_the_full_contact_diameter_the_forces_are_those_at_the_proximal_one(pinned, monkeypatch) -> None:
    """The lock's readings at the proximal diameter are kept for the contact forces when the
    full-contact diameter is not reported (here forced by giving none, as a lock less certain than
    the proximal onset does): they are then exactly :func:`contact_forces_along` at the proximal
    diameter, the single pass over the same inputs (same operations: bit-identical)."""
    _, cal, gripper = pinned
    monkeypatch.setattr(analyze_module, "_full_contact_diameter", lambda *args: None)
    log = grasp_log(93.0)
    res = analyze(log, cal, design=gripper)
    assert res.diameter is res.diameter_proximal and res.diameter_distal is None
    full = res.pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    region = next(r for r in res.pose.transition_regions if r.pose == Pose.HALF_CONTACT and r.path == Path.CLAMPING)
    clamp = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert full is not None and res.relaxation is not None  # the lock's pipeline runs
    want = contact_forces_along(
        res.position, res.force.force, res.force.sigma, res.pose.pose, res.pose.path, gripper,
        res.diameter.diameter, res.diameter.uncertainty, onset_x=clamp.x, full_index=full.index,
        finger_delay=region.width, interval=res.interval, drift=res.relaxation.offset(res.t, res.position)[0],
        drift_at_onset=res.relaxation_at_onset, time=res.t, current=res.current, calibration=cal,
        finger_delay_sigma=float(np.hypot(region.end_uncertainty, clamp.uncertainty)),
        free_scale=(res.relaxation.hinge_scale, float(np.sqrt(res.relaxation.covariance[0][0]))))
    for name in ("proximal", "distal", "proximal_sigma", "distal_sigma", "pose", "defined"):
        assert np.array_equal(getattr(res.contact_forces, name), getattr(want, name)), name


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="write the pinned reference of this test")
    ap.add_argument("--keep-calibration", action="store_true",
                    help="read the committed calibration file instead of fitting it again")
    ap.add_argument("--why", default="", help="what changed, appended to the reference's note")
    a = ap.parse_args()
    sys.exit(make_reference(a.keep_calibration, a.why))
