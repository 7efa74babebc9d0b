"""Parameters of the simulated visitors, gathered for the trial configuration.

The independent visitor (``--visitor sfm``) is a *population*: each trial samples one person
from the distributions below (guide_sim.visitors.population). A sampled quantity is declared
as its population mean ``X`` and spread ``X_sd``; the range declared on ``X`` is the range the
literature gives for individuals, so a mean outside it is refused and every sampled value is
kept inside it (a normal distribution truncated there).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from guide_sim.scene.hall import HUMAN_RADIUS, ROBOT_RADIUS
from guide_sim.scene.loader import MAX_BYSTANDERS
from guide_sim.visitors.fitted import fitted
from planner.params import Checked, param, require

FOLLOWER_RAMP = 0.05
"""The narrowest spacing [m] between a follower's stop distance (its personal distance plus
both bodies' radii) and its gap: a mean gap closer is refused, a drawn one raised to it."""


@dataclass(frozen=True)
class ExhibitParams(Checked):
    """The pull of the boards a visitor passes (configuration keys ``visitor.exhibits.*``):
    a board that comes within ``notice_distance`` in sight draws the visitor with its sampled
    attention as probability, once per board; drawn, it walks to the board's view point, looks
    for a sampled dwell time and walks on (guide_sim.visitors.exhibits).

    Attributes:
        attention: Mean probability [0-1] that a visitor stops at a board it passes (sampled per
            visitor; fitted, guide_sim/data/follower_fit.json and docs/visitors.md; other
            visitors of a hall may set their own). Its range is Serrell's (1997, "Paying
            attention: the duration and allocation of visitors' time in museum exhibitions",
            Curator 40(2)): across 108 exhibitions, most visitors stop at fewer than half of the
            elements (they are not "diligent visitors").
        attention_sd: Spread [0-1] of the attention between visitors (ours).
        notice_distance: A board's view point within this [m] and in line of sight is a board
            the visitor passes (ours; Bitgood 2006, "An analysis of visitor circulation:
            movement patterns and the general value principle", Curator 49(4): an exhibit
            draws the more the less it costs to reach, so far ones are passed by).
        dwell_median: Median time [s] a visitor looks at a board it stopped at: 17 s, the
            median viewing time of works of art in Smith & Smith 2001 ("Spending time on
            art", Empirical Studies of the Arts 19(2)); the range spans that and the 21 s of
            its replication (Smith, Smith & Tinio 2017, Psychology of Aesthetics, Creativity,
            and the Arts 11(1)).
        dwell_sigma: Log-normal spread of the dwell time: sqrt(2 ln(mean / median)) with Smith
            & Smith's mean 27.2 s and median 17 s.
        dwell_max: Longest dwell [s] (ours: longer draws are cut here).
        view_radius: A visitor within this [m] of a board's view point has reached it (the
            goal radius of the planner's visitor model, 0.5 m, prediction.motion.goal_radius).
    """

    attention: float = param(fitted("visitor.exhibits.attention"), 0.0, 0.5)
    attention_sd: float = param(0.1, 0.0, 0.5)
    notice_distance: float = param(4.0, 0.0, 20.0, unit="m")
    dwell_median: float = param(17.0, 10.0, 30.0, unit="s")
    dwell_sigma: float = param(0.97, 0.0, 2.0)
    dwell_max: float = param(120.0, 1.0, 600.0, unit="s")
    view_radius: float = param(0.5, 0.05, 5.0, unit="m")

    def _check(self) -> None:
        require(self.dwell_median <= self.dwell_max, "dwell_median", self.dwell_median,
                f"at most dwell_max ({self.dwell_max:g} s)")


