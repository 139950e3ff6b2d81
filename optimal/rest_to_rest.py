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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt
from scipy.special import expit

from envs.models import validation
from envs.models.numerics import steps_covering
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.discrete import box_inflation_lp

FloatArray = npt.NDArray[np.float64]

RESIDUAL_TOLERANCE = 1e-9
"""Largest normalised boundary-condition residual of a certified answer."""
ZERO_TOLERANCE = 1e-9
"""Largest :math:`|\\sigma(t_i)|` and :math:`|H(t_f)|` (with :math:`|\\sigma(t_f)| = 1`) of a certified answer
(or 64 ulps of the sum of the magnitudes of the terms of :math:`\\sigma(t_i)`, if larger: round-off)."""
_SIGN_NOISE = 1e-12
"""Values of :math:`|\\sigma|` below this are round-off: a wrong sign there is not evidence."""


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


# ---------------------------------------------------------------------------------------------- limits
MAX_PHASE = RESIDUAL_TOLERANCE / np.finfo(float).eps
r"""Largest :math:`\omega t_R` (rad, :math:`t_R = 2T` the rigid-body time) the solver accepts, about 4.5e6.

Double precision holds a switching time near :math:`t_f` only to :math:`\varepsilon t_f`, which moves
the phase of the oscillation by :math:`\varepsilon\omega t_f`, and the normalised residual by as much; beyond
``RESIDUAL_TOLERANCE / eps`` rad not even the exact switching times rounded to doubles meet the tolerance."""
MAX_DECAY = 1.0 / np.finfo(float).eps
r"""Largest :math:`\eta_f t_R` (:math:`\eta_f \le 2\zeta` the fast decay rate) the solver accepts, about 4.5e15.

Beyond it the fast mode decays within :math:`\varepsilon t_R`, less than the spacing of the doubles near
the switching times: its transient cannot be represented (and for much larger :math:`\zeta` the
eigenvalue formulas overflow)."""


def check_solvable(joint: ViscoElasticJoint, target: float) -> None:
    r"""Refuse, by name and with the admissible range, a joint that double precision cannot solve.

    The problem depends on the parameters only through :math:`\omega T` and :math:`\zeta T`
    (:class:`RestToRestProblem`); the limits are :data:`MAX_PHASE` on :math:`2\omega T` (a bound on
    ``k``) and :data:`MAX_DECAY` on :math:`2\zeta_{fast} T` (a bound on ``d``). Inside them every joint is
    either certified or answered with ``success=False`` and the reason.
    """
    rigid_time = 2.0 * joint.time_scale(target)
    mu = joint.reduced_mass
    phase = joint.natural_frequency * rigid_time
    if not phase <= MAX_PHASE:
        k_max = mu * (MAX_PHASE / rigid_time) ** 2
        raise ValueError(
            f"k = {joint.k:g} N/m makes the joint oscillate {phase:.3g} rad over the rigid-body time {rigid_time:.3g} s; "
            f"double precision resolves switching times only to the phase {MAX_PHASE:.2g} rad at the residual tolerance "
            f"{RESIDUAL_TOLERANCE:g}: k must lie in (0, {k_max:.3g}] N/m for m = {joint.m:g}, b = {joint.b:g}, "
            f"u_max = {joint.u_max:g}, r_f = {target:g}"
        )
    decay = 2.0 * joint.damping_rate * rigid_time
    if not (decay <= MAX_DECAY and math.isfinite(joint.damping_rate**2)):
        d_max = min(MAX_DECAY / rigid_time * mu, math.sqrt(np.finfo(float).max) * mu)
        raise ValueError(
            f"d = {joint.d:g} N s/m gives a fast decay rate 2 zeta = {2.0 * joint.damping_rate:.3g} 1/s, whose transient "
            f"is shorter than the resolution of double precision near the rigid-body time {rigid_time:.3g} s: d must lie "
            f"in [0, {d_max:.3g}] N s/m for m = {joint.m:g}, b = {joint.b:g}, u_max = {joint.u_max:g}, r_f = {target:g}"
        )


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


# ---------------------------------------------------------------------------------------------- solver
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


