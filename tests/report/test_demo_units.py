"""Contracts of the demo's pieces that need no twin run: result rows, number formatting, the page."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

from sensgrip.demo.render import format_text_table, row_cells
from sensgrip.demo.results import DemoSettings, ResultRow, demo_protocols
from sensgrip.demo.run import _move_into_place
from sensgrip.errors import InputError
from sensgrip.report.html import EmbeddedFigure, Section, Table, format_number, render_page


def _row(**kw) -> ResultRow:
    base = {"key": "k", "section": "size", "source": "III.E", "quantity": "largest error", "unit": "mm",
            "scale": 1e-3, "thesis": 0.13e-3, "thesis_text": "0.13 mm", "sensgrip": 0.02e-3, "lower_is_better": True}
    return ResultRow(**{**base, **kw})


def test_beats_thesis_by_is_the_ratio_only_for_a_smaller_error():
    assert _row().beats_thesis_by == pytest.approx(6.5)  # 0.13 / 0.02
    assert _row(sensgrip=0.2e-3).beats_thesis_by is None  # larger error: no claim
    assert _row(lower_is_better=False).beats_thesis_by is None  # not an error: no claim
    assert _row(sensgrip=None).beats_thesis_by is None


def test_result_row_refuses_an_unknown_section_nan_and_a_bad_scale():
    with pytest.raises(InputError, match="section must be one of"):
        _row(section="nowhere")
    with pytest.raises(InputError, match="sensgrip must be finite or None"):
        _row(sensgrip=float("nan"))
    with pytest.raises(InputError, match="scale must be a positive float"):
        _row(scale=0.0)


def test_result_row_round_trips_through_its_dict():
    row = _row(sigma=1e-6, truth=0.1e-3, note="n")
    assert ResultRow.from_dict(row.to_dict()) == row


def test_format_number_keeps_four_significant_digits():
    assert format_number(0.0012344) == "0.001234"
    assert format_number(263.345) == "263.3"
    assert format_number(None) == "-"
    assert format_number(0.0) == "0"
    with pytest.raises(ValueError, match="finite"):
        format_number(float("inf"))


def test_row_cells_show_display_units_and_the_beat():
    cells = "".join(row_cells(_row()))
    assert '<span class="v">0.13</span>' in cells and '<span class="v">0.02</span>' in cells
    assert "6.5x smaller" in cells
    assert "largest error" in format_text_table([_row()])


def test_embedded_figure_refuses_bytes_that_are_not_png():
    with pytest.raises(ValueError, match="PNG"):
        EmbeddedFigure("x", b"GIF89a", "c", "a")


def test_page_is_one_document_with_viewport_and_no_external_resource():
    class Refs(HTMLParser):
        refs: list[str] = []

        def handle_starttag(self, tag, attrs):
            for name, value in attrs:
                if name in ("src", "href") and value and not value.startswith(("#", "data:")):
                    self.refs.append(value)

    page = render_page("t", ["intro"], [Section("s", "S", "III.A", ("p",), (), (Table("s", ("a",), ()),))])
    assert page.startswith("<!DOCTYPE html>") and 'name="viewport"' in page
    parser = Refs()
    parser.feed(page)
    assert parser.refs == []


def test_quick_settings_keep_table_5s_disks_and_fewer_runs():
    quick, full = DemoSettings(quick=True), DemoSettings()
    assert quick.disks_mm == (90.0, 92.0, 94.0) and full.disks_mm == (90.0, 91.0, 92.0, 93.0, 94.0)
    assert full.repetitions == 14  # II.G
    assert set(demo_protocols(quick)) < set(demo_protocols(full))
    with pytest.raises(InputError, match="seed"):
        DemoSettings(seed=-1)


def test_move_into_place_replaces_a_full_folder_and_leaves_no_sibling(tmp_path):
    out, tmp = tmp_path / "out", tmp_path / ".out.tmp"
    out.mkdir()
    (out / "old.txt").write_text("old")
    tmp.mkdir()
    (tmp / "report.html").write_text("new")
    _move_into_place(tmp, out)
    assert sorted(p.name for p in out.iterdir()) == ["report.html"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_text_table_says_why_an_estimate_is_blank():
    """A row without an estimate shows its note in the terminal table (shortened to NOTE_WIDTH), never a bare dash."""
    import dataclasses

    from sensgrip.demo.render import NOTE_WIDTH

    blank = dataclasses.replace(_row(), sensgrip=None, sigma=None, note="not detected")
    line = format_text_table([blank]).splitlines()[-1]
    assert line.rstrip().endswith("not detected")
    long = dataclasses.replace(blank, note="x" * 200)
    line = format_text_table([long]).splitlines()[-1]
    assert line.rstrip().endswith("x" * (NOTE_WIDTH - 3) + "...")
    # an estimate keeps its comparison with the thesis, not its note
    assert "6.5x smaller" in format_text_table([dataclasses.replace(_row(), note="a note")])
