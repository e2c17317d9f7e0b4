"""The runner: Experiment 1 settled rows, repeatability concatenation, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.encoder import EncoderParams
from sensgrip.devices.vcm import force_constant
from sensgrip.experiments import (
    Calibration,
    Grasp,
    Repeatability,
    run,
    split_runs,
    total_samples,
)
from sensgrip.units import G0, GRAM, MM


@pytest.fixture(scope="module")
def backend():
    return TwinBackend()


def test_calibration_rows_satisfy_eq_19() -> None:
    """Vertical stage with weights: each settled row satisfies eq 19 with F_act = m g,
    K_f(X) I - K X = m g.  Ideal encoder; the true coil current (the perfect source reads the
    command, the amplifier scatters by ~1 %).  Tolerance K * 1 um: the residual ringing of a
    6 s dwell averaged over its last second (100 g: 1 / (zeta w) = 0.9 s)."""
    twin = TwinBackend(encoder=EncoderParams.ideal())
    protocol = Calibration(currents=(0.2, 0.8), masses=(0.0, 100 * GRAM), rate_hz=500.0)
    log = run(protocol, twin, seed=1)
    assert log.n_samples == 4
    stage, vcm = twin.config.stage, twin.config.vcm
    x, i = log.channel("x_act_m"), log.ground_truth("true_i_vcm_a")
    m = log.channel("load_mass_kg")
    np.testing.assert_array_equal(m, [0.0, 0.0, 0.1, 0.1])
    f_act = force_constant(x, vcm.kf_a, vcm.kf_b, vcm.kf_c) * i - stage.stiffness * x
    np.testing.assert_allclose(f_act, m * G0, atol=stage.stiffness * 1e-6)
    np.testing.assert_allclose(log.ground_truth("true_f_act_n"), m * G0, rtol=1e-12)
    np.testing.assert_array_equal(log.channel("i_cmd_a"), [0.2, 0.8, 0.2, 0.8])
    assert np.all(np.diff(log.time) > 0)
    assert "rows" in log.metadata


def test_repeatability_runs_share_the_disk_not_its_placement(backend) -> None:
    """III.A: runs on one disk share the physical disk (its shape error) but each mounts it again
    (its own lateral placement), inherits the previous run's coil temperature, and splits back
    into runs with their own truth."""
    protocol = Repeatability(grasp=Grasp(diameter=94 * MM, rate_hz=100.0), repetitions=4)
    log = run(protocol, backend, seed=8)
    assert log.n_samples == total_samples(protocol)
    runs = split_runs(log)
    assert [r.metadata["repetition"] for r in runs] == [0, 1, 2, 3]
    truth = [r.ground_truth_metadata() for r in runs]
    eff = [t["disk"]["effective_diameter_m"] for t in truth]
    assert eff == [eff[0]] * 4  # one physical disk
    lateral = [t["disk"]["placement_lateral_m"] for t in truth]
    assert len(set(lateral)) == 4 and max(map(abs, lateral)) < 5 * backend.config.imperfections.disk_placement_std
    temps = [t["run_start"]["temperature_rise_k"] for t in truth]
    assert temps[0] == 0.0 and all(b > a for a, b in zip(temps, temps[1:]))  # the coil keeps warming
    assert [t["disk"]["effective_diameter_m"] for t in log.ground_truth_metadata()["runs"]] == eff


def test_default_backend_is_the_twin() -> None:
    log = run(Grasp(rate_hz=50.0), seed=0)
    assert "true_pose" in log.channels and log.metadata["design"]["name"] == "nylon"


def test_calibration_log_feeds_the_eq_20_fit() -> None:
    """Experiment 1 on the twin, fitted by the thesis's least squares (eq 20) from measured
    channels only.  With a shunt the guide stiffness comes back within 0.5 % and the force
    constant within 1 % (the shunt's 0.2 % gain error and 1 mA offset); with the thesis's
    'perfect source' the amplifier's ~1 % gain scatter stays in the residual, which then spans
    tenths of a newton - the order of the +-0.08 N the thesis reports (III.B)."""
    from sensgrip.estimation.calibration import fit_calibration_from_log

    protocol = Calibration(masses=(0.0, 50 * GRAM, 100 * GRAM, 200 * GRAM), rate_hz=200.0)
    shunt = fit_calibration_from_log(run(protocol, TwinBackend(current_sensor="shunt"), seed=0))
    vcm, stage = TwinBackend().config.vcm, TwinBackend().config.stage
    assert shunt.params.k == pytest.approx(stage.stiffness, rel=5e-3)
    assert shunt.params.c == pytest.approx(vcm.kf_c, rel=1e-2)
    perfect = fit_calibration_from_log(run(protocol, TwinBackend(), seed=0))
    assert 0.02 < perfect.max_abs_residual < 0.3
    assert perfect.max_abs_residual > 5 * shunt.max_abs_residual
