"""The default layout of a recording in the rerun viewer (a default, not forced: a user's own
layout wins)."""

from __future__ import annotations

import rerun.blueprint as rrb

from guide_sim.scene import Scene

METRIC_PLOTS = (("distance", "visitor-robot distance [m]"),
                ("p_destination", "p(destination)"),
                ("pointing_error_deg", "pointing error [deg]"),
                ("plan_cost", "plan cost"),
                ("plan_latency_ms", "plan latency [ms]"),
                ("p_follower", "p(follower): the guide's belief (mcts-adaptive)"))
"""The metrics over time, one plot each (``metrics/<name>``): their scales differ by orders of
magnitude, so one shared axis would flatten all but the largest."""


def default_blueprint(scene: Scene) -> rrb.Blueprint:
    """The hall in 3D; beside it the hall seen from straight above, one plot per metric over
    time and the robot's speech.

    The top-down view is a second 3D view of the same ``world/**`` and ``planner/**``
    entities with its eye above the hall centre, north up (a user can still orbit it),
    rather than a Spatial2DView of separately logged 2D copies: nothing is logged twice (the
    file stays as small and the logging as cheap), the arms and the fan appear in plan view
    exactly where the 3D view has them, and rerun's 2D views use image coordinates (y down),
    which would mirror the hall's y axis.
    """
    w, h = scene.hall_size
    eye = rrb.EyeControls3D(position=(w / 2, -0.55 * h, 0.9 * max(w, h)),
                            look_target=(w / 2, h / 2, 0.0), eye_up=(0.0, 0.0, 1.0))
    # Three degrees off vertical, from the south: north is up in the view and the eye's
    # look direction is never parallel to the scene's up axis (+z), which orbiting keeps.
    z = 1.25 * max(w, h)
    above = rrb.EyeControls3D(position=(w / 2, h / 2 - 0.05 * z, z),
                              look_target=(w / 2, h / 2, 0.0), eye_up=(0.0, 0.0, 1.0))
    contents = ["+ world/**", "+ planner/**"]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="hall", origin="/", contents=contents, eye_controls=eye),
            rrb.Vertical(
                rrb.Spatial3DView(name="top-down", origin="/", contents=contents,
                                  eye_controls=above),
                rrb.Grid(*(rrb.TimeSeriesView(name=label, origin=f"metrics/{name}")
                           for name, label in METRIC_PLOTS), grid_columns=2),
                rrb.TextLogView(name="speech", origin="log"),
                row_shares=[3, 3, 1],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )
