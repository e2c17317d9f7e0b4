"""The analysis page (``sensgrip analyze --plot``) draws what the AnalysisResult holds, in display units.

The assertions read the data back from the artists: a page that plotted another array, another
path, or metres as millimetres fails them.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sensgrip.design.loader import load_design  # noqa: E402
from sensgrip.estimation.analyze import analyze  # noqa: E402
from sensgrip.estimation.pose import Path  # noqa: E402
from sensgrip.plots.estimation import MAX_PLOTTED_POINTS, plot_analysis  # noqa: E402


@pytest.fixture(scope="module")
def results(stage_calibration, grasp_log_92):
    cal = stage_calibration
    return analyze(grasp_log_92, cal, load_design("nylon")), analyze(grasp_log_92, cal)


def test_page_holds_force_stiffness_and_contact_forces(results):
    with_design, _ = results
    h = plot_analysis(with_design, title="g92")
    assert len(h["axes"]) == 3 and h["contact"] is not None
    # F^(X): the clamping points are the result's samples of that path, X in mm, F in N (exact copies)
    idx = np.flatnonzero(with_design.pose.path == 1)
    idx = idx[::max(1, idx.size // MAX_PLOTTED_POINTS)]
    x, f = h["force"]["lines"][Path.CLAMPING].get_data()
    np.testing.assert_array_equal(x, with_design.position[idx] * 1e3)
    np.testing.assert_array_equal(f, with_design.force.force[idx])
    # every onset is marked at its X in mm, on the force panel and on the stiffness panel
    marked = sorted(float(line.get_xdata()[0]) for line in h["force"]["onsets"][1::2])
    assert marked == pytest.approx(sorted(o.x * 1e3 for o in with_design.onsets), abs=0)
    assert len(h["stiffness"]["local"]) == len(with_design.stiffness)
    # the diameter is in the page title, in mm, with its sigma
    d = with_design.diameter
    assert f"{d.diameter * 1e3:.3f} +- {d.uncertainty * 1e3:.3f} mm" in h["figure"].get_suptitle()


def test_page_without_design_has_no_contact_panel(results):
    _, bare = results
    h = plot_analysis(bare)
    assert len(h["axes"]) == 2 and h["contact"] is None


def test_contact_panel_is_one_contiguous_clamping_pass(results):
    """A 1.5-period log has two clamping passes; the Fig. 16 panel draws the one that ends at the end of
    clamping, sample by sample (its time axis steps by one sample period, never across the releasing path
    between the passes), starting at 0 s from that pass's first sample."""
    with_design, _ = results
    h = plot_analysis(with_design)
    t, f = h["contact"]["lines"]["actuator"].get_data()
    stop = with_design.end_of_clamping
    assert np.count_nonzero(np.diff(with_design.pose.path[:stop + 1] > 0)) >= 1  # the log holds another pass first
    dt = float(with_design.t[1] - with_design.t[0])
    np.testing.assert_allclose(np.diff(t), dt, rtol=1e-6)  # the twin's uniform clock, rounding of t only
    start = stop + 1 - t.size
    assert t[0] == 0.0 and np.all(with_design.pose.path[start:stop + 1] > 0)
    assert start == 0 or with_design.pose.path[start - 1] <= 0  # the whole run, from its first sample
    np.testing.assert_array_equal(f, with_design.force.force[start:stop + 1])
