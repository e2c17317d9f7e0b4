"""Finding the optional MuJoCo dependency (imported lazily, only by the functions that need it)."""

from __future__ import annotations

import importlib
from types import ModuleType

from sensgrip.errors import MissingDependencyError

#: oldest MuJoCo release the cross-check is written against (``mujoco>=3.1`` in pyproject's extra)
MUJOCO_MIN_VERSION = (3, 1)
#: how to get it, quoted in the error
INSTALL_HINT = "pip install 'sensgrip[mujoco]'"


def require_mujoco() -> ModuleType:
    """Import and return the ``mujoco`` module.

    Raises
    ------
    MissingDependencyError
        MuJoCo is not installed, or older than :data:`MUJOCO_MIN_VERSION`; the message says how
        to install it.
    """
    try:
        mujoco = importlib.import_module("mujoco")
    except ImportError:
        raise MissingDependencyError(f"the MuJoCo cross-check needs MuJoCo, which is not installed: {INSTALL_HINT}") \
            from None
    version = tuple(int(p) for p in mujoco.__version__.split(".")[:2] if p.isdigit())
    if version < MUJOCO_MIN_VERSION:
        raise MissingDependencyError(
            f"the MuJoCo cross-check needs mujoco >= {'.'.join(map(str, MUJOCO_MIN_VERSION))}, found "
            f"{mujoco.__version__}: {INSTALL_HINT}")
    return mujoco
