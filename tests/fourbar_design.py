"""The four-bar test finger as design-file text, for the tests that vary it.

A two-phalanx finger that is not the thesis's linkage: the proximal phalanx on the palm at H1,
the distal phalanx hinged to it at H5 with a rigid lever up to D, and one link D-S to the slider
(``tests/data/fourbar_finger.toml`` is the committed member of the family, with its tip lower
for the MuJoCo cross-check).  Tests that need a variant (other points, stiffnesses, a stroke, no
``[material]``) build its text here instead of writing the whole file out again.

The suite runs with ``--import-mode=importlib`` (no ``sys.path`` entry for ``tests/``): a test
loads this file by its path (``importlib.util.spec_from_file_location``), as
``tests/mechanics/test_mech_reference.py`` loads its helper.
"""

from __future__ import annotations

#: the free points of the family [mm]
BASE = {"H1": (0.0, 20.0), "H5": (40.0, 28.0), "tip": (58.0, 18.0), "D": (38.0, 40.0), "S": (-10.0, 40.0)}
#: hinges (name, body, body): the names are the points they sit at
HINGES = (("H1", "ground", "proximal"), ("H5", "proximal", "distal"), ("D", "distal", "link"), ("S", "link", "slider"))
#: a material block for designs that carry one (the stiffnesses are given directly; never used)
MATERIAL = '[material]\nname = "unused"\nyoungs_modulus_gpa = 1.5\nyield_strength_mpa = 45.0\n'


def fourbar_text(name: str, stiffness: dict[str, float], *, points: dict[str, tuple[float, float]] | None = None,
                 stroke_mm: float = 10.0, material: bool = False) -> str:
    """Design-file text of one member of the family.

    Parameters
    ----------
    name : str
        The design's name.
    stiffness : dict
        Hinge name -> direct stiffness [N m/rad] (every name of :data:`HINGES`).
    points : dict, optional
        Point name -> (x, y) [mm]; default :data:`BASE`.
    stroke_mm : float
        Slider stroke [mm].
    material : bool
        Write :data:`MATERIAL` (a design file needs one only for leaf hinges).
    """
    pts = "\n".join(f"{n} = [{x!r}, {y!r}]" for n, (x, y) in (BASE if points is None else points).items())
    hinges = "\n".join(f'[[hinges]]\nname = "{n}"\nbodies = ["{a}", "{b}"]\nstiffness_nm_per_rad = {stiffness[n]!r}'
                       for n, a, b in HINGES)
    return f"""
name = "{name}"
palm_half_width_mm = 20.0
{MATERIAL if material else ""}[points]
{pts}
[[bodies]]
name = "proximal"
points = ["H1", "H5"]
[[bodies]]
name = "distal"
points = ["H5", "D", "tip"]
[[bodies]]
name = "link"
points = ["D", "S"]
{hinges}
[slider]
direction = [1.0, 0.0]
stroke_mm = {stroke_mm!r}
[[contacts]]
name = "proximal"
role = "proximal"
body = "proximal"
from = "H1"
to = "H5"
[[contacts]]
name = "distal"
role = "distal"
body = "distal"
from = "H5"
to = "tip"
[phalanges]
proximal = {{ body = "proximal", from = "H1", to = "H5" }}
distal = {{ body = "distal", from = "H5", to = "tip" }}
"""

