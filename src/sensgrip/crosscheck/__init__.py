"""sensgrip.crosscheck: MuJoCo as an independent check of sensgrip's mechanics (extra ``sensgrip[mujoco]``).

A design is written as a MuJoCo model (:mod:`~sensgrip.crosscheck.mjcf`, no MuJoCo needed),
its rigid static equilibrium is solved with MuJoCo's kinematics, springs, loop closures and
contact geometry (:mod:`~sensgrip.crosscheck.statics`), and the answers are compared with
sensgrip's sweep (:mod:`~sensgrip.crosscheck.compare`).  MuJoCo's own soft dynamics, relaxed to
rest, are in :mod:`~sensgrip.crosscheck.relax` (accuracy against time).

Importing this package does not import MuJoCo; the functions that need it call
:func:`require_mujoco`, which raises :class:`~sensgrip.errors.MissingDependencyError` with the
install command when it is missing.
"""

from __future__ import annotations

from sensgrip.crosscheck.mjcf import MjcfModel, build_mjcf
from sensgrip.crosscheck.runtime import MUJOCO_MIN_VERSION, require_mujoco

__all__ = ["MUJOCO_MIN_VERSION", "MjcfModel", "build_mjcf", "require_mujoco"]
