"""sensgrip.mechanics: linkage kinematics, quasi-static solver, contact, statics.

Explicit re-exports of the public API; see the modules for the physics:

* :mod:`~sensgrip.mechanics.linkage` - compile a design into a batched mechanism;
* :mod:`~sensgrip.mechanics.solver` - KKT Newton solver, actuator force and drive stiffness;
* :mod:`~sensgrip.mechanics.contact` - disk objects, the ContactLaw protocol with rigid and
  penalty contact (Appendix A), eq 17;
* :mod:`~sensgrip.mechanics.sweep` - event-located slider sweeps, built from
  :mod:`~sensgrip.mechanics.continuation` (branch following), :mod:`~sensgrip.mechanics.events`
  (event location, locking) and :mod:`~sensgrip.mechanics.locked` (force control after a lock);
* :mod:`~sensgrip.mechanics.result` - the typed SweepResult, its events and labels;
* :mod:`~sensgrip.mechanics.statics` - analytic pivot-hinge statics (eqs 6-15).

Where a new contact law or joint type goes: ``docs/extending-mechanics.md``.
"""

from __future__ import annotations

from sensgrip.mechanics.contact import (
    ContactLaw,
    Disk,
    PenaltyContact,
    Pose,
    RigidContact,
    diameter_from_proximal_angle,
    distal_contact_flexion,
    penalty_force,
    proximal_contact_angle,
)
from sensgrip.mechanics.linkage import Mechanism, compile_mechanism
from sensgrip.mechanics.statics import PivotStatics, pivot_contact_forces, pivot_statics_at, theta_p_eq18
from sensgrip.mechanics.result import ContactEvent, ContactLabel, EventKind, SweepResult
from sensgrip.mechanics.sweep import GripperModel, free_drive_stiffness, graspable_diameters, simulate_sweep

__all__ = [
    "ContactEvent",
    "ContactLabel",
    "ContactLaw",
    "Disk",
    "EventKind",
    "GripperModel",
    "Mechanism",
    "PenaltyContact",
    "PivotStatics",
    "Pose",
    "RigidContact",
    "SweepResult",
    "compile_mechanism",
    "diameter_from_proximal_angle",
    "distal_contact_flexion",
    "free_drive_stiffness",
    "graspable_diameters",
    "penalty_force",
    "pivot_contact_forces",
    "pivot_statics_at",
    "proximal_contact_angle",
    "simulate_sweep",
    "theta_p_eq18",
]
