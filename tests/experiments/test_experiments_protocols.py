"""Protocols are validated data; the profiles they imply follow the thesis's test plan."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.experiments import (
    PROTOCOLS,
    TABLE_8_CURRENTS,
    Calibration,
    Chirp,
    Grasp,
    Repeatability,
    VoltageStep,
)
from sensgrip.units import GRAM, MM


def test_registry_names_match_the_cli() -> None:
    assert set(PROTOCOLS) == {"calibration", "grasp", "repeatability", "chirp", "step", "session"}


def test_grasp_is_the_experiment_2_sine() -> None:
    """II.G2: 0.5 + 0.9 sin(0.3 t) A for at least one period 2 pi / 0.3 = 20.94 s."""
    g = Grasp()
    (p,) = g.profiles()
    assert g.period == pytest.approx(2 * math.pi / 0.3, rel=1e-15)
    assert p.duration >= g.period and p.duration - g.period < 1 / g.rate_hz
    assert p.gripper_coupled and p.disk_diameter == pytest.approx(92 * MM) and p.tilt == 0.0
    np.testing.assert_allclose(p.command, 0.5 + 0.9 * np.sin(0.3 * p.time), rtol=0, atol=1e-12)


@pytest.mark.parametrize("diameter", [-92 * MM, 0.0, math.inf, 92.0])
def test_grasp_refuses_bad_diameters(diameter) -> None:
    with pytest.raises(InputError, match=r"Grasp: diameter must be a finite number > 0 and <= 0.5 \[m\]"):
        Grasp(diameter=diameter)


def test_calibration_is_experiment_1() -> None:
    """II.G1 / 5.5.5: vertical stage, 0/50/100 g, Table 8 currents, gripper decoupled."""
    c = Calibration()
    assert c.currents == TABLE_8_CURRENTS == (0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4)
    profiles = c.profiles()
    assert [p.hung_mass for p in profiles] == [0.0, 50 * GRAM, 100 * GRAM]
    for k, p in enumerate(profiles):
        assert p.tilt == pytest.approx(math.pi / 2) and not p.gripper_coupled
        assert p.n_samples == len(TABLE_8_CURRENTS) * c.samples_per_step
        assert p.t0 == pytest.approx(k * p.n_samples / c.rate_hz)
    with pytest.raises(InputError, match=r"average must be a finite number > 0 and <= 6"):
        Calibration(average=7.0)
    with pytest.raises(InputError, match=r"masses must be distinct"):
        Calibration(masses=(0.0, 0.0))


def test_repeatability_defaults_and_time_layout() -> None:
    r = Repeatability()
    assert r.repetitions == 14 and r.grasp.diameter == pytest.approx(94 * MM)
    profiles = r.profiles()
    assert [p.repetition for p in profiles] == list(range(14))
    for a, b in itertools.pairwise(profiles):
        assert b.t0 > a.t0 + a.duration  # strictly after: one concatenated time axis
    with pytest.raises(InputError, match=r"Repeatability: repetitions must be an integer >= 1 and <= 1000"):
        Repeatability(repetitions=0)


def test_chirp_stays_small_and_in_band() -> None:
    c = Chirp()
    (p,) = c.profiles()
    assert not p.gripper_coupled
    assert p.command[0] == pytest.approx(c.bias, abs=1e-15)  # starts at the operating point
    assert np.max(np.abs(p.command - c.bias)) == pytest.approx(c.amplitude, rel=1e-3)
    assert c.f_start < 9.5 < c.f_stop
    with pytest.raises(InputError, match=r"f_stop must be a finite number > 2 and <= 500"):
        Chirp(f_stop=600.0)


def test_voltage_step_profile() -> None:
    s = VoltageStep()
    (p,) = s.profiles()
    assert p.mode == "voltage" and p.unit == "V"
    assert np.all(p.command[p.time < 0] == 0.0) and np.all(p.command[p.time >= 0] == 10.7)
    assert p.time[-1] >= 2000.0 >= 3 * 444  # several thermal time constants R_T C_T (5.5.2)


@pytest.mark.parametrize("protocol", [Calibration(), Grasp(), Repeatability(repetitions=2), Chirp(), VoltageStep()])
def test_descriptions_are_plain_json(protocol) -> None:
    d = protocol.to_dict()
    assert d["name"] == protocol.name
    json.dumps(d, allow_nan=False)
