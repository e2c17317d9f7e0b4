"""Running the demo: the experiments on the twin, the folder written whole, the report regenerated.

:func:`run_demo` runs every experiment of :func:`~sensgrip.demo.results.demo_protocols`
on :class:`~sensgrip.backends.twin.TwinBackend` (through :func:`sensgrip.experiments.run`, the
experiments in parallel: they are independent), writes the logs, the calibration and size files,
``results.json`` and ``report.html`` into a temporary folder next to ``--out`` and moves it into
place only when everything is written: an interrupted run (Ctrl-C) leaves no half-written report.
:func:`regenerate_report` rebuilds ``report.html`` from a folder's logs and JSON without running
the twin.

Folder layout (:data:`LOG_FILE`, ...)::

    report.html        the report (self-contained: figures embedded, no network)
    results.json       every number of the report (SI), the settings, the files
    calibration.toml   Experiment 1's eq 20 calibration (``sensgrip analyze --calibration``)
    size.toml          the diameter regression over the disks (``sensgrip analyze --size``)
    logs/*.csv         the logs of every experiment (measured channels and the truth the report uses)
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import write_calibration
from sensgrip.io._atomic import write_text_atomic
from sensgrip.estimation.size import write_size_model
from sensgrip.experiments import Calibration, Chirp, Grasp, Protocol, Repeatability, VoltageStep, run
from sensgrip.io.csv import read_csv, write_csv
from sensgrip.io.log import Log
from sensgrip.demo.results import DemoAnalysis, DemoSettings, ResultRow, analyse_logs, demo_protocols

__all__ = [
    "CALIBRATION_FILE",
    "DemoOutput",
    "KEPT_TRUTH",
    "LOG_DIR",
    "REPORT_FILE",
    "RegeneratedReport",
    "RESULTS_FILE",
    "SIZE_FILE",
    "differing_rows",
    "read_demo_logs",
    "read_results",
    "regenerate_report",
    "run_demo",
    "run_experiments",
]

REPORT_FILE = "report.html"
RESULTS_FILE = "results.json"
CALIBRATION_FILE = "calibration.toml"
SIZE_FILE = "size.toml"
LOG_DIR = "logs"
RESULTS_KIND = "sensgrip-demo-results"
RESULTS_VERSION = 1
#: truth channels the logs keep, per experiment: the ones the report's truth column and truth
#: curves read (every measured channel is kept; the other truth channels would triple the size)
KEPT_TRUTH: dict[type, tuple[str, ...]] = {
    Calibration: (),
    Grasp: ("true_f_act_n", "true_x_act_m", "true_f_proximal_n", "true_f_distal_n", "true_f_proximal_l_n",
            "true_f_distal_l_n"),
    Repeatability: ("true_x_act_m",),
    Chirp: (),
    VoltageStep: ("true_i_vcm_a", "true_temp_coil_c"),
}

#: progress callback: (steps done, steps in all, label of the step now running)
Progress = Callable[[int, int, str], None]


class DemoOutput:
    """What :func:`run_demo` wrote: the folder, the analysis and the wall times [s]."""

    __slots__ = ("analysis", "directory", "timings")

    def __init__(self, directory: Path, analysis: DemoAnalysis, timings: dict[str, float]) -> None:
        self.directory = directory
        self.analysis = analysis
        self.timings = timings


def _trim(log: Log, protocol: Protocol) -> Log:
    """The log as kept and written: measured channels and the protocol's :data:`KEPT_TRUTH`."""
    truth = KEPT_TRUTH[type(protocol)]
    keep = {n: v for n, v in log.channels.items() if n in log.measured_names or n in truth}
    units = {n: u for n, u in log.units.items() if n in keep}
    return Log(log.time, keep, units, log.metadata)


