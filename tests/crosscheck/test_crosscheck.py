"""MuJoCo as an independent check of sensgrip's mechanics (optional extra ``sensgrip[mujoco]``).

The MJCF tests and the missing-MuJoCo test run everywhere; the engine tests skip with a reason
when MuJoCo is not installed.  The designs are the two committed test designs (tests/data):
nylon with unevenly changed hinge stiffnesses and a four-bar-driven finger that is not the
thesis's linkage.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from sensgrip.cli.main import main
from sensgrip.crosscheck import build_mjcf
from sensgrip.design.loader import load_design
from sensgrip.errors import DesignError, MissingDependencyError

DATA = Path(__file__).resolve().parents[1] / "data"
UNEVEN = DATA / "nylon_uneven_hinges.toml"
FOURBAR = DATA / "fourbar_finger.toml"


def test_mjcf_has_both_fingers_and_one_closure_per_cut_hinge():
    """Nylon: 5 bodies and 7 hinges a finger, so 2 loops a finger; both fingers -> 4 connects and
    4 tendon springs, 10 tree hinges, and one capsule-disk pair per segment and finger."""
    design = load_design("nylon")
    m = build_mjcf(design, (0.046, 0.0), 0.046)
    assert len(m.cut_hinges) == 4 and m.xml.count("<connect ") == 4 and m.xml.count("<fixed ") == 4
    assert len(m.hinge_joints) == 10
    assert m.xml.count("<pair ") == 4 and m.xml.count('type="capsule"') == 4
    assert {c.finger for c in m.contacts} == {"r", "l"}


def test_mjcf_refuses_a_disk_without_radius():
    with pytest.raises(DesignError, match="disk_center and disk_radius go together"):
        build_mjcf(load_design("nylon"), (0.046, 0.0), None)


def test_cli_without_mujoco_says_how_to_get_it(monkeypatch, capsys):
    """A None entry in sys.modules makes ``import mujoco`` fail as if it were not installed."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert main(["crosscheck", "--diameter-mm", "92"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install 'sensgrip[mujoco]'" in err
    from sensgrip.crosscheck import require_mujoco
    with pytest.raises(MissingDependencyError, match=r"sensgrip\[mujoco\]"):
        require_mujoco()


def test_cli_prints_the_agreement_as_json(capsys):
    """The JSON carries the issue's four figures in SI units."""
    pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    assert main(["crosscheck", "--design", str(FOURBAR), "--diameter-mm", "45", "--steps", "21", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["events_agree"] is True
    assert out["max_force_diff_n"] < 1e-9 and out["max_contact_force_diff_n"] < 1e-9  # Newton precision
    assert out["max_onset_diff_m"] < 1e-10 and out["max_stiffness_diff_n_per_m"] < 1e-4


def test_cli_refuses_a_bad_diameter(capsys):
    assert main(["crosscheck", "--diameter-mm", "-3"]) == 2
    assert "--diameter-mm must be a positive number" in capsys.readouterr().err


def test_mujoco_springs_are_the_hinge_energy():
    """MuJoCo's potential energy (joint + tendon springs) at a random pose equals
    sum_h 0.5 k_h (relative rotation of the hinge's two bodies)^2, with the body rotations read
    from MuJoCo's own body frames: checks the tree hinges and the cut-hinge tendons.  Both sides
    are sums of a few float64 terms: 1e-12 relative."""
    mujoco = pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    design = load_design(UNEVEN)
    m = build_mjcf(design)
    model = mujoco.MjModel.from_xml_string(m.xml)
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    data = mujoco.MjData(model)
    data.qpos[:] = np.random.default_rng(8).normal(0.0, 0.1, model.nq)
    mujoco.mj_forward(model, data)

    def angle(body: str) -> float:
        """Rotation about z of a body from MuJoCo's body quaternion [rad] (ground: 0)."""
        if body == "ground":
            return 0.0
        w, _, _, z = data.xquat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)]
        return 2.0 * np.arctan2(z, w)

    expected = 0.0
    for finger in ("r", "l"):
        for h in design.hinges:
            a, b = (b if b in ("ground", "slider") else f"{b}_{finger}" for b in h.bodies)
            rel = np.angle(np.exp(1j * (angle(b) - angle(a))))
            expected += 0.5 * h.stiffness * rel**2
    assert data.energy[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("path, diameter, x_max", [(UNEVEN, 0.092, 6.5e-3), (FOURBAR, 0.045, 8e-3)])
def test_mujoco_statics_agree_with_the_sweep(path, diameter, x_max):
    """Force, contact forces, onsets and stiffness agree far inside the issue's figures (1e-5 N,
    0.1 um): both sides solve the same rigid statics to Newton precision (~1e-12 N measured,
    benchmarks/crosscheck.py); the stiffness is a Richardson-combined difference of MuJoCo's
    force (~1e-6 N/m measured), so 1e-4 N/m."""
    pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    from sensgrip.crosscheck.compare import crosscheck

    r = crosscheck(load_design(path), diameter, x_max=x_max, steps=27)
    assert r.events_agree and {o.kind for o in r.onsets} == {"touch", "lock"}
    assert r.force_diff < 1e-9
    assert r.contact_force_diff < 1e-9
    assert r.locked_rows > 0 and r.locked_contact_force_diff < 1e-9
    assert r.onset_diff < 1e-10
    assert r.stiffness_diff < 1e-4


def test_relaxed_dynamics_force_bias_scales_with_dt_squared():
    """MuJoCo's soft loop closures bias the rested actuator force by ~dt^2 (constraint time
    constant 2 dt): free closing of nylon to X = 5 mm, settled to 1e-10 (far below the bias of
    ~1e-7 N).  Halving dt must divide the error by about 4 (measured 4.00; 3.5 to 4.5 allows
    the higher-order rest), and the Richardson pair must remove nearly all of it (measured
    1e-5 of the fine run's error; asserted below 5 %)."""
    pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    from sensgrip.crosscheck.relax import extrapolate_dt2, relax_sweep
    from sensgrip.mechanics import GripperModel

    design = load_design("nylon")
    x = np.array([0.0, 2.5e-3, 5e-3])
    fine = relax_sweep(design, x, timestep=2e-4, settle_velocity=1e-10, settle_force=1e-10)
    coarse = relax_sweep(design, x, timestep=4e-4, settle_velocity=1e-10, settle_force=1e-10)
    model = GripperModel(design)

    def error(run):
        return abs(run.force[-1] - model.sweep(run.x).force[-1])

    e_fine, e_coarse, e_ext = error(fine), error(coarse), error(extrapolate_dt2(fine, coarse))
    assert 3.5 < e_coarse / e_fine < 4.5
    assert e_ext < 0.05 * e_fine
    assert e_fine < 1e-5  # the force figure, reached by MuJoCo's own dynamics too
