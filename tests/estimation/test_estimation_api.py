"""sensgrip.estimation re-exports exactly the public names of its modules, without import side effects."""

from __future__ import annotations

import sensgrip.estimation as estimation
from sensgrip.estimation import calibration, frf, stiffness


def test_package_reexports_every_public_name_once() -> None:
    modules = (calibration, frf, stiffness)
    expected = [name for module in modules for name in module.__all__]
    assert sorted(estimation.__all__) == sorted(expected)
    assert len(set(estimation.__all__)) == len(estimation.__all__)
    for module in modules:
        for name in module.__all__:
            assert getattr(estimation, name) is getattr(module, name)
