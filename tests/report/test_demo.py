"""`sensgrip demo --quick`, run once for this module, read as a person and as a program would.

One quick demo (through the CLI, with --force into a folder holding a stale file) feeds every
test here:

* the folder holds what the README promises, and --force replaced the stale contents;
* the report's numbers are the JSON's numbers (the HTML tables parsed back);
* the JSON's numbers are what the estimators return on the CSV logs the demo wrote;
* ``sensgrip report DIR`` rebuilds the page from the folder alone;
* a real headless Chromium opens the page: every figure decodes, no console error, nothing
  wider than a 390 px phone, and a screenshot in the test's folder (skips without a browser).
"""

from __future__ import annotations

import json
import os
import shutil
import stat
from html.parser import HTMLParser
from pathlib import Path

import pytest

from sensgrip.cli.main import main
from sensgrip.demo import DemoSettings, read_results
from sensgrip.demo.results import FORCE_DISK_MM, analysed_part, demo_protocols, grasp_log_name
from sensgrip.demo.run import RESULTS_KIND, RESULTS_VERSION
from sensgrip.design.loader import load_design
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import read_calibration
from sensgrip.estimation.pose import Path as TravelPath
from sensgrip.estimation.pose import Pose
from sensgrip.estimation.size import diameter_from_regression, read_size_model
from sensgrip.io.csv import read_csv
from sensgrip.mechanics import GripperModel

#: every number in the page has 4 significant digits: half a unit of the 4th digit, relative
DISPLAY_RTOL = 5.0e-4 * (1 + 1e-9)


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "out"
    out.mkdir()
    # a previous demo's folder (--force replaces only one: its results.json says so) with a stale file
    (out / "results.json").write_text(json.dumps({"kind": RESULTS_KIND, "version": RESULTS_VERSION}))
    (out / "stale.txt").write_text("from an earlier run\n")
    assert main(["demo", "--quick", "--out", str(out), "--force", "--seed", "0"]) == 0
    return out


@pytest.fixture(scope="module")
def doc(demo_dir) -> dict:
    return read_results(demo_dir / "results.json")


def test_folder_holds_report_json_files_and_logs_and_force_replaced_the_old_contents(demo_dir, doc):
    assert not (demo_dir / "stale.txt").exists()
    for name in ("report.html", "results.json", "calibration.toml", "size.toml"):
        assert (demo_dir / name).is_file(), name
    settings = DemoSettings.from_dict(doc["settings"])
    for name in demo_protocols(settings):
        assert (demo_dir / "logs" / f"{name}.csv").is_file(), name
    # nothing of the temporary folder stays next to it
    assert [p.name for p in demo_dir.parent.iterdir()] == ["out"]
    # the folder as a plain mkdir makes it under the umask (the temporary folder it was renamed from is 0700)
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(demo_dir.stat().st_mode) == 0o777 & ~mask


