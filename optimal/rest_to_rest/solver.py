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
   scalar equation (:func:`~optimal.rest_to_rest.structures.undamped_guess`);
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

**Where the parts are.** Each part is a set of functions of the problem with explicit inputs and
outputs: :mod:`optimal.rest_to_rest.structures` (the candidate structures and the scans of (22)),
:mod:`optimal.rest_to_rest.newton` (Newton on the switching times), :mod:`optimal.rest_to_rest.certificate`
(the certificate, :func:`~optimal.rest_to_rest.certificate.judge`), :mod:`optimal.rest_to_rest.fallbacks`
(strategies 3, 4, 6 and 7). This module is the driver: the strategies in order, each a function of
the problem and of the record of the search so far (:class:`SearchLog`: the roots tried, the extremals
that reach :math:`x_f` but fail the sign test, the reasons, the iterations), which only the driver
writes. The problem is :mod:`optimal.rest_to_rest.problem`, the answer :mod:`optimal.rest_to_rest.result`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from optimal.rest_to_rest.certificate import Judgement, Verdict, costate_of, judge, margin_of
from optimal.rest_to_rest.certificate import certify as certify_candidate
from optimal.rest_to_rest.fallbacks import (
    continuation_in_damping,
    insert_switchings,
    lp_guess,
    two_switching,
    without_close_pairs,
)
from optimal.rest_to_rest.limits import CERTIFIED_PHASE, RESIDUAL_TOLERANCE, phase
from optimal.rest_to_rest.newton import levenberg_marquardt_three, newton_general, newton_three
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.result import RestToRestSolution, solution_of
from optimal.rest_to_rest.structures import (
    Candidate,
    normalised_residual,
    quick_starts,
    scan_three,
    single_candidate,
    three_candidate,
    three_from_guess,
    undamped_guess,
)

FloatArray = npt.NDArray[np.float64]

__all__ = ["SearchLog", "solve_certified", "three_switching_extremals"]


@dataclass
class SearchLog:
    """The record of one solve, written by the driver only: what was tried, what failed and why, the iterations."""

    problem: RestToRestProblem
    max_switchings: int
    nit: int = 0
    failures: list[str] = field(default_factory=list)
    tried: list[FloatArray] = field(default_factory=list)
    """Roots of (22) already tried."""
    failed: list[tuple[Candidate, FloatArray]] = field(default_factory=list)
    """Extremals that reach :math:`x_f` but fail the sign test, with their costates."""
    first_lp_guess: Candidate | None = None
    """The first LP guess (for the two-switching fallback)."""

    def accept(self, candidate: Candidate) -> Judgement | None:
        """:func:`judge` the candidate; a rejection's reason goes to :attr:`failures`."""
        judged = judge(self.problem, candidate)
        if isinstance(judged, str):
            self.failures.append(judged)
            return None
        return judged


def solve_certified(problem: RestToRestProblem, *, max_switchings: int = 7) -> RestToRestSolution:
    r"""The certified time-optimal rest-to-rest motion of ``problem`` (method ``"certified"``).

    ``max_switchings``: the largest number of switchings tried when three do not certify (odd, ``>= 3``).
    ``success`` and ``diagnostics.certified`` are true only for an answer that passed the certificate.
    """
    if not isinstance(problem, RestToRestProblem):
        raise ValueError(f"problem must be a RestToRestProblem, got {type(problem).__name__}")
    if isinstance(max_switchings, bool) or not isinstance(max_switchings, int | np.integer) or max_switchings < 3:
        raise ValueError(f"max_switchings must be an integer >= 3, got {max_switchings!r}")
    start = time.perf_counter()
    log = SearchLog(problem, int(max_switchings))
    judged = next((found for stage in STAGES if (found := stage(log)) is not None), None)
    if judged is None:
        solution = _failure(log)
    else:
        solution = solution_of(problem, judged, log.nit, certified_message(judged), True)
    return replace(solution, solve_time=time.perf_counter() - start)


def certified_message(judged: Judgement) -> str:
    """What a certified answer is, in words."""
    candidate, residual = judged.candidate, judged.residual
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


