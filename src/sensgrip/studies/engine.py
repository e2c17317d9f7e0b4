"""The study engine: batches of pure evaluations on Dask (or in process), streamed to disk.

Where it runs
    :func:`dask_client` opens a ``dask.distributed`` client: ``"local"`` starts a LocalCluster on
    this machine (worker *processes*, one thread each, as many as cores unless ``workers`` says
    otherwise), any other string is the address of a running scheduler (``tcp://host:8786``).
    An address that does not answer within ``connect_timeout`` seconds raises
    :class:`SchedulerUnreachableError` (an :class:`~sensgrip.errors.InputError`: exit code 2).
    ``scheduler=None`` runs the same batches serially in this process (the reference path of
    the tests).

How it runs
    :func:`run_batches` submits one task per batch, at most ``max_in_flight`` at a time (twice the
    worker threads by default: each worker has the next batch queued, and the client never holds
    more than that many results), and hands each finished batch to a callback, which writes it
    to disk and drops it: client memory stays flat in the number of samples.  The study setup is
    scattered to the workers once.  A batch should take about a second (tens of samples), so
    the scheduler's overhead of about a millisecond per task stays below 1 %.

What it runs
    :func:`run_study` (a tolerance study, :mod:`sensgrip.studies.evaluate`), with part files,
    resume and the final combine (:mod:`sensgrip.studies.table`); :class:`DaskMap` a map-like
    callable for population evaluations such as ``scipy.optimize.differential_evolution(...,
    workers=DaskMap(...))`` in ``scripts/fit_linkage.py``.

Dask and pyarrow are optional (``pip install 'sensgrip[dask]'``) and imported lazily here;
without them :class:`DaskMissingError` says how to get them.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import shutil
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sensgrip.errors import InputError, SensgripError
from sensgrip.io._atomic import write_text_atomic
from sensgrip.studies.evaluate import SLIDER_GRID_POINTS, STATUS_FAILED, StudySetup, evaluate_batch
from sensgrip.studies.progress import Progress
from sensgrip.studies.table import PART_PATTERN, combine_parts, part_name, to_arrow, write_csv, write_part
from sensgrip.validation import require_integer, require_positive

__all__ = ["DEFAULT_BATCH_SIZE", "INSTALL_HINT", "DaskMap", "DaskMissingError", "SchedulerUnreachableError",
           "StudyRun", "dask_client", "plan_batches", "require_dask", "require_pyarrow", "run_batches",
           "run_study"]

#: the one-line hint of a missing optional dependency
INSTALL_HINT = "pip install 'sensgrip[dask]'"
#: samples per batch: about 0.1 s each (3 disks, nylon), so a batch is ~2 s of work, far above
#: the ~1 ms a task costs the scheduler, and small enough to balance 2-64 workers at N = 1000
DEFAULT_BATCH_SIZE = 20
#: seconds to wait for an existing scheduler before giving up
CONNECT_TIMEOUT = 3.0
#: name of the manifest in a study's parts folder
MANIFEST = "study.json"


class DaskMissingError(SensgripError, ImportError):
    """dask.distributed or pyarrow is not installed (the message says how to install it)."""


class SchedulerUnreachableError(InputError):
    """The Dask scheduler address does not answer."""


def require_dask() -> Any:
    """Import and return ``dask.distributed``, or raise :class:`DaskMissingError`."""
    try:
        import distributed
    except ImportError as exc:
        raise DaskMissingError(f"this needs dask.distributed, which is not installed: {INSTALL_HINT}") from None
    return distributed


def require_pyarrow() -> Any:
    """Import and return ``pyarrow``, or raise :class:`DaskMissingError`."""
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401  (the submodule the table functions use)
    except ImportError:
        raise DaskMissingError(f"this needs pyarrow (Parquet tables), which is not installed: {INSTALL_HINT}") from None
    return pyarrow


@contextmanager
def dask_client(scheduler: str = "local", workers: int | None = None,
                connect_timeout: float = CONNECT_TIMEOUT) -> Iterator[Any]:
    """A ``distributed.Client`` on a LocalCluster (``"local"``) or on an existing scheduler.

    Parameters
    ----------
    scheduler : str
        ``"local"`` or a scheduler address.
    workers : int or None
        LocalCluster worker processes (one thread each); None for every core.  Ignored for an
        existing scheduler (its workers are what they are).
    connect_timeout : float
        Seconds to wait for an existing scheduler [s].

    Raises
    ------
    DaskMissingError, SchedulerUnreachableError, InputError
    """
    distributed = require_dask()
    if not isinstance(scheduler, str) or not scheduler:
        raise InputError(f"scheduler must be 'local' or a scheduler address such as tcp://host:8786, got {scheduler!r}")
    if scheduler == "local":
        n = (os.cpu_count() or 1) if workers is None else require_integer("dask_client", "workers", workers, low=1)
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                           dashboard_address=":0", silence_logs=logging.CRITICAL)
        try:
            client = distributed.Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
        return
    timeout = require_positive("dask_client", "connect_timeout", connect_timeout, "s")
    try:
        client = distributed.Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise SchedulerUnreachableError(
            f"scheduler {scheduler!r} did not answer within {timeout:g} s ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); give --scheduler local or the address of a "
            "running dask scheduler (tcp://host:8786)") from None
    try:
        yield client
    finally:
        client.close()


def _threads(client: Any) -> int:
    return max(1, sum(client.nthreads().values()))


def run_batches(func: Callable[..., Any], shared: Any, tasks: Sequence[tuple], on_result: Callable[[tuple, Any], None],
                client: Any | None = None, max_in_flight: int | None = None) -> None:
    """Evaluate ``func(shared, *task)`` for every task; call ``on_result(task, value)`` as each ends.

    ``client`` None runs in this process, in task order.  With a client, results arrive in
    completion order, at most ``max_in_flight`` tasks are queued or held at once (default twice
    the worker threads), and ``shared`` is scattered once to every worker.  A task that raises
    stops the run with its exception (results already handed on stay handed on).
    """
    if client is None:
        for task in tasks:
            on_result(task, func(shared, *task))
        return
    distributed = require_dask()
    limit = max_in_flight or 2 * _threads(client)
    # a key of its own per run (hash=False): a hashed key is shared with an earlier run of the same
    # setup, whose late release can drop the data under this run's tasks ("lost dependencies")
    shared_future = client.scatter(shared, broadcast=True, hash=False)
    pending = iter(tasks)
    running: dict[Any, tuple] = {}

    def submit(n: int) -> None:
        for _ in range(n):
            task = next(pending, None)
            if task is None:
                return
            fut = client.submit(func, shared_future, *task, pure=False)
            running[fut] = task
            queue.add(fut)

    queue = distributed.as_completed()
    submit(limit)
    for fut in queue:
        task = running.pop(fut)
        value = fut.result()
        fut.release()
        on_result(task, value)
        submit(1)


# -- a tolerance study --------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    path : Path
        The combined Parquet table.
    rows : int
        Rows written (samples x grid points).
    failed : int
        Samples recorded as failed.
    batches_run, batches_skipped : int
        Batches evaluated now / found finished on disk (``resume``).
    elapsed : float
        Wall time of the evaluation [s] (after the cluster is up).
    evaluated : int
        Rows evaluated now (skipped batches excluded).
    finished : bool
        Every batch is written and ``path`` holds the combined table; False for a study stopped
        by ``max_batches`` (resumable, no combined file yet).
    """

    path: Path
    rows: int
    failed: int
    batches_run: int
    batches_skipped: int
    elapsed: float
    evaluated: int
    finished: bool

    @property
    def samples_per_second(self) -> float:
        """Rows evaluated now per second of wall time [1/s]."""
        return 0.0 if self.elapsed <= 0 else self.evaluated / self.elapsed


