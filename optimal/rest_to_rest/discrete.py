r"""The discrete-time optimum of the rest-to-rest environment: the least number of steps to its goal box.

The environment holds the force constant over each step of ``dt`` (the exact zero-order hold of the
shared model, :meth:`ViscoElasticJoint.zoh`) and terminates when the state enters its goal box: the
problem's grid (:class:`envs.models.goal_box.Discretisation`, ``task.discretisation()``).
After :math:`N` steps from :math:`x_0`,

.. math::

    x_N = \Phi^N x_0 + \sum_{k=0}^{N-1} \Phi^{N-1-k}\Gamma\,u_k, \qquad |u_k| \le 1,

is linear in the controls, so "can the box be reached in :math:`N` steps" is a linear program. We
solve the one that *inflates* the box least: minimise :math:`s` subject to
:math:`|x_N - c| \le s\,h` componentwise (:math:`c, h` the centre and half-widths of the box). The
box is reachable in :math:`N` steps iff :math:`s^*(N) \le 1`; at the optimal :math:`N^*` the same
solution is the control sequence that lands deepest inside the box (its slack to every face is at
least :math:`(1 - s^*) h`), which keeps the open-loop replay inside the box after the environment
rounds the actions to float32; and :math:`s^*(N^* - 1) > 1` is the evidence that no policy can do
it in fewer steps (nor enter the box earlier: any earlier entry would be a shorter feasible sequence).

From a state at rest, :math:`s^*` is non-increasing in :math:`N` (a zero-force step can be put
first), so :math:`N^*` is found by bisection; from any other initial state feasibility need not be
monotone and :math:`N` is searched upward from one. ``scipy.optimize.linprog`` with HiGHS solves each LP.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import numpy.typing as npt
from scipy.optimize import OptimizeResult, linprog

from envs.models import validation
from envs.models.goal_box import Discretisation, GoalBox
from envs.models.numerics import steps_covering
from envs.models.visco_elastic import ViscoElasticJoint, zoh_step
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.result import DiscreteDiagnostics, RestToRestSolution

FloatArray = npt.NDArray[np.float64]


MAX_LP_STEPS = 10_000
"""Largest number of steps of one linear program. HiGHS's time grows faster than linearly in the
number of steps (on the development machine: 4 s at 10 000 steps, 420 s at 100 000) and the dense
constraint matrix needs ``64 N`` bytes, so a finer grid is refused (a ``ValueError`` naming ``dt``)
rather than left to run for hours or to exhaust the memory."""


def check_lp_steps(steps: int, dt: float, horizon: float | None = None) -> int:
    """``steps`` if it is within :data:`MAX_LP_STEPS`, else a ``ValueError`` naming ``dt`` and its admissible range.

    ``horizon`` (default ``steps * dt``) is the time the grid must cover.
    """
    if steps > MAX_LP_STEPS:
        horizon = steps * dt if horizon is None else horizon
        raise ValueError(
            f"dt = {dt:g} s needs {steps} steps to cover {horizon:.6g} s, but the LP grid is bounded to "
            f"{MAX_LP_STEPS} steps: dt must be >= {horizon / MAX_LP_STEPS:.3g} s (and <= the time limit) here"
        )
    return steps


def box_inflation_lp(columns: FloatArray, offset: FloatArray) -> OptimizeResult:
    r"""The box-inflation LP: :math:`\min s` s.t. :math:`|C u + o| \le s` componentwise, :math:`|u_k| \le 1`, :math:`s \ge 0`.

    ``columns`` :math:`C` (4 x N) and ``offset`` :math:`o` (4) are already divided by the box's
    half-widths (or the natural scales), so :math:`s` is the factor by which the box must be inflated
    to contain the final state :math:`x_N - c = C u + o`. Returns scipy's result (HiGHS): ``x`` is
    ``(u, s)``, ``fun`` is :math:`s^*`, ``ineqlin.marginals`` the dual multipliers of the upper
    (first four) and lower faces.
    """
    steps = columns.shape[1]
    ones = -np.ones((4, 1))
    a_ub = np.vstack([np.hstack([columns, ones]), np.hstack([-columns, ones])])
    b_ub = np.concatenate([-offset, offset])
    cost = np.zeros(steps + 1)
    cost[-1] = 1.0
    bounds = [(-1.0, 1.0)] * steps + [(0.0, None)]
    return linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")


def zoh_matrices(joint: ViscoElasticJoint, dt: float) -> tuple[FloatArray, FloatArray]:
    """The environment's zero-order hold as ``(Phi, Gamma)`` (4x4 and 4) from :meth:`ViscoElasticJoint.zoh`."""
    return joint.zoh(dt).matrices()


