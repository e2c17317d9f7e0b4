"""The study engine: batches of pure evaluations on Dask (or in process), streamed to disk.

Where it runs
    :func:`dask_client` opens a ``dask.distributed`` client: ``"local"`` starts a LocalCluster on
    this machine (worker *processes*, one thread each, one per CPU this process may run on,
    :func:`usable_cpus`, unless ``workers`` says otherwise), any other string is the address of a
    running scheduler (``tcp://host:8786``).  The address is checked first (a malformed one says
    so), then asked who it is within ``connect_timeout`` seconds in all (a port that accepts TCP
    but is no dask scheduler hung ``Client`` before), then given ``worker_timeout`` seconds to
    show a worker; each failure raises :class:`SchedulerUnreachableError` (an
    :class:`~sensgrip.errors.InputError`: exit code 2).  A cluster that loses the task of a
    batch (its workers killed or gone) raises :class:`StudyInterruptedError`.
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

import asyncio
import concurrent.futures
import hashlib
import json
import logging
import math
import os
import re
import shutil
import socket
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
from sensgrip.studies.table import (PART_PATTERN, combine_parts, part_name, read_study_metadata, to_arrow, write_csv,
                                    write_part)
from sensgrip.units import MM
from sensgrip.validation import require_integer, require_positive

__all__ = ["DEFAULT_BATCH_SIZE", "INSTALL_HINT", "DaskMap", "DaskMissingError", "SchedulerUnreachableError",
           "StudyInterruptedError", "StudyLockedError", "StudyRun", "dask_client", "plan_batches", "require_dask",
           "require_pyarrow", "run_batches", "run_study", "study_settings", "usable_cpus"]

#: the one-line hint of a missing optional dependency
INSTALL_HINT = "pip install 'sensgrip[dask]'"
#: samples per batch: about 0.1 s each (3 disks, nylon), so a batch is ~2 s of work, far above
#: the ~1 ms a task costs the scheduler, and small enough to balance 2-64 workers at N = 1000
DEFAULT_BATCH_SIZE = 20
#: seconds to wait for an existing scheduler before giving up
CONNECT_TIMEOUT = 3.0
#: seconds an existing scheduler may take to show its first worker before the study gives up
WORKER_TIMEOUT = 10.0
#: name of the manifest in a study's parts folder
MANIFEST = "study.json"
#: name of the lock file in a study's parts folder (pid and host of the writer)
LOCK = "lock"
#: version of the table layout in the fingerprint: 2 added the per-disk status and censored transition columns
TABLE_FORMAT = 2
#: address schemes distributed can connect to
_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
_ADDRESS = re.compile(r"^(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})/?$")


class DaskMissingError(SensgripError, ImportError):
    """dask.distributed or pyarrow is not installed (the message says how to install it)."""


class SchedulerUnreachableError(InputError):
    """The Dask scheduler address is malformed, does not answer, is no scheduler, or has no workers."""


class StudyLockedError(InputError):
    """Another process is writing the study's parts folder."""


class StudyInterruptedError(SensgripError, RuntimeError):
    """The cluster lost its workers during a study; the finished parts are kept for ``--resume``."""


def usable_cpus() -> tuple[int, str]:
    """The CPUs this process may run on, and how that was found (for the default worker count).

    ``os.cpu_count()`` counts the machine's CPUs and ignores what a batch scheduler gives the job:
    the CPU affinity (``taskset``, SLURM's cpuset: :func:`os.sched_getaffinity`) and a cgroup v2
    CPU quota (``/sys/fs/cgroup/cpu.max``, "quota period", rounded up).  The smaller one wins.
    """
    how = []
    try:
        n = len(os.sched_getaffinity(0))
        how.append(f"CPU affinity {n}")
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
        how.append(f"os.cpu_count {n}")
    try:
        quota, period = Path("/sys/fs/cgroup/cpu.max").read_text(encoding="ascii").split()[:2]
        if quota != "max":
            q = max(1, math.ceil(int(quota) / int(period)))
            how.append(f"cgroup quota {q}")
            n = min(n, q)
    except (OSError, ValueError):
        pass
    return max(1, n), ", ".join(how)


