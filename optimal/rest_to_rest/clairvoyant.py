r"""The clairvoyant bound of a disturbed rest-to-rest episode: the least steps to the goal box, knowing the disturbance.

A disturbed episode adds to the control a known (once drawn) force :math:`n_k` on every step (force noise),
may kick the state by :math:`\delta` at the start of step :math:`j` (an impulse), and may simulate another
plant :math:`(\Phi, \Gamma)` than the episode's joint (model mismatch). Knowing all of it in advance,

.. math::

    x_N = z_N + \sum_{k=0}^{N-1} \Phi^{N-1-k}\Gamma\,u_k, \qquad
    z_{k+1} = \Phi\,(z_k + [k = j]\,\delta) + \Gamma\,n_k, \quad z_0 = x_0, \qquad |u_k| \le 1,

is still affine in the controls: :math:`z_N` is the free motion under the disturbance alone. With the goal
test on :math:`T x_N` (:math:`T` maps the plant's coordinates to those the goal box is stated in), "the box
can be reached in :math:`N` steps" is the box-inflation LP of :mod:`optimal.rest_to_rest.discrete`
(:func:`~optimal.rest_to_rest.discrete.box_inflation_lp`) with the offset :math:`T z_N - c`. The least
:math:`N_c` with :math:`s^*(N_c) \le 1` is what any control sequence could achieve with the disturbance known,
so no causal policy arrives earlier. Feasibility is not monotone in :math:`N` here, so :math:`N` is searched
upward from one; a horizon is skipped without an LP when a weak-duality bound
(:func:`~optimal.rest_to_rest.discrete.inflation_bound`, from the face directions and the dual directions of
the LPs solved so far) already exceeds one: exact, since such a bound is a lower bound on :math:`s^*(N)`.
The evidence for every :math:`N < N_c` (an LP value or a dual bound, each :math:`> 1`) is returned with the
LP solution at :math:`N_c`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.goal_box import GoalBox
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.discrete import (
    DUAL_MARGIN,
    box_inflation_lp,
    check_lp_steps,
    dual_direction,
    inflation_bound,
    reachable_columns,
    zoh_matrices,
)

FloatArray = npt.NDArray[np.float64]

EPISODE_TOLERANCE = 1e-6
"""How far above one the inflation of the episode's own controls may be at its arrival step (rounding of the
env's float steps against the matrix products) before the disturbance is called inconsistent with the episode."""

KEPT_DIRECTIONS = 4
"""Dual directions of the most recent LPs tried on every horizon before an LP is solved."""


@dataclass(frozen=True)
class ClairvoyantBound:
    """The least steps to the goal box with the disturbance known in advance, and its certificate."""

    steps: int
    """:math:`N_c` (0: the box is not reachable within :attr:`limit` steps)."""
    limit: int
    """The largest horizon searched."""
    controls: FloatArray = field(repr=False)
    """A control sequence of :math:`N_c` steps in ``[-1, 1]`` that reaches the box (empty without :math:`N_c`)."""
    inflation: float
    r""":math:`\|T x_{N_c} - c\|_\infty` in half-widths under :attr:`controls` (:math:`\le 1`; NaN without)."""
    lower_bounds: tuple[float, ...] = field(repr=False)
    r"""For :math:`N = 1, 2, \ldots` below :math:`N_c` (up to :attr:`limit` without it): a lower bound on
    :math:`s^*(N)`, each :math:`> 1` (the LP's value where one was solved, else a dual bound)."""
    source: str
    """``"lp"``: :attr:`controls` are the LP's; ``"episode"``: the episode's own controls, at its arrival step,
    where the LP's value came out above one by rounding only; ``""`` without :math:`N_c`."""
    lps: int
    """Linear programs solved."""
    skipped: int
    """Horizons proved unreachable by a dual bound without an LP."""

    @property
    def found(self) -> bool:
        """Whether the box is reachable within :attr:`limit` steps."""
        return self.steps > 0


