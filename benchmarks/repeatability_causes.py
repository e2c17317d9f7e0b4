"""Which run-to-run cause gives III.A's shape?  The 14-run spread with each of the twin's causes alone.

Run::

    python benchmarks/repeatability_causes.py              # 6 seeds x 6 variants (~2 min)
    python benchmarks/repeatability_causes.py --seeds 12

III.A (thesis): over 14 runs on the 94 mm disk the displacement at equal current spreads by at most
about +-0.018 mm; the spread rises "if the proximal phalanx makes contact with the object" and "this does
not apply to the distal phalanx contact moment"; at 0.4 A it is +-0.0079 N of force.  The twin's runs
differ only for physical reasons (:mod:`sensgrip.twin.simulate`, "Run to run"): the disk's lateral
placement drawn per run (imperfection (e)), the hinge creep each run inherits from the one before
(imperfection (c), relaxed over the pause), the coil temperature, and the encoder's noise.  This script
switches them on one at a time through the twin's public parameters and prints, per variant, the spread
(max - min) / 2 over the runs (``benchmarks/twin_figures.py``'s :func:`repeatability_figures`, from the
twin's truth for where the contacts are): before any contact, within 0.3 mm of travel after the first
proximal touch, within 0.3 mm after the first distal touch, the largest, and at 0.4 A; median (worst)
over the seeds.  "shape" counts the seeds whose spread at the proximal contact is at least the one after
the distal contact, as the thesis describes it.

Measured (6 seeds, ``python benchmarks/repeatability_causes.py``, on the stop that added it; um):

| variant | before contact | proximal | after distal | largest | 0.4 A | shape |
|---|---|---|---|---|---|---|
| twin default | 1.0 (1.0) | 10.8 (13.0) | 19.2 (23.5) | 19.2 (23.5) | 6.0 (11.0) | 0 of 6 |
| no cause | 1.0 (1.0) | 0.5 (1.0) | 1.0 (1.0) | 1.0 (1.0) | 0.5 (0.5) | 0 of 6 |
| placement 10 um alone | 1.0 (1.0) | 10.8 (12.5) | 16.5 (21.0) | 16.5 (21.0) | 2.5 (3.5) | 0 of 6 |
| placement 5 um alone | 1.0 (1.0) | 6.0 (7.5) | 8.7 (14.0) | 8.7 (14.0) | 2.0 (2.5) | 0 of 6 |
| creep alone, 1 s pause | 1.0 (1.0) | 1.0 (1.0) | 7.0 (8.5) | 12.0 (12.5) | 2.0 (2.5) | 0 of 6 |
| creep alone, 30 s pause | 1.5 (1.5) | 2.5 (2.5) | 22.5 (24.5) | 47.5 (48.5) | 6.8 (8.5) | 0 of 6 |

Every cause raises the spread after the distal touch more than at the proximal one.  The placement:
one finger locks while the other (rotated for Table 5's region I) is still in half contact, so a
lateral offset moves where the grasp stiffens one to one.  The creep: its spread is the first run
alone, which starts from rested hinges while every later run starts from hinges relaxed towards the
open pose over the pause (seed 0: 12.0 / 47.5 um over all 14 runs at 1 / 30 s, 1.0 um over runs 1-13
at either pause); once blocked, a finger keeps 0.15 of the offset, the lagging one in half contact all
of it.  None of the twin's causes gives the thesis's shape, and no size of them would: the twin's
III.A rows (``benchmarks/twin_figures.py``) report the shape as not reached, they are not tuned to it.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from twin_figures import repeatability_figures  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.experiments import Repeatability, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

UM = 1e-3 * MM  # [m]

#: name -> (imperfection overrides, pause between runs [s])
VARIANTS: dict[str, tuple[dict[str, float], float]] = {
    "twin default (placement 10 um per run, creep, 1 s pause)": ({}, 1.0),
    "no cause (placement 0, creep 0)": ({"disk_placement_std": 0.0, "creep_fraction": 0.0}, 1.0),
    "placement 10 um alone (creep 0)": ({"creep_fraction": 0.0}, 1.0),
    "placement 5 um alone (creep 0)": ({"disk_placement_std": 5.0 * UM, "creep_fraction": 0.0}, 1.0),
    "creep alone (placement 0), 1 s pause": ({"disk_placement_std": 0.0}, 1.0),
    "creep alone (placement 0), 30 s pause": ({"disk_placement_std": 0.0}, 30.0),
}

KEYS = (("free", "before contact"), ("proximal", "at the proximal touch"), ("distal", "after the distal touch"),
        ("max", "largest"), ("at04", "at 0.4 A"))


def _mw(values: list[float]) -> str:
    return f"{statistics.median(values) / UM:.1f} ({max(values) / UM:.1f})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=6)
    args = ap.parse_args(argv)
    base = TwinBackend().config.imperfections
    print(f"# III.A spread (max - min)/2 over 14 runs on 94 mm [um], median (worst) over {args.seeds} seeds; "
          "thesis: max +-18 um, rising at the proximal contact and not at the distal one")
    print("| variant | " + " | ".join(label for _, label in KEYS) + " | shape: proximal >= distal |")
    print("|---|" + "---|" * (len(KEYS) + 1))
    for name, (overrides, pause) in VARIANTS.items():
        backend = TwinBackend(imperfections=dataclasses.replace(base, **overrides))
        per = [repeatability_figures(run(Repeatability(pause=pause), backend, seed=s)) for s in range(args.seeds)]
        shape = sum(p["proximal"] >= p["distal"] for p in per)
        print(f"| {name} | " + " | ".join(_mw([p[k] for p in per]) for k, _ in KEYS)
              + f" | {shape} of {args.seeds} |", flush=True)
    print(f"\nreproduce with: python benchmarks/repeatability_causes.py --seeds {args.seeds}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
