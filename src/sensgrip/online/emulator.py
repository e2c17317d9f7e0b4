"""A Robotiq 2F-85 as robot software sees it, on any plant: requests in, status and extras out.

:class:`RobotiqEmulator` turns the register map of :mod:`sensgrip.online.robotiq` into motions of
a plant with ``step(command) -> sample`` (the twin's :class:`~sensgrip.twin.stepper.StepTwin`,
or a rig), with the :class:`~sensgrip.online.monitor.Monitor` and the
:class:`~sensgrip.online.controller.GraspController` behind it.  It is driven one sample at a
time by :meth:`RobotiqEmulator.tick` (the loop of :mod:`sensgrip.online.modbus` paces it in real
time); :meth:`RobotiqEmulator.write` takes a client's registers from another thread.

States (``mode``) and what the status says:

* **off** (before activation, after a reset, a safe stop or a completed release): the current
  ramps to 0 A at ``safe_rate`` and stays there (gACT = 0, gSTA = 0).  There is no grasp then,
  and no monitor session (see "The monitor's sessions" below);
* **activating** (rising edge of rACT): the current ramps to ``open_current`` at
  ``release_rate`` and rests at least ``settle_time``, until the slider is at rest; its rest
  there is position 0 (``x_open``), so the map's 0..255 are ``x_open .. x_open + stroke``
  (gACT = 1; gSTA = 1, then 3), and the monitor starts afresh from it (a new session: the open end it
  judges a grasp's branch by is this rest).  Unlike a real 2F-85 it does not close to find its
  stroke: an object may already sit in the twin;
* **closing** (go-to with rPR beyond the present position): the controller's closing law at the
  speed of rSP.  The monitor's confirmed half-contact onset switches to **gripping**: the
  controller regulates F^ to the target of rFR and holds it until the next request; gOBJ = 2 once
  the controller's contact check has passed (:mod:`sensgrip.online.controller`, "Contact check":
  the slider's secant stiffness over 0.4 mm of the regulation, or the target held before it), so
  gOBJ = 2 comes ~0.1-0.5 s after the touch, when the fingers hold, not at the monitor's
  confirmation 45-75 ms after it.  A confirmed onset the check retracts (a false contact closing
  fast) leaves gOBJ = 0: the controller reopens and closes again at 2 mm/s at most.
  Reaching rPR first, or the command resting at the controller's ``max_current`` for
  ``end_time`` (end of travel), is gOBJ = 3, holding the current there (**at_position**);
* **opening** (rPR below the present position): the current ramps down at the rate that moves
  the free slider at the requested speed (the closing law's feed-forward, reversed) to
  ``open_current``, or until the slider passes rPR; gOBJ = 3 once there and resting for
  ``settle_time``.  A half-contact onset on the way is gOBJ = 1 (an object outside the fingers:
  the twin has none, so this branch is untested);
* **stopped** (rGTO = 0): the current is held; **releasing** (rATR = 1): the current ramps to
  ``open_current`` at ``release_rate`` (gFLT = 0x0B, then 0x0F and off, as the manual's
  automatic release, which needs a reset).

A **safe stop** (:meth:`RobotiqEmulator.stop_safe`: a rejected write, a client lost mid-grasp, no
request for ``watchdog`` seconds during a motion, a serial device gone, a plant error) logs an
error naming the cause, sets gFLT (0x0C for a rejected write or a plant error, 0x09 for a
communication loss) and the extras' ``sensgrip_fault``, and goes to **off**: current to 0 A,
gACT = 0.  A rising edge of rACT (reset, then activate, as every Robotiq client does) clears it.
**Writes.**  A write is applied by the loop at its next sample (the plant, the monitor and the
controller are the loop's), but the status it acknowledges is shown at once, in the same
transaction, so that a read just after it never shows the state before it: a reset reads off
(gACT, gGTO, gSTA, gOBJ 0, the faults cleared); a rising edge of rACT reads gACT = 1, gSTA = 1
(activation in progress) and gGTO the echo of rGTO (the manual, 4.4: gACT and gGTO are the echoes
of rACT and rGTO; its Modbus example, 4.7, reads 0x11 right after the activation request); a stop
(rGTO = 0) reads gGTO = 0; a new motion reads gOBJ = 0 with gPR echoed (clients wait while
gOBJ = 0).  The status had followed a
reset only at the next sample: pyrobotiqgripper's activate(), reading at once, still saw the last
session's gSTA = 3, took the gripper as active and skipped its wait, and its close() then raised
"not activated" (1 run in 12 of two sessions at the default request rate).

**The monitor's sessions.**  The monitor watches a grasp: its onsets, lift-off and slip assume the
slow, quasi-static current laws of the activation, the controller and the opening.  A session
starts at the rising edge of rACT (the activation), again at the end of the activation and at
the end of each full opening (a fresh open end per grasp, :meth:`RobotiqEmulator._renew_monitor`),
and *ends when the gripper goes off*.  While off the monitor is not fed: the 5 A/s ramp of a
safe stop or a reset rings the 9.5 Hz stage, which a monitor fed through it read as a contact
(the ring's apparent stiffness passed the level) and then, at the steady 0 A, as a slip every
50 ms (27 false slip warnings after a safe stop from the open rest, on the twin).  The status and
the extras then take X from the encoder and F^ with its 1-sigma from
:func:`~sensgrip.estimation.force.estimate_force_with_uncertainty` (the monitor's F^); drive
stiffness, pose, onset, diameter and contact forces are "not available", flags 0 but the sensor
fault and slip bits of the grasp that ended (cleared by the next activation).  Contact forces the
monitor marks not valid (:meth:`~sensgrip.online.monitor.Monitor.contact_forces`: a lock it did not
see, whose split between the phalanges is unknown) are "not available" too, in contact.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque

import numpy as np
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sensgrip.errors import InputError, ObjectSizeError, SensgripError
from sensgrip.estimation.force import estimate_actuator_force, estimate_force_with_uncertainty
from sensgrip.estimation.pose import Pose
from sensgrip.estimation.size import diameter_from_model, extrapolation_note
from sensgrip.online.controller import FREE_STIFFNESS_GUESS, GraspController, GraspSettings, Phase, Plant
from sensgrip.online.events import EventKind, MonitorEvent, replaces_onset
from sensgrip.online.monitor import Monitor, MonitorReading
from sensgrip.online.robotiq import (
    COMMAND_COUNT,
    EXTRAS_COUNT,
    Fault,
    Obj,
    RobotiqRequest,
    RobotiqScale,
    RobotiqStatus,
    decode_request,
    encode_extras,
    encode_status,
)
from sensgrip.validation import require_number, require_positive

__all__ = ["EmulatorSettings", "RobotiqEmulator", "SafeStop"]

LOG = logging.getLogger("sensgrip.online.emulator")
#: writes kept between two samples [-]: a client writes one or two per sample at most; beyond
#: this a flood of writes loses its oldest (never blocking the loop)
PENDING_MAX = 256
#: samples over which the activation judges the slider at rest [-]: 0.1 s, one period of the 9.5 Hz stage mode
REST_SAMPLES = 100
#: a ramp within this of its goal ends there [A]: 1 mA is ~5 mN of actuator force, a step of ~6 um
#: against the 0.6 N/mm guide, too small to ring the stage mode above the encoder's counts
_RAMP_SNAP = 1e-3


class SafeStop:
    """Codes of the extras' ``sensgrip_fault`` register: why the emulator stopped safe."""

    NONE = 0
    BAD_WRITE = 1
    CLIENT_LOST = 2
    WATCHDOG = 3
    SERIAL_LOST = 4
    PLANT_ERROR = 5
    INTERNAL = 6
    LOOP_STARVED = 7


