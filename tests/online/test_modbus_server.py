"""``sensgrip serve``'s server driven by third-party clients, unmodified: pymodbus's Modbus TCP client,
and pyrobotiqgripper (a Robotiq driver from PyPI) over RTU-over-TCP and over a serial line (a
pseudo-terminal pair).  Scenario: activate, close on a 92 mm disk, read gOBJ = 2 and the position,
open.  Then the faults: refused writes, a client lost mid-grasp, a flood, a serial device that
vanishes - the log says what happened, the twin is left safe and the next client is served.

The server paces the twin against the wall clock (at ``SPEEDUP`` times real time); the asserts
are on states, never on durations, and every wait has a generous bound.
"""

from __future__ import annotations

import logging
import os
import select
import threading
import time
import tty

import pytest

pymodbus = pytest.importorskip("pymodbus", reason="the Modbus server needs the robot extra (pymodbus)")

from pymodbus.client import ModbusTcpClient  # noqa: E402

from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.errors import InputError  # noqa: E402
from sensgrip.online import Monitor  # noqa: E402
from sensgrip.online.controller import grasp_monitor_config  # noqa: E402
from sensgrip.online.emulator import EmulatorSettings, RobotiqEmulator, SafeStop  # noqa: E402
from sensgrip.online.modbus import Endpoint, GripperServer, parse_endpoint  # noqa: E402
from sensgrip.online.robotiq import EXTRAS, Fault, Obj, RobotiqScale, from_int16  # noqa: E402
from sensgrip.twin.simulate import TwinConfig  # noqa: E402
from sensgrip.twin.stepper import StepTwin  # noqa: E402
from sensgrip.units import MM  # noqa: E402

#: twin seconds per wall second: a grasp scenario is ~5 s of twin time
SPEEDUP = 3.0
#: the longest any state may take to appear [s of wall clock] (a loaded 2-core machine)
PATIENCE = 30.0
DEVICE = 9
X = {name: off for off, name, _, _ in EXTRAS}


def make_server(calibration, gripper, endpoint: Endpoint, **settings) -> GripperServer:
    config = TwinConfig(load_design("nylon"))
    plant = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.0)
    monitor = Monitor(grasp_monitor_config(calibration, gripper))
    emu = RobotiqEmulator(plant, monitor, EmulatorSettings(RobotiqScale(stroke=config.design.slider.stroke),
                                                           **settings))
    return GripperServer(emu, endpoint, speedup=SPEEDUP, device_id=DEVICE)


@pytest.fixture
def tcp_server(calibration, gripper):
    srv = make_server(calibration, gripper, parse_endpoint("tcp://127.0.0.1:0")).start()
    yield srv
    srv.stop()


def status(client) -> dict[str, int]:
    res = client.read_input_registers(2000, count=3, device_id=DEVICE)
    assert not res.isError(), res
    r = res.registers
    s = r[0] >> 8
    return {"act": s & 1, "gto": (s >> 3) & 1, "sta": (s >> 4) & 3, "obj": (s >> 6) & 3, "flt": r[1] >> 8,
            "gpr": r[1] & 0xFF, "gpo": r[2] >> 8, "gcu": r[2] & 0xFF}


def wait_for(client, cond) -> dict[str, int]:
    t_end = time.monotonic() + PATIENCE
    while time.monotonic() < t_end:
        st = status(client)
        if cond(st):
            return st
        time.sleep(0.005)
    raise AssertionError(f"state not reached within {PATIENCE} s; last status {st}")


def tcp_client(srv: GripperServer) -> ModbusTcpClient:
    host, port = srv.address
    c = ModbusTcpClient(host, port=port, timeout=5)
    assert c.connect()
    return c


def activate_and_grip(c) -> dict[str, int]:
    assert not c.write_registers(1000, [0, 0, 0], device_id=DEVICE).isError()
    assert not c.write_registers(1000, [0x0900, 0, 0], device_id=DEVICE).isError()  # rACT + rGTO
    wait_for(c, lambda s: s["sta"] == 3 and s["obj"] == Obj.AT_POSITION)
    assert not c.write_registers(1000, [0x0900, 255, (255 << 8) | 128], device_id=DEVICE).isError()
    return wait_for(c, lambda s: s["obj"] != Obj.MOVING)


