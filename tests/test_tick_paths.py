"""The per-tick control code on plain floats gives the numpy formulas' results bit for bit:
path follower, base guard and servo profiles against their numpy references (what they were
before they ran on floats), over many random states. The references take 2-vector norms and
dot products in the fused form (tests.fused), which numpy's BLAS computes only on some CPUs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.params import DEFAULT_BASE
from guide_sim.sim.plants.base_guard import BaseGuard
from guide_sim.sim.plants.plant import PathFollower
from tests.fused import dot, norm


def _follower_reference(p, waypoints, speed, robot_xy, dt):
    """PathFollower.velocity in numpy (returns the velocity and the waypoints left)."""
    while len(waypoints) and norm(waypoints[0] - robot_xy) < p.waypoint_tolerance:
        waypoints = waypoints[1:]
    if not len(waypoints) or speed <= 0.0:
        return np.zeros(2), waypoints
    d = waypoints[0] - robot_xy
    dist = norm(d)
    s = speed if len(waypoints) > 1 else min(speed, p.approach_gain * dist + p.approach_speed)
    v = d / dist * min(s, dist / dt)
    return v, waypoints


_H = 1e-6
_STENCIL = np.array([[0.0, 0.0], [_H, 0.0], [-_H, 0.0], [0.0, _H], [0.0, -_H]])


def _guard_reference(g: BaseGuard, xy, v, v_now):
    """BaseGuard.filter in numpy: each wall, obstacle and board panel's distance from its own
    footprint (Shape.signed_distance), its direction by central differences."""
    speed = max(float(np.hypot(*v)), float(np.hypot(*v_now)))
    reach = g.radius + speed * g.lag + speed * speed / (2.0 * g.braking)
    scene = g.scene
    if float(scene.clearance(xy, boards=True)[0]) - g._slack > reach and \
            g._grid[int(g.layout.to_cell(xy))] - g._slack > reach:
        return v
    w, h = scene.hall_size
    walls = [lambda p: p[:, 0], lambda p: p[:, 1], lambda p: w - p[:, 0], lambda p: h - p[:, 1]]
    shapes = [o.footprint for o in scene.obstacles] + [b.panel_footprint(scene.hall)
                                                       for b in scene.boards]
    fields = walls + [s.signed_distance for s in shapes]
    near = []
    for f in fields:
        d0, dxp, dxm, dyp, dym = (float(x) for x in f(xy[None, :] + _STENCIL))
        if d0 < reach:
            n = np.array([dxp - dxm, dyp - dym]) / (2.0 * _H)
            near.append((d0, n / float(np.hypot(*n))))
    v = np.asarray(v, float).copy()
    limits = []
    for d0, n in sorted(near, key=lambda t: -t[0]):
        gap = d0 - max(-dot(v_now, n), 0.0) * g.lag - g.radius
        allowed = math.sqrt(2.0 * g.braking * gap) if gap >= 0.0 else g.retreat_gain * gap
        limits.append((n, allowed))
        approach = -dot(v, n)
        if approach > allowed:
            v = v + (approach - allowed) * n
        if -dot(v_now, n) > max(allowed, 0.0):  # brake along n: keep the tangential speed
            v = dot(v, n) * n + (v_now - dot(v_now, n) * n)
    return _dykstra(v, limits)


def _dykstra(v, limits):
    """The projection of v onto the half-planes -v.n <= allowed (Dykstra's alternating
    projections); v itself where it keeps them all or they have no common point. On plain
    floats: each component's operations are numpy's elementwise ones, in the same order."""
    def keeps(u):
        return all(-dot(u, n) <= allowed + 1e-6 for n, allowed in limits)

    if keeps(v):
        return v
    planes = [((float(n[0]), float(n[1])), allowed) for n, allowed in limits]
    u, fix = (float(v[0]), float(v[1])), [(0.0, 0.0)] * len(planes)
    for _ in range(20000):  # until a whole sweep moves nothing (converged), at most 20000
        start = u, list(fix)
        for i, (n, allowed) in enumerate(planes):
            w = (u[0] + fix[i][0], u[1] + fix[i][1])
            step = max(-allowed - dot(w, n), 0.0)
            u = (w[0] + step * n[0], w[1] + step * n[1])
            fix[i] = (w[0] - u[0], w[1] - u[1])
        if max(abs(u[0] - start[0][0]), abs(u[1] - start[0][1])) < 1e-13 and all(
                max(abs(f[0] - f0[0]), abs(f[1] - f0[1])) < 1e-13
                for f, f0 in zip(fix, start[1], strict=True)):
            break
    u = np.array(u)
    return u if keeps(u) else v


def test_path_follower_is_its_numpy_reference():
    rng = np.random.default_rng(11)
    for _ in range(3000):
        f = PathFollower(DEFAULT_BASE)
        waypoints = rng.uniform(0.0, 6.0, size=(rng.integers(0, 4), 2))
        speed = float(rng.choice([0.0, 0.3, 0.8]))
        robot = rng.uniform(0.0, 6.0, size=2)
        robot = waypoints[0] + rng.normal(0, 0.02, 2) if len(waypoints) and rng.random() < .2 \
            else robot
        f.set(waypoints, speed)
        ref, left = _follower_reference(DEFAULT_BASE, waypoints, speed, robot, 0.02)
        v = np.array(f.velocity_xy(float(robot[0]), float(robot[1]), 0.02))
        assert v.tobytes() == ref.tobytes()
        assert f.waypoints.tobytes() == left.tobytes()


def test_base_guard_is_its_numpy_reference(scenes):
    for name, scene in scenes.items():
        guard = BaseGuard(scene, 0.30, 0.16)
        rng = np.random.default_rng(len(name))
        w, h = scene.hall_size
        near = [np.array(o.center) for o in scene.obstacles]
        for k in range(3000):
            xy = rng.uniform([0.2, 0.2], [w - 0.2, h - 0.2]) if k % 2 else \
                near[k % len(near)] + rng.normal(0.0, 0.8, 2)
            v, v_now = rng.normal(0.0, 0.8, 2), rng.normal(0.0, 0.8, 2)
            ours = guard.filter(xy, v, v_now)
            ref = _guard_reference(guard, xy, v, v_now)
            assert np.abs(np.subtract(ours, ref)).max() <= 1e-4, (name, xy, ours, ref)


def _profile_reference(events, times):
    """MinimumJerk's commands from the sub-movements, with np.clip and broadcasting."""
    lo, hi = -np.full(3, 1.2), np.full(3, 1.5)
    base = np.zeros(3)
    goal, subs = base.copy(), []
    for t, g, duration in events:
        g = np.clip(g, lo, hi)
        if np.array_equal(g, goal):
            continue
        ended = [s for s in subs if s[0] + s[1] <= t]
        if ended:
            base = base + np.array([s[2] for s in ended]).sum(axis=0)
            subs = [s for s in subs if s[0] + s[1] > t]
        subs.append((t, duration, g - goal))
        goal = g
    t0 = np.array([s[0] for s in subs])
    dur = np.array([s[1] for s in subs])
    delta = np.array([s[2] for s in subs]).reshape(-1, 3)
    tau = np.clip((times[:, None] - t0[None, :]) / dur[None, :], 0.0, 1.0)
    s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    return np.clip(base + s @ delta, lo, hi)


