"""Beckoning, a third guiding behavior: the robot stops, turns to the visitor, waves it over
with the arm on its side and calls ("Please follow me to board C.").

The paper closes asking for "more types of guiding behaviors"; beckoning is the first added,
and the example of adding one (docs/architecture.md): this record and its registration, and
an executor for its kind (guide_sim/trial/beckoning.py). In the prediction model it is a
behavior like the other two: its legibility factor kappa raises the destination goal and the
modality-impact fan about the visitor -> robot line (planner.prediction) -- a visitor called
over walks towards the robot. Its values (docs/paper-reading.md says where each comes from):

- xi = 4: the paper's pointing value. A call is speech plus an arm gesture addressed to the
  visitor, as pointing is; the paper gives no value of its own for it.
- sample radius 3.6 m: the far limit of Hall's social zone (Hall 1966, 12 ft; the metrics'
  ``d_social``): a robot that calls stands ahead, where a visitor lagging behind still counts
  it as addressing it, beyond the pointing arc (2.2 m) and the leading one (3.0 m).
- speed 0.6 m/s and clearance 1 m: the pointing values (it drives to its spot as a pointing
  step does, and it needs room for the arm).

Importing this module registers the behavior (``behaviors.beckoning.*``) and its execution
kind; the guides that search over it name it (``mcts-beckoning``), ``mcts`` keeps the paper's
two.
"""

from __future__ import annotations

from planner.behaviors import Behavior, register_behavior, register_kind

BECKON = "drive-then-beckon"
"""Execution kind: drive to the spot (no further than a step at the behavior's speed), stop,
turn to the visitor, beckon with the arm on its side, look at it and call it over."""

register_kind(BECKON)

BECKONING = register_behavior(Behavior(
    "beckoning", legibility_gain=4.0, sample_radius=3.6, speed=0.6, kind=BECKON,
    clearance=1.0))
"""Beckoning guide: stop, turn, wave the visitor over and call it (xi = 4, radius 3.6 m)."""
