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

import pytest

pytest.importorskip("pymodbus", reason="the Modbus server needs the robot extra (pymodbus)")
rq = pytest.importorskip("pyrobotiqgripper", reason="the third-party Robotiq client (test extra)")

from sensgrip.online.emulator import SafeStop  # noqa: E402
from sensgrip.online.modbus import DEFAULT_MAX_REQUEST_RATE, parse_endpoint  # noqa: E402
from sensgrip.online.robotiq import Obj  # noqa: E402

from .test_modbus_server import PATIENCE, X, make_server  # noqa: E402


@pytest.mark.parametrize("rate", [DEFAULT_MAX_REQUEST_RATE, 300.0])
def test_pyrobotiqgripper_sessions_survive_the_request_rate_limit(calibration, gripper, rate):
    """Two sessions of activate, close(255, 128) on the 92 mm disk, open; at the default rate and at
    300/s (a rate the client is sure to exceed on any machine, so the limit is exercised)."""
    srv = make_server(calibration, gripper, parse_endpoint("rtu+tcp://127.0.0.1:0")).start()
    srv.max_request_rate = rate
    host, port = srv.address
    try:
        for _ in range(2):
            g = rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP, tcp_host=host, tcp_port=port)
            g.timeOut = PATIENCE
            g.activate()
            g.close(speed=255, force=128)
            g.readStatus()
            assert g.status()["gOBJ"] == Obj.CONTACT_CLOSING
            g.open()
            assert g.position() <= 2
            g.disconnect()
        assert srv.emulator.extras[X["sensgrip_fault"]] == SafeStop.NONE
        assert srv.busy == 0
        if rate < DEFAULT_MAX_REQUEST_RATE:
            assert srv.throttled > 0  # the client did exceed the limit: the delays were exercised
    finally:
        srv.stop()
