"""A group's members in a recording: each member beside the guided visitor as a point with a
trail of its own colour (``world/group/member_<j>``, :data:`MEMBER_COLOURS`) and the group's
spread (``metrics/group_spread_m``), drawn at every decision from the plant's bodies (the
members' bodies are its first mocap bodies, guide_sim.trial.group)."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import rerun as rr

from guide_sim.recording.planner_drawing import TRAIL_Z
from guide_sim.recording.shapes import at_height
from guide_sim.recording.writer import Recorder
from guide_sim.sim import names
from guide_sim.sim.plants.plant import Plant
from guide_sim.summary.group_metrics import spread

MEMBER_COLOURS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (148, 103, 189), (23, 190, 207), (227, 119, 194))
"""RGB of members 1-4 (member 0 is the visitor: its own colour and trail)."""


def _draw(recorder: Recorder, t: float, trails: list[np.ndarray]) -> None:
    rows = recorder.rows
    for j, trail in enumerate(trails, start=1):
        colour = [MEMBER_COLOURS[(j - 1) % len(MEMBER_COLOURS)]]
        rows.add(f"world/group/member_{j}/trail", t, rr.LineStrips3D,
                 strips=[at_height(trail, TRAIL_Z)], colors=colour, radii=[0.03])
        rows.add(f"world/group/member_{j}/position", t, rr.Points3D,
                 positions=at_height(trail[-1:], 1.9), colors=colour, radii=[0.12])


def group_decision_hook(recorder: Recorder, members: int
                        ) -> Callable[[Plant, object, np.ndarray, float], None]:
    """An ``on_decision`` hook drawing the ``members`` (>= 1) beside the visitor."""
    trails: list[list[np.ndarray]] = [[] for _ in range(members)]

    def on_decision(p: Plant, cmd: object, history: np.ndarray, latency_ms: float) -> None:
        xy = np.asarray(p.bystanders_xy(), float).reshape(-1, 2)[:members]
        everyone = np.concatenate([np.asarray(p.visitor_xy(), float)[None], xy])
        for j in range(members):
            trails[j].append(xy[j].copy())
        t = p.sim_time
        recorder.later(functools.partial(_draw, recorder, t, [np.array(tr) for tr in trails]))
        recorder.log_scalars(t, {"group_spread_m": float(spread(everyone[None])[0])})

    return on_decision


def colour_members(model, members: int) -> None:
    """Give the bodies of members 1.. (the model's first ``members`` bystander bodies) their
    colours of :data:`MEMBER_COLOURS` in the recording and the video (only what is drawn
    changes: the physics reads no colour)."""
    for j in range(members):
        body = model.body(names.bystander(j)).id
        rgb = np.array(MEMBER_COLOURS[j % len(MEMBER_COLOURS)], float) / 255.0
        for g in np.flatnonzero(model.geom_bodyid == body):
            model.geom_rgba[g, :3] = rgb