def plan_batches(n_samples: int, n_grid: int, batch_size: int) -> list[tuple[int, int, int]]:
    """Tasks ``(grid_index, start, stop)`` covering every sample of every grid point, in order."""
    n_samples = require_integer("plan_batches", "n_samples", n_samples, low=1)
    batch_size = require_integer("plan_batches", "batch_size", batch_size, low=1)
    return [(g, s, min(s + batch_size, n_samples)) for g in range(n_grid) for s in range(0, n_samples, batch_size)]


def _fingerprint(setup: StudySetup, batch_size: int) -> str:
    """What must match for a resumed study to continue an earlier one (reprs are deterministic)."""
    key = repr((setup.design, setup.grid, setup.diameters, setup.seed, setup.n_samples, batch_size,
                SLIDER_GRID_POINTS))
    return hashlib.sha256(key.encode()).hexdigest()


def parts_dir(out: Path) -> Path:
    """The folder of a study's part files: ``<out>.parts``."""
    return out.with_name(out.name + ".parts")


def _prepare_parts(out: Path, setup: StudySetup, batch_size: int, resume: bool) -> tuple[Path, set[str]]:
    folder = parts_dir(out)
    manifest = {"fingerprint": _fingerprint(setup, batch_size), "n_samples": setup.n_samples,
                "grid": len(setup.grid), "batch_size": batch_size, "seed": setup.seed}
    if folder.exists():
        if not resume:
            raise InputError(f"{folder} holds the parts of an earlier, unfinished study; pass --resume to continue "
                             "it or delete the folder to start again")
        try:
            old = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise InputError(f"{folder}: no readable {MANIFEST}; it is not the parts folder of a study") from None
        if old.get("fingerprint") != manifest["fingerprint"]:
            raise InputError(f"{folder}: the parts belong to a different study (design, tolerances, disks, seed, "
                             f"samples or batch size differ: it was {old}); --resume continues the same study only")
        done = {p.name for p in folder.iterdir() if PART_PATTERN.match(p.name)}
        return folder, done
    folder.mkdir(parents=True)
    write_text_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))
    return folder, set()


