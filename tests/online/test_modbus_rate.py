"""The documented third-party client against the server's request-rate limit (user report F8).

pyrobotiqgripper (RTU over TCP, docs/robot-interface.md's example) polls the status in a tight
loop: on localhost more than the ``sensgrip serve`` default of 5000 requests/s.  The server had
answered the excess with exception 06 (server device busy); the client raised
``GripperCommunicationError('Read failed')`` in activate() / close() / open() (3 of 4 sessions),
disconnected, and the server stopped the grasp safe (gFLT 0x09).  The excess is now delayed to the
rate (sensgrip.online.modbus, "Request rate"): the client must run whole sessions, the gripper
never stop safe.
"""

from __future__ import annotations

import threading

import pytest

pytest.importorskip("pymodbus", reason="the Modbus server needs the robot extra (pymodbus)")
rq = pytest.importorskip("pyrobotiqgripper", reason="the third-party Robotiq client (test extra)")

from sensgrip.online.emulator import SafeStop  # noqa: E402
from sensgrip.online.modbus import DEFAULT_MAX_REQUEST_RATE, parse_endpoint  # noqa: E402
from sensgrip.online.robotiq import Obj  # noqa: E402

from .test_modbus_server import PATIENCE, X, make_server  # noqa: E402


def _two_sessions(host: str, port: int) -> None:
    """Two sessions of pyrobotiqgripper: activate, close(255, 128) on the 92 mm disk (gOBJ = 2), open."""
    for _ in range(2):
        g = rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP, tcp_host=host, tcp_port=port)
        g.timeOut = PATIENCE
        g.activate()
        g.close(speed=255, force=128)
        g.readStatus()
        assert g.status()["gOBJ"] == Obj.CONTACT_CLOSING
        g.open()
        assert g.position() <= 2  # back at the open rest within 2 counts (the printed hinges' creep)
        g.disconnect()


@pytest.mark.parametrize("rate", [DEFAULT_MAX_REQUEST_RATE, 300.0])
def test_pyrobotiqgripper_sessions_survive_the_request_rate_limit(calibration, gripper, rate):
    """Two sessions of activate, close(255, 128) on the 92 mm disk, open; at the default rate and at
    300/s (a rate the client is sure to exceed on any machine, so the limit is exercised)."""
    srv = make_server(calibration, gripper, parse_endpoint("rtu+tcp://127.0.0.1:0")).start()
    srv.max_request_rate = rate
    host, port = srv.address
    try:
        _two_sessions(host, port)
        assert srv.emulator.extras[X["sensgrip_fault"]] == SafeStop.NONE
        assert srv.busy == 0
        if rate < DEFAULT_MAX_REQUEST_RATE:
            assert srv.throttled > 0  # the client did exceed the limit: the delays were exercised
    finally:
        srv.stop()


def test_pyrobotiqgripper_reactivates_while_the_loop_is_held_after_its_reset(calibration, gripper, monkeypatch):
    """The flaky second session made deterministic: the control loop runs no sample from the client's
    reset until the client has written the activation and read once more (then one sample runs
    before that read is answered).  The status must show each write at once (emulator module notes,
    "Writes"): it had shown the first session's gSTA = 3 after the reset, activate() skipped its
    wait for the activation, and close() then read gSTA = 1 and raised GripperNotActivatedError."""
    srv = make_server(calibration, gripper, parse_endpoint("rtu+tcp://127.0.0.1:0"))
    emu = srv.emulator
    gate = {"hold": False, "release": False, "held_reads": 0}
    ticked = threading.Event()
    sampling = threading.Lock()  # held while a sample runs: the hold starts between two samples
    tick, write, touch = emu.tick, emu.write, emu.touch

    def held_tick() -> None:
        with sampling:
            if not gate["hold"]:
                tick()
                ticked.set()

    def gated_write(address: int, values: list[int]) -> None:
        act = address == 1000 and bool(values[0] >> 8 & 1)
        if address == 1000 and not act:
            with sampling:  # a sample under way would apply the write: the hold starts after it
                gate["hold"] = True
        elif act and gate["hold"]:
            gate["release"] = True
        write(address, values)

    def gated_touch() -> None:
        touch()
        if gate["hold"]:
            gate["held_reads"] += 1
        if gate["release"]:
            gate.update(hold=False, release=False)
            ticked.clear()
            assert ticked.wait(PATIENCE)  # the loop has applied the reset and the activation

    monkeypatch.setattr(emu, "write", gated_write)
    monkeypatch.setattr(emu, "touch", gated_touch)
    monkeypatch.setattr(srv.loop, "tick", held_tick)
    srv.start()
    host, port = srv.address
    try:
        _two_sessions(host, port)
        assert gate["held_reads"] >= 4  # two per session at least: the reads the hold was for did happen
        assert srv.emulator.extras[X["sensgrip_fault"]] == SafeStop.NONE
    finally:
        srv.stop()
