"""One pointing gesture in physics, from the robot's start pose with the arms at rest, measured
in the simulated state: `guide-sim gesture` runs one, the gesture bench a sweep.

The gesture is executed by the closed loop's plant (guide_sim.sim.plants.mujoco_plant.MujocoPlant):
its solver (mink) solves the pointing, its servo loop moves the arm's and the head's servo
targets along minimum-jerk profiles of GestureParams.gesture_duration, commanded every physics
step, re-aims the head as the base turns and counts the robot's self-contacts; its base
controller holds the start heading (the arm's swing pushes the base; unheld, it would turn by
a degree or two). The runner only measures, after every physics step, and judges whether the
measurement can be trusted: a gesture whose physics diverged or gave way, whose robot has a
servo unstable at the physics step, or whose kinematics are not finite is invalid (the
fields of MEASURED null), as a trial whose physics diverged is.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from guide_sim.scene import Scene
from guide_sim.sim import names
from guide_sim.sim.arm.gestures import (
    DEFAULT_GESTURE,
    GestureParams,
    gaze_error_deg,
    joint_limit_margin_deg,
    pointing_error_deg,
)
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.names import Side
from guide_sim.sim.plants.mujoco_plant import CONTROL_DT, MujocoPlant
from guide_sim.sim.plants.stability import PhysicsDivergedError
from guide_sim.sim.robot_checks import unstable_servos
from guide_sim.sim.world import DEFAULT_PARAMS, WorldParams

StateObserver = Callable[[float, mujoco.MjData], None]
"""Called with (sim_time [s], data) while a gesture runs (e.g. to record it)."""


def resolve_target(scene: Scene, target: str | tuple[float, float, float] | np.ndarray
                   ) -> np.ndarray:
    """A board name -> its panel centre; an (x, y, z) point -> itself. World [m], (3,)."""
    if isinstance(target, str):
        return scene.panel_center(target)
    t = np.asarray(target, dtype=float)
    if t.shape != (3,):
        raise ValueError(f"target must be a board name or (x, y, z), got {target!r}")
    return t


def dimensionless_jerk(path: np.ndarray, dt: float, duration: float
                       ) -> tuple[float, float | None]:
    """(RMS jerk [m/s^3], dimensionless squared jerk [-]) of a sampled path (n, 3).

    Jerk by third differences at the sampling step ``dt`` [s]. The dimensionless jerk is
    duration^5 / A^2 * integral |jerk|^2 dt with A the start-to-end distance (Hogan & Sternad
    2009, "Sensitivity of smoothness measures to movement duration, amplitude, and arrests",
    J. Motor Behavior 41(6):529-534): 720 for a straight minimum-jerk movement of that
    duration, larger for any other path or timing. Zeros for fewer than 4 samples; None for
    the dimensionless jerk of a path that ends where it started.
    """
    if len(path) < 4:
        return 0.0, 0.0
    jerk = np.diff(path, n=3, axis=0) / dt**3
    sq = np.sum(jerk * jerk, axis=1)
    amplitude = float(np.linalg.norm(path[-1] - path[0]))
    integral = float(np.sum(sq) * dt)
    dj = duration**5 / amplitude**2 * integral if amplitude > 1e-9 else None
    return math.sqrt(float(np.mean(sq))), dj


MAX_PENETRATION = 0.05
"""Deepest overlap [m] of a robot geom with anything that still counts as physics: MuJoCo's
soft contacts give way by millimetres under a gesture's forces (the shipped robot's gestures
touch nothing at all); 5 cm means the contact solver was overpowered, or the pose started
inside the floor or the robot's own body."""
MAX_LIMIT_VIOLATION = math.radians(5.0)
"""Farthest a robot joint may be past its range [rad]: MuJoCo's soft joint limits give way by
a fraction of a degree (the shipped robot's gestures stay 8 deg inside them); 5 deg past a
limit means the limit constraint was overpowered."""


