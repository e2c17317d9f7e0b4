"""Reference sweeps pinned before the sweep was made faster (issue 8 §2): the cases, the fields
compared, and the writer of ``tests/data/sweep_reference.npz``.

The speed work must not change any answer, so ``test_mech_reference.py`` compares every case
here against the stored rows and events.  The cases cover every path of the sweep: the issue's
401-step benchmark sweep, free sweeps, grids that do not start at 0, the two-finger model and an
off-centre disk, a distal-only contact, a lift-off in the locked grasp that resumes position
control, penalty (eq 21) objects including the stiff case whose Newton converges only linearly
in the 1 um transition, both presets, the test designs of ``tests/data`` and a random-linkage
four-bar with a free pin.

Regenerate only on purpose (a deliberate change of the answers, or of a design: the file also
holds a digest of each design, and the test names a design that changed), from the repository
root::

    python tests/mechanics/sweep_reference.py

The file was written by the code at commit de3957a (before the speed work of wip-sweep).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import os
import tempfile
import tomllib
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

from sensgrip.design.loader import load_design, parse_design
from sensgrip.design.model import GripperDesign
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel, SweepResult
from sensgrip.units import MM

DATA = Path(__file__).resolve().parents[1] / "data"
REFERENCE = DATA / "sweep_reference.npz"

#: result fields compared row by row, with the unit that picks their tolerance
ROW_FIELDS = {"x": "m", "force": "N", "stiffness": "N/m", "body_rotation": "rad", "theta_p": "rad",
              "theta_d": "rad", "segment_force": "N", "segment_gap": "m", "segment_point": "m",
              "points": "m", "finger_pose": "code", "force_controlled": "code", "segment_in_contact": "code"}
EVENT_KINDS = ("touch", "lift_off", "lock")


def load_module(path: Path):
    """Import a helper file by path (the suite runs with --import-mode=importlib: no sys.path)."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nylon_raw() -> dict:
    return tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())


def _pre_refit() -> GripperDesign:
    raw = _nylon_raw()
    raw["points"].update(tomllib.loads((DATA / "nylon_pre_refit_points.toml").read_text()))
    return parse_design(raw, "nylon (pre-refit geometry)")


def _family_r2() -> GripperDesign:
    """test_mech_sweep.py's family R2: its proximal contact lifts off in the locked grasp."""
    raw = _nylon_raw()
    raw["points"].update({"H2": [-30.5, 21.7], "H3": [-12.6, 53.3], "H4": [42.3, 68.6], "H6": [-31.7, -30.8],
                          "H7": [-5.1, 11.5]})
    raw.pop("checks")
    return parse_design(raw, "family R2")


def _random_fourbar() -> GripperDesign:
    """A design of test_mech_random_linkages.py's family, with a free pin at D."""
    family = load_module(Path(__file__).resolve().parent / "test_mech_random_linkages.py")
    BASE, design_text = family.BASE, family.design_text
    points = {n: (x + dx, y + dy) for (n, (x, y)), (dx, dy) in
              zip(BASE.items(), [(0.0, 0.0), (1.2, -0.8), (-2.0, 1.5), (0.7, 2.1), (-1.1, -0.4)])}
    return parse_design(tomllib.loads(design_text(points, {"H1": 0.03, "H5": 0.012, "D": 0.0, "S": 0.05})),
                        "random four-bar")


DESIGNS: dict[str, Callable[[], GripperDesign]] = {
    "nylon": lambda: load_design("nylon"),
    "steel": lambda: load_design("steel"),
    "uneven": lambda: load_design(DATA / "nylon_uneven_hinges.toml"),
    "fourbar": lambda: load_design(DATA / "fourbar_finger.toml"),
    "pre_refit": _pre_refit,
    "r2": _family_r2,
    "random": _random_fourbar,
}

