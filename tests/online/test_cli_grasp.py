"""``sensgrip grasp --twin``: the controller on the twin from the command line."""

from __future__ import annotations

import json

from sensgrip.cli.main import main
from sensgrip.io import read_log


def test_grasp_json_report_and_log(tmp_path, capsys):
    """92 mm, 2 N, seed 3: a detected object of about 92 mm, the force reached, and the run's log written."""
    out = tmp_path / "run.npz"
    code = main(["grasp", "--twin", "--diameter-mm", "92", "--force-n", "2", "--seed", "3", "--json",
                 "--log", str(out)])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["detected"] and report["force_reached"]
    assert abs(report["diameter_m"] - 0.092) < 0.5e-3  # disk tolerance + model, well inside 0.5 mm
    assert abs(report["force_n"] - 2.0) < 0.08  # the estimate held at the target (2 % FS)
    log = read_log(out)
    assert log.n_samples == report["samples"]


def test_grasp_needs_the_twin(capsys):
    code = main(["grasp", "--diameter-mm", "92", "--force-n", "2"])
    assert code == 2
    assert "only --twin is available" in capsys.readouterr().err
