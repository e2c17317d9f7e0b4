"""The twin's lock ring-down: how far the stage moves off its quasi-static path once the fingers lock.

When the distal phalanges lock on the disk the drive stiffness jumps ~70x (425 -> 31,000 N/m on
the symmetric twin's 92 mm disk): the stage (0.17 kg) then rings at the contact mode (~68 Hz),
damped by the guide alone (``c = 0.62 N s/m``, decay time ``2 m / c = 0.56 s`` for every mode).
The lock is reached slowly (~0.8 mm/s on the sine of Experiment 2), so the physical ring is
``dv / omega ~ 2 um`` and is gone within a second.  Before the load's discrete gradient
(:mod:`sensgrip.twin.integrate`), the linearised trapezoid took each step that crossed the
kink with the tangent of the segment it started on and gained energy at every crossing (about
0.2 mJ over a locked phase of seed 13); the stage then chattered +-0.1 mm on the lock for
seconds, and the answer changed with the substep and the table grid.

Figures, per lock (both clamping passes of the
1.5-period 92 mm grasp of ``benchmarks/estimation_figures.py``, so two locks per seed), median
and worst over the seeds:

A lock is a run of samples where the quasi-static gripper has a distal contact, held for at
least two seconds.

* ``rms 1 s``: rms of the true stage position (what the encoder reads) less its quasi-static
  position over the first second after the lock [um], beside the reading's own noise
  (``sqrt(noise_rms^2 + resolution^2 / 12)`` of the twin's encoder, 0.35 um);
* ``late max``: the largest departure from one second after the lock to its end [um];
* ``ring-down``: time from the lock to the last sample departing by more than one encoder count
  (1 um) [s];

each leaving out the lock's last 0.2 s (:data:`RELEASE`); and ``chatter``: the locks whose late
departure exceeds 10 um (:data:`CHATTER`, ten encoder counts, five times the physical ring); and
``energy in``: the energy that entered through the integration over the lock
(:func:`energy_entering`, an audit of the loop's states; its own error ~0.1 uJ at 1 kHz).

The quasi-static position solves the stage's force balance with the coil current, the creep
shift and the load table of the same sample (bisection on the load through the wire,
:class:`~sensgrip.twin.gripper_load.WireLoad`, to 2 mm / 2^60).  Variants: the twin's
defaults (1 kHz, ``max_omega_h`` 0.5: one substep, 10 um table), five times the substeps, a 2 um
table, and 5 kHz sampling - the figure must not change with them; ``--before`` adds the same
runs on the loop as it was before the fix (``integrate.py`` of commit c038042, read with git).

Measured (``--before``, 20 seeds, 40 locks per row; median (worst); energy in uJ)::

    twin       loop    variant              rms 1 s [um]  late max [um]  ring-down [s]  chatter  energy in
    symmetric  before  defaults             1.09 (14.95)  0.45 (216.02)  0.55 (4.13)    2        -0.00 (353.74)
    symmetric  before  5x substeps          0.93 (1.38)   0.34 (0.73)    0.46 (0.83)    0         0.02 (0.04)
    symmetric  before  2 um table           1.02 (1.36)   0.45 (0.63)    0.53 (0.73)    0        -0.00 (0.03)
    symmetric  before  5 kHz sampling       0.93 (1.38)   0.34 (0.74)    0.45 (0.83)    0        -0.00 (0.03)
    symmetric  after   defaults             0.95 (1.90)   0.37 (1.24)    0.47 (1.13)    0         0.00 (0.01)
    symmetric  after   5x substeps          0.92 (1.16)   0.34 (0.50)    0.45 (0.61)    0         0.02 (0.02)
    symmetric  after   2 um table           0.96 (1.11)   0.41 (0.50)    0.49 (0.59)    0         0.01 (0.01)
    symmetric  after   5 kHz sampling       0.92 (1.16)   0.34 (0.50)    0.44 (0.61)    0         0.00 (0.00)
    default    before  defaults             1.14 (1.83)   0.50 (0.96)    0.60 (0.98)    0        -0.00 (0.03)
    default    before  5x substeps          0.97 (1.31)   0.41 (0.59)    0.50 (0.70)    0         0.02 (0.03)
    default    before  2 um table           1.09 (1.24)   0.49 (0.57)    0.60 (0.68)    0        -0.00 (0.00)
    default    before  5 kHz sampling       0.96 (1.29)   0.41 (0.56)    0.49 (0.68)    0        -0.00 (0.00)
    default    after   defaults             1.00 (1.37)   0.43 (0.62)    0.52 (0.72)    0         0.00 (0.01)
    default    after   5x substeps          0.94 (1.24)   0.40 (0.55)    0.48 (0.65)    0         0.03 (0.04)
    default    after   2 um table           1.04 (1.18)   0.47 (0.54)    0.57 (0.64)    0         0.00 (0.01)
    default    after   5 kHz sampling       0.94 (1.24)   0.39 (0.53)    0.48 (0.65)    0         0.00 (0.00)

Before, 2 of the symmetric twin's 40 locks chattered (seed 13's two: 216 um late, ringing 4.1 s,
0.35 mJ entered through the integration, the lead's case), and only at the default step and
grid.  The old step's energy error at a crossing is up to (stiffness jump) (h v)^2 / 2 (the part
of the step past the kink taken with the wrong slope), so it is nil on a slow lock and grows as
the square of a bounce's speed: once a bounce is large enough it outruns the guide's damping and
feeds itself, a threshold that seed 13's two locks crossed.  After, no energy enters (<= 0.04 uJ, the
audit's own error) and every variant gives the same figure to within the trapezoid's O(h^2) error
on the lock's first bounces (worst rms 1.9 um at omega h 0.43 against 1.2 um at 0.1).  The ring
itself (~1 um rms in its first second, about three times the encoder's reading noise) is physics:
it decays with the guide's damping in ~0.5 s.

Run::

    python benchmarks/twin_lock_ringdown.py              # 20 seeds, symmetric and default twin
    python benchmarks/twin_lock_ringdown.py --before     # and the old loop beside it
    python benchmarks/twin_lock_ringdown.py --seeds 3 --twins symmetric
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import importlib.util
import math
import statistics
import subprocess
import sys
from pathlib import Path as FilePath
from types import ModuleType
from typing import Any

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.vcm import force_constant_unchecked
from sensgrip.experiments import Grasp, run
from sensgrip.twin.gripper_load import WireLoad
from sensgrip.units import MM, UM

# the package re-exports the function simulate under the module's name: fetch the module itself
simulate_module = importlib.import_module("sensgrip.twin.simulate")

#: the commit whose loop is the "before" (the linearised trapezoid with the start segment's tangent)
BEFORE_COMMIT = "c038042"
#: the grasp of benchmarks/estimation_figures.py's symmetric-finger rows
DIAMETER = 92.0 * MM
PERIODS = 1.5
#: departure that counts as ringing: one encoder count (II.D, EncoderParams.resolution) [m]
RING_THRESHOLD = 1.0 * UM
#: late departure that counts as chatter [m]: ten counts, five times the physical ring (module notes)
CHATTER = 10.0 * UM
#: the window after the lock for the rms [s]
WINDOW = 1.0
#: end of a lock left out [s]: at the lift-off the quasi-static position leaves the lock at once,
#: while the stage follows within its soft mode (~12 Hz), so the last samples depart by the release's
#: own (physical) transient, not by the lock's ring
RELEASE = 0.2
#: variants: label -> (TwinConfig fields, sample rate [Hz])
VARIANTS = {
    "defaults (1 kHz, omega h <= 0.5, 10 um table)": ({}, 1000.0),
    "5x substeps (omega h <= 0.1)": ({"max_omega_h": 0.1}, 1000.0),
    "2 um table": ({"table_step": 2.0 * UM}, 1000.0),
    "5 kHz sampling": ({}, 5000.0),
}


def _before_module() -> ModuleType:
    """The loop module of :data:`BEFORE_COMMIT`, loaded from git under its own name."""
    root = FilePath(__file__).resolve().parent.parent
    source = subprocess.run(["git", "show", f"{BEFORE_COMMIT}:src/sensgrip/twin/integrate.py"], cwd=root,
                            check=True, capture_output=True, text=True).stdout
    spec = importlib.util.spec_from_loader("sensgrip_twin_integrate_before", loader=None)
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, f"{BEFORE_COMMIT}:integrate.py", "exec"), module.__dict__)
    return module


def backend(twin: str, fields: dict[str, Any]) -> TwinBackend:
    """The default twin, or its symmetric-finger variant (``finger_onset_spread`` 0), with ``fields``."""
    config = TwinBackend().config
    if twin == "symmetric":
        config = dataclasses.replace(config, imperfections=dataclasses.replace(config.imperfections,
                                                                               finger_onset_spread=0.0))
    return TwinBackend.from_config(dataclasses.replace(config, **fields))


def run_with_state(b: TwinBackend, rate: float, seed: int, loop: ModuleType | None) -> tuple[Any, tuple, dict]:
    """The grasp log, the loop's arguments and its full state (``loop``: another loop module)."""
    seen: dict[str, Any] = {}
    original = simulate_module.integrate if loop is None else loop.integrate

    def spy(*args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
        seen["args"] = args
        seen["state"] = original(*args, **kwargs)
        return seen["state"]

    saved = simulate_module.integrate
    simulate_module.integrate = spy
    try:
        log = run(Grasp(diameter=DIAMETER, periods=PERIODS, rate_hz=rate), b, seed=seed)
    finally:
        simulate_module.integrate = saved
    return log, seen["args"], seen["state"]


def quasi_static_position(args: tuple, state: dict[str, np.ndarray]) -> np.ndarray:
    """Stage position in force balance with each sample's current, creep shift and load [m]."""
    vcm, stage, load = args[2], args[3], args[4]
    wire = WireLoad(load, stage.wire_stiffness)
    shift = state["xg"] - state["u"]  # s w as the loop applied it
    i = state["i"]

    def residual(x: np.ndarray) -> np.ndarray:
        return (force_constant_unchecked(x, vcm.kf_a, vcm.kf_b, vcm.kf_c) * i
                - stage.stiffness * (x - stage.rest_position) - wire.force(x - shift) - stage.gravity_force)

    # the net force falls with x (guide and load stiffer than the motor's gradient): bisect a bracket
    # of +-1 mm about the stage (Newton cycles at the table's kinks)
    lo, hi = state["x"] - 1.0 * MM, state["x"] + 1.0 * MM
    if np.any(residual(lo) < 0.0) or np.any(residual(hi) > 0.0):
        raise RuntimeError("quasi-static position: not bracketed within 1 mm of the stage")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = residual(mid) > 0.0
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return 0.5 * (lo + hi)


def energy_entering(args: tuple, state: dict[str, np.ndarray]) -> np.ndarray:
    """Energy that entered through the integration up to each sample [J] (0 at the start).

    ``E = m v^2/2 + K (x - x0)^2/2 + W_load(x - c)`` (the load through the wire from the table's
    start, :meth:`~sensgrip.twin.gripper_load.WireLoad.work`) changes by the motor's work
    ``K_f(x) i dx``, less the guide's damping ``c v dx`` and the creep's ``F dc`` (a shift of the
    rest pose at a held stage); what is left is the integration's.  The sums are trapezoids over
    the samples, so the audit's own error is O(h^2) of the work (~0.1 uJ over a lock at 1 kHz).
    """
    vcm, stage, load = args[2], args[3], args[4]
    wire = WireLoad(load, stage.wire_stiffness)
    x, v, i = state["x"], state["v"], state["i"]
    shift = state["xg"] - state["u"]
    y = x - shift
    f = wire.force(y)
    w_load = np.concatenate([[0.0], np.cumsum([wire.work(float(a), float(b)) for a, b in zip(y[:-1], y[1:])])])
    energy = 0.5 * stage.total_mass * v ** 2 + 0.5 * stage.stiffness * (x - stage.rest_position) ** 2 + w_load
    f_vcm = force_constant_unchecked(x, vcm.kf_a, vcm.kf_b, vcm.kf_c) * i
    dx = np.diff(x)
    flows = 0.5 * (f_vcm[1:] + f_vcm[:-1]) * dx - stage.damping * 0.5 * (v[1:] + v[:-1]) * dx
    flows -= 0.5 * (f[1:] + f[:-1]) * np.diff(shift)  # the creep: dW_load = F dy = F dx - F dc
    return energy - energy[0] - np.concatenate([[0.0], np.cumsum(flows)])


def lock_figures(log: Any, args: tuple, state: dict[str, np.ndarray]) -> list[tuple[float, float, float, float]]:
    """(rms over the first second [m], largest departure after it [m], ring-down time [s], energy
    that entered through the integration over the lock [J]) per lock."""
    t = log.time
    load, kw = args[4], args[3].wire_stiffness
    entered = energy_entering(args, state)
    xq = quasi_static_position(args, state)
    dev = state["x"] - xq
    # locked where the quasi-static gripper has a distal contact (a chattering stage lifts off and
    # touches again, so the true contact would cut one lock into many)
    yq = xq - (state["xg"] - state["u"])
    uq = yq - WireLoad(load, kw).force(yq) / kw
    distal = np.max(load.evaluate(uq)["contact_force"][:, :, 1], axis=1) > 0.0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], distal.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        if t[b - 1] - t[a] < 2.0 * WINDOW:
            continue  # a brush, not a lock held for seconds
        end = int(np.searchsorted(t, t[b - 1] - RELEASE))
        first = (t >= t[a]) & (t < t[a] + WINDOW)
        late = (t >= t[a] + WINDOW) & (np.arange(t.size) < end)
        ringing = np.flatnonzero(np.abs(dev[a:end]) > RING_THRESHOLD)
        ring_down = float(t[a + ringing[-1]] - t[a]) if ringing.size else 0.0
        out.append((math.sqrt(float(np.mean(dev[first] ** 2))), float(np.max(np.abs(dev[late]))), ring_down,
                    float(entered[end] - entered[a])))
    return out


