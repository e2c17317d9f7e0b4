"""Field-test findings on resume, locking, cluster errors and options (user 5's REPRO.md, F5/F6/F8/F10-F12/F15-F17)."""

from __future__ import annotations

import os
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, HTTPServer

import pytest

pytest.importorskip("distributed", reason="the study engine needs dask.distributed (pip install 'sensgrip[dask]')")
pytest.importorskip("pyarrow", reason="study tables need pyarrow (pip install 'sensgrip[dask]')")

from sensgrip.cli.main import main  # noqa: E402
from sensgrip.errors import InputError  # noqa: E402
from sensgrip.studies import engine  # noqa: E402
from sensgrip.studies.engine import (  # noqa: E402
    SchedulerUnreachableError,
    StudyLockedError,
    dask_client,
    parts_dir,
    run_study,
    usable_cpus,
)
from sensgrip.studies.study import tolerance_setup  # noqa: E402
from sensgrip.studies.table import read_columns, read_study_metadata  # noqa: E402
from sensgrip.units import MM  # noqa: E402

pytestmark = pytest.mark.dask


def _setup(seed=3, samples=6, disks=(92 * MM,)):
    return tolerance_setup("nylon", samples=samples, diameters=disks, seed=seed)


def _stopped(tmp_path, setup, name="s.parquet", batches=2):
    out = tmp_path / name
    run = run_study(setup, out, scheduler=None, batch_size=2, progress=False, max_batches=batches)
    assert not run.finished
    return out


def test_parts_and_table_carry_the_fingerprint(tmp_path):
    out = tmp_path / "t.parquet"
    run_study(_setup(samples=2), out, scheduler=None, progress=False)
    meta, rows = read_study_metadata(out)
    assert rows == 2 and meta["settings"]["seed"] == 3 and meta["settings"]["disks_mm"] == [92.0]
    assert meta["n_samples"] == 2 and len(meta["fingerprint"]) == 64


def test_resume_refuses_a_foreign_part_naming_it_and_what_differs(tmp_path):
    """A part of a seed-4 study copied into a seed-3 parts folder was combined silently (F5)."""
    out = _stopped(tmp_path, _setup(seed=3), batches=1)
    other = _stopped(tmp_path, _setup(seed=4), name="o.parquet", batches=2)
    foreign = parts_dir(other) / "part-g0000-000000002-000000004.parquet"
    os.replace(foreign, parts_dir(out) / foreign.name)
    with pytest.raises(InputError, match=r"part-g0000-000000002-000000004.parquet belongs to another study "
                                         r"\(seed 4 \(there\) vs 3 \(now\)\); remove it"):
        run_study(_setup(seed=3), out, scheduler=None, batch_size=2, progress=False, resume=True)


def test_resume_refuses_a_truncated_part_before_computing(tmp_path, monkeypatch):
    """A part cut short (a copy that ran out of space) was taken as done and the final combine died with a pyarrow
    traceback after computing everything (F5): now one error naming the file, before any batch runs."""
    out = _stopped(tmp_path, _setup())
    part = sorted(parts_dir(out).glob("part-*"))[0]
    part.write_bytes(part.read_bytes()[:1000])
    calls = []
    monkeypatch.setattr(engine, "evaluate_batch", lambda *a: calls.append(a))
    with pytest.raises(InputError, match=rf"{part.name}: not a readable Parquet file, truncated\?.*delete it and "
                                         "--resume again"):
        run_study(_setup(), out, scheduler=None, batch_size=2, progress=False, resume=True)
    assert not calls


