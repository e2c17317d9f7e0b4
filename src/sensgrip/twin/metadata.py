"""Metadata of a twin log: what was run, on which twin, with which seed and software.

Kept apart from the loop and the set-up (:mod:`sensgrip.twin.simulate`) because it is
bookkeeping, not physics; :func:`run_metadata` returns plain JSON data for
:class:`~sensgrip.io.Log`.
"""

from __future__ import annotations

import functools
import math
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy

from sensgrip.mechanics.contact import Disk
from sensgrip.metadata import TRUTH_KEY
from sensgrip.twin.gripper_load import GripperLoad

if TYPE_CHECKING:  # annotations only: simulate imports this module
    from sensgrip.commands import CommandProfile
    from sensgrip.twin.simulate import Fingers, RunState, TwinConfig

__all__ = ["run_metadata"]


def _versions() -> dict[str, str]:
    """The versions of sensgrip, numpy and scipy (a copy of :func:`_installed_versions`)."""
    return dict(_installed_versions())


@functools.lru_cache(maxsize=1)
def _installed_versions() -> dict[str, str]:
    # read once per process: importlib.metadata scans the installed distributions on every call
    # (~1 ms, 2 % of a fresh Experiment-2 run), and an installed version does not change under a
    # running process
    try:
        own = version("sensgrip")
    except PackageNotFoundError:  # pragma: no cover - source tree
        own = "0+unknown"
    return {"sensgrip": own, "numpy": np.__version__, "scipy": scipy.__version__}


def run_metadata(profile: CommandProfile, config: TwinConfig, entropy: int, disk: Disk | None,
                 fingers: Fingers | None, load: GripperLoad | None, n_sub: int, h: float,
                 start: RunState | None = None) -> dict[str, Any]:
    """The metadata of a twin log: what a rig records, and the twin's truth under ``truth``.

    The top level holds what the lab would write down too: the design file, the nominal disk,
    the protocol, the seed (to re-run the log), the integrator and the software.  Everything a
    rig could not know - the as-built fingers, the effective disk, the imperfection sizes, the
    stage's mass, stiffness and damping, the ambient temperature and the load table's
    kinetostatic onsets - goes under :data:`sensgrip.metadata.TRUTH_KEY`, which a
    :class:`~sensgrip.io.Log` fences off like its ``true_*`` channels (benchmarks read it with
    ``Log.ground_truth_metadata()``).  Plain JSON data.
    """
    design = config.design
    design_meta: dict[str, Any] = {"name": design.name, "gripper_coupled": profile.gripper_coupled}
    if "geometry" in design.sources:
        design_meta["geometry_source"] = design.sources["geometry"]
    protocol = dict(profile.description)
    protocol.setdefault("name", profile.name)
    protocol["profile"] = {"mode": profile.mode, "rate_hz": profile.rate_hz, "t0_s": profile.t0,
                           "n_samples": profile.n_samples, "repetition": profile.repetition,
                           "tilt_rad": profile.tilt, "hung_mass_kg": profile.hung_mass}
    twin: dict[str, Any] = {
        "integrator": "exact exponential coil current/temperature + trapezoidal stage, load by its discrete gradient",
        "substeps_per_sample": n_sub, "substep_s": h, "current_sensor": config.current_sensor,
    }
    truth: dict[str, Any] = {
        "imperfections": config.imperfections.to_dict(),
        "ambient_temperature_c": config.ambient_temperature_c,
        "stage": {"stiffness_n_per_m": config.stage.stiffness, "mass_kg": config.stage.mass,
                  "damping_ratio": config.stage.damping_ratio, "wire_stiffness_n_per_m": config.stage.wire_stiffness},
    }
    if fingers is not None:
        truth["design"] = {"hinge_stiffness_scale": config.imperfections.hinge_stiffness_scale,
                           "left_finger_rotation_rad": fingers.left_rotation}
    if disk is not None:
        centre = disk.centre_xy
        truth["disk"] = {"effective_diameter_m": disk.diameter, "stiffness_n_per_m": disk.stiffness,
                         "transition_m": disk.transition,
                         # this run's mounting offset from the nominal place (axial off the palm, lateral)
                         "placement_axial_m": float(centre[0] - disk.radius), "placement_lateral_m": float(centre[1])}
    if start is not None:
        truth["run_start"] = {"temperature_rise_k": start.temperature_rise, "creep_offset_m": start.creep_offset}
    if load is not None:
        truth["load_table"] = {"step_m": load.step, "x_min_m": load.x_min, "x_max_m": load.x_max,
                               "onset_proximal_m": load.onset_proximal if math.isfinite(load.onset_proximal) else None,
                               "onset_distal_m": load.onset_distal if math.isfinite(load.onset_distal) else None}
    return {
        "design": design_meta,
        "disk": "none" if disk is None else {"diameter_m": profile.disk_diameter},
        "protocol": protocol,
        "seed": entropy,
        "twin": twin,
        "versions": _versions(),
        TRUTH_KEY: truth,
    }
