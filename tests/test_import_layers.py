"""Imports run one way: every sensgrip module imports its own package and lower layers only.

The layering (README, "Repository") is the table ``LAYERS`` below.  A module of package P at
level L may import

* modules of P itself (any level - a package is one unit), and
* modules of packages at a level strictly below L.

It may not import a package at a higher level, nor a *different* package at the same level
(two level-3 packages such as ``mechanics`` and ``devices`` stay independent of each other).
Every ``import`` statement counts: module level, inside functions and classes, under
``if TYPE_CHECKING:``, and relative ``from . import x`` / ``from ..io import Log`` forms - an
import hidden in a function body is still a dependency.

The test parses the source with :mod:`ast` (nothing is imported), so it also catches imports
on code paths no other test runs.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import sensgrip

SRC = Path(sensgrip.__file__).resolve().parent
ROOT = "sensgrip"

#: top-level unit of sensgrip (first name after ``sensgrip.``) -> layer; lower imports nothing higher
LAYERS: dict[str, int] = {
    # 0: leaves - no sensgrip import but errors (and each other where listed below)
    "errors": 0,
    "units": 0,
    "validation": 0,
    "flexures": 0,
    "reference": 0,
    "metadata": 0,
    # 1: data types shared by everything above
    "io": 1,
    "commands": 1,
    # 2: parameter dataclasses and presets
    "design": 2,
    # 3: physics of the linkage and of the devices
    "mechanics": 3,
    "devices": 3,
    # 4: the twin and the estimators
    "twin": 4,
    "estimation": 4,
    "crosscheck": 4,
    # 5: where experiments run
    "backends": 5,
    "online": 5,
    "studies": 5,  # tolerance and design studies (mechanics, design, estimation below; dask lazily)
    # 6: protocols and the runner
    "experiments": 6,
    # 7: presentation
    "plots": 7,
    "report": 7,
    # 8: applications built on presentation (the demo report)
    "demo": 8,
    # 9: command line
    "cli": 9,
}

#: the package ``__init__`` re-exports from anywhere, so it sits above every layer ...
TOP_LEVEL = max(LAYERS.values()) + 1
#: ... and only the application edge may import it (``sensgrip --version`` reads ``__version__``)
ROOT_IMPORTERS = frozenset({"cli"})

#: level-0 leaves may use these leaves (the shared error types and unit constants) and nothing else
LEAF_MAY_IMPORT: dict[str, frozenset[str]] = {
    "errors": frozenset(),
    "units": frozenset(),
    "validation": frozenset({"errors"}),
    "flexures": frozenset({"errors", "validation", "units"}),
    "reference": frozenset({"errors", "units"}),
    "metadata": frozenset({"errors"}),
}


@dataclass(frozen=True)
class Fault:
    """One import that breaks the layering."""

    file: str
    line: int
    statement: str
    why: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.statement}  <- {self.why}"


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _unit_of(module: str) -> str | None:
    """Top-level unit of a sensgrip module name ("sensgrip.io.log" -> "io"); None for the root."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _targets(node: ast.Import | ast.ImportFrom, module: str, package_file: bool) -> list[str]:
    """Absolute sensgrip module names an import statement pulls in (others ignored)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name == ROOT or a.name.startswith(ROOT + ".")]
    if node.level:  # relative: resolve against the importing module's package
        package = module.split(".") if package_file else module.split(".")[:-1]
        if node.level - 1 > len(package) - 1:
            return [f"<relative import beyond {ROOT}>"]
        base = package[: len(package) - (node.level - 1)]
        source = ".".join(base + ([node.module] if node.module else []))
    else:
        source = node.module or ""
    if not (source == ROOT or source.startswith(ROOT + ".")):
        return []
    if source == ROOT:
        # ``from sensgrip import errors`` imports the sub-module; ``from sensgrip import Log`` the root
        return [f"{ROOT}.{a.name}" if a.name in LAYERS else ROOT for a in node.names]
    return [source]


def _statement(lines: list[str], node: ast.Import | ast.ImportFrom) -> str:
    """The import statement's source on one line.  (Not ast.get_source_segment: it splits the whole
    file at every call, which over the package's imports took most of this checker's time.)"""
    rows = [line.encode() for line in lines[node.lineno - 1:node.end_lineno]]  # offsets are UTF-8 bytes
    rows[-1] = rows[-1][:node.end_col_offset]
    rows[0] = rows[0][node.col_offset:]
    return " ".join(b" ".join(rows).decode().split())


def _faults_in(path: Path, src: Path = SRC) -> list[Fault]:
    """Faults of one file of the package rooted at ``src`` (the directory ``sensgrip/``)."""
    module = _module_name(path, src)
    rel = str(path.relative_to(src.parent))
    unit = _unit_of(module)
    if unit is None:
        own_level = TOP_LEVEL
    elif unit in LAYERS:
        own_level = LAYERS[unit]
    else:
        return [Fault(rel, 1, module, f"{unit!r} has no layer in LAYERS (add it to the table and docs)")]
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=rel)
    lines = source.splitlines()
    faults: list[Fault] = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        targets = _targets(node, module, _is_package(path))
        if not targets:
            continue
        statement = _statement(lines, node)
        for target in targets:
            if target.startswith("<"):
                faults.append(Fault(rel, node.lineno, statement, target))
                continue
            other = _unit_of(target)
            if other is None:
                if unit is not None and unit not in ROOT_IMPORTERS:
                    faults.append(Fault(rel, node.lineno, statement,
                                        f"imports the package root {ROOT!r} (which imports every layer)"))
                continue
            if other == unit:
                continue
            if other not in LAYERS:
                faults.append(Fault(rel, node.lineno, statement, f"imports {target!r}, which has no layer in LAYERS"))
                continue
            level = LAYERS[other]
            if level > own_level:
                faults.append(Fault(rel, node.lineno, statement,
                                    f"{unit} (level {own_level}) imports {other} (level {level}): upward"))
            elif level == own_level:
                if own_level == 0 and other in LEAF_MAY_IMPORT.get(unit, frozenset()):
                    continue
                faults.append(Fault(rel, node.lineno, statement,
                                    f"{unit} and {other} are both level {level}: different packages at one level"))
    return faults


def _all_faults() -> list[Fault]:
    faults: list[Fault] = []
    for path in sorted(SRC.rglob("*.py")):
        faults.extend(_faults_in(path))
    return faults


def test_every_module_imports_only_downwards() -> None:
    faults = _all_faults()
    assert not faults, "upward or sideways imports:\n" + "\n".join(str(f) for f in faults)


def test_every_top_level_unit_has_a_layer() -> None:
    """A new sub-package or module must be placed in the table (and the docs) to be checked."""
    units = {p.stem if p.is_file() else p.name for p in SRC.iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    missing = sorted(units - set(LAYERS))
    assert not missing, f"units without a layer in LAYERS: {missing}"


# --- the checker itself: each kind of fault it must catch, on a synthetic file ---------------


def _check_snippet(tmp_path: Path, relpath: str, code: str) -> list[Fault]:
    """Run the checker on ``code`` as if it were src/sensgrip/<relpath> (in a scratch tree)."""
    path = tmp_path / "sensgrip" / relpath
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(code, encoding="utf-8")
    return _faults_in(path, tmp_path / "sensgrip")


@pytest.mark.parametrize(
    ("relpath", "code", "line", "why"),
    [
        ("design/x.py", "from sensgrip.mechanics.sweep import GripperModel\n", 1, "upward"),
        ("design/x.py", "def f():\n    from sensgrip.twin import simulate\n", 2, "upward"),
        ("design/x.py", "import numpy\nimport sensgrip.cli.main\n", 2, "upward"),
        ("design/x.py", "from ..mechanics import sweep\n", 1, "upward"),
        ("design/sub/x.py", "from ...estimation import stiffness\n", 1, "upward"),
        ("mechanics/x.py", "from sensgrip.devices.vcm import VcmParams\n", 1, "different packages at one level"),
        ("io/__init__.py", "from ..commands import CommandProfile\n", 1, "different packages at one level"),
        ("errors.py", "from sensgrip.units import MM\n", 1, "different packages at one level"),
        ("twin/x.py", "import sensgrip\n", 1, "package root"),
        ("twin/x.py", "from sensgrip import Log\n", 1, "package root"),
        ("twin/x.py", "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n"
                      "    from sensgrip.backends import Backend\n", 4, "upward"),
        ("nowhere/x.py", "x = 1\n", 1, "no layer"),
    ],
)
def test_checker_names_file_line_and_import(tmp_path: Path, relpath: str, code: str, line: int, why: str) -> None:
    """Each kind of fault is reported once, with the file, the line and the reason."""
    faults = _check_snippet(tmp_path, relpath, code)
    assert len(faults) == 1, faults
    fault = faults[0]
    assert why in fault.why
    assert fault.file == f"sensgrip/{relpath}"
    assert fault.line == line
    assert why == "no layer" or "import" in fault.statement


@pytest.mark.parametrize(
    ("relpath", "code"),
    [
        ("twin/x.py", "from sensgrip.mechanics.sweep import GripperModel\nfrom sensgrip.io import Log\n"),
        ("twin/x.py", "from . import simulate\nfrom .simulate import run\n"),
        ("design/__init__.py", "from .model import GripperDesign\nfrom . import loader\n"),
        ("validation.py", "from sensgrip.errors import InputError\n"),
        ("flexures.py", "from sensgrip.validation import require_positive\n"),
        ("report/x.py", "from sensgrip import errors\nimport numpy\n"),
        ("__init__.py", "from sensgrip.cli.main import main\n"),
        ("cli/x.py", "from sensgrip import __version__\n"),
    ],
)
def test_checker_accepts_downward_and_own_package_imports(tmp_path: Path, relpath: str, code: str) -> None:
    assert _check_snippet(tmp_path, relpath, code) == []


# --- import side effects ----------------------------------------------------------------------

#: modules ``import sensgrip`` must not load: the plot stack, the CLI framework, the optional
#: HDF5 driver, and the layers above the re-exported ones (twin, backends, experiments, plots,
#: report, cli).  scipy is not listed: it is a core dependency and ``sensgrip.io`` reads .mat
#: files with ``scipy.io`` at import.
FORBIDDEN_ON_IMPORT = ("matplotlib", "click", "h5py", "sensgrip.cli", "sensgrip.plots", "sensgrip.report",
                       "sensgrip.backends", "sensgrip.experiments", "sensgrip.twin")


def test_import_sensgrip_has_no_side_effects(tmp_path: Path) -> None:
    """A fresh interpreter imports sensgrip: no plotting/CLI stack, no output, no files written."""
    probe = (
        "import sys, json\n"
        "import sensgrip\n"
        f"forbidden = {FORBIDDEN_ON_IMPORT!r}\n"
        "bad = sorted(m for m in sys.modules if any(m == f or m.startswith(f + '.') for f in forbidden))\n"
        "print(json.dumps(bad))\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path,
                          check=True, timeout=120)
    assert done.stdout.strip() == "[]", f"import sensgrip loaded {done.stdout.strip()}"
    assert done.stderr == "", f"import sensgrip wrote to stderr: {done.stderr!r}"
    assert list(tmp_path.iterdir()) == [], "import sensgrip wrote files into the working directory"
