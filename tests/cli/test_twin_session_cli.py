"""``sensgrip twin session``: one grasp per disk on one clock, the runs' starts recorded."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.cli.main import main
from sensgrip.io.formats import read_log
from sensgrip.units import MM


def test_session_writes_one_run_per_disk_on_one_uniform_clock(tmp_path):
    out = tmp_path / "s.npz"
    assert main(["twin", "session", "--diameters-mm", "90,94", "--closing-s", "1", "--dwell-s", "0.2",
                 "--hold-s", "0.2", "--out", str(out), "--quiet"]) == 0
    log = read_log(out)
    runs = log.metadata["runs"]
    assert [r["repetition"] for r in runs] == [0, 1]
    steps = np.diff(log.time)
    # one clock with no gap between the grasps (the rig logs while the arm moves): every step 1 ms
    assert np.allclose(steps, 1e-3, rtol=1e-9, atol=1e-12)
    disks = [r["disk"]["effective_diameter_m"] for r in log.ground_truth_metadata()["runs"]]
    assert disks[0] == pytest.approx(90 * MM, abs=0.5 * MM) and disks[1] == pytest.approx(94 * MM, abs=0.5 * MM)


@pytest.mark.parametrize("text, message", [("0.09", "outside 1-1000 mm"), ("90,x", "numbers separated by commas"),
                                           ("", "at least one diameter")])
def test_session_refuses_bad_diameters_in_one_line(tmp_path, capsys, text, message):
    assert main(["twin", "session", "--diameters-mm", text, "--out", str(tmp_path / "s.npz"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "s.npz").exists()