def reachable_columns(joint: ViscoElasticJoint, dt: float, steps: int) -> tuple[FloatArray, FloatArray]:
    r"""``(columns, free)`` with :math:`x_N = \text{free}\,x_0 + \text{columns}\,u` for ``steps`` ZOH steps.

    ``columns[:, k]`` is :math:`\Phi^{N-1-k}\Gamma` and ``free`` is :math:`\Phi^N`, built by repeated
    multiplication with the environment's own cached :meth:`ViscoElasticJoint.zoh` coefficients.
    """
    columns, powers = _zoh_products(joint, dt, steps)
    return columns, powers[steps]


def _zoh_products(joint: ViscoElasticJoint, dt: float, steps: int) -> tuple[FloatArray, FloatArray]:
    r"""The columns of :func:`reachable_columns` for ``steps`` steps and every power :math:`\Phi^n`, ``n = 0 .. steps``."""
    check_lp_steps(steps, dt)
    phi, gamma = zoh_matrices(joint, dt)
    columns = np.empty((4, steps))
    powers = np.empty((steps + 1, 4, 4))
    vector, powers[0] = np.array(gamma, dtype=np.float64), np.eye(4)
    for k in range(steps):
        columns[:, steps - 1 - k] = vector
        vector = phi @ vector
        powers[k + 1] = phi @ powers[k]
    return columns, powers


def least_inflation(
    joint: ViscoElasticJoint, dt: float, steps: int, initial_state: FloatArray, box: GoalBox, hold: int = 1
) -> tuple[float, FloatArray | None]:
    r"""Solve :math:`\min s` s.t. :math:`|x_N - c| \le s h`, :math:`|u_k| \le 1`; returns ``(s*, u)``.

    With ``hold > 1`` each control is held for ``hold`` steps (blocks from step 0, the last one possibly
    short): the LP runs on the block sums of the columns, and ``u`` is returned per step (each block repeated).
    """
    return HorizonLPs(joint, dt, box, steps, hold).solve(steps, np.asarray(initial_state, dtype=np.float64))


DUAL_MARGIN = 1e-7
r"""A horizon is skipped as infeasible only when its dual bound exceeds :math:`1` by this much (the LP's
own feasibility tolerance), so that the bound never decides a horizon the LP would call feasible."""


def dual_direction(result: OptimizeResult) -> FloatArray | None:
    r"""The dual multipliers of :func:`box_inflation_lp` as one vector :math:`y` with :math:`\|y\|_1 \le 1`.

    ``None`` when the solver gave none. Scipy's marginals of the ``<=`` rows are :math:`\le 0`; the upper
    faces (:math:`C u + o \le s`) count positively, the lower ones negatively.
    """
    marginals = getattr(getattr(result, "ineqlin", None), "marginals", None)
    if marginals is None or len(marginals) != 8 or not np.all(np.isfinite(marginals)):
        return None
    y = -np.asarray(marginals[:4], dtype=np.float64) + np.asarray(marginals[4:], dtype=np.float64)
    norm = float(np.sum(np.abs(y)))
    return y / norm if norm > 1.0 else y


def inflation_bound(columns: FloatArray, offset: FloatArray, y: FloatArray) -> float:
    r"""A lower bound on the least inflation :math:`s^* = \min_{|u_k| \le 1} \|C u + o\|_\infty` from any ``y``.

    Any :math:`\|y\|_1 \le 1` will do.

    Weak duality: :math:`\|z\|_\infty \ge y^\top z` for every such :math:`y`, so
    :math:`s^* \ge \min_{|u| \le 1} y^\top (C u + o) = y^\top o - \|C^\top y\|_1`. Exact for the optimal dual of
    the same LP, and a certificate of infeasibility (:math:`s^* > 1`) for nearby states and horizons
    at the cost of a matrix-vector product instead of an LP.
    """
    return float(y @ offset - np.sum(np.abs(y @ columns)))


