"""The thesis's published figures: internally consistent where the thesis states the same thing twice."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.reference import THESIS, figure


def test_table5_means_match_the_rows() -> None:
    """Table 5 prints per-disk widths and their mean; the mean is rounded to 0.01 mm."""
    for rows, mean in (("transition_I", "transition_I_mean"), ("transition_II", "transition_II_mean")):
        assert np.mean(THESIS[rows].value) == pytest.approx(THESIS[mean].value, abs=0.005e-3)  # 0.01 mm rounding


def test_force_band_is_two_percent_of_full_scale() -> None:
    """III.B: +-0.08 N is 2 % of the 4 N full scale."""
    assert THESIS["force_residual_band"].value / THESIS["force_full_scale"].value == pytest.approx(0.02)


def test_table8_is_monotonic_in_current() -> None:
    x = np.asarray(THESIS["table8_x"].value)
    assert x.size == 8 and np.all(np.diff(x) > 0)


def test_every_entry_is_sourced_and_si() -> None:
    for key, fig in THESIS.items():
        assert fig.source and fig.published, key
        # SI: no millimetre unit anywhere in the stored units
        assert "mm" not in fig.unit, key


def test_unknown_key_lists_the_known_ones() -> None:
    with pytest.raises(KeyError, match="no thesis figure 'nope'; known: .*eq18_slope"):
        figure("nope")
