"""sensgrip.twin: the digital twin - gripper mechanics and stage devices integrated in time into a Log.

* :mod:`~sensgrip.twin.imperfections` - how the built gripper departs from its model;
* :mod:`~sensgrip.twin.gripper_load` - the gripper's quasi-static load, tabulated per run;
* :mod:`~sensgrip.twin.simulate` - a run's set-up and its log;
* :mod:`~sensgrip.twin.integrate` - the fixed-step loop, composed of the devices' kernels;
* :mod:`~sensgrip.twin.sensors` - the sensors read from the true signals;
* :mod:`~sensgrip.twin.metadata` - what a log records about its run.

Run experiments through :func:`sensgrip.experiments.run` with the
:class:`sensgrip.backends.twin.TwinBackend`; the functions here are the layer below.
"""

from __future__ import annotations

from sensgrip.twin.gripper_load import (
    DEFAULT_TABLE_STEP,
    GripperLoad,
    tabulate_gripper_load,
)
from sensgrip.twin.imperfections import (
    DISK_PLACEMENT_STD,
    Imperfections,
    creep_step,
    creep_weight,
    draw_disk_diameter_error,
    draw_disk_placement,
    finger_rotation_for_onset_delay,
    proximal_onset,
    rotate_finger,
    scale_hinge_stiffness,
)
from sensgrip.twin.simulate import (
    STREAMS,
    TWIN_VOLTAGE_GAIN,
    Fingers,
    RunState,
    TwinConfig,
    prepare_fingers,
    run_start_state,
    seed_entropy,
    simulate,
    stage_params_from_design,
    stream,
    twin_disk,
)

__all__ = [
    "DEFAULT_TABLE_STEP",
    "DISK_PLACEMENT_STD",
    "STREAMS",
    "TWIN_VOLTAGE_GAIN",
    "Fingers",
    "GripperLoad",
    "Imperfections",
    "RunState",
    "TwinConfig",
    "creep_step",
    "creep_weight",
    "draw_disk_diameter_error",
    "draw_disk_placement",
    "finger_rotation_for_onset_delay",
    "prepare_fingers",
    "proximal_onset",
    "run_start_state",
    "rotate_finger",
    "scale_hinge_stiffness",
    "seed_entropy",
    "simulate",
    "stage_params_from_design",
    "stream",
    "tabulate_gripper_load",
    "twin_disk",
]
