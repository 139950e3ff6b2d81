r"""Candidate switching structures of the rest-to-rest problem (seed 000), and the solver's shared state.

A candidate is a bang-bang control: its signs on each arc, its switching times and its final time
(:class:`_Candidate`). This module holds :class:`_SolverBase`, the state every part of the solver
shares (the joint, the time scale :math:`T`, the natural scales, the end point) and the structures
the solver starts from:

- the three-switching law :math:`u = +1, -1, +1, -1` of eq. (17)-(19) in logit coordinates of
  :math:`p = 1/\alpha` and :math:`w = 1/\beta - 1/\alpha` (:meth:`_SolverBase.three_candidate`), with the
  residual of the conditions (22) and its analytic Jacobian, and the coarse scans of the
  :math:`(\alpha, \beta)` region that seed Newton (:mod:`optimal.rest_to_rest.newton`);
- the single switching at :math:`t_f/2` (the rigid body's, optimal for :math:`d = 0` and a motion
  matching the natural period);
- the antisymmetric three-switching extremal of the undamped joint, from one scalar equation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy.special import expit

if TYPE_CHECKING:
    from optimal.rest_to_rest import RestToRestProblem

FloatArray = npt.NDArray[np.float64]

RESIDUAL_TOLERANCE = 1e-9
"""Largest normalised boundary-condition residual of a certified answer."""
ZERO_TOLERANCE = 1e-9
"""Largest :math:`|\\sigma(t_i)|` and :math:`|H(t_f)|` (with :math:`|\\sigma(t_f)| = 1`) of a certified answer
(or 64 ulps of the sum of the magnitudes of the terms of :math:`\\sigma(t_i)`, if larger: round-off)."""
_SIGN_NOISE = 1e-12
"""Values of :math:`|\\sigma|` below this are round-off: a wrong sign there is not evidence."""


@dataclass
class _Candidate:
    signs: FloatArray
    times: FloatArray  # switching times, s
    final_time: float
    nit: int
    structure: str
    alpha: float | None = None
    beta: float | None = None
    costate: FloatArray | None = None


def _sigmoid(y: FloatArray) -> FloatArray:
    return expit(y)  # accurate for both tails, no overflow


def _alternating(first: float, count: int) -> FloatArray:
    return first * (-1.0) ** np.arange(count)


class _SolverBase:
    """The state of one solve, shared by its parts, and the candidate structures it starts from."""

    _THREE = np.array([1.0, -1.0, 1.0, -1.0])

    def __init__(self, problem: RestToRestProblem, max_switchings: int) -> None:
        self.problem = problem
        self.joint = problem.joint
        self.T = problem.time_scale
        self.scales = problem.scales
        self.x_f = np.array([problem.distance, 0.0, 0.0, 0.0])
        self.B = self.joint.input_matrix
        self.max_switchings = max_switchings
        self.nit = 0
        joint = self.joint
        zeta, omega = joint.damping_rate, joint.natural_frequency
        # Length of the intervals on which {1, s, h, h'} is an extended Chebyshev system.
        self.chebyshev_length = math.inf if zeta >= omega else math.pi / math.sqrt(omega * omega - zeta * zeta)
        self.failures: list[str] = []

    # ------------------------------------------------------------------ dynamics through the shared model
    def final_state(self, signs: FloatArray, times: FloatArray, final_time: float) -> FloatArray:
        r"""Exact :math:`x(t_f) = \sum_i u_i (\Gamma(t_f - t_i) - \Gamma(t_f - t_{i+1}))` from rest."""
        coefficients = np.concatenate([[signs[0]], np.diff(signs)])
        _, gamma = self.joint.transition(final_time - np.concatenate([[0.0], times]))
        return coefficients @ gamma

    def normalised_residual(self, candidate: _Candidate) -> float:
        """Residual re-simulated arc by arc with :meth:`ViscoElasticJoint.propagate`."""
        durations = np.diff(np.concatenate([[0.0], candidate.times, [candidate.final_time]]))
        x = self.joint.propagate(np.zeros(4), candidate.signs, durations)[-1]
        return float(np.max(np.abs(x - self.x_f) / self.scales))

    # ------------------------------------------------------------------ three switchings, eq. (17)-(22)
    def _three_arcs(self, y: FloatArray) -> tuple[float, float, float, float, float]:
        r"""``(p, w, 1/2 - p, 1/2 - w, t_f)`` from logit coordinates, the complements without cancellation.

        The arcs last :math:`t_f (p, w, 1/2 - p, 1/2 - w)`; (19) reads
        :math:`t_f = T\sqrt{2/g}` with :math:`g = 1/2 - 2w(1 - 2p) > 0` (constraint (27)).
        """
        p, w = 0.5 * _sigmoid(y)
        c1, c2 = 0.5 * _sigmoid(-y)
        g = 0.5 - 4.0 * w * c1
        final_time = self.T * math.sqrt(2.0 / g) if g > 0.0 else math.inf
        return float(p), float(w), float(c1), float(c2), final_time

    def _three_residual(self, y: FloatArray, jacobian: bool = True) -> tuple[FloatArray, FloatArray | None, float]:
        r"""Eq. (22) normalised, :math:`(\phi(t_f)/\phi_s, \dot\phi(t_f)/(\omega\phi_s))`, in logit coordinates."""
        _, _, c1, c2, final_time = self._three_arcs(y)
        if not math.isfinite(final_time):
            return np.full(2, np.inf), None, final_time
        # Times to go t_f - t_i for t_0 = 0, t_1, t_2, t_3, as fractions of t_f.
        back = np.array([1.0, 0.5 + c1, c1 + c2, c2]) * final_time
        _, gamma = self.joint.transition(back)
        x = self._THREE_JUMPS @ gamma
        residual = np.array([x[1] / self.scales[1], x[3] / self.scales[3]])
        return residual, self._three_jacobian(y) if jacobian else None, final_time

    _THREE_JUMPS = np.array([1.0, -2.0, 2.0, -2.0])  # u_0, then u_i - u_{i-1} at t_1, t_2, t_3

    def _three_jacobian(self, y: FloatArray) -> FloatArray | None:
        r"""Jacobian of (22) in logit coordinates; needs only :math:`d\Gamma/dt = e^{At}B` (``input_response``)."""
        p, w, c1, c2, final_time = self._three_arcs(y)
        if not math.isfinite(final_time):
            return None
        fraction = np.array([1.0, 0.5 + c1, c1 + c2, c2])
        response = self.joint.input_response(fraction * final_time)
        g = 0.5 - 4.0 * w * c1
        dp, dw = 2.0 * p * c1, 2.0 * w * c2  # d p / d y_1, d w / d y_2
        d_fraction = np.array([[0.0, 0.0], [-dp, 0.0], [-dp, -dw], [0.0, -dw]])
        d_final = -final_time / (2.0 * g) * np.array([4.0 * w * dp, -4.0 * c1 * dw])
        d_back = d_fraction * final_time + np.outer(fraction, d_final)
        dx = (self._THREE_JUMPS[:, None] * response).T @ d_back  # (4, 2)
        return np.array([dx[1] / self.scales[1], dx[3] / self.scales[3]])

    def three_candidate(self, y: FloatArray) -> _Candidate:
        p, w, c1, c2, final_time = self._three_arcs(y)
        times = final_time - np.array([0.5 + c1, c1 + c2, c2]) * final_time
        return _Candidate(self._THREE.copy(), times, final_time, 0, "three-switching", 1.0 / p, 1.0 / (p + w))

    def scan_three(self, points: int, tails: bool = True) -> list[FloatArray]:
        """Starting points: local minima of the residual of (22) on a grid of the logit square."""
        if tails:
            tail = np.arange(10.0, 31.0, 2.0)
            nodes = np.concatenate([-tail[::-1], np.linspace(-9.0, 9.0, points), tail])
        else:
            nodes = np.linspace(-4.0, 4.0, points)
        points = nodes.size
        y1, y2 = np.meshgrid(nodes, nodes, indexing="ij")
        w, c1, c2 = 0.5 * _sigmoid(y2), 0.5 * _sigmoid(-y1), 0.5 * _sigmoid(-y2)
        g = 0.5 - 4.0 * w * c1
        admissible = g > 1e-6
        final_time = self.T * np.sqrt(2.0 / np.where(admissible, g, 1.0))
        fractions = np.stack([np.ones_like(c1), 0.5 + c1, c1 + c2, c2], axis=-1)
        _, gamma = self.joint.transition(fractions * final_time[..., None])
        x = np.einsum("i,...ij->...j", np.array([1.0, -2.0, 2.0, -2.0]), gamma)
        norm = np.hypot(x[..., 1] / self.scales[1], x[..., 3] / self.scales[3])
        norm = np.where(admissible, norm, np.inf)
        padded = np.pad(norm, 1, constant_values=np.inf)
        neighbours = np.stack(
            [padded[1 + di : 1 + di + points, 1 + dj : 1 + dj + points] for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        )
        minima = np.argwhere((norm <= neighbours.min(axis=0)) & np.isfinite(norm))
        order = np.argsort(norm[minima[:, 0], minima[:, 1]])
        return [np.array([nodes[i], nodes[j]]) for i, j in minima[order]]

    # ------------------------------------------------------------------ single switching (d = 0, matched period)
    def single_candidate(self) -> _Candidate:
        final_time = 2.0 * self.T
        return _Candidate(np.array([1.0, -1.0]), np.array([0.5 * final_time]), final_time, 0, "single-switching")

    def quick_starts(self):  # type: ignore[no-untyped-def]
        """Starting points of the small scans, lazily: the wider scan only if the first starts fail."""
        yield from self.scan_three(8, tails=False)[:2]
        yield from self.scan_three(24)[:4]

    # ------------------------------------------------------------------ the undamped joint: antisymmetric extremal
    def undamped_guess(self) -> FloatArray | None:
        r"""Logit coordinates of the antisymmetric three-switching extremal of the undamped joint.

        For :math:`d = 0` the problem is symmetric under :math:`u(t) \to -u(t_f - t)` and the unique
        optimum is antisymmetric: :math:`t_{1,3} = t_f/2 \mp \varepsilon`, :math:`t_2 = t_f/2`. Then
        :math:`\phi(t_f) + i\dot\phi(t_f)/\omega \propto \int_0^{t_f/2} u \sin\omega\tau\,d\tau = 0`
        reduces to :math:`\cos\omega\varepsilon = \cos^2(\omega t_f/4)`, with :math:`t_f(\varepsilon)`
        from (19) (:math:`p = 1/2 - e`, :math:`w = e`, :math:`e = \varepsilon/t_f`,
        :math:`t_f = T\sqrt{2/(1/2 - 4e^2)}`): one equation in :math:`e`, bracketed on
        :math:`\omega\varepsilon \in [0, \pi/2]`.
        """
        from scipy.optimize import brentq

        omega, T = self.joint.natural_frequency, self.T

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