@dataclass(frozen=True)
class FollowerParams(Checked):
    """The independent visitor, a follower from the pedestrian-following literature
    (configuration keys ``visitor.follower.*``; guide_sim.visitors.following).

    Attributes:
        free_speed: Mean free walking speed [m/s] of the population, sampled per visitor:
            1.34 m/s with a spread of 0.26 m/s (Weidmann 1993, "Transporttechnik der
            Fussgaenger", ETH Zuerich, Schriftenreihe IVT 90); the range holds 95 % of
            Weidmann's walkers, 1.34 +- 2 x 0.26 m/s.
        free_speed_sd: Spread [m/s] of the free speed between visitors (Weidmann 1993).
        gap: Mean spacing [m], centre to centre, at which a follower walks at its free speed behind
            a leader (sampled per visitor; fitted, docs/visitors.md); closer it walks slower,
            linearly down to a stop at its personal distance (``personal_distance`` below, plus
            both body radii). The range is the weakly constrained regime of Jelic et al. 2012
            ("Properties of pedestrians walking in line: fundamental diagrams", Phys. Rev. E
            85:036111), 1.1-3 m, in which walkers adapt their speed to the spacing; beyond 3 m they
            walk freely.
        gap_sd: Spread [m] of the gap between visitors (ours).
        side_offset: Mean distance [m] to the side of the leader's walking direction at which a
            follower walks (sampled per visitor, on its left or its right with equal chance;
            fitted, docs/visitors.md): 0 is single file, right behind the leader (Jelic et al.
            2012); pairs walking together at low density walk abreast (Moussaid et al. 2010, "The
            walking behaviour of pedestrian social groups and its impact on crowd dynamics", PLoS
            ONE 5(4):e10047), here at least the personal distance beside the robot. The range, from
            single file to abreast 0.45 m farther than that, is ours.
        side_offset_sd: Spread [m] of the side offset between visitors (ours).
        delay: Mean reaction delay [s] to the leader (sampled per visitor): the follower
            steers at, and matches the speed of, the leader as it was this long ago. The range
            is the delays of following, 0.5-1 s (Rio, Rhea & Warren 2014, "Follow the leader:
            visual control of speed in pedestrian following", J. Vision 14(2):4; Fehrenbach et
            al. 2015, "Time-delayed follow-the-leader model for pedestrians walking in line",
            arXiv 1412.7537).
        delay_sd: Spread [s] of the delay between visitors (ours).
        personal_distance: Mean gap [m] a follower keeps between its body and the robot's
            (and the other bodies') while walking (sampled per visitor; fitted,
            docs/visitors.md): HL's social margin and the spacing at which it stops. The
            range runs from the far phase of Hall's intimate zone, 0.15 m, to the end of the
            close phase of his personal zone, 0.75 m (Hall 1966, "The Hidden Dimension"), about
            the 0.45 m inner limit of the personal zone people keep from robots too: they let a
            robot come that close, about 40 % of Walters et al. 2005's subjects into the
            intimate zone ("The influence of subjects' personality traits on personal spatial
            zones in a human-robot interaction experiment", RO-MAN), and the distance at which
            people accept a robot walking with them differs between them (Siebert et al. 2020,
            "The influence of distance and lateral offset of Follow Me robots on user
            perception", Front. Robot. AI 7:74: 0.5-2 m studied, closer preferred by some). A
            follower farther than that still walks slower the closer it is (``gap``).
        personal_distance_sd: Spread [m] of the personal distance between visitors (fitted; the
            range ours).
        speed_gain: Gain c [1/s] of speed matching, a = c (v_leader(t - delay) - v): the
            follower's acceleration nulls the difference between the leader's delayed speed and
            its own (the speed model Rio et al. 2014 found to fit; the value ours).
        relaxation: Time [s] in which the follower relaxes its speed to what the spacing
            allows: 0.5 s, the relaxation time of the social force model (Helbing & Molnar
            1995, "Social force model for pedestrian dynamics", Phys. Rev. E 51:4282); the
            relaxation that damps the instability of a delayed follower (Fehrenbach et al.
            2015).
        influence_range: A leader farther than this [m] no longer steers the follower: about
            5 m, beyond which neighbours no longer influence a walker (Rio, Dachner & Warren
            2018, "Local interactions underlying collective motion in human crowds", Proc. R.
            Soc. B 285:20180611).
        lost_time: A leader out of sight for longer than this [s] is lost (ours) ...
        search_time: ... and looked for, at the place it was last seen, for at most this [s]
            before the visitor falls back to its own plan (ours).
        max_speed: Fastest walk [m/s], when it catches up (ours: below the walk-run
            transition, about 2 m/s).
        horizon: How far ahead navground's HL looks for collisions [m] (navground default).
        eta: HL's time to stop before an obstacle [s] (Guzzi et al. 2013; navground default).
        tau: HL's velocity relaxation time [s] (navground default).
        safety_margin: Clearance kept from walls and obstacles [m] (ours).
        switch_rate: Hazard rate [1/s] of dropping its own intended board for another (ours:
            once in two minutes on average).
        board_radius: A leader within this [m] of a board's view point has shown that board
            (ours) ...
        stopped_board_radius: ... and so has a leader that stops with a board's view point
            within this [m] (a board the visitor has looked at excepted): the far limit of
            Hall's social distance, 3.6 m (Hall 1966, "The Hidden Dimension").
        waypoint_tolerance: A waypoint counts as reached within this [m] ...
        min_progress: ... or given up once a decision period brought it less than this [m]
            closer (blocked, e.g. by the robot's body: ours).
    """

    free_speed: float = param(1.34, 0.82, 1.86, unit="m/s")
    free_speed_sd: float = param(0.26, 0.0, 1.0, unit="m/s")
    gap: float = param(fitted("visitor.follower.gap"), 1.1, 3.0, unit="m")
    gap_sd: float = param(0.4, 0.0, 2.0, unit="m")
    side_offset: float = param(fitted("visitor.follower.side_offset"), 0.0, 1.5, unit="m")
    side_offset_sd: float = param(0.3, 0.0, 1.5, unit="m")
    delay: float = param(0.75, 0.5, 1.0, unit="s")
    delay_sd: float = param(0.15, 0.0, 1.0, unit="s")
    personal_distance: float = param(fitted("visitor.follower.personal_distance"), 0.15, 0.75,
                                     unit="m")
    personal_distance_sd: float = param(fitted("visitor.follower.personal_distance_sd"), 0.0,
                                        0.3, unit="m")
    speed_gain: float = param(1.0, 0.0, 10.0, unit="1/s")
    relaxation: float = param(0.5, 0.05, 10.0, unit="s")
    influence_range: float = param(5.0, 1.0, 20.0, unit="m")
    lost_time: float = param(2.0, 0.0, 60.0, unit="s")
    search_time: float = param(10.0, 0.0, 600.0, unit="s")
    max_speed: float = param(2.0, 1.86, 5.0, unit="m/s")
    horizon: float = param(5.0, 0.0, 50.0, low_open=True, unit="m")
    eta: float = param(0.5, 0.0, 10.0, low_open=True, unit="s")
    tau: float = param(0.125, 0.0, 10.0, low_open=True, unit="s")
    safety_margin: float = param(0.1, 0.0, 1.0, unit="m")
    switch_rate: float = param(1.0 / 120.0, 0.0, 1.0, unit="1/s")
    board_radius: float = param(2.0, 0.0, 20.0, unit="m")
    stopped_board_radius: float = param(3.6, 0.0, 50.0, unit="m")
    waypoint_tolerance: float = param(0.5, 0.01, 5.0, unit="m")
    min_progress: float = param(0.1, 0.0, 5.0, unit="m")