def test_pymodbus_tcp_client_grasps_the_92mm_disk(tcp_server):
    c = tcp_client(tcp_server)
    try:
        st = activate_and_grip(c)
        assert st["obj"] == Obj.CONTACT_CLOSING and st["gpr"] == 255 and 20 < st["gpo"] < 255
        # the extras by function 3 (holding registers): the same block
        ex = c.read_holding_registers(2100, count=len(EXTRAS), device_id=DEVICE).registers
        d = from_int16(ex[X["diameter_10um"]], 1e-5)
        assert d == pytest.approx(92.0 * MM, abs=1.0 * MM)  # the disk's print error and the estimate: << 1 mm
        assert not c.write_registers(1000, [0x0900, 0, (255 << 8) | 128], device_id=DEVICE).isError()
        st = wait_for(c, lambda s: s["obj"] != Obj.MOVING)
        assert st["obj"] == Obj.AT_POSITION and st["gpo"] <= 2
    finally:
        c.close()


def test_pyrobotiqgripper_over_rtu_via_tcp(calibration, gripper):
    rq = pytest.importorskip("pyrobotiqgripper", reason="the third-party Robotiq client (test extra)")
    srv = make_server(calibration, gripper, parse_endpoint("rtu+tcp://127.0.0.1:0")).start()
    host, port = srv.address
    try:
        g = rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP, tcp_host=host, tcp_port=port)
        g.timeOut = PATIENCE
        g.activate()
        g.close(speed=255, force=128)
        g.readStatus()
        st = g.status()
        assert st["gOBJ"] == Obj.CONTACT_CLOSING and 20 < g.position() < 255
        g.open()
        assert g.position() <= 2
        g.disconnect()
    finally:
        srv.stop()


class NullModem:
    """Two pseudo-terminals joined back to back (what ``socat pty pty`` does): a serial line."""

    def __init__(self) -> None:
        self.m1, self.s1 = os.openpty()
        self.m2, self.s2 = os.openpty()
        for fd in (self.s1, self.s2):
            tty.setraw(fd)
        self.a, self.b = os.ttyname(self.s1), os.ttyname(self.s2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._relay, daemon=True)
        self._thread.start()

    def _relay(self) -> None:
        peer = {self.m1: self.m2, self.m2: self.m1}
        while not self._stop.is_set():
            ready, _, _ = select.select(list(peer), [], [], 0.05)
            for fd in ready:
                try:
                    os.write(peer[fd], os.read(fd, 4096))
                except OSError:
                    pass

    def close(self) -> None:
        """The device vanishes: both ends hang up."""
        self._stop.set()
        self._thread.join()
        for fd in (self.m1, self.m2, self.s1, self.s2):
            try:
                os.close(fd)
            except OSError:
                pass


@pytest.fixture
def null_modem():
    pytest.importorskip("serial", reason="serial Modbus needs pyserial (robot extra)")
    nm = NullModem()
    yield nm
    nm.close()


def test_pyrobotiqgripper_over_rtu_on_a_serial_line(calibration, gripper, null_modem):
    rq = pytest.importorskip("pyrobotiqgripper", reason="the third-party Robotiq client (test extra)")
    srv = make_server(calibration, gripper, parse_endpoint(f"rtu://{null_modem.a}?baud=115200")).start()
    try:
        g = rq.RobotiqGripper(com_port=null_modem.b, connection_type=rq.GRIPPER_MODE_RTU)
        g.timeOut = PATIENCE
        g.activate()
        g.close(speed=255, force=128)
        g.readStatus()
        assert g.status()["gOBJ"] == Obj.CONTACT_CLOSING and 20 < g.position() < 255
        g.open()
        assert g.position() <= 2
        g.disconnect()
    finally:
        srv.stop()


