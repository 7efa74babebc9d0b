"""The compiled kernels a trial's control periods call, compiled before the trial's clock.

numba compiles a kernel (or loads it from its on-disk cache) at its first call. A guide
compiles its own kernels when it is built (planner.mcts_guide, planner.group); the world's
kernels (the separation monitor, the base's guard, the visitor's tracking, the arm's hold, the
group's walk, and the planner's grid kernels the executors and perception call) were first
called inside the first trial of a process, so that trial's ``wall_time`` carried their
compiling (7-9 s per worker in a fresh tree, BENCHMARKS.md). :func:`compile_world` compiles
each for the types its callers pass, once per process, when a closed loop is built; a test
runs trials in a fresh interpreter and fails if their loops compile anything new.
"""

from __future__ import annotations

import functools

from numba import types

from guide_sim.sim.plants import base_guard, separation, visitor_tracking
from guide_sim.visitors import group
from planner import layout, paths

F, I = types.float64, types.int64
F1, F2, F3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
F1_READONLY = types.Array(types.float64, 1, "C", readonly=True)
B1, B2 = types.boolean[::1], types.boolean[:, ::1]

KERNELS = (
    (base_guard._clear_by_grid, (F,) * 9 + (F1_READONLY, I, I, F, F)),
    (separation._separate, (F,) * 6 + (F2, F2) + (F,) * 5),
    (separation._enforce, (F,) * 6 + (F2, F2) + (F,) * 5 + (F2,)),
    (separation.segments_clear, (F2, F2, F1, F)),
    (visitor_tracking._tracked_yielding, (F,) * 18),
    (group.walk_members, (F2, F2, F2, F1) + (F,) * 14 + (B1, I, I, F, F, F, B1, F1, B2, F2)),
    (layout.grid_index, (F, I)),
    (layout.segment_clear_xy, (F, F, F, F, F1, B1, I, I, F, F, F)),
    (paths._string_pull, (F2, B1, F1, F, I, I, F, F)),
)
"""Each kernel a control period calls from Python, with the argument types its caller passes
(the MuJoCo plant's own: :func:`physics_kernels`)."""


def physics_kernels() -> tuple:
    """The MuJoCo plant's kernels as :data:`KERNELS` lists them (imported here: a kinematic
    trial, or a command that runs none, loads no MuJoCo)."""
    from guide_sim.sim.plants import arm_hold

    return ((arm_hold.swings_into, (F2, F3, F1, F2, F, F)),)


@functools.cache
def compile_world(physics: bool) -> None:
    """Compile (or load from numba's cache) every kernel of :data:`KERNELS` (and with
    ``physics`` the MuJoCo plant's) for its types, without running it; once per process."""
    for kernel, signature in KERNELS + (physics_kernels() if physics else ()):
        kernel.compile(signature)
