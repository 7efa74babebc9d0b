"""The parameters of a group of visitors (configuration keys ``group.*``;
guide_sim.visitors.group): how many walk together and the group forces of Moussaid, Perozo,
Garnier, Helbing & Theraulaz, "The walking behaviour of pedestrian social groups and its
impact on crowd dynamics", PLoS ONE 5(4):e10047, 2010 (their fitted values), and when a member
counts as left behind (the issue's metric)."""

from __future__ import annotations

from dataclasses import dataclass

from guide_sim.scene.loader import MAX_GROUP
from planner.params import Checked, param, require


@dataclass(frozen=True)
class GroupParams(Checked):
    """A group of visitors guided together (docs/groups.md).

    Attributes:
        size: How many visitors walk together: 1 (one visitor: the trials as before) to 5;
            -1 (the default): the scene's ``[group] size`` (1 for a scene without one).
        seed: Mixed with the trial seed and a member's index into that member's own stream
            (its own draw: its perception's observer error, its model draws or its sampled
            person); member 0, the guided visitor of a one-visitor trial, keeps the trial's.
        beta_gaze: beta_1 [1/s per rad] of the gaze force f_vis = -beta_1 alpha V: a member
            that must turn its head by alpha beyond its vision field to see the group's centre
            slows (Moussaid et al. 2010, fitted beta_1 = 4).
        beta_coherence: beta_2 [m/s^2] of the attraction towards the group's centre, on while
            a member is farther from it than (n - 1) / 2 m (Moussaid et al. 2010: 3).
        beta_repulsion: beta_3 [m/s^2] of the repulsion between members closer than d0
            (Moussaid et al. 2010: 1).
        d0: Members closer than this [m] push each other apart (Moussaid et al. 2010: 0.8 m).
        vision_half_angle: Half the vision field [deg] within which a member sees the
            group's centre without turning its head (Moussaid et al. 2010: 90 deg).
        speed_intercept: v(n) = speed_intercept - speed_slope n [m/s], the mean speed of a
            group of n at low density (Moussaid et al. 2010: 1.26 m/s) ...
        speed_slope: ... falling by this per member [m/s] (0.04 m/s); a member walks its own
            step at v(n) / v(1) of its speed alone.
        tau: Relaxation time [s] of a member's velocity towards its own walking velocity (the
            social force model's 0.5 s: Helbing & Molnar, Phys. Rev. E 51, 1995; Moussaid et
            al. 2010 take the same).
        max_speed: A member never walks faster than this [m/s] (1.3 times the model
            visitor's top speed, 1.2 m/s: the social force model's v_max = 1.3 v_0).
        left_behind_distance: A member farther than this [m] from every other member ...
        left_behind_time: ... for longer than this [s] is left behind (the issue's metric; a
            guide robot checks that nobody is, SPENCER, Triebel et al. 2016).
        start_clearance: A member starts at least this far [m] (centre to centre) from the
            robot's start (the robot's and a visitor's radii with a margin, ours).
    """

    size: int = param(-1, -1, MAX_GROUP)
    seed: int = param(0, 0, 2**31 - 1)
    beta_gaze: float = param(4.0, 0.0, 20.0)
    beta_coherence: float = param(3.0, 0.0, 20.0, unit="m/s^2")
    beta_repulsion: float = param(1.0, 0.0, 20.0, unit="m/s^2")
    d0: float = param(0.8, 0.3, 3.0, unit="m")
    vision_half_angle: float = param(90.0, 10.0, 180.0, unit="deg")
    speed_intercept: float = param(1.26, 0.5, 2.0, unit="m/s")
    speed_slope: float = param(0.04, 0.0, 0.1, unit="m/s")
    tau: float = param(0.5, 0.05, 5.0, unit="s")
    max_speed: float = param(1.56, 0.5, 3.0, unit="m/s")
    left_behind_distance: float = param(5.0, 0.5, 50.0, unit="m")
    left_behind_time: float = param(5.0, 0.0, 600.0, unit="s")
    start_clearance: float = param(0.8, 0.6, 5.0, unit="m")

    def _check(self) -> None:
        require(self.size != 0, "size", self.size,
                f"-1 (the scene's [group] size) or 1 to {MAX_GROUP}")
        require(self.speed_intercept - self.speed_slope * MAX_GROUP > 0.0, "speed_slope",
                self.speed_slope, f"a group of {MAX_GROUP} still walking: speed_intercept - "
                f"{MAX_GROUP} speed_slope > 0")


def effective_size(scene_size: int, params: GroupParams) -> int:
    """How many visitors a trial guides: ``group.size``, or the scene's when -1."""
    return scene_size if params.size < 0 else params.size


def speed_factor(n: int, params: GroupParams) -> float:
    """v(n) / v(1): a member of a group of ``n`` walks at this share of its speed alone."""
    one = params.speed_intercept - params.speed_slope
    return (params.speed_intercept - params.speed_slope * n) / one