def run_study(setup: StudySetup, out: Path, *, scheduler: str | None = "local", workers: int | None = None,
              batch_size: int = DEFAULT_BATCH_SIZE, resume: bool = False, csv: Path | None = None,
              progress: bool | Callable[[int, int], None] = True, max_batches: int | None = None,
              client: Any | None = None) -> StudyRun:
    """Run a tolerance study and write its table to ``out`` (Parquet; ``csv`` too on request).

    Parameters
    ----------
    setup : StudySetup
    out : Path
        The Parquet table; its parts go to ``<out>.parts/`` until the end.
    scheduler : str or None
        ``"local"``, a scheduler address, or None for the serial in-process path.
    workers : int or None
        LocalCluster workers (None: every core).
    batch_size : int
        Samples per task.
    resume : bool
        Continue an unfinished study from its part files (same study only).
    csv : Path or None
        Also write the table as CSV.
    progress : bool or callable
        A progress bar on stderr (tqdm or rich when installed, plain lines otherwise), nothing,
        or ``callback(done, total)`` per finished batch.
    max_batches : int or None
        Stop after this many batches (the study stays resumable); None runs to the end.
    client : distributed.Client or None
        An open client to use instead of opening one from ``scheduler``.

    Returns
    -------
    StudyRun
    """
    require_pyarrow()
    out = Path(out)
    batch_size = require_integer("run_study", "batch_size", batch_size, low=1)
    if client is None and scheduler is not None:
        # connect first: a scheduler that does not answer must not leave a parts folder behind
        with dask_client(scheduler, workers) as own:
            return run_study(setup, out, scheduler=scheduler, batch_size=batch_size, resume=resume, csv=csv,
                             progress=progress, max_batches=max_batches, client=own)
    tasks = plan_batches(setup.n_samples, len(setup.grid), batch_size)
    folder, done = _prepare_parts(out, setup, batch_size, resume)
    todo = [t for t in tasks if part_name(*t) not in done]
    skipped = len(tasks) - len(todo)
    if max_batches is not None:
        todo = todo[:require_integer("run_study", "max_batches", max_batches, low=0)]
    names = setup.columns()
    total = setup.n_samples * len(setup.grid)
    counter = {"rows": skipped_rows(tasks, done), "run": 0, "failed": 0}
    bar = progress if callable(progress) else Progress(total, enabled=bool(progress), initial=counter["rows"])

    def on_result(task: tuple, cols: dict[str, list]) -> None:
        write_part(folder / part_name(*task), to_arrow(cols, names))
        counter["rows"] += task[2] - task[1]
        counter["run"] += 1
        bar(counter["rows"], total)

    t0 = time.perf_counter()
    try:
        run_batches(evaluate_batch, setup, todo, on_result, client=client)
    finally:
        if not callable(progress):
            bar.close()
    elapsed = time.perf_counter() - t0
    evaluated = sum(t[2] - t[1] for t in todo)
    finished = {p.name for p in folder.iterdir() if PART_PATTERN.match(p.name)}
    if any(part_name(*t) not in finished for t in tasks):
        return StudyRun(out, counter["rows"], 0, counter["run"], skipped, elapsed, evaluated, finished=False)
    rows = combine_parts([folder / part_name(*t) for t in tasks], out)
    failed = _count_failed(out)
    if csv is not None:
        write_csv(out, Path(csv))
    shutil.rmtree(folder)
    return StudyRun(out, rows, failed, counter["run"], skipped, elapsed, evaluated, finished=True)


