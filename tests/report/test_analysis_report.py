"""``sensgrip analyze --report``: one self-contained page whose numbers are the JSON's."""

from __future__ import annotations

import json
import re

import pytest

from sensgrip.cli.main import main
from sensgrip.units import MM


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    d = tmp_path_factory.mktemp("rig")
    assert main(["twin", "calibration", "--seed", "2", "--out", str(d / "cal.npz"), "--quiet"]) == 0
    assert main(["calibrate", str(d / "cal.npz"), "--out", str(d / "stage.toml")]) == 0
    assert main(["twin", "grasp", "--diameter-mm", "92", "--periods", "1.5", "--seed", "2",
                 "--out", str(d / "g92.npz"), "--quiet"]) == 0
    return d


def _values(page: str) -> list[float]:
    return [float(v) for v in re.findall(r'<span class="v">([^<]+)</span>', page)]


def test_report_holds_the_jsons_numbers_and_its_inputs(rig, capsys):
    """The diameter and the contact forces on the page are the JSON's (to the page's 4 digits), the page is
    self-contained (figures embedded, no link out), and it names the log's SHA-256."""
    from sensgrip.estimation.calibration_file import file_sha256

    report = rig / "g92.html"
    capsys.readouterr()
    assert main(["analyze", str(rig / "g92.npz"), "--calibration", str(rig / "stage.toml"), "--design", "nylon",
                 "--json", "--report", str(report)]) == 0
    data = json.loads(capsys.readouterr().out)
    page = report.read_text()
    values = _values(page)
    # 4 significant digits on the page (sensgrip.report.html.SIGNIFICANT_DIGITS)
    assert any(v == pytest.approx(data["object_diameter_m"] / MM, rel=1e-3) for v in values)
    for phalanx in ("proximal", "distal"):
        assert any(v == pytest.approx(data["contact_forces_n"][phalanx], rel=1e-3) for v in values)
    assert page.count("data:image/png;base64,") == 1 and "http://" not in page and "https://" not in page
    assert file_sha256(rig / "g92.npz") in page
    for note in data["notes"]:
        assert note.replace("'", "&#x27;").replace('"', "&quot;")[:40] in page


def test_per_grasp_report_has_a_section_per_grasp(rig, tmp_path, capsys):
    """Two grasps of one 92 mm log cut apart: the overview, both grasps' sections and figures."""
    report = tmp_path / "s.html"
    assert main(["analyze", str(rig / "g92.npz"), "--calibration", str(rig / "stage.toml"), "--per-grasp", "--json",
                 "--report", str(report)]) == 0
    data = json.loads(capsys.readouterr().out)
    page = report.read_text()
    assert data["n_grasps"] == 2
    for g in data["grasps"]:
        assert f'id="grasp-{g["grasp"]}-result"' in page
    assert page.count("data:image/png;base64,") == 1 + 2  # the session's overview and each grasp's page


def test_a_failed_analysis_leaves_no_report(rig, tmp_path):
    """The page is written with the other outputs, whole, after the analysis: a refused log leaves none."""
    report = tmp_path / "r.html"
    assert main(["analyze", str(rig / "cal.npz"), "--calibration", str(rig / "stage.toml"),
                 "--report", str(report)]) == 2
    assert not report.exists()
    assert main(["analyze", str(rig / "g92.npz"), "--calibration", str(rig / "stage.toml"),
                 "--report", str(tmp_path / "r.pdf")]) == 2
