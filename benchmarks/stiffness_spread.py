"""Why the stated sigma of K is too small on the stress twin: z of K per twin variant (issue 7, section 1).

Run::

    python benchmarks/stiffness_spread.py                      # every variant, seeds 0-19
    python benchmarks/stiffness_spread.py --seeds 20:40 --variants stress,shunt_only
    python benchmarks/stiffness_spread.py --lines likelihood --variants stress,stress_no_offset

Each rig (seed) runs Experiment 1 on a twin variant and calibrates it as the estimation figures do
(``calibrate_log``, ``fit_offset="auto"``, rho of the twin's current reading) with the twin's TRUE encoder
lines by default (read from its configuration: the line selection is another question,
benchmarks/encoder_line_selection.py; ``--lines likelihood`` takes the package's instead),
so what is left is the calibration's error model against what the variant's rig does.  The variants switch
the stress twin's features (benchmarks/estimation_figures.py: ``backend_for("stress")``) on and off one at a
time: the shunt's zero offset, gain error and noise, the encoder's doubled noise and its other phases.

Printed per variant, over the rigs: z = (K^ - K) / sigma_K: median |z|, worst |z|, mean z, the share within
2 sigma (a calibrated normal: 0.67, 95 %); the scatter of K^ - K over the rigs against the median stated
sigma_K (their ratio is what sigma_K misses if the z spread is a scale problem, while a mean z far from 0
is a bias), and on how many rigs eq 19's offset d was fitted.  ``--fit-offset`` changes that choice.
Beside each variant two prototypes that are NOT in the package (rows ``+ i0`` and ``+ prior``; see
:func:`with_current_offset`, :func:`with_offset_prior`), refitted on the package's kriging Sigma.

Findings (``python benchmarks/stiffness_spread.py`` and ``--seeds 20:40``, 20 rigs each, machine shared)
-------------------------------------------------------------------------------------------------------
* It is a bias of K, not a sigma computed too small: on the stress twin K^ - K has a mean of -55 mN/m on
  both seed sets (mean z -0.93 / -1.10), while its scatter over the rigs is the stated sigma_K's size
  (64 / 61 and 46 / 57 mN/m, ratio 1.05 and 0.81).
* The cause is the shunt's 1 mA zero offset of the current reading.  The coil carries ``I - i0`` of the
  reading I, so eq 19 sees ``-K_f(X) i0 = -i0 (a X^2 + b X + c)``: the offset d takes ``-c i0``, K takes
  ``b i0`` = -48 mN/m (b = -48.4 N/(A m)), about 0.8 sigma_K, and the X^2 part is too small to show
  (exact rows: tests/estimation/test_offset_choice.py, K moved by 0.86 b i0 with a residual of 3 uN per mA).
  Switched off alone (``stress_no_offset``) the mean of K^ - K goes to -23 / -10 mN/m, mean z -0.39 / -0.23,
  median |z| 0.77 / 0.63; offset on minus off, with and without the shunt noise: -32 / -45 and -38 / -39
  mN/m, i.e. 0.7-0.9 b i0 (the gain-error GP takes a little of it).
* Not the encoder: its doubled noise and other phases alone (``encoder_only``) leave K at median |z| 0.32 /
  0.38, 100 % within 2 sigma; the stress twin with single noise or the default phases is the stress
  twin's figure again.  Not the shunt's gain error (``stress_no_gain`` = ``stress``).
* The shunt's noise is white per sample and averaged over 1000 samples a row (16 uA, ~80 uN through K_f):
  it sets sigma_K (35 mN/m without it, 60 with it) and the scatter follows (36 / 64 mN/m): the averaging
  is modelled correctly; with the offset it changes how far the bias lies in sigma (no noise: -31 mN/m at
  sigma 35, median |z| 0.85, worst 3.37).
* The rows cannot tell i0 from d and K: fitted beside d (``+ i0``, eq 19 as ``K_f(X) (I - i0) - K (X - X0)
  + d``) it comes out at -3.0 / +1.5 mA with a stated sigma of 11 / 9 mA, which takes K to median |z| 0.44 /
  0.35 and 100 % within 2 sigma, at a sigma_K of 0.50 / 0.43 N/m (8x).  A random-effect prior of a stated
  1 mA on the reading's zero offset (``+ prior``, ``Sigma += sigma0^2 K_f K_f^T``) keeps the bias and widens
  sigma_K to 85 / 82 mN/m: 100 % within 2 sigma on both sets, median |z| 0.84 / 0.83, mean z -0.65 / -0.67.
  Either is a model change (a new parameter or a stated offset bound per current reading, carried into the
  force prediction at new samples and the calibration file) the issue does not decide; neither was built.
* With the lines the package selects (``--lines likelihood``, a 92 mm grasp per rig) the offset is one cause
  of two.  Seeds 20-39: stress 80 % within 2 sigma, median |z| 0.85, mean K^ - K -37 mN/m, scatter 1.22x
  sigma_K; with the offset off 100 %, 0.55, -12 mN/m, 0.95x.  Seeds 0-19: stress 85 %, 1.01, -3 mN/m, but
  a scatter 1.74x sigma_K that the offset does not explain (off: 75 %, 0.99, +24 mN/m, 1.93x).  Per rig
  (``--per-rig``, stress_no_offset, seeds 0-19) K's misses are rigs whose lines are not the twin's 125 and
  250 um: a 250 um line found 0.4 % short (rig 7, 248.94 um: a -3.4, K +2.2), no 250 um line and a false
  82 um one (rig 9: a -4.0, K +3.2), a false 73.6 um line (rig 0: K +2.4); that is the line selection's
  (benchmarks/encoder_line_selection.py), not the error model's.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimation_figures import PERIODS, REL_UNCERTAINTY, truth_of  # noqa: E402

from sensgrip.backends.twin import TwinBackend  # noqa: E402
from sensgrip.devices.current_sensor import ShuntSensorParams  # noqa: E402
from sensgrip.errors import SolverError  # noqa: E402
from sensgrip.estimation.calibration_file import calibrate_log, encoder_lines_from_log  # noqa: E402
from sensgrip.estimation.force import calibration_design_matrix  # noqa: E402
from sensgrip.estimation.gain_error import N_HYPERPARAMETERS  # noqa: E402
from sensgrip.devices.vcm import force_constant  # noqa: E402
from sensgrip.experiments import Calibration, Grasp, run  # noqa: E402
from sensgrip.units import MM  # noqa: E402

NAMES = ("a", "b", "c", "K")
#: the stress twin's encoder phases and noise factor (benchmarks/estimation_figures.py's backend_for)
STRESS_PHASES = (0.9, 2.3, 4.1, 5.4)
STRESS_NOISE = 2.0


def _encoder(noise: bool, phases: bool) -> Any:
    enc = TwinBackend().config.encoder
    return dataclasses.replace(enc, noise_rms=(STRESS_NOISE if noise else 1.0) * enc.noise_rms,
                               periodic_phases=STRESS_PHASES if phases else enc.periodic_phases)


def _shunt(offset: bool = True, gain: bool = True, noise: bool = True) -> ShuntSensorParams:
    p = ShuntSensorParams()
    return dataclasses.replace(p, offset=p.offset if offset else 0.0, gain_error=p.gain_error if gain else 0.0,
                               noise_rms=p.noise_rms if noise else 0.0)


#: name -> (backend factory, rho kind): each switches one feature of the stress twin
VARIANTS: dict[str, tuple[Any, str]] = {
    "default": (lambda: TwinBackend(), "default"),
    "stress": (lambda: TwinBackend(current_sensor="shunt", encoder=_encoder(True, True)), "stress"),
    "shunt_only": (lambda: TwinBackend(current_sensor="shunt"), "stress"),
    "encoder_only": (lambda: TwinBackend(encoder=_encoder(True, True)), "default"),
    "stress_no_offset": (lambda: TwinBackend(current_sensor="shunt", current_sensor_params=_shunt(offset=False),
                                             encoder=_encoder(True, True)), "stress"),
    "stress_no_gain": (lambda: TwinBackend(current_sensor="shunt", current_sensor_params=_shunt(gain=False),
                                           encoder=_encoder(True, True)), "stress"),
    "stress_no_shunt_noise": (lambda: TwinBackend(current_sensor="shunt", current_sensor_params=_shunt(noise=False),
                                                  encoder=_encoder(True, True)), "stress"),
    "stress_ideal_shunt": (lambda: TwinBackend(current_sensor="shunt",
                                               current_sensor_params=_shunt(False, False, False),
                                               encoder=_encoder(True, True)), "stress"),
    "stress_single_noise": (lambda: TwinBackend(current_sensor="shunt", encoder=_encoder(False, True)), "stress"),
    "stress_default_phases": (lambda: TwinBackend(current_sensor="shunt", encoder=_encoder(True, False)), "stress"),
}


def true_lines(backend: TwinBackend) -> tuple[float, ...]:
    """The twin encoder's periodic lines with a nonzero amplitude [m] (truth: benchmarks only)."""
    enc = backend.config.encoder
    return tuple(enc.periodic_period / k for k, amp in enumerate(enc.periodic_amplitudes, 1) if amp > 0.0)


