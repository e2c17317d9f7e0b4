"""Issue 8 section 5: bad input, counted.

Run::

    python benchmarks/bad_input.py                    # committed corpus + 2000 generated cases, seed 0
    python benchmarks/bad_input.py --cases 3000 --seed 4
    python benchmarks/bad_input.py --write-corpus     # regenerate tests/robustness/corpus/

Every case is an input that sensgrip must refuse (or, for the few controls marked valid, accept):

* **design files**: the nylon preset parsed, mutated (a bad number, a missing key, a wrong type,
  an unknown key, a contradiction such as a missing hinge or ``palm_half_width_mm = 500``, an
  invalid UTF-8 byte, a file cut short before its contacts), written back as TOML and run
  through ``sensgrip simulate --design FILE --diameter-mm 92 --steps 11 --out o.csv``;
* **logs**: a 2 s twin chirp at 1 kHz written as CSV, MAT and NPZ, then mutated (a file cut at a
  row boundary or mid-row, a bad cell such as ``1_0``, ``nan`` or a Unicode digit, a channel in
  the wrong unit, ``±1e300`` N, time going backwards, a broken header; a complex, string or
  two-column MAT variable, a MAT or NPZ file cut short) and read with ``sensgrip.io.read_log``;
* **command lines**: a valid command of every sub-command with one option replaced by a bad
  value (``nan``, ``inf``, negative, zero where zero is meaningless, absurdly large run sizes,
  ``--out ''``, ``--out nodir/a.csv``, ``--out /dev/full``, unknown names, corrupt input files);
* **killed runs** (``--process-faults``, in a subprocess): ``sensgrip twin repeatability --out
  r.csv|.mat|.npz`` over an existing file, hit by SIGTERM, SIGINT or SIGKILL at a random moment
  or run under ``ulimit -f 200``; the old file must stay, or the new one be whole.

A tenth or so of the generated design and log cases are controls (the preset with a BOM, CRLF
line endings, rewritten or reordered; CSV exported by hand with ``;`` or tabs, MAT, NPZ) that must
be accepted.

Commands run in this process through :func:`sensgrip.cli.main.main` (stdout and stderr
captured, warnings recorded, a SIGALRM timer for hangs) and every case is classified as

* **clean error**: exit code 2, no exception escaping ``main``, no warning printed, the error
  on the last line of stderr, one line (``error: ...``) or click's usage error (``Error: ...``);
  for readers, a :class:`~sensgrip.errors.LogFormatError` whose message is one line;
* **traceback**: any other exception (or an error message over several lines);
* **hang**: no answer within ``--timeout`` seconds;
* **silently wrong**: a bad input accepted (exit code 0 or a log returned), or an existing output
  file changed by a run that failed;
* **warned**: a clean error preceded by a warning (counted apart; should be 0 too);
* controls: valid inputs accepted / valid inputs refused.

The counts of the last three kinds of fault must be zero.  Cases with a fault are written to
``--keep`` (default ``bad_input_faults/``) with the command that reproduces them.  The corpus
(``tests/robustness/corpus``, README there) is run first; ``tests/robustness/test_bad_inputs.py``
runs the corpus and a 60-case slice of the generated cases in the test suite.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import math
import os
import re
import shlex
import signal
import sys
import tempfile
import time
import tomllib
import warnings
import zipfile
from collections import Counter
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "robustness" / "corpus"

CLEAN, TRACEBACK, HANG, SILENT, WARNED = "clean error", "traceback", "hang", "silently wrong", "warned"
OK_VALID, REFUSED_VALID = "valid accepted", "valid refused"
#: the kinds that must be zero (issue 8 section 5)
FAULTS = (TRACEBACK, HANG, SILENT, WARNED, REFUSED_VALID)


@dataclasses.dataclass
class Case:
    """One input: files to write into the work folder, then a command line or a log to read.

    ``argv`` may hold ``{work}`` (the work folder); ``read`` names a file in it to read with
    ``read_log``.  ``protect`` lists output files (relative) that must not change if it fails.
    """

    family: str
    label: str
    files: dict[str, bytes] = dataclasses.field(default_factory=dict)
    argv: list[str] | None = None
    read: str | None = None
    valid: bool = False
    protect: tuple[str, ...] = ()

    def command(self, work: Path) -> str:
        if self.family == "process":
            return self.label
        if self.argv is not None:
            return "sensgrip " + " ".join(shlex.quote(a.replace("{work}", str(work))) for a in self.argv)
        return f"python -c \"from sensgrip.io import read_log; read_log('{work / str(self.read)}')\""


# -- running and classifying ------------------------------------------------------------------------


class _Hang(BaseException):
    pass


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: object) -> None:
        raise _Hang

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _error_line_ok(err: str) -> bool:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    if not lines:
        return False
    last = lines[-1]
    if last.startswith("Error: "):  # click's usage errors: usage, hint, then the one error line
        return True
    # "error: ..." must be the whole message; a note about a large run may come before it
    return last.startswith("error: ") and not any(ln.startswith(("Traceback", "  File")) for ln in lines)


def run_case(case: Case, work: Path, timeout: float) -> tuple[str, str]:
    """Write the case's files into ``work``, run it, return (kind, detail)."""
    from sensgrip.cli.main import main
    from sensgrip.errors import LogFormatError
    from sensgrip.io import read_log

    for name, data in case.files.items():
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    before = {p: (work / p).read_bytes() for p in case.protect if (work / p).exists()}
    # the inputs a command reads (the shared files) must not change either: stat is enough
    inputs = {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in work.iterdir()
              if p.is_file() and p.name not in case.files}
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _alarm(timeout), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                if case.argv is not None:
                    code = main([a.replace("{work}", str(work)) for a in case.argv])
                else:
                    read_log(work / str(case.read))
                    code = 0
        except _Hang:
            return HANG, f"no answer within {timeout:g} s"
        except LogFormatError as exc:
            code = 2
            if case.argv is None:
                err.write(f"error: {exc}\n")
        except BaseException as exc:  # noqa: BLE001 - classifying is the point
            return TRACEBACK, f"{type(exc).__name__}: {str(exc)[:300]}"
    changed = [p for p, data in before.items() if not (work / p).exists() or (work / p).read_bytes() != data]
    changed += [name for name, sig in inputs.items()
                if not (work / name).exists() or ((work / name).stat().st_size, (work / name).stat().st_mtime_ns) != sig]
    stale = sorted(p.name for p in work.rglob(".*.tmp"))
    if stale:
        for p in work.rglob(".*.tmp"):
            p.unlink()
        return SILENT, f"left temporary file(s) {stale}"
    if case.valid:
        return (OK_VALID, "") if code == 0 else (REFUSED_VALID, err.getvalue().strip()[-300:])
    if code == 0:
        return SILENT, "accepted: " + (out.getvalue().strip().splitlines() or [""])[0][:200]
    if changed:
        return SILENT, f"failed but changed {changed}"
    if code != 2 or not _error_line_ok(err.getvalue()):
        return TRACEBACK, f"exit {code}: {err.getvalue().strip()[-300:]}"
    if case.argv is None and "\n" in err.getvalue().strip():
        return TRACEBACK, f"message over several lines: {err.getvalue().strip()[:300]}"
    if caught:
        return WARNED, f"{caught[0].category.__name__}: {caught[0].message}"
    return CLEAN, err.getvalue().strip().splitlines()[-1]