def _run_one(args: tuple[str, Protocol, int, Path | None]) -> tuple[str, tuple[Any, ...]]:
    """One experiment on a default twin, its CSV written into ``folder`` when given (a process-pool
    task: module level, picklable arguments and result)."""
    name, protocol, seed, folder = args
    log = _trim(run(protocol, TwinBackend(), seed=seed), protocol)
    if folder is not None:
        write_csv(log, folder / f"{name}.csv")
    return name, (log.time, dict(log.channels), dict(log.units), log.metadata.with_truth())


def run_experiments(settings: DemoSettings, *, jobs: int | None = None,
                    on_done: Callable[[str], None] | None = None, log_dir: Path | None = None) -> dict[str, Log]:
    """Run every experiment of the demo on the twin; log name -> Log (truth trimmed, :data:`KEPT_TRUTH`).

    Parameters
    ----------
    settings : DemoSettings
    jobs : int, optional
        Worker processes (default: the machine's cores, no more than the experiments); 1 runs
        everything in this process.
    on_done : callable, optional
        Called with each log's name as it finishes.
    log_dir : Path, optional
        Write each log there as ``<name>.csv`` (by the worker that ran it).
    """
    protocols = demo_protocols(settings)
    # longest first, so the two workers finish together (chirp and repeatability are the long ones)
    order = sorted(protocols, key=lambda n: -_cost(protocols[n]))
    tasks = [(n, protocols[n], settings.seed, log_dir) for n in order]
    jobs = max(1, min(os.cpu_count() or 1, len(tasks))) if jobs is None else jobs
    out: dict[str, Log] = {}
    if jobs == 1:
        for task in tasks:
            name, parts = _run_one(task)
            out[name] = Log(*parts)
            if on_done:
                on_done(name)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for name, parts in pool.map(_run_one, tasks):
                out[name] = Log(*parts)
                if on_done:
                    on_done(name)
    return {n: out[n] for n in protocols}


def _cost(protocol: Protocol) -> int:
    return sum(p.n_samples for p in protocol.profiles())


def _vcm_truth() -> dict[str, float]:
    """The default twin's true eq 19 parameters [SI] (the truth column of the calibration)."""
    cfg = TwinBackend().config
    return {"a": cfg.vcm.kf_a, "b": cfg.vcm.kf_b, "c": cfg.vcm.kf_c, "k": cfg.stage.stiffness}


def results_document(analysis: DemoAnalysis, files: Mapping[str, str], timings: Mapping[str, float]) -> dict[str, Any]:
    """The JSON document of a demo: settings, rows, files, wall times."""
    versions = analysis.calibration_log.metadata.get("versions", {})
    version = versions.get("sensgrip", "?") if isinstance(versions, Mapping) else "?"
    return {"kind": RESULTS_KIND, "version": RESULTS_VERSION, "sensgrip_version": version,
            "settings": analysis.settings.to_dict(), "rows": [r.to_dict() for r in analysis.rows],
            "files": dict(files), "timings_s": {k: round(v, 3) for k, v in timings.items()}}