class _Solver:
    """One solve: the strategies in order, stopping at the first certified candidate."""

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

    def newton_three(self, y0: FloatArray, max_iterations: int = 60) -> tuple[FloatArray, bool]:
        """Damped Newton on eq. (22) from logit coordinates ``y0`` (the Jacobian only at accepted points)."""
        y = np.array(y0, dtype=np.float64)
        residual, _, _ = self._three_residual(y, jacobian=False)
        norm = float(np.max(np.abs(residual)))
        for _ in range(max_iterations):
            self.nit += 1
            if norm < 1e-14:
                return y, True
            if not math.isfinite(norm):
                return y, False
            jac = self._three_jacobian(y)
            if jac is None or not np.all(np.isfinite(jac)):
                return y, False
            try:
                step = -np.linalg.solve(jac, residual)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(jac, residual, rcond=None)[0]
            if not np.all(np.isfinite(step)):
                return y, False
            step *= min(1.0, 4.0 / max(1e-300, float(np.max(np.abs(step)))))
            scale = 1.0
            while scale > 1e-4:
                trial = y + scale * step
                trial_residual, _, final_time = self._three_residual(trial, jacobian=False)
                trial_norm = float(np.max(np.abs(trial_residual)))
                if math.isfinite(final_time) and trial_norm < (1.0 - 1e-4 * scale) * norm:
                    break
                scale *= 0.5
            else:
                return y, norm < 1e-11
            y, residual, norm = trial, trial_residual, trial_norm
            if np.max(np.abs(scale * step)) < 1e-15 * (1.0 + np.max(np.abs(y))):
                return y, norm < 1e-11
        return y, norm < 1e-11

    def levenberg_marquardt_three(self, y0: FloatArray) -> FloatArray | None:
        """Levenberg-Marquardt on (22) from ``y0``; returns the end point if it solves (22) to 1e-12."""
        from scipy.optimize import least_squares

        def residual(y: FloatArray) -> FloatArray:
            value = self._three_residual(y, jacobian=False)[0]
            return value if np.all(np.isfinite(value)) else np.full(2, 1e3)

        def jacobian(y: FloatArray) -> FloatArray:
            jac = self._three_residual(y)[1]
            return jac if jac is not None and np.all(np.isfinite(jac)) else np.eye(2)

        try:
            fit = least_squares(residual, y0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=300)
        except (ValueError, FloatingPointError):
            return None
        self.nit += int(fit.nfev)
        return fit.x if np.max(np.abs(fit.fun)) < 1e-12 and np.all(np.abs(fit.x) < 60.0) else None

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

    # ------------------------------------------------------------------ costate and certificate (eq. (10)-(11))
    def costate(self, candidate: _Candidate) -> FloatArray:
        r"""Least-squares :math:`\lambda_f` of :math:`\sigma(t_i) = 0` and :math:`1 + u_n\lambda_f^T B = 0`."""
        rows = np.vstack([self.joint.input_response(candidate.final_time - candidate.times), candidate.signs[-1] * self.B])
        rhs = np.zeros(rows.shape[0])
        rhs[-1] = -1.0
        column = np.max(np.abs(rows), axis=0)
        column[column == 0.0] = 1.0
        solution = np.linalg.lstsq(rows / column, rhs, rcond=None)[0] / column
        return self.normalise_costate(solution, candidate.signs[-1])

    def normalise_costate(self, costate: FloatArray, last_sign: float) -> FloatArray:
        r"""Scale :math:`\lambda_f` so that :math:`H(t_f) = 1 + u_n\lambda_f^T B = 0` exactly.

        Scaling by a positive factor changes neither the zeros nor the signs of :math:`\sigma`; a
        costate with the wrong sign of :math:`\sigma(t_f)` is left as it is (and fails the certificate).
        """
        value = -last_sign * float(costate @ self.B)
        return costate / value if value > 0.0 and math.isfinite(value) else costate

    def certify(self, candidate: _Candidate, costate: FloatArray) -> tuple[bool, float, float, FloatArray, str]:
        """Check the Pontryagin conditions; returns ``(ok, margin, H(t_f), sigma(t_i), reason)``."""
        joint = self.joint
        final_time, times, signs = candidate.final_time, candidate.times, candidate.signs
        zeta, omega = joint.damping_rate, joint.natural_frequency
        gain = joint.deflection_gain
        rigid = joint.u_max / joint.total_mass

        def evaluate(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            """sigma, d sigma / dt and the bound on |sigma''| valid for t' <= t."""
            s = final_time - t
            response = joint.input_response(np.maximum(s, 0.0))
            h = response[..., 1] / gain
            dh = response[..., 3] / gain
            oscillation = costate[1] * h + costate[3] * dh
            d_oscillation = costate[1] * dh + costate[3] * (-2.0 * zeta * dh - omega * omega * h)
            sigma = response @ costate
            d_sigma_ds = rigid * costate[0] + gain * d_oscillation
            bound = gain * (2.0 * zeta + omega) * np.sqrt(d_oscillation**2 + (omega * oscillation) ** 2)
            return sigma, -d_sigma_ds, bound

        evaluate.costate = costate  # type: ignore[attr-defined]

        sigma_switch, slope_switch, _ = evaluate(times)
        hamiltonian = 1.0 + signs[-1] * float(costate @ self.B)
        if not np.all(np.isfinite(costate)) or not math.isfinite(hamiltonian):
            return False, -math.inf, hamiltonian, sigma_switch, "the costate is not finite"
        if abs(hamiltonian) > ZERO_TOLERANCE:
            return False, -math.inf, hamiltonian, sigma_switch, f"H(t_f) = {hamiltonian:.3g} is not zero"
        # Zero to round-off: sigma is a sum of terms that can be far larger than sigma (strongly
        # overdamped joints, where {1, s, h, h'} is nearly dependent), so allow 64 ulps of that sum.
        terms = np.abs(joint.input_response(final_time - times) * costate).sum(axis=-1)
        if np.any(np.abs(sigma_switch) > np.maximum(ZERO_TOLERANCE, 64.0 * np.finfo(float).eps * terms)):
            return False, -math.inf, hamiltonian, sigma_switch, "the switching function does not vanish at a switching time"
        n = times.size
        # Neighbourhoods of the switching times proved by the Chebyshev property (three zeros
        # within one Chebyshev interval) or by a Taylor bound (a simple zero, nothing else nearby).
        covered: list[tuple[float, float]] = []
        chebyshev = self.chebyshev_length

        def window(first: int, last: int) -> tuple[float, float]:
            """An interval around times[first..last] shorter than the Chebyshev length, clear of other switches."""
            pad = min(0.45 * chebyshev - 0.5 * (times[last] - times[first]), final_time)
            others = np.concatenate([times[:first], times[last + 1 :]])
            if others.size:
                pad = min(pad, 0.45 * float(np.min(np.abs(others[:, None] - times[None, first : last + 1]))))
            return times[first] - pad, times[last] + pad

        def isolated(i: int) -> tuple[float, float] | None:
            """A neighbourhood of times[i] with no other zero (a simple zero, by a Taylor bound), or None."""
            # sigma' must have the sign that makes -sign(sigma) go from signs[i] to signs[i + 1].
            if slope_switch[i] * signs[i] <= 0.0:
                return None
            radius = min(final_time / 50.0, 0.45 * chebyshev)
            neighbours = [abs(times[i] - times[j]) for j in (i - 1, i + 1) if 0 <= j < n]
            if neighbours:
                radius = min(radius, 0.45 * min(neighbours))
            for _ in range(60):
                # |sigma(t) - sigma'(t_i)(t - t_i)| <= K (t - t_i)^2 / 2 + |sigma(t_i)| on |t - t_i| <= radius;
                # the bound at the latest time (smallest s = t_f - t) holds on the whole neighbourhood.
                _, _, bound_right = evaluate(np.array([min(times[i] + radius, final_time)]))
                if (
                    abs(slope_switch[i]) * radius
                    > float(bound_right[0]) * radius * radius + 2.0 * abs(sigma_switch[i]) + _SIGN_NOISE
                ):
                    return times[i] - radius, times[i] + radius
                radius *= 0.5
            return None

        # Each switching time is (a) one of three zeros within a Chebyshev interval: a nonzero sigma has
        # at most three zeros there, so these are all, and simple; (b) a simple zero isolated by a Taylor
        # bound; or (c) one of two zeros within a Chebyshev interval with the same sign of sigma checked
        # on both sides: an even number of sign changes, at most three zeros, so exactly these two.
        i = 0
        while i < n:
            if i + 2 < n and times[i + 2] - times[i] < 0.9 * chebyshev:
                covered.append(window(i, i + 2))
                i += 3
                continue
            neighbourhood = isolated(i)
            if neighbourhood is not None:
                covered.append(neighbourhood)
                i += 1
                continue
            if i + 1 < n and times[i + 1] - times[i] < 0.9 * chebyshev:
                covered.append(window(i, i + 1))
                i += 2
                continue
            reason = f"switching time {i + 1} is not a simple zero of the right sign or could not be isolated"
            return False, -math.inf, hamiltonian, sigma_switch, reason
        ok, reason = self._check_sign_outside(covered, candidate, evaluate)
        margin = self._margin(candidate, costate)
        if ok and margin <= 0.0:
            ok, reason = False, "the sign condition fails on the grid"
        return ok, margin, hamiltonian, sigma_switch, reason

    def _check_sign_outside(self, covered, candidate, evaluate) -> tuple[bool, str]:  # type: ignore[no-untyped-def]
        r"""Prove :math:`-u\sigma > 0` on :math:`[0, t_f]` minus ``covered`` with the bound on :math:`\sigma''`."""
        final_time, times, signs = candidate.final_time, candidate.times, candidate.signs
        edges = np.concatenate([[0.0], times, [final_time]])
        spacing = final_time / 400.0
        if math.isfinite(self.chebyshev_length):
            spacing = min(spacing, self.chebyshev_length / 16.0)
        zeta, omega = self.joint.damping_rate, self.joint.natural_frequency
        fast = zeta + math.sqrt(max(zeta * zeta - omega * omega, 0.0))
        spacing = min(spacing, 0.5 / max(fast, 1e-300)) if fast > 0.0 else spacing
        covered = [*covered, self._end_interval(candidate, evaluate.costate)]
        for arc in range(signs.size):
            lo, hi = edges[arc], edges[arc + 1]
            pieces = [(lo, hi)]
            for a, b in covered:
                pieces = [part for piece in pieces for part in _subtract(piece, (a, b))]
            for a, b in pieces:
                if b - a <= 0.0:
                    continue
                count = max(2, math.ceil((b - a) / spacing) + 1)
                if count > 2_000_000:
                    return False, "the certificate grid would be too large"
                grid = np.linspace(a, b, count)
                if not self._prove_sign(grid, -signs[arc], evaluate, depth=0):
                    return False, f"the sign condition fails on arc {arc + 1}"
        return True, "certified"

    def _end_interval(self, candidate: _Candidate, costate: FloatArray) -> tuple[float, float]:
        r"""An interval :math:`[t_f - \delta, t_f]` on which :math:`\sigma` keeps the sign of :math:`\sigma(t_f)`.

        :math:`\sigma(t_f) = \lambda_f^T B = -u_n` (:math:`H = 0`), :math:`\dot\sigma(t_f) = -\lambda_f^T A B`
        and the bound on :math:`|\sigma''|` at :math:`s = 0` (it holds for all :math:`s \ge 0`) need no
        model evaluation near :math:`s = 0`; returns an empty interval if the Taylor bound is not conclusive.
        """
        joint, final_time = self.joint, candidate.final_time
        zeta, omega = joint.damping_rate, joint.natural_frequency
        value = -candidate.signs[-1] * float(costate @ self.B)  # -u_n sigma(t_f) = 1 after normalisation
        slope = abs(float(costate @ joint.state_matrix @ self.B))
        oscillation, d_oscillation = costate[3], costate[1] - 2.0 * zeta * costate[3]  # o(0), o'(0)
        bound = joint.deflection_gain * (2.0 * zeta + omega) * math.hypot(d_oscillation, omega * oscillation)
        delta = min(final_time - (candidate.times[-1] if candidate.times.size else 0.0), 0.05 / omega)
        for _ in range(40):
            if value - slope * delta - 0.5 * bound * delta * delta > _SIGN_NOISE:
                return final_time - delta, final_time
            delta *= 0.5
        return final_time, final_time

    def _prove_sign(self, grid: FloatArray, sign: float, evaluate, depth: int) -> bool:  # type: ignore[no-untyped-def]
        sigma, _, bound = evaluate(grid)
        value = sign * sigma
        if np.any(value <= 0.0):
            return False
        width = np.diff(grid)
        # Energy decreases in s = t_f - t, so the bound at the right end (smaller s) holds on the interval.
        lower = np.minimum(value[:-1], value[1:]) - bound[1:] * width * width / 8.0
        bad = np.flatnonzero(lower <= 0.0)
        if bad.size == 0:
            return True
        if depth >= 12:
            return False
        refined = np.concatenate([np.linspace(grid[k], grid[k + 1], 9) for k in bad])
        return self._prove_sign(refined, sign, evaluate, depth + 1)

    def _margin(self, candidate: _Candidate, costate: FloatArray) -> float:
        final_time, times = candidate.final_time, candidate.times
        count = 2001
        if math.isfinite(self.chebyshev_length):
            count = min(200_001, max(count, int(16 * final_time / self.chebyshev_length)))
        # Also away from t_f, where sigma(t_f) = -u_n exactly (H = 0) and the proof covers the rest.
        grid = np.linspace(0.0, final_time, count)
        distance = np.min(np.abs(grid[:, None] - np.append(times, final_time)[None, :]), axis=1)
        grid = grid[distance >= final_time / 200.0]
        if grid.size == 0:
            return math.inf
        arc = np.searchsorted(times, grid, side="right")
        sigma = self.joint.input_response(final_time - grid) @ costate
        return float(np.min(-candidate.signs[arc] * sigma))

    # ------------------------------------------------------------------ general structure (any n)
    def newton_general(self, candidate: _Candidate, max_iterations: int = 60) -> _Candidate | None:
        r"""Newton on the square system in :math:`(t_1, \dots, t_n, t_f, \lambda_f)`.

        Equations: :math:`(x(t_f) - x_f)/s = 0` (4), :math:`\sigma(t_i) = 0` (n), :math:`H(t_f) = 0` (1).
        """
        signs = candidate.signs
        n = candidate.times.size
        jump = np.diff(signs)  # u_i - u_{i-1} at each switching time
        costate = self.costate(candidate) if candidate.costate is None else candidate.costate
        column = np.concatenate([np.full(n + 1, self.T), np.maximum(np.abs(costate), 1e-300)])
        z = np.concatenate([candidate.times, [candidate.final_time], costate]) / column
        A = self.joint.state_matrix

        def system(z: FloatArray) -> tuple[FloatArray, FloatArray] | None:
            v = z * column
            times, final_time, lam = v[:n], v[n], v[n + 1 :]
            if np.any(np.diff(np.concatenate([[0.0], times, [final_time]])) <= 0.0):
                return None
            back = final_time - np.concatenate([[0.0], times])
            _, gamma = self.joint.transition(back)
            response = self.joint.input_response(back)
            coefficients = np.concatenate([[signs[0]], jump])
            x = coefficients @ gamma
            f = np.empty(n + 5)
            f[:4] = (x - self.x_f) / self.scales
            sw = response[1:]
            f[4 : 4 + n] = sw @ lam
            f[4 + n] = 1.0 + signs[-1] * (lam @ self.B)
            jac = np.zeros((n + 5, n + 5))
            # d x / d t_i = -(u_i - u_{i-1}) e^{A (t_f - t_i)} B ; d x / d t_f = sum_i c_i e^{A(t_f - t_i)} B
            jac[:4, :n] = (-(jump[:, None] * sw)).T / self.scales[:, None]
            jac[:4, n] = (coefficients @ response) / self.scales
            d_sw = sw @ A.T  # d/ds e^{As}B = A e^{As} B
            jac[4 : 4 + n, :n] = np.diag(-(d_sw @ lam))
            jac[4 : 4 + n, n] = d_sw @ lam
            jac[4 : 4 + n, n + 1 :] = sw
            jac[4 + n, n + 1 :] = signs[-1] * self.B
            return f, jac * column[None, :]

        evaluated = system(z)
        if evaluated is None:
            return None
        f, jac = evaluated
        norm = float(np.max(np.abs(f)))
        for _ in range(max_iterations):
            self.nit += 1
            if norm < 1e-13:
                break
            step = -np.linalg.lstsq(jac, f, rcond=None)[0]
            if not np.all(np.isfinite(step)):
                return None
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
            return None
        v = z * column
        return _Candidate(signs, v[:n], float(v[n]), 0, "n-switching", costate=v[n + 1 :])

    def insert_switchings(self, candidate: _Candidate, costate: FloatArray) -> _Candidate | None:
        """A guess with two more switchings: a pair at the worst violation of the sign condition."""
        final_time = candidate.final_time
        grid = np.linspace(0.0, final_time, 20001)[1:-1]
        arc = np.searchsorted(candidate.times, grid, side="right")
        sigma = self.joint.input_response(final_time - grid) @ costate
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
        signs = _alternating(candidate.signs[0], times.size + 1)
        return _Candidate(signs, times, final_time, 0, "n-switching")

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

    # ------------------------------------------------------------------ a direct guess: the dual of a discretised LP
    def lp_guess(self, per_horizon: int = 300, max_steps: int = 6000) -> _Candidate | None:
        r"""Structure and switching times from the dual of a coarse discretised problem (Neustadt's view).

        For :math:`N` zero-order-hold steps of ``dt`` the least box inflation :math:`s` with
        :math:`|x_N - x_f| \le s\,\text{scales}` is a linear program; at the largest infeasible
        :math:`N` its dual multipliers :math:`\eta` separate :math:`x_f` from the reachable set, and
        :math:`\eta^T e^{A s} B` approximates the switching function. Its zeros seed Newton; the
        certificate alone decides. Used only when the scans of (22) do not certify.
        """
        joint = self.joint
        zeta, omega = joint.damping_rate, joint.natural_frequency
        resolution = 2.0 * math.pi / math.sqrt(max(omega * omega - zeta * zeta, 1e-300)) / 16.0 if zeta < omega else math.inf
        horizon = 2.0 * self.T

        def lp(steps: int, dt: float):  # type: ignore[no-untyped-def]
            edges = (steps - np.arange(steps + 1)) * dt
            _, gamma = joint.transition(edges)
            columns = (gamma[:-1] - gamma[1:]).T / self.scales[:, None]  # x_N = sum_k columns_k u_k
            return box_inflation_lp(columns, -self.x_f / self.scales)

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
        if infeasible.status != 0:
            return None
        marginals = infeasible.ineqlin.marginals
        eta = (marginals[:4] - marginals[4:]) / self.scales
        final_time = steps_hi * dt
        s = np.linspace(0.0, final_time, 20001)
        sigma = joint.input_response(s) @ eta
        crossings = np.flatnonzero(np.sign(sigma[1:]) * np.sign(sigma[:-1]) < 0)
        if crossings.size == 0:
            return None
        times = np.sort(final_time - 0.5 * (s[crossings] + s[crossings + 1]))
        first = np.sign(sigma[-1])
        # Orient by the LP control on the first steps.
        controls = infeasible.x[:-1]
        if controls.size and np.sign(np.mean(controls[: max(1, controls.size // 20)])) == -first:
            first = -first
        signs = _alternating(float(first), times.size + 1)
        return _Candidate(signs, times, final_time, 0, "n-switching")

    @staticmethod
    def without_close_pairs(guess: _Candidate, pairs: int = 3) -> list[_Candidate]:
        """The guess, then the guess without each of its ``pairs`` closest pairs of adjacent switchings.

        A coarse grid turns a near-tangency of the switching function into a spurious pulse pair.
        """
        out = [guess]
        if guess.times.size < 3:
            return out
        gaps = np.diff(guess.times)
        for i in np.argsort(gaps)[:pairs]:
            times = np.delete(guess.times, [i, i + 1])
            out.append(_Candidate(_alternating(guess.signs[0], times.size + 1), times, guess.final_time, 0, guess.structure))
        return out

    # ------------------------------------------------------------------ single switching (d = 0, matched period)
    def single_candidate(self) -> _Candidate:
        final_time = 2.0 * self.T
        return _Candidate(np.array([1.0, -1.0]), np.array([0.5 * final_time]), final_time, 0, "single-switching")

    # ------------------------------------------------------------------ continuation in the damping
    def quick_starts(self):  # type: ignore[no-untyped-def]
        """Starting points of the small scans, lazily: the wider scan only if the first starts fail."""
        yield from self.scan_three(8, tails=False)[:2]
        yield from self.scan_three(24)[:4]

    def quick_three(self) -> FloatArray | None:
        """Logit coordinates of a certified three-switching answer from the small scans alone, or ``None``."""
        for y0 in self.quick_starts():
            y, converged = self.newton_three(y0)
            if converged and self.accept(self.three_candidate(y)) is not None:
                return y
        return None

    def continuation_in_damping(
        self, anchor_ratios: tuple[float, ...] = (2.0, 0.5), max_halvings: int = 8
    ) -> FloatArray | None:
        r"""Follow the root of (22) in :math:`\log d` from a joint with a moderate damping ratio :math:`\zeta/\omega`.

        For strongly overdamped joints the slow eigenvalue :math:`\approx\omega^2/(2\zeta)` makes the
        optimum a long motion (the spring's creep has to be cancelled) whose basin is tiny in the
        :math:`(\alpha, \beta)` plane; the optimum depends continuously on :math:`d`, so it is followed
        from the first anchor ratio whose joint the small scans solve, with Newton (Levenberg-Marquardt
        if needed) at each step and the step halved where a step fails. Only the end point is certified.
        """
        joint = self.joint
        ratio = joint.damping_rate / joint.natural_frequency
        distance = self.problem.distance
        for anchor_ratio in anchor_ratios:
            if ratio <= 1.25 * anchor_ratio:
                continue
            d_anchor = joint.d * anchor_ratio / ratio
            anchor = _Solver(RestToRestProblem(replace(joint, d=d_anchor), distance), 3)
            y = anchor.quick_three()
            self.nit += anchor.nit
            if y is None:
                continue
            y = self._march_damping(y, math.log(d_anchor), math.log(joint.d), max_halvings)
            if y is not None:
                return y
        return None

    def _march_damping(self, y: FloatArray, position: float, end: float, max_halvings: int) -> FloatArray | None:
        joint, distance = self.joint, self.problem.distance
        step = (end - position) / 24.0
        halvings = 0
        while position < end:
            trial = min(end, position + step)
            solver = _Solver(RestToRestProblem(replace(joint, d=math.exp(trial) if trial < end else joint.d), distance), 3)
            y_new, converged = solver.newton_three(y)
            if not converged:
                refined = solver.levenberg_marquardt_three(y)
                converged, y_new = refined is not None, refined if refined is not None else y_new
            self.nit += solver.nit
            if converged:
                position, y = trial, y_new
                step *= 1.5 if halvings == 0 else 1.0
            else:
                halvings += 1
                if halvings > max_halvings:
                    return None
                step *= 0.5
        return y

    # ------------------------------------------------------------------ two switchings (extremely overdamped joints)
    def two_switching(self, guess: _Candidate) -> _Candidate | None:
        r"""The two-switching control that best reaches :math:`x_f` (Gauss-Newton on the times).

        Two switchings cannot reach an arbitrary :math:`x_f` (three unknowns, four conditions), but
        when the slow eigenvalue :math:`\omega^2/(\zeta + \sqrt{\zeta^2 - \omega^2})` is tiny against
        :math:`1/T` the deflection left by the spring's creep is far below the residual tolerance
        (it scales like :math:`(\lambda_{slow} T)^2` static deflections), and the exact optimum would be a
        much slower motion that cancels that creep. Accepted only with residual <= 1e-9 and a certificate
        for the endpoint it reaches.
        """
        from scipy.optimize import least_squares

        signs = guess.signs
        jump = np.diff(signs)

        def residual(z: FloatArray) -> FloatArray:
            times, final_time = z[:2] * self.T, z[2] * self.T
            if not 0.0 < times[0] < times[1] < final_time:
                return np.full(4, 1e3)
            return (self.final_state(signs, times, final_time) - self.x_f) / self.scales

        def jacobian(z: FloatArray) -> FloatArray:
            times, final_time = z[:2] * self.T, z[2] * self.T
            back = final_time - np.concatenate([[0.0], times])
            response = self.joint.input_response(np.maximum(back, 0.0))
            coefficients = np.concatenate([[signs[0]], jump])
            jac = np.empty((4, 3))
            jac[:, :2] = (-(jump[:, None] * response[1:])).T
            jac[:, 2] = coefficients @ response
            return jac * self.T / self.scales[:, None]

        z0 = np.concatenate([guess.times, [guess.final_time]]) / self.T
        fit = least_squares(residual, z0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
        self.nit += int(fit.nfev)
        times, final_time = fit.x[:2] * self.T, float(fit.x[2] * self.T)
        if not 0.0 < times[0] < times[1] < final_time:
            return None
        return _Candidate(signs.copy(), times, final_time, 0, "two-switching")

    def two_switching_costates(self, candidate: _Candidate) -> list[FloatArray]:
        r"""Costates with :math:`\sigma(t_1) = \sigma(t_2) = 0`, :math:`H = 0` and one more condition.

        First the costate without the slow mode (for real eigenvalues :math:`-\eta_s, -\eta_f`,
        :math:`\lambda_\phi = \eta_s\lambda_{\dot\phi}` leaves :math:`\sigma = c_0 + c_1 s + c_2 e^{-\eta_f s}`,
        an extended Chebyshev system with at most two zeros), then ones with a third zero before :math:`t = 0`.
        """
        joint = self.joint
        zeta, omega = joint.damping_rate, joint.natural_frequency
        extra_rows = []
        if zeta > omega:
            slow = omega * omega / (zeta + math.sqrt((zeta - omega) * (zeta + omega)))
            extra_rows.append(np.array([0.0, 1.0, 0.0, -slow]))
        for virtual in (0.01, 0.1, 1.0, 10.0):
            extra_rows.append(joint.input_response(candidate.final_time * (1.0 + virtual)))
        out = []
        for extra in extra_rows:
            rows = np.vstack(
                [joint.input_response(candidate.final_time - candidate.times), extra, candidate.signs[-1] * self.B]
            )
            column = np.max(np.abs(rows), axis=0)
            column[column == 0.0] = 1.0
            try:
                costate = np.linalg.solve(rows / column, np.array([0.0, 0.0, 0.0, -1.0])) / column
            except np.linalg.LinAlgError:
                continue
            if np.all(np.isfinite(costate)):
                out.append(self.normalise_costate(costate, candidate.signs[-1]))
        return out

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
        tried: list[FloatArray] = []
        failed: list[tuple[_Candidate, FloatArray]] = []

        def attempt_three(y0: FloatArray) -> RestToRestSolution | None:
            y, converged = self.newton_three(y0)
            if not converged:
                return None
            if any(np.max(np.abs(y - other)) < 1e-6 for other in tried):
                return None
            tried.append(y)
            candidate = self.three_candidate(y)
            solution = self.accept(candidate)
            if solution is None and self.normalised_residual(candidate) <= RESIDUAL_TOLERANCE:
                failed.append((candidate, self.costate(candidate)))
            return solution

        # 1. The single switching at t_f/2 (the undamped joint whose motion matches its period, or one so
        #    close to it that the residual is below tolerance), else, undamped, the antisymmetric extremal.
        solution = self.accept(self.single_candidate())
        if solution is not None:
            return solution
        if self.joint.d == 0.0:
            guess = self.undamped_guess()
            if guess is not None:
                solution = attempt_three(guess)
                if solution is not None:
                    return solution
        # 2. Three switchings from the best local minima of a coarse scan of (22): first a small one of
        #    the interior of (24)-(27), enough for moderate parameters (the paper's cases), then a wider one.
        for y0 in self.quick_starts():
            solution = attempt_three(y0)
            if solution is not None:
                return solution
        # 3. Strongly overdamped joints: follow the solution in the damping from a ratio of 2.
        y = self.continuation_in_damping()
        if y is not None:
            solution = attempt_three(y)
            if solution is not None:
                return solution
        # 4. A guess from the dual of a discretised problem: three switchings, or any number; a finer
        #    grid if the coarse one does not resolve the structure (pairs of close switchings).
        guess = None
        for per_horizon in (300, 1500):
            lp = self.lp_guess(per_horizon)
            guess = lp if guess is None else guess
            if lp is None:
                continue
            if lp.times.size == 3 and lp.signs[0] > 0:
                c1 = 0.5 - lp.times[0] / lp.final_time
                w = (lp.times[1] - lp.times[0]) / lp.final_time
                c2 = 1.0 - lp.times[2] / lp.final_time
                if 0.0 < c1 < 0.5 and 0.0 < c2 < 0.5 and 0.0 < w < 0.5:
                    solution = attempt_three(np.array([math.log((0.5 - c1) / c1), math.log(w / c2)]))
                    if solution is not None:
                        return solution
            for variant in self.without_close_pairs(lp):
                refined = self.newton_general(variant)
                if refined is not None:
                    solution = self.accept(refined)
                    if solution is not None:
                        return solution
                    failed.append((refined, refined.costate))  # type: ignore[arg-type]
        # 5. Finer scans, then Levenberg-Marquardt on (22) where Newton's steps are too poorly conditioned
        #    (strongly overdamped joints whose slow eigenvalue sets a long motion).
        for points in (64, 160):
            for y0 in self.scan_three(points)[:6]:
                solution = attempt_three(y0)
                if solution is not None:
                    return solution
        for points in (24, 64):
            for y0 in self.scan_three(points)[:6]:
                y = self.levenberg_marquardt_three(y0)
                if y is not None:
                    solution = attempt_three(y)
                    if solution is not None:
                        return solution
        # 6. More switchings, seeded where the sign condition of a failed extremal is violated.
        for candidate, costate in failed[:4]:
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
        # 7. The reduced two-switching answer of an extremely overdamped joint (see two_switching).
        if guess is not None and guess.times.size == 2:
            reduced = self.two_switching(guess)
            if reduced is not None:
                solution = self.accept(reduced)
                if solution is not None:
                    return solution
        detail = "; ".join(self.failures[-4:]) or "no candidate converged"
        # The rigid-body bang-bang, labelled as what it is: a lower bound on t_f, not an answer.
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


def _subtract(piece: tuple[float, float], hole: tuple[float, float]) -> list[tuple[float, float]]:
    lo, hi = piece
    a, b = hole
    if b <= lo or a >= hi:
        return [piece]
    parts = []
    if a > lo:
        parts.append((lo, a))
    if b < hi:
        parts.append((b, hi))
    return parts