def test_refused_requests_are_logged_the_twin_left_safe_and_the_next_client_served(tcp_server, caplog):
    c = tcp_client(tcp_server)
    with caplog.at_level(logging.ERROR):
        activate_and_grip(c)
        res = c.write_registers(1000, [0x0940, 255, 0xFFFF], device_id=DEVICE)  # reserved bit
        assert res.isError() and res.exception_code == 3  # illegal data value
        st = wait_for(c, lambda s: s["act"] == 0)
        assert st["flt"] == Fault.INTERNAL
        res = c.write_registers(2000, [0], device_id=DEVICE)  # the status is read-only
        assert res.isError() and res.exception_code == 2  # illegal data address
        res = c.read_input_registers(3000, count=2, device_id=DEVICE)  # beyond the map
        assert res.isError() and res.exception_code == 2
    c.close()
    assert "rejected write of [2368, 255, 65535] at register 1000" in caplog.text
    assert "only the robot output registers 1000..1007 are writable" in caplog.text
    assert "answered function 4 with exception" in caplog.text
    emu = tcp_server.emulator
    t_end = time.monotonic() + PATIENCE
    while emu.command != 0.0 and time.monotonic() < t_end:
        time.sleep(0.01)
    assert emu.command == 0.0  # current off
    c2 = tcp_client(tcp_server)
    try:
        st = activate_and_grip(c2)  # reset + activate clears the fault
        assert st["obj"] == Obj.CONTACT_CLOSING and st["flt"] == 0
    finally:
        c2.close()


def _wait_off(emu) -> None:
    t_end = time.monotonic() + PATIENCE
    while emu.mode != "off" and time.monotonic() < t_end:
        time.sleep(0.01)


@pytest.mark.parametrize(("address", "count"), [(1005, 4), (1007, 2), (3000, 1), (999, 2)])
def test_a_write_reaching_beyond_the_map_is_refused_whole_and_stops_safe(tcp_server, caplog, address, count):
    """docs/robot-interface.md, "Bad input and faults": a write outside 1000-1007 gets exception 02 and a
    safe stop (gFLT 0x0C); one that starts inside and runs past 1007 as well, and none of it is applied."""
    c = tcp_client(tcp_server)
    try:
        activate_and_grip(c)
        before = c.read_holding_registers(1000, count=8, device_id=DEVICE).registers
        with caplog.at_level(logging.ERROR):
            res = c.write_registers(address, [0] * count, device_id=DEVICE)
        assert res.isError() and res.exception_code == 2  # illegal data address
        last = address + count - 1
        assert (f"gripper stopped safe: rejected write (function 16) to registers {address}..{last}: only the robot "
                f"output registers 1000..1007 are writable; nothing of it was applied") in caplog.text
        st = wait_for(c, lambda s: s["act"] == 0)
        assert st["flt"] == Fault.INTERNAL
        ex = c.read_input_registers(2100, count=len(EXTRAS), device_id=DEVICE).registers
        assert ex[X["sensgrip_fault"]] == SafeStop.BAD_WRITE
        assert c.read_holding_registers(1000, count=8, device_id=DEVICE).registers == before  # no partial write
        assert tcp_server.emulator.command_image == before
    finally:
        c.close()


def test_a_coil_write_is_outside_the_map_and_stops_safe(tcp_server, caplog):
    """The map has registers only: a coil write at 1000 is a write outside it (exception 02, safe stop),
    a coil read is refused (exception 02) and changes nothing."""
    c = tcp_client(tcp_server)
    try:
        activate_and_grip(c)
        res = c.read_coils(1000, count=1, device_id=DEVICE)
        assert res.isError() and res.exception_code == 2
        assert tcp_server.emulator.mode == "gripping"
        with caplog.at_level(logging.ERROR):
            res = c.write_coil(1000, True, device_id=DEVICE)
        assert res.isError() and res.exception_code == 2
        assert "rejected write (function 5) to coils 1000..1000" in caplog.text
        assert wait_for(c, lambda s: s["act"] == 0)["flt"] == Fault.INTERNAL
    finally:
        c.close()


def test_another_device_id_over_tcp_is_answered_0B_in_one_line(tcp_server, caplog):
    """Modbus TCP: a unit id that is not this gripper's gets exception 0B (gateway target device failed to
    respond) and one WARNING line, no traceback; 0 and 255 (the TCP guide's "this device") are served;
    the gripper is not disturbed."""
    c = tcp_client(tcp_server)
    try:
        activate_and_grip(c)
        with caplog.at_level(logging.INFO):
            res = c.read_input_registers(2000, count=3, device_id=5)
            assert res.isError() and res.exception_code == 0x0B
            res = c.write_registers(1000, [0, 0, 0], device_id=5)  # a reset meant for another device
            assert res.isError() and res.exception_code == 0x0B
            for own in (0, 255):
                assert not c.read_input_registers(2000, count=3, device_id=own).isError()
        assert "Traceback" not in caplog.text and "Datastore unable" not in caplog.text
        lines = [r for r in caplog.records if "to device 5" in r.getMessage()]
        assert len(lines) == 2 and all(r.levelno == logging.WARNING for r in lines)
        assert ("a request (function 4) to device 5, answered with exception 0B (gateway target device failed to "
                "respond): this gripper is device 9") in caplog.text
        assert "answered function 4 with exception 11" not in caplog.text  # one line per request, not two
        assert tcp_server.emulator.mode == "gripping"  # the reset to device 5 was not applied
    finally:
        c.close()


