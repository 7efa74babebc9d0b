"""Pointing and gaze gestures: mink differential IK for the arms, closed form for the head.

Pointing puts the hand site's +x axis (guide_sim.names.HAND_SITE) on the line from the
fingertip to the target. The task has two degrees of freedom (azimuth, elevation) and the arm
six, so the remaining four are given to a posture task that prefers a natural pose: upper arm
not rotated, elbow bent ~25 degrees, wrist straight. The arm on the target's side of the robot
(sign of the target's y in the base frame) points; every other degree of freedom (base, head,
other arm, visitor) is frozen exactly with a DofFreezingTask passed as an equality constraint;
the arm keeps GestureParams.body_clearance from the rest of the robot's body (a mink
CollisionAvoidanceLimit between the geoms the arm moves and the torso, base and head).

IK is warm-started from the arm's current joint angles and iterated a few times (each mink step
is a Gauss-Newton step of the look-at task under joint-limit and step-size constraints), and
the best iterate is kept, the warm start included: for a target no pose can point at (a point
against the robot's own body) the iterations wander, and a re-solve must not send the arm to a
pose that points worse than the one it holds; an iteration whose QP has no solution ends the
iterations the same way. The QP objects (tasks, limits, freezing constraints) are built once
in ``GestureSolver.__init__``, which refuses (GuideSimError) a robot whose joint ranges leave
them no feasible configuration (guide_sim.sim.robot_checks.ik_room_problems).
"""

from __future__ import annotations

import math
from ctypes import c_int
from dataclasses import dataclass

import daqp
import mink
import mujoco
import numpy as np
from mink.solve_ik import _compute_qp_inequalities, _compute_qp_objective

from guide_sim.common.errors import GuideSimError
from guide_sim.common.planar import clip
from guide_sim.perception.rays import norm
from guide_sim.sim import names
from guide_sim.sim.arm.side import lateral_offset, target_side
from guide_sim.sim.names import Side
from guide_sim.sim.params import DEFAULT_GESTURE, GestureParams
from guide_sim.sim.robot import RobotHandle
from guide_sim.sim.robot_checks import ik_room_problems, listed

__all__ = ["DEFAULT_GESTURE", "Gesture", "GestureParams", "GestureSolver", "gaze_error_deg",
           "joint_limit_margin_deg", "lateral_offset", "pointing_error_deg", "target_side"]




@dataclass(frozen=True)
class Gesture:
    """A pointing gesture: which arm, its joint targets and the IK's own residual."""

    arm: Side
    q_arm: np.ndarray
    """Joint targets (6,) [rad], proximal to distal (names.ARM_JOINTS[arm])."""
    ik_error_deg: float
    """Angle between the pointing axis and fingertip->target after IK (forward kinematics)."""
    iterations: int


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """Angle [deg] between two vectors; NaN when either is zero, not finite or too long for
    its norm to be (never a clamped 0: ``min(1.0, nan)`` is 1.0)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        norms = norm(u) * norm(v)
        c = float(np.dot(u, v)) / norms if math.isfinite(norms) and norms > 0.0 else math.nan
    if not math.isfinite(c):
        return math.nan
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def pointing_error_deg(model: mujoco.MjModel, data: mujoco.MjData, side: Side,
                       target_xyz: np.ndarray) -> float:
    """Angle [deg] between ``side``'s pointing axis and the line fingertip -> target.

    Uses data.site_xpos / site_xmat, so kinematics must be current (after mj_step,
    mj_forward or mj_kinematics).
    """
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.HAND_SITE[side])
    axis = data.site_xmat[i].reshape(3, 3)[:, 0]
    return _angle_deg(axis, np.asarray(target_xyz, dtype=float) - data.site_xpos[i])


def gaze_error_deg(model: mujoco.MjModel, data: mujoco.MjData, target_xyz: np.ndarray) -> float:
    """Angle [deg] between the head's gaze axis and the line gaze site -> target."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.GAZE_SITE)
    axis = data.site_xmat[i].reshape(3, 3)[:, 0]
    return _angle_deg(axis, np.asarray(target_xyz, dtype=float) - data.site_xpos[i])


def joint_limit_margin_deg(model: mujoco.MjModel, qpos: np.ndarray, side: Side) -> float:
    """Smallest distance [deg] of ``side``'s arm joints to their range limits."""
    margins = []
    for n in names.ARM_JOINTS[side]:
        j = model.joint(n)
        q = float(qpos[j.qposadr[0]])
        lo, hi = j.range
        margins.append(min(q - lo, hi - q))
    return math.degrees(min(margins))


def robot_self_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[tuple[str, str]]:
    """Pairs of robot bodies in contact with each other (after mj_collision / mj_forward)."""
    out = []
    for c in data.contact[: data.ncon]:
        b1 = model.body(model.geom_bodyid[c.geom[0]]).name
        b2 = model.body(model.geom_bodyid[c.geom[1]]).name
        if b1.startswith(names.ROBOT_PREFIX) and b2.startswith(names.ROBOT_PREFIX):
            out.append((b1, b2))
    return out


