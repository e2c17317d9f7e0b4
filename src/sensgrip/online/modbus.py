"""The Robotiq register map on a Modbus server (pymodbus), with the emulator run in real time behind it.

:class:`GripperServer` serves a :class:`~sensgrip.online.emulator.RobotiqEmulator` at an
:class:`Endpoint`:

* ``tcp://HOST:PORT`` - Modbus TCP (MBAP framing), what PLCs and most Modbus clients speak;
* ``rtu+tcp://HOST:PORT`` - Modbus RTU frames over a TCP socket, what a robot's RS-485 bridge
  (e.g. a UR controller's RS485 URCap) and ``pyrobotiqgripper``'s ``RTU_VIA_TCP`` speak;
* ``rtu:///dev/ttyX?baud=115200`` - Modbus RTU on a serial device (8N1; the 2F-85's 115200 baud).

The stack is pymodbus (an optional dependency: ``pip install 'sensgrip[robot]'``), imported when
a server is built.  The map: 1000-1007 (robot output, written by functions 6, 16, 23),
2000-2007 (status) and :data:`~sensgrip.online.robotiq.EXTRAS_BASE`.. (extras), readable by
functions 3, 4 and 23 (the 2F-85 answers a status read by either).  pymodbus holds one register
block over the whole 16-bit address space, so that *every* request reaches
:meth:`GripperServer._action` and the map is checked in one place (a block per part of the map
let the stack refuse a write that ran past 1007 before the action saw it, with no safe stop):
reads copy the emulator's latest image, writes go to :meth:`RobotiqEmulator.write`, which
validates them.  A read outside the map (or of coils) is answered with exception 02 (illegal
data address) and changes nothing.  A write that is not wholly inside 1000-1007 (one that
starts inside and runs past 1007 as well; a coil write, the map having none) is refused whole -
no register of it is applied - with exception 02, and a write with reserved bits set with 03
(illegal data value).  Both are logged as errors, and a refused write stops the gripper safe
(emulator module notes; docs/robot-interface.md, "Bad input and faults").

**Device ids** (:meth:`GripperServer.addressed`).  The server is one device, ``device_id`` (the
2F-85's 9; 0 answers any id).  A request to another id never reaches the map; it gets one
``WARNING`` line (at most :data:`LOG_BURST` a second) and, by the transport's convention:

* ``rtu`` and ``rtu+tcp`` (Modbus RTU, a multi-drop serial bus or a bridge to one): **no
  answer**, as a real 2F-85 on an RS-485 line: a slave answers only frames addressed to it
  (Modbus over Serial Line V1.02, 2.2), else it would talk over the addressed device; the
  master times out.  Id 0 is the broadcast: no slave answers it, and this one does not apply it
  either - on purpose, where the serial specification has every slave execute a broadcast
  write: a write that moves a gripper and that no answer acknowledges is refused here;
* ``tcp`` (Modbus TCP): the unit ids 255 and 0 address the device itself and are served (the
  MODBUS Messaging on TCP/IP Implementation Guide V1.0b: a server on TCP/IP is addressed by its
  IP address, the unit identifier is then "useless" and 0xFF "has to be used"; 0 is what the
  original Modbus/TCP specification used for a directly connected device, and what many clients
  send); any other id is answered with exception 0B (gateway target device failed to respond),
  what a Modbus TCP gateway answers for a unit that is not on its line (and pymodbus's own
  server for a missing id): a client learns at once that no such device is there.

The loop (:class:`RealTimeLoop`, a thread) runs ``rate_hz * speedup`` samples per wall-clock
second: it wakes every sample period and runs the samples that are due, so a sample that takes
long (the contact-force solve, ~50 ms, once a second while gripping) is caught up on at once.
The twin is simulated, so twin time may lag wall time without harm; a lag beyond ``max_lag`` is
logged and the backlog dropped (twin time then runs on from where it was).

The connection that wrote last is the one that commands: it disconnecting during a motion or a
grip, or the serial device failing, stops the gripper safe; a client that only reads (a
dashboard) may come and go.  Flooding clients are served in turn by the event loop, and the
control loop keeps its rate because the interpreter switches threads every 5 ms at most
(``sys.getswitchinterval``); ``benchmarks/modbus_load.py`` measures the loop's lag under 10
clients.

**Request rate** (``max_request_rate``).  Each connection has a token bucket of that rate (bursts of
a tenth of a second).  A request beyond it is *delayed*, not refused: its answer waits for the
connection's next slot, so a client that waits for each answer, as every Modbus master does, is
slowed to the rate and sees no error.  Exception 06 (server device busy) had answered the excess at
once: ``pyrobotiqgripper`` (RTU over TCP, the docs' example) polls in a tight loop at more than the
5000 requests/s default on localhost, raised ``GripperCommunicationError`` on the 06 answer in
``activate()`` / ``close()`` / ``open()``, disconnected, and the server then stopped the grasp safe
(user report F8).  Only a connection that keeps more than :data:`THROTTLE_BACKLOG` of requests
waiting (a pipelining flood, which no request-response master makes) is answered 06 for the excess.
"""

