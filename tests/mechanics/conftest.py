"""Tests marked ``slow`` here run only when asked for (``pytest -m slow``), so the default suite
stays fast; the default run keeps a small version of each (see test_mech_random_linkages.py)."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if "slow" in (config.getoption("markexpr") or ""):
        return
    skip = pytest.mark.skip(reason="slow: run with pytest -m slow")
    for item in items:
        if "slow" in item.keywords and "tests/mechanics/" in item.nodeid.replace("\\", "/"):
            item.add_marker(skip)
