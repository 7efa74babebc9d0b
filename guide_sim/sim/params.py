"""Parameters of the simulated world, the robot's base and arms, and the visitor's body, as
checked frozen records (configuration keys ``world.*``, ``base.*``, ``gesture.*``,
``visitor_body.*``).

Dependency-free on purpose: the trial configuration gathers these without loading MuJoCo or
mink, so kinematic trials, the report and the Gymnasium environment never import them. The
code that uses them (guide_sim.sim.world, .mujoco_plant, .gestures, .plant, .base_guard,
.visitor_tracking) imports them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from guide_sim.scene.hall import HALL, HallGeometry
from planner.params import Checked, param

CONTROL_DT = 0.02
"""Default control period [s] (``execution.control_dt``): physics runs at the world's timestep
inside it, rounded to whole physics steps."""


@dataclass(frozen=True)
class WorldParams(Checked):
    """Simulation settings of the hall (configuration keys ``world.*``)."""

    timestep: float = param(0.004, 1e-4, 0.01, unit="s")
    """Physics step [s] (see guide_sim.sim.world's module docstring): at most 10 ms, where
    MuJoCo's default 20 ms contact time constant still holds (it needs two steps), at least
    0.1 ms."""
    hall: HallGeometry = HALL
    """Walls and boards as built; a trial applies them to its scene, so that the aim, the
    arm's room, the recording and the model agree."""
    robot_xml: str | None = None
    """The robot's MJCF file; None: the shipped guide_sim/data/models/robot.xml. Another file
    must carry the names of docs/robot-model.md (checked:
    :func:`guide_sim.sim.robot_file.check_robot_file`)."""


DEFAULT_PARAMS = WorldParams()


@dataclass(frozen=True)
class GuardParams(Checked):
    """The base guard (guide_sim.sim.plants.base_guard), configuration keys ``base.guard.*``.

    Attributes:
        margin: Kept between the base's collision cylinder and any wall or obstacle [m].
        retreat_gain: Inside the margin the base backs away at this rate [1/s] times the
            depth.
    """

    margin: float = param(0.03, 0.0, 1.0, unit="m")
    retreat_gain: float = param(2.0, 0.0, 20.0, low_open=True, unit="1/s")


@dataclass(frozen=True)
class BaseParams(Checked):
    """The robot base's controllers (ours), configuration keys ``base.*``: one braking rate
    and one heading controller for every use.

    Attributes:
        braking: Deceleration [m/s^2] the base plans its stops with: the guard's approach
            limit to walls, ``RobotHandle.drive_to``'s braking profile and the executor's
            predicted stop point (the shipped base's servos can do ~1.6 per axis).
        approach_gain: Into its last waypoint the path follower slows to ``approach_gain``
            times the remaining distance [1/s] (plus ``approach_speed``), so the base stops
            on it; also ``RobotHandle.drive_to``'s position gain.
        approach_speed: ... plus this [m/s], so that it arrives in finite time.
        waypoint_tolerance: A waypoint counts as reached within this [m].
        yaw_gain: Heading P gain [1/s] ...
        yaw_rate: ... and yaw-rate limit [rad/s] of the base's heading controller.
        travel_heading_speed: Above this speed [m/s] the base faces its direction of travel
            (when no heading is commanded).
        guard: The base guard against walls and obstacles.
    """

    braking: float = param(1.0, 0.05, 5.0, unit="m/s^2")
    approach_gain: float = param(1.5, 0.0, 20.0, low_open=True, unit="1/s")
    approach_speed: float = param(0.05, 0.0, 1.0, low_open=True, unit="m/s")
    waypoint_tolerance: float = param(0.03, 0.001, 1.0, unit="m")
    yaw_gain: float = param(3.0, 0.0, 50.0, low_open=True, unit="1/s")
    yaw_rate: float = param(1.5, 0.0, 10.0, low_open=True, unit="rad/s")
    travel_heading_speed: float = param(0.2, 0.0, 5.0, unit="m/s")
    guard: GuardParams = field(default_factory=GuardParams)


DEFAULT_BASE = BaseParams()


@dataclass(frozen=True)
class VisitorBodyParams(Checked):
    """The visitor's simulated body (ours), configuration keys ``visitor_body.*``.

    Attributes:
        tracking_gain: Position feedback gain [1/s] of the body's tracking controller
            (guide_sim.sim.plants.visitor_tracking); with the servos' lag (~0.12 s) gain * lag ~ 0.5
            keeps the loop well damped. The reference is looked ahead by one control period.
        turn_gain: The body turns to face its walking direction with this P gain [1/s] ...
        turn_rate: ... up to this yaw rate [rad/s] ...
        turn_speed: ... while it walks faster than this [m/s] (slower, it keeps its heading).
        yield_braking: The body does not walk into the robot it sees (its tracking target may
            lie beyond the robot's base): its approach speed to the base is limited to what
            stops it at this deceleration [m/s^2] within the gap
            (guide_sim/sim/plants/visitor_tracking.py); the speed along the robot is kept, so it
            walks round. Every bystander keeps the same rule between its re-plans
            (guide_sim/visitors/bystanders.py).
            A body that shoved the robot would push it into walls and partitions.
        yield_margin: ... the gap kept between the two bodies [m].
    """

    tracking_gain: float = param(4.0, 0.0, 50.0, unit="1/s")
    turn_gain: float = param(4.0, 0.0, 50.0, low_open=True, unit="1/s")
    turn_rate: float = param(3.0, 0.0, 20.0, low_open=True, unit="rad/s")
    turn_speed: float = param(0.1, 0.0, 3.0, unit="m/s")
    yield_braking: float = param(2.0, 0.05, 10.0, unit="m/s^2")
    yield_margin: float = param(0.1, 0.0, 1.0, unit="m")


DEFAULT_VISITOR_BODY = VisitorBodyParams()


@dataclass(frozen=True)
class GestureParams(Checked):
    """IK and settling settings of the pointing gesture, and the head's gaze (configuration
    keys ``gesture.*``)."""

    max_iterations: int = param(12, 1, 1000)
    """mink iterations at most per solve."""
    tolerance_deg: float = param(0.2, 0.0, 45.0, low_open=True, unit="deg")
    """Stop iterating once the pointing error is below this [deg]."""
    ik_dt: float = param(1.0, 0.0, 10.0, low_open=True, unit="s")
    """Integration step of mink's velocity [s]; with ``max_step`` it bounds a step."""
    max_step: float = param(0.6, 0.0, math.pi, low_open=True, unit="rad")
    """Largest joint change per IK iteration [rad] (a VelocityLimit of max_step / ik_dt)."""
    limit_margin: float = param(math.radians(4.0), 0.0, 0.5, unit="rad")
    """Joint-limit margin kept by the IK [rad]."""
    body_clearance: float = param(0.02, 0.0, 0.2, unit="m")
    """Distance [m] the IK keeps between the pointing arm's collision geoms and the rest of
    the robot's body (torso, base, head): a target against the body must not jam the hand
    into the torso (mink CollisionAvoidanceLimit)."""
    pointing_cost: float = param(1.0, 0.0, 100.0, low_open=True)
    """Weight of the IK's pointing (look-at) task."""
    posture_cost: float = param(0.05, 0.0, 100.0)
    """Weight of the IK's posture task (towards natural_pose)."""
    damping: float = param(1e-4, 0.0, 1.0)
    """Levenberg-Marquardt damping of the QP."""
    natural_pose: tuple[float, ...] = param((0.6, 0.15, 0.0, 0.45, 0.0, 0.0), -math.pi,
                                            math.pi, unit="rad")
    """Posture-task target per arm (shoulder pitch/roll/yaw, elbow, wrist yaw/pitch) [rad];
    only its null-space part matters: the look-at task fixes the arm's direction."""
    rest_pose: tuple[float, ...] | None = param(None, -math.pi, math.pi, unit="rad",
                                                kind="optional", length=6)
    """Arm joint values at rest [rad] (hanging at the side), for both arms (mirror images);
    None: each arm's values in the robot's ``home`` keyframe."""
    gesture_duration: float = param(0.6, 0.05, 10.0, unit="s")
    """T [s] of a gesture: the arm moves from where it is to the IK solution along a
    minimum-jerk profile of this duration (Flash & Hogan 1985; guide_sim.sim.motion), and so
    does an arm lowered to rest or the head turning to a new kind of look-at target. A human
    pointing gesture takes roughly 0.5-1.5 s from its onset to the apex, where the finger holds
    the pointing direction (motion-captured deictic pointing: Levelt, Richardson & La Heij
    1985, "Pointing and voicing in deictic expressions", J. Mem. Lang. 24:133-164; communicative
    pointing lengthens the stroke: Peeters et al. 2015, J. Cogn. Neurosci. 27(12):2352-2368).
    0.6 s is at the quick end of that range because the planner's pointing step lasts
    t_per_step = 1 s: the apex is reached with 0.4 s left to hold it, where a 1-s gesture would
    reach it only as the step ends (and often be lowered again at once)."""
    reaim_speed: float = param(2.0, 0.0, 20.0, low_open=True, unit="rad/s")
    """Peak joint speed [rad/s] of a re-aim: a new IK solution for the arm already pointing or
    a new gaze direction (the closed loop re-solves both as the base moves) is reached by a
    minimum-jerk correction added to the motion under way (Flash & Henis 1991), lasting
    1.875 |change| / reaim_speed: small corrections track a turning base closely, an IK
    solution that jumps is not whipped to (ours; the servo ramp speed of earlier versions)."""
    gaze_deadband: float = param(0.005, 0.0, 0.5, unit="rad")
    """The head re-aims once its gaze goal moved more than this [rad] (0.3 deg)."""
    settle_speed: float = param(0.01, 0.0, 1.0, low_open=True, unit="rad/s")
    """Settled when every arm joint turns slower than this [rad/s] ..."""
    settle_tolerance: float = param(math.radians(0.3), 0.0, 0.5, low_open=True, unit="rad")
    """... and is within this of its target [rad]."""
    max_settle_time: float = param(6.0, 0.0, 60.0, low_open=True, unit="s")
    """Give up waiting for the arm after this [s] of simulated time."""


DEFAULT_GESTURE = GestureParams()


@dataclass(frozen=True)
class BeckonParams(Checked):
    """The beckoning wave (guide_sim.sim.arm.beckon), configuration keys ``beckon.*``: the arm on
    the visitor's side is raised towards the visitor by the pointing IK (``gesture.*``), then
    waves towards the body and back, each stroke a minimum-jerk movement (Flash & Hogan 1985;
    guide_sim.sim.motion): the "come here" gesture, the hand drawn back towards the body,
    repeatedly. Its amplitude and pace are ours (chosen, not measured: no source we know
    gives them for a robot arm)."""

    aim_height: float = param(1.2, 0.3, 2.5, unit="m")
    """The raised arm points at the visitor at this height [m] (its chest: below the eyes,
    ``execution.head_height``, so that the hand is seen against the robot's body)."""
    curl: float = param(0.7, 0.0, 2.3, low_open=True, unit="rad")
    """Each stroke towards the body bends the elbow by this much more [rad] (clipped to the
    joint's range): the hand drawn back, the forearm ~40 deg (ours)."""
    stroke_duration: float = param(0.5, 0.05, 5.0, unit="s")
    """T [s] of one stroke (out -> in or in -> out): a wave of about one cycle per second
    (ours), its peak joint speed 1.875 curl / T (2.6 rad/s) within what the arm's servos
    follow."""


DEFAULT_BECKON = BeckonParams()


@dataclass(frozen=True)
class SeparationParams(Checked):
    """The separation monitor (guide_sim.sim.plants.separation), configuration keys
    ``separation.*``: ISO/TS 15066:2016 speed and separation monitoring (clause 5.5.4.2.3),
    applied as ISO 13482:2014 (safety of personal-care robots, mobile servant robots) asks of
    a mobile robot among people. The protective separation distance between the robot and a
    person is S_p = S_h + S_r + S_s + C + Z_d + Z_r; the robot's speed towards each person is
    limited so that it stops before S_p, and inside it the robot may only move away.

    Attributes:
        person_speed: v_h [m/s], a person's speed towards the robot over the monitor's
            reaction time T_r (in which it cannot see a change): ISO 13855:2010 (clause
            6.2.3, the approach speed K = 1600 mm/s of a walking body), which ISO/TS 15066
            takes for v_h where the person's speed is not monitored; over the robot's
            stopping time T_s the person's monitored approach speed is taken.
        intrusion: C [m], how far a person reaches beyond the body disc the planner gives
            them (layout.human_radius): a hand or an elbow swinging out while walking (ours).
        person_uncertainty: Z_d [m], the uncertainty of the person's measured position
            (ours: the simulator knows it exactly; a real tracker's error would go here).
        robot_uncertainty: Z_r [m], the uncertainty of the robot's own position (ours).
        arm_margin: A gesture (pointing, beckoning) does not start, or stops, while its arm
            (from the shoulder to the fingertip, stretched towards its aim) would pass closer
            than this [m] to a person's body disc (ours: C + Z_d).
    """

    person_speed: float = param(1.6, 0.0, 10.0, low_open=True, unit="m/s")
    intrusion: float = param(0.05, 0.0, 1.0, unit="m")
    person_uncertainty: float = param(0.05, 0.0, 1.0, unit="m")
    robot_uncertainty: float = param(0.02, 0.0, 1.0, unit="m")
    arm_margin: float = param(0.1, 0.0, 1.0, unit="m")


DEFAULT_SEPARATION = SeparationParams()