def test_servo_profiles_are_their_numpy_reference():
    rng = np.random.default_rng(5)
    for _ in range(300):
        m = MinimumJerk(np.zeros(3), 0.0, -np.full(3, 1.2), np.full(3, 1.5))
        t, events = 0.0, []
        for _ in range(rng.integers(1, 6)):
            t += float(rng.uniform(0.0, 0.6))
            g = rng.uniform(-1.5, 1.8, 3)
            duration = float(rng.uniform(0.05, 1.0))
            m.move(g, t, duration)
            events.append((t, g, duration))
        times = t + 0.004 * np.arange(1, 6)
        if times[0] < m.end:
            assert m.commands(times).tobytes() == _profile_reference(events, times).tobytes()


def test_arm_room_on_floats_is_its_array_path(scenes):
    """Room.enough answers a few points on floats, more with arrays: the same answers
    (the same points repeated go the array way)."""
    from guide_sim.scene.room import FEW_POINTS, Room

    for scene in scenes.values():
        room = Room(scene)
        rng = np.random.default_rng(2)
        w, h = scene.hall_size
        for _ in range(2000):
            pts = rng.uniform([0.0, 0.0], [w, h], size=(int(rng.integers(1, FEW_POINTS + 1)), 2))
            need = float(rng.uniform(0.3, 1.5))
            assert room.enough(pts, need) == room.enough(np.repeat(pts, FEW_POINTS, 0), need)


def test_line_of_sight_of_one_segment_on_floats_is_the_array_path(scenes):
    """Layout.line_of_sight_xy (the per-tick perception's, compiled) answers as
    Layout.line_of_sight for random segments, inside, across and outside the hall, and for
    non-finite ends."""
    rng = np.random.default_rng(7)
    for scene in scenes.values():
        layout = scene.layout
        w, h = layout.size
        a = rng.uniform([-1.0, -1.0], [w + 1.0, h + 1.0], (4000, 2))
        b = rng.uniform([-1.0, -1.0], [w + 1.0, h + 1.0], (4000, 2))
        a[:3] = [np.nan, 1.0], [np.inf, 2.0], [3.0, -np.inf]
        with np.errstate(invalid="ignore"):
            want = layout.line_of_sight(a, b)
        got = [layout.line_of_sight_xy(ax, ay, bx, by)
               for (ax, ay), (bx, by) in zip(a.tolist(), b.tolist(), strict=True)]
        assert got == want.tolist()
        assert 0.1 < want.mean() < 0.9  # both answers occur


