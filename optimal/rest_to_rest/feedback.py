r"""Optimal feedback for the rest-to-rest environment: the exact discrete-time optimum from any state.

At every decision the controller computes :math:`N^*(x)`, the least number of steps of the
environment's zero-order hold after which the state can be in its goal box, and the first action of
a control sequence that achieves it (the box-inflation LP of :mod:`optimal.rest_to_rest.discrete`, which lands
deepest inside the box). Re-solved at every decision from the measured state (receding horizon),
this is the Bellman-optimal policy of the environment: on a nominal episode from rest it arrives in
exactly :math:`N^*` steps, and after a disturbance it re-plans from where the joint is.

**How N is searched.** Feasibility in :math:`N` is monotone from rest (a zero-force step can be put
first), so the first decision of an episode from rest bisects (:func:`solve_discrete_rest_to_rest`).
From any other state it need not be monotone (the box is not invariant: with :math:`u = 0` the
deflection oscillates out of it), so :math:`N` is searched *upward* from a rigorous lower bound
:math:`n_{lo}(x)` (the rigid body's: the time to bring :math:`|\dot r|` into the box at full force, and to
cover the distance to the box with the speed and the full acceleration), and the first feasible
:math:`N` is :math:`N^*`.

**Held controls.** With ``hold = h > 1`` the policy decides every ``h`` env steps and holds its
action in between (an action repeat, as :class:`envs.wrappers.ActionRepeat` plays it: the goal box
is still checked after every env step). :math:`N^*_h(x)` is then the least number of env steps to
the box over sequences held on blocks of ``h`` steps from now (the LP on block sums,
:func:`optimal.rest_to_rest.discrete.least_inflation`); the rigid-body bound and, from rest, the env's own
:math:`N^*` stay lower bounds, and the search goes up from them. ``decide`` must then be called
once per decision, every ``h`` env steps.

**Warm start.** If the measured state is the one the previous decision predicted (its first action,
rounded to float32 as the environment does, stepped with the environment's own
:func:`envs.models.visco_elastic.zoh_step`; equal to 1e-12 of the natural scales), the previous
decision proved that no :math:`n < N_{prev}` steps reach the box from the previous state, so none
:math:`n < N_{prev} - 1` reach it from this one (else one more step would have reached it sooner): the
search starts at :math:`N_{prev} - 1`, which is feasible by the tail of the previous plan, and one LP
usually decides (with held controls the prediction is ``h`` steps ahead and the bound
:math:`N_{prev} - h`). After a disturbance the bound does not carry over and the search starts from
:math:`n_{lo}(x)`.

**Dual bounds.** That upward search crosses every horizon between :math:`n_{lo}(x)` (a rigid-body
bound, some 50 steps below :math:`N^*` early in an episode of case A at 0.05 s) and :math:`N^*`, and
each is infeasible. Most are proved so without an LP (:class:`optimal.rest_to_rest.discrete.HorizonLPs`): the least
inflation is :math:`s^*(N) = \min_{|u| \le 1} \|C_N u + o_N(x)\|_\infty \ge y^\top o_N(x) - \|C_N^\top y\|_1` for every
:math:`\|y\|_1 \le 1` (weak duality), so the dual vector of an LP solved earlier (at this horizon or the
one below, from an earlier state) proves :math:`s^*(N) > 1` at the cost of a matrix-vector product
whenever the bound exceeds :math:`1 + 10^{-7}`. Only horizons that no known vector proves go to the LP,
so the result is the LP search's, to the bit (tested against the exhaustive search), and an episode of
case A under force noise of 0.1 solves about 200 LPs instead of 10 000 (0.7 s instead of 27 s).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from envs.models.validation import finite_vector
from envs.models.visco_elastic import zoh_step
from optimal.rest_to_rest.discrete import MAX_LP_STEPS, HorizonLPs, check_lp_steps, solve_discrete_rest_to_rest
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.result import DiscreteDiagnostics

FloatArray = npt.NDArray[np.float64]

PREDICTION_TOLERANCE = 1e-12
"""Largest difference between the measured and the predicted state, in the natural scales, for which
the previous decision's lower bound :math:`N^* \\ge N_{prev} - 1` is used."""


