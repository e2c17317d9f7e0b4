"""The NI DAQ backend skeleton: configuration, conversions and the log, without the driver; the DAQ
path itself only where NI-DAQmx (and a device, real or simulated in NI MAX) is present."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from sensgrip.backends.base import Backend
from sensgrip.backends.nidaq import (
    NidaqBackend,
    command_voltages,
    load_nidaq_config,
    log_from_samples,
    parse_nidaq_config,
)
from sensgrip.commands import CommandProfile
from sensgrip.errors import InputError

CONFIG = Path(__file__).with_name("nidaq.toml")


def _profile(command, mode="current") -> CommandProfile:
    return CommandProfile("test", mode, 1000.0, np.asarray(command, dtype=float), gripper_coupled=True,
                          disk_diameter=0.092)


def test_config_file_reads_in_si():
    cfg = load_nidaq_config(CONFIG)
    assert cfg.device == "Dev1" and cfg.command_channel == "Dev1/ao0"
    assert cfg.current_a_per_v == 0.150 and cfg.m_per_count == 1.0e-6
    assert cfg.current_terminal == "differential" and cfg.position_decoding == "x4"
    assert cfg.command_range == (-10.0, 10.0)
    assert cfg.to_dict()["source"].endswith("nidaq.toml")


def _raw() -> dict:
    import tomllib

    return tomllib.loads(CONFIG.read_text())


@pytest.mark.parametrize(("edit", "match"), [
    (lambda r: r.pop("position"), r"cfg.toml: missing table \[position\]"),
    (lambda r: r.update(extra={}), r"cfg.toml: unknown table\(s\) \['extra'\]"),
    (lambda r: r["current"].update(terminal="floating"), r"cfg.toml \[current\]: terminal must be one of"),
    (lambda r: r["command"].update(max_v=-20.0), r"cfg.toml \[command\]: max_v must be a finite number > -10"),
    (lambda r: r["position"].update(m_per_count=0.0), r"cfg.toml \[position\]: m_per_count must be a positive"),
    (lambda r: r["device"].update(name=""), r"cfg.toml \[device\]: name must be a non-empty string"),
    (lambda r: r["device"].update(confirm_setup="yes"), r"confirm_setup must be true or false, got 'yes'"),
])
def test_bad_configs_name_file_table_and_key(edit, match):
    raw = _raw()
    edit(raw)
    with pytest.raises(InputError, match=match):
        parse_nidaq_config(raw, "cfg.toml")


def test_not_toml_is_refused(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[device\nname = 1")
    with pytest.raises(InputError, match=r"bad.toml: not valid TOML"):
        load_nidaq_config(p)


def test_command_voltages_and_range():
    cfg = load_nidaq_config(CONFIG)
    assert command_voltages(_profile([0.0, 0.15, -0.3]), cfg) == pytest.approx([0.0, 1.0, -2.0], abs=1e-12)
    with pytest.raises(InputError, match=r"command sample 1 needs 13.33 V, outside the output range \[-10, 10\] V"):
        command_voltages(_profile([0.0, 2.0]), cfg)


def test_log_has_exactly_the_measured_channels():
    cfg = load_nidaq_config(CONFIG)
    prof = _profile([0.0, 0.15, 0.30])
    log = log_from_samples(prof, cfg, np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0]),
                           np.array([5e-6, 6e-6, 8e-6]), {"backend": "nidaq"})
    assert list(log.channels) == ["i_cmd_a", "v_cmd_v", "i_vcm_a", "x_act_m", "load_mass_kg"]
    assert log.channel("i_vcm_a") == pytest.approx([0.0, 0.15, 0.30], abs=1e-12)
    assert log.channel("x_act_m") == pytest.approx([0.0, 1e-6, 3e-6], abs=1e-18)  # zeroed at the first sample
    assert log.metadata["seed"] is None
    with pytest.raises(InputError, match=r"position has shape \(2,\), expected \(3,\)"):
        log_from_samples(prof, cfg, np.zeros(3), np.zeros(3), np.zeros(2), {})


def test_backend_protocol_and_setup_confirmation():
    backend = NidaqBackend(CONFIG, confirm=lambda setup: False)
    assert isinstance(backend, Backend)
    assert backend.describe()["backend"] == "nidaq"
    with pytest.raises(InputError, match=r"the operator did not confirm the set-up \{'gripper_coupled': True"):
        backend.execute(_profile([0.0, 0.1]))
    with pytest.raises(InputError, match=r"confirm must be a callable"):
        NidaqBackend(CONFIG)


def _driver_or_skip():
    nidaqmx = pytest.importorskip("nidaqmx", reason="the NI DAQ backend needs nidaqmx (the hw extra)")
    try:
        nidaqmx.system.System.local().driver_version
    except Exception as exc:  # DaqNotFoundError without NI-DAQmx: the usual case off the rig
        pytest.skip(f"NI-DAQmx driver not available ({type(exc).__name__}): the DAQ path is untested here")
    return nidaqmx


def test_execute_on_a_daq():
    """Needs NI-DAQmx and a device named as in $SENSGRIP_NIDAQ_CONFIG (a simulated device in NI MAX will do)."""
    _driver_or_skip()
    path = os.environ.get("SENSGRIP_NIDAQ_CONFIG")
    if not path:
        pytest.skip("set SENSGRIP_NIDAQ_CONFIG to a channel configuration of a (simulated) device to run this")
    backend = NidaqBackend(path, confirm=lambda setup: True)
    log = backend.execute(_profile(np.full(200, 0.1)))
    assert log.n_samples == 200 and set(log.channels) == {"i_cmd_a", "v_cmd_v", "i_vcm_a", "x_act_m", "load_mass_kg"}