@dataclass(frozen=True)
class _Data:
    """The scaled columns and the free-motion offsets of every horizon up to the limit."""

    columns: FloatArray
    r"""``(4, limit)``: column ``limit - 1 - k`` is :math:`T \Phi^k \Gamma` over the half-widths."""
    offsets: FloatArray
    """``(limit + 1, 4)``: row ``N`` is :math:`(T z_N - c)` over the half-widths."""
    reach: FloatArray
    """``(limit + 1, 4)``: row ``N`` is the sum of the absolute values of the last ``N`` columns (per face)."""

    def problem(self, steps: int) -> tuple[FloatArray, FloatArray]:
        """``(columns, offset)`` of the LP of ``steps`` steps."""
        return self.columns[:, self.columns.shape[1] - steps :], self.offsets[steps]


def _data(
    plant: ViscoElasticJoint, dt: float, box: GoalBox, x0: FloatArray, noise: FloatArray,
    impulse_step: int, kick: FloatArray, output: FloatArray, limit: int,
) -> _Data:  # fmt: skip
    """Build the LP data once: the columns of :func:`reachable_columns` and the disturbed free motion."""
    columns, _ = reachable_columns(plant, dt, limit)
    phi, gamma = zoh_matrices(plant, dt)
    scale = 1.0 / np.asarray(box.half_widths, dtype=np.float64)
    scaled = (output @ columns) * scale[:, None]
    offsets = np.empty((limit + 1, 4))
    z = x0.copy()
    offsets[0] = (output @ z - box.center) * scale
    for k in range(limit):
        if k == impulse_step:
            z = z + kick
        z = phi @ z + gamma * noise[k]
        offsets[k + 1] = (output @ z - box.center) * scale
    reach = np.zeros((limit + 1, 4))
    reach[1:] = np.cumsum(np.abs(scaled[:, ::-1]), axis=1).T
    return _Data(scaled, offsets, reach)


def clairvoyant_steps(
    plant: ViscoElasticJoint,
    dt: float,
    box: GoalBox,
    initial_state: npt.ArrayLike,
    limit: int,
    *,
    noise: npt.ArrayLike | None = None,
    impulse_step: int = -1,
    kick: npt.ArrayLike | None = None,
    output: npt.ArrayLike | None = None,
    episode_controls: npt.ArrayLike | None = None,
) -> ClairvoyantBound:
    r"""The least :math:`N \le` ``limit`` with which some :math:`|u_k| \le 1` brings the disturbed plant into ``box``.

    Parameters
    ----------
    plant
        The joint that is simulated (its :meth:`~ViscoElasticJoint.zoh` at ``dt``).
    box
        The goal box, in the coordinates ``output @ x`` (default: the plant's own).
    initial_state
        The plant's decoupled state at step 0.
    limit
        The largest horizon searched.
    noise
        The known force added on each step, as a fraction of ``u_max`` (as the control); at least ``limit``
        values, or ``None`` for none.
    impulse_step, kick
        The state jump ``kick`` (4 values, plant coordinates) at the start of step ``impulse_step`` (-1: none).
    output
        :math:`T`, 4 x 4 (default the identity).
    episode_controls
        The controls of an episode that arrived in exactly ``limit`` steps: the horizon ``limit`` is then
        feasible by construction, and they are its certificate if the LP's value there exceeds one by rounding
        (a ``RuntimeError`` if they do not reach the box: the disturbance is not the episode's).
    """
    limit = check_lp_steps(int(validation.positive("limit", limit)), dt)
    x0 = validation.finite_vector("initial_state", initial_state, 4)
    forces = np.zeros(limit) if noise is None else np.asarray(noise, dtype=np.float64).reshape(-1)
    if forces.size < limit or not np.all(np.isfinite(forces[:limit])):
        raise ValueError(f"noise must hold at least limit = {limit} finite values, got {forces.size}")
    jump = np.zeros(4) if kick is None else validation.finite_vector("kick", kick, 4)
    transform = np.eye(4) if output is None else np.asarray(output, dtype=np.float64).reshape(4, 4)
    data = _data(plant, dt, box, x0, forces, int(impulse_step), jump, transform, limit)
    return _Search(data, episode_controls).run(limit)


