"""The committed bad-input corpus and a fast slice of the generated cases (benchmarks/bad_input.py).

Every corpus file and command line must end in a clean one-line error (the two ``*_valid``
controls must be accepted), and 60 hypothesis-generated cases (seed 0) must give no traceback,
hang, silently wrong output or warning.  The full run (2,000 cases by default) is
``python benchmarks/bad_input.py``; its counts are the figure of issue 8 section 5.
"""

from __future__ import annotations

import importlib.util
import sys
from collections import Counter
from pathlib import Path

import pytest

pytest.importorskip("hypothesis", reason="the generated cases are drawn by hypothesis")

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bad_input.py"


def _harness():
    spec = importlib.util.spec_from_file_location("bad_input", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bad_input"] = module
    spec.loader.exec_module(module)
    return module


bad = _harness()


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """The valid inputs the command-line cases read (twin logs, a calibration), made once."""
    base = bad.make_log_base()
    work = tmp_path_factory.mktemp("shared")
    bad.prepare_work(work, base)
    return work, base


def _fresh(shared_dir: Path, tmp_path: Path) -> Path:
    for p in shared_dir.iterdir():
        (tmp_path / p.name).write_bytes(p.read_bytes())
    return tmp_path


def test_corpus_has_a_readme_and_every_issue_reproduction():
    names = {p.name for p in bad.CORPUS.iterdir()}
    assert "README.md" in names and "cli.txt" in names
    assert {"design_missing_h5.toml", "design_palm_500.toml", "design_bom_valid.toml", "log_cut_at_row.csv",
            "log_underscore.csv", "log_mat_complex.mat"} <= names


@pytest.mark.parametrize("index", range(len(bad.corpus_cases())))
def test_corpus_case(index, shared, tmp_path):
    case = bad.corpus_cases()[index]
    kind, detail = bad.run_case(case, _fresh(shared[0], tmp_path), timeout=60.0)
    expected = bad.OK_VALID if case.valid else bad.CLEAN
    assert kind == expected, f"{case.label}: {kind}: {detail}"


def test_generated_slice_has_no_fault(shared, tmp_path):
    counts: Counter[str] = Counter()
    faults = []
    work = _fresh(shared[0], tmp_path)

    def on_result(case, kind, detail):
        counts[kind] += 1
        if kind in bad.FAULTS:
            faults.append(f"{kind}: {case.family}: {case.label}: {detail}")
        for p in work.iterdir():
            if p.name not in bad.SHARED and p.is_file():
                p.unlink()

    bad.generated(60, 0, shared[1], work, 60.0, on_result)
    assert sum(counts.values()) == 60 and not faults, faults
