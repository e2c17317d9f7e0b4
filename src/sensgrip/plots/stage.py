"""Figures of the bare stage: the chirp frequency response (thesis Fig. 22) and the voltage step (Figs. 7-8).

Functions take the data and an optional axes, draw, and return the artists; they never show.
Axes are in display units (Hz, um/A, A, K); the data stay SI.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensgrip.estimation.frf import EXCITATION_FLOOR, FrequencyResponse, SecondOrderFit
from sensgrip.io.log import Log

__all__ = ["plot_frf", "plot_voltage_step"]

#: displacement per current in um/A
_UM_PER_A = 1e6


def _axes(ax: Any, n: int, figsize: tuple[float, float]) -> tuple[Any, tuple[Any, ...]]:
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, layout="constrained")
        axes = tuple(fig.subplots(n, 1, sharex=True)) if n > 1 else (fig.subplots(),)
        return fig, axes
    axes = tuple(ax) if isinstance(ax, (list, tuple)) else (ax,)
    if len(axes) != n:
        raise ValueError(f"ax must be {n} axes, got {len(axes)}")
    return axes[0].figure, axes


def plot_frf(frf: FrequencyResponse, fit: SecondOrderFit | None = None, ax: Any = None, *,
             thesis_hz: float | None = None, f_range: tuple[float, float] | None = None) -> dict[str, Any]:
    """Magnitude and phase of a chirp FRF, the fitted mass-spring-damper and the thesis's eigenfrequency.

    Parameters
    ----------
    frf : FrequencyResponse
        From :func:`sensgrip.estimation.frf.estimate_frf` (input current, output X).
    fit : SecondOrderFit, optional
        Drawn over the estimate.
    ax : two Axes, optional
        Magnitude and phase axes; new ones when omitted.
    thesis_hz : float, optional
        The thesis's eigenfrequency [Hz], marked on both axes.
    f_range : (float, float), optional
        Frequencies drawn [Hz], e.g. the chirp's sweep; default 0.5 Hz to Nyquist.

    Returns
    -------
    dict
        ``figure``, ``axes``, ``estimate`` (two lines), ``fit`` (two lines or empty), ``thesis`` (lines).
    """
    fig, (ax_m, ax_p) = _axes(ax, 2, (7.0, 5.0))
    f = frf.frequency
    # the excited band only: outside it the estimate is noise (and thousands of points to draw)
    lo, hi = f_range if f_range is not None else (0.5, float(f[-1]))
    excited = frf.input_power >= EXCITATION_FLOOR * float(np.max(frf.input_power))  # as the fit reads it
    band = (f >= lo) & (f <= hi) & (frf.coherence > 0.5) & excited
    est = [ax_m.semilogy(f[band], np.abs(frf.response[band]) * _UM_PER_A, ".", ms=2.5, color="tab:blue",
                         label="estimate (H1, excited, coherence > 0.5)")[0],
           ax_p.plot(f[band], np.degrees(np.unwrap(np.angle(frf.response[band]))), ".", ms=2.5, color="tab:blue")[0]]
    fitted = []
    if fit is not None:
        h = fit.response(f[band])
        fitted = [ax_m.semilogy(f[band], np.abs(h) * _UM_PER_A, color="k", lw=1.2,
                                label=f"fit: {fit.eigenfrequency_hz:.2f} Hz, zeta = {fit.damping_ratio:.3f}")[0],
                  ax_p.plot(f[band], np.degrees(np.unwrap(np.angle(h))), color="k", lw=1.2)[0]]
    marks = []
    if thesis_hz is not None:
        marks = [a.axvline(thesis_hz, color="tab:red", ls="--", lw=1.0,
                           label=f"thesis {thesis_hz:g} Hz" if a is ax_m else None) for a in (ax_m, ax_p)]
    ax_m.set_ylabel("|X / I| [um/A]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.set_title("bare stage: current to slider position")
    ax_m.legend(loc="lower left", fontsize=8)
    for a in (ax_m, ax_p):
        a.grid(True, lw=0.3)
    return {"figure": fig, "axes": (ax_m, ax_p), "estimate": est, "fit": fitted, "thesis": marks}


def plot_voltage_step(log: Log, ax: Any = None, *, thesis_peak: float | None = None,
                      show_temperature: bool = True) -> dict[str, Any]:
    """Coil current of a voltage step (Fig. 7) and the coil's temperature rise (Fig. 8, twin truth).

    Parameters
    ----------
    log : Log
        A voltage-step log (``i_vcm_a``; ``true_temp_coil_c`` for the temperature).
    ax : Axes, optional
        Current axes (the temperature goes on a twin axis).
    thesis_peak : float, optional
        The thesis's current peak [A], marked.
    show_temperature : bool
        Draw the true coil temperature (a twin log only).

    Returns
    -------
    dict
        ``figure``, ``ax``, ``current``, ``temperature`` (line or None), ``thesis`` (line or None).
    """
    fig, (ax_i,) = _axes(ax, 1, (7.0, 3.6))
    t, i = log.time, log.channel("i_vcm_a")
    (h_i,) = ax_i.plot(t, i, color="tab:blue", lw=1.4, label="coil current (measured)")
    h_th = None
    if thesis_peak is not None:
        h_th = ax_i.axhline(thesis_peak, color="tab:red", ls="--", lw=1.0, label=f"thesis peak {thesis_peak:g} A")
    h_t = None
    if show_temperature and "true_temp_coil_c" in log.ground_truth_names:
        ax_t = ax_i.twinx()
        temp = log.ground_truth("true_temp_coil_c")
        (h_t,) = ax_t.plot(t, temp - temp[0], color="tab:orange", lw=1.2, ls="-.",
                           label="coil temperature rise (twin truth)")
        ax_t.set_ylabel("temperature rise [K]")
        lines = [h for h in (h_i, h_th, h_t) if h is not None]
        ax_i.legend(lines, [str(h.get_label()) for h in lines], loc="center right", fontsize=8)
    else:
        ax_i.legend(loc="center right", fontsize=8)
    ax_i.set_xlabel("time [s]")
    ax_i.set_ylabel("current [A]")
    ax_i.set_title("10.7 V step on the unloaded VCM: the coil warms, R rises, I falls")
    ax_i.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax_i, "current": h_i, "temperature": h_t, "thesis": h_th}