def _summary(values: list[float], scale: float, fmt: str) -> str:
    return f"{statistics.median(values) / scale:{fmt}} ({max(values) / scale:{fmt}})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--twins", nargs="+", default=["symmetric", "default"], choices=["symmetric", "default"])
    ap.add_argument("--before", action="store_true", help=f"also run the loop of commit {BEFORE_COMMIT}")
    ap.add_argument("--variants", choices=["all", "defaults"], default="all")
    opts = ap.parse_args(argv)
    loops: dict[str, ModuleType | None] = {"after": None}
    if opts.before:
        loops = {"before": _before_module(), "after": None}
    variants = VARIANTS if opts.variants == "all" else dict(list(VARIANTS.items())[:1])
    enc = TwinBackend().config.encoder
    floor = math.hypot(enc.noise_rms, enc.resolution / math.sqrt(12.0))
    print(f"lock ring-down, {DIAMETER / MM:.0f} mm grasp, {PERIODS} periods, seeds 0..{opts.seeds - 1}; "
          f"median (worst) over the locks; encoder reading noise {floor / UM:.2f} um rms")
    print(f"{'twin':10s} {'loop':7s} {'variant':48s} {'locks':>5s} {'rms 1 s [um]':>16s} {'late max [um]':>16s} "
          f"{'ring-down [s]':>14s} {'chatter':>8s} {'energy in [uJ]':>18s}")
    for twin in opts.twins:
        for loop_name, loop in loops.items():
            for label, (fields, rate) in variants.items():
                b = backend(twin, fields)
                figures = [f for seed in range(opts.seeds) for f in lock_figures(*run_with_state(b, rate, seed, loop))]
                rms, late, ring, entered = zip(*figures)
                print(f"{twin:10s} {loop_name:7s} {label:48s} {len(figures):5d} {_summary(list(rms), UM, '7.2f'):>16s} "
                      f"{_summary(list(late), UM, '7.2f'):>16s} {_summary(list(ring), 1.0, '6.2f'):>14s} "
                      f"{sum(v > CHATTER for v in late):8d} {_summary(list(entered), 1e-6, '8.2f'):>18s}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
