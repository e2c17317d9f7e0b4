"""``sensgrip serve --twin --modbus URL``: the command in a subprocess, driven by a Modbus TCP client."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time
import warnings

import pytest

from sensgrip.cli.main import main
from sensgrip.estimation.calibration_file import write_calibration
from sensgrip.io import read_log

#: the longest the server may take to start, or a state to appear [s of wall clock] (a loaded machine)
PATIENCE = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Server:
    """``sensgrip serve ... --modbus tcp://127.0.0.1:PORT`` in a subprocess, its stderr read as it comes.

    :func:`free_port` only names a port that *was* free: until the server listens on it (seconds, the
    imports and the twin's warm-up), another process on the machine may take it (a parallel worker's
    in-process server, another checkout's test run).  A client connected in that window talked to that
    other server: the heartbeat read fine, and the SIGTERM then reached this server still starting
    (exit 143, its stderr only the "terminated" line).  So the client connects only after this
    server's own "serving ... at" line, which it logs once listening (online.modbus); and if the
    port was taken first, the server exits "cannot listen" and the start is repeated on a fresh port.
    """

    ATTEMPTS = 3

    def __init__(self, argv) -> None:
        for _ in range(self.ATTEMPTS):
            self.port = free_port()
            self.proc = subprocess.Popen([sys.executable, "-m", "sensgrip.cli.main", *argv(self.port)],
                                         stderr=subprocess.PIPE, text=True)
            self._lines: list[str] = []
            self._reader = threading.Thread(target=self._read, daemon=True)
            self._reader.start()
            t_end = time.monotonic() + PATIENCE
            while f"register map at tcp://127.0.0.1:{self.port} " not in self.err:
                if self.proc.poll() is not None:
                    break
                if time.monotonic() > t_end:
                    self.proc.kill()
                    self.proc.wait()
                    raise AssertionError(f"the server did not start: {self.err}")
                time.sleep(0.05)
            if self.proc.poll() is None:
                return
            self._reader.join(PATIENCE)
            if "cannot listen" not in self.err:
                break  # not the port: the assert below says why
        raise AssertionError(f"the server exited {self.proc.returncode}: {self.err}")

    def _read(self) -> None:
        for line in self.proc.stderr:
            self._lines.append(line)

    @property
    def err(self) -> str:
        """The stderr so far (all of it after :meth:`stop`)."""
        return "".join(self._lines)

    def stop(self, signum: int) -> str:
        """Send ``signum``, wait for the exit; the whole stderr."""
        self.proc.send_signal(signum)
        self.proc.wait(timeout=PATIENCE)
        self._reader.join(PATIENCE)
        return self.err


def _connect(client_mod, server: _Server):
    """A Modbus TCP client connected to the server (listening: :class:`_Server`), within PATIENCE [s]."""
    c = client_mod.ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
    t_end = time.monotonic() + PATIENCE
    while not c.connect():
        assert server.proc.poll() is None, server.err
        assert time.monotonic() < t_end, "the server did not accept a connection"
        time.sleep(0.2)
    return c


def test_serve_grasps_over_tcp_and_writes_its_log(tmp_path, calibration):
    client_mod = pytest.importorskip("pymodbus.client", reason="the Modbus server needs the robot extra (pymodbus)")
    pytest.importorskip("mcap", reason="the live log needs the mcap extra")
    cal = tmp_path / "stage.toml"
    write_calibration(cal, calibration)
    out = tmp_path / "run.npz"
    live = tmp_path / "live.mcap"
    server = _Server(lambda port: ["serve", "--twin", "--modbus", f"tcp://127.0.0.1:{port}", "--calibration", str(cal),
                                   "--seed", "3", "--speedup", "3", "--log", str(out), "--mcap", str(live)])
    try:
        c = _connect(client_mod, server)

        def status() -> tuple[int, int]:
            r = c.read_input_registers(2000, count=3, device_id=9).registers
            return (r[0] >> 12) & 3, r[0] >> 14  # gSTA, gOBJ

        def wait(cond) -> None:
            t_end = time.monotonic() + PATIENCE
            while not cond(status()):
                assert time.monotonic() < t_end, f"last status {status()}"
                time.sleep(0.01)

        c.write_registers(1000, [0, 0, 0], device_id=9)
        c.write_registers(1000, [0x0900, 0, 0], device_id=9)
        wait(lambda s: s == (3, 3))
        c.write_registers(1000, [0x0900, 255, 0xFF80], device_id=9)
        wait(lambda s: s[1] != 0)
        assert status()[1] == 2  # stopped on the 92 mm disk while closing
        c.write_registers(1000, [0x0900, 0, 0xFF80], device_id=9)
        wait(lambda s: s[1] != 0)
        assert status()[1] == 3
        c.close()
    finally:
        err = server.stop(signal.SIGINT)
    assert server.proc.returncode == 0, err
    assert "serving the Robotiq 2F-85 register map at tcp://127.0.0.1:" in err
    assert "run log written to" in err
    log = read_log(out)
    assert log.n_samples > 1000  # seconds of a 1 kHz loop
    with warnings.catch_warnings():  # the stiffness until its first interval, the annotations: declared
        warnings.simplefilter("error")
        streamed = read_log(live)
    assert "k_drive_n_per_m" in streamed.metadata["mcap"]["declared"]
    assert {"i_vcm_a", "x_act_m", "f_hat_n", "pose"} <= set(streamed.channels)
    assert streamed.n_samples > log.n_samples // 20  # 100 Hz of a 1 kHz run


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_stops_cleanly_and_writes_the_log_whole(tmp_path, calibration, signum):
    """SIGTERM (kill, systemd, docker stop) and SIGINT end the server like --duration-s: exit 0, the run log
    written whole (readable, in its place, no temporary file left beside it)."""
    client_mod = pytest.importorskip("pymodbus.client", reason="the Modbus server needs the robot extra (pymodbus)")
    cal = tmp_path / "stage.toml"
    write_calibration(cal, calibration)
    out = tmp_path / "run.npz"
    server = _Server(lambda port: ["serve", "--twin", "--modbus", f"tcp://127.0.0.1:{port}", "--calibration", str(cal),
                                   "--seed", "3", "--log", str(out)])
    try:
        c = _connect(client_mod, server)
        t_end = time.monotonic() + PATIENCE
        beat = []  # the heartbeat (samples run) until the loop has run a second of twin time
        while not beat or beat[-1] < 1000:
            assert time.monotonic() < t_end, f"the loop did not run: heartbeat {beat[-1:]}"
            beat.append(c.read_input_registers(2115, count=1, device_id=9).registers[0])
            time.sleep(0.05)
        c.close()
    finally:
        err = server.stop(signum)
    assert server.proc.returncode == 0, err
    assert f"stopping on {signal.Signals(signum).name}" in err
    assert "run log written to" in err
    assert "Traceback" not in err
    assert read_log(out).n_samples >= 1000  # the heartbeat's second, at least
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz", "stage.toml"]  # no temporary file left


@pytest.mark.parametrize(("args", "message"), [
    (["serve", "--modbus", "tcp://127.0.0.1:5020"], "only --twin is available"),
    (["serve", "--twin", "--modbus", "udp://127.0.0.1:5020"], "error: --modbus: the scheme must be one of"),
    (["serve", "--twin", "--modbus", "tcp://127.0.0.1:5020", "--diameter-mm", "-1"],
     "error: --diameter-mm must be > 0, got -1.0"),
])
def test_serve_refuses_bad_arguments(args, message, capsys):
    assert main(args) == 2
    assert message in capsys.readouterr().err