def _failure(log: SearchLog) -> RestToRestSolution:
    """The rigid-body bang-bang, labelled as what it is: a lower bound on t_f, not an answer."""
    detail = "; ".join(log.failures[-4:]) or "no candidate converged"
    fallback = replace(single_candidate(log.problem), structure="failed (rigid-body lower bound)")
    verdict = Verdict(False, -math.inf, math.nan, np.full(1, math.nan), "no certified solution")
    judged = Judgement(fallback, normalised_residual(log.problem, fallback), np.zeros(4), verdict)
    message = f"no certified solution found ({detail})"
    oscillation = phase(log.problem.joint, log.problem.target)
    if oscillation > CERTIFIED_PHASE:
        message += (
            f"; the joint oscillates {oscillation:.3g} rad over the rigid-body time, beyond the {CERTIFIED_PHASE:g} rad "
            "up to which the solver is tested to certify (clustered switchings); the env's discrete optimum "
            "(the LP, `--dt`) needs no certificate"
        )
    return solution_of(log.problem, judged, log.nit, message, False)


# ---------------------------------------------------------------------- the strategies, in order
def _attempt_three(log: SearchLog, y0: FloatArray) -> Judgement | None:
    """Newton on (22) from ``y0``, then the certificate; a new root that reaches x_f is kept if it fails."""
    y, converged, used = newton_three(log.problem, y0)
    log.nit += used
    if not converged or any(np.max(np.abs(y - other)) < 1e-6 for other in log.tried):
        return None
    log.tried.append(y)
    candidate = three_candidate(log.problem, y)
    judged = log.accept(candidate)
    if judged is None and normalised_residual(log.problem, candidate) <= RESIDUAL_TOLERANCE:
        log.failed.append((candidate, costate_of(log.problem.joint, candidate)))
    return judged


def _first(log: SearchLog, starts: Iterable[FloatArray]) -> Judgement | None:
    """The first certified answer of :func:`_attempt_three` from ``starts``, or ``None``."""
    return next((judged for y0 in starts if (judged := _attempt_three(log, y0)) is not None), None)


def single_or_undamped(log: SearchLog) -> Judgement | None:
    """1. The single switching at t_f/2, else, undamped, the antisymmetric extremal.

    The single switching is the optimum of the undamped joint whose motion matches its period, and
    is accepted for one so close to it that the residual is below tolerance.
    """
    judged = log.accept(single_candidate(log.problem))
    if judged is not None or log.problem.joint.d != 0.0:
        return judged
    guess = undamped_guess(log.problem)
    return None if guess is None else _attempt_three(log, guess)


def quick_scans(log: SearchLog) -> Judgement | None:
    """2. Three switchings from the best local minima of a coarse scan of (22).

    First a small scan of the interior of (24)-(27), enough for moderate parameters (the paper's
    cases), then a wider one.
    """
    return _first(log, quick_starts(log.problem))


def continuation(log: SearchLog) -> Judgement | None:
    """3. Strongly overdamped joints: follow the solution in the damping from a ratio of 2."""
    y, used = continuation_in_damping(log.problem)
    log.nit += used
    return None if y is None else _attempt_three(log, y)


def from_lp_guesses(log: SearchLog) -> Judgement | None:
    """4. A guess from the dual of a discretised problem: three switchings, or any number.

    A finer grid follows if the coarse one does not resolve the structure (pairs of close switchings).
    """
    for per_horizon in (300, 1500):
        lp = lp_guess(log.problem, per_horizon)
        log.first_lp_guess = lp if log.first_lp_guess is None else log.first_lp_guess
        if lp is None:
            continue
        y = three_from_guess(lp)
        if y is not None and (judged := _attempt_three(log, y)) is not None:
            return judged
        for variant in without_close_pairs(lp):
            refined, used = newton_general(log.problem, variant)
            log.nit += used
            if refined is None:
                continue
            judged = log.accept(refined)
            if judged is not None:
                return judged
            log.failed.append((refined, refined.costate))  # type: ignore[arg-type]
    return None


def fine_scans(log: SearchLog) -> Judgement | None:
    """5. Finer scans, then Levenberg-Marquardt on (22).

    Levenberg-Marquardt where Newton's steps are too poorly conditioned (strongly overdamped joints
    whose slow eigenvalue sets a long motion).
    """
    for points in (64, 160):
        judged = _first(log, scan_three(log.problem, points)[:6])
        if judged is not None:
            return judged
    for points in (24, 64):
        for y0 in scan_three(log.problem, points)[:6]:
            y, used = levenberg_marquardt_three(log.problem, y0)
            log.nit += used
            if y is not None and (judged := _attempt_three(log, y)) is not None:
                return judged
    return None