class ConstraintWatch:
    """Whether MuJoCo's soft constraints still hold the robot of a scene model: no contact of
    a robot geom deeper than MAX_PENETRATION, no limited robot joint more than
    MAX_LIMIT_VIOLATION past its range. (A giant arm hanging through the floor, or whipped
    around by it, breaks both without any MuJoCo warning.)"""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        joints = [j for j in range(model.njnt)
                  if model.joint(j).name.startswith(names.ROBOT_PREFIX)
                  and model.jnt_limited[j] and int(model.jnt_type[j]) in (
                      int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))]
        self._names = [model.joint(j).name.removeprefix(names.ROBOT_PREFIX) for j in joints]
        self._adr = np.array([model.jnt_qposadr[j] for j in joints], dtype=int)
        self._lo, self._hi = (np.array([model.jnt_range[j, k] for j in joints]) for k in (0, 1))
        self._robot_geom = np.array([model.body(int(b)).name.startswith(names.ROBOT_PREFIX)
                                     for b in model.geom_bodyid])

    def problem(self, data: mujoco.MjData) -> str | None:
        """What no longer holds in ``data`` (after a step or mj_forward), or None."""
        if len(self._adr):
            q = data.qpos[self._adr]
            over = np.maximum(self._lo - q, q - self._hi)
            i = int(np.argmax(over))
            if over[i] > MAX_LIMIT_VIOLATION:
                return f"joint {self._names[i]} is {math.degrees(over[i]):.3g} deg past its range"
        n = data.ncon
        if n:
            g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
            dist = np.where(self._robot_geom[g1] | self._robot_geom[g2],
                            data.contact.dist[:n], np.inf)
            k = int(np.argmin(dist))
            if dist[k] < -MAX_PENETRATION:
                a, b = (self._geom_name(int(g)) for g in (g1[k], g2[k]))
                return f"{a} and {b} overlap by {-dist[k]:.3g} m"
        return None

    def _geom_name(self, g: int) -> str:
        m = self.model
        name = m.geom(g).name or f"a geom of body {m.body(int(m.geom_bodyid[g])).name}"
        return name.removeprefix(names.ROBOT_PREFIX)


MEASURED = ("pointing_error_deg", "settle_time", "joint_limit_margin_deg",
            "min_joint_limit_margin_deg", "peak_joint_speed", "self_contact",
            "self_contact_pairs", "hand_jerk_rms", "hand_dimensionless_jerk", "gaze_error_deg")
"""The fields measured in the simulated state: null for an invalid gesture."""


