r"""The fallback strategies of the rest-to-rest solver, for joints where three switchings do not certify.

- :func:`continuation_in_damping`: strongly overdamped joints, followed in :math:`\log d` from a
  damping ratio of 2;
- :func:`lp_guess`: the structure (1, 5, 7, ... switchings) and switching times from the dual of
  a discretised LP, refined by :func:`optimal.rest_to_rest.newton.newton_general`;
- :func:`insert_switchings`: two more switchings where the sign condition of a failed extremal
  is violated;
- :func:`two_switching`: the reduced two-switching control of an extremely overdamped joint.

Each takes the problem (and a candidate) and returns a guess, with the iterations it took where it
iterates; every answer they lead to is certified by :mod:`optimal.rest_to_rest.certificate` or rejected.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt
from scipy.optimize import OptimizeResult, least_squares

from envs.models.numerics import steps_covering
from optimal.rest_to_rest.certificate import judge
from optimal.rest_to_rest.discrete import box_inflation_lp
from optimal.rest_to_rest.newton import levenberg_marquardt_three, newton_three
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.structures import (
    Candidate,
    alternating,
    final_state,
    quick_starts,
    three_candidate,
)

FloatArray = npt.NDArray[np.float64]


def insert_switchings(problem: RestToRestProblem, candidate: Candidate, costate: FloatArray) -> Candidate | None:
    """A guess with two more switchings: a pair at the worst violation of the sign condition."""
    final_time = candidate.final_time
    grid = np.linspace(0.0, final_time, 20001)[1:-1]
    arc = np.searchsorted(candidate.times, grid, side="right")
    sigma = problem.joint.input_response(final_time - grid) @ costate
    value = -candidate.signs[arc] * sigma
    worst = int(np.argmin(value))
    if value[worst] >= 0.0:
        return None
    # The violating stretch around the worst point.
    lo = worst
    while lo > 0 and value[lo - 1] < 0.0 and arc[lo - 1] == arc[worst]:
        lo -= 1
    hi = worst
    while hi < grid.size - 1 and value[hi + 1] < 0.0 and arc[hi + 1] == arc[worst]:
        hi += 1
    times = np.sort(np.concatenate([candidate.times, [grid[lo], grid[hi]]]))
    signs = alternating(candidate.signs[0], times.size + 1)
    return Candidate(signs, times, final_time, "n-switching")


# ---------------------------------------------------------------------- a direct guess: the dual of a discretised LP
def lp_guess(problem: RestToRestProblem, per_horizon: int = 300, max_steps: int = 6000) -> Candidate | None:
    r"""Structure and switching times from the dual of a coarse discretised problem (Neustadt's view).

    For :math:`N` zero-order-hold steps of ``dt`` the least box inflation :math:`s` with
    :math:`|x_N - x_f| \le s\,\text{scales}` is a linear program; at the largest infeasible
    :math:`N` its dual multipliers :math:`\eta` separate :math:`x_f` from the reachable set, and
    :math:`\eta^T e^{A s} B` approximates the switching function. Its zeros seed Newton; the
    certificate alone decides. Used only when the scans of (22) do not certify.
    """
    joint = problem.joint
    complex_case = joint.damping_rate < joint.natural_frequency
    resolution = 2.0 * math.pi / max(joint.damped_frequency, 1e-150) / 16.0 if complex_case else math.inf
    horizon = 2.0 * problem.time_scale

    def lp(steps: int, dt: float):  # type: ignore[no-untyped-def]
        edges = (steps - np.arange(steps + 1)) * dt
        _, gamma = joint.transition(edges)
        columns = (gamma[:-1] - gamma[1:]).T / problem.scales[:, None]  # x_N = sum_k columns_k u_k
        return box_inflation_lp(columns, -problem.end_state / problem.scales)

    for _ in range(3):
        dt = min(horizon / per_horizon, resolution)
        steps_hi = max(2, steps_covering(horizon, dt))
        if steps_hi > max(max_steps, 8 * per_horizon):
            return None  # a period too short for an LP grid of bounded size over the motion
        result = lp(steps_hi, dt)
        while result.status == 0 and result.fun > 1e-7:
            steps_hi *= 2
            if steps_hi > max(max_steps, 8 * per_horizon):
                return None
            result = lp(steps_hi, dt)
        if result.status != 0:
            return None
        steps_lo = 1
        while steps_hi - steps_lo > 1:
            middle = (steps_lo + steps_hi) // 2
            trial = lp(middle, dt)
            if trial.status == 0 and trial.fun <= 1e-7:
                steps_hi = middle
            else:
                steps_lo = middle
        if steps_hi * dt < 0.5 * horizon or steps_hi < 200:
            break
        if steps_hi <= 4 * per_horizon or dt <= resolution:
            break
        horizon = steps_hi * dt  # too coarse a guess of t_f: redo at ~300 steps over it
    infeasible = lp(steps_lo, dt)
    return None if infeasible.status != 0 else _dual_guess(problem, infeasible, steps_hi * dt)


def _dual_guess(problem: RestToRestProblem, infeasible: OptimizeResult, final_time: float) -> Candidate | None:
    r"""Switching times where :math:`\eta^T e^{A s} B` changes sign, :math:`\eta` the duals of the largest infeasible LP."""
    marginals = infeasible.ineqlin.marginals
    eta = (marginals[:4] - marginals[4:]) / problem.scales
    s = np.linspace(0.0, final_time, 20001)
    sigma = problem.joint.input_response(s) @ eta
    crossings = np.flatnonzero(np.sign(sigma[1:]) * np.sign(sigma[:-1]) < 0)
    if crossings.size == 0:
        return None
    times = np.sort(final_time - 0.5 * (s[crossings] + s[crossings + 1]))
    first = np.sign(sigma[-1])
    # Orient by the LP control on the first steps.
    controls = infeasible.x[:-1]
    if controls.size and np.sign(np.mean(controls[: max(1, controls.size // 20)])) == -first:
        first = -first
    signs = alternating(float(first), times.size + 1)
    return Candidate(signs, times, final_time, "n-switching")


def without_close_pairs(guess: Candidate, pairs: int = 3) -> list[Candidate]:
    """The guess, then the guess without each of its ``pairs`` closest pairs of adjacent switchings.

    A coarse grid turns a near-tangency of the switching function into a spurious pulse pair.
    """
    out = [guess]
    if guess.times.size < 3:
        return out
    gaps = np.diff(guess.times)
    for i in np.argsort(gaps)[:pairs]:
        times = np.delete(guess.times, [i, i + 1])
        out.append(Candidate(alternating(guess.signs[0], times.size + 1), times, guess.final_time, guess.structure))
    return out


def quick_three(problem: RestToRestProblem) -> tuple[FloatArray | None, int]:
    """Logit coordinates of a certified three-switching answer from the small scans alone (or ``None``), and iterations."""
    iterations = 0
    for y0 in quick_starts(problem):
        y, converged, used = newton_three(problem, y0)
        iterations += used
        if converged and not isinstance(judge(problem, three_candidate(problem, y)), str):
            return y, iterations
    return None, iterations


def continuation_in_damping(
    problem: RestToRestProblem, anchor_ratios: tuple[float, ...] = (2.0, 0.5), max_halvings: int = 8
) -> tuple[FloatArray | None, int]:
    r"""Follow the root of (22) in :math:`\log d` from a joint with a moderate damping ratio :math:`\zeta/\omega`.

    For strongly overdamped joints the slow eigenvalue :math:`\approx\omega^2/(2\zeta)` makes the
    optimum a long motion (the spring's creep has to be cancelled) whose basin is tiny in the
    :math:`(\alpha, \beta)` plane; the optimum depends continuously on :math:`d`, so it is followed
    from the first anchor ratio whose joint the small scans solve, with Newton (Levenberg-Marquardt
    if needed) at each step and the step halved where a step fails. Only the end point is certified.
    Returns ``(y or None, iterations)``.
    """
    joint = problem.joint
    ratio = joint.damping_rate / joint.natural_frequency
    iterations = 0
    for anchor_ratio in anchor_ratios:
        if ratio <= 1.25 * anchor_ratio:
            continue
        d_anchor = joint.d * anchor_ratio / ratio
        y, used = quick_three(problem.mirrored(replace(joint, d=d_anchor)))
        iterations += used
        if y is None:
            continue
        y, used = _march_damping(problem, y, math.log(d_anchor), math.log(joint.d), max_halvings)
        iterations += used
        if y is not None:
            return y, iterations
    return None, iterations


def _march_damping(
    problem: RestToRestProblem, y: FloatArray, position: float, end: float, max_halvings: int
) -> tuple[FloatArray | None, int]:
    """Newton (or Levenberg-Marquardt) from ``y`` at ``log d = position`` to ``end``, in growing or halved steps."""
    joint = problem.joint
    step = (end - position) / 24.0
    halvings, iterations = 0, 0
    while position < end:
        trial = min(end, position + step)
        damped = problem.mirrored(replace(joint, d=math.exp(trial) if trial < end else joint.d))
        y_new, converged, used = newton_three(damped, y)
        iterations += used
        if not converged:
            refined, used = levenberg_marquardt_three(damped, y)
            iterations += used
            converged, y_new = refined is not None, refined if refined is not None else y_new
        if converged:
            position, y = trial, y_new
            step *= 1.5 if halvings == 0 else 1.0
        else:
            halvings += 1
            if halvings > max_halvings:
                return None, iterations
            step *= 0.5
    return y, iterations


# ---------------------------------------------------------------------- two switchings (extremely overdamped joints)
def two_switching(problem: RestToRestProblem, guess: Candidate) -> tuple[Candidate | None, int]:
    r"""The two-switching control that best reaches :math:`x_f` (Gauss-Newton on the times).

    Two switchings cannot reach an arbitrary :math:`x_f` (three unknowns, four conditions), but
    when the slow eigenvalue :math:`\omega^2/(\zeta + \sqrt{\zeta^2 - \omega^2})` is tiny against
    :math:`1/T` the deflection left by the spring's creep is far below the residual tolerance
    (it scales like :math:`(\lambda_{slow} T)^2` static deflections), and the exact optimum would be a
    much slower motion that cancels that creep. Accepted only with residual <= 1e-9 and a certificate
    for the endpoint it reaches.
    """
    signs = guess.signs
    jump = np.diff(signs)

    def residual(z: FloatArray) -> FloatArray:
        times, final_time = z[:2] * problem.time_scale, z[2] * problem.time_scale
        if not 0.0 < times[0] < times[1] < final_time:
            return np.full(4, 1e3)
        return (final_state(problem.joint, signs, times, final_time) - problem.end_state) / problem.scales

    def jacobian(z: FloatArray) -> FloatArray:
        times, final_time = z[:2] * problem.time_scale, z[2] * problem.time_scale
        back = final_time - np.concatenate([[0.0], times])
        response = problem.joint.input_response(np.maximum(back, 0.0))
        coefficients = np.concatenate([[signs[0]], jump])
        jac = np.empty((4, 3))
        jac[:, :2] = (-(jump[:, None] * response[1:])).T
        jac[:, 2] = coefficients @ response
        return jac * problem.time_scale / problem.scales[:, None]

    z0 = np.concatenate([guess.times, [guess.final_time]]) / problem.time_scale
    fit = least_squares(residual, z0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
    times, final_time = fit.x[:2] * problem.time_scale, float(fit.x[2] * problem.time_scale)
    if not 0.0 < times[0] < times[1] < final_time:
        return None, int(fit.nfev)
    return Candidate(signs.copy(), times, final_time, "two-switching"), int(fit.nfev)
