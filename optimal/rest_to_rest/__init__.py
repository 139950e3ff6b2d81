r"""Certified time-optimal rest-to-rest motion of the visco-elastic joint (seed 000).

The problem (eq. (6)-(8) of seed 000): with the decoupled state :math:`x = (r, \phi, \dot r, \dot\phi)`
of the shared model :class:`envs.models.ViscoElasticJoint`,

.. math::

    \min t_f \quad\text{s.t.}\quad \dot x = A x + B u,\ |u| \le 1,\ x(0) = 0,\ x(t_f) = x_f = (r_f, 0, 0, 0).

**Method (Sect. III-IV of seed 000).** For :math:`r_f > 0` the three-switching bang-bang law
:math:`u = +1, -1, +1, -1` is parametrised as in eq. (17)-(19): :math:`t_1 = t_f/\alpha`,
:math:`t_2 = t_f/\beta`, :math:`t_3 = t_f (2\alpha + \alpha\beta - 2\beta)/(2\alpha\beta)` and

.. math::

    t_f = 2\alpha\sqrt{\frac{\beta}{\alpha\beta(\alpha + 4) + 4\alpha(2 - \alpha) - 8\beta}}\,
          \sqrt{\frac{M r_f}{u_{max}}},

which brings the rigid body (3) from rest to rest at :math:`r_f` for every admissible
:math:`(\alpha, \beta)` (eq. (24)-(27); (26) is printed "a beta" in the paper and reads
:math:`\alpha\beta - 2(\alpha - \beta) > 0`, i.e. :math:`t_3 < t_f`; (19) and (27) were re-derived
and agree with the paper). The two remaining conditions (22), :math:`\phi(t_f) = \dot\phi(t_f) = 0`,
are solved by Newton's method with an analytic Jacobian (instead of ``fmincon`` on the loss (23)), in
the logit coordinates of :math:`p = 1/\alpha \in (0, 1/2)` and :math:`w = 1/\beta - 1/\alpha \in (0, 1/2)`,
so that the iterates stay admissible and the corners of the region, where the solution lies for
stiff or strongly damped joints, are resolved. The arcs have the durations
:math:`t_f\,(p,\ w,\ 1/2 - p,\ 1/2 - w)`.

**Certificate (eq. (10)-(11)).** With the switching times fixed, the costate at :math:`t_f` solves
the linear system :math:`\sigma(t_i) = 0` and :math:`H(t_f) = 1 + u(t_f)\,\sigma(t_f) = 0`, where the
switching function is propagated backward, well conditioned,
:math:`\sigma(t) = \lambda(t)^T B = \lambda_f^T e^{A (t_f - t)} B` (:meth:`ViscoElasticJoint.input_response`).
The answer is certified when (i) the boundary conditions re-simulated with the shared model hold to
``1e-9`` (normalised by the natural scales of the task), (ii) :math:`\sigma` vanishes at every
switching time and :math:`H(t_f) = 0` (to round-off), and (iii) :math:`u = -\mathrm{sign}\,\sigma` on
every arc. (iii) is proved, not sampled: on intervals away from the switching times the sign of
:math:`\sigma` is checked with the rigorous bound
:math:`|\sigma''| \le (u_{max}/b)(2\zeta + \omega)\sqrt{o'^2 + \omega^2 o^2}` (the oscillator part
:math:`o` of :math:`\sigma` has a non-increasing energy in :math:`s = t_f - t`), refining the grid
where needed; each switching time is shown to be a simple zero with no other zero nearby by a Taylor
bound, or, for three (two) zeros within half a damped period, by the extended-Chebyshev property of
:math:`\{1, s, e^{-\zeta s}\cos\omega_d s, e^{-\zeta s}\sin\omega_d s\}` (at most three zeros counting
multiplicity on such an interval; on the whole line for real eigenvalues, which is Theorem 1): three
known zeros are then all of them, and two known zeros with the same sign of :math:`\sigma` checked on
both sides are all of them (an even number of sign changes, at most three zeros). The zero conditions
themselves hold to round-off. The system is normal and :math:`A x_f = 0`, so a certified extremal is
the unique time-optimal control (for the end point it reaches, within the residual tolerance of
:math:`x_f`).

**Other structures.** Three switchings is a hypothesis that the certificate tests, and it fails:
lightly damped stiff joints over long distances need 5 to 13 switchings (complex eigenvalues, where
Theorem 1 bounds nothing), and so do lightly damped joints whose motion nearly matches the natural
period (two ultra-short pulse pairs). The strategies, in order, stopping at the first certified answer:

1. the single switching at :math:`t_f/2` (optimal for :math:`d = 0` and a motion matching the period,
   where the :math:`(\alpha, \beta)` form degenerates to :math:`\alpha = 2`, and accepted for any joint
   whose residual it meets); for :math:`d = 0` the antisymmetric three-switching extremal, from one
   scalar equation (:meth:`_Solver.undamped_guess`);
2. Newton on (22) from the local minima of coarse scans of the :math:`(\alpha, \beta)` region;
3. for strongly overdamped joints, continuation in :math:`d` from a damping ratio of 2;
4. a guess of the structure from the dual of a discretised LP (coarse, then finer), solved by Newton
   on the square system of any number of switchings;
5. finer scans, Levenberg-Marquardt on (22);
6. two more switchings inserted where the sign condition of a failed extremal is violated, up to
   ``max_switchings``;
7. for extremely overdamped joints, a two-switching control whose residual (the spring's creep) is
   below tolerance.

If nothing certifies, the answer says so (``success=False``).

**Where the parts are.** :mod:`optimal.rest_to_rest.structures` (the candidate structures and the
scans of (22)), :mod:`optimal.rest_to_rest.newton` (Newton on the switching times),
:mod:`optimal.rest_to_rest.certificate` (the certificate), :mod:`optimal.rest_to_rest.fallbacks`
(strategies 3, 4, 6 and 7); this module holds the result, the problem, the limits of double precision
(:mod:`optimal.rest_to_rest.limits`) and the driver.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.numerics import steps_covering
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.fallbacks import _Fallbacks
from optimal.rest_to_rest.limits import MAX_DECAY, MAX_PHASE, check_solvable  # noqa: F401 (re-exported)
from optimal.rest_to_rest.structures import (  # noqa: F401 (re-exported: tests and callers import them from here)
    _SIGN_NOISE,
    RESIDUAL_TOLERANCE,
    ZERO_TOLERANCE,
    _alternating,
    _Candidate,
)

FloatArray = npt.NDArray[np.float64]


# ---------------------------------------------------------------------------------------------- result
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


# ---------------------------------------------------------------------------------------------- problem
@dataclass(frozen=True)
class RestToRestProblem:
    r"""The time-optimal rest-to-rest problem of seed 000 for one joint and displacement.

    The problem depends on the parameters only through :math:`\omega T` and :math:`\zeta T`, with the
    time scale :math:`T = \sqrt{M |r_f| / u_{max}}` (scale time by :math:`T`, :math:`r` by
    :math:`r_f` and :math:`\phi` by :math:`u_{max} T^2 / b`): the solver works in arc fractions of
    :math:`t_f` and in :math:`t_f / T`.
    """

    joint: ViscoElasticJoint
    target: float

    def __post_init__(self) -> None:
        """Validate the target."""
        if not isinstance(self.joint, ViscoElasticJoint):
            raise ValueError(f"joint must be a ViscoElasticJoint, got {type(self.joint).__name__}")
        object.__setattr__(self, "target", validation.nonzero("target", self.target))
        check_solvable(self.joint, self.target)

    @property
    def distance(self) -> float:
        """:math:`|r_f|`."""
        return abs(self.target)

    @property
    def time_scale(self) -> float:
        r""":math:`T = \sqrt{M |r_f| / u_{max}}` (half the rigid-body minimum time)."""
        return self.joint.time_scale(self.target)

    @property
    def scales(self) -> FloatArray:
        """Natural scales of ``(r, phi, r', phi')`` (those of the environment's goal box)."""
        return self.joint.scales(self.target)

    def solve(self, *, max_switchings: int = 7) -> RestToRestSolution:
        """Solve and certify; see :func:`solve_rest_to_rest`."""
        return _Solver(self, max_switchings).run()


def solve_rest_to_rest(joint: ViscoElasticJoint, target: float, *, max_switchings: int = 7) -> RestToRestSolution:
    r"""Time-optimal rest-to-rest motion of ``joint`` over ``target`` metres, with its certificate.

    Parameters
    ----------
    joint
        The visco-elastic joint (any ``m, b, k > 0``, ``d >= 0``, ``u_max > 0``).
    target
        The displacement :math:`r_f \ne 0` of the centre of mass in m; a negative one mirrors the
        control.
    max_switchings
        Largest number of switchings tried when three do not certify (odd, ``>= 3``).

    Returns
    -------
    RestToRestSolution
        ``success`` and ``certified`` are true only for an answer that passed the certificate.
    """
    if not isinstance(max_switchings, int | np.integer) or max_switchings < 3:
        raise ValueError(f"max_switchings must be an integer >= 3, got {max_switchings!r}")
    return RestToRestProblem(joint, target).solve(max_switchings=int(max_switchings))


def three_switching_extremals(
    joint: ViscoElasticJoint, target: float, *, scans: tuple[int, ...] = (24, 64), starts: int = 12
) -> tuple[RestToRestSolution, ...]:
    r"""Every three-switching extremal of seed 000's construction that reaches the target, each with its certificate.

    The paper's method: the law :math:`u = +1, -1, +1, -1` of eq. (17)-(19), with :math:`(\alpha, \beta)`
    solving the two conditions (22). Each root of (22) found by Newton from the ``starts`` best local
    minima of the residual on each scan of the :math:`(\alpha, \beta)` region (``scans``: grid sizes, as
    the solver's own scans) is a bang-bang control that brings the joint from rest to rest at the
    target; which of them, if any, is optimal is what the certificate decides. Each is returned as a
    :class:`RestToRestSolution` with its own certificate: ``certified`` and ``success`` tell whether it
    passed, ``message`` why not, ``certificate_margin`` is the smallest :math:`-u\sigma` on the grid
    (negative: :math:`u = -\mathrm{sign}\,\sigma` fails there) also for a rejected extremal. Sorted by
    final time, fastest first; empty if no root reaches the target to the residual tolerance.

    Parameters
    ----------
    joint, target
        As :func:`solve_rest_to_rest`.
    scans
        Grid sizes of the scans of the logit square of :math:`(1/\alpha, 1/\beta - 1/\alpha)` (each ``>= 4``).
    starts
        Local minima of each scan that Newton starts from (``>= 1``).
    """
    if (
        not isinstance(scans, tuple | list)
        or not scans
        or any(isinstance(points, bool) or not isinstance(points, int | np.integer) or points < 4 for points in scans)
    ):
        raise ValueError(f"scans must be a non-empty tuple of integers >= 4, got {scans!r}")
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 1:
        raise ValueError(f"starts must be an integer >= 1, got {starts!r}")
    return _Solver(RestToRestProblem(joint, target), 7).three_switching_extremals(tuple(int(p) for p in scans), int(starts))


# ---------------------------------------------------------------------------------------------- solver
class _Solver(_Fallbacks):
    """One solve: the strategies in order, stopping at the first certified candidate."""

    # ------------------------------------------------------------------ driver
    def accept(self, candidate: _Candidate) -> RestToRestSolution | None:
        residual = self.normalised_residual(candidate)
        if not residual <= RESIDUAL_TOLERANCE:
            self.failures.append(f"{candidate.structure}: residual {residual:.2e}")
            return None
        if candidate.structure == "single-switching":
            # The rigid part of the costate alone: sigma linear in t, zero at t_f / 2.
            costates = [np.array([-2.0 / candidate.final_time, 0.0, 1.0, 0.0]) * self.joint.total_mass / self.joint.u_max]
        elif candidate.structure == "two-switching":
            costates = self.two_switching_costates(candidate)
        else:
            # For three switchings the costate solves its 4x4 system at the final switching times.
            use_newton = candidate.costate is not None and candidate.times.size != 3
            costates = [candidate.costate if use_newton else self.costate(candidate)]
        reason = "no costate"
        for costate in costates:
            ok, margin, hamiltonian, sigma_switch, reason = self.certify(candidate, costate)
            if ok:
                break
        else:
            self.failures.append(f"{candidate.structure} ({candidate.times.size} switchings): {reason}")
            return None
        return self.result(
            candidate, costate, residual, True, margin, hamiltonian, sigma_switch, self._certified_message(candidate, residual)
        )

    def three_switching_extremals(self, scans: tuple[int, ...], starts: int) -> tuple[RestToRestSolution, ...]:
        """The roots of (22) from the scans that reach x_f, each with its certificate (see the public function)."""
        roots: list[FloatArray] = []
        extremals = []
        for points in scans:
            for y0 in self.scan_three(points)[:starts]:
                y, converged = self.newton_three(y0)
                if not converged or any(np.max(np.abs(y - other)) < 1e-6 for other in roots):
                    continue
                roots.append(y)
                candidate = self.three_candidate(y)
                residual = self.normalised_residual(candidate)
                if not residual <= RESIDUAL_TOLERANCE:
                    continue
                costate = self.costate(candidate)
                ok, _, hamiltonian, sigma_switch, reason = self.certify(candidate, costate)
                margin = self._margin(candidate, costate)  # also where the proof stopped before the grid
                message = self._certified_message(candidate, residual) if ok else f"rejected by the certificate: {reason}"
                extremals.append(self.result(candidate, costate, residual, ok, margin, hamiltonian, sigma_switch, message))
        return tuple(sorted(extremals, key=lambda solution: solution.final_time))

    def _certified_message(self, candidate: _Candidate, residual: float) -> str:
        n = candidate.times.size
        text = (
            f"certified: {n} switching{'s' if n != 1 else ''} ({candidate.structure}); sigma vanishes at the switching "
            f"times, H(t_f) = 0 and u = -sign(sigma) is proved on every arc; residual {residual:.1e}"
        )
        if candidate.structure == "two-switching":
            text += (
                "; the joint is so overdamped that the spring's creep left by two switchings is below the residual "
                "tolerance: this is the optimum for the endpoint it reaches, the exact rest-to-rest optimum is a far "
                "slower motion"
            )
        return text

    def result(
        self, candidate, costate, residual, certified, margin, hamiltonian, sigma_switch, message
    ) -> RestToRestSolution:  # type: ignore[no-untyped-def]
        mirror = 1.0 if self.problem.target > 0 else -1.0
        return RestToRestSolution(
            joint=self.joint,
            target=self.problem.target,
            final_time=float(candidate.final_time),
            switching_times=np.asarray(candidate.times, dtype=np.float64),
            control_signs=mirror * candidate.signs,
            costate=mirror * costate,
            residual=float(residual),
            certified=bool(certified),
            certificate_margin=float(margin),
            hamiltonian=float(hamiltonian),
            switching_function_at_switches=mirror * np.asarray(sigma_switch, dtype=np.float64),
            alpha=candidate.alpha,
            beta=candidate.beta,
            success=bool(certified),
            message=message,
            nit=self.nit,
            structure=candidate.structure,
        )

    def run(self) -> RestToRestSolution:
        start = time.perf_counter()
        solution = self._run()
        object.__setattr__(solution, "solve_time", time.perf_counter() - start)
        return solution

    def _run(self) -> RestToRestSolution:
        """The strategies of the module docstring in order; the first certified answer, else a failure."""
        self._tried: list[FloatArray] = []  # roots of (22) already tried
        self._failed: list[tuple[_Candidate, FloatArray]] = []  # extremals that reach x_f but fail the sign test
        self._lp_guess: _Candidate | None = None  # the first LP guess (for the two-switching fallback)
        stages = (
            self._single_or_undamped,
            self._quick_scans,
            self._continuation,
            self._from_lp_guesses,
            self._fine_scans,
            self._more_switchings,
            self._two_switchings,
        )
        for stage in stages:
            solution = stage()
            if solution is not None:
                return solution
        return self._failure()

    def _attempt_three(self, y0: FloatArray) -> RestToRestSolution | None:
        """Newton on (22) from ``y0``, then the certificate; a new root that reaches x_f is kept if it fails."""
        y, converged = self.newton_three(y0)
        if not converged:
            return None
        if any(np.max(np.abs(y - other)) < 1e-6 for other in self._tried):
            return None
        self._tried.append(y)
        candidate = self.three_candidate(y)
        solution = self.accept(candidate)
        if solution is None and self.normalised_residual(candidate) <= RESIDUAL_TOLERANCE:
            self._failed.append((candidate, self.costate(candidate)))
        return solution

    def _first(self, starts) -> RestToRestSolution | None:  # type: ignore[no-untyped-def]
        """The first certified answer of :meth:`_attempt_three` from ``starts``, or ``None``."""
        for y0 in starts:
            solution = self._attempt_three(y0)
            if solution is not None:
                return solution
        return None

    def _single_or_undamped(self) -> RestToRestSolution | None:
        """1. The single switching at t_f/2, else, undamped, the antisymmetric extremal.

        The single switching is the optimum of the undamped joint whose motion matches its period, and
        is accepted for one so close to it that the residual is below tolerance.
        """
        solution = self.accept(self.single_candidate())
        if solution is not None or self.joint.d != 0.0:
            return solution
        guess = self.undamped_guess()
        return None if guess is None else self._attempt_three(guess)

    def _quick_scans(self) -> RestToRestSolution | None:
        """2. Three switchings from the best local minima of a coarse scan of (22).

        First a small scan of the interior of (24)-(27), enough for moderate parameters (the paper's
        cases), then a wider one.
        """
        return self._first(self.quick_starts())

    def _continuation(self) -> RestToRestSolution | None:
        """3. Strongly overdamped joints: follow the solution in the damping from a ratio of 2."""
        y = self.continuation_in_damping()
        return None if y is None else self._attempt_three(y)

    def _from_lp_guesses(self) -> RestToRestSolution | None:
        """4. A guess from the dual of a discretised problem: three switchings, or any number.

        A finer grid follows if the coarse one does not resolve the structure (pairs of close switchings).
        """
        for per_horizon in (300, 1500):
            lp = self.lp_guess(per_horizon)
            self._lp_guess = lp if self._lp_guess is None else self._lp_guess
            if lp is None:
                continue
            if lp.times.size == 3 and lp.signs[0] > 0:
                c1 = 0.5 - lp.times[0] / lp.final_time
                w = (lp.times[1] - lp.times[0]) / lp.final_time
                c2 = 1.0 - lp.times[2] / lp.final_time
                if 0.0 < c1 < 0.5 and 0.0 < c2 < 0.5 and 0.0 < w < 0.5:
                    solution = self._attempt_three(np.array([math.log((0.5 - c1) / c1), math.log(w / c2)]))
                    if solution is not None:
                        return solution
            for variant in self.without_close_pairs(lp):
                refined = self.newton_general(variant)
                if refined is not None:
                    solution = self.accept(refined)
                    if solution is not None:
                        return solution
                    self._failed.append((refined, refined.costate))  # type: ignore[arg-type]
        return None

    def _fine_scans(self) -> RestToRestSolution | None:
        """5. Finer scans, then Levenberg-Marquardt on (22).

        Levenberg-Marquardt where Newton's steps are too poorly conditioned (strongly overdamped joints
        whose slow eigenvalue sets a long motion).
        """
        for points in (64, 160):
            solution = self._first(self.scan_three(points)[:6])
            if solution is not None:
                return solution
        for points in (24, 64):
            for y0 in self.scan_three(points)[:6]:
                y = self.levenberg_marquardt_three(y0)
                if y is not None:
                    solution = self._attempt_three(y)
                    if solution is not None:
                        return solution
        return None

    def _more_switchings(self) -> RestToRestSolution | None:
        """6. More switchings, seeded where the sign condition of a failed extremal is violated."""
        for candidate, costate in self._failed[:4]:
            current, lam = candidate, costate
            while current.times.size + 2 <= self.max_switchings:
                guess = self.insert_switchings(current, lam)
                if guess is None:
                    break
                refined = self.newton_general(guess)
                if refined is None:
                    break
                solution = self.accept(refined)
                if solution is not None:
                    return solution
                current, lam = refined, refined.costate  # type: ignore[assignment]
        return None

    def _two_switchings(self) -> RestToRestSolution | None:
        """7. The reduced two-switching answer of an extremely overdamped joint (see two_switching)."""
        guess = self._lp_guess
        if guess is None or guess.times.size != 2:
            return None
        reduced = self.two_switching(guess)
        return None if reduced is None else self.accept(reduced)

    def _failure(self) -> RestToRestSolution:
        """The rigid-body bang-bang, labelled as what it is: a lower bound on t_f, not an answer."""
        detail = "; ".join(self.failures[-4:]) or "no candidate converged"
        fallback = self.single_candidate()
        fallback.structure = "failed (rigid-body lower bound)"
        return self.result(
            fallback,
            np.zeros(4),
            self.normalised_residual(fallback),
            False,
            -math.inf,
            math.nan,
            np.full(1, math.nan),
            f"no certified solution found ({detail})",
        )