def lines_for(backend: TwinBackend, log: Any, rho: float, seed: int, fit_offset: str, rule: str) -> tuple[float, ...]:
    """The encoder lines the calibration correlates: the twin's own (``true``) or the package's likelihood rule
    on a 92 mm grasp of the same rig, as benchmarks/encoder_line_selection.py and the estimation figures do."""
    if rule == "true":
        return true_lines(backend)
    first = calibrate_log(log, current_rel_uncertainty=rho, fit_offset=fit_offset)
    return encoder_lines_from_log(run(Grasp(diameter=92.0 * MM, periods=PERIODS), backend, seed=seed), first).periods


def rig(variant: str, seed: int, fit_offset: str, rule: str = "true") -> dict[str, Any] | None:
    make, kind = VARIANTS[variant]
    backend = make()
    log = run(Calibration(), backend, seed=seed)
    rho = REL_UNCERTAINTY[kind]
    try:
        cal = calibrate_log(log, current_rel_uncertainty=rho, fit_offset=fit_offset,
                            encoder_periods=lines_for(backend, log, rho, seed, fit_offset, rule))
    except SolverError:
        return None
    v = np.array([cal.params.a, cal.params.b, cal.params.c, cal.params.k])
    truth = truth_of(backend)
    out = {"err": v - truth, "se": np.asarray(cal.standard_errors[:4]), "offset": bool(cal.params.offset != 0.0),
           "seed": seed, "lines": tuple(cal.gain_error.encoder_periods)}
    theta, cov = with_current_offset(cal.gain_error)
    out["i0"] = (theta[:4] - truth, np.sqrt(np.diag(cov))[:4], theta[-1], math.sqrt(cov[-1, -1]))
    theta, cov = with_offset_prior(cal.gain_error, OFFSET_PRIOR)
    out["prior"] = (theta[:4] - truth, np.sqrt(np.diag(cov))[:4], 0.0, 0.0)
    return out


