"""One behaviour at every entry point: the same bad value is refused the same way everywhere.

Issue 6 found seven validators that drifted (one rejected ``np.int64(2)``, another accepted it;
some took ``True`` as 1).  Every entry point below now checks its numbers through
:mod:`sensgrip.validation`, so for each of them

* a numpy scalar where a number (or an integer) is fine is accepted and gives the same result
  as the Python number;
* ``True``, ``nan``, ``inf`` and the string ``'1'`` are refused with an
  :class:`~sensgrip.errors.InputError` (of the entry point's own subclass) whose message names
  the argument and the value it got.

The entry points span the layers: design parameters, flexure formulas, command profiles,
imperfections of the twin, experiment protocols, estimators, the log and the design report.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from sensgrip.commands import CommandProfile
from sensgrip.design.loader import load_design
from sensgrip.design.model import CrossFlexure, Material
from sensgrip.errors import DesignError, InputError
from sensgrip.estimation.frf import estimate_frf
from sensgrip.estimation.stiffness import find_turning_points
from sensgrip.experiments.protocols import Grasp, Repeatability
from sensgrip.flexures import cross_flexure_stiffness, parallel_guide_stiffness
from sensgrip.io.log import Log
from sensgrip.report.design_check import check_hinge
from sensgrip.twin.imperfections import Imperfections, scale_hinge_stiffness

NYLON = load_design("nylon")
_T = np.arange(256) / 1000.0
CHIRP_LOG = Log(_T, {"i_vcm_a": np.sin(2 * np.pi * 20 * _T), "x_act_m": 1e-3 * np.sin(2 * np.pi * 20 * _T + 0.3)})


def _profile(**kwargs: Any) -> CommandProfile:
    return CommandProfile(**{"name": "t", "mode": "current", "rate_hz": 100.0, "command": np.zeros(3), **kwargs})


@dataclasses.dataclass(frozen=True)
class EntryPoint:
    """A public entry point with one numeric argument: ``call(value)``."""

    label: str
    argument: str
    call: Callable[[Any], Any]
    python_value: Any  # an accepted Python value
    numpy_value: Any  # the same value as a numpy scalar
    error: type[InputError] = InputError


ENTRY_POINTS = [
    EntryPoint("Material", "youngs_modulus", lambda v: Material("m", v, 1e6).youngs_modulus, 2, np.int64(2),
               DesignError),
    EntryPoint("CrossFlexure", "thickness", lambda v: CrossFlexure(0.013, 0.01, v).thickness, 2, np.int64(2),
               DesignError),
    EntryPoint("cross_flexure_stiffness", "youngs_modulus", lambda v: cross_flexure_stiffness(v, 0.01, 1e-3, 0.013),
               2, np.int64(2)),
    EntryPoint("parallel_guide_stiffness", "n_leaves", lambda v: parallel_guide_stiffness(2e11, 2e-14, 0.06, v),
               2, np.int64(2)),
    EntryPoint("CommandProfile", "rate_hz", lambda v: _profile(rate_hz=v).duration, 2, np.int64(2)),
    EntryPoint("CommandProfile", "repetition", lambda v: _profile(repetition=v).repetition, 2, np.int64(2)),
    EntryPoint("Imperfections", "disk_stiffness", lambda v: Imperfections(disk_stiffness=v).disk_stiffness,
               2, np.int64(2)),
    EntryPoint("scale_hinge_stiffness", "scale",
               lambda v: scale_hinge_stiffness(NYLON, v).hinges[0].stiffness, 2, np.int64(2)),
    EntryPoint("Repeatability", "repetitions", lambda v: Repeatability(repetitions=v).repetitions, 2, np.int64(2)),
    EntryPoint("Grasp", "periods", lambda v: Grasp(periods=v).periods, 2, np.int64(2)),
    EntryPoint("find_turning_points", "hysteresis",
               lambda v: tuple(find_turning_points(np.array([0.0, 5.0, 0.0, 5.0]), v)), 2, np.int64(2)),
    EntryPoint("estimate_frf", "nperseg", lambda v: estimate_frf(CHIRP_LOG, nperseg=v).frequency.size, 64,
               np.int64(64)),
    EntryPoint("Log.slice", "t0", lambda v: Log(np.arange(5.0), {"x_act_m": np.zeros(5)}).slice(v).n_samples,
               2, np.int64(2)),
    EntryPoint("check_hinge", "rotation", lambda v: check_hinge(NYLON.hinges[0], NYLON.material, v).stress,
               2, np.int64(2)),
]

BAD_VALUES = [True, math.nan, math.inf, "1"]


def _id(entry: EntryPoint) -> str:
    return f"{entry.label}.{entry.argument}"


@pytest.mark.parametrize("entry", ENTRY_POINTS, ids=_id)
def test_numpy_scalar_is_accepted_like_the_python_number(entry: EntryPoint) -> None:
    """np.int64(2) where 2 is fine gives exactly the result of 2 (no error, no drift).

    Parameter dataclasses keep the value as given (they are checked, not converted, so that
    their metadata is unchanged); equality is exact either way.
    """
    expected = entry.call(entry.python_value)
    got = entry.call(entry.numpy_value)
    assert got == expected  # exact: the same number


@pytest.mark.parametrize("bad", BAD_VALUES, ids=repr)
@pytest.mark.parametrize("entry", ENTRY_POINTS, ids=_id)
def test_bad_value_is_refused_naming_argument_and_value(entry: EntryPoint, bad: Any) -> None:
    with pytest.raises(entry.error) as info:
        entry.call(bad)
    message = str(info.value)
    assert entry.argument in message, message
    # scalar checks quote the value; array checks (formulas that broadcast) name the dtype of a
    # bool or a string, or quote the non-finite value
    assert repr(bad) in message or "dtype" in message, message


@pytest.mark.parametrize("entry", [e for e in ENTRY_POINTS if e.error is not InputError], ids=_id)
def test_design_values_raise_design_errors(entry: EntryPoint) -> None:
    """The caller's error class survives the shared module (design files raise DesignError)."""
    with pytest.raises(DesignError):
        entry.call(True)