def test_resume_with_nothing_to_resume_never_overwrites_another_studys_table(tmp_path, capsys):
    """--resume without a parts folder overwrote a finished table of another study (F8)."""
    out = tmp_path / "done.parquet"
    run_study(_setup(seed=3, samples=2), out, scheduler=None, progress=False)
    before = out.read_bytes()
    with pytest.raises(InputError, match=r"finished table of another study \(seed 3 \(there\) vs 9 \(now\)\); it is "
                                         "not overwritten"):
        run_study(_setup(seed=9, samples=2), out, scheduler=None, progress=False, resume=True)
    assert out.read_bytes() == before
    # the same study, finished: nothing to do, the table untouched
    again = run_study(_setup(seed=3, samples=2), out, scheduler=None, progress=False, resume=True)
    assert again.finished and again.evaluated == 0 and out.read_bytes() == before
    plain = tmp_path / "plain.parquet"
    plain.write_bytes(b"not a study")
    with pytest.raises(InputError, match="is not a study table"):
        run_study(_setup(samples=2), plain, scheduler=None, progress=False, resume=True)


def test_resume_extends_the_samples_on_the_same_stream(tmp_path):
    """Sample i depends on (seed, i) only: a killed 6-sample study resumed with --samples 9 and another batch size
    equals a fresh 9-sample study cell by cell (F15 refused it)."""
    out = _stopped(tmp_path, _setup(samples=6))
    run = run_study(_setup(samples=9), out, scheduler=None, batch_size=4, progress=False, resume=True)
    assert run.finished and run.rows == 9 and run.batches_skipped == 2
    fresh = tmp_path / "fresh.parquet"
    run_study(_setup(samples=9), fresh, scheduler=None, progress=False)
    a, b = read_columns(out), read_columns(fresh)
    for name in a:
        assert list(a[name]) == list(b[name]) if a[name].dtype == object else (a[name].tobytes() == b[name].tobytes())


def test_resume_says_which_setting_differs(tmp_path):
    out = _stopped(tmp_path, _setup(disks=(92 * MM,)))
    with pytest.raises(InputError, match=r"disks_mm \[92.0\] \(there\) vs \[92.0, 94.0\] \(now\)"):
        run_study(_setup(disks=(92 * MM, 94 * MM)), out, scheduler=None, batch_size=2, progress=False, resume=True)


def test_a_second_writer_is_refused_with_one_line(tmp_path):
    """Two copies of one cluster job on the same --out removed each other's parts and both printed success (F6)."""
    out = _stopped(tmp_path, _setup())
    lock = parts_dir(out) / "lock"
    lock.write_text(f"1 {socket.gethostname()}-elsewhere 2026-12-17T06:00:00\n")
    with pytest.raises(StudyLockedError, match=r"is being written by another study \(pid 1 on host .*-elsewhere"):
        run_study(_setup(), out, scheduler=None, batch_size=2, progress=False, resume=True)
    # a lock of this host whose process is gone is stale: taken over
    lock.write_text(f"999999999 {socket.gethostname()} 2026-12-17T06:00:00\n")
    assert run_study(_setup(), out, scheduler=None, batch_size=2, progress=False, resume=True).finished


def test_cli_exits_non_zero_when_the_study_did_not_finish(tmp_path, capsys, monkeypatch):
    """run_study returned finished=False (parts removed under it) and the CLI printed success, exit 0 (F6)."""
    real = engine.run_study

    def unfinished(*args, **kwargs):
        return real(*args, **{**kwargs, "max_batches": 1})

    import sensgrip.studies.engine as eng

    monkeypatch.setattr(eng, "run_study", unfinished)
    out = tmp_path / "u.parquet"
    code = main(["tolerance", "--samples", "4", "--batch-size", "2", "--scheduler", "serial", "--out", str(out),
                 "--quiet"])
    captured = capsys.readouterr()
    assert code == 2 and "the study did not finish" in captured.err and "--resume continues it" in captured.err
    assert "samples (0 failed)" not in captured.out and not out.exists()


class _Http(BaseHTTPRequestHandler):
    def do_GET(self):  # noqa: N802  (http.server's name)
        self.send_response(200)
        self.end_headers()

    def log_message(self, *args):
        pass


def test_a_port_that_is_no_scheduler_fails_in_seconds():
    """An HTTP server (a dashboard port typed for the scheduler's) hung the client until killed (F10)."""
    server = HTTPServer(("127.0.0.1", 0), _Http)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        t0 = time.perf_counter()
        with pytest.raises(SchedulerUnreachableError, match="did not answer as a dask scheduler within 1 s"):
            with dask_client(f"tcp://127.0.0.1:{server.server_port}", connect_timeout=1.0):
                pass
        assert time.perf_counter() - t0 < 10.0  # the contract: one line in seconds, not a hang
    finally:
        server.shutdown()