#: stated RMS zero offset of the current reading for the prototype prior [A]: the shunt's own offset
#: (ShuntSensorParams, 1 mA, assumed inside Table 2's "offset very low"), as a datasheet would state it
OFFSET_PRIOR = 1e-3


def _refit(g: Any, fit_i0: bool, sigma0: float) -> tuple[np.ndarray, np.ndarray]:
    """GLS on the kriging fit's rows with its Sigma (hyperparameters and located positions held), eq 19
    with d, K_f(X) from the fitted a, b, c rebuilt each pass (as S is), the covariance scaled as the
    package scales it.  ``fit_i0``: a column ``-K_f(X_j)`` for the current offset i0;
    ``sigma0`` [A]: ``Sigma += sigma0^2 K_f K_f^T``.  What both prototypes below differ by."""
    i, x, f = np.asarray(g.current), np.asarray(g.position), np.asarray(g.force)
    base = calibration_design_matrix(i, x, g.x0, True)
    theta = np.asarray(g.theta) if g.theta.size == 5 else np.append(g.theta, 0.0)
    if fit_i0:
        theta = np.append(theta, 0.0)
    for _ in range(6):
        kf = force_constant(x, theta[0], theta[1], theta[2])
        a_mat = np.column_stack([base, -kf]) if fit_i0 else base
        sig = g.row_covariance(kf * i)
        if sigma0:
            sig += sigma0 * sigma0 * np.outer(kf, kf)
        sia = np.linalg.solve(sig, a_mat)
        info = a_mat.T @ sia
        theta = np.linalg.solve(info, sia.T @ f)
    p = a_mat.shape[1]
    cov = np.linalg.inv(info) * ((i.size - p) / (i.size - p - 2 * N_HYPERPARAMETERS))
    return theta, cov


def with_offset_prior(g: Any, sigma0: float) -> tuple[np.ndarray, np.ndarray]:
    """Prototype (not in the package): the current reading's zero offset as a random effect of stated RMS
    ``sigma0`` [A], the same at every row: ``Sigma += sigma0^2 K_f(X) K_f(X)^T`` beside the kriging fit's
    Sigma (its hyperparameters and located positions held), eq 19 with d; GLS iterated with K_f from the
    fitted a, b, c, covariance scaled as the package scales it.  Returns theta (a, b, c, K, d) and its
    covariance."""
    return _refit(g, fit_i0=False, sigma0=sigma0)