#: name -> (design, grid [m], disk or None, f_max [N] or None, symmetric)
CASES: dict[str, tuple[str, np.ndarray, Disk | None, float | None, bool | None]] = {
    "benchmark_401_92mm": ("nylon", np.linspace(0, 8 * MM, 401), Disk(92 * MM), 4.0, None),
    "nylon_90mm": ("nylon", np.linspace(0, 8 * MM, 161), Disk(90 * MM), 4.0, None),
    "nylon_94mm_no_fmax": ("nylon", np.linspace(0, 8 * MM, 161), Disk(94 * MM), None, None),
    "nylon_93mm_two_fingers": ("nylon", np.linspace(0, 8 * MM, 121), Disk(93 * MM), 4.0, False),
    "nylon_off_centre": ("nylon", np.linspace(0, 8 * MM, 161), Disk(92 * MM, center=(46 * MM, 1.0 * MM)), 4.0,
                         None),
    "nylon_free_401": ("nylon", np.linspace(0, 8 * MM, 401), None, None, None),
    "nylon_from_1mm": ("nylon", np.linspace(1 * MM, 8 * MM, 141), Disk(92 * MM), 4.0, None),
    "nylon_uneven_grid": ("nylon", np.sort(np.random.default_rng(8).uniform(0, 8 * MM, 150)), Disk(91 * MM), 3.0,
                          None),
    "nylon_distal_only": ("nylon", np.linspace(0, 10 * MM, 401), Disk(60 * MM, center=(80 * MM, 0.0)), 4.0, None),
    "nylon_penalty_stiff": ("nylon", np.linspace(0, 8 * MM, 401), Disk(92.5 * MM, stiffness=1e6), 4.0, None),
    "nylon_penalty_1e7": ("nylon", np.linspace(0, 8 * MM, 161), Disk(92 * MM, stiffness=1e7), None, None),
    "steel_92mm": ("steel", np.linspace(0, 8 * MM, 201), Disk(92 * MM), 60.0, None),
    "uneven_92mm": ("uneven", np.linspace(0, 8 * MM, 201), Disk(92 * MM), 4.0, None),
    "fourbar_45mm": ("fourbar", np.linspace(0, 10 * MM, 401), Disk(45 * MM), 15.0, None),
    "pre_refit_92mm": ("pre_refit", np.linspace(0, 8 * MM, 201), Disk(92 * MM), 5.0, None),
    "r2_lift_off": ("r2", np.linspace(0, 8 * MM, 161), Disk(92 * MM), 6.0, None),
    "random_free_pin": ("random", np.linspace(0, 8 * MM, 161), None, None, None),
    "random_free_pin_44mm": ("random", np.linspace(0, 8 * MM, 161), Disk(44 * MM), 1.0, None),
}
#: cases whose tracked points are stored too (points are (N, P, 2): most of the file's size)
POINT_CASES = ("benchmark_401_92mm", "nylon_93mm_two_fingers", "nylon_off_centre", "nylon_distal_only",
               "r2_lift_off", "fourbar_45mm", "nylon_free_401")


def run_case(name: str, models: dict[str, GripperModel] | None = None) -> SweepResult:
    """The sweep of case ``name`` (``models`` caches one GripperModel per design)."""
    design, x, disk, f_max, symmetric = CASES[name]
    models = {} if models is None else models
    if design not in models:
        models[design] = GripperModel(DESIGNS[design]())
    return models[design].sweep(x, disk, f_max=f_max, symmetric=symmetric)


def record(name: str, r: SweepResult) -> dict[str, np.ndarray]:
    """The compared arrays of case ``name``'s result (fields of ROW_FIELDS, then the events)."""
    out = {f: np.asarray(getattr(r, f)) for f in ROW_FIELDS if f != "points" or name in POINT_CASES}
    out["event_x"] = np.array([e.x for e in r.events])
    out["event_force"] = np.array([e.force for e in r.events])
    out["event_label"] = np.array([f"{e.kind.value}/{e.finger}/{e.contact}/{e.segment}" for e in r.events], dtype="U64")
    return out


def fingerprint(design: str) -> str:
    """A digest of design ``design``'s parsed content, every number to 12 significant digits (so
    that round-off of the unit conversions does not count): the reference holds only while the
    designs are the ones it was written with."""
    return hashlib.sha256(_canonical(DESIGNS[design]()).encode()).hexdigest()[:16]


def _canonical(value: object) -> str:
    """A text of ``value`` (dataclasses, containers, numbers) with floats to 12 digits."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return type(value).__name__ + "(" + ",".join(
            f"{f.name}={_canonical(getattr(value, f.name))}" for f in dataclasses.fields(value)) + ")"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.12g}"
    if isinstance(value, np.ndarray):
        return _canonical(value.tolist())
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_canonical(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k!r}:{_canonical(v)}" for k, v in value.items()) + "}"
    return repr(value)


def main() -> int:
    models: dict[str, GripperModel] = {}
    arrays = {f"{name}:{k}": v for name in CASES for k, v in record(name, run_case(name, models)).items()}
    arrays.update({f"design:{d}": np.array(fingerprint(d)) for d in DESIGNS})
    fd, tmp = tempfile.mkstemp(dir=DATA, suffix=".npz")
    os.close(fd)
    try:
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, REFERENCE)
    except BaseException:
        os.unlink(tmp)
        raise
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size / 1e3:.0f} kB, {len(CASES)} cases)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
