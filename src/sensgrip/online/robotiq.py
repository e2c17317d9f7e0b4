"""The Robotiq 2F-85 register map, and sensgrip's extras beyond it: decode requests, encode status.

This module is the protocol's *data* only (no Modbus stack, no plant): what a 16-bit register
holds, how a byte maps to SI, and what is a valid request.  :mod:`sensgrip.online.emulator`
drives the twin from it and :mod:`sensgrip.online.modbus` puts it on a Modbus server.

The standard map (Robotiq 2F-85 & 2F-140 Instruction Manual, section 4.2 "Gripper Register
Mapping", Table 4-1, and its Modbus RTU examples, section 4.7; the same layout as the public
client ``pyrobotiqgripper`` 3.3, ``gripper.py`` ``_writeAPSF`` / ``_saveStatus``).  Registers
are big-endian 16-bit words; byte 0 of the manual is the *high* byte of the first register.

Robot output (the client writes; function 16, or 23 with a read), from 0x03E8 = 1000:

======== ============================ ===================================================
register high byte                    low byte
======== ============================ ===================================================
1000     ACTION REQUEST: rACT bit 0,  reserved (0)
         rGTO bit 3, rATR bit 4,
         rARD bit 5, others reserved
1001     reserved (0)                 rPR position request (0 open .. 255 closed)
1002     rSP speed (0 .. 255)         rFR force (0 .. 255)
1003-07  reserved (0)                 reserved (0)
======== ============================ ===================================================

Robot input (the client reads; function 4, or 3 / 23), from 0x07D0 = 2000:

======== ============================ ===================================================
2000     GRIPPER STATUS: gACT bit 0,  reserved (0)
         gGTO bit 3, gSTA bits 4-5,
         gOBJ bits 6-7
2001     FAULT STATUS: gFLT bits 0-3, gPR echo of rPR
         kFLT bits 4-7
2002     gPO position (0 .. 255)      gCU finger current, 10 mA per count
2003-07  reserved (0)                 reserved (0)
======== ============================ ===================================================

gOBJ (valid while gGTO = 1): 0 fingers in motion, 1 stopped by a contact while opening, 2 stopped
by a contact while closing, 3 at the requested position (no object).  gSTA: 0 reset, 1
activation in progress, 3 activation completed.  gFLT: the manual's codes (:data:`FAULT_TEXT`).

sensgrip's extras (:data:`EXTRAS`, read-only, from :data:`EXTRAS_BASE` = 2100): what the
monitor estimates, as signed 16-bit integers in fixed units (a missing value, e.g. the
diameter before a contact, reads :data:`MISSING` = -32768); the table with units is in
docs/robot-interface.md.

Scaling (the emulator's, :class:`RobotiqScale`): a byte ``b`` of position is the slider at
``x_open + b / 255 * stroke``; speed ``b`` is a slider speed ``v_min + b / 255 * (v_max - v_min)``;
force ``b`` is a target actuator force ``f_min + b / 255 * (f_max - f_min)``.  Values read back are
rounded to the nearest count and saturate at the byte's ends (a register is a byte: the
extras carry the SI value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sensgrip.errors import InputError
from sensgrip.validation import require_integer, require_number, require_positive

__all__ = [
    "COMMAND_BASE",
    "COMMAND_COUNT",
    "EXTRAS",
    "EXTRAS_BASE",
    "FAULT_TEXT",
    "MISSING",
    "STATUS_BASE",
    "STATUS_COUNT",
    "Fault",
    "Obj",
    "RobotiqRequest",
    "RobotiqScale",
    "RobotiqStatus",
    "decode_request",
    "encode_extras",
    "encode_request",
    "encode_status",
    "to_int16",
]

#: first robot-output register (manual 4.7: 0x03E8) [-]
COMMAND_BASE = 1000
#: robot-output registers (Table 4-1: bytes 0-15) [-]
COMMAND_COUNT = 8
#: first robot-input register (manual 4.7: 0x07D0) [-]
STATUS_BASE = 2000
#: robot-input registers (Table 4-1: bytes 0-15) [-]
STATUS_COUNT = 8
#: first register of sensgrip's extras (a free block past the standard map) [-]
EXTRAS_BASE = 2100
#: a value the monitor does not have (int16 minimum) [-]
MISSING = -32768

#: bits of the ACTION REQUEST byte (register 1000, high byte) (Table 4-2)
_RACT, _RGTO, _RATR, _RARD = 0x01, 0x08, 0x10, 0x20
_ACTION_BITS = _RACT | _RGTO | _RATR | _RARD

#: gFLT codes and their meaning (manual 4.8, "Fault status"; pyrobotiqgripper constants.REGISTER_DIC)
FAULT_TEXT: dict[int, str] = {
    0x00: "no fault",
    0x05: "action delayed: the activation must be completed prior to the action",
    0x07: "the activation bit must be set prior to the action",
    0x08: "maximum operating temperature exceeded",
    0x09: "no communication during at least 1 second",
    0x0A: "under minimum operating voltage",
    0x0B: "automatic release in progress",
    0x0C: "internal fault",
    0x0D: "activation fault",
    0x0E: "overcurrent triggered",
    0x0F: "automatic release completed",
}


class Obj:
    """gOBJ values (Table 4-4)."""

    MOVING = 0
    CONTACT_OPENING = 1
    CONTACT_CLOSING = 2
    AT_POSITION = 3


class Fault:
    """gFLT values the emulator raises (:data:`FAULT_TEXT`)."""

    NONE = 0x00
    ACTION_DELAYED = 0x05
    NOT_ACTIVATED = 0x07
    NO_COMMUNICATION = 0x09
    RELEASE_IN_PROGRESS = 0x0B
    INTERNAL = 0x0C
    RELEASE_COMPLETED = 0x0F


@dataclass(frozen=True, slots=True)
class RobotiqRequest:
    """One robot-output image (registers 1000-1002), decoded.

    Parameters
    ----------
    act, gto, atr, ard : int
        rACT activate, rGTO go to, rATR automatic release, rARD release direction (0 or 1).
    position, speed, force : int
        rPR, rSP, rFR (0 .. 255).
    """

    act: int = 0
    gto: int = 0
    atr: int = 0
    ard: int = 0
    position: int = 0
    speed: int = 0
    force: int = 0

    def __post_init__(self) -> None:
        for name in ("act", "gto", "atr", "ard"):
            require_integer("RobotiqRequest", name, getattr(self, name), low=0, high=1)
        for name in ("position", "speed", "force"):
            require_integer("RobotiqRequest", name, getattr(self, name), low=0, high=255)


@dataclass(frozen=True, slots=True)
class RobotiqStatus:
    """One robot-input image (registers 2000-2002) before encoding.

    Parameters
    ----------
    act, gto : int
        gACT, gGTO (0 or 1).
    sta : int
        gSTA (0, 1, 3).
    obj : int
        gOBJ (:class:`Obj`).
    flt : int
        gFLT (:data:`FAULT_TEXT`).
    position_request : int
        gPR, echo of rPR.
    position : int
        gPO (0 .. 255).
    current : int
        gCU, |coil current| in 10 mA counts (0 .. 255).
    """

    act: int = 0
    gto: int = 0
    sta: int = 0
    obj: int = 0
    flt: int = 0
    position_request: int = 0
    position: int = 0
    current: int = 0


def _word(owner: str, index: int, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFFFF:
        raise InputError(f"{owner}: register {COMMAND_BASE + index} must be a 16-bit word (0 .. 65535), got {value!r}")
    return value


def decode_request(address: int, values: list[int], current: list[int]) -> tuple[RobotiqRequest, list[int]]:
    """The request after writing ``values`` at ``address`` over the robot-output image ``current``.

    Parameters
    ----------
    address : int
        First register written (1000 .. 1007).
    values : list of int
        The words written.
    current : list of int
        The robot-output image before the write (:data:`COMMAND_COUNT` words).

    Returns
    -------
    RobotiqRequest, list of int
        The decoded request and the new image.

    Raises
    ------
    InputError
        A register outside 1000 .. 1007, a word beyond 16 bits, or a reserved bit set; the
        message names the register, the value and what is allowed.  Nothing is applied then.
    """
    owner = "robotiq request"
    if not values:
        raise InputError(f"{owner}: a write needs at least one register, got none")
    first, last = address, address + len(values) - 1
    if first < COMMAND_BASE or last >= COMMAND_BASE + COMMAND_COUNT:
        raise InputError(f"{owner}: registers {first}..{last} are outside the robot output registers "
                         f"{COMMAND_BASE}..{COMMAND_BASE + COMMAND_COUNT - 1}")
    image = list(current)
    for j, v in enumerate(values):
        image[address - COMMAND_BASE + j] = _word(owner, address - COMMAND_BASE + j, v)
    action, reserved0 = image[0] >> 8, image[0] & 0xFF
    if action & ~_ACTION_BITS or reserved0:
        raise InputError(f"{owner}: register 1000 = 0x{image[0]:04X} sets reserved bits (allowed: rACT 0x0100, "
                         f"rGTO 0x0800, rATR 0x1000, rARD 0x2000)")
    if image[1] >> 8:
        raise InputError(f"{owner}: register 1001 = 0x{image[1]:04X}: its high byte is reserved and must be 0 "
                         f"(the position request rPR is the low byte, 0 .. 255)")
    for j in range(3, COMMAND_COUNT):
        if image[j]:
            raise InputError(f"{owner}: register {COMMAND_BASE + j} = 0x{image[j]:04X} is reserved and must be 0")
    req = RobotiqRequest(act=int(bool(action & _RACT)), gto=int(bool(action & _RGTO)), atr=int(bool(action & _RATR)),
                         ard=int(bool(action & _RARD)), position=image[1] & 0xFF, speed=image[2] >> 8,
                         force=image[2] & 0xFF)
    return req, image


def encode_request(req: RobotiqRequest) -> list[int]:
    """The three words 1000-1002 of ``req`` (what a client writes)."""
    action = (_RACT * req.act) | (_RGTO * req.gto) | (_RATR * req.atr) | (_RARD * req.ard)
    return [action << 8, req.position, (req.speed << 8) | req.force]


def encode_status(st: RobotiqStatus) -> list[int]:
    """The :data:`STATUS_COUNT` words 2000-2007 of ``st``."""
    status = (st.act & 1) | ((st.gto & 1) << 3) | ((st.sta & 3) << 4) | ((st.obj & 3) << 6)
    return [status << 8, ((st.flt & 0x0F) << 8) | (st.position_request & 0xFF),
            ((st.position & 0xFF) << 8) | (st.current & 0xFF)] + [0] * (STATUS_COUNT - 3)


def to_int16(value: float | None, scale: float) -> int:
    """``value / scale`` rounded to a signed 16-bit word (two's complement), :data:`MISSING` for None/NaN.

    A value beyond the int16 range is also :data:`MISSING` (never wrapped or clamped).
    """
    if value is None or not math.isfinite(value):
        n = MISSING
    else:
        n = round(value / scale)
        if not -32767 <= n <= 32767:
            n = MISSING
    return n & 0xFFFF


#: sensgrip's extras: (register offset from EXTRAS_BASE, name, unit of one count, meaning)
EXTRAS: tuple[tuple[int, str, str, str], ...] = (
    (0, "flags", "-", "bit 0 in contact, bits 1-2 pose (0 none, 1 half, 2 full contact), bit 3 diameter valid, "
                      "bit 4 force target out of reach, bit 5 a sensor fault since activation, "
                      "bit 6 a slip during the present grasp, bit 7 the diameter read by a size model beyond its "
                      "calibration disks"),
    (1, "position_um", "1 um", "slider position X (encoder)"),
    (2, "force_mn", "1 mN", "actuator force F^ on the gripper (eq 19)"),
    (3, "force_sigma_mn", "1 mN", "1-sigma of F^"),
    (4, "stiffness_10n_per_m", "10 N/m", "drive stiffness over the interval (eq 21)"),
    (5, "stiffness_sigma_10n_per_m", "10 N/m", "1-sigma of the drive stiffness"),
    (6, "diameter_10um", "10 um", "object diameter from the half-contact onset"),
    (7, "diameter_sigma_um", "1 um", "1-sigma of the diameter"),
    (8, "f_proximal_mn", "1 mN", "proximal contact force, one finger"),
    (9, "f_proximal_sigma_mn", "1 mN", "1-sigma of the proximal contact force"),
    (10, "f_distal_mn", "1 mN", "distal contact force, one finger"),
    (11, "f_distal_sigma_mn", "1 mN", "1-sigma of the distal contact force"),
    (12, "current_ma", "1 mA", "coil current reading (signed)"),
    (13, "onset_um", "1 um", "slider position of the half-contact onset"),
    (14, "onset_sigma_um", "1 um", "1-sigma of the onset position"),
    (15, "heartbeat", "1 sample", "samples run, modulo 65536 (the loop is alive when it changes)"),
    (16, "force_target_mn", "1 mN", "force target of the current motion (from rFR)"),
    (17, "sensgrip_fault", "-", "why the emulator stopped safe (0 none, 1 bad write, 2 client lost, "
                                "3 communication timeout, 4 serial device lost, 5 plant error, "
                                "6 internal error, 7 control loop starved)"),
)
#: registers in the extras block [-]
EXTRAS_COUNT = len(EXTRAS)


def encode_extras(values: dict[str, float | None]) -> list[int]:
    """The extras block from SI values keyed like :data:`EXTRAS` without the unit suffix.

    Keys: ``flags`` (int), ``position`` [m], ``force``, ``force_sigma`` [N], ``stiffness``,
    ``stiffness_sigma`` [N/m], ``diameter``, ``diameter_sigma`` [m], ``f_proximal``,
    ``f_proximal_sigma``, ``f_distal``, ``f_distal_sigma`` [N], ``current`` [A], ``onset``,
    ``onset_sigma`` [m], ``heartbeat`` (int), ``force_target`` [N], ``sensgrip_fault`` (int).
    """
    g = values.get
    return [
        int(g("flags") or 0) & 0xFFFF,
        to_int16(g("position"), 1e-6),
        to_int16(g("force"), 1e-3),
        to_int16(g("force_sigma"), 1e-3),
        to_int16(g("stiffness"), 10.0),
        to_int16(g("stiffness_sigma"), 10.0),
        to_int16(g("diameter"), 1e-5),
        to_int16(g("diameter_sigma"), 1e-6),
        to_int16(g("f_proximal"), 1e-3),
        to_int16(g("f_proximal_sigma"), 1e-3),
        to_int16(g("f_distal"), 1e-3),
        to_int16(g("f_distal_sigma"), 1e-3),
        to_int16(g("current"), 1e-3),
        to_int16(g("onset"), 1e-6),
        to_int16(g("onset_sigma"), 1e-6),
        int(g("heartbeat") or 0) & 0xFFFF,
        to_int16(g("force_target"), 1e-3),
        int(g("sensgrip_fault") or 0) & 0xFFFF,
    ]


def from_int16(word: int, scale: float) -> float | None:
    """Inverse of :func:`to_int16`: the SI value of a word, None for :data:`MISSING`."""
    n = word - 0x10000 if word & 0x8000 else word
    return None if n == MISSING else n * scale


@dataclass(frozen=True, slots=True)
class RobotiqScale:
    """How the bytes of the map turn into SI on this gripper (module notes).

    Parameters
    ----------
    stroke : float
        Slider travel from position 0 (open) to 255 [m]: the design's slider stroke.
    v_min, v_max : float
        Slider speed at rSP = 0 and 255 [m/s].
    f_min, f_max : float
        Target actuator force at rFR = 0 and 255 [N].
    """

    stroke: float
    v_min: float = 0.5e-3
    v_max: float = 5.0e-3
    f_min: float = 0.25
    f_max: float = 3.0

    def __post_init__(self) -> None:
        owner = "RobotiqScale"
        for name, unit in (("stroke", "m"), ("v_min", "m/s"), ("v_max", "m/s"), ("f_min", "N"), ("f_max", "N")):
            object.__setattr__(self, name, require_positive(owner, name, getattr(self, name), unit))
        require_number(owner, "v_max", self.v_max, "m/s", low=self.v_min, why="v_max >= v_min")
        require_number(owner, "f_max", self.f_max, "N", low=self.f_min, why="f_max >= f_min")

    def position_of(self, byte: int, x_open: float) -> float:
        """Slider position of position byte ``byte`` [m]."""
        return x_open + byte / 255.0 * self.stroke

    def byte_of(self, x: float, x_open: float) -> int:
        """Position byte of slider position ``x`` [m] (nearest count, saturating at 0 and 255)."""
        if not math.isfinite(x) or not math.isfinite(x_open):
            return 0
        return min(255, max(0, round((x - x_open) / self.stroke * 255.0)))

    def speed_of(self, byte: int) -> float:
        """Slider speed of speed byte ``byte`` [m/s]."""
        return self.v_min + byte / 255.0 * (self.v_max - self.v_min)

    def force_of(self, byte: int) -> float:
        """Target actuator force of force byte ``byte`` [N]."""
        return self.f_min + byte / 255.0 * (self.f_max - self.f_min)
