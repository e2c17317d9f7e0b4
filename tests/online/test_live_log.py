"""A live MCAP log of the emulator: what Foxglove plots, read back by read_log."""

from __future__ import annotations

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
    log = read_log(path)
    # samples 1, 11, 21, ...: one record every 10 samples from the first
    assert log.n_samples == (n - 1) // 10 + 1
    assert np.allclose(np.diff(log.time), 0.01, atol=1e-9)  # 10 samples of 1 ms (float sums)
    for name in ("i_cmd_a", "i_vcm_a", "x_act_m", "f_hat_n", "f_hat_sigma_n", "pose"):
        assert name in log.channels
    # the stiffness is NaN before its first interval: not a Log channel, named as dropped
    assert set(log.metadata["mcap"]["dropped"]) <= set(FIELDS)
    assert log.channel("pose")[-1] >= 1.0  # in contact at the end


def _recording(tick, rec):
    def run() -> None:
        tick()
        rec.flush()
    return run