@dataclass(frozen=True)
class BystanderParams(Checked):
    """Other visitors of the hall (configuration keys ``bystanders.*``;
    guide_sim.visitors.bystanders): each walks from board to board on its own plan, dwells at
    each board (the dwell time of ``visitor.exhibits.*``), and walks with navground's HL like
    the independent visitor (``visitor.follower.*``: horizon, eta, tau, safety margin, top
    speed; ``visitor.personal_distance`` from everyone else), avoiding the robot, the guided
    visitor and each other.

    Attributes:
        count: How many bystanders the hall holds; -1 (the default): the scene's
            ``[bystanders] count`` (0 for a scene without one). Any other value overrides
            the scene's.
        seed: Mixed with the trial seed into the bystanders' own stream (where they start,
            their speeds, boards, spots and dwell times): the same seed, the same crowd.
        speed: Mean preferred walking speed [m/s] of a bystander (sampled per bystander):
            1.3 m/s, about the normal walking speed of adults aged 20 to 69 in the
            meta-analysis of Bohannon & Williams Andrews 2011 ("Normal walking speed: a
            descriptive meta-analysis", Physiotherapy 97(3)), whose age and sex groups range
            from about 0.94 to 1.43 m/s: the range here, rounded out.
        speed_sd: Spread [m/s] of the speed between bystanders (ours: the spread of that
            meta-analysis' group means under 70 years).
        spot_radius: A bystander looks at a board from a spot drawn uniformly within this
            [m] of its view point (ours: people at an exhibit spread over about Hall's
            personal zone, 1.2 m).
        start_gap: Bystanders start at least this far [m] (centre to centre) from the robot,
            the visitor and each other: d_p = 1.2 m, the outer limit of Hall's personal zone
            (Hall 1966); at least the robot's and a visitor's body radii (0.6 m), or bodies
            start overlapping.
        update_period: navground re-plans each walking bystander's velocity every this [s];
            between updates it keeps it (ours: shorter than a walker's reaction delay to
            others, 0.5-1 s, Rio, Rhea & Warren 2014, see ``visitor.follower.delay``; a tenth
            of the cost of re-planning every control period).
    """

    count: int = param(-1, -1, MAX_BYSTANDERS)
    seed: int = param(0, 0, 2**31 - 1)
    speed: float = param(1.3, 0.9, 1.5, unit="m/s")
    speed_sd: float = param(0.1, 0.0, 1.0, unit="m/s")
    spot_radius: float = param(1.0, 0.0, 5.0, unit="m")
    start_gap: float = param(1.2, ROBOT_RADIUS + HUMAN_RADIUS, 10.0, unit="m")
    update_period: float = param(0.2, 0.001, 1.0, unit="s")


@dataclass(frozen=True)
class VisitorParams(Checked):
    """Parameters of the simulated visitors (configuration keys ``visitor.*``).

    Attributes:
        personal_distance: The gap [m] the ``model`` visitor and the bystanders keep between
            their bodies and the robot's while walking (the follower draws its own,
            ``follower.personal_distance``): 0.45 m, the inner limit of Hall's personal zone
            (Hall 1966; Walters et al. 2005 and Rossi et al. 2020 found people keep it from
            robots too, see planner.prediction.PredictionParams, the planner's own belief of
            it). A gap
            between the bodies' surfaces, not the personal distance d_p = 1.2 m of the
            metrics (``metrics.d_personal``, the zone's outer limit, between centres).
        mismatched_legibility_scale: A ``mismatched`` visitor perceives each behavior's
            legibility gain xi scaled by this.
        follower: The independent visitor (``--visitor sfm``).
        exhibits: How the independent visitor is drawn by the boards it passes (any visitor
            of the hall with a plan of its own can share it).
    """

    personal_distance: float = param(0.45, 0.0, 3.0, unit="m")
    mismatched_legibility_scale: float = param(0.75, 0.0, 10.0, low_open=True)
    follower: FollowerParams = field(default_factory=FollowerParams)
    exhibits: ExhibitParams = field(default_factory=ExhibitParams)
