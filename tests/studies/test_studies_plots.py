"""Tolerance figures: they take ax=, return handles, and draw the data they were given."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sensgrip.plots.tolerance import plot_histograms, plot_study, plot_tornado  # noqa: E402
from sensgrip.studies import sensitivities  # noqa: E402


@pytest.fixture()
def sens():
    rng = np.random.default_rng(2)
    x = rng.standard_normal((4000, 4))
    y = 2.0 * x[:, 0] + x[:, 1] + 0.5 * x[:, 2]
    return sensitivities(x, ["dx_H2_r_m", "dy_H2_r_m", "kf_H3_l", "kf_H4_l"], y, "y")


def test_tornado_bars_are_the_grouped_shares(sens):
    fig, ax = plt.subplots()
    h = plot_tornado(sens, ax=ax, top=2)
    assert h.ax is ax
    # x and y of H2 add up (4 + 1 of 5.25), H3's stiffness is 0.25 of 5.25; largest on top
    assert h.groups == ("H3.l stiffness", "H2.r position")
    widths = [b.get_width() for b in h.bars]
    np.testing.assert_allclose(widths, [100 * 0.25 / 5.25, 100 * 5.0 / 5.25], atol=1.0)  # sampling, n = 4000
    plt.close(fig)


def test_histograms_count_every_finite_sample_in_display_units():
    fig, ax = plt.subplots()
    values = {"a": np.array([1e-4, 2e-4, np.nan, 3e-4]), "b": np.array([2e-4, 2.5e-4])}
    h = plot_histograms(values, "transition_i_d92_m", "transition", ax=ax, bins=5)
    assert h.labels == ("a", "b")
    assert sum(p.get_height() for p in h.bars[0]) == 3  # the NaN is dropped, not counted
    lo = min(p.get_x() for p in h.bars[0])
    assert lo == pytest.approx(0.1)  # mm on the axis: 1e-4 m -> 0.1 mm
    assert "[mm]" in ax.get_xlabel()
    plt.close(fig)


def test_study_figure_has_a_row_of_histograms_and_a_row_of_tornados(sens):
    h = plot_study([("k", {"s": np.arange(5.0)}, "k_free_n_per_m")], [("y", sens), ("y again", sens)])
    assert len(h.histograms) == 1 and len(h.tornados) == 2
    assert not h.figure.axes[1].get_visible()  # the unused histogram slot is hidden
    plt.close(h.figure)


def test_tornado_warns_when_the_shares_do_not_add_up_to_r2():
    """Correlated inputs (x2 follows x1): SRC^2 sum past R^2 by more than 0.1; the chart says the shares are rough
    and its title carries the adjusted R^2."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((2000, 2))
    x[:, 1] = x[:, 0] + 0.3 * x[:, 1]
    s = sensitivities(x, ["dx_H2_r_m", "kf_H3_l"], x[:, 0] - 0.5 * x[:, 1] + 0.1 * rng.standard_normal(2000), "y")
    assert s.shares_disagree
    fig, ax = plt.subplots()
    plot_tornado(s, ax=ax)
    assert any("rough" in t.get_text() for t in ax.texts) and "adjusted" in ax.get_title()
    plt.close(fig)
