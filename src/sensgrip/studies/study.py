"""A tolerance study from its settings, and its summary from its table.

:func:`tolerance_setup` builds the :class:`~sensgrip.studies.evaluate.StudySetup` the engine
runs: the design, its tolerances (the command line's values override the design file's
``[tolerances]`` table, which overrides the defaults), the disks, the seed and an optional grid
of one tolerance parameter (``--grid sigma-mm=0.05,0.1,0.2``: the parameter sweep of a design
study; each grid point runs the same samples, scaled, so the scan compares the same grippers).

:func:`summarize_study` reads a finished table and summarizes each grid point.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from sensgrip.design.loader import load_design, load_tolerances_table
from sensgrip.design.plausibility import check_plausible
from sensgrip.errors import InputError
from sensgrip.studies.evaluate import (StudySetup, disk_label, disk_status_columns, nominal_onset_curve, output_columns,
                                      perturbation_columns)
from sensgrip.studies.summary import StudySummary, summarize
from sensgrip.studies.table import read_columns
from sensgrip.studies.tolerances import ToleranceSpec, tolerance_spec_from_table
from sensgrip.units import MM

__all__ = ["DEFAULT_POSITION_SIGMA", "DEFAULT_STIFFNESS_CV", "GRID_PARAMETERS", "parse_grid", "summarize_study",
           "tolerance_setup"]

#: default 1-sigma of each hinge-point coordinate [m]: 0.1 mm, the order of an SLS printer's
#: dimensional tolerance (the issue's default; no design file of the thesis states one)
DEFAULT_POSITION_SIGMA = 0.1 * MM
#: default coefficient of variation of a hinge stiffness [-]: 0.1 (the issue's default; the
#: thesis reports hinge thickness deviations, Discussion, without a number)
DEFAULT_STIFFNESS_CV = 0.1
#: grid parameter name (command line) -> (ToleranceSpec field, factor from the given unit to SI)
GRID_PARAMETERS: dict[str, tuple[str, float]] = {"sigma-mm": ("position_sigma", MM),
                                                 "stiffness-cv": ("stiffness_cv", 1.0)}
#: the plausibility rule (sensgrip.design.plausibility) of each grid parameter's values
GRID_RULES: dict[str, str] = {"sigma-mm": "tolerances.position_sigma_mm", "stiffness-cv": "tolerances.stiffness_cv"}


def parse_grid(text: str) -> tuple[str, tuple[float, ...]]:
    """``"sigma-mm=0.05,0.1"`` -> ``("sigma-mm", (0.05, 0.1))`` (values in the named unit)."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or name not in GRID_PARAMETERS:
        raise InputError(f"--grid must be NAME=v1,v2,... with NAME one of {sorted(GRID_PARAMETERS)}, got {text!r}")
    try:
        vals = tuple(float(v) for v in values.split(",") if v.strip())
    except ValueError:
        raise InputError(f"--grid {name}: values must be numbers separated by commas, got {values!r}") from None
    if not vals or len(set(vals)) != len(vals) or any(not np.isfinite(v) or v < 0 for v in vals):
        raise InputError(f"--grid {name}: expected distinct non-negative numbers, got {values!r}")
    for v in vals:  # um typed as mm, percent as a fraction (sensgrip.design.plausibility)
        check_plausible(GRID_RULES[name], f"--grid {name}", v)
    return name, vals


def tolerance_setup(design: str | Path, *, samples: int, diameters: Sequence[float], seed: int = 0,
                    position_sigma: float | None = None, stiffness_cv: float | None = None,
                    grid: tuple[str, Sequence[float]] | None = None) -> StudySetup:
    """The setup of a tolerance study (module notes).

    Parameters
    ----------
    design : str or Path
        Preset name or design file.
    samples : int
        Samples per grid point.
    diameters : sequence of float
        Centred rigid disks [m].
    seed : int
        Root seed.
    position_sigma, stiffness_cv : float or None
        Override the design file's tolerances [m], [-]; None keeps the file's (or the default).
    grid : (name, values) or None
        One parameter of :data:`GRID_PARAMETERS` and its values in that parameter's unit.
    """
    nominal_design = load_design(design)
    table, origin = load_tolerances_table(design)
    spec = tolerance_spec_from_table(table, origin, position_sigma=DEFAULT_POSITION_SIGMA,
                                     stiffness_cv=DEFAULT_STIFFNESS_CV)
    override = {k: v for k, v in (("position_sigma", position_sigma), ("stiffness_cv", stiffness_cv)) if v is not None}
    spec = dataclasses.replace(spec, **override)
    specs: tuple[ToleranceSpec, ...] = (spec,)
    if grid is not None:
        name, values = grid
        field, factor = GRID_PARAMETERS[name]
        specs = tuple(dataclasses.replace(spec, **{field: v * factor}) for v in values)
    return StudySetup(nominal_design, specs, tuple(float(d) for d in diameters), seed, samples,
                      nominal_onset_curve(nominal_design))


class _Columns(Mapping[str, np.ndarray]):
    """Columns of a study table read one at a time, on access, for the rows of ``mask``.

    The summary then holds the perturbation matrix and one output at a time, never the whole
    table in pyarrow and numpy form at once (client memory, ``benchmarks/tolerance_study.py``).
    """

    def __init__(self, path: Path, names: Sequence[str], mask: np.ndarray) -> None:
        self.path, self.names, self.mask = path, list(names), mask

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(name)
        return read_columns(self.path, [name])[name][self.mask]

    def __contains__(self, name: object) -> bool:
        return name in self.names

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def summarize_study(path: Path, setup: StudySetup) -> list[StudySummary]:
    """One :class:`StudySummary` per grid point of a finished study table."""
    params = perturbation_columns(setup.design, setup.points)
    outputs = output_columns(setup.diameters)
    grid = read_columns(path, ["grid_index"])["grid_index"]
    names = ["status", "reason", *disk_status_columns(setup.diameters), *params, *outputs]
    return [summarize(_Columns(path, names, grid == g), params, outputs, setup.diameters)
            for g in range(len(setup.grid))]


def mean_over_disks(columns: dict[str, np.ndarray], prefix: str, suffix: str, diameters: Sequence[float]) -> np.ndarray:
    """Per-sample mean of ``<prefix><disk><suffix>`` over the disks (NaN where any is missing)."""
    return np.mean(np.column_stack([columns[f"{prefix}{disk_label(d)}{suffix}"] for d in diameters]), axis=1)