def skipped_rows(tasks: Sequence[tuple[int, int, int]], done: set[str]) -> int:
    """Rows of the tasks whose part file is already written."""
    return sum(t[2] - t[1] for t in tasks if part_name(*t) in done)


def _count_failed(path: Path) -> int:
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    status = pq.read_table(path, columns=["status"]).column("status")
    return int(pc.sum(pc.equal(status, STATUS_FAILED)).as_py() or 0)


# -- a map for population evaluations -----------------------------------------------------------

def _apply_chunk(func: Callable[[Any], Any], items: list[Any]) -> list[Any]:
    return [func(item) for item in items]


class DaskMap:
    """A map-like callable on a Dask client: ``DaskMap(...)(func, iterable) -> list``, in order.

    Use as ``differential_evolution(..., workers=DaskMap(...))`` (SciPy calls it once per
    generation with the whole population).  Items are grouped into about ``chunks_per_thread``
    tasks per worker thread, so that scheduling overhead stays small against one evaluation.

    Parameters
    ----------
    scheduler : str
        ``"local"`` or a scheduler address.
    workers : int or None
        LocalCluster workers (None: every core).
    chunks_per_thread : int
        Tasks per worker thread and call (more balances uneven evaluations better).
    client : distributed.Client or None
        An open client to use (not closed by :meth:`close`) instead of opening one.
    """

    def __init__(self, scheduler: str = "local", workers: int | None = None, chunks_per_thread: int = 2,
                 client: Any | None = None) -> None:
        self.chunks_per_thread = require_integer("DaskMap", "chunks_per_thread", chunks_per_thread, low=1)
        self._context: Any = None
        if client is None:
            self._context = dask_client(scheduler, workers)
            client = self._context.__enter__()
        self.client = client

    def __call__(self, func: Callable[[Any], Any], iterable: Iterable[Any]) -> list[Any]:
        items = list(iterable)
        if not items:
            return []
        n_chunks = min(len(items), self.chunks_per_thread * _threads(self.client))
        size = math.ceil(len(items) / n_chunks)
        chunks = [items[i:i + size] for i in range(0, len(items), size)]
        futures = [self.client.submit(_apply_chunk, func, c, pure=False) for c in chunks]
        return [value for chunk in self.client.gather(futures) for value in chunk]

    def close(self) -> None:
        """Shut the client (and a LocalCluster it started) down."""
        if self._context is not None:
            self._context.__exit__(None, None, None)
            self._context = None

    def __enter__(self) -> "DaskMap":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
