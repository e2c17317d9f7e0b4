"""analyze_arrays against its own output pinned before the throughput work (issue 7): same numbers to round-off.

The fast paths of the force estimate, the path labels, the pose detector and the local stiffness
restructure the arithmetic (vectorised searches, fewer temporaries, other summation orders) and
must not change a result beyond floating-point round-off.  The reference
(``tests/data/analyze_reference_92mm.json``) was written by this file run as a script at the
commit before those changes, on the log the throughput benchmark analyses
(``benchmarks/estimation_figures.py``: a 2-period 92 mm grasp of seed 0, tiled), here 7 copies
(293 k samples: longer than one block of the kriging predictor, 2**18 samples, and than its
exact-evaluation limit, so the tabulated long-log path and a block boundary are exercised), with
the calibration of seed 0 including the stage dynamics from a chirp
(``tests/data/analyze_reference_92mm.toml``, read back, so a change to the calibration fit does
not move the reference).

Regenerate (only when a result is meant to change)::

    python tests/estimation/test_analyze_reference.py                      # calibration fitted again
    python tests/estimation/test_analyze_reference.py --keep-calibration   # the committed one
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.estimation.analyze import AnalysisResult, analyze_arrays
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp, read_calibration, write_calibration
from sensgrip.experiments import Calibration, Chirp, Grasp, run
from sensgrip.units import MM

DATA = FilePath(__file__).resolve().parents[1] / "data"
REFERENCE = DATA / "analyze_reference_92mm.json"
CALIBRATION = DATA / "analyze_reference_92mm.toml"
COPIES = 7
#: every FORCE_STRIDE-th sample of F^ and its sigma, and every STIFFNESS_STRIDE-th grid point of each
#: branch's stiffness, are pinned (the whole arrays would be ~8 MB of JSON)
FORCE_STRIDE = 199
STIFFNESS_STRIDE = 23

# Tolerances (round-off, not physics):
#: F^ [N]: sums of a few terms of ~1 N in another order, ~1e-15 N; 1e-9 N leaves room for the
#: stage-dynamics correction's filter taps (~1e-12 N) and is far below any physical figure (0.08 N)
FORCE_ATOL = 1e-9
#: onset and region positions [m]: the breakpoint's least-squares location moves with the force's
#: round-off by ~1e-15 m; 1e-12 m is a thousandth of the encoder's 1 um count
X_ATOL = 1e-12
#: stiffness [N/m]: a slope over 0.2 mm from force sums whose round-off is ~1e-13 N: ~1e-9 N/m
STIFFNESS_ATOL = 1e-6


def reference_inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tiled grasp log of the throughput benchmark, ``COPIES`` copies: (t [s], I [A], X [m])."""
    g = run(Grasp(diameter=92 * MM, periods=2.0), TwinBackend(), seed=0)
    t1, i1, x1 = g.time, g.channel("i_vcm_a"), g.channel("x_act_m")
    period = t1[-1] + (t1[1] - t1[0])
    t = (t1[None, :] + period * np.arange(COPIES)[:, None]).ravel()
    return t, np.tile(i1, COPIES), np.tile(x1, COPIES)


def fingerprint(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def _runs(codes: np.ndarray) -> list[list[int]]:
    cut = np.flatnonzero(np.diff(codes)) + 1
    return [[int(a), int(codes[a])] for a in np.r_[0, cut]]


def summary(res: AnalysisResult, arrays: bool = True) -> dict:
    """The numbers pinned: onsets, regions, per-sample pose and path (as runs), stiffness medians, and
    with ``arrays`` the stiffness and F^ (the same for both pose methods: pinned once)."""
    out = {
        "onsets": [{"pose": int(o.pose), "path": o.path.value, "x": o.x, "t": o.t, "uncertainty": o.uncertainty,
                    "index": o.index} for o in res.onsets],
        "regions": [{"pose": int(r.pose), "path": r.path.value, "x_start": r.x_start, "x_end": r.x_end,
                     "end_uncertainty": r.end_uncertainty} for r in res.pose.transition_regions],
        "pose_runs": _runs(res.pose.pose),
        "path_runs": _runs(res.pose.path),
        "stiffness_median": {p.label: v for p, v in res.stiffness_median.items()},
        "end_of_clamping": res.end_of_clamping,
    }
    if arrays:
        out["stiffness"] = [{"direction": int(s.direction), "size": int(s.x.size),
                             "x": s.x[::STIFFNESS_STRIDE].tolist(), "k": s.k[::STIFFNESS_STRIDE].tolist(),
                             "sigma": s.sigma[::STIFFNESS_STRIDE].tolist()} for s in res.stiffness]
        out["force"] = res.force.force[::FORCE_STRIDE].tolist()
        out["sigma"] = res.force.sigma[::FORCE_STRIDE].tolist()
    return out


def make_reference(keep_calibration: bool = False) -> None:
    """Write the reference; with ``keep_calibration`` against the committed calibration file (JSON only)."""
    if not keep_calibration:
        b = TwinBackend()
        cal = calibrate_log(run(Calibration(), b, seed=0))
        cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), b, seed=0), cal.params.k))
        write_calibration(CALIBRATION, cal)
    cal = read_calibration(CALIBRATION)
    t, i, x = reference_inputs()
    out = {"inputs_sha256": fingerprint(t, i, x), "n": int(t.size)}
    for method in ("breakpoint", "threshold"):
        out[method] = summary(analyze_arrays(t, i, x, cal, method=method), arrays=method == "breakpoint")
    REFERENCE.write_text(json.dumps(out) + "\n")
    print(f"wrote {REFERENCE}" + ("" if keep_calibration else f" and {CALIBRATION}"))


