"""sensgrip.mechanics: linkage kinematics, quasi-static solver, contact, statics.

Explicit re-exports of the public API; see the modules for the physics:

* :mod:`~sensgrip.mechanics.linkage` - compile a design into a batched mechanism;
* :mod:`~sensgrip.mechanics.solver` - KKT Newton solver, actuator force and drive stiffness;
* :mod:`~sensgrip.mechanics.contact` - disk objects, rigid and penalty contact (Appendix A), eq 17;
* :mod:`~sensgrip.mechanics.sweep` - event-located slider sweeps;
* :mod:`~sensgrip.mechanics.statics` - analytic pivot-hinge statics (eqs 6-15).
"""

from __future__ import annotations

from sensgrip.mechanics.contact import (
    Disk,
    Pose,
    diameter_from_proximal_angle,
    distal_contact_flexion,
    penalty_force,
    proximal_contact_angle,
)
from sensgrip.mechanics.linkage import Mechanism, compile_mechanism
from sensgrip.mechanics.statics import PivotStatics, pivot_contact_forces, pivot_statics_at, theta_p_eq18
from sensgrip.mechanics.sweep import ContactEvent, GripperModel, SweepResult, graspable_diameters, simulate_sweep

__all__ = [
    "ContactEvent",
    "Disk",
    "GripperModel",
    "Mechanism",
    "PivotStatics",
    "Pose",
    "SweepResult",
    "compile_mechanism",
    "diameter_from_proximal_angle",
    "distal_contact_flexion",
    "graspable_diameters",
    "penalty_force",
    "pivot_contact_forces",
    "pivot_statics_at",
    "proximal_contact_angle",
    "simulate_sweep",
    "theta_p_eq18",
]
