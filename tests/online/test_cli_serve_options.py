"""``sensgrip serve`` options added for the field user (report F11): a compliant disk, a busy port."""

from __future__ import annotations

import logging
import socket

import pytest

pytest.importorskip("pymodbus", reason="the Modbus server needs the robot extra (pymodbus)")

from sensgrip.cli.main import main  # noqa: E402


@pytest.mark.parametrize("value", ["0", "-5", "nan"])
def test_serve_refuses_a_bad_disk_stiffness(value, capsys):
    assert main(["serve", "--twin", "--modbus", "tcp://127.0.0.1:5020", "--disk-stiffness-n-per-m", value]) == 2
    assert "error: --disk-stiffness-n-per-m must be a positive number" in capsys.readouterr().err


def test_serve_on_a_busy_port_fails_without_saying_it_serves(caplog, calibration, tmp_path):
    """A port in use: exit 2 with the reason; the log never said "serving ... at" first."""
    from sensgrip.estimation.calibration_file import write_calibration

    cal = tmp_path / "stage.toml"
    write_calibration(cal, calibration)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with caplog.at_level(logging.INFO):
            code = main(["serve", "--twin", "--modbus", f"tcp://127.0.0.1:{port}", "--calibration", str(cal),
                         "--duration-s", "2"])
    assert code == 2
    assert "serving the Robotiq 2F-85 register map" not in caplog.text
