"""Run Experiment 2 on the digital twin and estimate the drive stiffness from the log alone,
the way the thesis did (eq 19 force from current and displacement, eq 21 over 0.2 mm).

Run:  python examples/twin_grasp_stiffness.py [--diameter-mm 92] [--out twin.png]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.estimation import (  # noqa: E402
    THESIS_ACTUATOR_FORCE,
    BranchDirection,
    drive_stiffness_by_branch,
    estimate_actuator_force,
    split_branches,
)
from sensgrip.experiments import Grasp, run  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diameter-mm", type=float, default=92.0)
    ap.add_argument("--out", default="twin.png")
    args = ap.parse_args()
    log = run(Grasp(diameter=args.diameter_mm * 1e-3), TwinBackend(), seed=0)
    current, x = log.channel("i_vcm_a"), log.channel("x_act_m")  # measured channels only
    force = estimate_actuator_force(THESIS_ACTUATOR_FORCE, current, x)
    branches = split_branches(log.channel("i_cmd_a"), hysteresis=0.0)
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    passes = 0
    for res, br in zip(drive_stiffness_by_branch(force, x, 0.2e-3, branches), branches):
        if res.n_valid and br.direction == BranchDirection.CLAMPING:
            passes += 1  # a one-period log closes twice: from the bias current, and again after releasing
            t = log.time
            ax.plot(res.x * 1e3, res.k, lw=1,
                    label=f"clamping pass {passes} (t = {t[br.start]:.1f}-{t[br.stop - 1]:.1f} s)")
            above = res.k > 400.0  # the thesis's contact threshold (II.G2)
            if above.any() and not above[0]:  # a branch that starts below it and crosses it
                print(f"drive stiffness crosses 400 N/m at X = {res.x[above.argmax()] * 1e3:.3f} mm")
    ax.axhline(400.0, color="0.5", ls=":", lw=1, label="thesis contact threshold, 400 N/m")
    ax.legend(loc="upper left", fontsize="small")
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("drive stiffness (0.2 mm interval) [N/m]")
    ax.set_title(f"twin, Experiment 2, {args.diameter_mm:g} mm disk")
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