def with_current_offset(g: Any) -> tuple[np.ndarray, np.ndarray]:
    """Prototype (not in the package): eq 19 with the current reading's zero offset i0 beside d.

    ``F = K_f(X) (I - i0) - K (X - X0) + d``, linearised in i0 with K_f from the fitted a, b, c (a column
    ``-K_f(X_j)``, rebuilt each GLS pass like S), fitted by GLS with the kriging fit's own Sigma (its
    hyperparameters and located positions held) and the same plug-in scaling of the covariance.  With d
    in the model, i0 is told from d and K only through the a X^2 part of K_f(X) i0.  Returns theta
    (a, b, c, K, d, i0) and its covariance."""
    return _refit(g, fit_i0=True, sigma0=0.0)


def report(variant: str, rigs: list[dict[str, Any] | None]) -> str:
    ok = [r for r in rigs if r is not None]
    err = np.array([r["err"] for r in ok])
    se = np.array([r["se"] for r in ok])
    z = err / se
    zk, ek, sk = z[:, 3], err[:, 3], se[:, 3]
    within = " / ".join(f"{v:.0%}" for v in np.mean(np.abs(z) <= 2.0, axis=0))
    return (f"| {variant} | {len(ok)}{f' ({len(rigs) - len(ok)} failed)' if len(ok) < len(rigs) else ''} | "
            f"{np.median(np.abs(zk)):.2f} | {np.max(np.abs(zk)):.2f} | {np.mean(zk):+.2f} | "
            f"{np.mean(np.abs(zk) <= 2.0):.0%} | {1e3 * np.std(ek, ddof=1):.1f} / {1e3 * np.median(sk):.1f} "
            f"({np.std(ek, ddof=1) / np.median(sk):.2f}) | {1e3 * np.mean(ek):+.1f} | "
            f"{sum(r['offset'] for r in ok)} | {within} |")


def report_i0(variant: str, rigs: list[dict[str, Any] | None], key: str = "i0") -> str:
    ok = [r for r in rigs if r is not None]
    err = np.array([r[key][0] for r in ok])
    se = np.array([r[key][1] for r in ok])
    z = err / se
    zk = z[:, 3]
    i0 = np.array([r[key][2] for r in ok])
    within = " / ".join(f"{v:.0%}" for v in np.mean(np.abs(z) <= 2.0, axis=0))
    what = (f"i0 {1e3 * np.median(i0):+.2f} mA (sd {1e3 * np.std(i0, ddof=1):.2f}, stated "
            f"{1e3 * np.median([r[key][3] for r in ok]):.2f})" if key == "i0" else f"d, prior {1e3 * OFFSET_PRIOR:g} mA")
    return (f"| {variant} + {key} | {len(ok)} | {np.median(np.abs(zk)):.2f} | {np.max(np.abs(zk)):.2f} | {np.mean(zk):+.2f} | "
            f"{np.mean(np.abs(zk) <= 2.0):.0%} | {1e3 * np.std(err[:, 3], ddof=1):.1f} / {1e3 * np.median(se[:, 3]):.1f} "
            f"({np.std(err[:, 3], ddof=1) / np.median(se[:, 3]):.2f}) | {1e3 * np.mean(err[:, 3]):+.1f} | "
            f"{what} | {within} |")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:20", help="seed range start:stop (default 0:20)")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated variant names")
    ap.add_argument("--fit-offset", default="auto", choices=("auto", "yes", "no"))
    ap.add_argument("--per-rig", action="store_true", help="also print each rig's z of a, b, c, K and its lines")
    ap.add_argument("--lines", default="true", choices=("true", "likelihood"),
                    help="encoder lines: the twin's own (default) or the package's rule on a 92 mm grasp")
    args = ap.parse_args(argv)
    try:
        lo, hi = (int(s) for s in args.seeds.split(":"))
    except ValueError:
        ap.error(f"--seeds must be a range start:stop of integers, e.g. 0:20, got {args.seeds!r}")
    print(f"seeds {lo}-{hi - 1}, fit_offset={args.fit_offset}, encoder lines: {args.lines}\n")
    print("| variant | rigs | K median abs z | worst | mean z | within 2 sigma | scatter / stated sigma_K [mN/m] (ratio) "
          "| mean K^ - K [mN/m] | d fitted (rigs) / prototype | a / b / c / K within 2 sigma |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for variant in args.variants.split(","):
        rigs = [rig(variant, s, args.fit_offset, args.lines) for s in range(lo, hi)]
        print(report(variant, rigs), flush=True)
        print(report_i0(variant, rigs), flush=True)
        print(report_i0(variant, rigs, "prior"), flush=True)
        if args.per_rig:
            for r in rigs:
                if r is not None:
                    z = r["err"] / r["se"]
                    print(f"    {variant} seed {r['seed']}: z a, b, c, K " + " ".join(f"{v:+.2f}" for v in z)
                          + "; lines [um] " + ", ".join(f"{1e6 * p:.2f}" for p in r["lines"]))


if __name__ == "__main__":
    main()