def _check_address(scheduler: str) -> str:
    m = _ADDRESS.match(scheduler)
    if m is None or (m.group("scheme") or "tcp") not in _SCHEMES or not 0 < int(m.group("port")) < 65536:
        raise SchedulerUnreachableError(
            f"scheduler address {scheduler!r} is malformed: expected tcp://HOST:PORT (e.g. tcp://node1:8786; "
            f"schemes {', '.join(_SCHEMES)}), 'local' or 'serial'")
    return scheduler if m.group("scheme") else f"tcp://{scheduler}"


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
        return await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def _probe_scheduler(address: str, timeout: float) -> None:
    """Ask ``address`` who it is, within ``timeout`` seconds in all: a port that accepts TCP but
    speaks another protocol (a dashboard's HTTP port) made ``distributed.Client`` hang (F10)."""
    m = _ADDRESS.match(address)
    if m is not None and (m.group("scheme") or "tcp") == "tcp":
        # a plain TCP connect first: nothing listening is "did not answer"; only a port that accepts
        # and then stays silent is "another protocol" (distributed's connect retries a refused port
        # until the same timeout as the probe's, and which fired first had decided the message)
        try:
            socket.create_connection((m.group("host").strip("[]"), int(m.group("port"))), timeout=timeout).close()
        except OSError as exc:
            raise SchedulerUnreachableError(
                f"scheduler {address!r} did not answer within {timeout:g} s ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); give --scheduler local or the address "
                "of a running dask scheduler (tcp://host:8786)") from None
    pool = concurrent.futures.ThreadPoolExecutor(1)
    try:
        reply = pool.submit(asyncio.run, _identity(address, timeout)).result(timeout=timeout + 1.0)
    except (concurrent.futures.TimeoutError, TimeoutError, asyncio.TimeoutError):
        raise SchedulerUnreachableError(
            f"scheduler {address!r} did not answer as a dask scheduler within {timeout:g} s (it accepts connections "
            "but does not speak dask's protocol: a dashboard port such as 8787 instead of 8786?); give --scheduler "
            "local or the address of a running dask scheduler (tcp://host:8786)") from None
    except (OSError, ValueError, TypeError) as exc:
        raise SchedulerUnreachableError(
            f"scheduler {address!r} did not answer within {timeout:g} s ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); give --scheduler local or the address of a "
            "running dask scheduler (tcp://host:8786)") from None
    finally:
        pool.shutdown(wait=False)
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise SchedulerUnreachableError(f"{address!r} answered but is no dask scheduler (it is a {kind}); give the "
                                        "scheduler's address (tcp://host:8786)")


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
def dask_client(scheduler: str = "local", workers: int | None = None, connect_timeout: float = CONNECT_TIMEOUT,
                worker_timeout: float = WORKER_TIMEOUT) -> Iterator[Any]:
    """A ``distributed.Client`` on a LocalCluster (``"local"``) or on an existing scheduler.

    Parameters
    ----------
    scheduler : str
        ``"local"`` or a scheduler address.
    workers : int or None
        LocalCluster worker processes (one thread each); None for the CPUs this process may run
        on (:func:`usable_cpus`).  Must be None for an existing scheduler (its workers are what
        they are; the command line refuses the combination).
    connect_timeout : float
        Seconds to wait for an existing scheduler to answer as one [s].
    worker_timeout : float
        Seconds to wait for an existing scheduler's first worker [s].

    Raises
    ------
    DaskMissingError, SchedulerUnreachableError, InputError
    """
    distributed = require_dask()
    if not isinstance(scheduler, str) or not scheduler:
        raise InputError(f"scheduler must be 'local' or a scheduler address such as tcp://host:8786, got {scheduler!r}")
    if scheduler == "local":
        n = usable_cpus()[0] if workers is None else require_integer("dask_client", "workers", workers, low=1)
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
    if workers is not None:
        raise InputError(f"workers={workers} applies to a LocalCluster only; the scheduler {scheduler!r} has the "
                         "workers that were started for it")
    timeout = require_positive("dask_client", "connect_timeout", connect_timeout, "s")
    wait = require_positive("dask_client", "worker_timeout", worker_timeout, "s")
    address = _check_address(scheduler)
    _probe_scheduler(address, timeout)
    try:
        client = distributed.Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise SchedulerUnreachableError(
            f"scheduler {scheduler!r} did not answer within {timeout:g} s ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); give --scheduler local or the address of a "
            "running dask scheduler (tcp://host:8786)") from None
    try:
        try:
            client.wait_for_workers(1, timeout=wait)
        except (TimeoutError, OSError):
            raise SchedulerUnreachableError(
                f"scheduler {scheduler!r} has no workers (none within {wait:g} s); start some (dask worker "
                f"{address}) and run again") from None
        yield client
    finally:
        client.close()


