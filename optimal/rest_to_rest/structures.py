r"""Candidate switching structures of the rest-to-rest problem (seed 000).

A candidate is a bang-bang control: its signs on each arc, its switching times and its final time
(:class:`Candidate`). The functions here take the problem and return candidates or starting points,
nothing else:

- the three-switching law :math:`u = +1, -1, +1, -1` of eq. (17)-(19) in logit coordinates of
  :math:`p = 1/\alpha` and :math:`w = 1/\beta - 1/\alpha` (:func:`three_candidate`), with the
  residual of the conditions (22) and its analytic Jacobian (:func:`three_residual`,
  :func:`three_jacobian`), and the coarse scans of the :math:`(\alpha, \beta)` region that seed
  Newton (:func:`scan_three`, :mod:`optimal.rest_to_rest.newton`);
- the single switching at :math:`t_f/2` (the rigid body's, optimal for :math:`d = 0` and a motion
  matching the natural period);
- the antisymmetric three-switching extremal of the undamped joint, from one scalar equation.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq
from scipy.special import expit

from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.problem import RestToRestProblem

FloatArray = npt.NDArray[np.float64]

THREE_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])
"""The control on the four arcs of the three-switching law."""
_THREE_JUMPS = np.array([1.0, -2.0, 2.0, -2.0])  # u_0, then u_i - u_{i-1} at t_1, t_2, t_3


@dataclass(frozen=True)
class Candidate:
    """A bang-bang control: ``signs`` on each arc, switching ``times`` (s), ``final_time`` (s) and what it is."""

    signs: FloatArray
    times: FloatArray
    final_time: float
    structure: str
    alpha: float | None = None
    beta: float | None = None
    costate: FloatArray | None = None
    """The costate Newton solved together with the times (``None``: to be solved from the times)."""


def alternating(first: float, count: int) -> FloatArray:
    """``count`` signs alternating from ``first``."""
    return first * (-1.0) ** np.arange(count)


def chebyshev_length(joint: ViscoElasticJoint) -> float:
    r"""Length of the intervals on which :math:`\{1, s, h, h'\}` is an extended Chebyshev system (half a damped period)."""
    return math.inf if joint.damping_rate >= joint.natural_frequency else math.pi / joint.damped_frequency


# ---------------------------------------------------------------------- dynamics through the shared model
def final_state(joint: ViscoElasticJoint, signs: FloatArray, times: FloatArray, final_time: float) -> FloatArray:
    r"""Exact :math:`x(t_f) = \sum_i u_i (\Gamma(t_f - t_i) - \Gamma(t_f - t_{i+1}))` from rest."""
    coefficients = np.concatenate([[signs[0]], np.diff(signs)])
    _, gamma = joint.transition(final_time - np.concatenate([[0.0], times]))
    return coefficients @ gamma


def normalised_residual(problem: RestToRestProblem, candidate: Candidate) -> float:
    """Residual re-simulated arc by arc with :meth:`ViscoElasticJoint.propagate`, in the natural scales."""
    durations = np.diff(np.concatenate([[0.0], candidate.times, [candidate.final_time]]))
    x = problem.joint.propagate(np.zeros(4), candidate.signs, durations)[-1]
    return float(np.max(np.abs(x - problem.end_state) / problem.scales))


# ---------------------------------------------------------------------- three switchings, eq. (17)-(22)
def three_arcs(y: FloatArray, time_scale: float) -> tuple[float, float, float, float, float]:
    r"""``(p, w, 1/2 - p, 1/2 - w, t_f)`` from logit coordinates, the complements without cancellation.

    The arcs last :math:`t_f (p, w, 1/2 - p, 1/2 - w)`; (19) reads
    :math:`t_f = T\sqrt{2/g}` with :math:`g = 1/2 - 2w(1 - 2p) > 0` (constraint (27)).
    """
    p, w = 0.5 * expit(y)  # accurate for both tails, no overflow
    c1, c2 = 0.5 * expit(-y)
    g = 0.5 - 4.0 * w * c1
    final_time = time_scale * math.sqrt(2.0 / g) if g > 0.0 else math.inf
    return float(p), float(w), float(c1), float(c2), final_time


def three_residual(problem: RestToRestProblem, y: FloatArray) -> tuple[FloatArray, float]:
    r"""Eq. (22) normalised, :math:`(\phi(t_f)/\phi_s, \dot\phi(t_f)/(\omega\phi_s))`, in logit coordinates, and t_f."""
    _, _, c1, c2, final_time = three_arcs(y, problem.time_scale)
    if not math.isfinite(final_time):
        return np.full(2, np.inf), final_time
    # Times to go t_f - t_i for t_0 = 0, t_1, t_2, t_3, as fractions of t_f.
    back = np.array([1.0, 0.5 + c1, c1 + c2, c2]) * final_time
    _, gamma = problem.joint.transition(back)
    x = _THREE_JUMPS @ gamma
    scales = problem.scales
    return np.array([x[1] / scales[1], x[3] / scales[3]]), final_time


def three_jacobian(problem: RestToRestProblem, y: FloatArray) -> FloatArray | None:
    r"""Jacobian of (22) in logit coordinates; needs only :math:`d\Gamma/dt = e^{At}B` (``input_response``)."""
    p, w, c1, c2, final_time = three_arcs(y, problem.time_scale)
    if not math.isfinite(final_time):
        return None
    fraction = np.array([1.0, 0.5 + c1, c1 + c2, c2])
    response = problem.joint.input_response(fraction * final_time)
    g = 0.5 - 4.0 * w * c1
    dp, dw = 2.0 * p * c1, 2.0 * w * c2  # d p / d y_1, d w / d y_2
    d_fraction = np.array([[0.0, 0.0], [-dp, 0.0], [-dp, -dw], [0.0, -dw]])
    d_final = -final_time / (2.0 * g) * np.array([4.0 * w * dp, -4.0 * c1 * dw])
    d_back = d_fraction * final_time + np.outer(fraction, d_final)
    dx = (_THREE_JUMPS[:, None] * response).T @ d_back  # (4, 2)
    scales = problem.scales
    return np.array([dx[1] / scales[1], dx[3] / scales[3]])


def three_candidate(problem: RestToRestProblem, y: FloatArray) -> Candidate:
    """The three-switching control of logit coordinates ``y``."""
    p, w, c1, c2, final_time = three_arcs(y, problem.time_scale)
    times = final_time - np.array([0.5 + c1, c1 + c2, c2]) * final_time
    return Candidate(THREE_SIGNS.copy(), times, final_time, "three-switching", 1.0 / p, 1.0 / (p + w))


def three_from_guess(guess: Candidate) -> FloatArray | None:
    """Logit coordinates of a three-switching guess that starts with ``+1`` and fits the region (24)-(27), else ``None``."""
    if guess.times.size != 3 or guess.signs[0] <= 0:
        return None
    c1 = 0.5 - guess.times[0] / guess.final_time
    w = (guess.times[1] - guess.times[0]) / guess.final_time
    c2 = 1.0 - guess.times[2] / guess.final_time
    if 0.0 < c1 < 0.5 and 0.0 < c2 < 0.5 and 0.0 < w < 0.5:
        return np.array([math.log((0.5 - c1) / c1), math.log(w / c2)])
    return None


def scan_three(problem: RestToRestProblem, points: int, tails: bool = True) -> list[FloatArray]:
    """Starting points: local minima of the residual of (22) on a grid of the logit square, best first."""
    if tails:
        tail = np.arange(10.0, 31.0, 2.0)
        nodes = np.concatenate([-tail[::-1], np.linspace(-9.0, 9.0, points), tail])
    else:
        nodes = np.linspace(-4.0, 4.0, points)
    points = nodes.size
    y1, y2 = np.meshgrid(nodes, nodes, indexing="ij")
    w, c1, c2 = 0.5 * expit(y2), 0.5 * expit(-y1), 0.5 * expit(-y2)
    g = 0.5 - 4.0 * w * c1
    admissible = g > 1e-6
    final_time = problem.time_scale * np.sqrt(2.0 / np.where(admissible, g, 1.0))
    fractions = np.stack([np.ones_like(c1), 0.5 + c1, c1 + c2, c2], axis=-1)
    _, gamma = problem.joint.transition(fractions * final_time[..., None])
    x = np.einsum("i,...ij->...j", _THREE_JUMPS, gamma)
    scales = problem.scales
    norm = np.hypot(x[..., 1] / scales[1], x[..., 3] / scales[3])
    norm = np.where(admissible, norm, np.inf)
    padded = np.pad(norm, 1, constant_values=np.inf)
    neighbours = np.stack(
        [padded[1 + di : 1 + di + points, 1 + dj : 1 + dj + points] for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    )
    minima = np.argwhere((norm <= neighbours.min(axis=0)) & np.isfinite(norm))
    order = np.argsort(norm[minima[:, 0], minima[:, 1]])
    return [np.array([nodes[i], nodes[j]]) for i, j in minima[order]]


def quick_starts(problem: RestToRestProblem) -> Iterator[FloatArray]:
    """Starting points of the small scans, lazily: the wider scan only if the first starts fail."""
    yield from scan_three(problem, 8, tails=False)[:2]
    yield from scan_three(problem, 24)[:4]


# ---------------------------------------------------------------------- single switching (d = 0, matched period)
def single_candidate(problem: RestToRestProblem) -> Candidate:
    """The rigid body's bang-bang: one switching at :math:`t_f / 2 = T`."""
    final_time = 2.0 * problem.time_scale
    return Candidate(np.array([1.0, -1.0]), np.array([0.5 * final_time]), final_time, "single-switching")