def test_another_device_id_over_rtu_is_not_answered(calibration, gripper, caplog):
    """RTU (here RTU frames over TCP, a serial bridge): a slave answers only its own id, so a request to
    device 5, and a broadcast (id 0), get no answer and one WARNING line each, and are not applied; the
    next request to device 9 is answered."""
    from pymodbus.client import ModbusTcpClient as Client
    from pymodbus.exceptions import ModbusIOException
    from pymodbus.framer import FramerType

    srv = make_server(calibration, gripper, parse_endpoint("rtu+tcp://127.0.0.1:0")).start()
    host, port = srv.address
    c = Client(host, port=port, framer=FramerType.RTU, timeout=1, retries=0)
    assert c.connect()
    try:
        activate_and_grip(c)
        with caplog.at_level(logging.INFO):
            for dev in (5, 0):
                with pytest.raises(ModbusIOException, match="No response received"):  # the client's timeout
                    c.write_registers(1000, [0, 0, 0], device_id=dev)
        assert "Traceback" not in caplog.text and "Datastore unable" not in caplog.text
        assert ("a request (function 16) to device 5, not answered (a device on a serial bus answers its own id "
                "only): this gripper is device 9") in caplog.text
        assert "to device 0, a broadcast: not answered and not applied" in caplog.text
        assert srv.emulator.mode == "gripping"  # neither reset was applied
        assert status(c)["obj"] == Obj.CONTACT_CLOSING  # the line still works for device 9
    finally:
        c.close()
        srv.stop()


def test_client_lost_mid_grasp_stops_safe_and_the_next_client_is_served(tcp_server, caplog):
    c = tcp_client(tcp_server)
    activate_and_grip(c)
    with caplog.at_level(logging.ERROR):
        c.close()  # gone mid-grasp
        t_end = time.monotonic() + PATIENCE
        emu = tcp_server.emulator
        while emu.mode != "off" and time.monotonic() < t_end:
            time.sleep(0.01)
    assert "gripper stopped safe: the commanding client of tcp://127.0.0.1:0 left during gripping" in caplog.text
    c2 = tcp_client(tcp_server)
    try:
        st = status(c2)
        assert (st["act"], st["flt"]) == (0, Fault.NO_COMMUNICATION)
        ex = c2.read_input_registers(2100, count=len(EXTRAS), device_id=DEVICE).registers
        assert ex[X["sensgrip_fault"]] == SafeStop.CLIENT_LOST
        assert activate_and_grip(c2)["obj"] == Obj.CONTACT_CLOSING
    finally:
        c2.close()


