"""Tabular and summary views of a :class:`SweepResult` (numbers only; rendering elsewhere)."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from sensgrip.mechanics.contact import Pose
from sensgrip.mechanics.result import ALL_CONTACTS, EventKind, SweepResult
from sensgrip.units import MM

#: how describe_events words each kind of event
#: deepest intrusion :func:`link_intrusions` ignores [m]: a phalanx edge that shares the contact segment's end
#: point touches the disk there when the contact rolls to that end (the nylon preset on 93 mm after its
#: proximal lift-off, distal-only pose: 1.4e-17 m, rounding); 1 nm is far below any real interference
#: (family P's coupler: 8 mm) and above the solver's rounding of a point's position
INTRUSION_TOLERANCE = 1e-9

EVENT_VERBS = {EventKind.TOUCH: "touches", EventKind.LIFT_OFF: "lifts off", EventKind.LOCK: "locks the slider"}

#: the sweep CSV columns, in order (SI units in the suffixes; see sweep_table)
SWEEP_COLUMNS: tuple[str, ...] = (
    "x_act_m", "f_act_n", "k_drive_n_per_m", "theta_p_rad", "theta_d_rad", "pose", "f_proximal_n", "f_distal_n",
    "theta_p_left_rad", "theta_d_left_rad", "pose_left", "f_proximal_left_n", "f_distal_left_n", "force_controlled",
)


def sweep_table(result: SweepResult) -> dict[str, np.ndarray]:
    """Columns of the sweep CSV (right finger first; ``pose`` is the gripper's pose)."""
    return {
        "x_act_m": result.x,
        "f_act_n": result.force,
        "k_drive_n_per_m": result.stiffness,
        "theta_p_rad": result.theta_p[:, 0],
        "theta_d_rad": result.theta_d[:, 0],
        "pose": result.pose,
        "f_proximal_n": result.contact_force[:, 0, 0],
        "f_distal_n": result.contact_force[:, 0, 1],
        "theta_p_left_rad": result.theta_p[:, 1],
        "theta_d_left_rad": result.theta_d[:, 1],
        "pose_left": result.finger_pose[:, 1],
        "f_proximal_left_n": result.contact_force[:, 1, 0],
        "f_distal_left_n": result.contact_force[:, 1, 1],
        "force_controlled": result.force_controlled.astype(int),
    }


def format_sweep_csv(result: SweepResult) -> str:
    """The sweep as CSV text: a header row of SI column names, one row per slider position.

    Poses are written as ``no_contact``, ``half_contact``, ``full_contact``; a rigid grasp's
    locked rows have ``k_drive_n_per_m = inf`` (exact: the slider cannot move).
    """
    table = sweep_table(result)
    out = io.StringIO()
    out.write(",".join(SWEEP_COLUMNS) + "\n")
    for i in range(result.n):
        cells = []
        for name in SWEEP_COLUMNS:
            v = table[name][i]
            if name in ("pose", "pose_left"):
                cells.append(Pose(int(v)).label)
            elif name == "force_controlled":
                cells.append(str(int(v)))
            else:
                cells.append(repr(float(v)))
        out.write(",".join(cells) + "\n")
    return out.getvalue()


def sweep_summary(result: SweepResult) -> dict[str, Any]:
    """JSON-able summary: design, object, events, and the figures at the end of the sweep."""
    disk = result.disk
    return {
        "design": result.design.name,
        "object": None if disk is None else {
            "diameter_m": disk.diameter, "center_m": list(map(float, disk.centre_xy)),
            "stiffness_n_per_m": disk.stiffness, "rigid": disk.rigid},
        "rows": int(result.n),
        "x_range_m": [float(result.x[0]), float(result.x[-1])],
        "events": [{"x_m": e.x, "force_n": e.force, "finger": e.finger, "contact": str(e.contact), "kind": str(e.kind),
                    "theta_p_rad": e.theta_p, "theta_d_rad": e.theta_d} for e in result.events],
        "final": {"f_act_n": float(result.force[-1]), "pose": Pose(int(result.pose[-1])).label,
                  "f_proximal_n": float(result.contact_force[-1, 0, 0]),
                  "f_distal_n": float(result.contact_force[-1, 0, 1])},
    }


def describe_events(result: SweepResult) -> list[str]:
    """Human-readable lines, one per event of the right finger."""
    lines = []
    for e in result.events:
        if e.finger != "r":
            continue
        what = EVENT_VERBS[e.kind]
        part = "gripper" if e.contact == ALL_CONTACTS else f"{e.contact} phalanx"
        lines.append(f"X = {e.x / MM:8.4f} mm  F = {e.force:7.4f} N  {part} {what} "
                     f"(theta_p = {e.theta_p:.5f} rad, theta_d = {e.theta_d:.5f} rad)")
    return lines


def point_segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] from ``point`` (2,) to the segments ``a``-``b`` (N, 2) each, batched over rows."""
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * d - point, axis=1)


def link_intrusions(result: SweepResult, margin: float = 0.0) -> list[tuple[str, float, float]]:
    """Links (other than the contact surfaces) that pass through the object along the sweep.

    The model treats only the contact segments as touching the object; any other link drawn
    through the disk means the design (or the reconstructed geometry) is not physical in one
    plane.  Returns ``(body@finger, x_first [m], depth [m])`` per offending body, deepest first;
    depths up to :data:`INTRUSION_TOLERANCE` are a shared end point's rounding, not an intrusion.
    """
    disk = result.disk
    if disk is None:
        return []
    design = result.design
    centre = disk.centre_xy
    contact_pairs = {(c.body, c.start, c.end) for c in design.contacts}
    names = result.point_names
    out = []
    for finger in ("r", "l"):
        for body, pts in design.bodies.items():
            worst, x_first = 0.0, None
            for a, b in zip(pts, pts[1:] + pts[:1] if len(pts) > 2 else pts[1:]):
                pa, pb = design.points[a], design.points[b]
                if (body, pa, pb) in contact_pairs or (body, pb, pa) in contact_pairs:
                    continue
                p = result.points[:, names.index(f"{a}@{body}.{finger}")]
                q = result.points[:, names.index(f"{b}@{body}.{finger}")]
                depth = disk.radius + margin - point_segment_distance(centre, p, q)
                if np.any(depth > INTRUSION_TOLERANCE):
                    k = int(np.argmax(depth > INTRUSION_TOLERANCE))
                    if depth.max() > worst:
                        worst = float(depth.max())
                        x_first = float(result.x[k])
            if x_first is not None:
                out.append((f"{body}@{finger}", x_first, worst))
    return sorted(out, key=lambda item: -item[2])
