"""Human motion prediction (section III-B): goal prediction, position prediction, the sampler.

The robot's influence enters through one legibility factor per (visitor, robot, behavior)::

    kappa = xi * (1 + share),   share = min(1, f_i / sum_k f_k)

where f_i is the social-force magnitude (eq. 14) of the robot at its position and the sum runs
over the positions of the behavior's sample arc around the visitor (symmetric about visitor ->
destination view point). Without a robot (or behavior ``None``) kappa = 1.

Goal prediction (eq. 5, read as the text says: guidance raises p(g_robot), more for pointing)::

    p(g) ∝ exp(beta_g * [V_g(s_l) - V_g(s_0)]) * (kappa if g == g_robot else 1)

Position prediction (eq. 6-7, exponent read as the Boltzmann advantage A = Q~ - V <= 0; the
printed division plus the text's "higher possibility" as the factor kappa, as eq. 5 is read)::

    pi_g(a | s) ∝ kappa * exp(beta_a * A_g(s, a) / kappa)   if s' in S_f
                  exp(beta_a * A_g(s, a))                   otherwise

with S_f the modality-impact fan: moves whose direction is within theta_m / 2 of visitor ->
robot. Division alone only flattens the fan's moves towards the preferred move, so no gesture
could make a detour step likelier than the straight one; the factor kappa lets a fan move that
is not the visitor's preferred move become the most likely one. Moves that would end within
``personal_distance`` of the robot's body get probability 0 (the visitor keeps its personal
space, and the robot's body is in the way).
The next position is distributed as the mixture sum_g p(g) pi_g(a | s); the K-draw sampler's
shared layer L estimates it, and its final draw is distributed exactly as the mixture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from planner.behaviors import Behavior
from planner.layout import Layout
from planner.mdp import MotionModel, solved
from planner.params import Checked, param
from planner.per_layout import per_layout
from planner.sample_area import SampleAreaParams, arc_positions
from planner.social_force import social_force_magnitude


@dataclass(frozen=True)
class PredictionParams(Checked):
    """Human-motion-prediction parameters; defaults are the paper's (section IV-A) where given.

    Attributes:
        d_social: Social distance of eq. 14 [m].
        k_n: Force fall-off length of eq. 14 [m] (ours; the paper does not give it).
        lambda_: Anisotropy of eq. 14 (1 = isotropic).
        theta_m: Total angle of the modality-impact fan [rad].
        history: l, the number of past steps used for goal prediction.
        beta_g, beta_a: Rationality of goal and action choice.
        w: Sub-optimality factor of eq. 6.
        samples: K, draws of the sampler.
        area: The behaviors' sample arc (used to normalise the force share).
        personal_distance: The gap [m] the visitor keeps between its body and the robot's
            while walking: no step ends closer (bodies as the layout's radii). 0.45 m is the
            inner limit of Hall's personal zone (Hall 1966, "The Hidden Dimension": personal
            distance 0.45-1.2 m), which people keep from robots too: Walters et al. 2005 (RO-MAN,
            "The influence of subjects' personality traits on personal spatial zones in a
            human-robot interaction experiment") found most approach a robot to within the
            personal zone, and Rossi et al. 2020 (arXiv 2009.01818) measured a mean approach
            distance of 0.48 m. Not the paper's (it has no personal-space term), nor the
            metrics' personal distance d_p = 1.2 m (the zone's outer limit, between centres).
        motion: The visitor's MDP.
    """

    d_social: float = param(2.0, 0.0, 20.0, unit="m")
    k_n: float = param(1.0, 0.0, 20.0, low_open=True, unit="m")
    lambda_: float = param(1.0, 0.0, 1.0)
    theta_m: float = param(np.pi / 3, 0.0, 2 * np.pi, low_open=True, unit="rad")
    history: int = param(2, 1, 10)
    beta_g: float = param(0.5, 0.0, 10.0)
    beta_a: float = param(0.5, 0.0, 10.0)
    w: float = param(1.0, 0.0, 10.0, low_open=True)
    samples: int = param(64, 1, 10_000)
    personal_distance: float = param(0.45, 0.0, 3.0, unit="m")
    area: SampleAreaParams = field(default_factory=SampleAreaParams)
    motion: MotionModel = field(default_factory=MotionModel)


@dataclass(frozen=True)
class Guidance:
    """What the visitor perceives of the robot: its behavior and base position [m]."""

    behavior: Behavior
    robot_xy: tuple[float, float]


@dataclass(frozen=True)
class Prediction:
    """One step of prediction from a visitor history.

    Attributes:
        goal_probabilities: (n_goals,) p(g), in ``layout.goal_names`` order.
        next_cells: (m,) cells reachable in one step with non-zero probability.
        next_xy: (m, 2) their centres [m].
        next_probabilities: (m,) the analytic mixture probability of each.
        layer_probabilities: (m,) the sampler's normalised layer L over ``next_cells``.
        samples_xy: (K, 2) the K sampled next positions.
        final_xy: (2,) the final draw from the layer: the predicted next position.
    """

    goal_probabilities: np.ndarray
    next_cells: np.ndarray
    next_xy: np.ndarray
    next_probabilities: np.ndarray
    layer_probabilities: np.ndarray
    samples_xy: np.ndarray
    final_xy: np.ndarray

    @property
    def mean_xy(self) -> np.ndarray:
        return self.next_probabilities @ self.next_xy


def categorical(rng: np.random.Generator, probs: np.ndarray) -> np.ndarray:
    """One draw per row of (B, n) probabilities (rows sum to 1)."""
    return categorical_from(probs, rng.random(probs.shape[:-1]))


def categorical_from(probs: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF draws per row of (..., n) probabilities with uniforms ``u`` (...) in [0, 1)."""
    cdf = np.cumsum(probs, axis=-1)
    return np.minimum((cdf < u[..., None] * cdf[..., -1:]).sum(axis=-1), probs.shape[-1] - 1)