def read_results(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a demo's ``results.json``."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: no such file (a sensgrip demo folder holds {RESULTS_FILE})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{p}: not UTF-8 text (byte {exc.start}); a demo's {RESULTS_FILE} is JSON") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("kind") != RESULTS_KIND:
        raise InputError(f"{p}: not a sensgrip demo results file (kind {doc.get('kind') if isinstance(doc, dict) else None!r})")
    if doc.get("version") != RESULTS_VERSION:
        raise InputError(f"{p}: results version {doc.get('version')!r} is not supported (expected {RESULTS_VERSION})")
    return doc


def read_demo_logs(directory: str | os.PathLike[str], settings: DemoSettings) -> dict[str, Log]:
    """The logs of a demo folder, by name (one clear error for a missing one)."""
    d = Path(directory) / LOG_DIR
    logs = {}
    for name in demo_protocols(settings):
        path = d / f"{name}.csv"
        if not path.is_file():
            raise InputError(f"{path}: missing; the demo folder is incomplete (run sensgrip demo again)")
        logs[name] = read_csv(path)
    return logs


def _check_out(out: Path, force: bool) -> None:
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        # a demo writes a folder and never deletes a file, a link or a device to make room for it
        # (with --force a FIFO had been unlinked; /dev/full as root would have been)
        raise InputError(f"--out {out}: exists and is not a folder (a file, a link or a device); sensgrip demo writes "
                         "a folder and replaces only a previous demo's: give another --out")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise InputError(f"--out {out}: is not empty; give --force to replace a previous demo's folder")
        try:
            read_results(out / RESULTS_FILE)
        except InputError as exc:
            # --force replaces a previous demo's output, never an arbitrary folder (--out ~ --force)
            raise InputError(f"--out {out}: is not empty and is not a sensgrip demo folder ({exc}); --force replaces "
                             "only a previous demo's folder: give an empty or new --out") from None
    parent = out.resolve().parent
    if not parent.is_dir():
        raise InputError(f"--out {out}: its parent folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: cannot write in {parent} (permission denied)")


def _move_into_place(tmp: Path, out: Path) -> None:
    """Replace ``out`` (absent, an empty folder or a previous demo's, :func:`_check_out`) by the finished
    ``tmp`` folder (same parent, so a rename)."""
    if out.is_dir() and any(out.iterdir()):
        trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rename(out, trash / "old")
        os.rename(tmp, out)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        if out.is_dir():
            out.rmdir()
        os.rename(tmp, out)


def _umask_mode() -> int:
    """The permission bits a plain mkdir would give a folder under the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


def write_folder(folder: Path, logs: Mapping[str, Log], analysis: DemoAnalysis, timings: dict[str, float],
                 say: Callable[[str], None], jobs: int | None = None) -> None:
    """Write logs, calibration, size file, results.json and report.html into ``folder``."""
    from sensgrip.demo.render import render_demo_report

    files = {name: f"{LOG_DIR}/{name}.csv" for name in logs}
    missing = [rel for rel in files.values() if not (folder / rel).is_file()]
    if missing:
        raise RuntimeError(f"write_folder: the experiments did not write {', '.join(missing)}")
    write_calibration(folder / CALIBRATION_FILE, analysis.calibration)
    files["calibration"] = CALIBRATION_FILE
    if analysis.size_model is not None:
        write_size_model(folder / SIZE_FILE, analysis.size_model)
        files["size"] = SIZE_FILE
    doc = results_document(analysis, files, timings)
    write_text_atomic(folder / RESULTS_FILE, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    say("render report.html")
    html = render_demo_report(analysis, doc, jobs=jobs)
    write_text_atomic(folder / REPORT_FILE, html)


def run_demo(out: str | os.PathLike[str], settings: DemoSettings | None = None, *, force: bool = False,
             jobs: int | None = None, progress: Progress | None = None) -> DemoOutput:
    """Run the demo and write its folder ``out`` (module notes).

    Parameters
    ----------
    out : path
        Destination folder; must be absent or empty unless ``force``.
    settings : DemoSettings, optional
        Quick or full, and the seed.
    force : bool
        Replace a previous demo's folder (one holding its ``results.json``); never a file, a link,
        a device or another folder.
    jobs : int, optional
        Worker processes for the experiments (default: the cores).
    progress : callable, optional
        ``progress(done, total, label)`` before each step.

    Raises
    ------
    InputError
        ``out`` is not empty (without ``force``), not a folder, or not writable: one line.
    """
    settings = settings or DemoSettings()
    out = Path(out)
    _check_out(out, force)
    protocols = demo_protocols(settings)
    total = 1 + len(protocols) + 5 + len(settings.disks_mm) + 1  # the say() calls below and in analyse_logs
    state = {"done": 0}

    def say(label: str) -> None:
        if progress:
            progress(state["done"], total, label)
        state["done"] += 1

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.resolve().parent))
        # mkdtemp makes it 0700: the finished folder gets what a plain mkdir would (the report is for others too)
        tmp.chmod(_umask_mode())
    except OSError as exc:
        raise InputError(f"--out {out}: cannot create a folder next to it ({exc.strerror})") from None
    try:
        say("run the twin experiments")
        (tmp / LOG_DIR).mkdir()
        logs = run_experiments(settings, jobs=jobs, on_done=lambda name: say(f"ran {name}"), log_dir=tmp / LOG_DIR)
        timings["experiments"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        analysis = analyse_logs(logs, settings, vcm_truth=_vcm_truth(), progress=say)
        timings["analysis"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        write_folder(tmp, logs, analysis, timings, say, jobs)
        timings["write"] = time.perf_counter() - t2
        _move_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # Ctrl-C or an error: nothing half-written stays
        raise
    timings["total"] = time.perf_counter() - t0
    if progress:
        progress(total, total, "done")
    return DemoOutput(out, analysis, timings)


def regenerate_report(directory: str | os.PathLike[str], *, progress: Progress | None = None,
                      jobs: int | None = None) -> RegeneratedReport:
    """Rebuild ``report.html`` of a demo folder from its logs and ``results.json`` (no twin run).

    The tables come from ``results.json``; the figures are drawn again from the logs by the same
    estimators, which also recompute every number: the rows that no longer agree with the JSON
    (logs edited, another sensgrip version) are returned so the caller can say so.
    """
    from sensgrip.demo.render import render_demo_report

    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"{d}: not a folder (give the --out folder of sensgrip demo)")
    doc = read_results(d / RESULTS_FILE)
    settings = DemoSettings.from_dict(doc["settings"])
    if progress:
        progress(0, 3, "read logs")
    logs = read_demo_logs(d, settings)
    if progress:
        progress(1, 3, "analyse")
    analysis = analyse_logs(logs, settings, vcm_truth=_vcm_truth())
    rows = tuple(ResultRow.from_dict(r) for r in doc["rows"])
    differ = differing_rows(rows, analysis.rows)
    analysis = _with_rows(analysis, rows)
    if progress:
        progress(2, 3, "render")
    write_text_atomic(d / REPORT_FILE, render_demo_report(analysis, doc, jobs=jobs))
    if progress:
        progress(3, 3, "done")
    return RegeneratedReport(d / REPORT_FILE, differ)


#: recomputed numbers agree with the JSON's to this relative tolerance (CSV floats round-trip
#: exactly and the estimators are deterministic, so only float reassociation can differ)
RECOMPUTE_RTOL = 1e-9


def differing_rows(saved: Sequence[ResultRow], recomputed: Sequence[ResultRow]) -> tuple[str, ...]:
    """Keys of the rows whose numbers differ between ``results.json`` and a recomputation from the logs
    (rows present in only one of them count as differing)."""
    again = {r.key: r for r in recomputed}
    out = [r.key for r in saved if r.key not in again]
    out += [k for k in again if k not in {r.key for r in saved}]
    for r in saved:
        other = again.get(r.key)
        if other is None:
            continue
        for name in ("thesis", "sensgrip", "sigma", "truth"):
            a, b = getattr(r, name), getattr(other, name)
            if (a is None) != (b is None) or (a is not None and not math.isclose(a, b, rel_tol=RECOMPUTE_RTOL,
                                                                                  abs_tol=1e-300)):
                out.append(r.key)
                break
    return tuple(out)


class RegeneratedReport(NamedTuple):
    """What :func:`regenerate_report` did: the page's path and the rows whose numbers the logs no
    longer give (empty when the folder is consistent)."""

    path: Path
    differing: tuple[str, ...]


def _with_rows(analysis: DemoAnalysis, rows: tuple[ResultRow, ...]) -> DemoAnalysis:
    import dataclasses

    return dataclasses.replace(analysis, rows=rows)
