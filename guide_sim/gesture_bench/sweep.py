"""The gesture sweep: point at every target of a grid (and the scene's boards) in physics.

Targets: from the robot's eyes (its gaze site) in the start pose, at azimuth a (degrees,
positive to the robot's left of its heading), elevation e (degrees above the horizontal) and
distance d [m]: eye + d (cos e cos(h + a), cos e sin(h + a), sin e), h the start heading.
``--boards`` adds the panel centre of every board. Each target is one gesture from the rest
pose (guide_sim.sim.gesture_trial.GestureRunner: mink IK, minimum-jerk motion, physics),
measured in the simulated state, or invalid (its physics or kinematics cannot be trusted:
counted, never measured); board targets also get the board a visitor standing at the scene's
visitor start would pick (:func:`view_angles_deg`). The ranges are bounded and the targets
counted before anything is allocated (MAX_TARGETS)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_output
from guide_sim.scene import Scene
from guide_sim.sim import names
from guide_sim.sim.arm.gestures import DEFAULT_GESTURE, GestureParams
from guide_sim.sim.gesture_trial import GestureRunner
from guide_sim.sim.world import DEFAULT_PARAMS, WorldParams, reset_home

GESTURES_FILE = "gestures.jsonl"
MAX_TARGETS = 5000
"""Most targets of one sweep (each is a physics gesture of ~20-40 ms wall time), counted from
the ranges before anything is allocated."""
MIN_STEP_DEG = 0.01
"""Smallest STEP of an angle range [deg]: a twentieth of the IK's own 0.2-degree tolerance;
finer grids measure the same gesture twice."""
MAX_STEP_DEG = 360.0
"""Largest STEP [deg]: one full turn (a larger step gives the same one value)."""
MIN_DISTANCE_M = 0.1
"""Closest target [m] from the robot's eyes: nearer, it lies inside the robot's own head."""
MAX_DISTANCE_M = 1000.0
"""Farthest target [m]: five times the longest hall side a scene may have (200 m)."""


@dataclass(frozen=True)
class AngleRange:
    """start:stop:step [deg], stop included when the steps land on it."""

    start: float
    stop: float
    step: float

    def count(self) -> int:
        """How many values, without making them (a float count: a huge range stays a
        number, never an allocation)."""
        return math.floor((self.stop - self.start) / self.step + 1e-9) + 1

    def values(self) -> np.ndarray:
        return self.start + self.step * np.arange(self.count())

    def __str__(self) -> str:
        return f"{self.start:g}:{self.stop:g}:{self.step:g}"


def parse_range(text: str, flag: str, lo: float, hi: float) -> AngleRange:
    """``A0:A1:STEP`` [deg] -> AngleRange; GuideSimError naming ``flag`` unless three finite
    numbers with lo <= A0 <= A1 <= hi, at most MAX_TARGETS values (counted, not made) and
    MIN_STEP_DEG <= STEP <= MAX_STEP_DEG."""
    parts = str(text).split(":")
    try:
        a0, a1, step = (float(p) for p in parts)
    except ValueError:
        raise GuideSimError(f"{flag}: expected START:STOP:STEP in degrees, got {text!r}"
                            ) from None
    if not all(math.isfinite(v) for v in (a0, a1, step)):
        raise GuideSimError(f"{flag}: values must be finite, got {text!r}")
    if step <= 0.0:
        raise GuideSimError(f"{flag}: STEP must be > 0, got {step:g}")
    if a1 < a0:
        raise GuideSimError(f"{flag}: STOP {a1:g} is below START {a0:g}")
    if a0 < lo or a1 > hi:
        raise GuideSimError(f"{flag}: must lie within [{lo:g}, {hi:g}] degrees, got {text!r}")
    with np.errstate(over="ignore"):
        count = (a1 - a0) / step + 1.0  # a float: inf for a step of 1e-320, never allocated
    if count > MAX_TARGETS:
        many = f"{count:.3g}" if math.isfinite(count) else "uncountably many"
        raise GuideSimError(f"{flag}: {text} gives {many} targets, more than {MAX_TARGETS} "
                            "(use a larger STEP)")
    if not MIN_STEP_DEG <= step <= MAX_STEP_DEG:
        raise GuideSimError(f"{flag}: STEP must lie within [{MIN_STEP_DEG:g}, "
                            f"{MAX_STEP_DEG:g}] degrees, got {step:g}")
    return AngleRange(a0, a1, step)


def parse_distances(text: str, flag: str = "--distance") -> tuple[float, ...]:
    """``D1,D2,...`` [m] -> distances; GuideSimError unless each is a finite number within
    [MIN_DISTANCE_M, MAX_DISTANCE_M], none given twice, at most MAX_TARGETS of them."""
    parts = str(text).split(",")
    if len(parts) > MAX_TARGETS:
        raise GuideSimError(f"{flag}: {len(parts)} distances, more than {MAX_TARGETS} targets")
    out: list[float] = []
    seen: set[float] = set()
    for part in parts:
        try:
            d = float(part)
        except ValueError:
            raise GuideSimError(f"{flag}: expected distances in metres D1,D2,..., "
                                f"got {text!r}") from None
        if not math.isfinite(d) or d <= 0.0:
            raise GuideSimError(f"{flag}: distances must be finite and > 0, got {part.strip()}")
        if not MIN_DISTANCE_M <= d <= MAX_DISTANCE_M:
            raise GuideSimError(f"{flag}: distances must lie within [{MIN_DISTANCE_M:g}, "
                                f"{MAX_DISTANCE_M:g}] m, got {part.strip()}")
        if d in seen:
            raise GuideSimError(f"{flag}: distance {d:g} m given twice")
        seen.add(d)
        out.append(d)
    return tuple(out)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep points at, and how it judges the result."""

    azimuth: AngleRange = AngleRange(-90.0, 90.0, 15.0)
    """Azimuths [deg] relative to the robot's heading, positive to its left."""
    elevation: AngleRange = AngleRange(-10.0, 30.0, 10.0)
    """Elevations [deg] above the horizontal through the robot's eyes."""
    distances: tuple[float, ...] = (2.0, 5.0, 10.0, 15.0)
    """Distances [m] from the robot's eyes."""
    boards: bool = False
    """Also point at every board's panel centre."""
    tolerance_deg: float = 3.0
    """A target is reachable when the IK's own solution points within this [deg], and a
    gesture is on target when the settled hand does."""
    eye_height: float = 1.6
    """Height [m] of the visitor's eyes (human.xml's head centre is at 1.59 m)."""
    gesture: GestureParams = field(default_factory=lambda: DEFAULT_GESTURE)
    world: WorldParams = field(default_factory=lambda: DEFAULT_PARAMS)

    def grid_size(self) -> int:
        """Grid targets, counted from the ranges (nothing allocated)."""
        return self.azimuth.count() * self.elevation.count() * len(self.distances)