def _lost_worker_errors(distributed: Any) -> tuple[type[BaseException], ...]:
    """What ``Future.result`` raises when workers, not the task, failed."""
    kinds: list[type[BaseException]] = [asyncio.CancelledError, concurrent.futures.CancelledError]
    for name in ("KilledWorker", "FutureCancelledError", "CommClosedError"):
        for mod in (distributed, getattr(distributed, "client", None), getattr(distributed, "comm", None),
                    getattr(getattr(distributed, "comm", None), "core", None), getattr(distributed, "scheduler", None)):
            kind = getattr(mod, name, None) if mod is not None else None
            if isinstance(kind, type) and issubclass(kind, BaseException):
                kinds.append(kind)
                break
    return tuple(kinds)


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
    lost = _lost_worker_errors(distributed)
    for fut in queue:
        task = running.pop(fut)
        try:
            value = fut.result()
        except lost as exc:
            # the cluster, not the evaluation, failed (a worker killed, the last one gone): the caller keeps what
            # was handed on and says how to continue
            raise StudyInterruptedError(f"the cluster lost the task of batch {task} ({type(exc).__name__}: "
                                        f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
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


def study_settings(setup: StudySetup) -> dict[str, Any]:
    """What must match for parts and tables to belong to the same sample stream (JSON-able).

    The sample count and batch size are not in it: sample i's draws depend on (seed, i) only
    (:func:`~sensgrip.studies.evaluate.sample_rng`), so a study with more samples or other
    batches continues the same stream.  The design enters as the SHA-256 of its repr (frozen
    dataclasses of floats and strings: deterministic across processes).
    """
    return {"table_format": TABLE_FORMAT,
            "design": setup.design.name,
            "design_digest": hashlib.sha256(repr(setup.design).encode()).hexdigest()[:16],
            "seed": setup.seed,
            "disks_mm": [round(d / MM, 9) for d in setup.diameters],
            "tolerances": [{"position_sigma_mm": round(t.position_sigma / MM, 12), "stiffness_cv": t.stiffness_cv,
                            "points": list(t.point_names(setup.design))} for t in setup.grid],
            "slider_grid_points": SLIDER_GRID_POINTS}


def _fingerprint(settings: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()


def _differences(old: dict[str, Any], new: dict[str, Any]) -> str:
    """``seed 4 (there) vs 3 (now); disks_mm ...``: the settings that differ."""
    keys = sorted(set(old) | set(new))
    return "; ".join(f"{k} {old.get(k, 'absent')} (there) vs {new.get(k, 'absent')} (now)" for k in keys
                     if old.get(k) != new.get(k))


def parts_dir(out: Path) -> Path:
    """The folder of a study's part files: ``<out>.parts``."""
    return out.with_name(out.name + ".parts")


@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold ``folder/lock`` (pid, host) while this process writes the folder; refuse a live other writer.

    Two copies of a requeued cluster job on one ``--out`` removed each other's parts and both
    printed success (F6).  The lock is created exclusively (``O_EXCL``); a lock of this host
    whose pid is gone is stale and taken over; one of another host cannot be checked and is
    refused (the message says how to remove it).
    """
    lock = folder / LOCK
    mine = f"{os.getpid()} {socket.gethostname()} {time.strftime('%Y-%m-%dT%H:%M:%S')}"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid_text, host, *since = lock.read_text(encoding="utf-8").split()
                pid = int(pid_text)
            except (OSError, ValueError):
                pid, host, since = -1, "?", []
            if host == socket.gethostname() and pid > 0 and not _alive(pid):
                lock.unlink(missing_ok=True)  # stale: its writer is gone
                continue
            raise StudyLockedError(f"{folder} is being written by another study (pid {pid} on host {host}"
                                   f"{' since ' + since[0] if since else ''}); wait for it to end, or delete {lock} "
                                   "if that process is gone") from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(mine + "\n")
        break
    try:
        yield
    finally:
        try:
            if lock.read_text(encoding="utf-8").strip() == mine:
                lock.unlink()
        except OSError:
            pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _check_part(path: Path, fingerprint: str, settings: dict[str, Any]) -> tuple[int, int, int]:
    """The (grid, start, stop) of a part file, after checking it is whole and of this study."""
    g, start, stop = (int(v) for v in PART_PATTERN.match(path.name).groups())
    try:
        meta, rows = read_study_metadata(path)
    except SensgripError as exc:
        raise InputError(f"{path}: {exc}; delete it and --resume again (its batch is computed anew)") from None
    if meta is None or meta.get("fingerprint") != fingerprint:
        other = {} if meta is None else meta.get("settings", {})
        why = "carries no study fingerprint" if meta is None else f"belongs to another study ({_differences(other, settings)})"
        raise InputError(f"{path} {why}; remove it from the folder and --resume again")
    if rows != stop - start:
        raise InputError(f"{path} holds {rows} rows, its name says {stop - start}; delete it and --resume again")
    return g, start, stop


def _prepare_parts(out: Path, setup: StudySetup, batch_size: int, resume: bool,
                   settings: dict[str, Any]) -> dict[tuple[int, int, int], Path]:
    """Check (or start) the parts folder; return the parts already written, by (grid, start, stop)."""
    folder = parts_dir(out)
    fingerprint = _fingerprint(settings)
    manifest = {"fingerprint": fingerprint, "settings": settings, "n_samples": setup.n_samples,
                "batch_size": batch_size}
    try:
        old = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = None
    if old is None:
        if any(PART_PATTERN.match(p.name) for p in folder.iterdir()):
            raise InputError(f"{folder}: no readable {MANIFEST}; it is not the parts folder of a study: move it away")
        write_text_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))
        return {}
    if not resume:
        raise InputError(f"{folder} holds the parts of an earlier, unfinished study; pass --resume to continue "
                         "it or delete the folder to start again")
    if old.get("fingerprint") != fingerprint:
        raise InputError(f"{folder}: the parts belong to a different study: {_differences(old.get('settings', {}), settings)}"
                         "; --resume continues the same study only (or delete the folder to start again)")
    done = {}
    for p in sorted(folder.iterdir()):
        if PART_PATTERN.match(p.name):
            key = _check_part(p, fingerprint, settings)
            if key[0] >= len(setup.grid) or key[2] > setup.n_samples:
                raise InputError(f"{p} holds samples up to {key[2]} of grid point {key[0]}, beyond --samples "
                                 f"{setup.n_samples}: --resume cannot shrink a study; give --samples "
                                 f"{key[2]} or more")
            done[key] = p
    for g in range(len(setup.grid)):
        spans = sorted((k[1], k[2]) for k in done if k[0] == g)
        if any(b[0] < a[1] for a, b in zip(spans, spans[1:])):
            raise InputError(f"{folder}: parts of grid point {g} overlap; delete the folder to start again")
    if old.get("n_samples") != setup.n_samples or old.get("batch_size") != batch_size:
        write_text_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))  # the same stream, extended or re-cut
    return done


def plan_remaining(n_samples: int, n_grid: int, batch_size: int, done: Sequence[tuple[int, int, int]]
                   ) -> list[tuple[int, int, int]]:
    """Tasks covering every sample not in the ``done`` (grid, start, stop) spans, in order."""
    tasks = []
    for g in range(n_grid):
        pos = 0
        for start, stop in sorted((s, e) for gg, s, e in done if gg == g) + [(n_samples, n_samples)]:
            tasks += [(g, s, min(s + batch_size, start)) for s in range(pos, start, batch_size)]
            pos = max(pos, stop)
    return tasks


def _finished_table(out: Path, settings: dict[str, Any], n_samples: int) -> int | None:
    """Rows of ``out`` when it is this study's finished table; None when there is no ``out``.

    Raises
    ------
    InputError
        ``out`` is a table of another study, has no fingerprint, or another sample count.
    """
    if not out.exists():
        return None
    try:
        meta, rows = read_study_metadata(out)
    except SensgripError as exc:
        raise InputError(f"--resume: nothing to resume ({parts_dir(out)} does not exist) and {out} is not a study "
                         f"table ({exc}); choose another --out or remove it") from None
    if meta is None:
        raise InputError(f"--resume: nothing to resume ({parts_dir(out)} does not exist) and {out} carries no study "
                         "fingerprint (written by another program or an older sensgrip); it is not overwritten: choose "
                         "another --out or remove it")
    if meta.get("fingerprint") != _fingerprint(settings):
        raise InputError(f"--resume: nothing to resume, and {out} is the finished table of another study "
                         f"({_differences(meta.get('settings', {}), settings)}); it is not overwritten: choose another "
                         "--out, or drop --resume to replace it")
    if meta.get("n_samples") != n_samples:
        raise InputError(f"--resume: {out} is this study finished with {meta.get('n_samples')} samples per grid point, "
                         f"not {n_samples}; a finished table is not extended: run with another --out")
    return rows


def run_study(setup: StudySetup, out: Path, *, scheduler: str | None = "local", workers: int | None = None,
              batch_size: int = DEFAULT_BATCH_SIZE, resume: bool = False, csv: Path | None = None,
              progress: bool | Callable[[int, int], None] = True, max_batches: int | None = None,
              client: Any | None = None) -> StudyRun:
    """Run a tolerance study and write its table to ``out`` (Parquet; ``csv`` too on request).

    Every part and the final table carry the study's fingerprint (:func:`study_settings`, in the
    Parquet schema metadata under ``sensgrip.study``); ``resume`` refuses a part that is
    truncated or of another study, naming the file, and a resume with no parts folder leaves a
    finished table alone (the same study: nothing to do; another: refused).  More samples than
    before, or another batch size, continue the same sample stream.  The parts folder is locked
    while this process writes it (:class:`StudyLockedError` for a second writer).

    Parameters
    ----------
    setup : StudySetup
    out : Path
        The Parquet table; its parts go to ``<out>.parts/`` until the end.
    scheduler : str or None
        ``"local"``, a scheduler address, or None for the serial in-process path.
    workers : int or None
        LocalCluster workers (None: :func:`usable_cpus`).
    batch_size : int
        Samples per task.
    resume : bool
        Continue an unfinished study from its part files (same study only).
    csv : Path or None
        Also write the table as CSV.
    progress : bool or callable
        A progress bar on stderr (module progress), nothing, or ``callback(done, total)`` per
        finished batch.
    max_batches : int or None
        Stop after this many batches (the study stays resumable); None runs to the end.
    client : distributed.Client or None
        An open client to use instead of opening one from ``scheduler``.

    Returns
    -------
    StudyRun
        ``finished`` False when batches are missing at the end (``max_batches``, or parts that
        disappeared): no table was written.

    Raises
    ------
    StudyInterruptedError
        The cluster lost its workers; the parts written so far are kept (``--resume``).
    """
    require_pyarrow()
    out = Path(out)
    batch_size = require_integer("run_study", "batch_size", batch_size, low=1)
    settings = study_settings(setup)
    folder = parts_dir(out)
    total = setup.n_samples * len(setup.grid)
    if resume and not folder.exists():
        rows = _finished_table(out, settings, setup.n_samples)
        if rows is not None:  # this very study is finished: nothing to do, nothing overwritten
            return StudyRun(out, rows, _count_failed(out), 0, len(plan_batches(setup.n_samples, len(setup.grid),
                                                                                 batch_size)), 0.0, 0, finished=True)
    if client is None and scheduler is not None:
        # connect first: a scheduler that does not answer must not leave a parts folder behind
        with dask_client(scheduler, workers) as own:
            return run_study(setup, out, scheduler=scheduler, batch_size=batch_size, resume=resume, csv=csv,
                             progress=progress, max_batches=max_batches, client=own)
    try:
        folder.mkdir(parents=True)
    except FileExistsError:
        if not folder.is_dir():
            raise InputError(f"{folder} exists and is no folder; move it away") from None
    with _locked(folder):
        done = _prepare_parts(out, setup, batch_size, resume, settings)
        meta = {"fingerprint": _fingerprint(settings), "settings": settings, "n_samples": setup.n_samples}
        todo = plan_remaining(setup.n_samples, len(setup.grid), batch_size, list(done))
        skipped = len(done)
        if max_batches is not None:
            todo = todo[:require_integer("run_study", "max_batches", max_batches, low=0)]
        names = setup.columns()
        already = sum(k[2] - k[1] for k in done)
        counter = {"rows": already, "run": 0}
        bar = progress if callable(progress) else Progress(total, enabled=bool(progress), initial=already)

        def on_result(task: tuple, cols: dict[str, list]) -> None:
            write_part(folder / part_name(*task), to_arrow(cols, names, metadata=meta))
            counter["rows"] += task[2] - task[1]
            counter["run"] += 1
            bar(counter["rows"], total)

        t0 = time.perf_counter()
        try:
            run_batches(evaluate_batch, setup, todo, on_result, client=client)
        except StudyInterruptedError as exc:
            raise StudyInterruptedError(f"study interrupted: {exc}; the {counter['run'] + skipped} finished batches are "
                                        f"kept in {folder}: --resume continues it") from None
        finally:
            if not callable(progress):
                bar.close()
        elapsed = time.perf_counter() - t0
        evaluated = sum(t[2] - t[1] for t in todo)
        keys = sorted(list(done) + todo)
        if sorted(list(done) + todo) != sorted(set(keys)) or plan_remaining(setup.n_samples, len(setup.grid), 1, keys):
            return StudyRun(out, counter["rows"], 0, counter["run"], skipped, elapsed, evaluated, finished=False)
        parts = [folder / part_name(*k) for k in keys]
        if not all(p.exists() for p in parts):
            return StudyRun(out, counter["rows"], 0, counter["run"], skipped, elapsed, evaluated, finished=False)
        rows = combine_parts(parts, out, metadata=meta)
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