#: gFLT of each safe-stop cause (robotiq.FAULT_TEXT)
_SAFE_FLT = {SafeStop.BAD_WRITE: Fault.INTERNAL, SafeStop.CLIENT_LOST: Fault.NO_COMMUNICATION,
             SafeStop.WATCHDOG: Fault.NO_COMMUNICATION, SafeStop.SERIAL_LOST: Fault.NO_COMMUNICATION,
             SafeStop.PLANT_ERROR: Fault.INTERNAL, SafeStop.INTERNAL: Fault.INTERNAL,
             SafeStop.LOOP_STARVED: Fault.INTERNAL}
#: modes in which losing the client leaves an object or a motion unattended
_BUSY = frozenset({"activating", "closing", "gripping", "opening", "releasing"})


@dataclass(frozen=True, slots=True)
class EmulatorSettings:
    """Parameters of a :class:`RobotiqEmulator`.

    Parameters
    ----------
    scale : RobotiqScale
        Byte <-> SI mapping of position, speed and force.
    open_current : float
        Current that holds the gripper open (position 0) [A].
    release_rate : float
        Current ramp of the activation and of the automatic release [A/s].
    safe_rate : float
        Current ramp to 0 A of a reset or a safe stop [A/s]: fast, but a ramp (a step would
        ring the 9.5 Hz stage mode against the object).
    settle_time : float
        Rest after the activation ramp and at the end of an opening [s].
    soft_time : float
        Time constant of the exponential end of the activation, opening and release ramps [s]
        (:meth:`RobotiqEmulator._ramp`).
    rest_timeout : float
        Longest wait for the rest after the activation ramp; then the activation completes with
        a warning [s].
    rest_band : float
        Spread of X over :data:`REST_SAMPLES` below which the activation takes the slider at rest
        [m]: 20 um is 20 encoder counts, above the 1 um encoder's noise, and a tenth of the
        monitor's 0.2 mm interval (a ringing larger than that would move the open end it judges
        the next grasp by).
    end_time : float
        Time at ``max_current`` without contact that ends a closing as at its end of travel [s].
    watchdog : float
        Wall-clock time without a request during a motion or a grip that stops safe [s]; 0 (the
        default) is off: a Robotiq client may stay silent while it holds an object (a real 2F-85
        only raises the minor fault 0x09 then), so the watchdog is for a master that must poll.
    extras_period : float
        Shortest time between two contact-force solves while holding [s].
    force_resolve : float
        Change of F^ since the last solve that calls for a new one [N]: the solve costs 50 ms
        of CPU here (250 ms measured with a Modbus client polling on a loaded machine), so it
        runs when the hold starts, at once on every change of the monitor's pose or of the onset
        it reads (a confirmed full contact, a refined onset), and otherwise only when the force
        moved by the thesis's 2 % FS (at most every ``extras_period``).
    rate_hz : float
        Loop rate [Hz].
    max_current : float
        The controller's current limit [A] (GraspSettings.max_current).
    """

    scale: RobotiqScale
    open_current: float = -0.5
    release_rate: float = 1.0
    safe_rate: float = 5.0
    settle_time: float = 0.3
    rest_band: float = 20e-6
    soft_time: float = 0.15
    rest_timeout: float = 3.0
    end_time: float = 0.3
    watchdog: float = 0.0
    extras_period: float = 1.0
    force_resolve: float = 0.08
    rate_hz: float = 1000.0
    max_current: float = 1.4

    def __post_init__(self) -> None:
        owner = "EmulatorSettings"
        if not isinstance(self.scale, RobotiqScale):
            raise InputError(f"{owner}: scale must be a RobotiqScale, got {type(self.scale).__name__}")
        for name, unit in (("release_rate", "A/s"), ("safe_rate", "A/s"), ("end_time", "s"), ("rest_band", "m"), ("soft_time", "s"),
                           ("rest_timeout", "s"),
                           ("extras_period", "s"), ("force_resolve", "N"), ("rate_hz", "Hz"), ("max_current", "A")):
            object.__setattr__(self, name, require_positive(owner, name, getattr(self, name), unit))
        for name in ("settle_time", "watchdog"):
            object.__setattr__(self, name, require_number(owner, name, getattr(self, name), "s", low=0.0))
        object.__setattr__(self, "open_current", require_number(owner, "open_current", self.open_current, "A",
                                                                low=-self.max_current, high=0.0))


