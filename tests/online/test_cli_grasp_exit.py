"""``sensgrip grasp`` exit codes (user report F12: a timeout and "no object" both exited 0)."""

from __future__ import annotations

import json

from sensgrip.cli.main import main
from sensgrip.cli.online_cmd import EXIT_NO_OBJECT, EXIT_TIMED_OUT


def test_no_object_exits_3_with_its_report(capsys):
    """70 mm: the nylon fingers never reach it (graspable from 76.8 mm): no object, exit 3, the report printed."""
    code = main(["grasp", "--twin", "--diameter-mm", "70", "--force-n", "2", "--seed", "3", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert not report["detected"] and not report["timed_out"]
    assert code == EXIT_NO_OBJECT == 3


def test_a_timeout_exits_4(capsys):
    """0.01 mm/s cannot close within the 20 s timeout: exit 4, stop_reason in the report."""
    code = main(["grasp", "--twin", "--diameter-mm", "92", "--force-n", "2", "--speed-mm-s", "0.01", "--seed", "3"])
    out = capsys.readouterr().out
    assert "TIMED OUT" in out
    assert code == EXIT_TIMED_OUT == 4
