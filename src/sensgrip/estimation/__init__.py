"""sensgrip.estimation: what the gripper holds, from coil current and slider position alone.

Pure functions on arrays (no hidden state), so the same code serves offline logs and, one
sample or one window at a time, a 1 kHz loop:

* :mod:`~sensgrip.estimation.calibration` - actuator-force model eq 19 and its least-squares
  calibration eq 20 (thesis 5.5.5 eqs 12-13, Experiment 1);
* :mod:`~sensgrip.estimation.stiffness` - finite-interval drive stiffness eqs 1 / 21 (Figs. 10,
  24), clamping / releasing branches, stiffness bandwidth (Fig. 13);
* :mod:`~sensgrip.estimation.frf` - stage frequency response of a chirp log and its
  second-order fit (5.5.5, Fig. 22);
* :mod:`~sensgrip.estimation.force` - eq 19 and the per-sample uncertainty of F^, the stage's
  dynamics (force on the load); :mod:`~sensgrip.estimation.gain_error` - eq 19 with the current
  reading's gain error learnt by universal kriging (the default calibration);
  :mod:`~sensgrip.estimation.calibration_file` - a stage's calibration as a validated TOML file;
  :mod:`~sensgrip.estimation.run_repeatability` - the band's run term measured from repeated runs;
* :mod:`~sensgrip.estimation.local_stiffness` - drive stiffness by local regression on the interval;
* :mod:`~sensgrip.estimation.pose` - no / half / full contact, transition regions, contact onsets;
  :mod:`~sensgrip.estimation.levels` - the threshold method's contact levels for a design (from
  its kinetostatic model); :mod:`~sensgrip.estimation.encoder_faults` - a stuck encoder in a log;
* :mod:`~sensgrip.estimation.analyze` - the whole chain on one log (import it from there: it pulls
  in the kinetostatic model); :mod:`~sensgrip.estimation.session` - a log of several grasps cut
  into grasps, each analysed on its own.

Only the calibration, stiffness and FRF names are re-exported here; import the others from their
modules.
"""

from __future__ import annotations

from sensgrip.estimation.calibration import (
    OFFSET_CHOICES,
    OFFSET_NAME,
    OFFSET_TEST_LEVEL,
    PARAMETER_NAMES,
    RANK_CONDITION_LIMIT,
    THESIS_ACTUATOR_FORCE,
    ActuatorForceParams,
    CalibrationResult,
    OffsetChoice,
    calibration_design_matrix,
    estimate_actuator_force,
    fit_calibration,
    fit_calibration_from_log,
    hung_weight_force,
    offset_test,
    settled_means,
)
from sensgrip.estimation.frf import (
    FrequencyResponse,
    SecondOrderFit,
    estimate_frf,
    fit_second_order,
    identify_stage,
)
from sensgrip.estimation.stiffness import (
    LEVEL_RTOL,
    ROBUST_PERCENTILES,
    Branch,
    BranchDirection,
    DriveStiffnessResult,
    drive_stiffness,
    drive_stiffness_by_branch,
    find_turning_points,
    split_branches,
    stiffness_bandwidth,
)

__all__ = [
    # calibration
    "ActuatorForceParams",
    "CalibrationResult",
    "OFFSET_CHOICES",
    "OFFSET_NAME",
    "OFFSET_TEST_LEVEL",
    "OffsetChoice",
    "PARAMETER_NAMES",
    "RANK_CONDITION_LIMIT",
    "THESIS_ACTUATOR_FORCE",
    "calibration_design_matrix",
    "estimate_actuator_force",
    "fit_calibration",
    "fit_calibration_from_log",
    "hung_weight_force",
    "offset_test",
    "settled_means",
    # frf
    "FrequencyResponse",
    "SecondOrderFit",
    "estimate_frf",
    "fit_second_order",
    "identify_stage",
    # stiffness
    "Branch",
    "BranchDirection",
    "DriveStiffnessResult",
    "LEVEL_RTOL",
    "ROBUST_PERCENTILES",
    "drive_stiffness",
    "drive_stiffness_by_branch",
    "find_turning_points",
    "split_branches",
    "stiffness_bandwidth",
]
