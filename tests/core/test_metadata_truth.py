"""The metadata's truth entry is fenced off like the true_* channels (sensgrip.metadata.LogMetadata)."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from sensgrip.errors import LogFormatError, ProtectedChannelError
from sensgrip.io.log import Log
from sensgrip.metadata import TRUTH_KEY, LogMetadata

META = {"seed": 3, "disk": {"diameter_m": 0.092}, TRUTH_KEY: {"disk": {"effective_diameter_m": 0.09207}}}


def _log(meta: dict | None = None) -> Log:
    t = np.arange(4) / 10.0
    return Log(t, {"x_act_m": t * 1e-3, "true_x_act_m": t * 1e-3}, {}, META if meta is None else meta)


def test_truth_cannot_be_read_by_accident() -> None:
    md = _log().metadata
    with pytest.raises(ProtectedChannelError, match=r"metadata\['truth'\] is ground truth .* "
                                                    r"Log\.ground_truth_metadata\(\)"):
        md[TRUTH_KEY]
    with pytest.raises(ProtectedChannelError, match=r"is ground truth"):
        md.get(TRUTH_KEY)  # .get must not turn the fence into a silent None
    # what a rig records is all an iteration sees
    assert TRUTH_KEY not in md and sorted(md) == ["disk", "seed"] and len(md) == 2
    assert dict(md) == {"seed": 3, "disk": {"diameter_m": 0.092}}
    assert "0.09207" not in repr(md) and "truth=<fenced>" in repr(md)


def test_benchmarks_read_truth_through_the_accessor() -> None:
    log = _log()
    truth = log.ground_truth_metadata()
    assert truth == {"disk": {"effective_diameter_m": 0.09207}}
    truth["disk"]["effective_diameter_m"] = 1.0  # a deep copy: the log is not changed
    assert log.ground_truth_metadata()["disk"]["effective_diameter_m"] == 0.09207


def test_a_log_without_truth_says_so() -> None:
    log = _log({"seed": 1})
    assert not log.metadata.has_truth
    with pytest.raises(LogFormatError, match=r"holds no 'truth' entry .* it holds \['seed'\]"):
        log.ground_truth_metadata()


def test_measured_drops_the_truth_with_the_true_channels() -> None:
    m = _log().measured()
    assert m.channel_names == ("x_act_m",) and not m.metadata.has_truth
    assert dict(m.metadata) == dict(_log().metadata)


def test_derived_logs_and_copies_keep_the_truth() -> None:
    """slice / with_channels / concat / pickle / deepcopy pass the metadata on whole."""
    log = _log()
    assert log.slice(0.0, 0.25).ground_truth_metadata() == META[TRUTH_KEY]
    assert log.with_channels(i_vcm_a=np.zeros(4)).ground_truth_metadata() == META[TRUTH_KEY]
    assert pickle.loads(pickle.dumps(log.metadata)) == log.metadata
    assert copy.deepcopy(log.metadata) == log.metadata
    assert log.metadata.with_truth() == META


def test_equality_includes_the_truth() -> None:
    other = dict(META, truth={"disk": {"effective_diameter_m": 0.0919}})
    assert _log() != _log(other)  # the measured part is equal, the truth is not
    assert LogMetadata(META) == META


def test_truth_must_be_an_object() -> None:
    with pytest.raises(LogFormatError, match=r"metadata\['truth'\] must be dict, got 5"):
        LogMetadata({TRUTH_KEY: 5})
