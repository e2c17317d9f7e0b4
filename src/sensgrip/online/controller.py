"""A grasp controller on the streaming monitor: close at a set speed, hold a force, release, report.

The loop runs at the sample rate.  Each sample the plant is read, the reading goes to the
:class:`~sensgrip.online.monitor.Monitor`, and the controller computes the next current
command from what the monitor knows (never from a plant's truth):

1. **settle**: hold ``open_current`` for ``settle_time`` (the stage rests open);
2. **close**: a current ramp that moves the slider at ``speed``.  The slider follows the current
   quasi-statically, ``dX = dF / (K + k_drive)``, so the ramp rate is
   ``speed (K + k_free) / (dF^/dI)`` with the guide stiffness K of the calibration, the free
   gripper's drive stiffness :data:`FREE_STIFFNESS_GUESS` and ``dF^/dI`` of the force model at
   the current X (eq 19 evaluated at I = 1 and I = 0: no formula is written here); a position
   error against the ramp's reference ``X_0 + speed t`` is corrected over ``position_time``, the
   correction bounded by the feed-forward rate (a fast integral action on position rings the
   lightly damped 9.5 Hz stage mode: phase -180 deg at the resonance, measured unstable with a
   0.1 s time constant);
3. **regulate**: from the monitor's confirmed half-contact onset, a force reference ramps from F^
   at that moment to the target at ``force_rate`` or slower (the slider may move at most at
   ``contact_speed`` under the ramp, judged by the monitor's drive stiffness) and the command is the eq 19 inverse at the
   latest X, ``I = (F_ref - F^(0, X)) / (dF^/dI)(X)``.  The X a stiffer grasp settles at moves
   F^(0, X) (the guide), which makes this a fixed-point iteration with gain
   ``K / (K + k_contact) < 1``: it converges without an integrator.  The ramp and an active
   damping term (``damping`` times the filtered slider speed, zero at rest, so the held force
   is unchanged) keep the 9.5 Hz stage mode (3 % damping, the contact undamped) from ringing;
4. **hold** the target for ``hold_time``, then **release**: ramp the current down to
   ``open_current`` at ``release_rate`` until the monitor reports lift-off and the ramp ends.

**Contact check.**  The monitor confirms a half contact when its trailing drive stiffness (the
quasi-static F^ over 0.2 mm of travel) holds above the contact level for 50 um
(:data:`sensgrip.estimation.pose.CONTACT_HOLD`).  Closing fast, that F^ also holds the stage's
inertial force ``m x''`` and the current reading's gain pattern: at 4-10 mm/s the 0.2 mm interval
lasts 20-50 ms, half a period of the stage's ringing, and on the twin's empty nylon gripper
(70-80 mm disks, never touched) the stiffness read swung between ~0 and ~680 N/m about the true
~205 N/m (``m x''`` up to +-0.04 N with the 0.17 kg moving mass; an F^ error of +-0.06 N that
varies over 1-2 mm of travel), so nearly every grasp at >= 4 mm/s "found" an 84 mm object mid-air
(user report F1; ``benchmarks/false_contact.py``).  So a confirmed onset is checked by the
controller before it is believed: the regulation moves the slider slowly (``contact_speed``), and
a contact's drive stiffness stays at or above the touch stiffness (at least 1.21 x the level on
the nylon design's graspable disks, ``sensgrip.estimation.levels``) while the free gripper's is
~0.5 x the level.  After ``verify_skip`` of travel past the confirming sample, the secant
``(F^_b - F^_a) / (X_b - X_a)`` over each of the :data:`VERIFY_WINDOWS` windows of the next
``verify_travel`` must reach :data:`VERIFY_FRACTION` of the monitor's half-contact level; below it the onset is **retracted**
(``GraspReport.retracted``, a note) and the grasp approaches again: the gripper opens to its
rest (**reopen**: the current ramps to ``open_current`` at the closing law's rate reversed; the
monitor sees the retracted contact's lift-off), settles, and closes again at no more than
:data:`RECLOSE_SPEED`, where the monitor's interval spans a whole period of the stage's ringing.
From the open rest the new clamping branch is searched as the first was, with the whole free
approach the breakpoint refinement needs (a reopening of only ``open_skip`` plus an interval
before the retracted onset left the refinement no free approach to fit: the threshold's onset of
the lagging finger stayed, 0.7 mm late, 84.2 mm read on an 85.9 mm disk).  An object the false onset
came before is then found as any other (on the twin: 86 mm at 10 mm/s, seeds 17-19); an empty
gripper ends at the current limit.  An onset retracted *at* the current limit (the check judged
there, :data:`VERIFY_LIMIT_TIME`) is not approached again: the limit's X is set by the current and
the guide, so a new close ends at the same limit; the grasp goes on closing against it without an
onset and the stall release ends it (``current_limit``, no object).  Reopening there restarted the
close on every false onset at the limit and the stall release never ran: a 70 mm disk with another
rig's calibration timed out in "reopen" after two such retractions.  A regulation that reaches
its target first (a contact stiff enough to hold the force within that travel) is believed; so is
one that has the slider opening by ``verify_skip + verify_travel`` from the confirmation, which is
a lift-off, not an object held, and is retracted too.  The monitor itself still counts the retracted onset as its
grasp's (it ends at the lift-off of the release).

The command is clipped to ``+-max_current`` (below the amplifier's 1.45 A limit, where the force
model stops holding); a target the clipped current cannot reach is reported, not hidden.

:func:`run_grasp` runs the loop on any plant with ``step(command) -> sample`` (``sample.t``,
``sample.current``, ``sample.position``), e.g. :class:`sensgrip.twin.stepper.StepTwin`, and
returns a :class:`GraspReport`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, Protocol

from sensgrip.errors import InputError, ObjectSizeError
from sensgrip.estimation.force import ForceCalibration, estimate_actuator_force
from sensgrip.estimation.size import DiameterEstimate, extrapolation_note
from sensgrip.mechanics import GripperModel
from sensgrip.online.events import EventKind, MonitorEvent, replaces_onset
from sensgrip.estimation.levels import design_contact_levels
from sensgrip.online.monitor import Monitor, MonitorConfig
from sensgrip.units import MM
from sensgrip.validation import require_number, require_positive

__all__ = ["END_OF_TRAVEL", "OPEN_SKIP", "RECLOSE_SPEED", "STOP_REASONS", "VERIFY_FRACTION", "VERIFY_LIMIT_TIME", "VERIFY_WINDOWS", "Retraction", "GraspController", "GraspReport", "GraspSettings", "Phase", "Plant", "grasp_monitor_config",
           "run_grasp"]

#: travel from the open rest left out of the onset search [m] (MonitorConfig.open_skip: the free
#: gripper stiffens above the contact level near the open end; no graspable disk touches within it)
OPEN_SKIP = 1.0e-3
#: drive stiffness assumed for the free gripper before the monitor has one [N/m]: the twin's free
#: nylon gripper (~0.2 kN/m, sensgrip.estimation.pose module notes)
FREE_STIFFNESS_GUESS = 200.0
#: fraction of the monitor's half-contact level the secant stiffness after a confirmed onset must
#: reach (module notes, "Contact check") [-]: 300 N/m on the nylon design, between its free gripper
#: (169-196 N/m, ratio 1.5) and its smallest touch stiffness (484 N/m, ratio 1.6); the design
#: levels scale with the free stiffness, so the steel preset's (985 N/m) keeps the same margins
VERIFY_FRACTION = 0.75
#: windows the check's travel is split into, each of which must show the stiffness [-]: a false
#: onset 0.5-0.6 mm before a real touch (86 mm disk at 10 mm/s on the twin, seeds 0 and 8) passed a
#: single 0.4 mm secant that ended in the real contact (+1 mm of diameter, 6 sigma); two 0.2 mm
#: windows (the monitor's interval) catch the free first one
VERIFY_WINDOWS = 2
#: time the command may stand at the current limit while the contact check is pending before the
#: check decides on the travel made [s]: the emulator's end of travel (EmulatorSettings.end_time),
#: long enough for the stage to stop against the limit
VERIFY_LIMIT_TIME = 0.3
#: largest closing speed after a retraction [m/s]: 2 mm/s, the default closing speed, at which the
#: monitor's 0.2 mm interval lasts 0.1 s, a whole period of the stage's 9.5 Hz mode (no false
#: contact on 20 twin seeds of the empty nylon gripper, benchmarks/false_contact.py)
RECLOSE_SPEED = 2.0e-3
#: how a grasp run ends (GraspReport.stop_reason)
STOP_REASONS = ("done", "current_limit", "end_of_travel", "timeout")
#: a slider within this of the design's stroke is at the end of travel [m]: 50 um, the branch
#: hysteresis (sensgrip.estimation.pose.BRANCH_HYSTERESIS), above the encoder's periodic error
END_OF_TRAVEL = 50.0e-6


class Plant(Protocol):
    """What the controller drives: one command in, one sample of readings out."""

    def step(self, command: float) -> Any:
        """Hold ``command`` [A] over the next sample; return the readings (t [s], current [A], position [m])."""
        ...


class Phase(enum.StrEnum):
    """Phases of a grasp (module notes)."""

    SETTLE = "settle"
    CLOSE = "close"
    REGULATE = "regulate"
    REOPEN = "reopen"
    HOLD = "hold"
    RELEASE = "release"
    DONE = "done"


@dataclass(frozen=True, slots=True)
class Retraction:
    """A confirmed onset the contact check did not believe (module notes, "Contact check").

    Parameters
    ----------
    onset : MonitorEvent
        The monitor's half-contact (or refined) event that was retracted.
    t : float
        Time of the retraction [s].
    stiffness : float
        The secant drive stiffness over the check's travel [N/m] (NaN when the slider opened).
    level : float
        What it had to reach [N/m].
    why : str
        In words.
    """

    onset: MonitorEvent
    t: float
    stiffness: float
    level: float
    why: str


@dataclass(frozen=True, slots=True)
class GraspSettings:
    """What to grasp with (Robotiq-like: speed and force requests).

    Parameters
    ----------
    force : float
        Target actuator force F^ on the gripper [N].
    speed : float
        Closing speed [m/s].
    open_current : float
        Current that holds the gripper open, and where release ends [A].
    settle_time : float
        Rest at ``open_current`` before closing [s].
    force_rate : float
        Largest slope of the force reference after contact [N/s].
    contact_speed : float
        Largest slider speed the force ramp may cause after contact [m/s]: the ramp's slope is
        also limited to ``contact_speed (K + k_drive)`` with the monitor's drive stiffness, so the
        slider reaches a lock (the distal touch, ~10 kN/m) slowly; the impact force of a mass
        m arriving at speed v on a stiffness k is ``v sqrt(k m)``, 0.04 N at 1 mm/s.
    hold_time : float
        Time at the target before release [s].
    release_rate : float
        Slope of the release current ramp [A/s].
    position_time : float
        Time constant of the closing position correction [s].
    accel_time : float
        Time over which the closing speed rises from zero [s].
    damping : float
        Active damping of the stage [N s/m]: the command subtracts ``damping v / (dF^/dI)``,
        with v the slider speed (relative to the closing speed while closing).  The stage's own
        damping ratio is 3 % and the contact has none (twin module notes), so without it a force
        step rings for a second; 16 N s/m is a damping ratio of about 0.5 with the 0.17 kg
        moving mass against 0.6 kN/m guide + ~1 kN/m half-contact stiffness.
    velocity_time : float
        Time constant of the first-order filter on the slider speed [s].  Short, because against
        a lock (~25 kN/m) the stage rings at ~60 Hz, where a 10 ms filter plus the one-sample
        loop delay lags by more than 90 deg and the damping term sustained the ringing (94 mm
        disk, seed 0, +-0.09 N of true force at a steady F^); 2 ms keeps the lag near 70 deg, and
        the 1 um encoder's ~0.5 mm/s of filtered speed noise costs 8 mN of command.
    max_current : float
        Largest |command| [A], below the amplifier's limit.
    timeout : float
        Longest grasp [s]; the run ends in DONE, reported as timed out.
    stall_time : float
        Time the command may stand at ``max_current`` while closing or regulating before the
        grasp gives up and releases, reported as ``current_limit`` [s]: the slider has then
        stopped where the limit holds it (the stage settles in well under 1 s, its 9.5 Hz mode
        3 % damped, plus the ``damping`` term), and more time at the limit changes nothing but
        the coil's heat.  Before it, a stalled grasp waited for the 20 s timeout.
    verify_skip, verify_travel : float
        The contact check after a confirmed onset (module notes, "Contact check") [m]: the slider's
        travel from the confirmation that is left out (the deceleration from the closing speed, whose
        inertial force ``m x''`` the quasi-static F^ holds), and the travel after it over which the
        secant stiffness ``dF^ / dX`` must reach :data:`VERIFY_FRACTION` of the contact level.
        0.2 mm is the monitor's interval; 0.4 mm is two of them, over which the free gripper's
        F^ rises by only ~0.08 N (nylon, ~200 N/m) against >= 0.19 N in a contact (>= 484 N/m).
    rate_hz : float
        Loop rate [Hz].
    """

    force: float
    speed: float = 2.0e-3
    open_current: float = -0.5
    settle_time: float = 0.3
    force_rate: float = 10.0
    contact_speed: float = 1.0e-3
    hold_time: float = 1.0
    release_rate: float = 1.0
    position_time: float = 2.0
    accel_time: float = 0.5
    damping: float = 16.0
    velocity_time: float = 0.002
    max_current: float = 1.4
    timeout: float = 20.0
    stall_time: float = 2.0
    verify_skip: float = 0.2e-3
    verify_travel: float = 0.4e-3
    rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        owner = "GraspSettings"
        for name, unit in (("force", "N"), ("speed", "m/s"), ("force_rate", "N/s"), ("contact_speed", "m/s"),
                           ("hold_time", "s"),
                           ("release_rate", "A/s"), ("position_time", "s"), ("damping", "N s/m"),
                           ("velocity_time", "s"), ("max_current", "A"),
                           ("timeout", "s"), ("stall_time", "s"), ("verify_skip", "m"), ("verify_travel", "m"),
                           ("rate_hz", "Hz")):
            object.__setattr__(self, name, require_positive(owner, name, getattr(self, name), unit))
        for name in ("settle_time", "accel_time"):
            object.__setattr__(self, name, require_number(owner, name, getattr(self, name), "s", low=0.0))
        object.__setattr__(self, "open_current", require_number(owner, "open_current", self.open_current, "A",
                                                                low=-self.max_current, high=self.max_current))


@dataclass(frozen=True, slots=True)
class GraspReport:
    """What a grasp found (uncertainties 1-sigma).

    Parameters
    ----------
    detected : bool
        Whether a contact was confirmed.
    diameter, diameter_sigma : float or None
        Object diameter [m].
    pose : str
        Pose at the end of the hold (``no_contact``, ``half_contact``, ``full_contact``).
    force_target : float
        Requested F^ [N].
    force, force_sigma : float or None
        F^ at the end of the hold and its 1-sigma [N].
    force_reached : bool
        Whether the command could reach the target within ``max_current``.
    contact_forces : dict or None
        The leading finger's proximal / distal contact forces at the end of the hold, with 1-sigma [N],
        what they assume (``model``) and whether to use them (``valid``, ``why``), the finger lag and
        hinge factor used (:meth:`~sensgrip.online.monitor.Monitor.contact_forces`).
    onset_t, confirm_t : float or None
        Time of the half-contact onset, and of its confirmation (the detection latency is the
        difference) [s].
    onset_x, onset_sigma : float or None
        Slider position of the onset and its 1-sigma [m].
    full_contact_t : float or None
        Time of the full-contact onset [s].
    target_t : float or None
        Time the force reference reached the target [s].
    lift_off_t : float or None
        Time of the lift-off [s].
    timed_out : bool
    samples : int
        Samples the loop ran.
    faults : tuple of MonitorEvent
        Fault events of the run.
    notes : tuple of str
        Why a figure is missing, and why a run that timed out stopped where it did, in words.
    stop_reason : str
        How the run ended (:data:`STOP_REASONS`): ``done`` (released), ``current_limit`` (released
        after ``stall_time`` at ``max_current``, or timed out there, or timed out later in a grasp that had
        stood at the limit with no object confirmed), ``end_of_travel`` (timed out with the
        slider at the end of the design's stroke), ``timeout`` (timed out otherwise).
    current_limit_t, current_limit_x : float or None
        Start of the last stretch of the run with the command at ``+max_current`` that lasted to
        the end (or, ending ``current_limit`` off the limit, where the grasp stood at the limit with no
        object confirmed): time [s] and slider position [m]; None when the run did not end at the limit.
    last_force, last_force_sigma : float or None
        The monitor's F^ at the end of the run and its 1-sigma [N] (None before a good sample):
        what was estimated last when the grasp never reached its hold.
    last_position : float or None
        The latest good slider reading at the end of the run [m].
    contact_level : float or None
        The monitor's half-contact stiffness level [N/m] (``MonitorConfig.levels``: the design's).
    retracted : tuple of Retraction
        Onsets the monitor confirmed and the contact check did not believe (module notes).
    slips : tuple of MonitorEvent
        The monitor's SLIP events of the run (the object slid or gave way while the command held:
        :mod:`sensgrip.online.monitor` module notes, "Slip").  A slip does not end the grasp: the
        controller holds its target and releases as planned, so ``stop_reason`` does not change.
    """

    detected: bool
    diameter: float | None
    diameter_sigma: float | None
    pose: str
    force_target: float
    force: float | None
    force_sigma: float | None
    force_reached: bool
    contact_forces: dict[str, Any] | None
    onset_t: float | None
    confirm_t: float | None
    onset_x: float | None
    onset_sigma: float | None
    full_contact_t: float | None
    target_t: float | None
    lift_off_t: float | None
    timed_out: bool
    samples: int
    faults: tuple[MonitorEvent, ...] = field(default=())
    notes: tuple[str, ...] = field(default=())
    stop_reason: str = "done"
    current_limit_t: float | None = None
    current_limit_x: float | None = None
    last_force: float | None = None
    last_force_sigma: float | None = None
    last_position: float | None = None
    contact_level: float | None = None
    retracted: tuple[Retraction, ...] = field(default=())
    slips: tuple[MonitorEvent, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.stop_reason not in STOP_REASONS:
            raise InputError(f"GraspReport: stop_reason must be one of {STOP_REASONS}, got {self.stop_reason!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data, SI units in the key suffixes."""
        return {
            "detected": self.detected,
            "diameter_m": self.diameter,
            "diameter_sigma_m": self.diameter_sigma,
            "pose": self.pose,
            "force_target_n": self.force_target,
            "force_n": self.force,
            "force_sigma_n": self.force_sigma,
            "force_reached": self.force_reached,
            "contact_forces_n": self.contact_forces,
            "onset_t_s": self.onset_t,
            "confirm_t_s": self.confirm_t,
            "onset_x_m": self.onset_x,
            "onset_sigma_m": self.onset_sigma,
            "full_contact_t_s": self.full_contact_t,
            "target_t_s": self.target_t,
            "lift_off_t_s": self.lift_off_t,
            "timed_out": self.timed_out,
            "samples": self.samples,
            "faults": [{"kind": e.kind.value, "t_s": e.t, "detail": e.detail} for e in self.faults],
            "notes": list(self.notes),
            "stop_reason": self.stop_reason,
            "current_limit_t_s": self.current_limit_t,
            "current_limit_x_m": self.current_limit_x,
            "last_force_n": self.last_force,
            "last_force_sigma_n": self.last_force_sigma,
            "last_position_m": self.last_position,
            "contact_level_n_per_m": self.contact_level,
            "retracted": [{"onset_t_s": r.onset.t, "onset_x_m": r.onset.x, "t_s": r.t,
                           "stiffness_n_per_m": None if math.isnan(r.stiffness) else r.stiffness,
                           "level_n_per_m": r.level, "why": r.why} for r in self.retracted],
            "slip": bool(self.slips),
            "slips": [{"t_s": e.t, "x_m": e.x, "travel_m": e.value, "detail": e.detail} for e in self.slips],
        }