from __future__ import annotations

import asyncio
import contextvars
import logging
import math
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sensgrip.errors import InputError, MissingDependencyError
from sensgrip.online.emulator import RobotiqEmulator, SafeStop
from sensgrip.online.robotiq import (
    COMMAND_BASE,
    COMMAND_COUNT,
    EXTRAS_BASE,
    EXTRAS_COUNT,
    STATUS_BASE,
    STATUS_COUNT,
)
from sensgrip.validation import require_integer, require_positive

__all__ = ["DEFAULT_MAX_REQUEST_RATE", "KINDS", "THROTTLE_BACKLOG", "Endpoint", "GripperServer", "RealTimeLoop", "parse_endpoint", "require_pymodbus"]

#: the default request rate of one connection (``sensgrip serve --max-request-rate``) [1/s]: 5 requests
#: per control-loop sample at 1 kHz, far above what a Robotiq master needs (a 2F-85 on RS-485 at
#: 115200 baud answers ~500 a second), so a fast client is only slowed, never refused
DEFAULT_MAX_REQUEST_RATE = 5000.0
#: requests a connection may keep waiting, in seconds of its rate, before the excess is answered busy [s]
THROTTLE_BACKLOG = 1.0
LOG = logging.getLogger("sensgrip.online.modbus")

#: endpoint kinds (module notes)
KINDS = ("tcp", "rtu+tcp", "rtu")
#: the 2F-85's serial settings (manual 4.7: 115200 baud, 8 data bits, no parity, 1 stop bit)
ROBOTIQ_BAUD = 115200
#: the 2F-85's default Modbus device (slave) id (manual 4.7)
ROBOTIQ_DEVICE_ID = 9
#: samples after which a batch calls on_batch again within it (RealTimeLoop): the live log's record
#: interval (10 samples, 100 Hz at 1 kHz), so the log keeps its rate while the loop catches up
BATCH_SAMPLES = 10
#: unit ids a Modbus TCP device answers as its own besides its id (module notes, "Device ids")
TCP_OWN_IDS = (0, 255)
#: error (and wrong-device) lines logged one by one per second; the rest are counted in one line
LOG_BURST = 10
#: function codes of coils and discrete inputs: the map has none
BIT_FUNCTIONS = frozenset({1, 2, 5, 15})
#: the parts of the map a read may address: (first register, count)
READABLE = ((COMMAND_BASE, COMMAND_COUNT), (STATUS_BASE, STATUS_COUNT), (EXTRAS_BASE, EXTRAS_COUNT))
#: the connection whose request is being handled (set per request by the server's handler)
_CONNECTION: contextvars.ContextVar[int | None] = contextvars.ContextVar("sensgrip_modbus_connection", default=None)


def require_pymodbus() -> Any:
    """The pymodbus package, or :class:`MissingDependencyError` naming the extra to install."""
    try:
        import pymodbus
    except ImportError as exc:
        raise MissingDependencyError("the Modbus server needs pymodbus: pip install 'sensgrip[robot]'") from exc
    return pymodbus


