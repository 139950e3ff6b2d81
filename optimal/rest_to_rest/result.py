r"""The answer of the certified rest-to-rest solver: a bang-bang control and its Pontryagin certificate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.numerics import steps_covering
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.certificate import Judgement
from optimal.rest_to_rest.problem import RestToRestProblem

FloatArray = npt.NDArray[np.float64]

__all__ = ["RestToRestSolution", "solution_of"]


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class RestToRestSolution:
    r"""A bang-bang answer of the rest-to-rest problem and its Pontryagin certificate.

    ``control_signs[i]`` is the control on the ``i``-th arc, between ``switching_times[i-1]`` and
    ``switching_times[i]`` (from ``0`` to ``final_time``).
    """

    joint: ViscoElasticJoint
    """The joint (the shared physical model)."""
    target: float
    """Displacement :math:`r_f` in m (negative mirrors the control)."""
    final_time: float
    """Final time :math:`t_f` in s."""
    switching_times: FloatArray
    """Switching times :math:`t_1 < \\dots < t_n` in s."""
    control_signs: FloatArray
    """Control on each of the ``n + 1`` arcs, ``+1`` or ``-1``."""
    costate: FloatArray
    """Costate :math:`\\lambda(t_f)` normalised by :math:`H(t_f) = 0` (so :math:`|\\sigma(t_f)| = 1`)."""
    residual: float
    r"""Boundary-condition residual: :math:`\max_j |x_j(t_f) - x_{f,j}| / s_j`, the final state
    re-simulated arc by arc with :meth:`ViscoElasticJoint.propagate`, :math:`s` the natural scales of
    the task (:math:`|r_f|`, the static deflection, :math:`\sqrt{u_{max}|r_f|/M}`, :math:`\omega` times
    the static deflection), the same in which the environment's goal box is defined."""
    certified: bool
    """Whether the Pontryagin certificate holds (see the module docstring)."""
    certificate_margin: float
    r"""Smallest :math:`-u(t)\sigma(t)` on a grid of :math:`[0, t_f]` (2001 points or more) outside the
    neighbourhoods :math:`|t - t_i| < t_f/200` of the switching times and of :math:`t_f`, with
    :math:`\sigma` normalised by :math:`H(t_f) = 0` (so :math:`|\sigma(t_f)| = 1`): positive when the
    sign condition holds strictly there, it is how far :math:`\sigma` stays from changing sign
    between the switchings; near the switching times the proof is the simple-zero / Chebyshev one."""
    hamiltonian: float
    """:math:`H(t_f)` of the certificate (zero to round-off)."""
    switching_function_at_switches: FloatArray
    r""":math:`\sigma(t_i)` at the switching times (zero to round-off)."""
    alpha: float | None
    r""":math:`\alpha = t_f / t_1` of eq. (17), where the three-switching form applies, else ``None``."""
    beta: float | None
    r""":math:`\beta = t_f / t_2` of eq. (17), where the three-switching form applies, else ``None``."""
    success: bool
    """Whether a certified answer was found."""
    message: str
    """What was found, or why it failed."""
    nit: int
    """Newton iterations over all attempts."""
    structure: str
    """Which structure certified: ``"three-switching"`` (eq. (17)-(19)), ``"single-switching"``,
    ``"two-switching"`` (extremely overdamped, see the message) or ``"n-switching"`` (any number); on
    failure ``"failed (rigid-body lower bound)"`` and the times are the rigid body's, a lower bound."""
    solve_time: float = field(default=0.0, compare=False)
    """Wall-clock time of the solve in s."""

    @property
    def fun(self) -> float:
        """Alias of :attr:`final_time` (scipy's name for the objective)."""
        return self.final_time

    @property
    def breakpoints(self) -> FloatArray:
        """``(0, t_1, ..., t_n)``: the start of each arc."""
        return np.concatenate([[0.0], self.switching_times])

    def control(self, t: npt.ArrayLike) -> FloatArray:
        """The control :math:`u(t)` (``0`` after :attr:`final_time`); right-continuous at switches."""
        t = np.asarray(t, dtype=np.float64)
        arc = np.searchsorted(self.switching_times, t, side="right")
        u = self.control_signs[np.clip(arc, 0, self.control_signs.size - 1)]
        return np.where((t >= 0.0) & (t < self.final_time), u, 0.0)

    def switching_function(self, t: npt.ArrayLike) -> FloatArray:
        r"""The switching function :math:`\sigma(t) = \lambda(t)^T B = \lambda_f^T e^{A (t_f - t)} B`."""
        t = np.asarray(t, dtype=np.float64)
        return self.joint.input_response(np.clip(self.final_time - t, 0.0, None)) @ self.costate

    def sample(self, times: npt.ArrayLike | int = 501) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(t, x, u)`` at ``times`` in ``[0, t_f]`` (or that many uniform points), exactly (shared model)."""
        t = np.linspace(0.0, self.final_time, int(times)) if np.isscalar(times) else np.asarray(times, dtype=np.float64)
        if np.any(t < 0.0):
            raise ValueError("times must be >= 0")
        x = self.joint.sample_piecewise_constant(
            np.zeros(4), self.breakpoints, self.control_signs, np.minimum(t, self.final_time)
        )
        if np.any(t > self.final_time):  # at rest at the target after t_f (A x_f = 0, u = 0)
            x[t > self.final_time] = self._final_state()
        return t, x, self.control(t)

    def _final_state(self) -> FloatArray:
        durations = np.diff(np.concatenate([self.breakpoints, [self.final_time]]))
        return self.joint.propagate(np.zeros(4), self.control_signs, durations)[-1]

    def env_actions(self, dt: float, steps: int | None = None) -> npt.NDArray[np.float32]:
        r"""The open-loop policy at the environment's step: the mean of :math:`u(t)` over each step.

        Returns ``steps`` actions (default: enough to cover :math:`t_f`), shape ``(steps, 1)``,
        float32; steps after :math:`t_f` get ``0``. A step that contains a switching time gets the
        mean force, which is in ``[-1, 1]``.
        """
        dt = validation.positive("dt", dt)
        steps = steps_covering(self.final_time, dt) if steps is None else int(steps)
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        edges = np.arange(steps + 1) * dt
        # Integral of u from 0 to each edge: piecewise linear with slopes control_signs.
        knots = np.concatenate([self.breakpoints, [self.final_time]])
        cumulative = np.concatenate([[0.0], np.cumsum(self.control_signs * np.diff(knots))])
        integral = np.interp(np.minimum(edges, self.final_time), knots, cumulative)
        means = np.diff(integral) / dt
        return np.clip(means, -1.0, 1.0).astype(np.float32).reshape(-1, 1)


def solution_of(problem: RestToRestProblem, judged: Judgement, nit: int, message: str, success: bool) -> RestToRestSolution:
    """The :class:`RestToRestSolution` of a judged candidate, mirrored back to the sign of the target."""
    candidate, verdict = judged.candidate, judged.verdict
    mirror = 1.0 if problem.target > 0 else -1.0
    return RestToRestSolution(
        joint=problem.joint,
        target=problem.target,
        final_time=float(candidate.final_time),
        switching_times=np.asarray(candidate.times, dtype=np.float64),
        control_signs=mirror * candidate.signs,
        costate=mirror * judged.costate,
        residual=float(judged.residual),
        certified=bool(success),
        certificate_margin=float(verdict.margin),
        hamiltonian=float(verdict.hamiltonian),
        switching_function_at_switches=mirror * np.asarray(verdict.sigma_switch, dtype=np.float64),
        alpha=candidate.alpha,
        beta=candidate.beta,
        success=bool(success),
        message=message,
        nit=nit,
        structure=candidate.structure,
    )
