"""A monitor's snapshot survives pickling and restores only into the config it was taken with."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

from sensgrip.design import load_design
from sensgrip.errors import InputError
from sensgrip.mechanics import GripperModel
from sensgrip.online import EventKind, Monitor, MonitorConfig, MonitorSnapshot

from .conftest import feed


def _inputs(log):
    return log.time, log.channel("i_vcm_a"), log.channel("x_act_m")


@pytest.mark.parametrize("cut", [5000, 20450])
def test_a_pickled_snapshot_restores_bit_identically(cut, grasp_log_92, calibration, gripper):
    """Pickle round trip of a snapshot before the searched pass (5000) and inside its confirmation
    window (20450): the restored monitor's events, readings, diameter and contact forces for the rest
    of the log are the uninterrupted monitor's, bit for bit (repr: NaN fields compare unequal in ==)."""
    t, i, x = _inputs(grasp_log_92)
    config = MonitorConfig(calibration, gripper=gripper, starts_open=False)
    original = Monitor(config)
    feed(original, t[:cut], i[:cut], x[:cut])
    data = pickle.dumps(original.snapshot())
    snap = pickle.loads(data)
    assert isinstance(snap, MonitorSnapshot)
    with pytest.raises(ValueError, match="read-only"):
        snap.buffers["_rx"][0] = 1.0  # still read-only after unpickling
    # another process builds its config from the same calibration and design: equal content, other objects
    twin_config = dataclasses.replace(config, gripper=GripperModel(load_design("nylon")))
    restored = Monitor.restore(twin_config, snap)
    for a, b, c in zip(t[cut:].tolist(), i[cut:].tolist(), x[cut:].tolist(), strict=True):
        assert original.update(a, b, c) == restored.update(a, b, c)
        assert repr(original.reading()) == repr(restored.reading())
    assert list(original.events) == list(restored.events)
    assert any(e.kind == EventKind.HALF_CONTACT for e in restored.events)
    assert repr(original.diameter()) == repr(restored.diameter())
    assert repr(original.contact_forces()) == repr(restored.contact_forces())


@pytest.fixture(scope="module")
def snap_92(grasp_log_92, calibration, gripper):
    t, i, x = _inputs(grasp_log_92)
    m = Monitor(MonitorConfig(calibration, gripper=gripper, starts_open=False))
    feed(m, t[:3000], i[:3000], x[:3000])
    return m.snapshot()


def test_restore_refuses_another_calibration(snap_92, calibration, gripper):
    """A calibration whose guide stiffness differs by 1e-9 N/m is another calibration: refused, and the
    message names the calibration (compared by content, not identity)."""
    p = calibration.params
    other = dataclasses.replace(calibration, params=dataclasses.replace(p, k=p.k + 1e-9))
    with pytest.raises(InputError, match=r"another config \(calibration differ.*in the snapshot"):
        Monitor.restore(MonitorConfig(other, gripper=gripper, starts_open=False), snap_92)


def test_restore_refuses_another_design_and_names_each_field(snap_92, calibration):
    """The steel preset for the nylon gripper, and other contact levels: both named, levels with values."""
    config = MonitorConfig(calibration, gripper=GripperModel(load_design("steel")), starts_open=False,
                           levels=(985.0, 4925.0))
    with pytest.raises(InputError, match=r"gripper, levels differ.*levels: \(400\.0, 2000\.0\) in the snapshot, "
                                         r"\(985\.0, 4925\.0\) here"):
        Monitor.restore(config, snap_92)
    with pytest.raises(InputError, match=r"gripper differ: gripper: sha256:\w+ in the snapshot, None here"):
        Monitor.restore(MonitorConfig(calibration, starts_open=False), snap_92)


def test_fingerprint_is_by_content(calibration, gripper):
    """Equal content gives the same fingerprint whatever the objects; every field is in it."""
    from sensgrip.online.monitor import config_fingerprint

    a = config_fingerprint(MonitorConfig(calibration, gripper=gripper))
    b = config_fingerprint(MonitorConfig(dataclasses.replace(calibration), gripper=GripperModel(load_design("nylon"))))
    assert a == b
    assert set(a) == {f.name for f in dataclasses.fields(MonitorConfig)}
    assert config_fingerprint(MonitorConfig(calibration, gripper=gripper, slip_travel=31e-6))["slip_travel"] != a["slip_travel"]


def test_restore_refuses_a_snapshot_of_the_old_state_layout(snap_92, calibration, gripper):
    """A snapshot from before the onset search moved to sensgrip.online.confirmation held its fields as the
    monitor's own scalars (_trigger, _due_g, _ref_due, ...): refused, and the message names what is missing
    and what is unknown, not a wrong buffer size."""
    scalars = {k: v for k, v in snap_92.scalars.items() if k != "_onset_search"}
    scalars.update(_trigger=float("nan"), _due_g=-1, _ref_due=-2)
    old = MonitorSnapshot(scalars, snap_92.buffers, snap_92.events, snap_92.config)
    with pytest.raises(InputError, match=r"another version of the monitor \(its state lacks \['_onset_search'\] "
                                         r"and holds \['_due_g', '_ref_due', '_trigger'\]"):
        Monitor.restore(MonitorConfig(calibration, gripper=gripper, starts_open=False), old)