@dataclass(frozen=True, slots=True)
class Endpoint:
    """Where a server listens.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    host : str
        Interface to bind (TCP kinds).
    port : int
        TCP port (TCP kinds).
    device : str
        Serial device path (``rtu``).
    baudrate : int
        Serial speed [baud] (``rtu``).
    """

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baudrate: int = ROBOTIQ_BAUD

    def __post_init__(self) -> None:
        owner = "Endpoint"
        if self.kind not in KINDS:
            raise InputError(f"{owner}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "rtu":
            if not self.device:
                raise InputError(f"{owner}: an rtu endpoint needs a device path, got {self.device!r}")
            require_integer(owner, "baudrate", self.baudrate, low=1)
        else:
            require_integer(owner, "port", self.port, low=0, high=65535)

    def __str__(self) -> str:
        if self.kind == "rtu":
            return f"rtu://{self.device}?baud={self.baudrate}"
        return f"{self.kind}://{self.host}:{self.port}"


def parse_endpoint(url: str) -> Endpoint:
    """An :class:`Endpoint` from ``tcp://HOST:PORT``, ``rtu+tcp://HOST:PORT`` or ``rtu:///dev/X?baud=N``.

    Raises
    ------
    InputError
        An unknown scheme, a missing port or device, an unknown query key or a bad number.
    """
    if not isinstance(url, str):
        raise InputError(f"--modbus: the endpoint must be a URL string, got {url!r}")
    parts = urllib.parse.urlsplit(url)
    kind = parts.scheme
    if kind not in KINDS:
        raise InputError(f"--modbus: the scheme must be one of tcp://, rtu+tcp://, rtu://, got {url!r}")
    query = urllib.parse.parse_qs(parts.query, keep_blank_values=True)
    if kind == "rtu":
        unknown = set(query) - {"baud"}
        if unknown:
            raise InputError(f"--modbus: unknown option(s) {sorted(unknown)} in {url!r} (allowed: baud)")
        baud = query.get("baud", [str(ROBOTIQ_BAUD)])[-1]
        if not baud.isdigit() or int(baud) <= 0:
            raise InputError(f"--modbus: baud must be a positive integer, got {baud!r} in {url!r}")
        device = parts.path if not parts.netloc else f"/{parts.netloc}{parts.path}"
        return Endpoint("rtu", device=device, baudrate=int(baud))
    if query or parts.path not in ("", "/"):
        raise InputError(f"--modbus: a {kind}:// endpoint is HOST:PORT only, got {url!r}")
    try:
        port = parts.port
    except ValueError as exc:
        raise InputError(f"--modbus: bad port in {url!r}: {exc}") from exc
    if port is None:
        raise InputError(f"--modbus: the endpoint needs a port, e.g. {kind}://127.0.0.1:5020, got {url!r}")
    return Endpoint(kind, host=parts.hostname or "", port=port)


class RealTimeLoop:
    """Run ``tick`` at ``rate_hz * speedup`` samples per wall-clock second in a thread (module notes).

    Parameters
    ----------
    tick : callable
        One sample.
    rate_hz : float
        Sample rate of the plant [Hz].
    speedup : float
        Twin seconds per wall-clock second [-].
    max_lag : float
        Wall-clock lag after which the backlog is dropped, with a warning [s].
    fault_lag : float
        Lag that calls ``on_starved`` (the loop could not run for that long: a flood of requests
        or an overloaded machine) [s].
    on_batch : callable or None
        Called after each batch of samples, and every :data:`BATCH_SAMPLES` samples within a long
        one (e.g. a live log's flush).
    on_starved : callable or None
        Called with the lag [s] when it exceeds ``fault_lag``.
    """

    def __init__(self, tick: Callable[[], None], rate_hz: float, speedup: float = 1.0, max_lag: float = 0.5,
                 on_batch: Callable[[], None] | None = None, fault_lag: float = 2.0,
                 on_starved: Callable[[float], None] | None = None) -> None:
        owner = "RealTimeLoop"
        self.tick = tick
        self.rate_hz = require_positive(owner, "rate_hz", rate_hz, "Hz")
        self.speedup = require_positive(owner, "speedup", speedup, "-")
        self.max_lag = require_positive(owner, "max_lag", max_lag, "s")
        self.fault_lag = require_positive(owner, "fault_lag", fault_lag, "s")
        self.on_starved = on_starved
        self.on_batch = on_batch
        self.samples = 0
        self.worst_lag = 0.0  # largest lag behind the wall clock seen [s]
        self.dropped = 0  # samples dropped as backlog
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sensgrip-loop", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        period = 1.0 / (self.rate_hz * self.speedup)
        t0 = time.perf_counter()
        done = 0  # samples since t0
        try:
            while not self._stop.is_set():
                due = int((time.perf_counter() - t0) / period)
                lag = (due - done) * period
                if lag > self.fault_lag and self.on_starved is not None:
                    self.on_starved(lag)
                if lag > self.max_lag:
                    LOG.warning("the control loop is %.3f s behind the wall clock (load on the machine?); "
                                "dropping the backlog of %d samples", lag, due - done)
                    self.dropped += due - done
                    done = due
                self.worst_lag = max(self.worst_lag, lag)
                while done < due and not self._stop.is_set():
                    self.tick()
                    done += 1
                    self.samples += 1
                    if self.on_batch is not None and self.samples % BATCH_SAMPLES == 0:
                        # a loop catching up runs long batches: a live log recorded once a batch fell
                        # to 18 records in 5.5 s on a loaded machine (load average 5), for 550 at 100 Hz
                        self.on_batch()
                if self.on_batch is not None:
                    self.on_batch()
                self._stop.wait(max(0.0, (done + 1) * period - (time.perf_counter() - t0)))
        except BaseException as exc:  # the loop must not die silently: the server reports it
            self.error = exc
            LOG.exception("the control loop stopped on an error")


class GripperServer:
    """A Modbus server in front of a :class:`RobotiqEmulator` (module notes).

    Parameters
    ----------
    emulator : RobotiqEmulator
    endpoint : Endpoint
    speedup : float
        Twin seconds per wall-clock second [-].
    device_id : int
        Modbus device id answered (0: any).
    on_batch : callable or None
        Called by the loop after each batch of samples.
    max_request_rate : float or None
        Requests per second one connection is answered at [1/s]; beyond it the answers are
        delayed to that rate (module notes, "Request rate"), and exception 06 (server device
        busy) answers only a connection that keeps more than :data:`THROTTLE_BACKLOG` of requests
        waiting.  None: no limit.
    stats_period : float
        Wall-clock period of the INFO line with request and loop figures [s].
    """

    def __init__(self, emulator: RobotiqEmulator, endpoint: Endpoint, *, speedup: float = 1.0,
                 device_id: int = ROBOTIQ_DEVICE_ID, on_batch: Callable[[], None] | None = None,
                 max_request_rate: float | None = None, stats_period: float = 10.0) -> None:
        require_pymodbus()
        if not isinstance(emulator, RobotiqEmulator):
            raise InputError(f"GripperServer: emulator must be a RobotiqEmulator, got {type(emulator).__name__}")
        if not isinstance(endpoint, Endpoint):
            raise InputError(f"GripperServer: endpoint must be an Endpoint, got {type(endpoint).__name__}")
        self.emulator = emulator
        self.endpoint = endpoint
        self.device_id = require_integer("GripperServer", "device_id", device_id, low=0, high=247)
        self.max_request_rate = (None if max_request_rate is None else
                                 require_positive("GripperServer", "max_request_rate", max_request_rate, "1/s"))
        self.stats_period = require_positive("GripperServer", "stats_period", stats_period, "s")
        self._on_batch = on_batch
        self.loop = RealTimeLoop(emulator.tick, emulator.settings.rate_hz, speedup, on_batch=self._batch,
                                 on_starved=self._starved)
        self._buckets: dict[int | None, list[float]] = {}  # connection -> [tokens, last time, last log]
        self._errlog = [0.0, 0]  # start of the present second of exception logs, and their count there
        self._stats = [time.monotonic(), 0, 0]  # time, requests, samples at the last stats line
        self.busy = 0
        self.throttled = 0
        self.requests = 0
        self.errors = 0
        self._commander: int | None = None  # the connection that wrote last
        self._server: Any = None
        self._aio: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._failed: BaseException | None = None
        self._stop_requested = False  # stop_serving() came before serve() was listening

    # -- the register block --------------------------------------------------------------------------

    def _device(self) -> Any:
        from pymodbus.simulator import DataType, SimData, SimDevice

        # one block over all 65536 addresses: the action sees every request and checks the map
        # itself (module notes); id 0 is pymodbus's "any id" device - which ids are this
        # gripper's is decided before, by the handler (addressed())
        return SimDevice(id=0, simdata=[SimData(0, count=65536, values=0, datatype=DataType.REGISTERS)],
                         action=self._action)

    def addressed(self, device_id: int) -> bool:
        """Whether a request to ``device_id`` is for this gripper (module notes, "Device ids")."""
        if self.device_id == 0 or device_id == self.device_id:
            return True
        return self.endpoint.kind == "tcp" and device_id in TCP_OWN_IDS

    async def _action(self, function_code: int, start_address: int, address: int, count: int,
                      registers: list[int], values: list[int] | None) -> Any:
        """Every request: check it against the map; hand a write to the emulator; refresh the image for a read."""
        from pymodbus.constants import ExcCodes

        self.requests += 1
        emu = self.emulator
        if self.max_request_rate is not None:
            wait = self._admit(_CONNECTION.get())
            if wait is None:
                self.busy += 1
                return ExcCodes.DEVICE_BUSY
            if wait > 0.0:  # throttled: the answer waits for the connection's slot (module notes)
                self.throttled += 1
                await asyncio.sleep(wait)
        last = address + count - 1
        if values is not None:
            end = COMMAND_BASE + COMMAND_COUNT - 1
            if function_code in BIT_FUNCTIONS or address < COMMAND_BASE or last > end:
                self.errors += 1
                what = "coils" if function_code in BIT_FUNCTIONS else "registers"
                emu.stop_safe(SafeStop.BAD_WRITE, f"rejected write (function {function_code}) to {what} {address}..{last}: "
                                                  f"only the robot output registers {COMMAND_BASE}..{end} are writable; "
                                                  f"nothing of it was applied")
                return ExcCodes.ILLEGAL_ADDRESS
            try:
                emu.write(address, list(values))
            except InputError:  # the emulator logged it and stopped safe
                self.errors += 1
                return ExcCodes.ILLEGAL_VALUE
            self._commander = _CONNECTION.get()
            registers[COMMAND_BASE - start_address:COMMAND_BASE - start_address + COMMAND_COUNT] = emu.command_image
            return None
        if function_code in BIT_FUNCTIONS or not any(base <= address and last < base + n for base, n in READABLE):
            return ExcCodes.ILLEGAL_ADDRESS  # logged with the answer (_trace_pdu)
        emu.touch()
        for base, image in ((STATUS_BASE, emu.registers), (EXTRAS_BASE, emu.extras)):
            if address < base + len(image) and last >= base:
                registers[base - start_address:base - start_address + len(image)] = image
        return None

    def _other_device(self, handler: Any, pdu: Any) -> None:
        """A request to another device id (module notes, "Device ids"): 0B over TCP, silence over RTU."""
        from pymodbus.constants import ExcCodes
        from pymodbus.pdu import ExceptionResponse

        self.requests += 1
        fc = pdu.function_code
        if self.endpoint.kind == "tcp":
            answer = "answered with exception 0B (gateway target device failed to respond)"
        elif pdu.dev_id == 0:
            answer = "a broadcast: not answered and not applied (this gripper acts on requests to its own id only)"
        else:
            answer = "not answered (a device on a serial bus answers its own id only)"
        self._log_error(logging.WARNING, "modbus: a request (function %d) to device %d, %s: this gripper is device %d",
                        fc, pdu.dev_id, answer, self.device_id)
        if self.endpoint.kind != "tcp":
            self.errors += 1
            return
        response = ExceptionResponse(fc, exception_code=ExcCodes.GATEWAY_NO_RESPONSE, device_id=pdu.dev_id,
                                     transaction=pdu.transaction_id)  # counted as refused by _trace_pdu
        handler.server_send(response, handler.last_addr)

    def _admit(self, connection: int | None) -> float | None:
        """Token bucket of one connection (module notes, "Request rate"): the wait before the answer [s],
        or None when the connection's backlog exceeds :data:`THROTTLE_BACKLOG` (answer busy)."""
        rate = self.max_request_rate
        now = time.monotonic()
        b = self._buckets.get(connection)
        if b is None:
            b = self._buckets[connection] = [rate * 0.1, now, -math.inf]
        b[0] = min(rate * 0.1, b[0] + (now - b[1]) * rate)
        b[1] = now
        if b[0] >= 1.0:
            b[0] -= 1.0
            return 0.0
        flood = b[0] - 1.0 < -rate * THROTTLE_BACKLOG
        if now - b[2] >= 1.0:  # one line a second per fast connection
            b[2] = now
            if flood:
                LOG.error("modbus: a client of %s keeps more than %g s of requests waiting at %g requests/s: "
                          "answering 'server device busy' (exception 06) to the excess", self.endpoint,
                          THROTTLE_BACKLOG, rate)
            else:
                LOG.warning("modbus: a client of %s sends more than %g requests/s: its answers are delayed to "
                            "that rate", self.endpoint, rate)
        if flood:
            return None
        b[0] -= 1.0  # the request takes a slot in the future: its answer waits for it
        return -b[0] / rate

    # -- tracing --------------------------------------------------------------------------------------

    def _trace_pdu(self, sending: bool, pdu: Any) -> Any:
        if sending and pdu.function_code & 0x80:
            self.errors += 1
            code = getattr(pdu, "exception_code", "?")
            if code in (6, 11):  # busy answers are logged by the rate limit, another device's by _other_device
                return pdu
            self._log_error(logging.ERROR, "modbus: answered function %d with exception %s (device %s)",
                            pdu.function_code & 0x7F, code, getattr(pdu, "dev_id", "?"))
        return pdu

    def _log_error(self, level: int, msg: str, *args: Any) -> None:
        """Log one refusal; beyond :data:`LOG_BURST` a second, only their count, once the second is over."""
        now = time.monotonic()
        if now - self._errlog[0] >= 1.0:
            if self._errlog[1] > LOG_BURST:
                LOG.error("modbus: %d more refused requests in the last second (not logged one by one)",
                          self._errlog[1] - LOG_BURST)
            self._errlog[:] = [now, 0]
        self._errlog[1] += 1
        if self._errlog[1] <= LOG_BURST:
            LOG.log(level, msg, *args)

    def _batch(self) -> None:
        if self._on_batch is not None:
            self._on_batch()
        now = time.monotonic()
        t0, r0, s0 = self._stats
        if now - t0 >= self.stats_period:
            self._stats[:] = [now, self.requests, self.loop.samples]
            pace = (self.loop.samples - s0) / ((now - t0) * self.loop.rate_hz)  # twin seconds per wall second
            LOG.info("modbus: %.0f requests/s (%d refused, %d busy, %d delayed so far), loop %.3f x real time "
                     "(%.3f of the requested %g x), worst lag %.0f ms, gripper %s", (self.requests - r0) / (now - t0),
                     self.errors, self.busy, self.throttled, pace, pace / self.loop.speedup, self.loop.speedup,
                     self.loop.worst_lag * 1e3, self.emulator.mode)

    def _starved(self, lag: float) -> None:
        if self.emulator.mode != "off":
            self.emulator.stop_safe(SafeStop.LOOP_STARVED, f"the control loop fell {lag:.2f} s behind the wall clock (a flood of "
                                       f"requests or an overloaded machine)")

    def _trace_connect(self, connected: bool) -> None:
        LOG.info("modbus: a client %s %s", "connected to" if connected else "left", self.endpoint)

    def _connection_lost(self, connection: int, exc: Exception | None) -> None:
        """A connection closed: if it is the one that commanded last, the emulator decides (stop safe if busy)."""
        if connection != self._commander:
            return
        self._commander = None
        why = f"the commanding client of {self.endpoint} left" if exc is None else \
            f"the commanding client of {self.endpoint} was lost ({exc})"
        self.emulator.client_lost(why, serial=self.endpoint.kind == "rtu")

    # -- running --------------------------------------------------------------------------------------

    def _build(self) -> Any:
        from pymodbus.framer import FramerType
        from pymodbus.server import ModbusSerialServer, ModbusTcpServer
        from pymodbus.server.requesthandler import ServerRequestHandler

        owner = self

        class Handler(ServerRequestHandler):
            """pymodbus's per-connection handler, telling the action which connection asks."""

            async def handle_request(self) -> None:
                pdu = self.last_pdu
                if pdu is not None and not owner.addressed(pdu.dev_id):
                    owner._other_device(self, pdu)
                    return
                token = _CONNECTION.set(id(self))
                try:
                    await super().handle_request()
                finally:
                    _CONNECTION.reset(token)

            def callback_disconnected(self, exc: Exception | None) -> None:
                super().callback_disconnected(exc)
                owner._connection_lost(id(self), exc)

        def tracked(base: type) -> type:
            class Server(base):  # type: ignore[misc, valid-type]
                def callback_new_connection(self) -> Handler:
                    return Handler(self, self.trace_packet, self.trace_pdu, self.trace_connect)

            return Server

        ep = self.endpoint
        common = {"trace_pdu": self._trace_pdu, "trace_connect": self._trace_connect}
        if ep.kind == "rtu":
            return tracked(ModbusSerialServer)(self._device(), framer=FramerType.RTU, port=ep.device,
                                               baudrate=ep.baudrate, bytesize=8, parity="N", stopbits=1, **common)
        framer = FramerType.SOCKET if ep.kind == "tcp" else FramerType.RTU
        return tracked(ModbusTcpServer)(self._device(), framer=framer, address=(ep.host, ep.port), **common)

    async def serve(self) -> None:
        """Serve until :meth:`stop` (or the task is cancelled); the loop runs meanwhile."""
        self._aio = asyncio.get_running_loop()
        self._server = self._build()
        self.emulator.warm_up()
        self.loop.start()
        try:
            if not await self._server.listen():
                raise InputError(f"GripperServer: cannot listen at {self.endpoint} (address in use, or no such device?)")
            # said once listening: on a busy port the first line had been "serving ... at" (user F11)
            LOG.info("serving the Robotiq 2F-85 register map at %s (device id %d, %g x real time)", self.endpoint,
                     self.device_id, self.loop.speedup)
            self._ready.set()
            if not self._stop_requested:
                await self._server.serving
        finally:
            self.loop.stop()
            await self._server.shutdown()
            LOG.info("server at %s stopped after %d requests (%d refused), %d samples", self.endpoint,
                     self.requests, self.errors, self.loop.samples)

    @property
    def address(self) -> tuple[str, int] | None:
        """Host and port actually bound (port 0 picks a free one), None for a serial endpoint."""
        if self.endpoint.kind == "rtu" or self._server is None:
            return None
        transport = self._server.transport
        sock = transport.sockets[0] if hasattr(transport, "sockets") else transport.get_extra_info("socket")
        return sock.getsockname()[:2]

    def start(self, timeout: float = 10.0) -> GripperServer:
        """Serve from a background thread (tests, benchmarks); returns once listening."""
        def run() -> None:
            try:
                asyncio.run(self.serve())
            except BaseException as exc:
                self._failed = exc
                self._ready.set()

        self._thread = threading.Thread(target=run, name="sensgrip-modbus", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise InputError(f"GripperServer: the server at {self.endpoint} did not start within {timeout:g} s")
        if self._failed is not None:
            raise self._failed
        return self

    def stop_serving(self) -> None:
        """End :meth:`serve` (call it from the server's event loop); before it listens, it returns at once."""
        self._stop_requested = True
        if self._server is not None and not self._server.serving.done():
            self._server.serving.set_result(True)

    def stop(self, timeout: float = 10.0) -> None:
        """Stop a server started with :meth:`start` (or :meth:`serve` from another thread)."""
        if self._aio is not None and not self._aio.is_closed():
            try:
                self._aio.call_soon_threadsafe(self.stop_serving)
            except RuntimeError:  # the event loop closed meanwhile
                pass
        if self._thread is not None:
            self._thread.join(timeout)
        self.loop.stop()