def more_switchings(log: SearchLog) -> Judgement | None:
    """6. More switchings, seeded where the sign condition of a failed extremal is violated."""
    for candidate, costate in log.failed[:4]:
        current, lam = candidate, costate
        while current.times.size + 2 <= log.max_switchings:
            guess = insert_switchings(log.problem, current, lam)
            if guess is None:
                break
            refined, used = newton_general(log.problem, guess)
            log.nit += used
            if refined is None:
                break
            judged = log.accept(refined)
            if judged is not None:
                return judged
            current, lam = refined, refined.costate  # type: ignore[assignment]
    return None


def two_switchings(log: SearchLog) -> Judgement | None:
    """7. The reduced two-switching answer of an extremely overdamped joint (see :func:`two_switching`)."""
    guess = log.first_lp_guess
    if guess is None or guess.times.size != 2:
        return None
    reduced, used = two_switching(log.problem, guess)
    log.nit += used
    return None if reduced is None else log.accept(reduced)


STAGES: tuple[Callable[[SearchLog], Judgement | None], ...] = (
    single_or_undamped,
    quick_scans,
    continuation,
    from_lp_guesses,
    fine_scans,
    more_switchings,
    two_switchings,
)
"""The strategies of the module docstring, in order; the first certified answer ends the search."""


# ---------------------------------------------------------------------- the paper's construction alone
def three_switching_extremals(
    problem: RestToRestProblem, *, scans: tuple[int, ...] = (24, 64), starts: int = 12
) -> tuple[RestToRestSolution, ...]:
    r"""Every three-switching extremal of seed 000's construction that reaches the target, each with its certificate.

    The paper's method: the law :math:`u = +1, -1, +1, -1` of eq. (17)-(19), with :math:`(\alpha, \beta)`
    solving the two conditions (22). Each root of (22) found by Newton from the ``starts`` best local
    minima of the residual on each scan of the :math:`(\alpha, \beta)` region (``scans``: grid sizes, as
    the solver's own scans) is a bang-bang control that brings the joint from rest to rest at the
    target; which of them, if any, is optimal is what the certificate decides. Each is returned as a
    :class:`RestToRestSolution` with its own certificate: ``success`` and ``diagnostics.certified`` tell whether
    it passed, ``message`` why not, ``diagnostics.certificate_margin`` is the smallest :math:`-u\sigma` on the grid
    (negative: :math:`u = -\mathrm{sign}\,\sigma` fails there) also for a rejected extremal. Sorted by
    final time, fastest first; empty if no root reaches the target to the residual tolerance.
    """
    if not isinstance(problem, RestToRestProblem):
        raise ValueError(f"problem must be a RestToRestProblem, got {type(problem).__name__}")
    if (
        not isinstance(scans, tuple | list)
        or not scans
        or any(isinstance(points, bool) or not isinstance(points, int | np.integer) or points < 4 for points in scans)
    ):
        raise ValueError(f"scans must be a non-empty tuple of integers >= 4, got {scans!r}")
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 1:
        raise ValueError(f"starts must be an integer >= 1, got {starts!r}")
    roots: list[FloatArray] = []
    extremals, nit = [], 0
    for points in scans:
        for y0 in scan_three(problem, int(points))[: int(starts)]:
            y, converged, used = newton_three(problem, y0)
            nit += used
            if not converged or any(np.max(np.abs(y - other)) < 1e-6 for other in roots):
                continue
            roots.append(y)
            extremal = _judged_extremal(problem, three_candidate(problem, y), nit)
            if extremal is not None:
                extremals.append(extremal)
    return tuple(sorted(extremals, key=lambda solution: solution.final_time))


def _judged_extremal(problem: RestToRestProblem, candidate: Candidate, nit: int) -> RestToRestSolution | None:
    """A root of (22) that reaches x_f, with its certificate whatever it says; ``None`` if it misses x_f."""
    residual = normalised_residual(problem, candidate)
    if not residual <= RESIDUAL_TOLERANCE:
        return None
    costate = costate_of(problem.joint, candidate)
    verdict = certify_candidate(problem.joint, candidate, costate)
    verdict = verdict._replace(margin=margin_of(problem.joint, candidate, costate))  # also where the proof stopped
    judged = Judgement(candidate, residual, costate, verdict)
    message = certified_message(judged) if verdict.ok else f"rejected by the certificate: {verdict.reason}"
    return solution_of(problem, judged, nit, message, verdict.ok)