@pytest.mark.physics
def test_the_plant_reads_its_posed_bodies_once_per_state(scene1):
    """The posed bodies (and robot_xy, visitor_xy) are read once per state: the same objects
    until a control period moves the bodies, then new ones with the values read field by
    field from the simulated state; the arrays handed out are read-only."""
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(scene1)
    plant.gesture("left", PointAt(np.array([6.0, 8.0, 1.0])))
    plant.drive(np.array([[3.0, 3.0]]), 0.5)
    for _ in range(10):
        plant.advance()
        bodies, xy = plant.posed_bodies(), plant.robot_xy()
        assert plant.posed_bodies() is bodies and plant.robot_xy() is xy
        d, r = plant.data, plant.robot
        assert bodies.robot_xy.tolist() == r.base_xy(d).tolist() == xy.tolist()
        assert bodies.visitor_xy.tolist() == plant.visitor.position(d).tolist()
        head, gaze = r.gaze(d)
        assert bodies.head_xyz.tolist() == head.tolist()
        assert bodies.gaze_axis.tolist() == gaze.tolist()
        assert bodies.speaker_xyz.tolist() == r.speaker_position(d).tolist()
        for arm in bodies.arms:
            shoulder, elbow = r.shoulder_elbow(d, arm.side)
            tip, axis = r.hand_axis(d, arm.side)
            assert arm.shoulder_xyz.tolist() == shoulder.tolist()
            assert arm.elbow_xyz.tolist() == elbow.tolist()
            assert arm.fingertip_xyz.tolist() == tip.tolist()
            assert arm.finger_axis.tolist() == axis.tolist()
            assert arm.finger_axis.flags.c_contiguous  # numpy's BLAS path as before
        assert not xy.flags.writeable and not plant.visitor_xy().flags.writeable
    plant.advance()
    assert plant.posed_bodies() is not bodies and plant.robot_xy() is not xy


def test_the_compiled_visitor_command_is_the_tracker_then_yield_to():
    """VisitorTracker.yielding_velocity_xy (compiled) gives velocity_xy followed by yield_to
    bit for bit, and records the same tracking errors, over random segments and states."""
    from guide_sim.sim.plants.visitor_tracking import VisitorTracker, yield_to

    rng = np.random.default_rng(11)
    a, b = VisitorTracker(np.zeros(2)), VisitorTracker(np.zeros(2))
    t, hits = 0.0, 0
    for _ in range(3000):
        if rng.random() < 0.1:
            target, duration = rng.uniform(-3, 3, 2), float(rng.choice([0.0, 0.5, 1.0]))
            body = rng.uniform(-3, 3, 2)
            a.command(t, body, target, duration)
            b.command(t, body, target, duration)
        bx, by, vx_now, vy_now, ox, oy = rng.uniform(-3, 3, 6).tolist()
        reach, lag, braking = 0.6, float(rng.uniform(0.0, 0.3)), float(rng.uniform(0.5, 3.0))
        want = yield_to(bx, by, *a.velocity_xy(t, bx, by), vx_now, vy_now, ox, oy, reach, lag,
                        braking)
        got = b.yielding_velocity_xy(t, bx, by, vx_now, vy_now, ox, oy, reach, lag, braking)
        assert got == want
        hits += want != a.velocity_xy(t, bx, by)
        t += float(rng.choice([0.02, 0.1]))
    assert a.errors == b.errors and a.errors
    assert hits > 100  # the yielding changed many commands


def test_the_observation_hands_the_guide_arrays_of_its_own(scene1):
    """The plant hands out read-only arrays (read once per state); a guide's observation gets
    writable copies: compiled code types read-only arrays apart, and compiling the planner's
    kernels again inside a decision would eat its time budget."""
    from guide_sim.trial.loop import ClosedLoop

    loop = ClosedLoop(scene1, 0)
    obs = loop.observe()
    assert not loop.plant.robot_xy().flags.writeable
    assert obs.robot_xy.flags.writeable and obs.visitor_history_xy.flags.writeable
    assert obs.robot_xy.tolist() == loop.plant.robot_xy().tolist()


def _string_pull_reference(layout, points, clear):
    """planner.paths.string_pull as it was in numpy: from each kept point the farthest one
    whose segment (32 samples) is clear, by Layout.segment_clear."""
    if len(points) <= 2:
        return points
    kept, i = [0], 0
    while i < len(points) - 1:
        js = np.arange(i + 1, len(points))
        ok = layout.segment_clear(np.broadcast_to(points[i], (js.size, 2)), points[js], clear,
                                  samples=32)
        ok[0] = True
        i = int(js[np.flatnonzero(ok)[-1]])
        kept.append(i)
    return points[kept]


def test_compiled_string_pulling_keeps_the_points_the_array_path_kept(scenes):
    """planner.paths.string_pull (compiled, through Layout's segment kernel) keeps the same
    waypoints as its numpy form, for random polylines in and across every scene's hall."""
    from planner.paths import string_pull

    rng = np.random.default_rng(5)
    dropped = 0
    for scene in scenes.values():
        layout = scene.layout
        w, h = layout.size
        for clear in (layout.free_human, layout.free_robot):
            for _ in range(150):
                n = int(rng.integers(2, 12))
                pts = rng.uniform([-0.5, -0.5], [w + 0.5, h + 0.5], (n, 2))
                want = _string_pull_reference(layout, pts, clear)
                got = string_pull(layout, pts, clear)
                assert got.tolist() == want.tolist()
                dropped += n - len(got)
    assert dropped > 100  # shortcuts were taken