@dataclass(frozen=True, eq=False)  # arrays inside
class FeedbackDecision:
    """One decision of :class:`RestToRestFeedback`."""

    steps: int
    """:math:`N^*(x)`, the least number of steps to the goal box from this state (0 if none within the limit)."""
    action: float
    """The first control of an optimal sequence, in ``[-1, 1]`` (0 if none found)."""
    controls: FloatArray
    """The whole optimal sequence of ``steps`` controls (the LP's, deepest inside the box)."""
    inflation: float
    r""":math:`s^*(N^*) \le 1` (NaN if none found)."""
    warm: bool
    """Whether the previous decision's lower bound was used (the state was the predicted one)."""
    success: bool
    """Whether the box is reachable within the limit."""
    message: str
    """What was found."""
    nit: int
    """Linear programs solved for this decision."""
    fun: float
    """The objective, :math:`N^* dt` in s (NaN if none found)."""
    solve_time: float = field(default=0.0, compare=False)
    """Wall-clock time of the decision in s."""
    skipped: int = 0
    """Horizons below :math:`N^*` proved infeasible by a dual bound instead of an LP
    (:class:`optimal.rest_to_rest.discrete.HorizonLPs`)."""


class RestToRestFeedback:
    """Receding-horizon optimal feedback for one episode of the rest-to-rest environment.

    Parameters
    ----------
    problem
        The episode's joint, target and grid (``RestToRestProblem(joint, target, task.discretisation(target))``):
        the env's ``dt``, goal box and time limit.
    max_steps
        Largest :math:`N` searched (default: the grid's time limit in steps).
    hold
        Env steps each decision's action is held for (1: a decision every step).
    """

    def __init__(self, problem: RestToRestProblem, *, max_steps: int | None = None, hold: int = 1) -> None:
        """Bind to the episode; the first decision is a cold one."""
        if isinstance(hold, bool) or not isinstance(hold, int | np.integer) or hold < 1:
            raise ValueError(f"hold must be an integer >= 1 (env steps per decision), got {hold!r}")
        self.hold = int(hold)
        if not isinstance(problem, RestToRestProblem):
            raise ValueError(f"problem must be a RestToRestProblem with a grid, got {type(problem).__name__}")
        self.problem, self.grid = problem, problem.require_grid()
        self.joint, self.target, self.box, self.dt = problem.joint, problem.target, self.grid.goal_box, self.grid.dt
        self.max_steps = self.grid.max_steps if max_steps is None else int(max_steps)
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
        self._zoh = self.joint.zoh(self.dt)
        self._scales = problem.scales
        self._predicted: FloatArray | None = None
        self._previous_steps = 0
        self._lps: HorizonLPs | None = None  # built at the first search (a limit beyond the LP grid fails there)

    def reset(self) -> None:
        """Forget the previous decision (a new episode)."""
        self._predicted, self._previous_steps = None, 0

    def lower_bound(self, state: FloatArray) -> int:
        """A rigorous lower bound on :math:`N^*(x)` from the rigid body (the double integrator of eq. (3))."""
        half = self.box.half_widths
        accel = self.joint.u_max / self.joint.total_mass
        speed, gap = abs(state[2]), abs(state[0] - self.box.center[0]) - half[0]
        bound = max(0.0, (speed - half[2]) / accel)  # bring |r'| into the box at full force
        if gap > 0.0:  # cover the gap: gap <= |r'| t + a t^2 / 2
            bound = max(bound, (math.sqrt(speed * speed + 2.0 * accel * gap) - speed) / accel)
        return max(1, math.floor(bound / self.dt * (1.0 - 1e-12)))

    def decide(self, state: npt.ArrayLike) -> FeedbackDecision:
        """The optimal decision from the decoupled state ``(r, phi, r', phi')``."""
        start = time.perf_counter()
        x = finite_vector("state", state, 4)
        skipped_before = self._lps.skipped if self._lps is not None else 0
        warm = (
            self._predicted is not None
            and self._previous_steps > self.hold
            and float(np.max(np.abs(x - self._predicted) / self._scales)) <= PREDICTION_TOLERANCE
        )
        if not warm and bool(np.all(x[1:] == 0.0)) and x[0] == 0.0:
            steps, value, controls, nit = self._from_rest()
        else:
            low = self._previous_steps - self.hold if warm else self.lower_bound(x)
            steps, value, controls, nit = self._upward(x, low)
        if steps == 0:
            self._predicted, self._previous_steps = None, 0
            message = f"the goal box is not reachable within {self.max_steps} steps from this state"
            return FeedbackDecision(0, 0.0, np.zeros(0), math.nan, warm, False, message, nit, math.nan,
                                    time.perf_counter() - start, self._skipped_since(skipped_before))  # fmt: skip
        action = float(np.float32(controls[0]))
        predicted = tuple(float(v) for v in x)
        for _ in range(min(self.hold, steps)):
            predicted = zoh_step(*predicted, min(1.0, max(-1.0, action)), self._zoh)
        self._predicted = np.array(predicted)
        self._previous_steps = steps
        message = f"N* = {steps} steps ({steps * self.dt:.6g} s), inflation {value:.4f}" + (
            f" (warm: the previous decision bounds N* >= N_prev - {self.hold})" if warm else ""
        )
        return FeedbackDecision(steps, action, controls, value, warm, True, message, nit, steps * self.dt,
                                time.perf_counter() - start, self._skipped_since(skipped_before))  # fmt: skip

    def _skipped_since(self, before: int) -> int:
        return (self._lps.skipped if self._lps is not None else 0) - before

    def _from_rest(self) -> tuple[int, float, FloatArray, int]:
        optimum = solve_discrete_rest_to_rest(self.problem, max_steps=self.max_steps)
        found = optimum.diagnostics
        assert isinstance(found, DiscreteDiagnostics)
        if found.steps == 0:
            return 0, math.nan, np.zeros(0), optimum.nit
        if self.hold > 1:  # the env's own N* bounds the held one from below
            steps, value, controls, nit = self._upward(np.zeros(4), found.steps)
            return steps, value, controls, nit + optimum.nit
        return found.steps, found.inflation, found.controls, optimum.nit

    def _upward(self, x: FloatArray, low: int) -> tuple[int, float, FloatArray, int]:
        """The first feasible N from ``low`` up (exact when ``low`` is a lower bound on N*).

        A horizon that a dual direction of an earlier LP proves infeasible is passed without an LP
        (:meth:`optimal.rest_to_rest.discrete.HorizonLPs.proved_infeasible`): after a disturbance most of the
        horizons between the rigid-body bound and :math:`N^*` are, at a matrix-vector product each.
        """
        if self._lps is None:
            self._lps = HorizonLPs(self.joint, self.dt, self.box, min(self.max_steps, MAX_LP_STEPS), self.hold)
        nit = 0
        for steps in range(max(1, low), self.max_steps + 1):
            check_lp_steps(steps, self.dt)  # beyond the LP grid: the error names dt and its range
            if self._lps.proved_infeasible(steps, x):
                continue
            nit += 1
            value, controls = self._lps.solve(steps, x)
            if value <= 1.0 and controls is not None:
                return steps, value, controls, nit
        return 0, math.nan, np.zeros(0), nit


def earliest_arrivals(feedback: RestToRestFeedback, states: Sequence[npt.ArrayLike]) -> list[int | None]:
    """Where an episode loses its time: ``k * hold + N*(x_k)`` at each of its decision states ``x_k``.

    ``states`` are the decoupled states an episode was in at its decisions, one every
    ``feedback.hold`` env steps (the episode's policy decides when the feedback's does). Entry ``k``
    is the earliest env step at which the goal box can still be reached from ``x_k`` by a policy that
    decides then (``None``: not reachable within the feedback's search). It never falls; an optimal
    policy keeps it at its first value, and a rise from ``k - 1`` to ``k`` is the number of env steps
    that decision ``k - 1``'s action lost. Each entry is one exact search of :meth:`RestToRestFeedback.decide`.
    """
    feedback.reset()
    arrivals: list[int | None] = []
    for k, state in enumerate(states):
        decision = feedback.decide(state)
        arrivals.append(k * feedback.hold + decision.steps if decision.success else None)
    return arrivals
