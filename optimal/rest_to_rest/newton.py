r"""Newton's method on the switching times of the rest-to-rest problem (seed 000).

Each function takes the problem and a starting point and returns the end point with the number of
iterations it took (the driver adds them up):

- :func:`newton_three`: damped Newton on the two conditions (22), :math:`\phi(t_f) = \dot\phi(t_f) = 0`,
  of the three-switching law in logit coordinates (the rigid body's conditions hold for every
  admissible :math:`(\alpha, \beta)` by eq. (24)-(27)), with the analytic Jacobian of
  :mod:`optimal.rest_to_rest.structures`;
- :func:`levenberg_marquardt_three`: the same equations by Levenberg-Marquardt, where Newton's steps
  are too poorly conditioned (strongly overdamped joints);
- :func:`newton_general`: Newton on the square system of any number of switchings,
  :math:`(x(t_f) - x_f)/s = 0`, :math:`\sigma(t_i) = 0`, :math:`H(t_f) = 0`, in the switching times,
  the final time and the costate.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from optimal.rest_to_rest.certificate import costate_of
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.structures import Candidate, three_jacobian, three_residual

FloatArray = npt.NDArray[np.float64]


def newton_three(problem: RestToRestProblem, y0: FloatArray, max_iterations: int = 60) -> tuple[FloatArray, bool, int]:
    """Damped Newton on eq. (22) from logit coordinates ``y0`` (the Jacobian only at accepted points).

    Returns ``(y, converged, iterations)``.
    """
    y = np.array(y0, dtype=np.float64)
    residual, _ = three_residual(problem, y)
    norm = float(np.max(np.abs(residual)))
    for iteration in range(1, max_iterations + 1):
        if norm < 1e-14:
            return y, True, iteration
        if not math.isfinite(norm):
            return y, False, iteration
        step = _newton_step(three_jacobian(problem, y), residual)
        if step is None:
            return y, False, iteration
        scale, trial, trial_residual, trial_norm = _line_search(problem, y, step, norm)
        if trial is None:
            return y, norm < 1e-11, iteration
        y, residual, norm = trial, trial_residual, trial_norm
        if np.max(np.abs(scale * step)) < 1e-15 * (1.0 + np.max(np.abs(y))):
            return y, norm < 1e-11, iteration
    return y, norm < 1e-11, max_iterations


def _newton_step(jac: FloatArray | None, residual: FloatArray) -> FloatArray | None:
    """The Newton step of (22), at most 4 in the logit coordinates; ``None`` where it is not finite."""
    if jac is None or not np.all(np.isfinite(jac)):
        return None
    try:
        step = -np.linalg.solve(jac, residual)
    except np.linalg.LinAlgError:
        step = -np.linalg.lstsq(jac, residual, rcond=None)[0]
    if not np.all(np.isfinite(step)):
        return None
    return step * min(1.0, 4.0 / max(1e-300, float(np.max(np.abs(step)))))


def _line_search(
    problem: RestToRestProblem, y: FloatArray, step: FloatArray, norm: float
) -> tuple[float, FloatArray | None, FloatArray, float]:
    """Halve the step until the residual falls enough: ``(scale, trial, its residual, its norm)``, trial ``None`` if never."""
    scale = 1.0
    while scale > 1e-4:
        trial = y + scale * step
        trial_residual, final_time = three_residual(problem, trial)
        trial_norm = float(np.max(np.abs(trial_residual)))
        if math.isfinite(final_time) and trial_norm < (1.0 - 1e-4 * scale) * norm:
            return scale, trial, trial_residual, trial_norm
        scale *= 0.5
    return scale, None, np.full(2, np.nan), math.nan


def levenberg_marquardt_three(problem: RestToRestProblem, y0: FloatArray) -> tuple[FloatArray | None, int]:
    """Levenberg-Marquardt on (22) from ``y0``: ``(end point if it solves (22) to 1e-12, else None; evaluations)``."""

    def residual(y: FloatArray) -> FloatArray:
        value = three_residual(problem, y)[0]
        return value if np.all(np.isfinite(value)) else np.full(2, 1e3)

    def jacobian(y: FloatArray) -> FloatArray:
        jac = three_jacobian(problem, y)
        return jac if jac is not None and np.all(np.isfinite(jac)) else np.eye(2)

    try:
        fit = least_squares(residual, y0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=300)
    except (ValueError, FloatingPointError):
        return None, 0
    solved = np.max(np.abs(fit.fun)) < 1e-12 and np.all(np.abs(fit.x) < 60.0)
    return (fit.x if solved else None), int(fit.nfev)


# ---------------------------------------------------------------------- general structure (any n)
def newton_general(problem: RestToRestProblem, candidate: Candidate, max_iterations: int = 60) -> tuple[Candidate | None, int]:
    r"""Newton on the square system in :math:`(t_1, \dots, t_n, t_f, \lambda_f)`; returns ``(candidate or None, iterations)``.

    Equations: :math:`(x(t_f) - x_f)/s = 0` (4), :math:`\sigma(t_i) = 0` (n), :math:`H(t_f) = 0` (1).
    """
    signs, n = candidate.signs, candidate.times.size
    costate = costate_of(problem.joint, candidate) if candidate.costate is None else candidate.costate
    column = np.concatenate([np.full(n + 1, problem.time_scale), np.maximum(np.abs(costate), 1e-300)])
    z = np.concatenate([candidate.times, [candidate.final_time], costate]) / column
    system = _general_system(problem, signs, column)
    evaluated = system(z)
    if evaluated is None:
        return None, 0
    f, jac = evaluated
    norm = float(np.max(np.abs(f)))
    iterations = 0
    for _ in range(max_iterations):
        iterations += 1
        if norm < 1e-13:
            break
        step = -np.linalg.lstsq(jac, f, rcond=None)[0]
        if not np.all(np.isfinite(step)):
            return None, iterations
        scale = 1.0
        while scale > 1e-6:
            trial = z + scale * step
            evaluated = system(trial)
            if evaluated is not None and float(np.max(np.abs(evaluated[0]))) < (1.0 - 1e-4 * scale) * norm:
                break
            scale *= 0.5
        else:
            break
        z = trial
        f, jac = evaluated  # type: ignore[misc]
        norm = float(np.max(np.abs(f)))
    if norm > 1e-10:
        return None, iterations
    v = z * column
    return Candidate(signs, v[:n], float(v[n]), "n-switching", costate=v[n + 1 :]), iterations


def _general_system(
    problem: RestToRestProblem, signs: FloatArray, column: FloatArray
) -> Callable[[FloatArray], tuple[FloatArray, FloatArray] | None]:
    """The residual of the square system and its Jacobian in the scaled unknowns ``z = v / column``."""
    joint, x_f, scales = problem.joint, problem.end_state, problem.scales
    n = signs.size - 1
    jump = np.diff(signs)  # u_i - u_{i-1} at each switching time
    A, B = joint.state_matrix, joint.input_matrix
    coefficients = np.concatenate([[signs[0]], jump])

    def system(z: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        v = z * column
        times, final_time, lam = v[:n], v[n], v[n + 1 :]
        if np.any(np.diff(np.concatenate([[0.0], times, [final_time]])) <= 0.0):
            return None
        back = final_time - np.concatenate([[0.0], times])
        _, gamma = joint.transition(back)
        response = joint.input_response(back)
        x = coefficients @ gamma
        f = np.empty(n + 5)
        f[:4] = (x - x_f) / scales
        sw = response[1:]
        f[4 : 4 + n] = sw @ lam
        f[4 + n] = 1.0 + signs[-1] * (lam @ B)
        jac = np.zeros((n + 5, n + 5))
        # d x / d t_i = -(u_i - u_{i-1}) e^{A (t_f - t_i)} B ; d x / d t_f = sum_i c_i e^{A(t_f - t_i)} B
        jac[:4, :n] = (-(jump[:, None] * sw)).T / scales[:, None]
        jac[:4, n] = (coefficients @ response) / scales
        d_sw = sw @ A.T  # d/ds e^{As}B = A e^{As} B
        jac[4 : 4 + n, :n] = np.diag(-(d_sw @ lam))
        jac[4 : 4 + n, n] = d_sw @ lam
        jac[4 : 4 + n, n + 1 :] = sw
        jac[4 + n, n + 1 :] = signs[-1] * B
        return f, jac * column[None, :]

    return system