class _Cells(HTMLParser):
    """(row key, column) -> the number in the cell's ``span.v`` (None when the cell has none)."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: dict[tuple[str, str], float | None] = {}
        self._cell: tuple[str, str] | None = None
        self._in_value = False
        self.images: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "td" and "data-key" in a:
            self._cell = (a["data-key"], a["data-column"])
            self.cells[self._cell] = None
        elif tag == "span" and a.get("class") == "v" and self._cell is not None:
            self._in_value = True
        elif tag == "img":
            self.images.append(a.get("src", ""))

    def handle_endtag(self, tag):
        if tag == "td":
            self._cell = None
        elif tag == "span":
            self._in_value = False

    def handle_data(self, data):
        if self._in_value and self._cell is not None:
            self.cells[self._cell] = float(data)


def test_the_reports_numbers_are_the_jsons_numbers(demo_dir, doc):
    parser = _Cells()
    parser.feed((demo_dir / "report.html").read_text(encoding="utf-8"))
    assert doc["rows"], "the JSON holds no row"
    for row in doc["rows"]:
        for column, key in (("thesis", "thesis"), ("sensgrip", "sensgrip"), ("truth", "truth")):
            assert (row["key"], column) in parser.cells, f"{row['key']} {column} is not in the page"
            shown = parser.cells[(row["key"], column)]
            value = row[key]
            if value is None:
                assert shown is None, f"{row['key']} {column}: the page shows {shown}, the JSON has none"
            else:
                assert shown == pytest.approx(value / row["scale"], rel=DISPLAY_RTOL, abs=1e-12), (row["key"], column)
    # the figures are embedded PNGs, not links (the page needs no network)
    assert parser.images and all(src.startswith("data:image/png;base64,") for src in parser.images)


def _rows(doc) -> dict[str, dict]:
    return {r["key"]: r for r in doc["rows"]}


def test_report_rebuilds_the_page_from_the_folder_and_the_logs_give_the_jsons_numbers(demo_dir, tmp_path, capsys):
    """``sensgrip report`` on a copy of the folder: it recomputes every row from the CSV logs and
    finds none that differs from results.json (CSV floats round-trip exactly, the estimators are
    deterministic), and the page it writes is the demo's, byte for byte."""
    copy = tmp_path / "copy"
    shutil.copytree(demo_dir, copy)
    (copy / "report.html").unlink()
    assert main(["report", str(copy)]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err, captured.err
    assert "stage eigenfrequency" in captured.out
    assert (copy / "report.html").read_bytes() == (demo_dir / "report.html").read_bytes()


def test_report_warns_when_a_log_no_longer_gives_the_jsons_numbers(demo_dir, doc):
    from sensgrip.demo.results import ResultRow
    from sensgrip.demo.run import differing_rows

    rows = [ResultRow.from_dict(r) for r in doc["rows"]]
    edited = [ResultRow.from_dict({**r.to_dict(), "sensgrip": (r.sensgrip or 0.0) * 1.001 + 1e-9})
              if r.key == "stage_eigenfrequency" else r for r in rows]
    assert differing_rows(rows, rows) == ()
    assert differing_rows(rows, edited) == ("stage_eigenfrequency",)


def test_the_jsons_numbers_are_what_the_estimators_return_on_the_written_files(demo_dir, doc):
    """Key figures by calling the estimators directly on the files the demo wrote."""
    settings = DemoSettings.from_dict(doc["settings"])
    rows = _rows(doc)
    # the calibration file holds the rows' parameters (refitting it from the CSV is the rebuild's
    # test above: analyse_logs calls calibrate_log exactly as the demo does)
    cal_file = read_calibration(demo_dir / "calibration.toml")
    for name in ("a", "b", "c", "k"):
        assert getattr(cal_file.params, name) == pytest.approx(rows[f"calibration_{name}"]["sensgrip"], rel=1e-9)
    # the 92 mm grasp: model-based diameter, contact forces; the size file's regression
    name = grasp_log_name(FORCE_DISK_MM)
    protocol = demo_protocols(settings)[name]
    part = analysed_part(read_csv(demo_dir / "logs" / f"{name}.csv"), protocol.angular_frequency)
    res = analyze(part, cal_file, GripperModel(load_design("nylon")))
    assert res.diameter.diameter == pytest.approx(rows["diameter_model_92"]["sensgrip"], rel=1e-9)
    cf = res.contact_forces_at_end_of_clamping()
    assert cf["proximal"] == pytest.approx(rows["contact_force_proximal"]["sensgrip"], rel=1e-9)
    assert cf["distal"] == pytest.approx(rows["contact_force_distal"]["sensgrip"], rel=1e-9)
    size = read_size_model(demo_dir / "size.toml")
    onset = res.pose.onset(Pose.HALF_CONTACT, TravelPath.CLAMPING)
    est = diameter_from_regression(onset.x, onset.uncertainty, size)
    assert est.diameter == pytest.approx(rows["diameter_regression_92"]["sensgrip"], rel=1e-9)


def test_report_command_refuses_a_folder_without_results(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "results.json" in err[0]


# -- a real browser -----------------------------------------------------------------------------------

def _browser() -> tuple[str, str] | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        binary = shutil.which(name)
        if binary:
            driver = shutil.which("chromedriver")
            return (binary, driver) if driver else None
    return None


CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage")


def test_report_opens_in_a_headless_browser_figures_show_no_console_errors_fits_a_phone(demo_dir, tmp_path):
    found = _browser()
    if found is None:
        pytest.skip("no headless browser: install chromium and chromium-driver (apt-get install -y chromium "
                    "chromium-driver) to run this test")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install '.[test]')")
    from selenium.webdriver.chrome.service import Service

    binary, driver_path = found
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'profile'}")
    options.add_argument("--window-size=1280,900")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(executable_path=driver_path))
    try:
        driver.get((demo_dir / "report.html").resolve().as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth, i.naturalHeight,"
            " i.getBoundingClientRect().width]);")
        assert len(images) >= 10, f"expected the report's figures, found {len(images)} images"
        for alt, complete, width, height, shown in images:
            assert complete and width > 0 and height > 0, f"figure {alt!r} did not decode"
            assert shown > 0, f"figure {alt!r} is not displayed"
        driver.save_screenshot(str(tmp_path / "report-desktop.png"))
        # a phone: 390 css px wide; the page itself must not scroll sideways (wide tables scroll in their box)
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 390, "height": 844, "deviceScaleFactor": 2, "mobile": True})
        driver.refresh()
        widths = driver.execute_script(
            "return [document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth,"
            " Math.max(...Array.from(document.images).map(i => i.getBoundingClientRect().right))];")
        scroll_doc, scroll_body, inner, right = widths
        assert inner == 390
        assert scroll_doc <= inner and scroll_body <= inner, f"the page is {scroll_doc} px wide on a 390 px phone"
        assert right <= inner, f"a figure reaches {right} px on a 390 px phone"
        driver.save_screenshot(str(tmp_path / "report-phone.png"))
        errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        assert not errors, f"console errors: {errors}"
    finally:
        driver.quit()
    assert (tmp_path / "report-phone.png").stat().st_size > 0