@dataclass(frozen=True)
class Target:
    """One target of a sweep: where it is and what it is."""

    index: int
    kind: str
    """"grid" or "board"."""
    xyz: np.ndarray
    azimuth_deg: float
    elevation_deg: float
    distance_m: float
    board: str | None = None


def check_sweep(scene: Scene, spec: SweepSpec) -> int:
    """The number of targets, counted before anything is allocated; GuideSimError if it is
    above MAX_TARGETS."""
    n = spec.grid_size() + (len(scene.boards) if spec.boards else 0)
    if n > MAX_TARGETS:
        raise GuideSimError(f"--azimuth/--elevation/--distance: {n} targets, more than "
                            f"{MAX_TARGETS} (use larger steps or fewer distances)")
    return n


def eye_pose(runner: GestureRunner) -> tuple[np.ndarray, float]:
    """(gaze site position (3,) [m], base heading [rad]) of the robot in the start pose."""
    reset_home(runner.model, runner.data)
    site = runner.model.site(names.GAZE_SITE).id
    return runner.data.site_xpos[site].copy(), runner.robot.base_pose(runner.data)[2]


def make_targets(scene: Scene, spec: SweepSpec, eye: np.ndarray, heading: float
                 ) -> list[Target]:
    """The grid (distance-major, then elevation, then azimuth) and, with ``spec.boards``,
    the boards' panel centres, with their angles and distance from ``eye``."""
    d, e_deg, a_deg = (g.ravel() for g in np.meshgrid(
        np.asarray(spec.distances, float), spec.elevation.values(), spec.azimuth.values(),
        indexing="ij"))
    e, a = np.radians(e_deg), np.radians(a_deg)
    xyz = eye + np.c_[d * np.cos(e) * np.cos(heading + a), d * np.cos(e) * np.sin(heading + a),
                      d * np.sin(e)]
    out = [Target(i, "grid", xyz[i], float(a_deg[i]), float(e_deg[i]), float(d[i]))
           for i in range(len(d))]
    if spec.boards:
        for b in scene.boards:
            p = b.panel_center(spec.world.hall)
            rel = p - eye
            horiz = float(np.hypot(rel[0], rel[1]))
            az = math.degrees(math.remainder(math.atan2(rel[1], rel[0]) - heading, math.tau))
            out.append(Target(len(out), "board", p, az,
                              math.degrees(math.atan2(rel[2], horiz)),
                              float(np.linalg.norm(rel)), b.name))
    return out