# ---------------------------------------------------------------------- the undamped joint: antisymmetric extremal
def undamped_guess(problem: RestToRestProblem) -> FloatArray | None:
    r"""Logit coordinates of the antisymmetric three-switching extremal of the undamped joint.

    For :math:`d = 0` the problem is symmetric under :math:`u(t) \to -u(t_f - t)` and the unique
    optimum is antisymmetric: :math:`t_{1,3} = t_f/2 \mp \varepsilon`, :math:`t_2 = t_f/2`. Then
    :math:`\phi(t_f) + i\dot\phi(t_f)/\omega \propto \int_0^{t_f/2} u \sin\omega\tau\,d\tau = 0`
    reduces to :math:`\cos\omega\varepsilon = \cos^2(\omega t_f/4)`, with :math:`t_f(\varepsilon)`
    from (19) (:math:`p = 1/2 - e`, :math:`w = e`, :math:`e = \varepsilon/t_f`,
    :math:`t_f = T\sqrt{2/(1/2 - 4e^2)}`): one equation in :math:`e`, bracketed on
    :math:`\omega\varepsilon \in [0, \pi/2]`.
    """
    omega, T = problem.joint.natural_frequency, problem.time_scale

    def final_time(e: float) -> float:
        return T * math.sqrt(2.0 / (0.5 - 4.0 * e * e))

    def equation(e: float) -> float:
        tf = final_time(e)
        return math.cos(omega * e * tf) - math.cos(omega * tf / 4.0) ** 2

    kappa = math.pi / (2.0 * omega * T)
    e_max = kappa / math.sqrt(4.0 + 8.0 * kappa * kappa)
    lo, hi = 0.0, e_max
    if equation(lo) <= 0.0 or equation(hi) > 0.0:
        return None
    e = brentq(equation, lo, hi, xtol=1e-300, rtol=1e-15, maxiter=200)
    if not 0.0 < e < 0.5:
        return None
    return np.array([math.log((1.0 - 2.0 * e) / (2.0 * e)), math.log(2.0 * e / (1.0 - 2.0 * e))])
