"""sensgrip.report: checks and reports computed from the lower layers, and their rendering.

* :mod:`~sensgrip.report.design_check` - static design check of a gripper and its flexure stage
  against the thesis tables (:func:`~sensgrip.report.design_check.run_design_check`);
* :mod:`~sensgrip.report.design_results` - its frozen result types;
* :mod:`~sensgrip.report.design_notes` - where the thesis disagrees with its own formulas;
* :mod:`~sensgrip.report.design_render` - text tables and JSON of a check.

Numbers are computed in the check modules and only formatted in the render modules.
"""

from __future__ import annotations

from sensgrip.report.design_check import DesignCheck, check_design, run_design_check
from sensgrip.report.design_render import check_to_dict, format_check

__all__ = ["DesignCheck", "check_design", "check_to_dict", "format_check", "run_design_check"]
