"""``sensgrip tolerance``: a Monte Carlo tolerance study of a gripper design on Dask."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
import numpy as np

from sensgrip.cli._common import (
    FORCE_LARGE,
    OUTPUT_PATH,
    check_outputs,
    commit_outputs,
    figure_png,
    require_run_size,
)
from sensgrip.design.plausibility import check_plausible
from sensgrip.errors import InputError, SolverError
from sensgrip.units import MM

#: resolution of the --plot PNG [dots per inch]
FIGURE_DPI = 110
#: samples (times grid points) a study may have without --force-large: about 1.5 h on one core
#: (``sensgrip tolerance --scheduler serial --samples 40``: 17.6 samples/s with three disks, on the
#: 2-core machine under load)
MAX_STUDY_SAMPLES = 100_000


def _diameters(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) * MM for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"--diameters-mm must be numbers separated by commas (e.g. 90,92,94), got {text!r}") from None
    if not values or any(not np.isfinite(v) or v <= 0 for v in values) or len(set(values)) != len(values):
        raise InputError(f"--diameters-mm must be distinct positive diameters [mm], got {text!r}")
    return values


def parts_dir_exists(out: Path) -> bool:
    from sensgrip.studies.engine import parts_dir

    return parts_dir(out).exists()


def _check_graspable(setup: Any) -> None:
    """Refuse disks the nominal design cannot grasp: every sample would fail on them (exit 0 before)."""
    from sensgrip.errors import ObjectSizeError
    from sensgrip.mechanics import GripperModel, graspable_diameters

    lo, hi = graspable_diameters(GripperModel(setup.design))
    if lo > hi:
        # closed to the end of its stroke the gripper is more open than at X = 0: no range to print
        raise ObjectSizeError(f"--diameters-mm: the nominal design {setup.design.name!r} grasps no centred disk "
                              "touching the palm over its stroke (closed freely to the end of the stroke it is more "
                              "open than at X = 0); every sample would fail")
    outside = [d for d in setup.diameters if not lo <= d <= hi]
    if outside:
        raise ObjectSizeError(f"--diameters-mm: {', '.join(f'{d / MM:g}' for d in outside)} mm outside the "
                              f"{lo / MM:.4g} to {hi / MM:.4g} mm the nominal design {setup.design.name!r} grasps "
                              "(centred disks touching the palm); every sample would fail")


@click.command()
@click.option("--design", "design_name", default="nylon", show_default=True,
              help="Preset (nylon, steel) or a design .toml file (its optional [tolerances] table is read).")
@click.option("--samples", type=int, default=1000, show_default=True, help="Grippers drawn (per grid point).")
@click.option("--sigma-mm", type=float, default=None,
              help="1-sigma of each hinge-point coordinate [mm] (default: the design's [tolerances], else 0.1).")
@click.option("--stiffness-cv", type=float, default=None,
              help="Coefficient of variation of each hinge stiffness [-] (default: the design's, else 0.1).")
@click.option("--diameters-mm", default="90,92,94", show_default=True, help="Centred rigid disks [mm].")
@click.option("--grid", default=None, metavar="NAME=V1,V2,...",
              help="Parameter sweep: run the study at each value of sigma-mm or stiffness-cv (same samples).")
@click.option("--scheduler", default="local", show_default=True,
              help="'local' (a LocalCluster on this machine), 'serial' (in process), or a scheduler address.")
@click.option("--workers", type=int, default=None,
              help="LocalCluster worker processes (default: the CPUs this process may run on); --scheduler local only.")
@click.option("--batch-size", type=int, default=None, help="Samples per Dask task (default 20).")
@click.option("--seed", type=int, default=0, show_default=True, help="Root seed: the same seed, the same table.")
@click.option("--out", type=OUTPUT_PATH, default=Path("study.parquet"),
              show_default=True, help="Parquet table (.parquet), one row per sample.")
@click.option("--csv", "write_csv", is_flag=True,
              help="Also write the table as CSV, beside --out with .csv for .parquet (study.csv).")
@click.option("--plot", type=OUTPUT_PATH, default=None,
              help="PNG: histograms and tornado charts.")
@click.option("--resume", is_flag=True, help="Continue an unfinished study from its part files.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@FORCE_LARGE
def tolerance(design_name: str, samples: int, sigma_mm: float | None, stiffness_cv: float | None,
              diameters_mm: str, grid: str | None, scheduler: str, workers: int | None, batch_size: int | None,
              seed: int, out: Path, write_csv: bool, plot: Path | None, resume: bool, quiet: bool,
              force_large: bool) -> None:
    """Which print tolerance costs how much sensing accuracy: Monte Carlo over the model."""
    # the optional dependencies first: without them nothing else is worth checking
    from sensgrip.studies.engine import DEFAULT_BATCH_SIZE, require_dask, require_pyarrow

    require_pyarrow()
    if scheduler != "serial":
        require_dask()
    from sensgrip.studies.engine import run_study
    from sensgrip.studies.study import parse_grid, summarize_study, tolerance_setup

    csv_out = out.with_suffix(".csv") if write_csv and str(out).strip() else None
    # --out is the Parquet table, so it names .parquet: --out t.csv wrote Parquet into a .csv file; the
    # CSV has its own flag and its name follows from --out's (never the same file)
    check_outputs({"--out": (out, {".parquet"}), "--csv": (csv_out, {".csv"}), "--plot": (plot, {".png"})})
    if samples < 1:
        raise InputError(f"--samples must be at least 1, got {samples}")
    require_run_size("tolerance", float(samples), MAX_STUDY_SAMPLES, force_large, unit="samples (--samples)",
                     quiet=True)
    if batch_size is not None and batch_size < 1:
        raise InputError(f"--batch-size must be at least 1, got {batch_size}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if workers is not None and scheduler != "local":
        # refused, not ignored (F17): serial runs in this process, a scheduler has the workers started for it
        raise InputError(f"--workers {workers} applies to --scheduler local only; with --scheduler {scheduler} it would "
                         "be ignored: drop it")
    if grid:
        grid_name = grid.partition("=")[0].strip()
        for name, value in (("sigma-mm", sigma_mm), ("stiffness-cv", stiffness_cv)):
            if grid_name == name and value is not None:
                raise InputError(f"--{name} {value:g} and --grid {grid} both set the {name}; the grid's values would "
                                 f"win: give one of them")
    for name, value, rule in (("--sigma-mm", sigma_mm, "tolerances.position_sigma_mm"),
                              ("--stiffness-cv", stiffness_cv, "tolerances.stiffness_cv")):
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise InputError(f"{name} must be a non-negative number, got {value}")
        if value is not None:
            check_plausible(rule, name, value)  # um typed as mm, percent as a fraction
    setup = tolerance_setup(design_name, samples=samples, diameters=_diameters(diameters_mm), seed=seed,
                            position_sigma=None if sigma_mm is None else sigma_mm * MM, stiffness_cv=stiffness_cv,
                            grid=parse_grid(grid) if grid else None)
    require_run_size("tolerance", float(samples * len(setup.grid)), MAX_STUDY_SAMPLES, force_large,
                     unit="samples (--samples x --grid points)", quiet=True)
    _check_graspable(setup)
    csv = out.with_suffix(".csv") if write_csv else None
    if scheduler == "local" and workers is None:
        from sensgrip.studies.engine import usable_cpus

        workers, how = usable_cpus()
        if not quiet:
            click.echo(f"LocalCluster: {workers} worker processes (the CPUs this process may run on: {how})", err=True)
    finished_before = resume and out.exists() and not parts_dir_exists(out)
    run = run_study(setup, out, scheduler=None if scheduler == "serial" else scheduler, workers=workers,
                    batch_size=DEFAULT_BATCH_SIZE if batch_size is None else batch_size, resume=resume, csv=csv, progress=not quiet)
    if not run.finished:
        # a run that did not write its table never prints success (F6)
        from sensgrip.studies.engine import parts_dir

        raise SolverError(f"the study did not finish: batches are missing from {parts_dir(out)} (removed by another "
                          f"process?) and {out} was not written; --resume continues it")
    if finished_before:
        click.echo(f"{out} is this study, finished: nothing to resume", err=True)
    click.echo(f"{setup.design.name}: {run.rows} samples ({run.failed} failed) -> {out}"
               + (f", {csv}" if csv else "")
               + f"; {run.evaluated} evaluated in {run.elapsed:.1f} s ({run.samples_per_second:.1f}/s)"
               + (f", {run.batches_skipped} batches resumed from disk" if run.batches_skipped else ""))
    summaries = summarize_study(out, setup)
    from sensgrip.studies.table import read_columns

    all_failed = []
    for spec, summary in zip(setup.grid, summaries):
        click.echo(f"position sigma {spec.position_sigma / MM:g} mm, stiffness cv {spec.stiffness_cv:g}: "
                   "sensitivities are SRC^2 of a linear regression on every perturbation (share of variance; "
                   "|SRC| for an output that exists on part of the samples)")
        for line in summary.lines():
            click.echo("  " + line)
        evaluated = summary.n_samples - summary.n_failed
        every_disk = bool(summary.disks) and all(sum(f.values()) == evaluated for _, f, _ in summary.disks.values())
        if summary.n_samples and (evaluated == 0 or every_disk):
            all_failed.append(f"sigma {spec.position_sigma / MM:g} mm, cv {spec.stiffness_cv:g}")
    if all_failed:
        # a study without one evaluated sample has no result: a non-zero exit, not statistics of nothing
        raise SolverError(f"every sample failed (or failed on every disk) at {'; '.join(all_failed)} (reasons above; each sample's in the "
                          f"'reason' column of {out}): no statistics; loosen the tolerances (--sigma-mm, "
                          "--stiffness-cv) or choose disks the perturbed grippers grasp (--diameters-mm)")
    if plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from sensgrip.plots.tolerance import plot_study

        d_mid = setup.diameters[len(setup.diameters) // 2]
        cols = read_columns(out)
        labels = [f"sigma {s.position_sigma / MM:g} mm, cv {s.stiffness_cv:g}" for s in setup.grid]
        rows = [cols["grid_index"] == g for g in range(len(setup.grid))]

        def series(values: np.ndarray) -> dict[str, np.ndarray]:
            return {lab: values[r] for lab, r in zip(labels, rows)}

        from sensgrip.studies.evaluate import disk_label

        lab = disk_label(d_mid)
        censored = int(np.count_nonzero(np.isfinite(cols[f"transition_i_censored_{lab}_m"])))
        hist = [("free stiffness", series(cols["k_free_n_per_m"]), "k_free_n_per_m"),
                (f"transition region I, {d_mid / MM:g} mm" + (f" ({censored} censored not shown)" if censored else ""),
                 series(cols[f"transition_i_{lab}_m"]), "_m"),
                (f"diameter error, {d_mid / MM:g} mm disk", series(cols[f"diameter_error_{lab}_m"]), "_m"),
                (f"half-contact stiffness, {d_mid / MM:g} mm", series(cols[f"k_half_{lab}_n_per_m"]), "_n_per_m")]
        last = summaries[-1]
        torn = [(f"{name} ({labels[-1]})", last.output(col).sensitivity)
                for name, col in (("free stiffness", "k_free_n_per_m"),
                                  ("transition I (signed)", f"transition_i_{lab}_m"),
                                  ("diameter error", f"diameter_error_{lab}_m"),
                                  ("half-contact stiffness", f"k_half_{lab}_n_per_m"))
                if last.output(col).sensitivity is not None and last.output(col).sensitivity.reliable]
        fig = plot_study(hist, torn).figure
        commit_outputs({plot: figure_png(fig, dpi=FIGURE_DPI)})
        plt.close(fig)
        click.echo(f"figure -> {plot}")