class HorizonLPs:
    r"""The box-inflation LPs of one joint, step, box and hold, for every horizon up to ``max_steps``.

    The columns :math:`\Phi^{k}\Gamma` and the powers :math:`\Phi^N` are built once (those of
    :func:`reachable_columns`; :func:`least_inflation` is one LP of this class).
    :meth:`proved_infeasible` tries the dual directions of the LPs solved so far
    (:func:`inflation_bound`): an upward search from a lower bound on :math:`N^*`, whose horizons below
    :math:`N^*` are all infeasible, then solves an LP only where no known direction proves it.
    """

    def __init__(self, joint: ViscoElasticJoint, dt: float, box: GoalBox, max_steps: int, hold: int = 1) -> None:
        """Build the columns and powers for horizons ``1 .. max_steps``."""
        for name, value in (("max_steps", max_steps), ("hold", hold)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        self.hold, self.box, self.max_steps = int(hold), box, int(max_steps)
        self._columns, self._powers = _zoh_products(joint, dt, self.max_steps)  # column max_steps-1-k is Phi^k Gamma
        self._scale = 1.0 / box.half_widths
        self._directions: dict[int, FloatArray] = {}
        self._last: FloatArray | None = None
        self.lps = 0
        """Linear programs solved so far."""
        self.skipped = 0
        """Horizons proved infeasible by a dual bound, without an LP."""

    def problem(self, steps: int, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The scaled ``(columns, offset)`` of the LP for ``steps`` steps from ``state`` (held columns summed)."""
        if not 1 <= steps <= self.max_steps:
            raise ValueError(f"steps must lie in [1, {self.max_steps}], got {steps}")
        columns = self._columns[:, self.max_steps - steps :]
        if self.hold > 1:
            columns = np.add.reduceat(columns, np.arange(0, steps, self.hold), axis=1)
        offset = (self._powers[steps] @ state - self.box.center) * self._scale
        return columns * self._scale[:, None], offset

    def proved_infeasible(self, steps: int, state: FloatArray) -> bool:
        """Whether a known dual direction proves that ``steps`` steps cannot reach the box from ``state``."""
        columns, offset = self.problem(steps, state)
        for y in (self._directions.get(steps), self._directions.get(steps - 1), self._last):
            if y is not None and inflation_bound(columns, offset, y) > 1.0 + DUAL_MARGIN:
                self.skipped += 1
                return True
        return False

    def solve(self, steps: int, state: FloatArray) -> tuple[float, FloatArray | None]:
        """``(s*, u)`` as :func:`least_inflation` returns them; the LP's dual direction is kept for later bounds."""
        columns, offset = self.problem(steps, state)
        result = box_inflation_lp(columns, offset)
        self.lps += 1
        if result.status != 0:
            return math.inf, None
        y = dual_direction(result)
        if y is not None:
            self._directions[steps] = self._last = y
        controls = np.clip(result.x[:-1], -1.0, 1.0)
        return float(result.x[-1]), (np.repeat(controls, self.hold)[:steps] if self.hold > 1 else controls)


def replay(
    grid: Discretisation, joint: ViscoElasticJoint, initial_state: FloatArray, controls: npt.ArrayLike
) -> tuple[int, FloatArray]:
    """Step the float32-rounded controls exactly as the environment does (:func:`zoh_step` on floats, its goal test).

    Returns ``(first step in the goal box of grid or 0, final state)``.
    """
    coefficients = joint.zoh(grid.dt)
    r, phi, v, w = (float(value) for value in initial_state)
    first = 0
    for k, u in enumerate(np.asarray(controls, dtype=np.float32).reshape(-1)):
        u = min(1.0, max(-1.0, float(u)))
        r, phi, v, w = zoh_step(r, phi, v, w, u, coefficients)
        if first == 0 and bool(grid.in_goal(r, phi, v, w)):
            first = k + 1
    return first, np.array([r, phi, v, w])


def _answer(
    problem: RestToRestProblem,
    method: str,
    start: float,
    *,
    steps: int,
    controls: FloatArray,
    inflation: float,
    inflation_below: float,
    final_state: FloatArray,
    replay_steps: int,
    success: bool,
    message: str,
    nit: int,
    monotone: bool,
) -> RestToRestSolution:
    """The :class:`RestToRestSolution` of a discrete-time method (``final_time`` NaN when no ``N*`` was found)."""
    dt = problem.require_grid().dt
    diagnostics = DiscreteDiagnostics(
        steps=steps, dt=dt, controls=controls, inflation=inflation, inflation_below=inflation_below,
        final_state=final_state, replay_steps=replay_steps, monotone=monotone,
    )  # fmt: skip
    return RestToRestSolution(
        success=success, message=message, nit=nit, final_time=steps * dt if steps > 0 else math.nan, method=method,
        problem=problem, diagnostics=diagnostics, solve_time=time.perf_counter() - start,
    )  # fmt: skip


def _failed(
    problem: RestToRestProblem, method: str, state: FloatArray, message: str, nit: int, monotone: bool, start: float
) -> RestToRestSolution:
    """The answer when no ``N`` within the limit reaches the box."""
    return _answer(
        problem, method, start, steps=0, controls=np.zeros(0), inflation=math.nan, inflation_below=math.nan,
        final_state=state, replay_steps=0, success=False, message=message, nit=nit, monotone=monotone,
    )  # fmt: skip


def _search_limit(problem: RestToRestProblem, max_steps: int | None) -> int:
    """The largest ``N`` tried: ``max_steps`` or the grid's time limit."""
    limit = problem.require_grid().max_steps if max_steps is None else int(max_steps)
    if limit < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
    return limit


def solve_discrete_rest_to_rest(
    problem: RestToRestProblem, *, initial_state: npt.ArrayLike | None = None, max_steps: int | None = None
) -> RestToRestSolution:
    r"""The least number of steps :math:`N^*` of the environment to its goal box, by LP feasibility (method ``"discrete"``).

    Parameters
    ----------
    problem
        The joint, the target and the grid (``RestToRestProblem(joint, target, task.discretisation(target))``):
        the env's ``dt``, goal box and time limit.
    initial_state
        Decoupled initial state ``(r, phi, r', phi')``; default at rest at the origin (the env's reset).
    max_steps
        Largest ``N`` tried (default: the grid's time limit in steps).

    Returns
    -------
    RestToRestSolution
        Method ``"discrete"`` with its :class:`DiscreteDiagnostics`; ``success`` is false if the box cannot
        be reached within ``max_steps`` or if the float32 replay does not land in it at step ``N*``.
    """
    start = time.perf_counter()
    if not isinstance(problem, RestToRestProblem):
        raise ValueError(f"problem must be a RestToRestProblem with a grid, got {type(problem).__name__}")
    grid, joint = problem.require_grid(), problem.joint
    x0 = np.zeros(4) if initial_state is None else validation.finite_vector("initial_state", initial_state, 4)
    limit = _search_limit(problem, max_steps)
    search = _InflationSearch(joint, grid.dt, x0, grid.goal_box)
    best = search.least_steps(limit)
    if best is None:
        message = f"the goal box is not reachable within {limit} steps ({limit * grid.dt:g} s)"
        return _failed(problem, "discrete", x0, message, search.nit, search.monotone, start)
    below = search.inflation(best - 1) if best > 1 else math.inf
    value, controls = search.cache[best]
    assert controls is not None
    first, final_state = replay(grid, joint, x0, controls)
    message = (
        f"N* = {best} steps ({best * grid.dt:.6g} s): the box is reached with inflation {value:.4f} <= 1; "
        f"{best - 1} steps need inflation {below:.4f} > 1"
    )
    if first != best:
        message += f"; but the float32 replay enters the box at step {first} (0 = never)"
    return _answer(
        problem, "discrete", start, steps=best, controls=controls, inflation=value, inflation_below=below,
        final_state=final_state, replay_steps=first, success=first == best, message=message, nit=search.nit,
        monotone=search.monotone,
    )  # fmt: skip


class _InflationSearch:
    r"""The least ``N`` with :math:`s^*(N) \le 1`: bisection from rest, an upward search otherwise; LPs cached."""

    def __init__(self, joint: ViscoElasticJoint, dt: float, initial_state: FloatArray, box: GoalBox) -> None:
        """Bind the LP's data; ``monotone`` when the initial state is at rest with the joint undeformed."""
        self.joint, self.dt, self.x0, self.box = joint, dt, initial_state, box
        self.monotone = bool(np.all(initial_state[1:] == 0.0))  # at rest with the joint undeformed: A x0 = 0
        self.nit = 0
        self.cache: dict[int, tuple[float, FloatArray | None]] = {}

    def inflation(self, steps: int) -> float:
        """:math:`s^*(N)` for ``N = steps`` (one LP, cached)."""
        if steps not in self.cache:
            self.nit += 1
            self.cache[steps] = least_inflation(self.joint, self.dt, steps, self.x0, self.box)
        return self.cache[steps][0]

    def least_steps(self, limit: int) -> int | None:
        r""":math:`N^* \le` ``limit``, or ``None`` if the box is not reachable within ``limit`` steps."""
        if not self.monotone:
            return next((steps for steps in range(1, limit + 1) if self.inflation(steps) <= 1.0), None)
        distance = self.box.center[0] - self.x0[0]
        high = min(limit, steps_covering(self.joint.rigid_body_time(distance), self.dt))
        while self.inflation(high) > 1.0:
            if high >= limit:
                return None
            high = min(limit, 2 * high)
        low = 0  # zero steps never count (the environment terminates only after a step)
        while high - low > 1:
            middle = (low + high) // 2
            if self.inflation(middle) <= 1.0:
                high = middle
            else:
                low = middle
        return high


def solve_held_rest_to_rest(problem: RestToRestProblem, hold: int, *, max_steps: int | None = None) -> RestToRestSolution:
    r"""The least number of env steps to the goal box from rest, each control held for ``hold`` steps (method ``"held"``).

    The optimum of a policy that decides every ``hold`` env steps (an action repeat of ``hold``, as
    :class:`envs.wrappers.ActionRepeat` plays it: the goal box is still checked after every env
    step, so arrival may fall inside a held interval). With :math:`N` steps the controls are
    :math:`u_{\lfloor k/h \rfloor}`, so

    .. math::

        x_N = \Phi^N x_0 + \sum_j \Bigl(\sum_{k \in \text{block } j} \Phi^{N-1-k}\Gamma\Bigr) u_j,

    the same box-inflation LP on the block sums of the columns (the last block may be short). A
    held control is one of the env's own sequences, so :math:`N^*_h \ge N^*` (the env's optimum,
    :func:`solve_discrete_rest_to_rest`); the search goes up from :math:`N^*` one step at a time
    (feasibility need not be monotone in :math:`N` for a fixed block grid) to the first :math:`N`
    with :math:`s^* \le 1`. ``diagnostics.controls`` holds the ``N`` per-step controls (each block repeated);
    ``diagnostics.inflation_below`` is :math:`s^*` at :math:`N - 1` with the same holding (``inf`` for
    :math:`N = N^*`, where the unheld optimum is already the proof). Returns
    the answer of ``solve_discrete_rest_to_rest(problem)`` (as method ``"held"``) for ``hold = 1``.
    """
    start = time.perf_counter()
    if isinstance(hold, bool) or not isinstance(hold, int | np.integer) or hold < 1:
        raise ValueError(f"hold must be an integer >= 1 (env steps per decision), got {hold!r}")
    hold = int(hold)
    unheld = solve_discrete_rest_to_rest(problem, max_steps=max_steps)
    if hold == 1 or not unheld.success:
        return replace(unheld, method="held")
    grid, joint = problem.require_grid(), problem.joint
    limit = _search_limit(problem, max_steps)
    nit, previous = unheld.nit, math.inf
    assert isinstance(unheld.diagnostics, DiscreteDiagnostics)
    unheld_steps = unheld.diagnostics.steps
    for steps in range(unheld_steps, limit + 1):
        value, controls = least_inflation(joint, grid.dt, steps, np.zeros(4), grid.goal_box, hold)
        nit += 1
        if value <= 1.0 and controls is not None:
            first, final_state = replay(grid, joint, np.zeros(4), controls)
            message = (
                f"N*_{hold} = {steps} steps ({steps * grid.dt:.6g} s) with each control held for {hold} steps "
                f"(inflation {value:.4f}); the env's own optimum is N* = {unheld_steps}"
            )
            return _answer(
                problem, "held", start, steps=steps, controls=controls, inflation=value, inflation_below=previous,
                final_state=final_state, replay_steps=first, success=first == steps, message=message, nit=nit,
                monotone=False,
            )  # fmt: skip
        previous = value
    message = f"the goal box is not reachable within {limit} steps with controls held for {hold} steps"
    return _failed(problem, "held", np.zeros(4), message, nit, False, start)
