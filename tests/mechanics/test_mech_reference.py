"""Every sweep path against the rows and events pinned before the speed work (issue 8 §2: the
sweep must stay exact).  Cases, fields and the writer of the stored file are in
``sweep_reference.py`` beside this file (``tests/data/sweep_reference.npz``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location("sweep_reference", Path(__file__).with_name("sweep_reference.py"))
ref_module = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref_module)
CASES, REFERENCE, ROW_FIELDS, record, run_case = (ref_module.CASES, ref_module.REFERENCE, ref_module.ROW_FIELDS,
                                                  ref_module.record, ref_module.run_case)
fingerprint = ref_module.fingerprint

#: tolerances by unit, with their reasons: the brief's 1e-9 N and 1e-12 m ("identical to the
#: code before"); rotations 1e-11 rad (1e-12 m at the 0.1 m scale of a finger is 1e-11 rad);
#: drive stiffness relative 1e-9 (a derivative of the force, ~100-3000 N/m); codes exactly
ATOL = {"N": 1e-9, "m": 1e-12, "rad": 1e-11}
STIFFNESS_RTOL = 1e-9


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(REFERENCE) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def models() -> dict:
    return {}


@pytest.mark.parametrize("name", list(CASES))
def test_sweep_equals_the_pinned_reference(name, stored, models):
    design = CASES[name][0]
    if fingerprint(design) != str(stored[f"design:{design}"]):
        pytest.fail(f"design {design!r} is not the one the reference was written with: if that change is meant, "
                    "rewrite tests/data/sweep_reference.npz with `python tests/mechanics/sweep_reference.py` "
                    "(from code whose sweep is otherwise unchanged)")
    got = record(name, run_case(name, models))
    assert got.keys() == {k.split(":", 1)[1] for k in stored if k.startswith(name + ":")}
    for field, value in got.items():
        ref = stored[f"{name}:{field}"]
        assert value.shape == ref.shape, f"{name}: {field} has shape {value.shape}, reference {ref.shape}"
        unit = ROW_FIELDS.get(field) or {"event_x": "m", "event_force": "N", "event_label": "code"}[field]
        if unit == "code":
            np.testing.assert_array_equal(value, ref, err_msg=f"{name}: {field}")
        elif unit == "N/m":
            np.testing.assert_allclose(value, ref, rtol=STIFFNESS_RTOL, atol=1e-9, err_msg=f"{name}: {field}")
        else:
            np.testing.assert_allclose(value, ref, rtol=0, atol=ATOL[unit], err_msg=f"{name}: {field}")