class GraspController:
    """The command law of one grasp (module notes); :func:`run_grasp` drives it.

    Parameters
    ----------
    monitor : Monitor
        The monitor fed with the plant's readings (the controller reads it, never feeds it).
    settings : GraspSettings
    hold : bool
        Hold the target until :meth:`release` is called instead of for ``settings.hold_time``
        (a robot interface decides when to let go).
    """

    def __init__(self, monitor: Monitor, settings: GraspSettings, *, hold: bool = False) -> None:
        if not isinstance(monitor, Monitor):
            raise InputError(f"GraspController: monitor must be a Monitor, got {type(monitor).__name__}")
        if not isinstance(settings, GraspSettings):
            raise InputError(f"GraspController: settings must be GraspSettings, got {type(settings).__name__}")
        self.monitor = monitor
        self.settings = settings
        self.params = monitor.config.calibration.params
        self.phase = Phase.SETTLE
        self.command = settings.open_current
        self.dt = 1.0 / settings.rate_hz
        self._t_phase = math.nan
        self._x_start = math.nan
        self._f_ref = math.nan
        self._i_ramp = settings.open_current  # the closing ramp without the damping term [A]
        self._x_prev = math.nan
        self._v = 0.0  # filtered slider speed [m/s]
        self._v_ref = 0.0  # speed the damping term holds the slider to [m/s]
        self.onset: MonitorEvent | None = None
        self.full: MonitorEvent | None = None
        self.lift_off: MonitorEvent | None = None
        self.target_t: float | None = None
        self.hold_end: dict[str, Any] | None = None
        self.force_reached = True
        self.hold = bool(hold)
        #: (t [s], X [m]) where the command last reached +max_current and stayed there; None off the limit
        self.limit_since: tuple[float, float] | None = None
        #: (t, X) where the command reached the limit of a grasp released for it (stall_time)
        self.stalled: tuple[float, float] | None = None
        self.stall_force = math.nan
        #: whether the onset passed the contact check (module notes); None while it is pending
        self.verified: bool | None = None
        self.retracted: list[Retraction] = []
        self._conf_x = math.nan  # X at the confirmation the check starts from [m]
        self._anchor: tuple[float, float] | None = None  # (X, F^) where the check's secant starts
        self._why: tuple[str, float, float] = ("", math.nan, math.nan)  # the retraction's reason, stiffness, level
        self._windows = 0  # check windows passed
        self._limit_check = False  # the pending check is judging at the current limit
        #: (t, X) where the command stood at the current limit when the contact check retracted an onset
        #: there (no object at the limit, whatever the run does after it); None otherwise
        self.limit_no_object: tuple[float, float] | None = None
        self.speed = settings.speed  # the closing speed: lower after a retraction [m/s]

    def resume_contact(self, onset: MonitorEvent) -> None:
        """Start in contact: regulate from the monitor's present F^ (a new force target while holding).

        ``onset`` is the half-contact event of the grasp the monitor is in, or the event that located
        it again (``ONSET_REFINED``) or widened it (``REFINE_SKIPPED``): the emulator keeps the latest.
        """
        if not isinstance(onset, MonitorEvent) or onset.kind not in (
                EventKind.HALF_CONTACT, EventKind.ONSET_REFINED, EventKind.REFINE_SKIPPED):
            raise InputError(f"GraspController.resume_contact: onset must be a half-contact MonitorEvent, got {onset!r}")
        self.onset = onset
        self.verified = True  # the grasp's contact was checked when it was first made
        self.phase, self._f_ref = Phase.REGULATE, self.monitor.force

    @property
    def force_target(self) -> float | None:
        """The force reference the command regulates F^ to over the coming sample [N]; None while
        the current is not regulated (settle, close, release).  The monitor's slip test reads it
        (``Monitor.update(..., force_target=)``, :mod:`sensgrip.online.monitor` module notes, "Slip")."""
        if self.phase in (Phase.REGULATE, Phase.HOLD) and math.isfinite(self._f_ref):
            return self._f_ref
        return None

    def _model(self, x: float) -> tuple[float, float]:
        """F^(0, X) and dF^/dI at X, from the force model itself [N], [N/A]."""
        f0 = estimate_actuator_force(self.params, 0.0, x)
        return f0, estimate_actuator_force(self.params, 1.0, x) - f0

    def _clip(self, current: float) -> float:
        lim = self.settings.max_current
        if current > lim:
            self.force_reached = self.phase not in (Phase.REGULATE, Phase.HOLD) and self.force_reached
            return lim
        return -lim if current < -lim else current

    def next_command(self, t: float, events: tuple[MonitorEvent, ...]) -> float:
        """The command for the next sample, after the monitor took the sample at ``t`` [A]."""
        command = self._next_command(t, events)
        if command >= self.settings.max_current:
            if self.limit_since is None:
                self.limit_since = (t, self._x_prev)
            elif (self.phase in (Phase.CLOSE, Phase.REGULATE) and self.stalled is None
                  and t - self.limit_since[0] >= self.settings.stall_time):
                # the limit holds the slider: give up and release (GraspSettings.stall_time)
                self.stalled = self.limit_since
                self.stall_force = self.monitor.force  # F^ the limit gave, before the release
                self.phase, self._t_phase = Phase.RELEASE, t
        else:
            self.limit_since = None
        return command

    def _next_command(self, t: float, events: tuple[MonitorEvent, ...]) -> float:
        s = self.settings
        m = self.monitor
        for e in events:
            if e.kind == EventKind.HALF_CONTACT and self.onset is None:
                self.onset = e
            elif replaces_onset(e, self.onset):
                self.onset = e  # the same grasp's onset, located again or widened (events.replaces_onset)
            elif e.kind == EventKind.FULL_CONTACT and self.full is None and self.onset is not None:
                self.full = e
            elif e.kind == EventKind.LIFT_OFF and self.lift_off is None and self.phase == Phase.RELEASE:
                self.lift_off = e
        if math.isnan(self._t_phase):
            self._t_phase = t
        x = m.reading().position if m.samples else math.nan
        if math.isfinite(x):
            if math.isfinite(self._x_prev):
                self._v += ((x - self._x_prev) / self.dt - self._v) * min(self.dt / s.velocity_time, 1.0)
            self._x_prev = x
        if self.phase == Phase.SETTLE:
            if t - self._t_phase >= s.settle_time and math.isfinite(x):
                self.phase, self._t_phase, self._x_start = Phase.CLOSE, t, x
            return self.command
        if self.phase == Phase.CLOSE:
            if self.onset is not None:
                self.phase, self._t_phase, self._f_ref = Phase.REGULATE, t, m.force
                self.verified, self._conf_x, self._anchor, self._windows = None, x, None, 0
                self._limit_check = False
                return self._regulate(t, x)
            _, gain = self._model(x)
            k_total = self.params.k + FREE_STIFFNESS_GUESS
            # the speed rises over accel_time: a step of the ramp rate would ring the stage mode,
            # and the rung F^(X) loop at the open end would read as a stiffness above the contact level
            ramp = min(1.0, (t - self._t_phase) / s.accel_time) if s.accel_time > 0 else 1.0
            self._x_start += self.speed * ramp * self.dt
            x_ref = self._x_start
            rate_ff = self.speed * ramp * k_total / gain
            # the correction is slow and bounded: integral action near the lightly damped 9.5 Hz
            # stage mode would make the loop ring (phase -180 deg at the resonance)
            correction = (x_ref - x) * k_total / gain / s.position_time
            rate = rate_ff + min(max(correction, -rate_ff), rate_ff)
            self._i_ramp += rate * self.dt
            self._v_ref = self.speed * ramp
            self.command = self._clip(self._i_ramp - s.damping * (self._v - self._v_ref) / gain)
            return self.command
        if self.phase in (Phase.REGULATE, Phase.HOLD):
            if self.verified is None and self._check_contact(t, x):
                return self._retract(t, x)
            return self._regulate(t, x)
        if self.phase == Phase.REOPEN:
            return self._reopen(t, x)
        if self.phase == Phase.RELEASE:
            self.command = max(self.command - s.release_rate * self.dt, s.open_current)
            if self.command == s.open_current and (self.lift_off is not None or not m.in_contact):
                self.phase = Phase.DONE
            return self.command
        return self.command

    def _check_contact(self, t: float, x: float) -> bool:
        """The contact check of a confirmed onset (module notes); True when it retracts the onset."""
        s = self.settings
        if not (math.isfinite(x) and math.isfinite(self._conf_x)):
            return False
        level = VERIFY_FRACTION * self.monitor.config.levels[0]
        if self.phase == Phase.HOLD and self._anchor is None and self.limit_since is None:
            self.verified = True  # the target was held within verify_skip: a contact that stiff is no free gripper
            return False
        if x <= self._conf_x - s.verify_skip - s.verify_travel:
            self._why = ("the slider opened by {:.3f} mm from the confirmation (a lift-off, not an object held)"
                         .format((self._conf_x - x) / MM), math.nan, level)
            return True
        if self._anchor is None and x >= self._conf_x + s.verify_skip:
            self._anchor = (x, self.monitor.force)
        if self.limit_since is not None and t - self.limit_since[0] >= VERIFY_LIMIT_TIME:
            # the current limit holds the slider before the check's travel was made: judge what travel
            # there was, or, with less than half of it, the grasp cannot be told from the free gripper
            # that the limit stops (the design's end stop at this current)
            self._limit_check = True  # a retraction from here is at the limit (_retract)
            if self._anchor is not None and x - self._anchor[0] >= 0.5 * s.verify_travel / VERIFY_WINDOWS:
                k = (self.monitor.force - self._anchor[1]) / (x - self._anchor[0])
                if k >= level:
                    self.verified = True
                    return False
                self._why = (f"the drive stiffness over the {(x - self._anchor[0]) / MM:.3f} mm to the current "
                             f"limit was {k:.0f} N/m", k, level)
                return True
            self._why = (f"the {s.max_current:g} A current limit stopped the slider {(x - self._conf_x) / MM:.3f} mm "
                         f"past the confirmation, before the check's {(s.verify_skip + s.verify_travel) / MM:.1f} mm "
                         f"of travel (the free gripper held by the limit: no stiffness to tell a contact by)",
                         math.nan, level)
            return True
        if self._anchor is None:
            return False
        xa, fa = self._anchor
        window = s.verify_travel / VERIFY_WINDOWS
        if x - xa < window:
            if self.phase == Phase.HOLD and x - xa > 0.0 and self.limit_since is None:
                # the target was reached within the check's travel: judge the travel made
                k = (self.monitor.force - fa) / (x - xa)
                if k >= level or x - xa < 0.5 * window:
                    self.verified = True
                    return False
                self._why = (f"the drive stiffness over the {(x - xa) / MM:.3f} mm to the hold was {k:.0f} N/m",
                             k, level)
                return True
            return False
        k = (self.monitor.force - fa) / (x - xa)
        if k >= level:
            self._windows += 1
            self._anchor = (x, self.monitor.force)
            if self._windows >= VERIFY_WINDOWS:
                self.verified = True
            return False
        self._why = (f"the drive stiffness over {(x - xa) / MM:.3f} mm of travel from {(xa - self._conf_x) / MM:.3f} mm "
                     f"after it was {k:.0f} N/m", k, level)
        return True

    def _retract(self, t: float, x: float) -> float:
        """Take back the onset the contact check did not believe and go on closing from here."""
        text, k, level = self._why
        onset = self.onset
        self.retracted.append(Retraction(onset=onset, t=t, stiffness=k, level=level,
                                         why=f"{text}, below {level:.0f} N/m ({VERIFY_FRACTION:g} x the contact "
                                             f"level): the free gripper's, not a contact"))
        self.onset = self.full = None
        self.verified, self._anchor, self._conf_x = None, None, math.nan
        self.target_t = None
        self.force_reached = True
        if self._limit_check:
            # retracted at the current limit: the limit holds the slider where the check found no contact,
            # and closing again would end at the same limit (the limit's X is the guide's and the current's,
            # not the speed's).  Reopening restarted the close each time, so the stall release never ran
            # and a grasp with nothing in it timed out in "reopen" (exit 4, not 3).  Go on closing against
            # the limit as a grasp without an onset: the stall release ends it (stop_reason current_limit)
            # stall_time after the command reached the limit, as on an empty gripper with no false onset.
            self._limit_check = False
            self.limit_no_object = self.limit_no_object or self.limit_since
            self.phase, self._t_phase = Phase.CLOSE, t
            self._i_ramp, self._x_start = self.command, x  # the closing law resumes at the limit
            return self.command
        self.phase, self._t_phase = Phase.REOPEN, t
        self.speed = min(self.speed, RECLOSE_SPEED)
        return self._reopen(t, x)

    def _reopen(self, t: float, x: float) -> float:
        """Open to the rest at the closing law's rate reversed, then settle and approach again (module notes)."""
        s = self.settings
        if self.command <= s.open_current:
            self.phase, self._t_phase = Phase.SETTLE, t
            self._i_ramp, self._v_ref = self.command, 0.0
            return self.command
        _, gain = self._model(x if math.isfinite(x) else 0.0)
        rate = s.speed * (self.params.k + FREE_STIFFNESS_GUESS) / gain
        self.command = max(self.command - rate * self.dt, s.open_current)
        return self.command

    def _regulate(self, t: float, x: float) -> float:
        s = self.settings
        k_drive = self.monitor.reading().stiffness
        if not k_drive >= 0.0:  # NaN (no interval yet) or a falling force
            k_drive = FREE_STIFFNESS_GUESS
        step = min(s.force_rate, s.contact_speed * (self.params.k + k_drive)) * self.dt
        if self._f_ref < s.force:
            self._f_ref = min(self._f_ref + step, s.force)
        elif self._f_ref > s.force:
            self._f_ref = max(self._f_ref - step, s.force)
        if self.phase == Phase.REGULATE and self._f_ref == s.force:
            self.phase, self._t_phase, self.target_t = Phase.HOLD, t, t
        f0, gain = self._model(x)
        need = self._f_ref - f0 - s.damping * self._v
        current = need / gain
        # invert F^ = f0 + gain I (1 + m(I)) with the calibration's gain correction m (the monitor's
        # table; 0 without a kriging calibration): m is ~1 % and varies over ~0.3 A, so two
        # fixed-point passes settle I to ~1e-6 A
        for _ in range(2):
            current = need / (gain * (1.0 + self.monitor.gain_correction(current)))
        self.command = self._clip(current)
        if self.phase == Phase.HOLD and not self.hold and t - self._t_phase >= s.hold_time:
            m = self.monitor
            r = m.reading()
            # the diameter asked again at the hold's end: a size model on both fingers' touches reads the
            # second touch there, which the closing had not reached when the onset was confirmed
            self.hold_end = {"force": r.force, "force_sigma": r.force_sigma, "pose": r.pose,
                             "contact_forces": m.contact_forces(), "diameter": _diameter_or_none(m)}
            self.phase = Phase.RELEASE
        return self.command


