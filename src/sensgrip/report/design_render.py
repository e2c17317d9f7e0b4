"""Rendering of the static design check: aligned text tables and a JSON-ready dict.

Reads a computed :class:`~sensgrip.report.design_results.DesignCheck` and formats it; nothing
here computes a figure (the numbers come from :mod:`sensgrip.report.design_check`).
``sensgrip design check`` prints these.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

from sensgrip.report.design_results import DesignCheck, GuideCheck, HingeCheck, Table9Row, WireCheck
from sensgrip.units import DEG, GPA, MM, MPA, N_PER_MM

__all__ = ["check_to_dict", "format_check"]


# ------------------------------------------------------------------------------------ JSON

def _num(value: float | None) -> float | None:
    """JSON-safe number: None and non-finite values become null."""
    return None if value is None or not math.isfinite(value) else float(value)


def _hinge_dict(h: HingeCheck) -> dict[str, Any]:
    return {
        "name": h.name,
        "length_m": _num(h.length),
        "height_m": _num(h.height),
        "thickness_m": _num(h.thickness),
        "stiffness_nm_per_rad": _num(h.stiffness),
        "published_stiffness_nm_per_rad": _num(h.published_stiffness),
        "stiffness_error": _num(h.stiffness_error),
        "rotation_rad": _num(h.rotation),
        "stress_pa": _num(h.stress),
        "yield_pa": _num(h.yield_strength),
        "utilisation": _num(h.utilisation),
        "rotation_limit_rad": _num(h.rotation_limit),
        "ok": h.ok,
        "source": h.source,
    }


def _table9_dict(row: Table9Row) -> dict[str, Any]:
    col = row.published
    return {
        "column": col.label,
        "material": row.material.name,
        "source": col.source,
        "height_m": col.height,
        "length_m": col.length,
        "thickness_m": col.thickness,
        "rotation_rad": col.rotation,
        "published_stiffness_nm_per_rad": col.stiffness,
        "stiffness_nm_per_rad": row.hinge.stiffness,
        "stiffness_error": row.hinge.stiffness_error,
        "published_stress_pa": col.stress,
        "stress_pa": row.hinge.stress,
        "stress_error": row.stress_error,
        "quoted_yield_pa": col.quoted_yield_strength,
        "yield_pa": row.material.yield_strength,
        "utilisation": row.hinge.utilisation,
        "rotation_limit_rad": _num(row.hinge.rotation_limit),
        "ok": row.hinge.ok,
    }


def _wire_dict(w: WireCheck) -> dict[str, Any]:
    return {
        "diameter_m": w.diameter,
        "length_m": w.length,
        "youngs_modulus_pa": w.youngs_modulus,
        "axial_stiffness_n_per_m": w.axial_stiffness,
        "published_axial_stiffness_as_printed_n_per_m": _num(w.published_axial_stiffness),
        "buckling_load_n": w.buckling_load,
        "published_buckling_load_n": _num(w.published_buckling_load),
        "required_buckling_load_n": w.required_buckling_load,
        "buckling_ok": w.buckling_ok,
        "lateral_offset_m": w.lateral_offset,
        "stress_pa": w.bending_stress,
        "published_stress_pa": _num(w.published_bending_stress),
        "guide_shortening_m": w.guide_shortening,
        "stress_at_guide_shortening_pa": w.stress_at_guide_shortening,
        "yield_pa": w.yield_strength,
        "published_yield_pa": _num(w.published_yield_strength),
        "utilisation": w.utilisation,
        "ok": w.stress_ok,
    }


def _guide_dict(g: GuideCheck) -> dict[str, Any]:
    return {
        "n_leaves": g.n_leaves,
        "length_m": g.length,
        "width_m": g.width,
        "thickness_m": g.thickness,
        "youngs_modulus_pa": g.youngs_modulus,
        "second_moment_m4": g.second_moment,
        "stiffness_n_per_m": g.stiffness,
        "measured_stiffness_n_per_m": g.measured_stiffness,
        "stiffness_error": g.stiffness_error,
        "stroke_m": g.stroke,
        "shortening_m": g.shortening,
        "max_shortening_m": g.max_shortening,
        "min_length_m": g.min_length,
        "shortening_ok": g.shortening_ok,
        "leaf_stress_pa": g.leaf_stress,
        "yield_pa": g.yield_strength,
        "leaf_utilisation": g.leaf_utilisation,
        "leaf_ok": g.leaf_ok,
        "length_source": g.length_source,
        "width_source": g.width_source,
    }


def check_to_dict(result: DesignCheck) -> dict[str, Any]:
    """The check as a JSON-ready dict; SI values, every key names its unit."""
    return {
        "design": result.design,
        "description": result.description,
        "material": {"name": result.material.name, "youngs_modulus_pa": result.material.youngs_modulus,
                     "yield_pa": result.material.yield_strength, "source": result.material.source},
        "stage": result.stage,
        "rotation_rad": result.rotation,
        "hinges": [_hinge_dict(h) for h in result.hinges],
        "failed_hinges": list(result.failed_hinges),
        "table9": [_table9_dict(r) for r in result.table9],
        "wire": _wire_dict(result.wire),
        "guide": _guide_dict(result.guide),
        "notes": [str(n) for n in result.notes],
    }


# ------------------------------------------------------------------------------------ text

def _table(headers: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> list[str]:
    """Align columns; the first ``left`` columns left-aligned, the rest right-aligned."""
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i < left else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return [line(headers), line(["-" * w for w in widths]), *(line(r) for r in rows)]


def _opt(value: float | None, fmt: str, scale: float = 1.0) -> str:
    return "-" if value is None else format(value / scale, fmt)


def _with_unit(value: float | None, fmt: str, unit: str, scale: float = 1.0) -> str:
    return "-" if value is None else f"{value / scale:{fmt}} {unit}"


def _verdict(ok: bool | None) -> str:
    return {True: "OK", False: "FAIL", None: "n/a"}[ok]


def _hinge_lines(result: DesignCheck) -> list[str]:
    rows = [[h.name, _opt(h.length, ".1f", MM), _opt(h.height, ".1f", MM), _opt(h.thickness, ".2f", MM),
             f"{h.stiffness:.5f}", _opt(h.published_stiffness, "g"), _opt(h.stiffness_error, "+.2f", 0.01),
             _opt(h.stress, ".2f", MPA), f"{h.yield_strength / MPA:.0f}", _opt(h.rotation_limit, ".1f", DEG),
             _verdict(h.ok)] for h in result.hinges]
    headers = ["hinge", "L mm", "h mm", "t mm", "K N m/rad", "K Table 3", "error %",
               f"stress {result.rotation / DEG:.0f}deg MPa", "yield MPa", "limit deg", "check"]
    return [f"Hinges: stiffness eq 14, bending stress eq 15 at +/-{result.rotation / DEG:.0f} deg (6.4.1)",
            *_table(headers, rows),
            "  K Table 3: published stiffness of the design file (Table 3; steel H1: Table 9);"
            " limit: rotation at which the stress reaches the yield strength"]


def _table9_lines(rows: Sequence[Table9Row]) -> list[str]:
    first = rows[0].published
    body = [[r.published.label, f"{r.published.thickness / MM:.2f}", f"{r.published.stiffness:g}",
             f"{r.hinge.stiffness:.5f}", f"{r.published.stress / MPA:g}", f"{r.hinge.stress / MPA:.2f}",
             f"{r.published.quoted_yield_strength / MPA:g}", f"{r.material.yield_strength / MPA:g}",
             _verdict(r.hinge.ok)] for r in rows]
    headers = ["column", "t mm", "K Table 9", "K eq 14", "stress Table 9 MPa", "stress eq 15 MPa",
               "yield quoted MPa", "yield used MPa", "check"]
    return [f"Table 9 reproduction (one hinge: h {first.height / MM:g} mm, L {first.length / MM:g} mm, "
            f"psi = {first.rotation / DEG:.0f} deg)", *_table(headers, body)]


def _wire_lines(w: WireCheck) -> list[str]:
    body = [
        ["axial stiffness C_x (eq 8)", f"{w.axial_stiffness / N_PER_MM:.1f} N/mm",
         _with_unit(w.published_axial_stiffness, "g", '"N/m"'), ""],
        ["buckling load F_b (eq 9)", f"{w.buckling_load:.2f} N", _with_unit(w.published_buckling_load, "g", "N"),
         f"{_verdict(w.buckling_ok)} (>= {w.required_buckling_load:g} N)"],
        [f"bending stress at {w.lateral_offset / MM:g} mm offset", f"{w.bending_stress / MPA:.2f} MPa",
         _with_unit(w.published_bending_stress, "g", "MPa", MPA),
         f"{_verdict(w.bending_stress <= w.yield_strength)} (yield {w.yield_strength / MPA:g} MPa)"],
        [f"bending stress at guide shortening {w.guide_shortening / MM:.4g} mm",
         f"{w.stress_at_guide_shortening / MPA:.2f} MPa", "-",
         _verdict(w.stress_at_guide_shortening <= w.yield_strength)],
        ["yield strength", f"{w.yield_strength / MPA:g} MPa",
         _with_unit(w.published_yield_strength, "g", "MPa", MPA), ""],
    ]
    return [f"Wire flexure (5.5.3, Table 7): d {w.diameter / MM:g} mm, l {w.length / MM:g} mm, "
            f"E {w.youngs_modulus / GPA:g} GPa",
            *_table(["quantity", "computed", "published", "check"], body, left=1)]


def _guide_lines(g: GuideCheck) -> list[str]:
    body = [
        ["second moment I per leaf (eq 3)", f"{g.second_moment / MM**4:.5g} mm^4", "", ""],
        ["stiffness C_x (eqs 2-3)", f"{g.stiffness / N_PER_MM:.4f} N/mm",
         f"measured {g.measured_stiffness / N_PER_MM:g} N/mm (5.5.5)", f"{g.stiffness_error * 100:+.2f} %"],
        [f"shortening at {g.stroke / MM:g} mm (eq 1)", f"{g.shortening / MM:.4f} mm",
         f"allowance {g.max_shortening / MM:g} mm", _verdict(g.shortening_ok)],
        ["minimum leaf length (eq 1)", f"{g.min_length / MM:.2f} mm", f"chosen {g.length / MM:g} mm",
         _verdict(g.length >= g.min_length)],
        [f"leaf stress at {g.stroke / MM:g} mm", f"{g.leaf_stress / MPA:.2f} MPa",
         f"yield {g.yield_strength / MPA:g} MPa",
         f"{_verdict(g.leaf_ok)} ({g.leaf_utilisation:.0%})"],
    ]
    return [f"Parallel guide (5.5.1 eqs 1-3, 5.5.5): {g.n_leaves} leaves, l {g.length / MM:g} mm, "
            f"b {g.width / MM:g} mm, t {g.thickness / MM:g} mm, E {g.youngs_modulus / GPA:g} GPa",
            f"  leaf length: {g.length_source or '-'}",
            f"  leaf width:  {g.width_source or '-'}",
            *_table(["quantity", "value", "reference", "check"], body, left=1)]


def _hinge_verdict(result: DesignCheck) -> str:
    """The hinges' line of verdict: failed ones, else how many were checked (a hinge given by a
    direct stiffness has no leaf geometry, so no stress to check: "all hinges OK" over rows of
    n/a had read as a pass; user walkthrough)."""
    failed = result.failed_hinges
    if failed:
        return "FAIL: " + ", ".join(failed) + " exceed the yield strength"
    unchecked = [h.name for h in result.hinges if h.ok is None]
    if not unchecked:
        return "all hinges OK"
    if len(unchecked) == len(result.hinges):
        return ("stress not checked: every hinge is given by a direct stiffness (no leaf geometry); give a "
                "hinge its length_mm, height_mm and thickness_mm (and no stiffness_nm_per_rad) to check it")
    checked = len(result.hinges) - len(unchecked)
    return (f"{checked} hinge(s) OK; not checked (a direct stiffness, no leaf geometry): "
            + ", ".join(unchecked))


def format_check(result: DesignCheck) -> str:
    """The check as aligned text tables followed by the notes."""
    m = result.material
    failed = result.failed_hinges
    lines = [
        f"Design check: design {result.design!r} ({m.name}, E {m.youngs_modulus / GPA:.4g} GPa, "
        f"yield {m.yield_strength / MPA:g} MPa), stage {result.stage!r}",
        "",
        *_hinge_lines(result),
        f"  => {_hinge_verdict(result)}",
        "",
        *_table9_lines(result.table9),
        "",
        *_wire_lines(result.wire),
        "",
        *_guide_lines(result.guide),
        "",
        f"Notes ({len(result.notes)}):",
        *(f"  {i}. {n}" for i, n in enumerate(result.notes, 1)),
    ]
    return "\n".join(lines)