def view_angles_deg(eye: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                    points: np.ndarray) -> np.ndarray:
    """Angular distance [deg] (k,) of ``points`` (k, 3) from the ray origin + s direction,
    s >= 0, as seen from ``eye``: the smallest angle at the eye between a point and any point
    of the ray (its far end seen in ``direction``).

    The angle to eye -> origin + s u is smallest at s = 0, at s -> inf, or at the one interior
    stationary point s* = (beta alpha - gamma A) / (gamma alpha - beta), with a = origin - eye,
    alpha = a.u, A = |a|^2, beta = b.a, gamma = b.u for the unit direction b to a point.
    """
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    a = np.asarray(origin, float) - eye
    b = np.asarray(points, float) - eye
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    alpha, big_a = float(a @ u), float(a @ a)
    beta, gamma = b @ a, b @ u
    cos0 = beta / math.sqrt(big_a) if big_a > 0 else np.full(len(b), -1.0)
    best = np.maximum(cos0, gamma)
    den = gamma * alpha - beta
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (beta * alpha - gamma * big_a) / den
    ok = np.isfinite(s) & (s > 0)
    if ok.any():
        p = a[None, :] + s[ok, None] * u[None, :]
        cos_s = np.sum(b[ok] * p, axis=1) / np.linalg.norm(p, axis=1)
        best[ok] = np.maximum(best[ok], cos_s)
    return np.degrees(np.arccos(np.clip(best, -1.0, 1.0)))


class GestureSweep:
    """Runs a sweep: one runner (scene model, solver) for every target."""

    def __init__(self, scene: Scene, spec: SweepSpec = SweepSpec()) -> None:
        self.scene = scene
        self.spec = spec
        self.runner = GestureRunner(scene, spec.gesture, spec.world)
        self.eye, self.heading = eye_pose(self.runner)
        self.targets = make_targets(scene, spec, self.eye, self.heading)
        self.visitor_eye = np.array([*scene.task.human_start, spec.eye_height])
        self._board_names = [b.name for b in scene.boards]
        self._board_xyz = np.array([b.panel_center(spec.world.hall) for b in scene.boards])

    def records(self, progress: bool = False) -> Iterator[dict]:
        """One record per target, in order (a tqdm bar on stderr with ``progress``)."""
        for t in tqdm(self.targets, desc="gestures", unit="gesture", disable=not progress,
                      dynamic_ncols=True):
            yield self.measure(t)

    def measure(self, target: Target) -> dict:
        """Run one target's gesture and describe it (the fields of docs/gestures.md): an
        invalid gesture (GestureRunner) is neither on target nor reachable-and-measured, and
        has no picked board; a non-finite number is null."""
        out = self.runner.run(target.xyz)
        ik = out["ik_error_deg"]
        rec = {
            "index": target.index, "kind": target.kind, "board": target.board,
            "azimuth_deg": _finite(target.azimuth_deg),
            "elevation_deg": _finite(target.elevation_deg),
            "distance_m": _finite(target.distance_m),
            "reachable": None if ik is None else bool(ik <= self.spec.tolerance_deg),
        }
        rec.update(out)
        rec["on_target"] = bool(out["valid"] and rec["reachable"]
                                and out["settle_time"] is not None
                                and out["pointing_error_deg"] <= self.spec.tolerance_deg)
        rec["picked_board"], rec["board_correct"], rec["board_view_deg"] = None, None, None
        if target.kind == "board" and len(self._board_names) and out["valid"]:
            data = self.runner.data
            origin, axis = self.runner.robot.hand_axis(data, out["arm"])
            ang = view_angles_deg(self.visitor_eye, origin, axis, self._board_xyz)
            if np.isfinite(ang).all():
                picked = self._board_names[int(np.argmin(ang))]
                rec["picked_board"] = picked
                rec["board_correct"] = picked == target.board
                rec["board_view_deg"] = {n: float(v) for n, v in zip(self._board_names, ang,
                                                                     strict=True)}
        return rec


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def run_sweep(scene: Scene, spec: SweepSpec, out_dir: str | Path, *,
              progress: bool = False) -> list[dict]:
    """Run every target and write DIR/gestures.jsonl (whole or not at all: lines go to a
    temporary file, flushed as they come, that replaces the old file at the end)."""
    check_sweep(scene, spec)
    sweep = GestureSweep(scene, spec)
    path = Path(out_dir) / GESTURES_FILE
    records = []
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        for rec in sweep.records(progress):
            records.append(rec)
            f.write(json.dumps(rec, allow_nan=False) + "\n")
            f.flush()
        os.fsync(f.fileno())
    return records


def read_records(path: str | Path) -> list[dict]:
    """The records of a gestures.jsonl file."""
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