def _diameter_or_none(monitor: Monitor) -> DiameterEstimate | None:
    """The monitor's diameter, None when its onset lies outside the model's range (ObjectSizeError)."""
    try:
        return monitor.diameter()
    except ObjectSizeError:
        return None


def grasp_monitor_config(calibration: ForceCalibration, gripper: GripperModel | None = None,
                         **options: Any) -> MonitorConfig:
    """The monitor settings for a grasp that starts at rest, open: :data:`OPEN_SKIP`, ``starts_open``.

    With a ``gripper`` and no ``levels`` option, the contact levels are that design's
    (:func:`~sensgrip.estimation.levels.design_contact_levels`: 400 N/m for the nylon gripper, the
    thesis's; ~985 N/m for the steel preset, whose free gripper is above 400 N/m).  The model
    solves take ~0.1 s: a caller running many grasps of one design passes ``levels`` once.
    """
    if gripper is not None and "levels" not in options:
        options["levels"] = design_contact_levels(gripper).pair
    return MonitorConfig(calibration, gripper=gripper, open_skip=options.pop("open_skip", OPEN_SKIP),
                         starts_open=True, **options)


def run_grasp(plant: Plant, monitor: Monitor, settings: GraspSettings) -> GraspReport:
    """Run one grasp in closed loop: plant -> monitor -> controller -> plant (module notes).

    Parameters
    ----------
    plant : Plant
        ``step(command) -> sample`` with ``t`` [s], ``current`` [A], ``position`` [m].
    monitor : Monitor
        A fresh monitor for this plant (:func:`grasp_monitor_config`: the grasp starts open).
    settings : GraspSettings

    Returns
    -------
    GraspReport
    """
    if not callable(getattr(plant, "step", None)):
        raise InputError(f"run_grasp: plant must have a step(command) method, got {type(plant).__name__}")
    ctl = GraspController(monitor, settings)
    n_max = int(math.ceil(settings.timeout * settings.rate_hz))
    command = ctl.command
    k = 0
    faults: list[MonitorEvent] = []
    slips: list[MonitorEvent] = []
    diameter = None
    held = False
    confirm_t = None
    notes: list[str] = []
    for k in range(1, n_max + 1):
        sample = plant.step(command)
        # the reference the command was computed for: a regulated hold's slip test reads it
        events = monitor.update(sample.t, sample.current, sample.position, force_target=ctl.force_target)
        for e in events:
            if e.is_fault:
                faults.append(e)
            elif e.kind == EventKind.SLIP:
                slips.append(e)
        kept, had_onset = ctl.onset, ctl.onset is not None
        n_retracted = len(ctl.retracted)
        command = ctl.next_command(sample.t, events)
        if len(ctl.retracted) > n_retracted:  # the contact check took the onset back: its diameter goes too
            r = ctl.retracted[-1]
            diameter = confirm_t = None
            notes.append(f"the contact onset at X = {r.onset.x / MM:.3f} mm (t = {r.onset.t:.3f} s) was retracted "
                         f"at t = {r.t:.3f} s: {r.why}")
            had_onset = False
        # the onset located again later in the grasp, or widened where it could not be (the controller took
        # it, events.replaces_onset): its diameter replaces the first
        refined = had_onset and ctl.onset is not kept
        if (not had_onset or refined) and ctl.onset is not None:
            try:
                diameter = monitor.diameter()  # the grasp's onset: solved once, while in contact
            except ObjectSizeError as exc:
                diameter = None
                notes.append(f"no diameter: {exc}")
            if not had_onset:
                confirm_t = sample.t
        if not held and ctl.hold_end is not None:
            held = True
            at_hold = ctl.hold_end["diameter"]
            if at_hold is not None and at_hold.diameter is not None:
                # the hold's end: both fingers' touches where a size model reads them (an onset located
                # again later still replaces it, above)
                diameter = at_hold
        if ctl.phase == Phase.DONE:
            break
    onset, hold = ctl.onset, ctl.hold_end
    reading = monitor.reading() if monitor.samples else None
    last_x = None if reading is None or not math.isfinite(reading.position) else reading.position
    last_f = None if reading is None or not math.isfinite(reading.force) else reading.force
    last_s = None if last_f is None or not math.isfinite(reading.force_sigma) else reading.force_sigma
    reason, limit = _stop_reason(ctl, monitor, last_x)
    if reason != "done":
        notes.append(_stop_note(ctl, reason, limit, last_x, settings))
    if diameter is not None and diameter.beyond_calibration > 0.0 and monitor.config.size_model is not None:
        notes.append(extrapolation_note(monitor.config.size_model, diameter))  # the last diameter: one note
    d_val = None if diameter is None else diameter.diameter
    d_sig = None if diameter is None else diameter.uncertainty
    return GraspReport(
        detected=onset is not None,
        diameter=d_val,
        diameter_sigma=d_sig,
        pose=(hold["pose"].name.lower() if hold else monitor.pose.name.lower()),
        force_target=settings.force,
        force=None if hold is None else hold["force"],
        force_sigma=None if hold is None else hold["force_sigma"],
        force_reached=ctl.force_reached and hold is not None,
        contact_forces=None if hold is None else hold["contact_forces"],
        onset_t=None if onset is None else onset.t,
        confirm_t=confirm_t,
        onset_x=None if onset is None else onset.x,
        onset_sigma=None if onset is None else onset.uncertainty,
        full_contact_t=None if ctl.full is None else ctl.full.t,
        target_t=ctl.target_t,
        lift_off_t=None if ctl.lift_off is None else ctl.lift_off.t,
        timed_out=ctl.phase != Phase.DONE,
        samples=k,
        faults=tuple(faults),
        notes=tuple(notes),
        stop_reason=reason,
        current_limit_t=None if limit is None else limit[0],
        current_limit_x=None if limit is None or not math.isfinite(limit[1]) else limit[1],
        last_force=last_f,
        last_force_sigma=last_s,
        last_position=last_x,
        contact_level=monitor.config.levels[0],
        retracted=tuple(ctl.retracted),
        slips=tuple(slips),
    )