# -- a small TOML writer (design files are nested tables, arrays of tables and scalars) -------------


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _is_tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dump_toml(doc: dict[str, Any], prefix: str = "") -> str:
    """TOML text of ``doc`` (tables as ``[a.b]``, arrays of tables as ``[[a]]``)."""
    lines = [f"{json.dumps(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict) and not _is_tables(v)]
    for k, v in doc.items():
        name = f"{prefix}{json.dumps(k)}"
        if isinstance(v, dict):
            lines += ["", f"[{name}]", dump_toml(v, prefix=f"{name}.")]
        elif _is_tables(v):
            for item in v:
                scalars = {a: b for a, b in item.items() if not isinstance(b, dict) and not _is_tables(b)}
                lines += ["", f"[[{name}]]"] + [f"{json.dumps(a)} = {_value(b)}" for a, b in scalars.items()]
                for a, b in item.items():
                    if isinstance(b, dict) or _is_tables(b):
                        lines.append(f"{json.dumps(a)} = {_value(b)}")
    return "\n".join(lines)


def nylon_text() -> str:
    return (resources.files("sensgrip.design") / "data" / "nylon.toml").read_text(encoding="utf-8")


def nylon_doc() -> dict[str, Any]:
    return tomllib.loads(nylon_text())


# -- design mutations ---------------------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")
#: numeric design entries and values that are wrong for them (each must be refused)
_POSITIVE_BAD: list[Any] = [0, 0.0, -1.0, NAN, INF, -INF, "1", True, [1.0]]


def _numeric_paths(doc: dict[str, Any]) -> list[tuple[tuple[Any, ...], list[Any]]]:
    paths: list[tuple[tuple[Any, ...], list[Any]]] = [
        (("palm_half_width_mm",), _POSITIVE_BAD),
        (("material", "youngs_modulus_gpa"), _POSITIVE_BAD),
        (("material", "yield_strength_mpa"), _POSITIVE_BAD),
        (("hinge_defaults", "thickness_mm"), _POSITIVE_BAD),
        (("hinge_defaults", "leaf_angle_rad"), [0.0, -1.0, math.pi, 10.0, NAN, INF, "pi/3"]),
        (("slider", "stroke_mm"), _POSITIVE_BAD),
        (("slider", "direction"), [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [NAN, 0.0], ["a", 0.0], [1.0], 5, "x"]),
        (("checks", "length_tolerance_mm"), [NAN, "x", -1.0]),
    ]
    for i, h in enumerate(doc["hinges"]):
        for key in ("length_mm", "height_mm", "published_stiffness_nm_per_rad"):
            if key in h:
                paths.append((("hinges", i, key), _POSITIVE_BAD))
        paths.append((("hinges", i, "stiffness_nm_per_rad"), [-1.0, NAN, INF, "x", 1e3]))
    for name in doc["points"]:
        paths.append((("points", name), [[NAN, 0.0], [INF, 0.0], ["a", 1.0], [1.0], [1.0, 2.0, 3.0], 5, "p", [True, 1.0],
                                         [1e300, 0.0]]))
    for name, spec in doc["checks"]["lengths_mm"].items():
        paths.append((("checks", "lengths_mm", name, "value"), [spec["value"] + 1.0, NAN, "x", -spec["value"]]))
    return paths


#: keys whose removal must be refused ([material] is left alone: another change makes it optional)
def _required_paths(doc: dict[str, Any]) -> list[tuple[Any, ...]]:
    paths: list[tuple[Any, ...]] = [("name",), ("points",), ("bodies",), ("hinges",), ("slider",), ("contacts",),
                                    ("phalanges",), ("palm_half_width_mm",), ("slider", "direction"),
                                    ("slider", "stroke_mm"), ("phalanges", "proximal")]
    for i, h in enumerate(doc["hinges"]):
        paths += [("hinges", i, "name"), ("hinges", i, "bodies"), ("hinges", i, "length_mm"), ("hinges", i, "height_mm")]
    for i in range(len(doc["bodies"])):
        paths += [("bodies", i, "points"), ("bodies", i, "name")]
    for i in range(len(doc["contacts"])):
        paths += [("contacts", i, "body"), ("contacts", i, "from"), ("contacts", i, "to")]
    for key in ("proximal", "distal"):
        paths += [("phalanges", key, "body"), ("phalanges", key, "from"), ("phalanges", key, "to")]
    # hinges whose loss breaks the linkage: shared points (H3-H6), the palm hinge H1, the slider's H7
    for i, h in enumerate(doc["hinges"]):
        if h["name"] != "H2":  # without H2 the crank still hangs on H3 and H6: another valid linkage
            paths.append(("hinges", i))
    return paths


_TYPE_SWAPS: list[tuple[tuple[Any, ...], list[Any]]] = [
    (("hinge_defaults",), [5, "x", [1.0]]),
    (("slider",), [3, "x", [1.0]]),
    (("phalanges",), ["x", 5]),
    (("bodies",), [5, {"a": 1}, "x"]),
    (("hinges",), [5, {"a": 1}, []]),
    (("contacts",), [[], 5, "x"]),
    (("points",), [[], 5]),
    (("checks",), [5, "x"]),
    (("checks", "lengths_mm"), [5, "x"]),
    (("sources",), [5, [1]]),
    (("material",), [5, "nylon"]),
    (("name",), [5, True, []]),
    (("hinges", 0, "bodies"), ["ground", ["ground"], ["ground", "ground"], ["ground", "nosuch"], [1, 2],
                               [{"a": 1}, {"b": 2}]]),
    (("hinges", 4, "name"), ["NOPOINT", 5]),
    (("contacts", 0, "role"), ["middle", 5, "distal"]),
    (("contacts", 0, "body"), ["nosuch", "coupler"]),
    (("bodies", 0, "points"), [["nosuch"], [1], "H1", []]),
    (("checks", "lengths_mm", "L1", "between"), [[{"a": 1}, {"b": 2}], ["H1"], ["H1", "nosuch"], "H1", [1, 2]]),
    (("phalanges", "proximal", "to"), ["H1", "nosuch", 5]),
    (("phalanges", "proximal", "body"), ["nosuch", 5]),
]

_UNKNOWN_KEYS: list[tuple[tuple[Any, ...], str]] = [
    ((), "palm_half_widht_mm"), (("slider",), "strok_mm"), (("hinges", 2), "lenght_mm"), (("material",), "E_gpa"),
    (("hinge_defaults",), "thickness"), (("phalanges",), "middle"), (("contacts", 1), "rol"), (("bodies", 0), "pts"),
]


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    _get(doc, path[:-1])[path[-1]] = value


def _delete(doc: Any, path: tuple[Any, ...]) -> None:
    del _get(doc, path[:-1])[path[-1]]


def _design_case(label: str, text: str | bytes, valid: bool = False) -> Case:
    data = text if isinstance(text, bytes) else text.encode("utf-8")
    return Case("design", label, files={"case.toml": data, "o.csv": b"previous output\n"},
                argv=["simulate", "--design", "{work}/case.toml", "--diameter-mm", "92", "--steps", "11",
                      "--out", "{work}/o.csv"], valid=valid, protect=("o.csv",))


def design_cases(draw: Callable[[Any], Any], st: Any) -> Case:
    """Draw one bad design file (``draw`` is hypothesis's ``data.draw``, ``st`` its strategies)."""
    import copy

    doc = copy.deepcopy(nylon_doc())
    kind = draw(st.sampled_from(["number", "missing", "type", "unknown", "contradiction", "bytes", "valid"]))
    if kind == "valid":
        # controls: the same design written differently must be accepted
        how = draw(st.sampled_from(["bom", "crlf", "rewritten", "reordered", "comments"]))
        text = nylon_text()
        if how == "bom":
            data = b"\xef\xbb\xbf" + text.encode("utf-8")
        elif how == "crlf":
            data = text.replace("\n", "\r\n").encode("utf-8")
        elif how == "rewritten":
            data = dump_toml(doc).encode("utf-8")
        elif how == "reordered":
            keys = list(doc)
            order = draw(st.permutations(keys))
            data = dump_toml({k: doc[k] for k in order}).encode("utf-8")
        else:
            data = "\n".join(f"{ln}  # note" if ln.startswith(("H", "length_mm")) else ln
                             for ln in text.splitlines()).encode("utf-8")
        return _design_case(f"valid {how}", data, valid=True)
    if kind == "number":
        path, pool = draw(st.sampled_from(_numeric_paths(doc)))
        value = draw(st.sampled_from(pool))
        _set(doc, path, value)
        return _design_case(f"number {'.'.join(map(str, path))} = {value!r}", dump_toml(doc))
    if kind == "missing":
        path = draw(st.sampled_from(_required_paths(doc)))
        _delete(doc, path)
        return _design_case(f"missing {'.'.join(map(str, path))}", dump_toml(doc))
    if kind == "type":
        path, pool = draw(st.sampled_from(_TYPE_SWAPS))
        value = draw(st.sampled_from(pool))
        _set(doc, path, value)
        return _design_case(f"type {'.'.join(map(str, path))} = {value!r}", dump_toml(doc))
    if kind == "unknown":
        path, key = draw(st.sampled_from(_UNKNOWN_KEYS))
        _get(doc, path)[key] = 1.0
        return _design_case(f"unknown key {'.'.join(map(str, (*path, key)))}", dump_toml(doc))
    if kind == "contradiction":
        which = draw(st.sampled_from(["palm", "axis", "contact", "body_twice", "hinge_twice", "leaf_and_k"]))
        if which == "palm":
            delta = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.1, 500.0))
            doc["palm_half_width_mm"] = doc["palm_half_width_mm"] + delta
            if doc["palm_half_width_mm"] <= 0:
                doc["palm_half_width_mm"] = 500.0
        elif which == "axis":
            key = draw(st.sampled_from(["proximal", "distal"]))
            doc["phalanges"][key]["to"] = doc["phalanges"][key]["from"]
        elif which == "contact":
            contact = doc["contacts"][draw(st.sampled_from([0, 1]))]
            contact["to"] = contact["from"]
        elif which == "body_twice":
            doc["bodies"].append(dict(doc["bodies"][draw(st.integers(0, len(doc["bodies"]) - 1))]))
        elif which == "hinge_twice":
            doc["hinges"].append(dict(doc["hinges"][draw(st.integers(0, len(doc["hinges"]) - 1))]))
        else:
            h = doc["hinges"][draw(st.integers(0, len(doc["hinges"]) - 1))]
            h["stiffness_nm_per_rad"] = draw(st.sampled_from([1.0, 0.5, 1e-4, 0.2]))
        return _design_case(f"contradiction {which}", dump_toml(doc))
    text = nylon_text().encode("utf-8")
    if draw(st.booleans()):
        bad = draw(st.sampled_from([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80"]))
        starts = [m.start() for m in re.finditer(rb"\n", text)]
        at = draw(st.sampled_from(starts)) + 1
        return _design_case(f"bytes {bad!r} at offset {at}", text[:at] + bad + text[at:])
    cut = draw(st.integers(0, text.index(b"[[contacts]]")))
    return _design_case(f"cut at byte {cut}", text[:cut])


# -- log mutations ------------------------------------------------------------------------------------


@dataclasses.dataclass
class LogBase:
    """A valid 2 s chirp log (1 kHz) and its bytes in every format."""

    log: Any
    csv: str
    mat: bytes
    npz: bytes


def make_log_base() -> LogBase:
    from sensgrip.experiments import run
    from sensgrip.experiments.protocols import Chirp
    from sensgrip.io.csv import format_csv
    from sensgrip.io.mat import encode_mat
    from sensgrip.io.npz import encode_npz

    log = run(Chirp(duration=2.0, rate_hz=1000.0), seed=1)
    return LogBase(log, format_csv(log), encode_mat(log), encode_npz(log))


def _log_case(label: str, name: str, data: bytes | str, valid: bool = False) -> Case:
    return Case("log", label, files={name: data if isinstance(data, bytes) else data.encode("utf-8")}, read=name,
                valid=valid)


_BAD_CELLS = ["nan", "inf", "-inf", "", "abc", "1_0", "1e400", "0x1p3", "\u0661", "1,5", "--1", "1e", "."]


def _underscore(cell: str) -> str:
    """Put ``_`` between two digits, where Python's ``float`` accepts it (``1_0`` is 10)."""
    for i in range(len(cell) - 1, 0, -1):
        if cell[i].isdigit() and cell[i - 1].isdigit():
            return cell[:i] + "_" + cell[i:]
    return cell + "_0" if cell[-1:].isdigit() else "1_0"


def _csv_rows(text: str) -> tuple[list[str], list[str]]:
    lines = text.split("\n")[:-1]
    k = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    return lines[: k + 1], lines[k + 1 :]


def log_cases(draw: Callable[[Any], Any], st: Any, base: LogBase) -> Case:
    """Draw one bad log file."""
    fmt = draw(st.sampled_from(["csv", "csv", "csv", "mat", "npz", "valid"]))
    names = list(base.log.channels)
    if fmt == "valid":
        # controls: what a user exports by hand must be read
        how = draw(st.sampled_from(["crlf", "bom", "semicolon", "tab", "blank_lines", "no_comments", "mat", "npz"]))
        head, rows = _csv_rows(base.csv)
        if how == "mat":
            return _log_case("valid mat", "x.mat", base.mat, valid=True)
        if how == "npz":
            return _log_case("valid npz", "x.npz", base.npz, valid=True)
        if how == "crlf":
            text = base.csv.replace("\n", "\r\n")
        elif how == "bom":
            text = "\ufeff" + base.csv
        elif how in ("semicolon", "tab"):
            sep = ";" if how == "semicolon" else "\t"
            text = "\n".join([head[-1].replace(",", sep)] + [r.replace(",", sep) for r in rows]) + "\n"
        elif how == "blank_lines":
            text = "\n".join(head + [r + ("\n" if k % 97 == 0 else "") for k, r in enumerate(rows)]) + "\n"
        else:
            text = "\n".join([head[-1]] + rows) + "\n"
        return _log_case(f"valid csv {how}", "x.csv", text, valid=True)
    if fmt == "csv":
        head, rows = _csv_rows(base.csv)
        columns = head[-1].split(",")
        kind = draw(st.sampled_from(["cut_rows", "cut_mid", "cell", "scale", "time", "header", "huge", "bytes"]))
        if kind == "cut_rows":
            k = draw(st.integers(1, len(rows) - 1))
            return _log_case(f"csv cut after {len(rows) - k} of {len(rows)} rows", "x.csv",
                             "\n".join(head + rows[:-k]) + "\n")
        if kind == "cut_mid":
            text = base.csv
            end = len(text) - 1
            cut = draw(st.integers(end - len(rows[-1]) * 3, end - 1))
            if text[cut - 1] == "\n":
                cut -= 2  # a cut just after a newline is a row-boundary cut: make it mid-row
            return _log_case(f"csv cut at char {cut} of {len(text)}", "x.csv", text[:cut])
        if kind == "cell":
            r = draw(st.integers(0, len(rows) - 1))
            c = draw(st.integers(0, len(columns) - 1))
            cell = draw(st.sampled_from(_BAD_CELLS))
            cells = rows[r].split(",")
            cells[c] = cell if cell != "1_0" else _underscore(cells[c])
            rows = [*rows[:r], ",".join(cells), *rows[r + 1 :]]
            return _log_case(f"csv cell row {r} {columns[c]} = {cells[c]!r}", "x.csv", "\n".join(head + rows) + "\n")
        if kind == "scale":
            name, factor = draw(st.sampled_from([("x_act_m", 1000.0), ("i_vcm_a", 1000.0), ("v_cmd_v", 1000.0),
                                                 ("t_s", 1000.0), ("t_s", 1e-3), ("i_cmd_a", 1e3)]))
            from sensgrip.io import Log
            from sensgrip.io.csv import format_csv

            log = base.log
            if name == "t_s":
                bad = Log(log.time * factor, log.channels, log.units, log.metadata)
            else:
                bad = Log(log.time, {**log.channels, name: log.channels[name] * factor}, log.units, log.metadata)
            return _log_case(f"csv {name} x {factor:g}", "x.csv", format_csv(bad))
        if kind == "time":
            r = draw(st.integers(1, len(rows) - 2))
            how = draw(st.sampled_from(["swap", "duplicate", "nan"]))
            cells = [row.split(",") for row in rows]
            if how == "swap":
                cells[r][0], cells[r + 1][0] = cells[r + 1][0], cells[r][0]
            elif how == "duplicate":
                cells[r][0] = cells[r - 1][0]
            else:
                cells[r][0] = "nan"
            return _log_case(f"csv time {how} at row {r}", "x.csv",
                             "\n".join(head + [",".join(c) for c in cells]) + "\n")
        if kind == "header":
            how = draw(st.sampled_from(["dup", "no_time_first", "unit", "mixed", "json", "version", "units", "rows"]))
            h = list(head)
            if how == "dup":
                cols = list(columns)
                cols[2] = cols[1]
                h[-1] = ",".join(cols)
            elif how == "no_time_first":
                cols = list(columns)
                cols[0], cols[1] = cols[1], cols[0]
                h[-1] = ",".join(cols)
            elif how == "unit":
                h[-1] = h[-1].replace("x_act_m", "x_act_mm")
            elif how == "mixed":
                h[-1] = h[-1].replace(",", ";", 1)
            elif how == "json":
                h[1] = "# metadata: {not json"
            elif how == "version":
                h[0] = "# sensgrip-log v2"
            elif how == "units":
                h[2] = h[2] + ",ghost_m=m"
            else:
                h[3] = "# rows: many"
            return _log_case(f"csv header {how}", "x.csv", "\n".join(h + rows) + "\n")
        if kind == "huge":
            name = draw(st.sampled_from([n for n in names if n.endswith("_n")] or ["true_f_act_n"]))
            value = draw(st.sampled_from([1e300, -1e300, 1e5, -3e4]))
            j = columns.index(name)
            r = draw(st.integers(0, len(rows) - 1))
            cells = rows[r].split(",")
            cells[j] = repr(value)
            rows = [*rows[:r], ",".join(cells), *rows[r + 1 :]]
            return _log_case(f"csv {name} = {value!r} at row {r}", "x.csv", "\n".join(head + rows) + "\n")
        data = base.csv.encode("utf-8")
        at = draw(st.integers(0, len(data) - 1))
        return _log_case(f"csv byte 0xff at {at}", "x.csv", data[:at] + b"\xff" + data[at:])
    if fmt == "mat":
        kind = draw(st.sampled_from(["complex", "string", "two_columns", "length", "nan", "cut"]))
        if kind == "cut":
            cut = draw(st.integers(0, len(base.mat) - 1))
            return _log_case(f"mat cut at byte {cut} of {len(base.mat)}", "x.mat", base.mat[:cut])
        import scipy.io

        log = base.log
        variables: dict[str, Any] = {"t_s": log.time, **{n: v for n, v in log.channels.items()}}
        name = draw(st.sampled_from(names))
        if kind == "complex":
            variables[name] = variables[name] + 1j
        elif kind == "string":
            variables[name] = "not numbers"
        elif kind == "two_columns":
            variables[name] = np.column_stack([variables[name], variables[name]])
        elif kind == "length":
            variables[name] = variables[name][:-draw(st.integers(1, 50))]
        else:
            v = variables[name].copy()
            v[draw(st.integers(0, v.size - 1))] = draw(st.sampled_from([NAN, INF, -INF]))
            variables[name] = v
        buffer = io.BytesIO()
        scipy.io.savemat(buffer, variables)
        return _log_case(f"mat {kind} {name}", "x.mat", buffer.getvalue())
    kind = draw(st.sampled_from(["cut", "two_d", "complex", "string", "header", "nan"]))
    if kind == "cut":
        cut = draw(st.integers(0, len(base.npz) - 1))
        return _log_case(f"npz cut at byte {cut} of {len(base.npz)}", "x.npz", base.npz[:cut])
    members = dict(np.load(io.BytesIO(base.npz), allow_pickle=False))
    name = draw(st.sampled_from(names))
    if kind == "two_d":
        members[name] = np.column_stack([members[name], members[name]])
    elif kind == "complex":
        members[name] = members[name] + 1j
    elif kind == "string":
        members[name] = np.array(["a"] * members[name].size)
    elif kind == "header":
        header = json.loads(str(members["__sensgrip__"]))
        header["channels"] = header["channels"][:-1]
        members["__sensgrip__"] = np.array(json.dumps(header))
    else:
        v = members[name].copy()
        v[draw(st.integers(0, v.size - 1))] = NAN
        members[name] = v
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for k, v in members.items():
            b = io.BytesIO()
            np.lib.format.write_array(b, v, allow_pickle=False)
            archive.writestr(f"{k}.npy", b.getvalue())
    return _log_case(f"npz {kind} {name}", "x.npz", buffer.getvalue())


# -- command-line mutations ---------------------------------------------------------------------------

_NUM_BAD = ["nan", "inf", "-inf", "-1", "abc", ""]
_OUT_BAD = ["", "{work}/nodir/a.csv", "/dev/full", "{work}"]
#: a log's extension chooses its format: any other is refused
_LOG_OUT_BAD = [*_OUT_BAD, "{work}/a.txt", "{work}/a"]
_PNG_BAD = ["{work}/nodir/p.png", "{work}/p.txt", "/dev/full", "{work}"]
_DESIGN_BAD = ["nosuch", "{work}/nodir/x.toml", "/dev/null", "{work}", "{work}/corrupt.toml"]
_LOGS_BAD = ["{work}/nodir/x.npz", "{work}/design.toml", "{work}", "{work}/corrupt.npz", "{work}/corrupt.csv",
             "{work}/stage.toml"]

#: sub-command -> (valid argv, {option: bad values}); outputs are {work}/out.* (protected)
COMMANDS: dict[str, tuple[list[str], dict[str, list[str]]]] = {
    "simulate": (["simulate", "--diameter-mm", "92", "--steps", "11", "--out", "{work}/out.csv"], {
        "--diameter-mm": [*_NUM_BAD, "0", "1e6", "1e-9"],
        "--steps": ["0", "1", "-3", "99999999999999999999", "1e3", "abc", "2.5"],
        "--x-max-mm": [*_NUM_BAD, "0", "1e6"],
        "--object-stiffness": [*_NUM_BAD, "0"],
        "--f-max-n": [*_NUM_BAD, "0"],
        "--center-offset-mm": ["nan", "inf", "1e6", "abc"],
        "--design": _DESIGN_BAD,
        "--out": _OUT_BAD,
        "--plot": _PNG_BAD,
        "--draw": _PNG_BAD,
    }),
    "twin grasp": (["twin", "grasp", "--rate-hz", "50", "--out", "{work}/out.npz", "--quiet"], {
        "--diameter-mm": [*_NUM_BAD, "0", "1e6"],
        "--periods": [*_NUM_BAD, "0", "1e6", "1e-300"],
        "--rate-hz": [*_NUM_BAD, "0", "1e7", "1e-300"],
        "--seed": ["-1", "abc", "1.5"],
        "--design": _DESIGN_BAD,
        "--current-sensor": ["nosuch"],
        "--out": _LOG_OUT_BAD,
        "--plot": _PNG_BAD,
    }),
    "twin calibration": (["twin", "calibration", "--rate-hz", "100", "--dwell-s", "1", "--out", "{work}/out.npz",
                          "--quiet"], {
        "--mass-g": ["-5", "nan", "inf", "1e6", "abc"],
        "--dwell-s": [*_NUM_BAD, "0", "1e9", "1e-300"],
        "--rate-hz": [*_NUM_BAD, "0", "1e9"],
    }),
    "twin chirp": (["twin", "chirp", "--duration-s", "2", "--rate-hz", "200", "--out", "{work}/out.npz", "--quiet"], {
        "--duration-s": [*_NUM_BAD, "0", "1e9", "1e-300"],
        "--bias-a": ["10", "nan", "inf", "-10"],
        "--amplitude-a": ["0", "-1", "nan", "10"],
        "--rate-hz": ["10", "0", "nan", "1e9", "-5"],
    }),
    "twin step": (["twin", "step", "--duration-s", "5", "--out", "{work}/out.npz", "--quiet"], {
        "--voltage-v": ["nan", "inf", "-inf", "abc"],
        "--duration-s": [*_NUM_BAD, "0", "1e9"],
        "--rate-hz": [*_NUM_BAD, "0", "1e9"],
    }),
    "twin repeatability": (["twin", "repeatability", "--rate-hz", "20", "--repetitions", "2", "--out",
                            "{work}/out.npz", "--quiet"], {
        "--repetitions": ["0", "-1", "100000", "abc"],
        "--diameter-mm": [*_NUM_BAD, "0", "1e6"],
    }),
    "frf": (["frf", "{work}/frf.npz"], {
        "--input": ["true_i_vcm_a", "nosuch_a", "t_s", "x_act_m"],  # v_cmd_v is valid: V = R I in current mode
        "--output": ["true_x_act_m", "nosuch_m", "i_vcm_a", "v_cmd_v", "i_cmd_a"],
        "LOG": [*_LOGS_BAD, "{work}/grasp92.npz", "{work}/cal.npz", "{work}/chirp.npz"],
    }),
    "calibrate": (["calibrate", "{work}/cal.npz", "--out", "{work}/out.toml"], {
        "--current-uncertainty": ["nan", "-1", "inf", "abc"],
        "--out": [*_OUT_BAD, "{work}/cal.npz"],  # the input log itself
        "LOG": [*_LOGS_BAD, "{work}/chirp.npz"],
    }),
    "analyze": (["analyze", "{work}/grasp92.npz", "--calibration", "{work}/stage.toml"], {
        "--interval-mm": [*_NUM_BAD, "0"],
        "--method": ["nosuch"],
        "--calibration": ["{work}/chirp.npz", "{work}/design.toml", "{work}/nodir/x.toml", "{work}/corrupt.toml"],
        # a relaxed-frame size model without --design: refused, it reads touches through the design's relaxation
        "--size-model": ["{work}/stage.toml", "{work}/design.toml", "{work}/corrupt.toml", "{work}/relaxed_size.toml"],
        # (an Experiment 1 log is no fault here: "no contact detected" is the explicit answer of issue 7)
        "LOG": _LOGS_BAD,
        "--stage": ["another-stage"],
        "--design": _DESIGN_BAD,
        "--plot": _PNG_BAD,
    }),
    "fit-size": (["fit-size", "{work}/grasp90.npz", "{work}/grasp92.npz", "{work}/grasp94.npz",
                  "--diameters-mm", "90,92,94", "--calibration", "{work}/stage.toml",
                  "--out", "{work}/out.toml"], {
        "--diameters-mm": ["abc", "92,93", "", "nan,92,94", "-1,92,94", "0,92,94", "inf,92,94", "90,92,94,96"],
        "--calibration": ["{work}/corrupt.toml", "{work}/design.toml"],
        "--frame": ["nosuch", ""],
        "--out": [*_OUT_BAD, "{work}/stage.toml", "{work}/grasp94.npz"],  # inputs
        "LOG": _LOGS_BAD,
    }),
    "design check": (["design", "check"], {
        "--design": [*_DESIGN_BAD, "{work}/frf.npz"],
        "--stage": ["nosuch", "{work}/nodir/x.toml", "{work}/design.toml", "/dev/null", "{work}/corrupt.toml"],
    }),
    "tolerance": (["tolerance", "--scheduler", "serial", "--samples", "2", "--diameters-mm", "94", "--out",
                   "{work}/out.parquet", "--quiet"], {
        "--samples": ["0", "-1", "abc", "99999999999"],
        "--sigma-mm": ["-1", "nan", "inf", "abc"],
        "--stiffness-cv": ["-1", "nan", "inf"],
        "--diameters-mm": ["abc", "", "0", "-92", "94,94", "nan", "1e6"],
        "--grid": ["x=1", "sigma-mm=", "sigma-mm=a", "stiffness-cv=-1", "sigma-mm=nan"],
        "--workers": ["0", "-1"],
        "--batch-size": ["0", "-1"],
        "--design": _DESIGN_BAD,
        "--out": _OUT_BAD,
        "--plot": _PNG_BAD,
    }),
    "crosscheck": (["crosscheck", "--steps", "21"], {
        "--steps": ["0", "1", "-5", "99999999999999"],
        "--diameter-mm": [*_NUM_BAD, "0", "1e6"],
        "--x-max-mm": [*_NUM_BAD, "0", "1e6"],
        "--design": _DESIGN_BAD,
    }),
    "grasp": (["grasp", "--twin", "--force-n", "2", "--calibration", "{work}/stage.toml"], {
        "--force-n": [*_NUM_BAD, "0", "1e6"],
        "--speed-mm-s": [*_NUM_BAD, "0", "1e6"],
        "--diameter-mm": [*_NUM_BAD, "0", "1e6"],
        "--disk-stiffness-n-per-m": [*_NUM_BAD, "0"],
        "--log": _LOG_OUT_BAD,
        "--calibration": ["{work}/corrupt.toml", "{work}/design.toml", "{work}/chirp.npz"],
        "--design": _DESIGN_BAD,
    }),
}

#: options whose valid value is needed by the command's valid run but where "missing" is not a
#: fault, so the bad value replaces the valid one
_POSITIONAL = {"LOG"}


def cli_case(draw: Callable[[Any], Any], st: Any) -> Case:
    """Draw one command line with one bad option value."""
    name = draw(st.sampled_from(sorted(COMMANDS)))
    argv, options = COMMANDS[name]
    option = draw(st.sampled_from(sorted(options)))
    value = draw(st.sampled_from(options[option]))
    argv = list(argv)
    if option in _POSITIONAL:
        argv[1] = value
    elif option in argv:
        argv[argv.index(option) + 1] = value
    else:
        argv += [option, value]
    outs = tuple(sorted({Path(a.replace("{work}/", "")).name for a in argv if a.startswith("{work}/out.")}))
    return Case("cli", f"{name} {option} {value!r}", argv=argv, protect=outs,
                files={o: b"previous output\n" for o in outs})


# -- shared inputs of the command-line cases ----------------------------------------------------------


#: the files prepare_work makes (kept between cases)
SHARED = frozenset({"chirp.npz", "cal.npz", "stage.toml", "design.toml", "grasp90.npz", "grasp92.npz",
                    "grasp94.npz", "frf.npz", "corrupt.toml", "corrupt.npz", "corrupt.csv", "relaxed_size.toml"})


def prepare_work(work: Path, base: LogBase) -> None:
    """Valid inputs the command templates read: a chirp log, a calibration log and file, a design."""
    from sensgrip.cli.main import main
    from sensgrip.io import write_log

    write_log(base.log, work / "chirp.npz")
    # files that are not what their extension says: a non-UTF-8 TOML, random bytes as a log
    (work / "corrupt.toml").write_bytes(b"kind = \"sensgrip\xff\"\nversion = 1\n")
    rng = np.random.default_rng(5)
    (work / "corrupt.npz").write_bytes(b"PK\x03\x04" + rng.bytes(3000))
    (work / "corrupt.csv").write_bytes(b"t_s,x_act_m\n0.0,\xff\xfe\n")
    (work / "design.toml").write_text(nylon_text(), encoding="utf-8")
    from sensgrip.estimation.size import fit_size_model, write_size_model

    x1 = np.array([1.0, 1.5, 2.0, 2.5, 3.0]) * 1e-3  # a valid size line in the relaxed frame (SI)
    relaxed = fit_size_model(x1, 0.0955 - 2.0 * x1 + np.array([1, -1, 0, 1, -1]) * 1e-6, frame="relaxed")
    write_size_model(work / "relaxed_size.toml", relaxed)
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["twin", "calibration", "--rate-hz", "100", "--dwell-s", "1", "--seed", "2", "--out",
                     str(work / "cal.npz"), "--quiet"]) == 0
        assert main(["calibrate", str(work / "cal.npz"), "--out", str(work / "stage.toml")]) == 0
        for d in (90, 92, 94):
            assert main(["twin", "grasp", "--diameter-mm", str(d), "--rate-hz", "500", "--periods", "1.5",
                         "--seed", "3", "--out", str(work / f"grasp{d}.npz"), "--quiet"]) == 0
        assert main(["twin", "chirp", "--duration-s", "20", "--rate-hz", "500", "--out", str(work / "frf.npz"),
                     "--quiet"]) == 0


def check_templates(work: Path, timeout: float) -> list[str]:
    """Run every command template unchanged: each must succeed, or its bad variants prove nothing."""
    problems = []
    for name, (argv, _) in sorted(COMMANDS.items()):
        case = Case("template", name, argv=list(argv), valid=True)
        kind, detail = run_case(case, work, timeout)
        if kind != OK_VALID:
            problems.append(f"template {name!r} is not a valid run ({kind}: {detail})")
    return problems


# -- the committed corpus -----------------------------------------------------------------------------


def corpus_cases(base: LogBase | None = None) -> list[Case]:
    """The issue's reproductions plus one representative of each family, as :class:`Case` objects.

    Files come from ``tests/robustness/corpus``; ``cli.txt`` holds one command line per line
    (``{work}`` is the work folder, the shared inputs of :func:`prepare_work` are there).
    """
    cases: list[Case] = []
    for path in sorted(CORPUS.iterdir()):
        data = path.read_bytes()
        if path.name.startswith("design_"):
            case = _design_case(path.stem, data, valid=path.stem.endswith("_valid"))
            case.family = "corpus design"
            cases.append(case)
        elif path.name.startswith("log_"):
            case = _log_case(path.stem, f"corpus{path.suffix}", data, valid=path.stem.endswith("_valid"))
            case.family = "corpus log"
            cases.append(case)
    for line in (CORPUS / "cli.txt").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            argv = shlex.split(line)
            outs = tuple(sorted({Path(a).name for a in argv if a.startswith("{work}/out.")}))
            cases.append(Case("corpus cli", line, argv=argv, protect=outs, files={o: b"previous output\n" for o in outs}))
    return cases


def write_corpus() -> None:
    """Regenerate the corpus files from the nylon preset and a 2 s twin chirp (seed 1)."""
    import copy

    from sensgrip.io import Log
    from sensgrip.io.csv import format_csv
    from sensgrip.io.mat import encode_mat
    from sensgrip.io.npz import encode_npz

    full = make_log_base().log
    # a small log keeps the committed files small: 300 samples of the measured channels and one
    # ground-truth force
    keep = ("i_cmd_a", "v_cmd_v", "i_vcm_a", "x_act_m", "true_f_act_n")
    small = Log(full.time[:300], {n: full.channels[n][:300] for n in keep}, {n: full.units[n] for n in keep},
                {"protocol": full.metadata["protocol"], "seed": full.metadata["seed"]})
    base = LogBase(small, format_csv(small), encode_mat(small), encode_npz(small))
    CORPUS.mkdir(parents=True, exist_ok=True)
    text = nylon_text()
    doc = nylon_doc()

    def design(name: str, edit: Callable[[dict[str, Any]], None]) -> None:
        d = copy.deepcopy(doc)
        edit(d)
        (CORPUS / f"design_{name}.toml").write_text(dump_toml(d) + "\n", encoding="utf-8")

    (CORPUS / "design_non_utf8.toml").write_bytes(text.encode().replace(b"Nylon PA12", b"Nylon\xff PA12"))
    (CORPUS / "design_bom_valid.toml").write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    design("contacts_empty", lambda d: d.update(contacts=[]))
    design("hinge_defaults_scalar", lambda d: d.update(hinge_defaults=5))
    design("between_is_table", lambda d: d["checks"]["lengths_mm"]["L1"].update(between=[{"a": 1}, {"b": 2}]))
    design("zero_length_axis", lambda d: d["phalanges"]["proximal"].update(to="H1"))
    design("missing_h5", lambda d: d.update(hinges=[h for h in d["hinges"] if h["name"] != "H5"]))
    design("palm_500", lambda d: d.update(palm_half_width_mm=500.0))
    design("negative_published", lambda d: d["hinges"][0].update(published_stiffness_nm_per_rad=-0.0406))
    design("leaf_angle_10", lambda d: d["hinge_defaults"].update(leaf_angle_rad=10.0))
    design("no_loop", lambda d: (d.update(hinges=[h for h in d["hinges"] if h["name"] != "H6"]),
                                 d["bodies"][3].update(points=["H2", "H3"])))
    design("nan_stroke", lambda d: d["slider"].update(stroke_mm=NAN))
    head, rows = _csv_rows(base.csv)
    (CORPUS / "log_cut_at_row.csv").write_text("\n".join(head + rows[:-100]) + "\n", encoding="utf-8")
    cells = rows[10].split(",")
    cells[0] = _underscore(cells[0])
    (CORPUS / "log_underscore.csv").write_text("\n".join(head + rows[:10] + [",".join(cells)] + rows[11:]) + "\n",
                                                encoding="utf-8")
    j = head[-1].split(",").index("true_f_act_n")
    cells = rows[5].split(",")
    cells[j] = "1e+300"
    (CORPUS / "log_force_1e300.csv").write_text("\n".join(head + rows[:5] + [",".join(cells)] + rows[6:]) + "\n",
                                                 encoding="utf-8")
    log = base.log
    (CORPUS / "log_millimetres.csv").write_text(
        format_csv(Log(log.time, {**log.channels, "x_act_m": log.channels["x_act_m"] * 1000}, log.units, log.metadata)),
        encoding="utf-8")
    import scipy.io

    for kind, value in (("complex", log.channels["i_vcm_a"] + 1j), ("string", "not numbers"),
                        ("two_columns", np.column_stack([log.channels["i_vcm_a"]] * 2))):
        buffer = io.BytesIO()
        scipy.io.savemat(buffer, {"t_s": log.time, "x_act_m": log.channels["x_act_m"], "i_vcm_a": value})
        data = bytearray(buffer.getvalue())
        data[:116] = b"MATLAB 5.0 MAT-file, sensgrip bad-input corpus".ljust(116)  # scipy stamps the time
        (CORPUS / f"log_mat_{kind}.mat").write_bytes(bytes(data))
    (CORPUS / "log_npz_cut.npz").write_bytes(base.npz[: len(base.npz) // 2])
    (CORPUS / "log_chirp_valid.csv").write_text(base.csv, encoding="utf-8")
    (CORPUS / "cli.txt").write_text(CLI_CORPUS, encoding="utf-8")
    print(f"wrote {CORPUS}")


#: the command lines of the corpus: the issue's reproductions ({work}: the work folder)
CLI_CORPUS = """\
# sensgrip command lines that must end in one clean error (exit 2); {work} is the work folder
simulate --diameter-mm 92 --out {work}/nodir/a.csv
simulate --diameter-mm 92 --out ''
simulate --diameter-mm 92 --out /dev/full
simulate --diameter-mm 92 --steps 99999999999999999999 --out {work}/out.csv
simulate --diameter-mm 92 --steps 10000000 --out {work}/out.csv
simulate --diameter-mm 92 --steps 11 --out {work}/out.csv --plot {work}/nodir/p.png
twin grasp --periods 1e6 --out {work}/out.npz
twin grasp --rate-hz 1e7 --out {work}/out.npz
twin step --duration-s 1e9 --out {work}/out.npz
twin repeatability --out {work}/out.csv --plot {work}/nodir/p.png
twin grasp --out {work}/out.csv --plot {work}/out.txt
frf {work}/chirp.npz --input true_i_vcm_a
calibrate {work}/chirp.npz --out {work}/out.toml
analyze {work}/chirp.npz --calibration {work}/design.toml
analyze {work}/chirp.npz --calibration {work}/stage.toml --size-model {work}/corrupt.toml
report {work}
report {work}/nodir
"""


# -- signals and limits, in a subprocess --------------------------------------------------------------

_CLI = "import sys; from sensgrip.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _limit_file_size() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_FSIZE, (200 * 1024, 200 * 1024))  # `ulimit -f 200` (1 KiB blocks)


def process_faults(n: int, seed: int, folder: Path) -> list[tuple[str, str, str]]:
    """Kill or limit ``n`` real runs of ``sensgrip twin repeatability --out r.EXT`` over an old file.

    Faults cycle through SIGTERM, SIGINT and SIGKILL at a random moment (0.3-4 s) and a 200 KiB
    file-size limit (``ulimit -f 200``), over CSV, MAT and NPZ.  A case is clean when the old file
    is unchanged (SIGTERM, SIGINT: exit 143 / 130 and no temporary file left; the limit: exit 2
    with one error line), or when the run finished first and the new file reads back whole; any
    other state of the destination is silently wrong.  Returns (kind, label, detail) per case.
    """
    import subprocess

    from sensgrip.io import read_log

    rng = np.random.default_rng(seed)
    old = b"the previous log\n"
    results = []
    faults = ["SIGTERM", "SIGINT", "SIGKILL", "ulimit -f 200"]
    for k in range(n):
        fault, ext = faults[k % len(faults)], (".csv", ".mat", ".npz")[(k // len(faults)) % 3]
        work = Path(tempfile.mkdtemp(dir=folder))
        target = work / f"r{ext}"
        target.write_bytes(old)
        argv = [sys.executable, "-c", _CLI, "twin", "repeatability", "--repetitions", "2", "--out", str(target),
                "--quiet"]
        delay = float(rng.uniform(0.3, 4.0))
        label = f"{fault} {'' if fault.startswith('ulimit') else f'after {delay:.2f} s '}during twin repeatability --out r{ext}"
        if fault.startswith("ulimit"):
            proc = subprocess.run(argv, capture_output=True, text=True, preexec_fn=_limit_file_size, timeout=300)
            code, err = proc.returncode, proc.stderr
        else:
            popen = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            time.sleep(delay)
            popen.send_signal(getattr(signal, fault))
            _, err = popen.communicate(timeout=300)
            code = popen.returncode
        data = target.read_bytes() if target.exists() else None
        stale = sorted(p.name for p in work.iterdir() if p.name != target.name)
        whole, why = False, ""
        if data is not None and data != old:
            try:
                whole = read_log(target).n_samples > 0
            except Exception as exc:  # noqa: BLE001 - a broken new file is the fault counted
                why = f"{type(exc).__name__}: {str(exc)[:200]}"
        if data != old:
            # the run wrote its file (the signal came after the rename): whole, or a fault
            kind = CLEAN if whole and not stale else SILENT
            detail = (f"exit {code}; the write completed before the fault, the new file reads back whole"
                      if kind == CLEAN else f"exit {code}; the old file was replaced by "
                      f"{0 if data is None else len(data)} bytes that do not read ({why}); left {stale}")
        elif stale and fault != "SIGKILL":  # SIGKILL cannot be caught: a hidden temporary may stay
            kind, detail = SILENT, f"exit {code}; temporary file(s) left: {stale}"
        elif fault.startswith("ulimit") and not (code == 2 and _error_line_ok(err) and "File too large" in err):
            kind, detail = TRACEBACK, f"exit {code}: {err.strip()[-300:]}"
        else:
            kind, detail = CLEAN, f"exit {code}, old file intact" + (f", {stale} left by SIGKILL" if stale else "")
        results.append((kind, label, detail))
    return results


# -- main ---------------------------------------------------------------------------------------------


def generated(n: int, seed: int, base: LogBase, work: Path, timeout: float,
              on_result: Callable[[Case, str, str], None]) -> None:
    """Run ``n`` hypothesis-generated cases (designs 40 %, logs 30 %, command lines 30 %)."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hseed
    from hypothesis import strategies as st

    @hseed(seed)
    @settings(max_examples=n, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def explore(data: Any) -> None:
        family = data.draw(st.sampled_from(["design"] * 4 + ["log"] * 3 + ["cli"] * 3))
        if family == "design":
            case = design_cases(data.draw, st)
        elif family == "log":
            case = log_cases(data.draw, st, base)
        else:
            case = cli_case(data.draw, st)
        kind, detail = run_case(case, work, timeout)
        on_result(case, kind, detail)

    explore()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=2000, help="generated cases (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds before a case counts as a hang")
    parser.add_argument("--keep", type=Path, default=Path("bad_input_faults"), help="folder for faulty cases")
    parser.add_argument("--no-corpus", action="store_true", help="skip the committed corpus")
    parser.add_argument("--process-faults", type=int, default=12,
                        help="real runs killed (SIGTERM, SIGINT, SIGKILL) or size-limited in a subprocess (default 12)")
    parser.add_argument("--write-corpus", action="store_true", help="regenerate tests/robustness/corpus and exit")
    args = parser.parse_args(argv)
    if args.write_corpus:
        write_corpus()
        return 0
    t0 = time.perf_counter()
    base = make_log_base()
    counts: Counter[str] = Counter()
    by_family: dict[str, Counter[str]] = {}
    faults: list[tuple[Case, str, str, str]] = []
    longest: list[Any] = [0, ""]
    with tempfile.TemporaryDirectory(prefix="sensgrip-bad-input-") as tmp:
        shared = Path(tmp) / "shared"
        shared.mkdir()
        prepare_work(shared, base)
        problems = check_templates(shared, args.timeout)
        for p in list(shared.iterdir()):
            if p.name not in SHARED:
                p.unlink()
        if problems:
            print("\n".join(problems))
            return 1

        def fresh() -> Path:
            work = Path(tempfile.mkdtemp(dir=tmp))
            for p in shared.iterdir():
                (work / p.name).write_bytes(p.read_bytes())
            return work

        def record(case: Case, kind: str, detail: str, work: Path) -> None:
            if kind == CLEAN and len(detail) > longest[0]:
                longest[:] = [len(detail), detail]
            counts[kind] += 1
            by_family.setdefault(case.family, Counter())[kind] += 1
            if kind in FAULTS:
                faults.append((case, kind, detail, case.command(work)))

        if not args.no_corpus:
            for case in corpus_cases(base):
                work = fresh()
                record(case, *run_case(case, work, args.timeout), work)
        work = fresh()

        def on_result(case: Case, kind: str, detail: str) -> None:
            record(case, kind, detail, work)
            for p in work.iterdir():  # keep the shared inputs, drop what the case wrote
                if p.name not in SHARED and p.is_file():
                    p.unlink()

        generated(args.cases, args.seed, base, work, args.timeout, on_result)
        for kind, label, detail in process_faults(args.process_faults, args.seed, Path(tmp)):
            case = Case("process", label)
            counts[kind] += 1
            by_family.setdefault(case.family, Counter())[kind] += 1
            if kind in FAULTS:
                faults.append((case, kind, detail, label))
        if faults:
            args.keep.mkdir(parents=True, exist_ok=True)
            lines = []
            for k, (case, kind, detail, _) in enumerate(faults):
                folder = (args.keep / f"{k:03d}").resolve()
                folder.mkdir(exist_ok=True)
                for p in shared.iterdir():
                    (folder / p.name).write_bytes(p.read_bytes())
                for name, data in case.files.items():
                    (folder / name).parent.mkdir(parents=True, exist_ok=True)
                    (folder / name).write_bytes(data)
                command = case.command(folder) if case.family != "process" else case.label
                faults[k] = (case, kind, detail, command)
                lines.append(f"[{k:03d}] {kind}: {case.family}: {case.label}\n    {detail}\n    {command}")
            (args.keep / "faults.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    total = sum(counts.values())
    print(f"bad input, counted (issue 8 section 5): {total} cases in {time.perf_counter() - t0:.0f} s "
          f"(corpus {'skipped' if args.no_corpus else 'included'}, {args.cases} generated, "
          f"{args.process_faults} killed or size-limited runs, seed {args.seed})")
    for kind in (CLEAN, TRACEBACK, HANG, SILENT, WARNED, OK_VALID, REFUSED_VALID):
        print(f"  {kind:16s} {counts[kind]:6d}")
    print(f"  longest error line: {longest[0]} characters: {longest[1][:160]}...")
    print("by family:")
    for family, c in sorted(by_family.items()):
        print(f"  {family:14s} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    for case, kind, detail, command in faults[:20]:
        print(f"FAULT {kind}: {case.family}: {case.label}\n    {detail}\n    {command}")
    if faults:
        print(f"{len(faults)} faulty cases written to {args.keep}/ (faults.txt lists them)")
    print(f"reproduce: python benchmarks/bad_input.py --cases {args.cases} --seed {args.seed}")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