@pytest.fixture(scope="module")
def pinned() -> tuple[dict, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    ref = json.loads(REFERENCE.read_text())
    inputs = reference_inputs()
    # the twin itself changed: the reference is then of another log and says nothing about analyze
    assert fingerprint(*inputs) == ref["inputs_sha256"], (
        "the twin's grasp log changed since the reference was written; if that was meant, regenerate with "
        "python tests/estimation/test_analyze_reference.py at a commit whose analyze is trusted")
    return ref, inputs


@pytest.mark.parametrize("method", ["breakpoint", "threshold"])
def test_analyze_matches_its_pinned_output(pinned, method) -> None:
    """Onsets to 1e-12 m, F^ to 1e-9 N, stiffness to 1e-6 N/m, poses and paths exactly (module notes)."""
    ref, (t, i, x) = pinned
    want = ref[method]
    got = summary(analyze_arrays(t, i, x, read_calibration(CALIBRATION), method=method), arrays="force" in want)
    assert got["path_runs"] == want["path_runs"]
    assert got["pose_runs"] == want["pose_runs"]
    assert got["end_of_clamping"] == want["end_of_clamping"]
    assert len(got["onsets"]) == len(want["onsets"]) > 0
    for g, w in zip(got["onsets"], want["onsets"], strict=True):
        assert (g["pose"], g["path"], g["index"], g["t"]) == (w["pose"], w["path"], w["index"], w["t"])
        assert g["x"] == pytest.approx(w["x"], abs=X_ATOL, rel=0)
        assert g["uncertainty"] == pytest.approx(w["uncertainty"], abs=X_ATOL, rel=0)
    assert len(got["regions"]) == len(want["regions"])
    for g, w in zip(got["regions"], want["regions"], strict=True):
        assert (g["pose"], g["path"]) == (w["pose"], w["path"])
        assert g["x_start"] == pytest.approx(w["x_start"], abs=X_ATOL, rel=0)
        assert g["x_end"] == pytest.approx(w["x_end"], abs=X_ATOL, rel=0)
        assert g["end_uncertainty"] == pytest.approx(w["end_uncertainty"], abs=X_ATOL, rel=0)
    for p, v in want["stiffness_median"].items():
        assert (got["stiffness_median"][p] is None) == (v is None)
        if v is not None:
            assert got["stiffness_median"][p] == pytest.approx(v, abs=STIFFNESS_ATOL, rel=0)
    if "force" not in want:  # the stiffness and F^ do not depend on the pose method: pinned once
        return
    np.testing.assert_allclose(got["force"], want["force"], rtol=0, atol=FORCE_ATOL)
    # sigma: the same round-off argument (its terms are N^2 sums of the same size)
    np.testing.assert_allclose(got["sigma"], want["sigma"], rtol=0, atol=FORCE_ATOL)
    assert len(got["stiffness"]) == len(want["stiffness"])
    for g, w in zip(got["stiffness"], want["stiffness"], strict=True):
        assert (g["direction"], g["size"]) == (w["direction"], w["size"])
        np.testing.assert_allclose(g["x"], w["x"], rtol=0, atol=X_ATOL)
        np.testing.assert_allclose(g["k"], w["k"], rtol=0, atol=STIFFNESS_ATOL)
        np.testing.assert_allclose(g["sigma"], w["sigma"], rtol=0, atol=STIFFNESS_ATOL)


if __name__ == "__main__":
    sys.exit(make_reference(keep_calibration="--keep-calibration" in sys.argv[1:]))