def test_a_flood_of_requests_does_not_stop_a_grasp_and_answers_stay_in_order(tcp_server):
    """Four clients read as fast as they can while a fifth grasps; each flooder checks every answer."""
    stop = threading.Event()
    problems: list[str] = []
    counts = [0] * 4

    def flood(k: int) -> None:
        c = tcp_client(tcp_server)
        try:
            while not stop.is_set():
                res = c.read_input_registers(2100 + X["heartbeat"], count=1, device_id=DEVICE)
                if res.isError():
                    problems.append(f"flooder {k}: {res}")
                    return
                counts[k] += 1
        finally:
            c.close()

    threads = [threading.Thread(target=flood, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    c = tcp_client(tcp_server)
    try:
        st = activate_and_grip(c)
    finally:
        stop.set()
        for t in threads:
            t.join()
        c.close()
    assert not problems
    assert st["obj"] == Obj.CONTACT_CLOSING
    assert min(counts) > 0  # every flooder was served (the event loop takes connections in turn)


def test_serial_device_vanishing_stops_safe(calibration, gripper, null_modem, caplog):
    srv = make_server(calibration, gripper, parse_endpoint(f"rtu://{null_modem.a}")).start()  # no watchdog
    from pymodbus.client import ModbusSerialClient

    c = ModbusSerialClient(null_modem.b, baudrate=115200, timeout=2)
    assert c.connect()
    try:
        activate_and_grip(c)
        with caplog.at_level(logging.ERROR):
            null_modem.close()  # the adapter is unplugged
            t_end = time.monotonic() + PATIENCE
            while srv.emulator.mode != "off" and time.monotonic() < t_end:
                time.sleep(0.01)
        assert srv.emulator.mode == "off"
        assert f"gripper stopped safe: the commanding client of rtu://{null_modem.a}?baud=115200 was lost" in caplog.text
        assert srv.emulator.extras[X["sensgrip_fault"]] == SafeStop.SERIAL_LOST
        t_end = time.monotonic() + PATIENCE
        while srv.emulator.command != 0.0 and time.monotonic() < t_end:
            time.sleep(0.01)
        assert srv.emulator.command == 0.0
    finally:
        c.close()
        srv.stop()


@pytest.mark.parametrize(("url", "match"), [
    ("udp://127.0.0.1:5020", r"the scheme must be one of tcp://, rtu\+tcp://, rtu://"),
    ("tcp://127.0.0.1", r"needs a port"),
    ("tcp://127.0.0.1:99999", r"bad port"),
    ("rtu:///dev/ttyUSB0?baud=fast", r"baud must be a positive integer, got 'fast'"),
    ("rtu:///dev/ttyUSB0?parity=E", r"unknown option\(s\) \['parity'\]"),
])
def test_bad_endpoints_are_refused(url, match):
    with pytest.raises(InputError, match=match):
        parse_endpoint(url)


def test_endpoints_parse():
    assert parse_endpoint("tcp://127.0.0.1:5020") == Endpoint("tcp", host="127.0.0.1", port=5020)
    assert parse_endpoint("rtu:///dev/ttyUSB0?baud=57600") == Endpoint("rtu", device="/dev/ttyUSB0", baudrate=57600)
    assert str(parse_endpoint("rtu:///dev/ttyS1")) == "rtu:///dev/ttyS1?baud=115200"


def test_a_request_rate_limit_delays_answers_logs_once_a_second_and_the_grasp_goes_on(calibration, gripper, caplog):
    """A client beyond max_request_rate is slowed to it, not refused (modbus module notes, "Request
    rate"): 40 reads at 25/s take about 1.5 s (the burst of a tenth of a second answered at once), every
    one answered."""
    srv = make_server(calibration, gripper, parse_endpoint("tcp://127.0.0.1:0"), ).start()
    # per connection [1/s]: far below what a client on localhost sends, even on a machine loaded ~5x
    # over its cores (at 100/s such a load once kept the client itself below the rate: nothing throttled)
    srv.max_request_rate = 25.0
    flooder = tcp_client(srv)
    try:
        with caplog.at_level(logging.WARNING):
            t0 = time.monotonic()
            answers = [flooder.read_input_registers(2000, count=3, device_id=DEVICE) for _ in range(40)]
            took = time.monotonic() - t0
        assert not any(r.isError() for r in answers)  # no busy answer: a waiting client is only delayed
        assert took >= 1.4  # (40 - 2.5) / 25 s, less 0.1 s for the clock's and the loop's granularity
        assert srv.throttled > 0 and srv.busy == 0
        assert caplog.text.count("sends more than 25 requests/s") <= 2  # once a second, not per request
        c = tcp_client(srv)
        srv.max_request_rate = None
        try:
            assert activate_and_grip(c)["obj"] == Obj.CONTACT_CLOSING
        finally:
            c.close()
    finally:
        flooder.close()
        srv.stop()


def test_a_starved_control_loop_stops_safe():
    """A tick that blocks longer than fault_lag (as a flood or an overloaded machine would) calls on_starved."""
    from sensgrip.online.modbus import RealTimeLoop

    calls: list[float] = []
    first = [True]

    def tick() -> None:
        if first[0]:
            first[0] = False
            time.sleep(0.2)

    loop = RealTimeLoop(tick, 1000.0, fault_lag=0.05, on_starved=calls.append)
    loop.start()
    t_end = time.monotonic() + PATIENCE
    while not calls and time.monotonic() < t_end:
        time.sleep(0.01)
    loop.stop()
    assert calls and calls[0] >= 0.05  # the lag it reported [s]
