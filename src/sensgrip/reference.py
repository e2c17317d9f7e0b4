"""The thesis's published figures, in SI, each with its source: the bar sensgrip is measured against.

One place for every number that the benchmarks, the report and the tests compare with, so a
figure is typed once and cited once.  Values are converted to SI at their definition; the
``published`` string keeps the thesis's own wording and unit.  Where the thesis contradicts
itself the entry says so in ``note`` (the correct value is computed by the code that owns the
physics, e.g. :mod:`sensgrip.report.design_check` for Tables 7 and 9).

Source: J. Korenblik, *Minimal sensing approach of an underactuated flexure based gripper for
agri-food applications*, MSc thesis, University of Twente, 2021.  Section numbers are the
thesis's: "III.x" is the paper's Results (chapter 4), "5.5.x" the mechatronic design chapter.

This module is a leaf (no sensgrip imports beyond :mod:`sensgrip.units`).
"""

from __future__ import annotations

from dataclasses import dataclass

from sensgrip.units import MM

__all__ = ["ThesisFigure", "THESIS", "figure"]


@dataclass(frozen=True, slots=True)
class ThesisFigure:
    """One published number.

    Parameters
    ----------
    value : float or tuple of float
        The value in SI units [unit].
    unit : str
        SI unit of ``value``.
    source : str
        Equation, table, figure or section of the thesis.
    published : str
        The thesis's own wording of the number (its unit, its rounding).
    note : str
        A contradiction or an interpretation, if any.
    """

    value: float | tuple[float, ...]
    unit: str
    source: str
    published: str
    note: str = ""


#: every published figure sensgrip compares with, by key
THESIS: dict[str, ThesisFigure] = {
    # --- kinematics and gripping pose -------------------------------------------------------
    "eq18_slope": ThesisFigure(-0.0221 / MM, "rad/m", "eq 18", "-0.0221 rad/mm",
                               "a regression over the measured onsets, not the model's dtheta_p/dX"),
    "eq18_intercept": ThesisFigure(0.391, "rad", "eq 18", "0.391 rad",
                                   "differs from the as-built theta_p = 0.4 rad of Table 2"),
    "onset_proximal_94": ThesisFigure(1.0 * MM, "m", "III.A, Fig. 11a", "approximately 1 mm"),
    "onset_distal_94": ThesisFigure(3.75 * MM, "m", "III.A, Fig. 11a", "approximately 3.75 mm"),
    "contact_threshold": ThesisFigure(400.0, "N/m", "II.G2, III.E", "400 Nm/rad",
                                      "printed as Nm/rad; a drive stiffness is in N/m by its use"),
    "pose_interval": ThesisFigure(0.2 * MM, "m", "III.D, 5.5.6", "0.2 mm"),
    "stiffness_offset": ThesisFigure(0.20, "-", "III.D", "approximately 20 % above the simulation"),
    "free_stiffness_designed": ThesisFigure(110.0, "N/m", "5.5.3", "110 N/m"),
    "transition_I": ThesisFigure((0.81 * MM, 0.74 * MM, 0.78 * MM), "m", "Table 5 (90, 92, 94 mm)",
                                 "0.81 / 0.74 / 0.78 mm, mean 0.78 mm (experiment); 0.01 mm simulated"),
    "transition_II": ThesisFigure((0.19 * MM, 0.06 * MM, 0.09 * MM), "m", "Table 5 (90, 92, 94 mm)",
                                  "0.19 / 0.06 / 0.09 mm, mean 0.11 mm (experiment); 0.01 mm simulated"),
    "transition_I_mean": ThesisFigure(0.78 * MM, "m", "Table 5", "0.78 mm"),
    "transition_II_mean": ThesisFigure(0.11 * MM, "m", "Table 5", "0.11 mm"),
    # --- repeatability and force --------------------------------------------------------------
    "repeat_spread_x": ThesisFigure(0.018 * MM, "m", "III.A, Fig. 11b", "+-0.018 mm (14 runs, 94 mm)"),
    "repeat_spread_force_04": ThesisFigure(0.0079, "N", "III.A", "+-0.0079 N at 0.4 A (1.01 %)"),
    "force_residual_band": ThesisFigure(0.08, "N", "III.B, Fig. 12; 5.5.5, Fig. 20", "+-0.08 N (2 % of 4 N FS)"),
    "force_full_scale": ThesisFigure(4.0, "N", "II.G1", "approximately 4 N"),
    "calibration_abck": ThesisFigure((0.0017 / MM**2, -0.0484 / MM, 4.9598, 0.6162 / MM),
                                     "N/(A m^2), N/(A m), N/A, N/m", "5.5.5",
                                     "a = 0.0017, b = -0.0484, c = 4.9598, K = 0.6162 (N, A, mm)",
                                     "Table 8's 0 g rows do not satisfy eq 19 with these parameters"),
    "table8_x": ThesisFigure(tuple(v * MM for v in (0.611, 1.410, 3.001, 4.657, 6.152, 7.545, 8.789, 9.991)),
                             "m", "Table 8 (0 g, 0.1-1.4 A)", "0.611 ... 9.991 mm"),
    # --- stiffness estimate -------------------------------------------------------------------
    "fig13_intervals": ThesisFigure((0.05 * MM, 0.1 * MM, 0.5 * MM), "m", "III.C, Fig. 13", "0.05, 0.1, 0.5 mm"),
    "fig13_bands": ThesisFigure((242.0, 95.0, 8.0), "N/m", "III.C, Fig. 13", "242, 95 and 8 N/m (120, 45, 4 %)"),
    # --- object size and contact forces -----------------------------------------------------
    "diameter_error_max": ThesisFigure(0.13 * MM, "m", "III.E, Fig. 15b", "0.13 mm at 93 mm (0.14 %)"),
    "contact_force_proximal_92": ThesisFigure(2.0, "N", "III.F, Fig. 16", "approximately 2 N (+-0.04 N)"),
    "contact_force_distal_92": ThesisFigure(1.4, "N", "III.F, Fig. 16", "approximately 1.4 N (+-0.028 N)"),
    "contact_force_accuracy": ThesisFigure(0.02, "-", "III.F", "2 %", "claimed from the force calibration, never validated"),
    # --- hysteresis and the stage ------------------------------------------------------------
    "release_shift": ThesisFigure((0.5 * MM, 0.05 * MM), "m", "III.H, Fig. 18 (92 mm)",
                                  "approximately 0.5 mm (region I) and 0.05 mm (region II)"),
    "stage_eigenfrequency": ThesisFigure(9.5, "Hz", "5.5.5, Fig. 22", "approximately 9.5 Hz"),
}


def figure(key: str) -> ThesisFigure:
    """Return the published figure ``key``; raise :class:`KeyError` listing the known keys."""
    try:
        return THESIS[key]
    except KeyError:
        raise KeyError(f"no thesis figure {key!r}; known: {', '.join(sorted(THESIS))}") from None