class _Search:
    """The upward search over horizons, with the dual directions of the LPs solved so far."""

    def __init__(self, data: _Data, episode_controls: npt.ArrayLike | None) -> None:
        """Bind the data; ``episode_controls`` are feasible at the limit."""
        self.data = data
        self.episode = None if episode_controls is None else np.asarray(episode_controls, dtype=np.float64).reshape(-1)
        self.directions: list[FloatArray] = []
        self.lps = self.skipped = 0

    def bound(self, steps: int) -> float:
        """The best cheap lower bound on :math:`s^*(N)`: the faces one by one, then the kept dual directions."""
        columns, offset = self.data.problem(steps)
        best = float(np.max(np.abs(offset) - self.data.reach[steps]))
        for y in self.directions:
            if best > 1.0 + DUAL_MARGIN:
                break
            best = max(best, inflation_bound(columns, offset, y))
        return best

    def solve(self, steps: int) -> tuple[float, FloatArray | None]:
        """:math:`s^*(N)` and its controls by one LP; its dual direction is kept."""
        columns, offset = self.data.problem(steps)
        result = box_inflation_lp(columns, offset)
        self.lps += 1
        if result.status != 0:
            return math.inf, None
        y = dual_direction(result)
        if y is not None:
            self.directions = [y, *self.directions[: KEPT_DIRECTIONS - 1]]
        return float(result.x[-1]), np.clip(result.x[:-1], -1.0, 1.0)

    def inflation_of(self, steps: int, controls: FloatArray) -> float:
        r""":math:`\|T x_N - c\|_\infty` in half-widths under ``controls``."""
        columns, offset = self.data.problem(steps)
        return float(np.max(np.abs(columns @ controls + offset)))

    def run(self, limit: int) -> ClairvoyantBound:
        """Search ``N = 1 .. limit`` upward."""
        lower: list[float] = []
        for steps in range(1, limit + 1):
            bound = self.bound(steps)
            if bound > 1.0 + DUAL_MARGIN:
                self.skipped += 1
                lower.append(bound)
                continue
            value, controls = self.solve(steps)
            if value <= 1.0 and controls is not None:
                inflation = self.inflation_of(steps, controls)
                return self._found(steps, controls, inflation, "lp", lower, limit)
            if steps == limit and self.episode is not None:
                return self._from_episode(steps, lower, limit)
            lower.append(max(value, bound))
        return ClairvoyantBound(0, limit, np.zeros(0), math.nan, tuple(lower), "", self.lps, self.skipped)

    def _from_episode(self, steps: int, lower: list[float], limit: int) -> ClairvoyantBound:
        """The episode's own controls at its arrival step, which the LP's rounding called unreachable."""
        assert self.episode is not None
        controls = np.clip(self.episode[:steps], -1.0, 1.0)
        if controls.size != steps:
            raise ValueError(f"episode_controls must hold limit = {steps} values, got {self.episode.size}")
        inflation = self.inflation_of(steps, controls)
        if inflation > 1.0 + EPISODE_TOLERANCE:
            raise RuntimeError(
                f"the episode's own controls end at inflation {inflation:.9g} > 1 at its arrival step {steps}: "
                "the disturbance given is not the one the episode had"
            )
        return self._found(steps, controls, inflation, "episode", lower, limit)

    def _found(
        self, steps: int, controls: FloatArray, inflation: float, source: str, lower: list[float], limit: int
    ) -> ClairvoyantBound:
        """The bound with its certificate."""
        return ClairvoyantBound(steps, limit, controls, inflation, tuple(lower), source, self.lps, self.skipped)
