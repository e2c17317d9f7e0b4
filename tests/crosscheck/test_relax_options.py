"""The knobs ``benchmarks/run.py`` turns when it searches MuJoCo's best settings (issue 8 §2)."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError

X = np.array([0.0, 0.5e-3, 1.0e-3])  # three free set-points [m]: a relaxation of a few hundred steps


def test_options_reach_the_model_and_keep_the_answer():
    """Euler instead of implicitfast and a longer settling-check interval change how MuJoCo gets
    to rest, not where: the free forces agree within what settling leaves in them (a force
    imbalance below 1e-6 N and a slider speed below 1e-6 m/s against 28 N s/m of slide
    damping: 3e-5 N), so 1e-4 N."""
    mujoco = pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    from sensgrip.crosscheck.relax import relax_sweep

    design = load_design("nylon")
    base = relax_sweep(design, X, timestep=8e-4, settle_velocity=1e-6, settle_force=1e-6)
    tuned = relax_sweep(design, X, timestep=8e-4, settle_velocity=1e-6, settle_force=1e-6, check_every=20,
                        options={"integrator": mujoco.mjtIntegrator.mjINT_EULER})
    assert np.allclose(tuned.force, base.force, rtol=0, atol=1e-4)
    assert tuned.steps % 20 == 0  # settling is tested every 20 steps


def test_an_unknown_option_is_refused_by_name():
    pytest.importorskip("mujoco", reason="MuJoCo is optional: pip install 'sensgrip[mujoco]'")
    from sensgrip.crosscheck.relax import relax_sweep

    with pytest.raises(InputError, match=r"options: MuJoCo's mjOption has no attribute 'integrater'"):
        relax_sweep(load_design("nylon"), X, options={"integrater": 0})
    with pytest.raises(InputError, match=r"check_every"):
        relax_sweep(load_design("nylon"), X, check_every=0)
