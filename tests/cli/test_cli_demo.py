"""`sensgrip demo` refusals and interruptions: one-line messages, exit code 2, nothing half-written.

These tests never run the twin: the run is stopped (monkeypatch) before or during the
experiments.  The successful run and --force on a non-empty folder are tested once, in
tests/report/test_demo.py.
"""

from __future__ import annotations

import json
import os
import stat

import pytest

import sensgrip.demo.run as demo_run
from sensgrip.cli.main import main
from sensgrip.demo.run import RESULTS_KIND, RESULTS_VERSION


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_demo_refuses_a_non_empty_out_without_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["demo", "--quick", "--out", str(out)]) == 2
    assert "is not empty; give --force" in _one_line(capsys)
    assert (out / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_demo_refuses_an_out_that_is_a_file_even_with_force(tmp_path, capsys, force):
    """A file, a FIFO or a device is never deleted to make room for the folder (with --force a FIFO had
    been unlinked; /dev/full as root would have been)."""
    out = tmp_path / "out.html"
    out.write_text("a file")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in (out, fifo):
        assert main(["demo", "--quick", "--out", str(target), *force]) == 2
        assert "exists and is not a folder" in _one_line(capsys)
    assert out.read_text() == "a file" and stat.S_ISFIFO(fifo.stat().st_mode)


def test_force_replaces_only_a_previous_demos_folder(tmp_path, capsys):
    """--force on a non-empty folder that no demo wrote (no results.json of a demo): refused, kept."""
    out = tmp_path / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("mine")
    assert main(["demo", "--quick", "--out", str(out), "--force"]) == 2
    assert "is not a sensgrip demo folder" in _one_line(capsys)
    assert (out / "thesis.tex").read_text() == "mine"


def test_demo_refuses_an_unwritable_out(tmp_path, capsys, monkeypatch):
    # root may write anywhere, so the permission check is what is exercised here
    monkeypatch.setattr(demo_run.os, "access", lambda path, mode: False)
    assert main(["demo", "--quick", "--out", str(tmp_path / "out")]) == 2
    assert "permission denied" in _one_line(capsys)


def test_demo_refuses_an_out_whose_parent_is_missing(tmp_path, capsys):
    assert main(["demo", "--quick", "--out", str(tmp_path / "no" / "out")]) == 2
    assert "does not exist" in _one_line(capsys)


@pytest.mark.parametrize("exc, code", [(KeyboardInterrupt, 130), (RuntimeError, None)])
def test_an_interrupted_run_leaves_nothing_and_keeps_the_old_folder(tmp_path, monkeypatch, exc, code):
    """Ctrl-C (or a failure) in the middle of the experiments, with --force on a full folder: the old
    contents stay as they were and no temporary folder remains."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("old report")
    (out / "results.json").write_text(json.dumps({"kind": RESULTS_KIND, "version": RESULTS_VERSION}))

    def half_run(settings, *, jobs=None, on_done=None, log_dir=None):
        (log_dir / "calibration.csv").write_text("t_s\n0.0\n")  # a log is already half there
        raise exc("stopped")

    monkeypatch.setattr(demo_run, "run_experiments", half_run)
    if code is None:
        with pytest.raises(exc, match="stopped"):
            main(["demo", "--quick", "--out", str(out), "--force"])
    else:
        assert main(["demo", "--quick", "--out", str(out), "--force"]) == code
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "results.json"]
    assert (out / "report.html").read_text() == "old report"


def test_progress_is_plain_lines_off_a_terminal():
    import io

    from sensgrip.cli.demo_cmd import StderrProgress

    buf = io.StringIO()
    p = StderrProgress(buf)
    p(0, 2, "first")
    p(2, 2, "done")
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("[0/2]") and lines[1].endswith("done")