class RobotiqEmulator:
    """The 2F-85 register interface on a plant, a monitor and the grasp controller (module notes).

    Parameters
    ----------
    plant : Plant
        ``step(command) -> sample`` (``t`` [s], ``current`` [A], ``position`` [m]).
    monitor : Monitor
        A fresh monitor of this plant (``grasp_monitor_config``: it starts at rest).
    settings : EmulatorSettings
    clock : callable
        Wall clock for the watchdog [s] (``time.monotonic``).
    """

    def __init__(self, plant: Plant, monitor: Monitor, settings: EmulatorSettings,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not callable(getattr(plant, "step", None)):
            raise InputError(f"RobotiqEmulator: plant must have a step(command) method, got {type(plant).__name__}")
        if not isinstance(monitor, Monitor):
            raise InputError(f"RobotiqEmulator: monitor must be a Monitor, got {type(monitor).__name__}")
        if not isinstance(settings, EmulatorSettings):
            raise InputError(f"RobotiqEmulator: settings must be EmulatorSettings, got {type(settings).__name__}")
        self.plant = plant
        self.monitor = monitor
        self.settings = settings
        self.params = monitor.config.calibration.params
        self._clock = clock
        self._lock = threading.Lock()
        self.dt = 1.0 / settings.rate_hz
        self.mode = "off"
        self.command = 0.0
        self.halted = False  # the plant failed: no more steps
        self.t = math.nan
        self.x_open = math.nan
        self.samples = 0
        self._image = [0] * COMMAND_COUNT
        self._request = RobotiqRequest()
        self._applied = RobotiqRequest()
        self._pending: deque[RobotiqRequest] = deque(maxlen=PENDING_MAX)
        self._status = RobotiqStatus()
        self._sensgrip_fault = SafeStop.NONE
        self._sensor_fault = False
        self._slip = False
        self._ctl: GraspController | None = None
        self._half: MonitorEvent | None = None
        self._checked = False  # the controller's contact check passed on the monitor's present contact
        self._session = False  # the monitor is fed (module notes, "The monitor's sessions")
        self._off_reading: MonitorReading | None = None  # the reading while off, cached per sample
        self._target_x = math.nan
        self._t_mode = 0.0
        self._t_end = math.nan
        self._last_request = clock()
        self._cf: dict[str, Any] | None = None
        self._t_cf = -math.inf
        self._f_cf = math.nan  # F^ at the last contact-force solve [N]
        self._pose_cf: Pose | None = None  # the monitor's pose at the last contact-force solve
        self._onset_cf: MonitorEvent | None = None  # the onset the last solve read
        self._diameter: Any = None
        self._need = ""
        self._sample: Any = None
        self._recent: deque[float] = deque(maxlen=REST_SAMPLES)
        self._x = math.nan
        self._i = 0.0
        self.registers: list[int] = encode_status(self._status)
        self.extras: list[int] = [0] * EXTRAS_COUNT
        self._publish()

    # -- the client side (any thread) ---------------------------------------------------------------

    @property
    def command_image(self) -> list[int]:
        """The robot-output registers 1000-1007 as last written."""
        with self._lock:
            return list(self._image)

    def write(self, address: int, values: list[int]) -> None:
        """A client writes ``values`` from register ``address`` (1000 .. 1007).

        Raises
        ------
        InputError
            The write is out of range or sets reserved bits: it is not applied, the emulator
            stops safe (module notes), and the message says why.
        """
        try:
            req, image = decode_request(address, list(values), self._image)
        except InputError as exc:
            self.stop_safe(SafeStop.BAD_WRITE, f"rejected write of {list(values)} at register {address}: {exc}")
            raise
        LOG.debug("write at sample %d: %s at %d", self.samples, list(values), address)
        with self._lock:
            self._last_request = self._clock()
            self._image = image
            old = self._request
            self._request = req
            self._pending.append(req)  # in order: a reset followed at once by an activation is an edge
            st = self._status
            shown = _edge_status(st, old, req)
            # past an edge, as _apply decides at the next sample: gSTA = 3 means no edge is pending
            settled = st.sta == 3 and not req.atr and self.mode not in ("off", "activating", "releasing")
            if shown is None and settled and not req.gto:  # a stop: gGTO, the echo of rGTO, reads 0
                shown = _replace(st, gto=0)
            elif shown is None and settled and (not old.gto or (req.position, req.speed, req.force)
                                                != (old.position, old.speed, old.force)):
                shown = _replace(st, obj=Obj.MOVING, gto=1, position_request=req.position)  # clients wait while gOBJ = 0
            if shown is not None:  # acknowledged at once (module notes, "Writes"); the mode follows at the next sample
                self._status = shown
                self.registers = encode_status(shown)

    def touch(self) -> None:
        """A client read the registers (keeps the watchdog quiet)."""
        self._last_request = self._clock()

    def client_lost(self, why: str, serial: bool = False) -> None:
        """A client went away: stop safe if a motion or a grip was under way, else log it."""
        if self.mode in _BUSY and self._request.act:  # a reset already written is not yet a mode: no fault
            self.stop_safe(SafeStop.SERIAL_LOST if serial else SafeStop.CLIENT_LOST, f"{why} during {self.mode}")
        else:
            LOG.info("%s (gripper %s: nothing to stop)", why, self.mode)

    def stop_safe(self, code: int, why: str) -> None:
        """Stop safe: log ``why``, raise gFLT, ramp the current to 0 A, deactivate (module notes)."""
        with self._lock:
            flt = _SAFE_FLT[code]
            LOG.error("gripper stopped safe: %s; gFLT = 0x%02X, current ramps to 0 A; reset and reactivate "
                      "(rACT 0 -> 1) to continue", why, flt)
            self._sensgrip_fault = code
            self._enter_off(flt)
            self.registers = encode_status(self._status)
            self.extras = encode_extras(self._extras_values())

    # -- the loop side --------------------------------------------------------------------------------

    def tick(self) -> None:
        """Run one sample: read the plant, feed the monitor, apply requests, command the plant.

        Never raises: a plant error halts the plant, an error of the emulator's own logic (a bug;
        the traceback goes to the log) stops safe and the loop goes on ramping the current off.
        """
        if self.halted:
            return
        try:
            sample = self.plant.step(self.command)
        except Exception as exc:  # a plant that fails (StrokeError, a driver error) is not stepped again
            self.halted = True
            self.stop_safe(SafeStop.PLANT_ERROR, f"the plant failed at t = {self.t:.3f} s: {exc}; "
                                                 f"no more samples are run")
            return
        try:
            self._step(sample)
        except Exception:
            if self._sensgrip_fault != SafeStop.INTERNAL:  # logged once, not every sample
                LOG.exception("the emulator failed at t = %.3f s (a bug)", self.t)
                self.stop_safe(SafeStop.INTERNAL, f"an internal error at t = {self.t:.3f} s (traceback above)")
            self._ramp(0.0, self.settings.safe_rate)  # the safe state, without the estimators

    def _step(self, sample: Any) -> None:
        self._sample = sample
        self.samples += 1
        self.t, self._i = sample.t, sample.current
        # the force reference of the controller driving the command (None unless it regulates): the slip test reads it
        target = self._ctl.force_target if self._ctl is not None and self.mode in ("closing", "gripping") else None
        events = (self.monitor.update(sample.t, sample.current, sample.position, force_target=target)
                  if self._session else ())
        if not self._session:
            if self.monitor.samples:  # the ended session's monitor: a fresh one, fed from the next session
                self.monitor = Monitor(self.monitor.config)
            if math.isfinite(sample.position):
                self._x = sample.position
        for e in events:
            if e.kind != EventKind.TURN:
                LOG.debug("monitor event %s at t = %.3f s, X = %.6g m: %s", e.kind.value, e.t, e.x, e.detail)
            if e.is_fault:
                self._sensor_fault = True
                LOG.warning("monitor: %s at t = %.3f s: %s", e.kind.value, e.t, e.detail)
            elif e.kind == EventKind.HALF_CONTACT:
                self._half = e
                self._checked = False  # a new onset: not a contact until the controller's check passes
            elif replaces_onset(e, self._half):
                # the same grasp's onset located again by the breakpoint detector, or widened where it
                # found no kink: its onset and diameter replace the threshold's (as in the controller's report)
                self._half = e
                if self._diameter is not None or self.mode == "gripping":
                    self._need = "diameter"
            elif e.kind == EventKind.SLIP:
                self._slip = True
                LOG.warning("monitor: slip at t = %.3f s: %s", e.t, e.detail)
        if self._session:
            self._x = self.monitor.reading().position
        with self._lock:
            while self._pending:
                self._apply(self._pending.popleft())
            if self.mode == "off":  # the safe state needs no estimate: it cannot fail on one
                self._ramp(0.0, self.settings.safe_rate)
            else:
                self._run(sample.t, events)
            code = SafeStop.NONE
            if (self.mode in _BUSY and self.settings.watchdog > 0
                    and self._clock() - self._last_request > self.settings.watchdog):
                code, why = SafeStop.WATCHDOG, f"no request for more than {self.settings.watchdog:g} s during {self.mode}"
        if code:
            self.stop_safe(code, why)
        solved = bool(self._need)
        if solved:  # the model solves (tens of ms) run outside the lock: writes are not held up
            self._solve(self._need)
            self._need = ""
        self._publish(extras=solved)

    def _solve(self, what: str) -> None:
        m = self.monitor
        if what == "diameter":
            try:
                old, self._diameter = self._diameter, m.diameter()
                d, model = self._diameter, m.config.size_model
                # the monitor caches a grasp's diameter: an answer already warned of is not warned again
                if d is not None and d is not old and d.beyond_calibration > 0.0 and model is not None:
                    LOG.warning("the diameter at t = %.3f s: %s", self.t, extrapolation_note(model, d))
            except ObjectSizeError as exc:
                self._diameter = None
                LOG.warning("no diameter for the contact at t = %.3f s: %s", self.t, exc)
        else:
            self._cf = m.contact_forces()
            if m.config.size_model is not None and m.config.size_model.predictor == "finger_mean":
                self._solve("diameter")  # the second finger's touch, seen since the onset, read with the first

    def _enter_off(self, flt: int = Fault.NONE) -> None:
        self.mode, self._ctl = "off", None
        self._session, self._half, self._checked = False, None, False  # no grasp: the monitor's session ends
        self._status = _off_status(self._status, flt)

    def _apply(self, req: RobotiqRequest) -> None:
        """Turn a new request into a mode change (under the lock)."""
        old, st = self._applied, self._status
        self._applied = req
        edge = _edge_status(st, old, req)  # the status write() showed at once for this request
        if edge is not None and not req.act:  # reset: clears every fault (manual 4.8), the current goes off
            self._enter_off(edge.flt)
            return
        if edge is not None:  # rising edge of rACT: (re)activate
            self._sensgrip_fault = SafeStop.NONE
            self._sensor_fault = self._slip = False
            self.mode, self._ctl, self._t_mode, self._t_end = "activating", None, self.t, math.nan
            self._recent.clear()
            self._renew_monitor()  # a session from here, this sample its first
            self._status = edge
            return
        if self.mode == "off":  # a fault or a safe stop with rACT still 1: it waits for the reset
            if req.gto and not st.flt:
                self._status = _replace(st, flt=Fault.NOT_ACTIVATED)
            return
        if self.mode == "activating":
            if req.gto:
                self._status = _replace(st, gto=1)
            return
        if req.atr:
            if self.mode != "releasing":
                self.mode, self._ctl, self._t_end = "releasing", None, math.nan
                self._status = _replace(st, flt=Fault.RELEASE_IN_PROGRESS, obj=Obj.MOVING)
            return
        if self.mode == "releasing":
            return
        if not req.gto:
            self.mode = "stopped"
            self._status = _replace(st, gto=0)
            return
        if old.gto and (req.position, req.speed, req.force) == (old.position, old.speed, old.force):
            return
        self._start_motion(req)

    def _start_motion(self, req: RobotiqRequest) -> None:
        s = self.settings
        target = s.scale.position_of(req.position, self.x_open)
        x = self._x
        tol = s.scale.stroke / 255.0
        self._status = _replace(self._status, gto=1, obj=Obj.MOVING, flt=Fault.NONE, position_request=req.position)
        self._target_x, self._t_mode, self._t_end = target, self.t, math.nan
        m = self.monitor
        LOG.debug("t = %.3f s: go to rPR %d (X %.6g -> %.6g m), speed %d, force %d, in contact %s", self.t,
                  req.position, x, target, req.speed, req.force, self.monitor.in_contact)
        if target > x + tol:
            if not self.monitor.in_contact:
                self._slip = False  # a new grasp
                self._diameter = self._cf = None  # the last grasp's, not this one's
            settings = GraspSettings(force=s.scale.force_of(req.force), speed=s.scale.speed_of(req.speed),
                                     open_current=min(max(self.command, -s.max_current), s.max_current),
                                     settle_time=0.0, max_current=s.max_current, rate_hz=s.rate_hz)
            self._ctl = GraspController(m, settings, hold=True)
            if m.in_contact and self._half is not None and self._checked:
                self._ctl.resume_contact(self._half)
                self.mode = "gripping"
                self._status = _replace(self._status, obj=Obj.CONTACT_CLOSING)
            else:
                self.mode = "closing"
        elif target < x - tol:
            self.mode, self._ctl = "opening", None
        else:
            self.mode, self._ctl = "at_position", None
            self._status = _replace(self._status, obj=Obj.AT_POSITION)

    def _renew_monitor(self) -> None:
        """A fresh monitor from here, the open gripper (after the activation and after each full opening).

        The monitor judges whether a clamping branch starts from the open end by the lowest X
        since its last lift-off; an opening with no contact (a go-to that never touched) or the
        ringing after a ramp still leaves that end where it was (the printed hinges creep: +0.08 mm
        after a 3 s hold at 2.5 N on the twin).  A new session per opening keeps the open end
        where the gripper is, and each grasp's events and caches its own.
        """
        if self.monitor.samples:  # else the fresh one the last session's end left
            self.monitor = Monitor(self.monitor.config)
        smp = self._sample
        self.monitor.update(smp.t, smp.current, smp.position)  # its first sample: this one
        self._half, self._checked = None, False
        self._session = True

    def _at_rest(self) -> bool:
        """Whether the slider rested over the last :data:`REST_SAMPLES` (spread below ``rest_band``)."""
        r = self._recent
        return (len(r) == r.maxlen and all(math.isfinite(x) for x in r)
                and max(r) - min(r) <= self.settings.rest_band)

    def _ramp(self, goal: float, rate: float, soft: float = 0.0) -> bool:
        """Move the command towards ``goal`` at ``rate``; True once there.

        With ``soft`` [s] the last part is an exponential approach with that time constant (the
        rate falls to ``|goal - command| / soft``): a ramp that stops at once excites the 9.5 Hz
        stage mode (0.2 mm peak to peak after the 1 A/s activation ramp, decaying over seconds).
        """
        c = self.command
        gap = goal - c
        speed = min(rate, abs(gap) / soft) if soft > 0 else rate
        step = speed * self.dt
        if abs(gap) <= max(step, _RAMP_SNAP):
            self.command = goal
            return True
        self.command = c + math.copysign(step, gap)
        return False

    def _run(self, t: float, events: tuple[MonitorEvent, ...]) -> None:
        """The command law of the present mode (under the lock)."""
        s, st, mode = self.settings, self._status, self.mode
        if mode == "off":
            self._ramp(0.0, s.safe_rate)
        elif mode == "activating":
            self._recent.append(self._x)
            if self._ramp(s.open_current, s.release_rate, s.soft_time):
                if math.isnan(self._t_end):
                    self._t_end = t
                elif t - self._t_end >= s.settle_time and (self._at_rest() or t - self._t_end >= s.rest_timeout):
                    if not self._at_rest():
                        LOG.warning("activation: the slider did not come to rest within %g s (spread %.3g m over "
                                    "%d samples); taking its mean as the open position", s.rest_timeout,
                                    max(self._recent) - min(self._recent), len(self._recent))
                    self.x_open = float(np.median(self._recent))
                    self._renew_monitor()
                    self.mode = "stopped"
                    self._status = _replace(st, act=1, sta=3)
                    if self._applied.gto:
                        self._start_motion(self._applied)
        elif mode in ("closing", "gripping"):
            ctl = self._ctl
            self.command = ctl.next_command(t, events)
            if mode == "closing":
                if ctl.onset is not None and ctl.verified:
                    self._checked = True
                    self.mode = "gripping"
                    self._status = _replace(st, obj=Obj.CONTACT_CLOSING)
                    self._need = "diameter"
                    self._cf, self._t_cf, self._f_cf = None, -math.inf, math.nan
                    self._pose_cf = self._onset_cf = None
                elif ctl.onset is not None:
                    # the controller's contact check is pending (controller module notes): gOBJ stays 0
                    # until it passes; a retracted onset goes on closing (a false contact at speed)
                    self._t_end = math.nan
                elif self._x >= self._target_x:
                    self.mode = "at_position"
                    self._status = _replace(st, obj=Obj.AT_POSITION)
                    LOG.debug("t = %.3f s: closing reached rPR (X = %.6g m >= %.6g m)", t, self._x, self._target_x)
                elif self.command >= s.max_current:
                    if math.isnan(self._t_end):
                        self._t_end = t
                    elif t - self._t_end >= s.end_time:
                        self.mode = "at_position"
                        self._status = _replace(st, obj=Obj.AT_POSITION)
                        LOG.debug("t = %.3f s: closing ended at the current limit without contact (X = %.6g m)",
                                  t, self._x)
                else:
                    self._t_end = math.nan
            elif not self._need and ctl.phase == Phase.HOLD and (self.monitor.pose != self._pose_cf or self._onset_cf is not self._half
                                              or (t - self._t_cf >= s.extras_period
                                                  and not abs(self.monitor.force - self._f_cf) <= s.force_resolve)):
                # solved again on every change of the pose (the full contact is confirmed up to ~2 s
                # after the hold began: a solve kept from before it held the half-contact law, distal
                # 0 +- 0 under full-contact flags, user F3) and of the onset the forces read, at once;
                # else when F^ moved by force_resolve
                self._t_cf, self._f_cf = t, self.monitor.force
                self._pose_cf, self._onset_cf = self.monitor.pose, self._half
                self._need = "contact_forces"
        elif mode == "opening":
            gain = estimate_actuator_force(self.params, 1.0, self._x) - estimate_actuator_force(self.params, 0.0, self._x)
            speed = s.scale.speed_of(self._applied.speed)
            rate = speed * (self.params.k + FREE_STIFFNESS_GUESS) / gain
            done = self._ramp(s.open_current, rate, s.soft_time)
            if any(e.kind == EventKind.HALF_CONTACT for e in events):
                self.mode = "stopped_on_contact"
                self._status = _replace(st, obj=Obj.CONTACT_OPENING)
            elif self._x <= self._target_x and self._applied.position > 0:
                self.mode = "at_position"
                self._status = _replace(st, obj=Obj.AT_POSITION)
            elif done:
                if math.isnan(self._t_end):
                    self._t_end = t
                elif t - self._t_end >= s.settle_time:
                    self.mode = "at_position"
                    self._status = _replace(st, obj=Obj.AT_POSITION)
                    if not self.monitor.in_contact:
                        self._renew_monitor()
        elif mode == "releasing":
            if self._ramp(s.open_current, s.release_rate, s.soft_time):
                if math.isnan(self._t_end):
                    self._t_end = t
                elif t - self._t_end >= s.settle_time:
                    self._enter_off(Fault.RELEASE_COMPLETED)
        # at_position, stopped, stopped_on_contact: the command is held

    def _publish(self, extras: bool = False) -> None:
        """Encode the status and extras from the latest sample.

        The extras go first: a client that saw gOBJ = 2 finds the diameter solved at that contact.
        """
        s = self.settings
        with self._lock:
            st = _replace(self._status, position=s.scale.byte_of(self._x, self.x_open),
                          current=min(255, round(abs(self._i) / 0.01)))
            self._status = st
            if extras or not self.samples % 10 or self._sensgrip_fault or self.samples <= 1:
                self.extras = encode_extras(self._extras_values())  # 100 Hz: they change slowly, ~10 us
            self.registers = encode_status(st)

    def _reading(self) -> MonitorReading | None:
        """The monitor's reading during a session; while off, one from the latest sample (module notes)."""
        if self._session:
            return self.monitor.reading()
        smp = self._sample
        if smp is None:
            return None
        r = self._off_reading
        if r is None or r.index != self.samples - 1:
            x = self._x
            force = sigma = math.nan
            if math.isfinite(x) and math.isfinite(smp.current):
                est = estimate_force_with_uncertainty(self.monitor.config.calibration, (smp.current,), (x,))
                force, sigma = float(est.force[0]), float(est.sigma[0])
            r = self._off_reading = MonitorReading(
                index=self.samples - 1, t=smp.t, force=force, force_sigma=sigma, stiffness=math.nan,
                stiffness_sigma=math.nan, stiffness_x=math.nan, position=x, path=0, pose=Pose.NO_CONTACT,
                onsets=(), good=True)
        return r

    def _extras_values(self) -> dict[str, Any]:
        m = self.monitor
        r = self._reading()
        ctl = self._ctl
        # a contact the controller has not checked yet (or retracted) is not reported as one (controller
        # module notes, "Contact check"): no contact bit, pose, onset, diameter or forces
        contact = self._session and m.in_contact and self._checked
        d = self._diameter if contact else None
        # contact forces the monitor marks not valid (a lock it did not see: Monitor.contact_forces) are not
        # available, never a number a robot would read as the grip
        cf = self._cf if contact and self._cf is not None and self._cf.get("valid", True) else None
        half = self._half if contact else None
        pose = 0 if r is None or not contact else int(r.pose)
        flags = (int(contact) | (pose & 3) << 1 | int(d is not None and d.diameter is not None) << 3
                 | int(ctl is not None and not ctl.force_reached) << 4 | int(self._sensor_fault) << 5
                 | int(self._slip) << 6
                 | int(d is not None and d.diameter is not None and d.beyond_calibration > 0.0) << 7)
        return {
            "flags": flags,
            "position": None if r is None else r.position,
            "force": None if r is None else r.force,
            "force_sigma": None if r is None else r.force_sigma,
            "stiffness": None if r is None else r.stiffness,
            "stiffness_sigma": None if r is None else r.stiffness_sigma,
            "diameter": None if d is None else d.diameter,
            "diameter_sigma": None if d is None else d.uncertainty,
            "f_proximal": None if cf is None else cf["proximal"],
            "f_proximal_sigma": None if cf is None else cf["proximal_sigma"],
            "f_distal": None if cf is None else cf["distal"],
            "f_distal_sigma": None if cf is None else cf["distal_sigma"],
            "current": self._i,
            "onset": None if half is None else half.x,
            "onset_sigma": None if half is None else half.uncertainty,
            "heartbeat": self.samples,
            "force_target": None if ctl is None else ctl.settings.force,
            "sensgrip_fault": self._sensgrip_fault,
        }

    def warm_up(self) -> None:
        """Solve the gripper model once (the first solve costs ~0.4 s cold, ~12 ms warm), before serving."""
        gripper = self.monitor.config.gripper
        if gripper is not None:
            try:
                diameter_from_model(self.settings.scale.stroke / 10.0, 0.0, gripper)
            except ObjectSizeError:  # only the warm-up: whatever the answer, the model's caches are filled
                pass

    def snapshot(self) -> dict[str, Any]:
        """What a live log records per sample (SI, plain data)."""
        r = self._reading()
        x = math.nan if self._sample is None else self._sample.position  # the reading, as a rig logs it
        nan = math.nan
        return {"t_s": self.t, "i_cmd_a": self.command, "i_vcm_a": self._i, "x_act_m": x,
                "f_hat_n": nan if r is None else r.force, "f_hat_sigma_n": nan if r is None else r.force_sigma,
                "k_drive_n_per_m": nan if r is None else r.stiffness,
                "k_drive_sigma_n_per_m": nan if r is None else r.stiffness_sigma,
                "pose": 0 if r is None else int(r.pose), "mode": self.mode,
                "gobj": self._status.obj, "gflt": self._status.flt}


def _off_status(st: RobotiqStatus, flt: int) -> RobotiqStatus:
    """The status of the off state from ``st``: gACT, gGTO, gSTA, gOBJ 0, the fault ``flt``; gPR, gPO, gCU kept."""
    return RobotiqStatus(flt=flt, position_request=st.position_request, position=st.position, current=st.current)


def _edge_status(st: RobotiqStatus, old: RobotiqRequest, req: RobotiqRequest) -> RobotiqStatus | None:
    """The status an edge of rACT shows, ``req`` written over ``old`` (module notes, "Writes"); None: no edge.

    A reset (rACT = 0) is the off state with its faults cleared, 0x07 if it asks for a go-to
    (manual 4.8); a rising edge of rACT is "activation in progress" (gACT = 1, gSTA = 1, gGTO the
    echo of rGTO: the manual's Modbus example, 4.7 step 2, reads 0x11 right after the request).
    """
    if not req.act:
        return _off_status(st, Fault.NOT_ACTIVATED if req.gto else Fault.NONE)
    if not old.act:
        return RobotiqStatus(act=1, gto=req.gto, sta=1, position_request=st.position_request, position=st.position,
                             current=st.current)
    return None


def _replace(st: RobotiqStatus, **changes: int) -> RobotiqStatus:
    fields = {name: getattr(st, name) for name in RobotiqStatus.__slots__}
    fields.update(changes)
    return RobotiqStatus(**fields)
