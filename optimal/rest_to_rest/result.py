r"""The answer of every rest-to-rest method: one :class:`RestToRestSolution`, whatever the method.

The fields every method fills (scipy's ``success``, ``message``, ``nit``, ``fun``, and ``final_time``,
``solve_time``, ``method``, the problem) are on the solution; what only one method knows lives in a
typed sub-object, :attr:`RestToRestSolution.diagnostics`: :class:`CertifiedDiagnostics` (the bang-bang
control, its costate and its Pontryagin certificate) for ``"certified"``, :class:`DiscreteDiagnostics`
(the env's steps, its controls and the LP's evidence) for ``"discrete"`` and ``"held"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.numerics import steps_covering
from optimal.rest_to_rest.certificate import Judgement
from optimal.rest_to_rest.problem import RestToRestProblem

FloatArray = npt.NDArray[np.float64]

__all__ = ["CertifiedDiagnostics", "DiscreteDiagnostics", "RestToRestSolution", "solution_of"]


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class CertifiedDiagnostics:
    r"""What the certified method knows about its answer: the bang-bang control and its Pontryagin certificate.

    ``control_signs[i]`` is the control on the ``i``-th arc, between ``switching_times[i-1]`` and
    ``switching_times[i]`` (from ``0`` to ``final_time``).
    """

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
    """Whether the Pontryagin certificate holds (see :mod:`optimal.rest_to_rest.solver`)."""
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
    structure: str
    """Which structure certified: ``"three-switching"`` (eq. (17)-(19)), ``"single-switching"``,
    ``"two-switching"`` (extremely overdamped, see the message) or ``"n-switching"`` (any number); on
    failure ``"failed (rigid-body lower bound)"`` and the times are the rigid body's, a lower bound."""

    @property
    def breakpoints(self) -> FloatArray:
        """``(0, t_1, ..., t_n)``: the start of each arc."""
        return np.concatenate([[0.0], self.switching_times])


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class DiscreteDiagnostics:
    """What the discrete-time methods know: the least number of env steps to the goal box and its controls."""

    steps: int
    """:math:`N^*`, the least number of steps after which the state can be in the goal box (0 if none found)."""
    dt: float
    """The environment's step in s."""
    controls: FloatArray
    """The ``N*`` controls in ``[-1, 1]`` (the LP solution that lands deepest inside the box)."""
    inflation: float
    r""":math:`s^*(N^*) \le 1`: the final state lies in the box shrunk by this factor (slack ``1 - inflation``)."""
    inflation_below: float
    r""":math:`s^*(N^* - 1) > 1`: the least inflation of the box reachable in one step fewer (``inf`` if
    :math:`N^* = 1`); the evidence that :math:`N^* - 1` steps are infeasible."""
    final_state: FloatArray
    """The state after replaying the float32-rounded controls step by step, as the environment does."""
    replay_steps: int
    """Step at which that replay first enters the box (equals ``steps`` when the float32 rounding is harmless)."""
    monotone: bool
    """Whether bisection was valid (the initial state is at rest, so feasibility is monotone in ``N``)."""


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class RestToRestSolution:
    """The answer of a :class:`RestToRestProblem` by any method; the method's own fields in :attr:`diagnostics`."""

    success: bool
    """Certified: a certified answer was found. Discrete/held: ``N*`` was found and the float32 replay
    enters the box exactly at step ``N*``."""
    message: str
    """What was found, or why it failed."""
    nit: int
    """Newton iterations over all attempts (certified), or linear programs solved (discrete, held)."""
    final_time: float
    """Final time :math:`t_f` in s (discrete, held: :math:`N^* dt`, NaN when no ``N*`` was found)."""
    method: str
    """``"certified"``, ``"discrete"`` or ``"held"``."""
    problem: RestToRestProblem
    """The problem solved (joint, target and, for the discrete-time methods, the grid)."""
    diagnostics: CertifiedDiagnostics | DiscreteDiagnostics
    """The method's own fields: :class:`CertifiedDiagnostics` or :class:`DiscreteDiagnostics`."""
    solve_time: float = field(default=0.0, compare=False)
    """Wall-clock time of the solve in s."""

    @property
    def fun(self) -> float:
        """Alias of :attr:`final_time` (scipy's name for the objective)."""
        return self.final_time

    def _certified(self, what: str) -> CertifiedDiagnostics:
        if not isinstance(self.diagnostics, CertifiedDiagnostics):
            raise ValueError(f"{what} needs the continuous-time answer (method 'certified'), not method {self.method!r}")
        return self.diagnostics

    def control(self, t: npt.ArrayLike) -> FloatArray:
        """The control :math:`u(t)` (``0`` after :attr:`final_time`); right-continuous at switches."""
        diagnostics = self._certified("control")
        t = np.asarray(t, dtype=np.float64)
        arc = np.searchsorted(diagnostics.switching_times, t, side="right")
        u = diagnostics.control_signs[np.clip(arc, 0, diagnostics.control_signs.size - 1)]
        return np.where((t >= 0.0) & (t < self.final_time), u, 0.0)

    def switching_function(self, t: npt.ArrayLike) -> FloatArray:
        r"""The switching function :math:`\sigma(t) = \lambda(t)^T B = \lambda_f^T e^{A (t_f - t)} B`."""
        diagnostics = self._certified("switching_function")
        t = np.asarray(t, dtype=np.float64)
        return self.problem.joint.input_response(np.clip(self.final_time - t, 0.0, None)) @ diagnostics.costate

    def sample(self, times: npt.ArrayLike | int = 501) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(t, x, u)`` at ``times`` in ``[0, t_f]`` (or that many uniform points), exactly (shared model)."""
        diagnostics = self._certified("sample")
        t = np.linspace(0.0, self.final_time, int(times)) if np.isscalar(times) else np.asarray(times, dtype=np.float64)
        if np.any(t < 0.0):
            raise ValueError("times must be >= 0")
        joint = self.problem.joint
        x = joint.sample_piecewise_constant(
            np.zeros(4), diagnostics.breakpoints, diagnostics.control_signs, np.minimum(t, self.final_time)
        )
        if np.any(t > self.final_time):  # at rest at the target after t_f (A x_f = 0, u = 0)
            durations = np.diff(np.concatenate([diagnostics.breakpoints, [self.final_time]]))
            x[t > self.final_time] = joint.propagate(np.zeros(4), diagnostics.control_signs, durations)[-1]
        return t, x, self.control(t)

    def env_actions(self, dt: float | None = None, steps: int | None = None) -> npt.NDArray[np.float32]:
        r"""The open-loop policy at the environment's step ``dt``, shape ``(steps, 1)``, float32.

        Certified: the mean of :math:`u(t)` over each step; ``steps`` actions (default: enough to cover
        :math:`t_f`), steps after :math:`t_f` get ``0``; a step that contains a switching time gets the
        mean force, which is in ``[-1, 1]``. Discrete, held: the ``N*`` controls themselves (``dt``, if
        given, must be the grid's, and ``steps`` is not taken).
        """
        if isinstance(self.diagnostics, DiscreteDiagnostics):
            if steps is not None or (dt is not None and float(dt) != self.diagnostics.dt):
                raise ValueError(
                    f"dt must be the grid's {self.diagnostics.dt:g} s and steps is not taken for method {self.method!r}"
                )
            return self.diagnostics.controls.astype(np.float32).reshape(-1, 1)
        diagnostics = self._certified("env_actions")
        if dt is None:
            raise ValueError("dt must be given (> 0) for the continuous-time answer")
        dt = validation.positive("dt", dt)
        steps = steps_covering(self.final_time, dt) if steps is None else int(steps)
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        edges = np.arange(steps + 1) * dt
        # Integral of u from 0 to each edge: piecewise linear with slopes control_signs.
        knots = np.concatenate([diagnostics.breakpoints, [self.final_time]])
        cumulative = np.concatenate([[0.0], np.cumsum(diagnostics.control_signs * np.diff(knots))])
        integral = np.interp(np.minimum(edges, self.final_time), knots, cumulative)
        means = np.diff(integral) / dt
        return np.clip(means, -1.0, 1.0).astype(np.float32).reshape(-1, 1)


def solution_of(problem: RestToRestProblem, judged: Judgement, nit: int, message: str, success: bool) -> RestToRestSolution:
    """The :class:`RestToRestSolution` of a judged candidate, mirrored back to the sign of the target."""
    candidate, verdict = judged.candidate, judged.verdict
    mirror = 1.0 if problem.target > 0 else -1.0
    diagnostics = CertifiedDiagnostics(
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
        structure=candidate.structure,
    )
    return RestToRestSolution(
        success=bool(success),
        message=message,
        nit=nit,
        final_time=float(candidate.final_time),
        method="certified",
        problem=problem,
        diagnostics=diagnostics,
    )
