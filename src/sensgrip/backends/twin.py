"""The digital-twin backend: :class:`~sensgrip.backends.base.Backend` on :mod:`sensgrip.twin`.

:class:`TwinBackend` wires a :class:`~sensgrip.twin.simulate.TwinConfig` in and keeps two caches
that make repeated runs cheap without changing any result: the as-built fingers (solving the
left-finger rotation costs a few kinetostatic sweeps; :func:`~sensgrip.twin.simulate.prepare_fingers`
also keeps them per design for the process, so a fresh backend on a design already seen does not
solve them again) and the gripper load table per disk (a repeated experiment on the same disk
tabulates it once).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sensgrip.commands import CommandProfile, ProgressCallback
from sensgrip.design.loader import load_design
from sensgrip.design.model import GripperDesign
from sensgrip.design.stage import load_stage
from sensgrip.errors import InputError
from sensgrip.io.log import Log
from sensgrip.mechanics.contact import Disk
from sensgrip.twin.gripper_load import GripperLoad
from sensgrip.twin.imperfections import Imperfections
from sensgrip.twin.simulate import (
    Fingers,
    TwinConfig,
    prepare_fingers,
    seed_entropy,
    simulate,
    stage_params_from_design,
    twin_disk,
    twin_load,
)

__all__ = ["TwinBackend"]


class TwinBackend:
    """Execute command profiles on the digital twin.

    Parameters
    ----------
    design : str, Path or GripperDesign
        Design preset name (``"nylon"``, ``"steel"``), design file, or a design object.
    imperfections : Imperfections or None
        None uses the sourced defaults (:class:`~sensgrip.twin.imperfections.Imperfections`).
    stage : str or Path
        Stage preset or file for the guide and wire (``sensgrip.design.stage.load_stage``).
    current_sensor : str
        ``"perfect"`` (the thesis's assumption) or ``"shunt"``.
    **config
        Further :class:`~sensgrip.twin.simulate.TwinConfig` fields (``vcm``, ``amplifier``,
        ``encoder``, ``current_sensor_params``, ``ambient_temperature_c``, ``table_step``, ``max_omega_h``).
    """

    def __init__(self, design: str | Path | GripperDesign = "nylon", imperfections: Imperfections | None = None,
                 stage: str | Path = "stage", current_sensor: str = "perfect", **config: Any) -> None:
        if isinstance(design, GripperDesign):
            design_obj = design
        elif isinstance(design, (str, Path)):
            design_obj = load_design(design)
        else:
            raise InputError(f"TwinBackend: design must be a preset name, a path or a GripperDesign, got {design!r}")
        self.config = TwinConfig(
            design=design_obj,
            stage=stage_params_from_design(load_stage(stage)),
            imperfections=Imperfections() if imperfections is None else imperfections,
            current_sensor=current_sensor,
            **config,
        )
        self._fingers: Fingers | None = None
        self._loads: dict[Disk | None, GripperLoad] = {}

    @classmethod
    def from_config(cls, config: TwinConfig) -> TwinBackend:
        """A backend around an existing configuration."""
        self = cls.__new__(cls)
        self.config = config
        self._fingers = None
        self._loads = {}
        return self

    @property
    def fingers(self) -> Fingers:
        """The as-built fingers (built on first use)."""
        if self._fingers is None:
            self._fingers = prepare_fingers(self.config.design, self.config.imperfections)
        return self._fingers

    def load_for(self, disk: Disk | None, nominal_diameter: float | None = None) -> GripperLoad:
        """The gripper load table for ``disk`` (tabulated on first use; a disk it cannot grip is refused
        for ``nominal_diameter`` [m], the disk the user named, when given: :func:`sensgrip.twin.simulate.twin_load`)."""
        if disk not in self._loads:
            self._loads[disk] = twin_load(self.fingers, disk, nominal_diameter, self.config)
        return self._loads[disk]

    def execute(self, profile: CommandProfile, *, seed: int | None = 0,
                progress: ProgressCallback | None = None) -> Log:
        """Simulate ``profile`` (see :func:`sensgrip.twin.simulate.simulate`)."""
        entropy = seed_entropy(seed)
        fingers = load = None
        if profile.gripper_coupled:
            fingers = self.fingers
            load = self.load_for(twin_disk(profile, self.config, entropy), profile.disk_diameter)
        return simulate(profile, self.config, seed=entropy, fingers=fingers, load=load, progress=progress)

    def describe(self) -> dict[str, Any]:
        """The twin's configuration as plain JSON data."""
        c = self.config
        return {
            "backend": "twin",
            "design": c.design.name,
            "current_sensor": c.current_sensor,
            "imperfections": c.imperfections.to_dict(),
            "stage": {"stiffness_n_per_m": c.stage.stiffness, "mass_kg": c.stage.mass,
                      "damping_ratio": c.stage.damping_ratio, "guide_length_m": c.stage.guide_length,
                      "wire_stiffness_n_per_m": c.stage.wire_stiffness},
            "ambient_temperature_c": c.ambient_temperature_c,
            "table_step_m": c.table_step,
        }

    def __repr__(self) -> str:
        return f"TwinBackend(design={self.config.design.name!r}, current_sensor={self.config.current_sensor!r})"