class GestureRunner:
    """A scene's plant (MujocoPlant: model, solver, servos, contacts), reused for any number
    of gestures from rest.

    A gesture is *invalid* (``valid`` false, ``invalid_reason`` saying why, the measured
    fields null) when its physics cannot be trusted, as a trial is: the simulation diverged
    (guide_sim.sim.plants.stability: a MuJoCo warning, a reset, a non-finite state; the gesture ends
    there), MuJoCo's soft constraints were overpowered (ConstraintWatch: a contact or a joint
    limit that gave way; at the start pose the gesture is not run), a servo of the robot is
    unstable at the physics step (guide_sim.sim.robot_checks.unstable_servos; the gesture is
    not run: it would measure the servo's chatter), or the kinematics are not finite (a
    target, a site or a measurement that is NaN: never a 0-degree error).
    """

    def __init__(self, scene: Scene, params: GestureParams = DEFAULT_GESTURE,
                 world: WorldParams = DEFAULT_PARAMS, control_dt: float = CONTROL_DT) -> None:
        self.scene = scene
        self.params = params
        self.plant = MujocoPlant(scene, control_dt=control_dt, world=world, gesture=params)
        self.model, self.data = self.plant.model, self.plant.data
        self.robot, self.solver = self.plant.robot, self.plant.solver
        self._arm_range = {s: np.array([self.model.joint(n).range for n in names.ARM_JOINTS[s]])
                           for s in names.SIDES}
        self.constraints = ConstraintWatch(self.model)
        self.unstable_servos = unstable_servos(self.model, self.data)
        """The robot's servos that are unstable at the physics step (empty for a usable
        robot): every gesture of such a robot is invalid."""

    def run(self, target_xyz: np.ndarray, observer: StateObserver | None = None,
            step_observer: StateObserver | None = None) -> dict:
        """Point at ``target_xyz`` (world, [m]) from the start pose until the arm settles.

        ``observer`` sees the state at 25 Hz (a recording), ``step_observer`` before the first
        and after every physics step (a video picks its frame times from it); neither sees the
        state MuJoCo resets a diverged simulation to. settle_time counts from the start of the
        motion; it is None if the arm did not settle within params.max_settle_time (the errors
        are then those at that time). Returns {"valid", "invalid_reason", "pointing_error_deg",
        "arm", "settle_time", "duration" (simulated time at the end [s]),
        "joint_limit_margin_deg" (at the end), "min_joint_limit_margin_deg" (smallest during
        the motion), "peak_joint_speed" [rad/s], "self_contact", "self_contact_pairs",
        "hand_jerk_rms" [m/s^3], "hand_dimensionless_jerk", "target", "ik_solve_ms",
        "ik_error_deg", "gaze_error_deg"}; an invalid gesture has the fields of MEASURED (and
        a non-finite ``ik_error_deg``, ``arm`` or ``target``) None.
        """
        plant, data = self.plant, self.data
        p_target = np.asarray(target_xyz, dtype=float)
        plant.reset()
        out = dict.fromkeys(("valid", "invalid_reason", "pointing_error_deg", "arm",
                             "settle_time", "duration", *MEASURED[2:], "target",
                             "ik_solve_ms", "ik_error_deg"))
        out.update(valid=True, duration=0.0, target=_finite_list(p_target))
        unrun = [o for o in (step_observer, observer) if o is not None]
        if not np.isfinite(p_target).all():
            return _invalid(out, "non-finite kinematics: the target is not finite", unrun, data)
        hold_yaw = plant.robot_pose()[2]
        plant.face(hold_yaw)  # hold the start pose (the arm's swing pushes the base)
        arm = out["arm"] = self.solver.target_side(data.qpos, p_target)
        t0 = time.perf_counter()
        plant.gesture(arm, PointAt(p_target))
        out["ik_solve_ms"] = (time.perf_counter() - t0) * 1e3
        gesture = plant.gesture_motion.solution
        assert gesture is not None
        out["ik_error_deg"] = _finite(gesture.ik_error_deg)
        plant.look_at(p_target)
        if out["ik_error_deg"] is None:
            return _invalid(out, "non-finite kinematics: the IK's pointing error is not a "
                            f"number ({_nonfinite_sites(self.model, data, arm)})", unrun, data)
        if (broken := self.constraints.problem(data)) is not None:
            return _invalid(out, f"the start pose is not a physical state: {broken}; the "
                            "gesture is not run", unrun, data)
        if self.unstable_servos:
            more = len(self.unstable_servos) - 1
            return _invalid(out, f"{self.unstable_servos[0]}"
                            + (f" (and {more} more servos)" if more else "")
                            + "; the gesture is not run", unrun, data)
        try:
            measured = self._execute(arm, p_target, gesture.q_arm, hold_yaw, observer,
                                     step_observer)
        except PhysicsDivergedError as e:
            out["duration"] = e.sim_time
            return _invalid(out, f"physics diverged: {e}")
        out["duration"] = float(data.time)
        if isinstance(measured, str):
            return _invalid(out, f"physics diverged: MuJoCo's constraints gave way: {measured} "
                            f"(at t = {data.time:.3f} s)")
        bad = [k for k, v in measured.items() if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            return _invalid(out, f"non-finite kinematics: {', '.join(bad)} not finite "
                            f"({_nonfinite_sites(self.model, data, arm)})")
        out.update(measured)
        return out

    def _execute(self, arm: Side, p_target: np.ndarray, q_goal: np.ndarray, hold_yaw: float,
                 observer: StateObserver | None, step_observer: StateObserver | None
                 ) -> dict | str:
        """Advance the plant until the arm settles or time is up; the fields of MEASURED, or
        what the constraint watch found broken (the motion stops at that step). Raises
        PhysicsDivergedError (the plant's stability monitor) where the physics diverged,
        stopping at the step that raised a MuJoCo warning."""
        plant, model, data, robot, p = self.plant, self.model, self.data, self.robot, self.params
        dt = model.opt.timestep
        log_every = max(1, round(0.04 / dt))  # 25 Hz
        steps = round(p.max_settle_time / dt)
        qadr, vadr = robot.arm_qpos_adr(arm), robot.arm_dof_adr(arm)
        site = robot.hand_site_id(arm)
        hand = np.empty((steps + 1, 3))
        qs = np.empty((steps + 1, 6))
        qd = np.empty((steps + 1, 6))
        hand[0], qs[0], qd[0] = data.site_xpos[site], data.qpos[qadr], data.qvel[vadr]
        state: dict = {"n": 0, "settle_time": None, "broken": None}
        warnings = int(np.sum(data.warning.number))

        def after_step() -> bool:
            """Record the step; True once the arm settled or time is up, or at once when
            MuJoCo warned (the plant then raises PhysicsDivergedError) or a constraint gave
            way."""
            if int(np.sum(data.warning.number)) != warnings:
                return True  # the state may be MuJoCo's reset: not recorded, not observed
            if (broken := self.constraints.problem(data)) is not None:
                state["broken"] = broken
                return True
            n = state["n"] = state["n"] + 1
            if step_observer is not None:
                step_observer(data.time, data)
            hand[n], qs[n], qd[n] = data.site_xpos[site], data.qpos[qadr], data.qvel[vadr]
            if (np.max(np.abs(qd[n])) < p.settle_speed
                    and np.max(np.abs(qs[n] - q_goal)) < p.settle_tolerance
                    and abs(robot.base_pose(data)[2] - hold_yaw) < p.settle_tolerance
                    and plant.arm_arrived(arm)):
                state["settle_time"] = float(data.time)
                return True
            if n == steps:
                return True
            if observer is not None and n % log_every == 0:
                observer(data.time, data)
            return False

        if step_observer is not None:
            step_observer(data.time, data)
        if observer is not None and steps:
            observer(data.time, data)
        while steps and not plant.advance(after_step):
            pass
        if state["broken"] is not None:
            return state["broken"]
        if observer is not None:
            observer(data.time, data)
        mujoco.mj_forward(model, data)
        n = state["n"]
        lo, hi = self._arm_range[arm][:, 0], self._arm_range[arm][:, 1]
        margin = np.minimum(qs[: n + 1] - lo, hi - qs[: n + 1])
        jerk_rms, jerk_dimless = dimensionless_jerk(hand[: n + 1], dt, p.gesture_duration)
        pairs = plant.self_contacts()
        return {
            "pointing_error_deg": pointing_error_deg(model, data, arm, p_target),
            "settle_time": state["settle_time"],
            "joint_limit_margin_deg": joint_limit_margin_deg(model, data.qpos, arm),
            "min_joint_limit_margin_deg": math.degrees(float(margin.min())),
            "peak_joint_speed": float(np.abs(qd[: n + 1]).max()),
            "self_contact": bool(pairs),
            "self_contact_pairs": [list(pair) for pair in pairs],
            "hand_jerk_rms": jerk_rms,
            "hand_dimensionless_jerk": jerk_dimless,
            "gaze_error_deg": gaze_error_deg(model, data, p_target),
        }


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [_finite(float(v)) for v in values]


def _invalid(out: dict, reason: str, observers: Sequence[StateObserver] = (),
             data: mujoco.MjData | None = None) -> dict:
    """``out`` as an invalid gesture: its measured fields null. A gesture that is not run
    shows its ``observers`` the start state once."""
    for observe in observers:
        observe(data.time, data)
    out.update(dict.fromkeys(MEASURED), valid=False, invalid_reason=reason)
    return out


def _nonfinite_sites(model: mujoco.MjModel, data: mujoco.MjData, arm: Side) -> str:
    """Which of the robot's pointing and gaze sites have a non-finite pose at ``data`` (or,
    when both are finite, where the pointing site is: too far for a distance to be taken)."""
    bad = [n for n in (names.HAND_SITE[arm], names.GAZE_SITE)
           if not (np.isfinite(data.site(n).xpos).all() and np.isfinite(data.site(n).xmat).all())]
    if bad:
        return (f"site {' and '.join(b.removeprefix(names.ROBOT_PREFIX) for b in bad)} of the "
                "robot model not finite")
    hand = names.HAND_SITE[arm]
    return (f"site {hand.removeprefix(names.ROBOT_PREFIX)} at "
            f"[{', '.join(f'{v:.3g}' for v in data.site(hand).xpos)}] m")


def run_gesture(scene: Scene, target: str | tuple[float, float, float] | np.ndarray,
                params: GestureParams = DEFAULT_GESTURE, *, world: WorldParams = DEFAULT_PARAMS,
                observer: StateObserver | None = None,
                step_observer: StateObserver | None = None) -> dict:
    """From the robot's start pose, point at ``target`` (a board name or (x, y, z) [m]) in
    physics until the arm settles; the head looks at the target too. The measurements (and
    observers) of :meth:`GestureRunner.run`."""
    return GestureRunner(scene, params, world).run(resolve_target(scene, target), observer,
                                                   step_observer)
