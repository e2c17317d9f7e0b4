"""A live MCAP log of the emulator: what Foxglove plots, read back by read_log."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("mcap", reason="MCAP logs need the mcap extra")

from sensgrip.io import read_log  # noqa: E402
from sensgrip.online.live_log import FIELDS, LiveRecorder  # noqa: E402
from sensgrip.online.robotiq import Obj  # noqa: E402


def test_live_log_of_a_grasp_reads_back(tmp_path, make_rig):
    rig = make_rig()
    path = tmp_path / "live.mcap"
    rec = LiveRecorder(rig.emu, path, every=10)
    rig.emu.tick = _recording(rig.emu.tick, rec)
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] == Obj.CONTACT_CLOSING)
    rig.run(1.0)
    n = rig.emu.samples
    rec.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # what the live log leaves out, its header declares: no warning
        log = read_log(path)
    # samples 1, 11, 21, ...: one record every 10 samples from the first
    assert log.n_samples == (n - 1) // 10 + 1
    assert np.allclose(np.diff(log.time), 0.01, atol=1e-9)  # 10 samples of 1 ms (float sums)
    for name in ("i_cmd_a", "i_vcm_a", "x_act_m", "f_hat_n", "f_hat_sigma_n", "pose"):
        assert name in log.channels
    # every field recorded is a channel or named with its reason: the stiffness has no value before
    # its first interval (a Log channel is finite at every sample), the Robotiq status is annotations
    skipped = log.metadata["mcap"]["skipped"]
    assert set(log.channels) | set(skipped) == set(FIELDS) | {"annotations.mode", "annotations.gobj",
                                                               "annotations.gflt"}
    assert {"k_drive_n_per_m", "k_drive_sigma_n_per_m"} <= set(skipped)
    assert set(log.metadata["mcap"]["declared"]) == set(skipped)
    assert log.channel("pose")[-1] >= 1.0  # in contact at the end


def test_the_drive_stiffness_the_monitor_wrote_reads_back(tmp_path, make_rig):
    """``k_drive`` is null in the live log until the monitor's first interval (user report: read_log
    "drops k_drive"): read_mcap_field returns it at every record that has one, equal to the value
    recorded (JSON keeps float64 exactly), and the grip's gOBJ = 2 with it."""
    from sensgrip.io.mcap import read_mcap_field  # noqa: PLC0415 - the old reader had none (this test fails there)

    rig = make_rig()
    path = tmp_path / "live.mcap"
    rec = LiveRecorder(rig.emu, path, every=10)
    seen: dict[float, float] = {}  # t_s -> the monitor's stiffness, of each record that has one
    write = rec.writer.write

    def recorded(t, values, annotations=None) -> None:
        if np.isfinite(values["k_drive_n_per_m"]):
            seen[t] = values["k_drive_n_per_m"]
        write(t, values, annotations=annotations)

    rec.writer.write = recorded
    rig.emu.tick = _recording(rig.emu.tick, rec)
    rig.activate()
    rig.write(act=1, gto=1, position=255, speed=255, force=128)
    assert rig.run(5.0, until=lambda s: s["obj"] == Obj.CONTACT_CLOSING)
    rig.run(0.5)
    rec.close()
    t, k = read_mcap_field(path, "k_drive_n_per_m")
    assert len(seen) > 50  # the monitor had a stiffness over most of the closing and the hold
    assert dict(zip(t.tolist(), k.tolist(), strict=True)) == seen
    tg, gobj = read_mcap_field(path, "annotations.gobj")
    assert gobj[-1] == Obj.CONTACT_CLOSING and tg[-1] == t[-1]


def _recording(tick, rec):
    def run() -> None:
        tick()
        rec.flush()
    return run