@pytest.mark.parametrize("address", ["http://127.0.0.1:8786", "locall", "tcp://host", "tcp://h:99999"])
def test_malformed_addresses_say_malformed(address):
    with pytest.raises(SchedulerUnreachableError, match=f"scheduler address '{address}' is malformed"):
        with dask_client(address):
            pass


def test_a_scheduler_without_workers_is_one_line_and_leaves_no_parts(tmp_path):
    """No workers: a TimeoutError traceback and a parts folder the next run refused (F12)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=":0") as cluster:
        out = tmp_path / "nw.parquet"
        with pytest.raises(SchedulerUnreachableError, match="has no workers"):
            with dask_client(cluster.scheduler_address, worker_timeout=0.5) as c:
                run_study(_setup(samples=2), out, client=c, progress=False)
        assert not parts_dir(out).exists()


def test_lost_workers_end_the_study_with_a_resume_hint(tmp_path, monkeypatch):
    """A worker lost mid-study ended in a FutureCancelledError traceback (F12); now one line, parts kept."""
    import asyncio

    def lose(func, shared, tasks, on_result, client=None, max_in_flight=None):
        on_result(tasks[0], func(shared, *tasks[0]))
        raise engine.StudyInterruptedError(f"the cluster lost the task of batch {tasks[1]} ({asyncio.CancelledError.__name__})")

    monkeypatch.setattr(engine, "run_batches", lose)
    out = tmp_path / "l.parquet"
    with pytest.raises(engine.StudyInterruptedError, match=r"study interrupted: .*the 1 finished batches are kept in "
                                                           r".*l.parquet.parts: --resume continues it"):
        run_study(_setup(samples=4), out, scheduler=None, batch_size=2, progress=False)
    assert len(list(parts_dir(out).glob("part-*"))) == 1 and not (parts_dir(out) / "lock").exists()


def test_default_workers_follow_the_cpu_affinity(monkeypatch):
    """os.cpu_count() ignored taskset / a SLURM cpuset (F11): the default is what this process may run on."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    n, how = usable_cpus()
    assert n == 1 and "CPU affinity 1" in how


@pytest.mark.parametrize("args, message", [
    (["--sigma-mm", "0.3", "--grid", "sigma-mm=0.05,0.1"], "--sigma-mm 0.3 and --grid sigma-mm=0.05,0.1 both set"),
    (["--stiffness-cv", "0.2", "--grid", "stiffness-cv=0.05,0.1"], "--stiffness-cv 0.2 and --grid"),
    (["--workers", "2", "--scheduler", "serial"], "--workers 2 applies to --scheduler local only"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "--workers 2 applies to --scheduler local only"),
])
def test_options_that_would_be_ignored_are_refused(tmp_path, capsys, args, message):
    """F17: silently ignored options."""
    code = main(["tolerance", "--samples", "2", "--out", str(tmp_path / "x.parquet"), "--quiet", *args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and message in err


def test_progress_is_plain_lines_on_a_non_terminal_even_with_tqdm(monkeypatch, capsys):
    """tqdm on a log file wrote ~13 updates a second (F16); on a non-TTY stderr the plain-line policy holds, and the
    rate after a resume counts only the rows of this run."""
    import sys
    import types

    from sensgrip.studies import progress as prog

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=lambda **kw: pytest.fail("tqdm on a non-TTY")))
    clock = iter([0.0, 1.0, 2.0, 20.0])
    monkeypatch.setattr(prog.time, "perf_counter", lambda: next(clock))
    bar = prog.Progress(100, initial=90)  # t0 = 0
    bar(95, 100)  # t = 1: the first line (the interval starts from -inf)
    bar(100, 100)  # t = 2: the end always prints
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["95/100 samples (95 %, 5.0/s)", "100/100 samples (100 %, 5.0/s)"]  # 10 new rows in 2 s
