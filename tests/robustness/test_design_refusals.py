"""Design files issue 8 section 5 found accepted, or answered with a traceback: each now gets a
one-line DesignError naming the file, the key and the value (and a BOM is accepted)."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import DesignError

NYLON = (resources.files("sensgrip.design") / "data" / "nylon.toml").read_text(encoding="utf-8")


def _top(extra: str, text: str = NYLON) -> str:
    """Put a top-level key before the first table (TOML scoping)."""
    return text.replace('name = "nylon"\n', f'name = "nylon"\n{extra}\n', 1)


def _drop_hinge(name: str) -> str:
    return re.sub(rf'\[\[hinges\]\]\nname = "{name}".*?(?=\[\[hinges\]\]|\[slider\])', "", NYLON, flags=re.S)


CASES = {
    "non_utf8": (NYLON.encode().replace(b"Nylon PA12", b"Nylon\xff PA12"),
                 r"not UTF-8 text: byte 0xff at line \d+"),
    "contacts_empty": (_top("contacts = []", re.sub(r"\[\[contacts\]\].*?(?=# Phalanx axes)", "", NYLON, flags=re.S)),
                       r"contacts is empty; a gripper needs at least one contact surface"),
    "hinge_defaults_scalar": (_top("hinge_defaults = 5", re.sub(r"\[hinge_defaults\]\n.*?\n\n", "", NYLON, flags=re.S)),
                              r"hinge_defaults: expected a table, got int"),
    "between_is_table": (NYLON.replace("[checks.lengths_mm]", "[checks.lengths_mm]\nx = { between = [{a = 1}, {b = 2}], value = 3 }"),
                         r"checks.lengths_mm.x.between: expected two known point names"),
    "zero_length_axis": (NYLON.replace('proximal = { body = "proximal", from = "H1", to = "H5" }',
                                       'proximal = { body = "proximal", from = "H1", to = "H1" }'),
                         r"phalanges.proximal: phalanx axis on body 'proximal': start and end coincide"),
    "missing_h5": (_drop_hinge("H5"), r"point 'H5' is carried by bodies \['proximal', 'distal'\] but no hinge is named 'H5'"),
    "missing_h1": (_drop_hinge("H1"), r"the proximal phalanx \(body 'proximal'\) has no hinge to ground"),
    "no_loop": (_drop_hinge("H6").replace('points = ["H2", "H3", "H6"]', 'points = ["H2", "H3"]'),
                r"no chain of hinges leads from the slider to the ground"),
    "palm_contradicts_h1": (NYLON.replace("palm_half_width_mm = 32.0", "palm_half_width_mm = 500"),
                            r"palm_half_width = 500 mm contradicts the palm hinge 'H1' at 32 mm"),
    "negative_published": (NYLON.replace("published_stiffness_nm_per_rad = 0.0406", "published_stiffness_nm_per_rad = -0.0406"),
                           r"hinges\[0\]: hinge 'H1': published_stiffness must be a positive finite number"),
    "leaf_angle_10_rad": (NYLON.replace("leaf_angle_rad = 1.0471975511965976", "leaf_angle_rad = 10"),
                          r"leaf_angle must lie in \(0, pi\) \[rad\].*got 10.0"),
    "body_twice": (NYLON.replace('name = "coupler" ', 'name = "crank" '), r"body 'crank' is defined twice"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_design_is_one_line_design_error(case: str, tmp_path: Path) -> None:
    text, message = CASES[case]
    path = tmp_path / f"{case}.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    with pytest.raises(DesignError, match=message) as info:
        load_design(path)
    assert "\n" not in str(info.value) and str(info.value).startswith(str(path))


def test_utf8_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    """A BOM is valid UTF-8 text (Windows editors write one); the design equals the preset."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + NYLON.encode("utf-8"))
    assert load_design(path) == load_design("nylon")