def _stop_reason(ctl: GraspController, monitor: Monitor, x: float | None) -> tuple[str, tuple[float, float] | None]:
    """How the run ended (GraspReport.stop_reason) and the current limit's (t, X), if it ended there."""
    if ctl.stalled is not None:
        return "current_limit", ctl.stalled
    if ctl.phase == Phase.DONE:
        return "done", None
    if ctl.limit_since is not None:
        return "current_limit", ctl.limit_since
    if ctl.onset is None and ctl.limit_no_object is not None:
        # the grasp had closed to the limit with nothing confirmed, and the timeout came later (a phase
        # after it): that no object was found at the limit is what the run found, not the timeout's phase
        return "current_limit", ctl.limit_no_object
    gripper = monitor.config.gripper
    if gripper is not None and x is not None and x >= gripper.design.slider.stroke - END_OF_TRAVEL:
        return "end_of_travel", None
    return "timeout", None


def _stop_note(ctl: GraspController, reason: str, limit: tuple[float, float] | None, x: float | None,
               settings: GraspSettings) -> str:
    """Why a run that timed out stopped, in words."""
    where = "" if x is None else f", the slider at X = {x / MM:.3f} mm"
    contact = ("no contact confirmed" if ctl.onset is None else
               f"contact confirmed at X = {ctl.onset.x / MM:.3f} mm")
    if reason == "current_limit":
        t0, x0 = limit
        at = f"X = {x0 / MM:.3f} mm" if math.isfinite(x0) else "no good X reading"
        force = ctl.monitor.force if ctl.stalled is None else ctl.stall_force
        short = (f", where F^ = {force:.3f} N is all the limit gives (target {settings.force:g} N)"
                 if math.isfinite(force) and force < settings.force else "")
        if ctl.stalled is not None:
            return (f"released after {settings.stall_time:g} s at the {settings.max_current:g} A limit (stall_time): "
                    f"the command stood there since t = {t0:.3f} s ({at}){short}; {contact}")
        if ctl.limit_since is None:
            return (f"timed out after {settings.timeout:g} s in phase {ctl.phase.value}{where}, after the command had "
                    f"stood at its {settings.max_current:g} A limit from t = {t0:.3f} s ({at}); {contact}")
        return (f"timed out after {settings.timeout:g} s in phase {ctl.phase.value}: the command stood at its "
                f"{settings.max_current:g} A limit since t = {t0:.3f} s ({at}){where}{short}; {contact}")
    if reason == "end_of_travel":
        return (f"timed out after {settings.timeout:g} s in phase {ctl.phase.value}: the slider reached the end of "
                f"its travel{where}; {contact}")
    return f"timed out after {settings.timeout:g} s in phase {ctl.phase.value}{where}; {contact}"
