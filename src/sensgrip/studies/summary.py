"""Summary of a tolerance study: output statistics and which tolerance explains how much variance.

Sensitivity method: standardized regression coefficients (SRC)
    For each output y, over the samples that evaluated (and where y exists), fit the linear
    regression ``y = b0 + sum_j b_j x_j`` on every perturbation column x_j (point shifts [m] and
    stiffness factors [-]) by least squares.  ``SRC_j = b_j std(x_j) / std(y)``.  The inputs are
    drawn independently, so ``SRC_j^2`` is the share of var(y) that x_j explains linearly (the
    first-order Sobol index of a linear model) and ``R^2 = sum_j SRC_j^2`` up to sampling noise;
    ``1 - R^2`` is the share the linear model misses (nonlinearity and interactions).  Shares of
    a point's x and y shifts add up to the share of the point's position (independent draws).

    An output that exists on only part of the evaluated samples (a distal touch exists only for
    the finger that locks first) is a *selection* by the inputs themselves: within it they are no
    longer independent, SRC^2 are not shares of variance and their sum can pass 1 (130-154 % on
    the distal touches of nylon, 400 samples).  Such an output is marked
    (:attr:`Sensitivity.selected`) and reported by its standardized effects ``|SRC|`` (root-sum-
    square per group), which keep their meaning (the change of y in its standard deviations per
    standard deviation of the input, the others held), and never as shares.

    Transition region I is ``|x_prox_r - x_prox_l|``: an absolute value, which a linear model
    cannot follow around zero.  Its sensitivities are therefore computed on the *signed*
    difference ``x_prox_l - x_prox_r`` (named ``transition_i_signed_D_m``), which is what the
    tolerances move; the statistics stay those of the width.

How many samples shares need
    The regression can be fitted from ``p + 2`` samples (p varying inputs), but near that its R^2
    is inflated and the shares are noise: at n = 60 with 42 inputs R^2 read 0.93-0.96 against
    0.80 at n = 200, the shares summed to 146 %, and the top contributor changed with the seed
    (F4 of the field test).  Shares are printed only from :data:`MIN_SAMPLES_PER_INPUT` = 10
    samples per varying input (the usual rule for a reliable linear model, p < n / 10: Harrell,
    *Regression Modeling Strategies*, 2nd ed., 2015, sec. 4.4); below, the summary prints R^2 and
    the adjusted R^2 ``1 - (1 - R^2)(n - 1)/(n - p - 1)`` and says the shares are withheld.  Where
    the shares' sum departs from R^2 by more than :data:`SHARE_SUM_TOLERANCE` (the inputs are
    correlated in this sample) the line says so.  A study whose output does not vary (zero
    tolerances, the nominal check) says "no scatter".

Censored and conditional outputs
    A disk fails alone (:mod:`~sensgrip.studies.evaluate`): its outputs then hold fewer samples
    than the free stiffness, and their statistics are *conditional* on the grippers that grasp
    that disk, a selection the tolerances make (the dropped grippers are the worst ones).  Each
    output states its n against the evaluated samples and the summary marks a conditional
    output loudly.  Transition region I of a *censored* disk (one finger touched, the other not
    within the remaining travel) is known only as a lower bound, the remaining travel: the
    statistics of transition I take the censored samples at their bound, so every quantile is a
    lower bound of the true quantile (raising a censored value never lowers an order statistic);
    a quantile is exact when every censored bound lies above it (the censored samples rank above
    it whatever their true value), and is printed ">=" otherwise, with the fraction censored.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from sensgrip.errors import InputError
from sensgrip.studies.evaluate import DISK_CENSORED, DISK_FAILED, STATUS_OK, disk_label
from sensgrip.studies.tolerances import FINGER_LABELS

__all__ = ["MIN_SAMPLES_PER_INPUT", "SHARE_SUM_TOLERANCE", "OutputSummary", "Sensitivity", "StudySummary",
           "bounded_quantiles", "group_of", "sensitivities", "summarize"]

#: samples per varying input before variance shares are printed (module notes: Harrell 2015, sec. 4.4, p < n / 10)
MIN_SAMPLES_PER_INPUT = 10
#: |sum of SRC^2 - R^2| above which the shares are flagged [-]: with independent draws the cross terms
#: b_j b_k r_jk are of order 1 / sqrt(n) each; 0.1 (10 points of R^2) is well above that at n >= 10 p and
#: catches the 115-146 % sums of the field test
SHARE_SUM_TOLERANCE = 0.10
#: relative spread below which an output is taken as not scattered (round-off of identical grippers) [-]
NO_SCATTER_RTOL = 1e-12


@dataclass(frozen=True, slots=True)
class Sensitivity:
    """Variance shares of one output (module notes: SRC^2 from a linear regression).

    Attributes
    ----------
    output : str
        Output column.
    parameters : tuple of str
        Perturbation columns.
    src : (n,) array
        Standardized regression coefficients [-].
    r2 : float
        Coefficient of determination of the linear model [-].
    n : int
        Samples used.
    selected : bool
        The output exists on a subset of the evaluated samples that the inputs select (module
        notes): :attr:`share` is then no variance share, and :meth:`grouped` gives effects.
    n_inputs : int
        Inputs that vary (the regression's p).
    no_scatter : bool
        The output (or every input) does not vary: there is nothing to apportion.
    """

    output: str
    parameters: tuple[str, ...]
    src: np.ndarray
    r2: float
    n: int
    selected: bool = False
    n_inputs: int = 0
    no_scatter: bool = False

    @property
    def adjusted_r2(self) -> float:
        """R^2 adjusted for the number of inputs, ``1 - (1 - R^2)(n - 1)/(n - p - 1)`` [-]."""
        dof = self.n - self.n_inputs - 1
        return float("nan") if dof <= 0 else 1.0 - (1.0 - self.r2) * (self.n - 1) / dof

    @property
    def samples_needed(self) -> int:
        """Samples before shares are trusted: :data:`MIN_SAMPLES_PER_INPUT` per varying input."""
        return MIN_SAMPLES_PER_INPUT * self.n_inputs

    @property
    def reliable(self) -> bool:
        """Enough samples for the shares (module notes) and something to apportion."""
        return not self.no_scatter and self.n >= self.samples_needed

    @property
    def share_sum(self) -> float:
        """Sum of SRC^2 [-] (equals R^2 up to sampling noise for independent inputs)."""
        return float(np.sum(self.share))

    @property
    def shares_disagree(self) -> bool:
        """The shares' sum departs from R^2 by more than :data:`SHARE_SUM_TOLERANCE`."""
        return abs(self.share_sum - self.r2) > SHARE_SUM_TOLERANCE

    @property
    def share(self) -> np.ndarray:
        """SRC^2: the share of the output's variance each parameter explains [-]."""
        return self.src ** 2

    @property
    def measure(self) -> str:
        """What :meth:`grouped` holds: ``"share"`` (of variance) or ``"effect"`` (|SRC|, a selection)."""
        return "effect" if self.selected else "share"

    def grouped(self) -> dict[str, float]:
        """Shares summed per group (a point's x and y shift together, :func:`group_of`); for a
        :attr:`selected` output the groups' standardized effects, the root of that sum [-]."""
        out: dict[str, float] = {}
        for p, s in zip(self.parameters, self.share):
            g = group_of(p)
            out[g] = out.get(g, 0.0) + float(s)
        if self.selected:
            out = {g: float(np.sqrt(v)) for g, v in out.items()}
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def group_of(parameter: str) -> str:
    """Group of a perturbation column: ``dx_H2_r_m`` and ``dy_H2_r_m`` -> ``H2.r position``,
    ``kf_H3_l`` -> ``H3.l stiffness``."""
    parts = parameter.split("_")
    if parts[0] in ("dx", "dy") and parts[-1] == "m" and parts[-2] in FINGER_LABELS:
        return f"{'_'.join(parts[1:-2])}.{parts[-2]} position"
    if parts[0] == "kf" and parts[-1] in FINGER_LABELS:
        return f"{'_'.join(parts[1:-1])}.{parts[-1]} stiffness"
    return parameter


def sensitivities(x: np.ndarray, names: Sequence[str], y: np.ndarray, output: str) -> Sensitivity:
    """SRCs of ``y`` (n,) on the columns of ``x`` (n, p) (module notes).

    Columns of ``x`` that do not vary (a zero tolerance) get SRC 0.

    Raises
    ------
    InputError
        Fewer than p + 2 samples, or shapes that disagree.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 2 or y.shape != (x.shape[0],) or x.shape[1] != len(names):
        raise InputError(f"sensitivities: x must be (n, {len(names)}) and y (n,), got {x.shape} and {y.shape}")
    n, p = x.shape
    sx = x.std(axis=0)
    sy = float(y.std())
    varying = sx > 0
    if n < int(varying.sum()) + 2:
        raise InputError(f"sensitivities of {output}: {n} samples cannot fit {int(varying.sum())} parameters "
                         f"(need at least {int(varying.sum()) + 2})")
    src = np.zeros(p)
    n_in = int(varying.sum())
    if sy <= NO_SCATTER_RTOL * max(abs(float(y.mean())), np.finfo(float).tiny) or not varying.any():
        return Sensitivity(output, tuple(names), src, 0.0, n, n_inputs=n_in, no_scatter=True)
    z = (x[:, varying] - x[:, varying].mean(axis=0)) / sx[varying]
    yz = (y - y.mean()) / sy
    coef, *_ = np.linalg.lstsq(z, yz, rcond=None)
    src[varying] = coef
    resid = yz - z @ coef
    r2 = 1.0 - float(resid @ resid) / float(yz @ yz)
    return Sensitivity(output, tuple(names), src, r2, n, n_inputs=n_in)


@dataclass(frozen=True, slots=True)
class OutputSummary:
    """Statistics of one output over the evaluated samples (units of the column).

    ``n`` counts the samples where the output exists (a censored transition counts, at its
    bound); ``n_evaluated`` the samples whose gripper evaluated: ``n < n_evaluated`` makes the
    statistics conditional on a selection (:attr:`conditional`).  ``n_censored`` samples are
    lower bounds (transition I of a censored disk); ``bounded`` says which of ``p05``, ``median``,
    ``p95`` is then only a lower bound (module notes); ``mean`` is one whenever ``n_censored``.
    ``sensitivity`` is None with too few samples for the regression.
    """

    name: str
    n: int
    mean: float
    std: float
    p05: float
    median: float
    p95: float
    sensitivity: Sensitivity | None
    n_evaluated: int = 0
    n_censored: int = 0
    bounded: tuple[bool, bool, bool] = (False, False, False)
    #: why samples are missing (reason kind -> count), for a conditional output
    missing: dict[str, int] = field(default_factory=dict)

    @property
    def conditional(self) -> bool:
        """The output is missing on some evaluated samples: its statistics hold for a selection."""
        return 0 < self.n < self.n_evaluated


@dataclass(frozen=True, slots=True)
class StudySummary:
    """A study's summary: sample counts, failures by error type (with one example message each),
    per-disk failures and censoring, per-output statistics."""

    n_samples: int
    n_failed: int
    failures: dict[str, int]
    outputs: tuple[OutputSummary, ...]
    failure_examples: dict[str, str] = field(default_factory=dict)
    #: samples the variance shares need (MIN_SAMPLES_PER_INPUT per varying input); 0: not known
    samples_needed: int = 0
    #: per disk label: (censored count, failures by error type, one example message per type)
    disks: dict[str, tuple[int, dict[str, int], dict[str, str]]] = field(default_factory=dict)

    def output(self, name: str) -> OutputSummary:
        """The summary of output column ``name``."""
        for o in self.outputs:
            if o.name == name:
                return o
        raise InputError(f"study summary has no output {name!r}; outputs: {[o.name for o in self.outputs]}")

    def lines(self, top: int = 3) -> list[str]:
        """A plain-text rendering: per disk its failures and censored samples, one line per output
        (n of the evaluated samples, conditional outputs marked, lower bounds as ">=", variance
        shares where the samples suffice); the outputs no sample gives on one line."""
        out = [f"{self.n_samples} samples, {self.n_failed} failed (the gripper itself: no output)"]
        out += [f"  failed: {count} x {kind} (e.g. {self.failure_examples.get(kind, kind)[:160]})"
                for kind, count in self.failures.items()]
        for lab, (censored, fails, examples) in self.disks.items():
            if censored:
                out.append(f"  {lab}: {censored} censored (one finger touched, the other not within the travel left: "
                           "transition I counted at that travel, a lower bound)")
            for kind, count in fails.items():
                out.append(f"  {lab}: {count} failed on this disk alone, {kind} (e.g. {examples.get(kind, kind)[:140]}); "
                           "their other outputs are kept")
        evaluated = self.n_samples - self.n_failed
        for o in self.outputs:
            if o.n == 0:
                continue  # no statistics: named below, never printed as "median nan"
            scale, unit = _display(o.name)
            ge = [">= " if b else "" for b in o.bounded]
            line = (f"  {o.name}: median {ge[1]}{o.median * scale:.4g} {unit} (5-95 %: {ge[0]}{o.p05 * scale:.4g} .. "
                    f"{ge[2]}{o.p95 * scale:.4g}), n = {o.n} of {evaluated}")
            if o.n_censored:
                line += f" ({o.n_censored} censored = {o.n_censored / o.n:.0%}, at their lower bound)"
            if o.conditional:
                why = ", ".join(f"{c} x {k}" for k, c in o.missing.items())
                line += (f"; CONDITIONAL: only the {o.n} samples where it exists ({evaluated - o.n} missing"
                         + (f": {why}" if why else "") + "), a selection the tolerances make")
            line += self._sensitivity_text(o, top)
            out.append(line)
        if self.samples_needed and any(o.n and (o.sensitivity is None or
                                                (not o.sensitivity.reliable and not o.sensitivity.no_scatter))
                                       for o in self.outputs):
            # never a promised column left blank without a word: too few samples for trustworthy shares
            out.append(f"  variance shares withheld where n < {self.samples_needed} ({MIN_SAMPLES_PER_INPUT} samples per "
                       "varying input, Harrell 2015 sec. 4.4; below it R2 is inflated and the shares follow the "
                       "seed): run more --samples")
        missing = [o.name for o in self.outputs if o.n == 0]
        if missing and self.n_failed < self.n_samples:
            out.append(f"  no sample gives {', '.join(missing)}: no statistics")
        return out

    @staticmethod
    def _sensitivity_text(o: OutputSummary, top: int) -> str:
        sens = o.sensitivity
        if sens is None:
            return ""
        if sens.no_scatter:
            return "; no scatter (every sample gives the same value: nothing to apportion)"
        fit = f"R2 {sens.r2:.2f} (adjusted {sens.adjusted_r2:.2f})"
        if not sens.reliable:
            return f"; {fit}; shares withheld (n = {sens.n} < {sens.samples_needed})"
        if sens.selected:
            effects = list(sens.grouped().items())[:top]
            return (f"; {fit}; standardized effects |SRC| (not variance shares: the output exists on {sens.n} of "
                    f"{o.n_evaluated} samples, a selection the tolerances make): "
                    + ", ".join(f"{g} {v:.2f}" for g, v in effects))
        shares = list(sens.grouped().items())[:top]
        text = f"; {fit}: " + ", ".join(f"{g} {v:.0%}" for g, v in shares)
        if sens.shares_disagree:
            text += (f" [shares sum to {sens.share_sum:.0%}, not R2 {sens.r2:.0%}: the inputs correlate in this "
                     "sample; rough shares only]")
        return text


def _display(name: str) -> tuple[float, str]:
    if name.endswith("_n_per_m"):
        return 1.0, "N/m"
    if name.endswith("_m"):
        return 1e3, "mm"
    return 1.0, ""


def _kind(reason: str) -> str:
    return str(reason).split(":", 1)[0]


def _count_kinds(reasons: np.ndarray) -> tuple[dict[str, int], dict[str, str]]:
    counts: dict[str, int] = {}
    examples: dict[str, str] = {}
    for r in reasons:
        kind = _kind(r)
        counts[kind] = counts.get(kind, 0) + 1
        examples.setdefault(kind, str(r))
    return dict(sorted(counts.items(), key=lambda kv: -kv[1])), examples


def bounded_quantiles(values: np.ndarray, censored: np.ndarray) -> tuple[np.ndarray, tuple[bool, bool, bool]]:
    """5/50/95 % quantiles of ``values`` with the ``censored`` ones at their lower bound, and which
    of the three are only lower bounds.

    A quantile (numpy's linear rule, order statistics ``floor`` and ``ceil`` of (n-1) q) is exact
    when every censored bound lies strictly above the higher of its order statistics: raising a
    censored value then moves it further above and leaves both order statistics unchanged.
    """
    q = np.percentile(values, [5, 50, 95])
    if not censored.any():
        return q, (False, False, False)
    ordered = np.sort(values)
    low_bound = float(values[censored].min())
    flags = []
    for frac in (0.05, 0.5, 0.95):
        k = int(np.ceil((values.size - 1) * frac))
        flags.append(not low_bound > ordered[k])
    return q, (flags[0], flags[1], flags[2])


def summarize(columns: Mapping[str, np.ndarray], parameters: Sequence[str], outputs: Sequence[str],
              diameters: Sequence[float]) -> StudySummary:
    """Summarize a study table read as columns (:func:`sensgrip.studies.table.read_columns`).

    Parameters
    ----------
    columns : dict of str to array
        At least ``status``, ``reason``, the parameters and outputs (and the proximal onsets
        for the signed transition of the sensitivities, each disk's ``status_D``, ``reason_D``
        and ``transition_i_censored_D_m`` where present, module notes).
    parameters, outputs : sequence of str
        Perturbation and output column names (``transition_i_censored_D_m`` is folded into
        ``transition_i_D_m``, never summarized on its own).
    diameters : sequence of float
        The study's disks [m] (to find each transition's onsets and each disk's status).
    """
    status = np.asarray(columns["status"])
    ok = status == STATUS_OK
    n_total, n_failed = int(status.size), int((~ok).sum())
    del status
    failures, examples = _count_kinds(np.asarray(columns["reason"])[~ok])
    x_all = np.column_stack([np.asarray(columns[p], dtype=float) for p in parameters]) if parameters else None
    n_inputs = int(np.count_nonzero(x_all[ok].std(axis=0) > 0)) if x_all is not None and ok.any() else 0
    needed = MIN_SAMPLES_PER_INPUT * n_inputs
    labels = [disk_label(d) for d in diameters]
    disk_status = {lab: np.asarray(columns[f"status_{lab}"]) for lab in labels if f"status_{lab}" in columns}
    disk_reason = {lab: np.asarray(columns[f"reason_{lab}"]) for lab in disk_status if f"reason_{lab}" in columns}
    disks: dict[str, tuple[int, dict[str, int], dict[str, str]]] = {}
    for lab, st in disk_status.items():
        failed_here = ok & (st == DISK_FAILED)
        counts, ex = _count_kinds(disk_reason[lab][failed_here]) if lab in disk_reason else ({}, {})
        disks[lab] = (int(np.count_nonzero(ok & (st == DISK_CENSORED))), counts, ex)
    signed = {f"transition_i_{lab}_m": (f"x_prox_l_{lab}_m", f"x_prox_r_{lab}_m") for lab in labels}
    summaries = []
    for name in outputs:
        if name.startswith("transition_i_censored_"):
            continue  # folded into transition_i_D_m (its lower bounds)
        y = np.asarray(columns[name], dtype=float)
        exact = ok & np.isfinite(y)
        censored = np.zeros_like(exact)
        values = y.copy()
        bound_col = name.replace("transition_i_", "transition_i_censored_") if name in signed else None
        if bound_col is not None and bound_col in columns:
            bound = np.asarray(columns[bound_col], dtype=float)
            censored = ok & ~exact & np.isfinite(bound)
            values = np.where(censored, bound, y)
        use = exact | censored
        lab = next((lb for lb in labels if name.endswith(f"_{lb}_m") or name.endswith(f"_{lb}_n_per_m")), None)
        missing: dict[str, int] = {}
        if lab in disk_reason:
            lost = ok & ~use
            missing, _ = _count_kinds(np.where(disk_reason[lab][lost] == "", "does not occur", disk_reason[lab][lost]))
        if not use.any():
            summaries.append(OutputSummary(name, 0, *([float("nan")] * 5), None, int(ok.sum())))
            continue
        v = values[use]
        (p05, med, p95), bounded = bounded_quantiles(v, censored[use])
        sens = None
        target, target_name = y, name
        if name in signed and all(c in columns for c in signed[name]):
            a, b = signed[name]
            target = np.asarray(columns[a], dtype=float) - np.asarray(columns[b], dtype=float)
            target_name = name.replace("transition_i_", "transition_i_signed_")
        if x_all is not None:
            # the regression sees exact values only: a bound is no value (a censored output is then a selection)
            try:
                sens = sensitivities(x_all[exact], parameters, target[exact], target_name)
            except InputError:
                sens = None  # too few samples for the regression: statistics only (module notes)
            else:
                if int(exact.sum()) < int(ok.sum()):
                    sens = dataclasses.replace(sens, selected=True)
        summaries.append(OutputSummary(name, int(use.sum()), float(v.mean()), float(v.std()), float(p05),
                                       float(med), float(p95), sens, int(ok.sum()), int(censored.sum()), bounded,
                                       missing))
    return StudySummary(n_total, n_failed, failures, tuple(summaries), examples, samples_needed=needed, disks=disks)
