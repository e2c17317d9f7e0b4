"""The Backend interface: the twin implements it, a stand-in target plugs in, profiles validate."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sensgrip import backends
from sensgrip.backends.base import Backend
from sensgrip.backends.twin import TwinBackend
from sensgrip.commands import CommandProfile
from sensgrip.errors import InputError, UnknownPresetError
from sensgrip.experiments import Grasp, run
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Disk
from sensgrip.units import MM


def test_twin_backend_is_a_backend() -> None:
    twin = TwinBackend()
    assert isinstance(twin, Backend)
    description = twin.describe()
    json.dumps(description)  # plain JSON
    assert description["backend"] == "twin" and description["design"] == "nylon"
    assert description["stage"]["guide_length_m"] == pytest.approx(60 * MM)  # from design/data/stage.toml
    assert backends.TwinBackend is TwinBackend  # lazy re-export


def test_unknown_design_is_refused() -> None:
    with pytest.raises(UnknownPresetError, match=r"unknown design 'foo'"):
        TwinBackend(design="foo")


def test_load_tables_are_cached_per_disk() -> None:
    twin = TwinBackend()
    disk = Disk(92 * MM, stiffness=3e4)
    assert twin.load_for(disk) is twin.load_for(Disk(92 * MM, stiffness=3e4))


class RecordingBackend:
    """A stand-in target, as a hardware backend would be: it returns measured channels only."""

    def __init__(self) -> None:
        self.profiles: list[CommandProfile] = []

    def execute(self, profile: CommandProfile, *, seed=None, progress=None) -> Log:
        self.profiles.append(profile)
        channels = {"i_cmd_a": profile.command, "v_cmd_v": profile.command / 0.15, "i_vcm_a": profile.command,
                    "x_act_m": np.zeros(profile.n_samples), "load_mass_kg": np.zeros(profile.n_samples)}
        return Log(profile.time, channels, {}, {"seed": None, "protocol": dict(profile.description)})

    def describe(self) -> dict:
        return {"backend": "recording"}


def test_any_backend_runs_a_protocol() -> None:
    target = RecordingBackend()
    assert isinstance(target, Backend)
    log = run(Grasp(rate_hz=50.0), target)
    (profile,) = target.profiles
    assert profile.gripper_coupled and profile.disk_diameter == pytest.approx(92 * MM)
    assert log.channel("i_cmd_a")[0] == pytest.approx(0.5)  # 0.5 + 0.9 sin(0)
    assert not any(name.startswith("true_") for name in log.channels)


def test_run_refuses_a_non_backend() -> None:
    with pytest.raises(InputError, match=r"backend must implement execute\(\) and describe\(\)"):
        run(Grasp(), object())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mode": "torque"}, r"CommandProfile: mode must be one of 'current', 'voltage', got 'torque'"),
        ({"rate_hz": 0.0}, r"rate_hz must be a positive finite number \[Hz\], got 0.0"),
        ({"command": np.array([0.1])}, r"command needs at least 2 samples, got 1"),
        ({"command": np.array([0.1, math.nan])}, r"command holds nan at sample 1"),
        ({"disk_diameter": 92.0, "gripper_coupled": True},
         r"disk_diameter must be a finite number > 0 and <= 1 \[m\] \(a diameter in metres"),
        ({"disk_diameter": 0.092}, r"a disk needs the gripper coupled"),
        ({"tilt": 4.0}, r"tilt must be a finite number >= -3.14159 and <= 3.14159 \[rad\], got 4.0"),
        ({"repetition": -1}, r"repetition must be an integer >= 0, got -1"),
        ({"command": np.zeros((3, 2))}, r"command must be 1-D \(one value per sample\) \[A\]"),
        ({"gripper_coupled": 1}, r"gripper_coupled must be True or False, got 1"),
    ],
)
def test_profile_validation(kwargs, message) -> None:
    args = {"name": "t", "mode": "current", "rate_hz": 100.0, "command": np.zeros(3)}
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        CommandProfile(**args)


def test_profile_is_read_only_data() -> None:
    command = np.array([0.1, 0.2, 0.3])
    profile = CommandProfile("t", "current", 100.0, command, t0=2.0)
    command[0] = 9.0
    assert profile.command[0] == 0.1  # copied
    with pytest.raises(ValueError):
        profile.command[0] = 1.0
    np.testing.assert_allclose(profile.time, [2.0, 2.01, 2.02], rtol=1e-12)
    assert profile.duration == pytest.approx(0.02) and profile.unit == "A"


def test_command_beyond_the_amplifier_input_is_refused() -> None:
    """+-10 V input at 150 mA/V: 2 A cannot be commanded (App. B)."""
    profile = CommandProfile("t", "current", 100.0, np.array([0.0, 2.0]))
    with pytest.raises(InputError, match=r"command_for_current: v_cmd must be finite and within"):
        TwinBackend().execute(profile)
