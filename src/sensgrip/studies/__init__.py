"""sensgrip.studies: tolerance and design studies over the kinetostatic model, at scale.

* :mod:`~sensgrip.studies.tolerances` - what a print tolerance perturbs and how it is drawn;
* :mod:`~sensgrip.studies.evaluate` - pure evaluation of one gripper, sample and batch;
* :mod:`~sensgrip.studies.summary` - statistics and variance shares (standardized regression);
* :mod:`~sensgrip.studies.table` - Parquet part files, the combined table, CSV (pyarrow, lazy);
* :mod:`~sensgrip.studies.engine` - batches on Dask or in process, streamed to disk, resumable
  (dask imported lazily: ``pip install 'sensgrip[dask]'``).

Layer 5 (README, "Repository"): imports design, mechanics and lower layers only.
"""

from __future__ import annotations

from sensgrip.studies.evaluate import (
    STATUS_FAILED,
    STATUS_OK,
    NominalOnsetCurve,
    StudySetup,
    disk_label,
    evaluate_batch,
    evaluate_gripper,
    evaluate_sample,
    nominal_onset_curve,
    output_columns,
    perturbation_columns,
    sample_rng,
)
from sensgrip.studies.summary import Sensitivity, StudySummary, sensitivities, summarize
from sensgrip.studies.tolerances import (
    Perturbation,
    ToleranceSpec,
    draw_perturbation,
    finger_designs,
    perturbed_design,
    tolerance_spec_from_table,
)

__all__ = [
    "STATUS_FAILED",
    "STATUS_OK",
    "NominalOnsetCurve",
    "Perturbation",
    "Sensitivity",
    "StudySetup",
    "StudySummary",
    "ToleranceSpec",
    "disk_label",
    "draw_perturbation",
    "evaluate_batch",
    "evaluate_gripper",
    "evaluate_sample",
    "finger_designs",
    "nominal_onset_curve",
    "output_columns",
    "perturbation_columns",
    "perturbed_design",
    "sample_rng",
    "sensitivities",
    "summarize",
    "tolerance_spec_from_table",
]
