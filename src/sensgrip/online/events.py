"""What the streaming monitor reports as it happens: grasp events and sensor faults."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from sensgrip.errors import InputError

__all__ = ["FAULTS", "EventKind", "MonitorEvent", "replaces_onset"]


class EventKind(enum.StrEnum):
    """Kinds of :class:`MonitorEvent`.

    Grasp events: ``HALF_CONTACT`` and ``FULL_CONTACT`` (onsets confirmed on a clamping branch),
    ``LIFT_OFF`` (the slider opened back past the half-contact onset), ``SLIP`` (motion of the
    slider, and so a change of the holding force, while the current was steady in contact).
    ``ONSET_REFINED`` (the half-contact onset located again by the breakpoint detector once the
    branch had gone far enough past it; the event's ``index``, ``t`` and ``x`` are the new onset's)
    and ``REFINE_SKIPPED`` (that refinement could not be made: the onset stays the threshold's, the
    detail says why).
    Path events: ``TURN`` (a turning point of the slider confirmed, a new branch begins).
    Faults (:data:`FAULTS`): ``DROPPED_SAMPLES`` (a time gap), ``ENCODER_GLITCH`` (a one-off
    jump of the reading, the sample is not used), ``ENCODER_JUMP`` (the reading jumped and stayed:
    a lost count or a re-zeroed encoder; the branch restarts), ``CURRENT_SATURATION`` (the
    reading at the amplifier's current limit: the force model no longer holds),
    ``STUCK_ENCODER`` (the reading frozen while the current changes).
    """

    HALF_CONTACT = "half_contact"
    FULL_CONTACT = "full_contact"
    LIFT_OFF = "lift_off"
    SLIP = "slip"
    ONSET_REFINED = "onset_refined"
    REFINE_SKIPPED = "refine_skipped"
    TURN = "turn"
    DROPPED_SAMPLES = "dropped_samples"
    ENCODER_GLITCH = "encoder_glitch"
    ENCODER_JUMP = "encoder_jump"
    CURRENT_SATURATION = "current_saturation"
    STUCK_ENCODER = "stuck_encoder"


#: the kinds that are sensor faults (never a contact)
FAULTS = frozenset({EventKind.DROPPED_SAMPLES, EventKind.ENCODER_GLITCH, EventKind.ENCODER_JUMP,
                    EventKind.CURRENT_SATURATION, EventKind.STUCK_ENCODER})


@dataclass(frozen=True, slots=True)
class MonitorEvent:
    """One event of the monitor.

    Parameters
    ----------
    kind : EventKind
    index : int
        Sample (count of samples fed, from 0) the event refers to: the onset sample for an
        onset (found later, when it is confirmed), the sample that showed a fault otherwise.
    t : float
        Time of that sample [s].
    x : float
        Slider position of the event [m] (the onset position for an onset).
    uncertainty : float
        1-sigma of ``x`` for an onset [m]; 0 otherwise.
    value : float
        A number that goes with the kind: the confirming sample's index for an onset (and for
        ``ONSET_REFINED`` / ``REFINE_SKIPPED``, the sample at which it was decided), the
        samples missing for ``DROPPED_SAMPLES``, the jump [m] for the encoder, the current [A]
        for ``CURRENT_SATURATION`` and ``STUCK_ENCODER``, the travel [m] for ``SLIP``.
    detail : str
        One line in words.
    """

    kind: EventKind
    index: int
    t: float
    x: float
    uncertainty: float = 0.0
    value: float = 0.0
    detail: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.kind, EventKind):
            raise InputError(f"MonitorEvent: kind must be an EventKind, got {self.kind!r}")
        for name in ("t", "x", "uncertainty", "value"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"MonitorEvent: {name} must be finite, got {getattr(self, name)!r}")

    @property
    def is_fault(self) -> bool:
        """Whether the event is a sensor fault."""
        return self.kind in FAULTS


def replaces_onset(event: MonitorEvent, kept: MonitorEvent | None) -> bool:
    """Whether ``event`` takes the place of the half-contact onset event ``kept`` of the same grasp:
    ``ONSET_REFINED`` (the onset located again) always, ``REFINE_SKIPPED`` (the onset kept or widened,
    sensgrip.online.confirmation) only over the threshold's ``HALF_CONTACT`` itself (the monitor never
    skips after a refinement).  The grasp controller and the emulator both keep the latest."""
    if kept is None:
        return False
    return event.kind == EventKind.ONSET_REFINED or (
        event.kind == EventKind.REFINE_SKIPPED and kept.kind == EventKind.HALF_CONTACT)
