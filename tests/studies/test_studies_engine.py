"""The Dask engine on a real LocalCluster: same table as the serial path, resume, errors, CLI."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest

pytest.importorskip("distributed", reason="the study engine needs dask.distributed (pip install 'sensgrip[dask]')")
pytest.importorskip("pyarrow", reason="study tables need pyarrow (pip install 'sensgrip[dask]')")

from sensgrip.cli.main import main  # noqa: E402
from sensgrip.errors import InputError  # noqa: E402
from sensgrip.studies import engine  # noqa: E402
from sensgrip.studies.engine import (  # noqa: E402
    DaskMap,
    DaskMissingError,
    SchedulerUnreachableError,
    dask_client,
    parts_dir,
    run_study,
)
from sensgrip.studies.study import tolerance_setup  # noqa: E402
from sensgrip.studies.table import read_columns  # noqa: E402
from sensgrip.units import MM  # noqa: E402

pytestmark = pytest.mark.dask

#: an address nothing listens on (port 9, "discard", is not served on test machines)
DEAD_ADDRESS = "tcp://127.0.0.1:9"


@pytest.fixture(scope="module")
def client():
    with dask_client("local", workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def setup():
    return tolerance_setup("nylon", samples=7, diameters=(94 * MM,), seed=4, position_sigma=0.15 * MM,
                           grid=("stiffness-cv", (0.0, 0.1)))


def _equal_tables(a, b):
    assert list(a) == list(b)
    for name in a:
        if a[name].dtype == object:
            assert list(a[name]) == list(b[name]), name
        else:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)  # NaN == NaN here


def test_dask_table_equals_the_serial_table_sample_by_sample(tmp_path, client, setup):
    """Bit-identical rows: each sample's draws depend on (seed, index) only, and the evaluation
    is the same pure function on 2 worker processes with batches of 3 as in process with 5."""
    dask_out, serial_out = tmp_path / "dask.parquet", tmp_path / "serial.parquet"
    run = run_study(setup, dask_out, client=client, batch_size=3, progress=False, csv=tmp_path / "dask.csv")
    run_study(setup, serial_out, scheduler=None, batch_size=5, progress=False)
    assert run.finished and run.rows == 14 and run.batches_run == 6  # 2 grid points x ceil(7 / 3)
    a, b = read_columns(dask_out), read_columns(serial_out)
    _equal_tables(a, b)
    assert list(a["sample"]) == [*range(7), *range(7)] and list(a["grid_index"]) == [0] * 7 + [1] * 7
    assert not parts_dir(dask_out).exists()  # parts removed after the combine
    lines = (tmp_path / "dask.csv").read_text().splitlines()
    assert len(lines) == 15 and lines[0].startswith('"grid_index","sample"')


def test_stop_and_resume_gives_the_same_table(tmp_path, client, setup):
    out = tmp_path / "s.parquet"
    stopped = run_study(setup, out, client=client, batch_size=4, progress=False, max_batches=2)
    assert not stopped.finished and not out.exists() and len(list(parts_dir(out).glob("part-*.parquet"))) == 2
    with pytest.raises(InputError, match="pass --resume to continue"):
        run_study(setup, out, client=client, batch_size=4, progress=False)
    other_seed = tolerance_setup("nylon", samples=7, diameters=(94 * MM,), seed=5, position_sigma=0.15 * MM,
                                 grid=("stiffness-cv", (0.0, 0.1)))
    with pytest.raises(InputError, match=r"parts belong to a different study: seed 4 \(there\) vs 5 \(now\)"):
        run_study(other_seed, out, client=client, batch_size=4, progress=False, resume=True)
    # another batch size continues the same sample stream (draws depend on (seed, index) only): the gaps are cut anew
    resumed = run_study(setup, out, client=client, batch_size=3, progress=False, resume=True)
    # parts [0, 4) and [4, 7) of grid 0 were written; grid 1's 7 samples in batches of 3: 3 new batches
    assert resumed.finished and resumed.batches_skipped == 2 and resumed.batches_run == 3
    fresh = tmp_path / "fresh.parquet"
    run_study(setup, fresh, scheduler=None, batch_size=7, progress=False)
    _equal_tables(read_columns(out), read_columns(fresh))


def test_bad_scheduler_address_fails_within_a_few_seconds():
    t0 = time.perf_counter()
    with pytest.raises(SchedulerUnreachableError, match=r"scheduler 'tcp://127.0.0.1:9' did not answer within 1 s"):
        with dask_client(DEAD_ADDRESS, connect_timeout=1.0):
            pass
    assert time.perf_counter() - t0 < 10.0  # the contract: a clear error in seconds, not a hang


def test_cli_bad_scheduler_exits_2_with_one_line(tmp_path, capsys):
    code = main(["tolerance", "--samples", "2", "--scheduler", DEAD_ADDRESS, "--out", str(tmp_path / "x.parquet"),
                 "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "did not answer" in err


def test_cli_exits_non_zero_when_every_sample_fails(tmp_path, capsys):
    """sigma 3 mm on a 96.4 mm disk (the nominal grasps up to 96.5 mm): every perturbed gripper overlaps the disk
    when open. The disk fails alone (the free stiffness is kept), but a study whose every disk failed has no
    sensing result: exit 2 with one error line, the failure reasons printed; the table (each reason) is kept."""
    out = tmp_path / "t.parquet"
    code = main(["tolerance", "--samples", "4", "--scheduler", "serial", "--sigma-mm", "3", "--diameters-mm", "96.4",
                 "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    assert "error: every sample failed (or failed on every disk) at sigma 3 mm, cv 0.1" in captured.err
    assert "no statistics" in captured.err
    assert "d96p4: 4 failed on this disk alone, ObjectSizeError" in captured.out
    assert "nan" not in captured.out.lower() and "transition_i_d96p4_m" in captured.out  # named, with no statistics
    assert set(read_columns(out)["status_d96p4"]) == {"failed"}


def test_cli_writes_table_csv_and_plot(tmp_path, capsys):
    out = tmp_path / "t.parquet"
    code = main(["tolerance", "--samples", "4", "--scheduler", "serial", "--diameters-mm", "94", "--out", str(out),
                 "--csv", "--plot", str(tmp_path / "t.png"), "--quiet", "--seed", "2"])
    assert code == 0
    cols = read_columns(out)
    assert cols["sample"].tolist() == [0, 1, 2, 3] and set(cols["status"]) == {"ok"}
    assert (tmp_path / "t.csv").exists() and (tmp_path / "t.png").stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "4 samples (0 failed)" in text and "transition_i_d94_m" in text
    # 4 samples cannot fit the regression on every perturbation: the header's promised variance shares are
    # missing, and the summary says why instead of leaving them out without a word
    assert "variance shares withheld where n < " in text and "run more --samples" in text


def test_dask_map_keeps_the_order(client):
    dmap = DaskMap(client=client)
    assert dmap(abs, range(-7, 0)) == [7, 6, 5, 4, 3, 2, 1]
    dmap.close()  # a given client stays open
    assert client.submit(abs, -1).result() == 1


def test_missing_dask_says_how_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(DaskMissingError, match=r"pip install 'sensgrip\[dask\]'"):
        engine.require_dask()
    code = main(["tolerance", "--samples", "2", "--out", str(tmp_path / "x.parquet")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.splitlines() == [err] and "pip install 'sensgrip[dask]'" in err


def test_cli_never_prints_an_inverted_graspable_range(tmp_path, capsys, monkeypatch):
    """A design whose free motion ends more open than it starts has graspable_diameters lo > hi: the refusal says
    so instead of printing 'outside the 129 to 106.2 mm'."""
    import sensgrip.mechanics as mechanics

    monkeypatch.setattr(mechanics, "graspable_diameters", lambda model: (0.129, 0.1062))
    code = main(["tolerance", "--samples", "2", "--scheduler", "serial", "--diameters-mm", "94",
                 "--out", str(tmp_path / "t.parquet"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "grasps no centred disk touching the palm" in err and "129" not in err
