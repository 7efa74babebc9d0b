"""guide-sim: a physics-simulated humanoid tour-guide robot and its planners."""

from guide_sim.errors import GuideSimError

__all__ = ["GuideSimError"]