@dataclass(frozen=True)
class PredictorKernel:
    """The arrays of the prediction model that a compiled search reads (planner/rollouts.py),
    computed once per layout and model.

    Attributes:
        V: (G, n_cells) optimal values per goal, unreachable cells set 100 below the lowest
            finite value (finite, for eq. 5's differences).
        advantage_by_cell: (n_cells, G, n_a) Boltzmann advantages A = Q~ - V (eq. 6-7);
            -inf where a move is undefined.
        offsets: (n_a, 2) displacement [m] of each action on the grid.
        directions: (n_a, 2) unit direction of each action (0 for standing).
        moving: (n_a,) whether an action moves (False for standing).
        reachable: (G, n_cells) whether a goal is reachable from a cell.
        keep_away: Smallest centre distance [m] a step may end at from the robot (personal
            distance plus both radii).
    """

    V: np.ndarray
    advantage_by_cell: np.ndarray
    offsets: np.ndarray
    directions: np.ndarray
    moving: np.ndarray
    reachable: np.ndarray
    keep_away: float


def _guidance_args(guidance: Guidance | None
                   ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(robot_xy (1, 2), xi (1,), radius (1,)) of one visitor's guidance; None without."""
    if guidance is None:
        return None, None, None
    b = guidance.behavior
    return (np.array([guidance.robot_xy], float), np.array([b.legibility_gain]),
            np.array([b.sample_radius]))


class HumanMotionPredictor:
    """The paper's prediction model on one layout, vectorised over batches of visitors."""

    def __init__(self, layout: Layout, params: PredictionParams | None = None) -> None:
        self.layout = layout
        self.params = params or PredictionParams()
        self.values, self.actions, self.transitions = solved(layout, self.params.motion,
                                                             w=self.params.w)
        # Read-only, so the predictors of one layout and model share them (a group's members
        # each build one).
        self.kernel, self._snap = per_layout(layout, ("predictor", self.params), self._arrays)
        k = self.kernel
        self._V, self._adv_by_cell, self._off = k.V, k.advantage_by_cell, k.offsets
        self._off2 = (self._off**2).sum(axis=1)
        self._reachable, self._dir, self._moving = k.reachable, k.directions, k.moving
        self._centers = layout.flat_centers()
        self._offsets = self.params.area.offsets
        self._dest = layout.destination
        self._keep_away = k.keep_away

    def _arrays(self) -> tuple[PredictorKernel, np.ndarray]:
        """The kernel's arrays and the nearest free cell of each cell (flat indices)."""
        layout, V = self.layout, self.values.V
        floor = np.min(V[np.isfinite(V)]) - 100.0
        adv = self.values.advantage  # (G, n_cells, n_a)
        kernel = PredictorKernel(
            V=np.where(np.isfinite(V), V, floor),
            advantage_by_cell=np.ascontiguousarray(adv.transpose(1, 0, 2)),
            offsets=self.actions.offset_m,
            directions=self.actions.offset_m / np.maximum(
                np.linalg.norm(self.actions.offset_m, axis=1, keepdims=True), 1e-12),
            moving=~self.actions.standing,
            reachable=np.isfinite(V),
            keep_away=(self.params.personal_distance + layout.robot_radius
                       + layout.human_radius))
        _, (iy, ix) = ndimage.distance_transform_edt(~layout.free_human, return_indices=True)
        return kernel, (iy * layout.shape[1] + ix).reshape(-1)  # nearest free cell

    # ---- batched building blocks (B visitors) --------------------------------------------

    def legibility(
        self,
        visitor_xy: np.ndarray,
        heading_xy: np.ndarray,
        robot_xy: np.ndarray,
        xi: np.ndarray,
        radius: np.ndarray,
    ) -> np.ndarray:
        """kappa (B,) = xi (1 + share), never below 1; 1 where xi == 0 (no robot). The floor
        only matters for xi below 1, which no behavior has (xi > 1) but a visitor that
        perceives a gesture poorly does (xi * q): a gesture barely perceived never repels."""
        p = self.params
        kw = dict(d_social=p.d_social, k_n=p.k_n, lambda_=p.lambda_)
        f_i = social_force_magnitude(visitor_xy, robot_xy, heading_xy, **kw)
        if p.lambda_ == 1.0:  # isotropic: every arc position is at the same distance
            f_sum = self._offsets.size * np.exp((p.d_social - radius) / p.k_n)
        else:
            dest = np.broadcast_to(self.layout.destination_xy, visitor_xy.shape)
            arc = arc_positions(visitor_xy, dest, 1.0, self._offsets)  # unit arc, scaled below
            arc = visitor_xy[:, None, :] + (arc - visitor_xy[:, None, :]) * radius[:, None, None]
            f_sum = social_force_magnitude(visitor_xy[:, None, :], arc, heading_xy[:, None, :],
                                           **kw).sum(axis=1)
        share = np.minimum(f_i / np.maximum(f_sum, 1e-300), 1.0)
        return np.where(xi > 0, np.maximum(xi * (1.0 + share), 1.0), 1.0)

    def goal_probabilities_batch(
        self, cur: np.ndarray, past: np.ndarray, kappa: np.ndarray
    ) -> np.ndarray:
        """p(g) (B, G) from current and l-steps-ago cells and the legibility factor."""
        logits = self.params.beta_g * (self._V[:, cur] - self._V[:, past]).T  # (B, G)
        logits[:, self._dest] += np.log(kappa)
        logits = np.where(self._reachable[:, cur].T, logits, -np.inf)
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        return p / p.sum(axis=1, keepdims=True)

    def action_probabilities_batch(
        self, cur: np.ndarray, visitor_xy: np.ndarray, robot_xy: np.ndarray, kappa: np.ndarray
    ) -> np.ndarray:
        """pi_g(a | s) (B, G, n_a) with the modality-impact fan."""
        to_robot = robot_xy - visitor_xy
        to_robot = to_robot / np.maximum(np.linalg.norm(to_robot, axis=1, keepdims=True), 1e-12)
        cos = to_robot @ self._dir.T  # (B, n_a)
        blocked = self.transitions.blocked[cur]  # (B, n_a)
        in_fan = (cos >= np.cos(self.params.theta_m / 2.0)) & self._moving & ~blocked
        divisor = np.where(in_fan, kappa[:, None], 1.0)  # (B, n_a)
        # Eq. 7 with the factor kappa: kappa * exp(beta_a * A / kappa) inside the fan.
        logits = (self.params.beta_a * self._adv_by_cell[cur] / divisor[:, None]
                  + np.log(divisor)[:, None, :])
        # Personal space: no step ends within personal_distance of the robot's body (standing
        # stays).
        # |s' - r|^2 = |s - r|^2 + 2 (s - r).offset + |offset|^2 for the moves not blocked.
        d = visitor_xy - robot_xy
        gap2 = (d * d).sum(axis=1)[:, None] + 2.0 * (d @ self._off.T) + self._off2
        into_robot = (gap2 < self._keep_away**2) & self._moving & ~blocked
        logits = np.where(into_robot[:, None, :], -np.inf, logits)
        logits -= logits.max(axis=2, keepdims=True)
        p = np.exp(logits)
        return p / p.sum(axis=2, keepdims=True)

    def influence(
        self, cur: np.ndarray, prev: np.ndarray, robot_xy: np.ndarray | None,
        xi: np.ndarray | None, radius: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(robot_xy (B, 2), kappa (B,)); without a robot kappa = 1 and the fan is neutral."""
        xy = self._centers[cur]
        if robot_xy is None or xi is None or radius is None:
            return xy + [1e3, 0.0], np.ones(cur.shape[0])  # far away: no fan, no body
        return robot_xy, self.legibility(xy, xy - self._centers[prev], robot_xy, xi, radius)

    def next_action_mixture(
        self,
        cur: np.ndarray,
        past: np.ndarray,
        prev: np.ndarray,
        robot_xy: np.ndarray | None,
        xi: np.ndarray | None,
        radius: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p(g) (B, G), pi_g(a|s) (B, G, n_a) and their mixture (B, n_a) for visitors at ``cur``.

        ``past`` is the cell l steps ago, ``prev`` one step ago (velocity direction); robot
        arguments None mean no robot.
        """
        robot_xy, kappa = self.influence(cur, prev, robot_xy, xi, radius)
        pg = self.goal_probabilities_batch(cur, past, kappa)
        pa = self.action_probabilities_batch(cur, self._centers[cur], robot_xy, kappa)
        return pg, pa, np.einsum("bg,bga->ba", pg, pa)

    def step(self, rng: np.random.Generator, cur: np.ndarray, past: np.ndarray,
             prev: np.ndarray, robot_xy: np.ndarray | None = None,
             xi: np.ndarray | None = None, radius: np.ndarray | None = None) -> np.ndarray:
        """Draw next cells (B,) from the exact mixture (equivalent to the K-draw final draw)."""
        _, _, mix = self.next_action_mixture(cur, past, prev, robot_xy, xi, radius)
        a = categorical(rng, mix)
        return self.transitions.next_cell[cur, a]

    # ---- one visitor, full Prediction record -----------------------------------------------

    def cell_center(self, cell: int) -> np.ndarray:
        """Centre (2,) [m] of a flat cell."""
        return self._centers[cell].copy()

    def snap(self, cells: np.ndarray) -> np.ndarray:
        """The nearest free cell of each cell (a body pushed into an obstacle's margin)."""
        return self._snap[cells]

    def history_cells(self, history_xy: np.ndarray) -> tuple[int, int, int]:
        """(current, l steps ago, one step ago) cells from a history (n >= 1, 2), oldest first."""
        h = np.asarray(history_xy, dtype=float).reshape(-1, 2)
        cells = self.snap(self.layout.to_cell(h))
        l = self.params.history
        return int(cells[-1]), int(cells[max(0, len(h) - 1 - l)]), int(cells[max(0, len(h) - 2)])

    def goal_probabilities(self, history_xy: np.ndarray, guidance: Guidance | None
                           ) -> np.ndarray:
        """p(g) (n_goals,) of :meth:`predict` for the same history and guidance, without
        drawing its samples (no random numbers)."""
        cur, past, prev = self.history_cells(history_xy)
        _, kappa = self.influence(np.array([cur]), np.array([prev]), *_guidance_args(guidance))
        return self.goal_probabilities_batch(np.array([cur]), np.array([past]), kappa)[0]

    def predict(
        self,
        history_xy: np.ndarray,
        guidance: Guidance | None,
        rng: np.random.Generator,
        *,
        samples: int | None = None,
    ) -> Prediction:
        """Goal and next-position prediction with the K-draw sampler of section III-B."""
        cur, past, prev = self.history_cells(history_xy)
        pg, pa, mix = self.next_action_mixture(
            np.array([cur]), np.array([past]), np.array([prev]), *_guidance_args(guidance))
        pa = pa[0]  # (G, n_a)
        K = samples or self.params.samples
        goals = categorical(rng, np.broadcast_to(pg[0], (K, pg.shape[1])))
        acts = categorical(rng, pa[goals])
        drawn = self.transitions.next_cell[cur, acts]
        mix_cell = np.zeros(self.layout.n_cells)
        np.add.at(mix_cell, self.transitions.next_cell[cur], mix[0])
        layer = np.bincount(drawn, minlength=self.layout.n_cells) / K
        cells = np.flatnonzero((mix_cell > 0) | (layer > 0))
        final = rng.choice(cells, p=layer[cells] / layer[cells].sum())
        return Prediction(
            goal_probabilities=pg[0],
            next_cells=cells,
            next_xy=self._centers[cells],
            next_probabilities=mix_cell[cells],
            layer_probabilities=layer[cells],
            samples_xy=self._centers[drawn],
            final_xy=self._centers[final],
        )

    def sample_batch(self, rng: np.random.Generator, cur: np.ndarray, past: np.ndarray,
                     prev: np.ndarray, robot_xy: np.ndarray | None = None,
                     xi: np.ndarray | None = None, radius: np.ndarray | None = None, *,
                     samples: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The K-draw sampler for B visitors at once: (drawn cells (B, K), final cells (B,)).

        Each of the K draws picks a goal from p(g) and an action from pi_g; the layer L is the
        histogram of the draws, so the final draw from the normalised layer is one of the K
        draws picked uniformly.
        """
        K = samples or self.params.samples
        pg, pa, _ = self.next_action_mixture(cur, past, prev, robot_xy, xi, radius)
        B = cur.shape[0]
        goals = categorical(rng, np.broadcast_to(pg[:, None, :], (B, K, pg.shape[1])))
        acts = categorical(rng, pa[np.arange(B)[:, None], goals])  # (B, K)
        drawn = self.transitions.next_cell[cur[:, None], acts]
        pick = rng.integers(0, K, size=B)
        return drawn, drawn[np.arange(B), pick]