def arm_collision_geoms(model: mujoco.MjModel, side: Side) -> tuple[list[int], list[int]]:
    """(colliding geoms the arm's joints move, the robot's colliding geoms no arm moves): the
    pairs the pointing IK keeps apart, found from the model's tree (no geom names needed)."""
    moved = {s: set() for s in names.SIDES}
    for s in names.SIDES:
        roots = {int(model.joint(n).bodyid[0]) for n in names.ARM_JOINTS[s]}
        for b in range(model.nbody):
            a = b
            while a > 0 and a not in roots:
                a = int(model.body_parentid[a])
            if a > 0:
                moved[s].add(b)
    robot = {b for b in range(model.nbody)
             if model.body(b).name.startswith(names.ROBOT_PREFIX)}
    body = robot - moved["left"] - moved["right"]
    colliding = [g for g in range(model.ngeom)
                 if model.geom_contype[g] or model.geom_conaffinity[g]]
    return ([g for g in colliding if int(model.geom_bodyid[g]) in moved[side]],
            [g for g in colliding if int(model.geom_bodyid[g]) in body])


class GestureSolver:
    """Pointing IK (mink) and head gaze (closed form) for the robot of a scene model."""

    def __init__(self, model: mujoco.MjModel, params: GestureParams = DEFAULT_GESTURE) -> None:
        problems = ik_room_problems(model, params.limit_margin, names.ROBOT_PREFIX)
        if problems:
            raise GuideSimError(f"robot model: the pointing IK has no room in the robot's "
                                f"joint ranges: {listed(problems)} (see docs/robot-model.md)")
        self.model = model
        self.params = params
        self.robot = RobotHandle(model)
        self.configuration = mink.Configuration(model)
        p = params
        self._hand_task = {
            s: mink.LookAtTask(names.HAND_SITE[s], "site", axis=(1.0, 0.0, 0.0),
                               cost=p.pointing_cost)
            for s in names.SIDES
        }
        self._posture = mink.PostureTask(model, cost=p.posture_cost)
        self._posture_q = model.qpos0.copy()
        common: list[mink.Limit] = [
            mink.ConfigurationLimit(model, min_distance_from_limits=p.limit_margin),
            mink.VelocityLimit(model, {n: p.max_step / p.ik_dt
                                       for s in names.SIDES for n in names.ARM_JOINTS[s]}),
        ]
        self._limits: dict[Side, list[mink.Limit]] = {}
        for s in names.SIDES:
            arm, body = arm_collision_geoms(model, s)
            self._limits[s] = common + ([mink.CollisionAvoidanceLimit(
                model, [(arm, body)], minimum_distance_from_collisions=p.body_clearance,
                collision_detection_distance=p.body_clearance + 0.05)] if arm and body else [])
        self._freeze = {}
        self._frozen: dict[Side, tuple[np.ndarray, np.ndarray]] = {}
        for s in names.SIDES:
            moving = set(self.robot.arm_dof_adr(s).tolist())
            freeze = self._freeze[s] = mink.DofFreezingTask(
                model, dof_indices=[i for i in range(model.nv) if i not in moving])
            # the equality constraints' rows, as mink builds them (A dq = b): constant, a
            # selection of the frozen dofs and a zero error whatever the configuration
            self._frozen[s] = (freeze.compute_jacobian(self.configuration),
                               -freeze.gain * freeze.compute_error(self.configuration))
        # joint ranges shrunk by the margin: warm starts are clipped into them so that the
        # QP's limit constraints are feasible
        self._lo = np.full(model.nq, -np.inf)
        self._hi = np.full(model.nq, np.inf)
        for j in range(model.njnt):
            # int(): numpy ints never compare equal to MuJoCo 4's enum members
            if model.jnt_limited[j] and int(model.jnt_type[j]) in (
                    int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                a = model.jnt_qposadr[j]
                self._lo[a] = model.jnt_range[j, 0] + p.limit_margin + 1e-6
                self._hi[a] = model.jnt_range[j, 1] - p.limit_margin - 1e-6
        self._base_body = self.robot.base_body
        self._head_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.HEAD_BODY)
        self._head_limits = tuple(tuple(float(v) for v in model.joint(n).range)
                                  for n in names.HEAD_JOINTS)
        home = model.key(names.HOME_KEYFRAME).qpos
        self._home_arm = {s: home[self.robot.arm_qpos_adr(s)].copy() for s in names.SIDES}

    # --- helpers ----------------------------------------------------------------------------
    def target_side(self, q_current: np.ndarray, target_xyz: np.ndarray) -> Side:
        """"left" if the target is on the robot's left (y > 0 in the base frame), else "right"."""
        x, y, yaw = (float(v) for v in np.asarray(q_current)[self.robot.base_qpos_adr])
        return target_side((x, y, yaw), np.asarray(target_xyz, dtype=float))

    def rest_pose(self, side: Side) -> np.ndarray:
        """Joint targets (6,) [rad] of an arm hanging at rest: GestureParams.rest_pose, or the
        arm's values in the scene's ``home`` keyframe."""
        if self.params.rest_pose is not None:
            return np.array(self.params.rest_pose, dtype=float)
        return self._home_arm[side].copy()

    # --- pointing ---------------------------------------------------------------------------
    def solve_pointing(self, q_current: np.ndarray, target_xyz: np.ndarray,
                       side: Side | None = None) -> Gesture:
        """Arm joint targets that point at ``target_xyz`` (world, [m]) from pose ``q_current``.

        ``q_current`` is the full qpos (nq,) of the scene model; the chosen arm starts from its
        current angles. ``side`` None picks the arm on the target's side.
        """
        p = self.params
        target = np.asarray(target_xyz, dtype=float)
        arm: Side = self.target_side(q_current, target) if side is None else side
        q = np.clip(np.asarray(q_current, dtype=float), self._lo, self._hi)
        cfg = self.configuration
        cfg.update(q)
        task = self._hand_task[arm]
        task.set_target(target)
        self._posture_q[:] = q
        self._posture_q[self.robot.arm_qpos_adr(arm)] = p.natural_pose
        self._posture.set_target(self._posture_q)
        tasks = [task, self._posture]
        site = self.robot.hand_site_id(arm)
        adr = self.robot.arm_qpos_adr(arm)
        err = self._site_error_deg(site, target)
        best_q, best_err = cfg.q[adr].copy(), err
        it = 0
        while it < p.max_iterations and err > p.tolerance_deg:
            v = self._ik_step(tasks, arm)
            if v is None:
                break  # no step from here: the best iterate so far stands
            cfg.integrate_inplace(v, p.ik_dt)
            err = self._site_error_deg(site, target)
            it += 1
            if err < best_err:
                best_q, best_err = cfg.q[adr].copy(), err
        return Gesture(arm=arm, q_arm=best_q, ik_error_deg=best_err, iterations=it)

    def _ik_step(self, tasks: list[mink.Task], arm: Side) -> np.ndarray | None:
        """``mink.solve_ik(configuration, tasks, ik_dt, solver="daqp", damping=...,
        limits=..., constraints=[freeze])`` without its per-call overheads: the same QP
        (mink's objective and inequalities, the freezing rows built once) handed to DAQP as
        qpsolvers' DAQP interface hands it (inequalities then equalities, sense 5 marking
        the equalities), so the same step, bit for bit; None where DAQP finds none
        (mink.NoSolutionFound). Skipped: qpsolvers' problem and solution objects and mink's
        configuration-limit check, which only logs (the warm start is clipped into the
        limits and the QP's limits keep every iterate there)."""
        p, cfg = self.params, self.configuration
        H, c = _compute_qp_objective(cfg, tasks, p.damping)
        G, h = _compute_qp_inequalities(cfg, self._limits[arm], p.ik_dt)
        A, b = self._frozen[arm]
        meq = A.shape[0]
        mineq = 0 if G is None else G.shape[0]
        if mineq:
            assert G is not None and h is not None
            rows = np.empty((mineq + meq, c.size))
            rows[:mineq], rows[mineq:] = G, A
            upper = np.empty(mineq + meq)
            upper[:mineq], upper[mineq:] = h, b
        else:
            rows, upper = A, b
        sense = np.zeros(mineq + meq, dtype=c_int)
        sense[mineq:] = 5
        x, _, exitflag, _ = daqp.solve(H, c, rows, upper, np.full(mineq + meq, -1e30), sense,
                                       primal_start=None)
        if exitflag <= 0:
            return None
        v: np.ndarray = x / p.ik_dt
        return v

    def _site_error_deg(self, site: int, target: np.ndarray) -> float:
        d = self.configuration.data
        return _angle_deg(d.site_xmat[site].reshape(3, 3)[:, 0], target - d.site_xpos[site])

    # --- gaze -------------------------------------------------------------------------------
    def solve_gaze(self, q_current: np.ndarray, target_xyz: np.ndarray) -> tuple[float, float]:
        """Head (pan, tilt) [rad] looking at ``target_xyz``, clipped to the head's range.

        Exact inside the range: the pan and tilt axes intersect at the head body's origin and
        the gaze line passes through it (see guide_sim/data/models/robot.xml).
        """
        cfg = self.configuration
        cfg.update(np.asarray(q_current, dtype=float))
        return self.gaze_angles(cfg.data, target_xyz)

    def gaze_angles(self, d: mujoco.MjData, target_xyz: np.ndarray) -> tuple[float, float]:
        """:meth:`solve_gaze` from ``d``'s kinematics as they are (after mj_step: the state at
        the start of the last step), without recomputing them: the closed loop's per-tick gaze.
        """
        # on floats read once (every control period): the same operations on the same values
        base = d.xmat[self._base_body]
        yaw = math.atan2(float(base[3]), float(base[0]))
        r0, r1, r2 = (np.asarray(target_xyz, dtype=float) - d.xpos[self._head_body]).tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        dx = c * r0 + s * r1
        dy = -s * r0 + c * r1
        pan = math.atan2(dy, dx)
        tilt = math.atan2(r2, math.hypot(dx, dy))
        (pan_lo, pan_hi), (tilt_lo, tilt_hi) = self._head_limits
        return float(clip(pan, pan_lo, pan_hi)), float(clip(tilt, tilt_lo, tilt_hi))
