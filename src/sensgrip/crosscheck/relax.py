"""MuJoCo's own dynamics relaxed to rest at each slider position: accuracy against run time.

This is how one would answer the gripper's statics with MuJoCo as a simulator (issue 8 §2 asks
what that costs at matched accuracy): the model of :func:`~sensgrip.crosscheck.mjcf.build_mjcf`
with MuJoCo's soft loop closures and soft frictionless contact, no gravity, viscous damping on
every joint, and the slider driven by a position servo.  For each slider target the servo's
set-point moves there and ``mj_step`` runs until every joint velocity is below
``settle_velocity`` and every generalised force imbalance ``|M qacc|`` below ``settle_force``
(a velocity test alone stops on the swing of a stiff mode); the actuator force is then read
from ``actuator_force`` and the slider position from the slide joint's ``qpos`` (never from
the control: the servo lags by F / kp).

Errors, and what sets them
--------------------------
* Soft constraints: a MuJoCo constraint carries force only while violated, by an amount set by
  its reference time constant (``solref``, here ``2 dt``, the smallest MuJoCo accepts) and its
  impedance (``solimp``, here 0.9999, near-hard).  The violation, and with it the force bias,
  scales with ``dt^2``; :func:`extrapolate_dt2` removes the leading term from runs at ``dt``
  and ``2 dt`` (Richardson), shifting the coarse run to the fine run's slider positions with
  the coarse run's own force slope.
* Settling: a run stopped early leaves the force imbalance ``M qacc`` and the damping forces
  in the reading; ``settle_force`` and ``settle_velocity`` bound them.
* A servo far stiffer than the contact makes the contact chatter; ``SERVO_KP`` is two orders
  above the drive stiffness (~1e2 N/m) and far below the constraint stiffness.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from sensgrip.crosscheck.mjcf import LINK_MASS, build_mjcf
from sensgrip.crosscheck.runtime import require_mujoco
from sensgrip.design.model import GripperDesign
from sensgrip.errors import ConvergenceError, InputError
from sensgrip.units import MM
from sensgrip.validation import require_integer, require_positive

#: slider servo gain [N/m]: well above the drive stiffness (1e2 N/m, thesis III.D) so the servo
#: lag stays small, well below the near-hard constraints so the contact does not chatter
SERVO_KP = 2e4
#: hinge damping [N m s/rad]: about critical for the slowest finger mode (hinge stiffness
#: ~0.04 N m/rad against ~1e-5 kg m^2 of link inertia)
DAMPING = 1e-3
#: slide damping [N s/m]: critical for the servo on the slider's mass, 2 sqrt(kp m); an
#: undamped servo rings at sqrt(kp / m) ~ 1.4 krad/s and a velocity test then stops on a
#: swing whose force amplitude is sqrt(kp m) v
SLIDE_DAMPING = 2.0 * (SERVO_KP * LINK_MASS) ** 0.5
#: impedance of MuJoCo's soft constraints (dmin = dmax, width [m]); 0.9999 is MuJoCo's hardest
SOLIMP = (0.9999, 0.9999, 0.001)
#: reference time constant in time steps (MuJoCo refuses less than 2 without disabling refsafe)
TIMECONST_STEPS = 2.0
#: steps always taken after a set-point move before settling is tested
MIN_STEPS = 10
#: steps per mj_step call between settling tests (MuJoCo loops in C; the test costs Python time)
CHECK_EVERY = 5


@dataclass(frozen=True, slots=True)
class RelaxSweep:
    """A relaxed MuJoCo sweep.

    Attributes
    ----------
    x : ndarray (N,)
        Slide joint positions at rest [m].
    force : ndarray (N,)
        Actuator force at rest [N].
    contact_force : ndarray (N, n_contacts)
        Normal contact force per capsule (MjcfModel.contacts order) [N].
    steps : int
        mj_step calls in total.
    seconds : float
        Wall time of the stepping [s].
    timestep : float
        Integration step [s].
    """

    x: np.ndarray
    force: np.ndarray
    contact_force: np.ndarray
    steps: int
    seconds: float
    timestep: float


def relax_sweep(design: GripperDesign, x_targets: np.ndarray, disk_center: tuple[float, float] | None = None,
                disk_radius: float | None = None, *, timestep: float = 1e-4, settle_velocity: float = 1e-8,
                settle_force: float = 1e-8, max_steps: int = 200_000, check_every: int = CHECK_EVERY,
                joint_damping: float = DAMPING, slide_damping: float = SLIDE_DAMPING,
                options: dict[str, object] | None = None) -> RelaxSweep:
    """Relax MuJoCo's dynamics to rest at each slider set-point.

    Parameters
    ----------
    design : GripperDesign
    x_targets : array (N,)
        Servo set-points [m], increasing.
    disk_center, disk_radius : tuple of float, float, or None
        The disk [m]; None for no object.
    timestep : float
        Integration step dt [s]; the constraint time constant is ``2 dt``.
    settle_velocity : float
        A set-point counts as settled when every joint velocity is below this [rad/s, m/s] ...
    settle_force : float
        ... and every generalised force imbalance ``|M qacc|`` below this [N m, N].
    max_steps : int
        Steps allowed per set-point.
    check_every : int
        Steps per ``mj_step`` call between settling tests (:data:`CHECK_EVERY`).
    joint_damping, slide_damping : float
        Viscous damping of the hinges [N m s/rad] and of the slide joint [N s/m]
        (:data:`DAMPING`, :data:`SLIDE_DAMPING`).
    options : dict or None
        Attributes of MuJoCo's ``mjOption`` set on the compiled model (e.g. ``{"integrator":
        mujoco.mjtIntegrator.mjINT_EULER, "iterations": 20}``), for tuning MuJoCo to its best
        settings (``benchmarks/run.py``); None keeps the model's (implicitfast, MuJoCo's defaults).

    Raises
    ------
    MissingDependencyError
        MuJoCo is not installed.
    ConvergenceError
        A set-point did not settle within ``max_steps``.
    """
    mujoco = require_mujoco()
    owner = "relax_sweep"
    require_positive(owner, "timestep", timestep, "s")
    require_positive(owner, "settle_velocity", settle_velocity, "rad/s")
    require_positive(owner, "settle_force", settle_force, "N")
    max_steps = require_integer(owner, "max_steps", max_steps, low=MIN_STEPS + 1)
    check_every = require_integer(owner, "check_every", check_every, low=1)
    x_targets = np.asarray(x_targets, dtype=float)
    if x_targets.ndim != 1 or x_targets.size == 0 or not np.all(np.isfinite(x_targets)):
        raise InputError(f"{owner}: x_targets must be a non-empty 1-D array of finite slider positions [m]")
    mjcf = build_mjcf(design, disk_center, disk_radius, contact_margin=0.0, contact_gap=0.0, servo_kp=SERVO_KP,
                      joint_damping=joint_damping, slide_damping=slide_damping, timestep=timestep,
                      solref=(TIMECONST_STEPS * timestep, 1.0), solimp=SOLIMP)
    model = mujoco.MjModel.from_xml_string(mjcf.xml)
    for name, value in (options or {}).items():
        if not hasattr(model.opt, name):
            raise InputError(f"{owner}: options: MuJoCo's mjOption has no attribute {name!r}")
        setattr(model.opt, name, value)
    data = mujoco.MjData(model)
    slide = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, mjcf.slide_joint)]
    act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.actuator)
    geom_to_contact = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, c.geom): j
                       for j, c in enumerate(mjcf.contacts)}
    wrench = np.zeros(6)
    imbalance = np.zeros(model.nv)
    xs, fs, cfs = [], [], []
    steps = 0
    t0 = time.perf_counter()
    for target in x_targets:
        data.ctrl[act] = target
        k = 0
        while k < max_steps:
            mujoco.mj_step(model, data, nstep=check_every)
            k += check_every
            if k >= MIN_STEPS and np.max(np.abs(data.qvel)) < settle_velocity:
                mujoco.mj_mulM(model, data, imbalance, data.qacc)
                if np.max(np.abs(imbalance)) < settle_force:
                    break
        else:
            raise ConvergenceError(f"MuJoCo relaxation of {design.name!r}: set-point X = {target / MM:.6g} mm did not "
                                   f"settle (velocity {settle_velocity:.3g}, force {settle_force:.3g}) in "
                                   f"{max_steps} steps of {timestep:.3g} s")
        steps += k
        xs.append(float(data.qpos[slide]))
        fs.append(float(data.actuator_force[act]))
        cf = np.zeros(len(mjcf.contacts))
        for i, con in enumerate(data.contact[:data.ncon]):
            j = geom_to_contact.get(con.geom1, geom_to_contact.get(con.geom2))
            if j is not None and con.efc_address >= 0:
                mujoco.mj_contactForce(model, data, i, wrench)
                cf[j] += wrench[0]  # normal component, in the contact frame
        cfs.append(cf)
    seconds = time.perf_counter() - t0
    return RelaxSweep(x=np.array(xs), force=np.array(fs), contact_force=np.array(cfs).reshape(len(xs), -1),
                      steps=steps, seconds=seconds, timestep=timestep)


def extrapolate_dt2(fine: RelaxSweep, coarse: RelaxSweep) -> RelaxSweep:
    """Richardson extrapolation of two relaxed sweeps at dt and 2 dt to dt -> 0 (bias ~ dt^2).

    The two runs rest at slightly different slider positions (the servo lag differs with the
    force bias), so the coarse force is first moved to the fine run's positions along the
    coarse run's own force slope (a finite difference of its neighbouring rows), then
    ``F = (4 F_fine - F_coarse) / 3``.  The result's cost is both runs'.

    Raises
    ------
    InputError
        The runs do not have the same set-points or a 2:1 step ratio.
    """
    if fine.x.size != coarse.x.size or fine.x.size < 2:
        raise InputError(f"extrapolate_dt2: the runs must share their set-points, got {fine.x.size} and "
                         f"{coarse.x.size} rows")
    if not np.isclose(coarse.timestep, 2.0 * fine.timestep, rtol=1e-12):
        raise InputError(f"extrapolate_dt2: the coarse step must be twice the fine one, got {coarse.timestep!r} "
                         f"and {fine.timestep!r} s")
    slope = np.gradient(coarse.force, coarse.x)
    f_coarse = coarse.force + slope * (fine.x - coarse.x)
    c_slope = np.gradient(coarse.contact_force, coarse.x, axis=0)
    c_coarse = coarse.contact_force + c_slope * (fine.x - coarse.x)[:, None]
    return RelaxSweep(x=fine.x, force=(4.0 * fine.force - f_coarse) / 3.0,
                      contact_force=(4.0 * fine.contact_force - c_coarse) / 3.0, steps=fine.steps + coarse.steps,
                      seconds=fine.seconds + coarse.seconds, timestep=fine.timestep)
