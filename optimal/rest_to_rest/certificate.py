r"""The Pontryagin certificate of a rest-to-rest candidate (eq. (10)-(11) of seed 000).

With the switching times fixed, the costate at :math:`t_f` solves :math:`\sigma(t_i) = 0` and
:math:`H(t_f) = 1 + u(t_f)\sigma(t_f) = 0` (:func:`costate_of`); the candidate is certified when
:math:`\sigma` vanishes at the switching times, :math:`H(t_f) = 0`, and :math:`u = -\mathrm{sign}\,\sigma` is
*proved* on every arc: near each switching time by a Taylor bound or by the extended-Chebyshev property
of :math:`\{1, s, e^{-\zeta s}\cos\omega_d s, e^{-\zeta s}\sin\omega_d s\}`, elsewhere on a grid with the
rigorous bound on :math:`|\sigma''|` (see the docstring of :mod:`optimal.rest_to_rest.solver`).
:func:`judge` is the whole test of one candidate: its residual, its costate (or costates) and the proof.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.limits import RESIDUAL_TOLERANCE, SIGN_NOISE, ZERO_TOLERANCE
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.structures import Candidate, chebyshev_length, normalised_residual

FloatArray = npt.NDArray[np.float64]


class Verdict(NamedTuple):
    """What the certificate says of one candidate and costate."""

    ok: bool
    """Whether the Pontryagin conditions are proved."""
    margin: float
    r"""Smallest :math:`-u\sigma` on the grid (:attr:`CertifiedDiagnostics.certificate_margin`), ``-inf`` if not reached."""
    hamiltonian: float
    """:math:`H(t_f)`."""
    sigma_switch: FloatArray
    r""":math:`\sigma(t_i)`."""
    reason: str
    """``"certified"`` or why not."""


class Judgement(NamedTuple):
    """A candidate that passed :func:`judge`: its residual, the costate that certified it and the verdict."""

    candidate: Candidate
    residual: float
    costate: FloatArray
    verdict: Verdict


class _SwitchingFunction:
    r"""The switching function of a candidate: :math:`\sigma`, :math:`d\sigma/dt` and the bound on :math:`|\sigma''|`.

    :math:`\sigma(t) = \lambda_f^T e^{A(t_f - t)} B`; its oscillator part :math:`o` has a non-increasing
    energy in :math:`s = t_f - t`, so :math:`|\sigma''| \le g(2\zeta + \omega)\sqrt{o'^2 + \omega^2 o^2}` at
    :math:`t` holds for every :math:`t' \le t`.
    """

    def __init__(self, joint: ViscoElasticJoint, final_time: float, costate: FloatArray) -> None:
        r"""Bind to ``joint``, :math:`t_f` and :math:`\lambda_f`."""
        self.joint, self.final_time, self.costate = joint, final_time, costate

    def __call__(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """sigma, d sigma / dt and the bound on |sigma''| valid for t' <= t."""
        joint, costate = self.joint, self.costate
        zeta, omega, gain = joint.damping_rate, joint.natural_frequency, joint.deflection_gain
        s = self.final_time - t
        response = joint.input_response(np.maximum(s, 0.0))
        h = response[..., 1] / gain
        dh = response[..., 3] / gain
        oscillation = costate[1] * h + costate[3] * dh
        d_oscillation = costate[1] * dh + costate[3] * (-2.0 * zeta * dh - omega * omega * h)
        sigma = response @ costate
        d_sigma_ds = joint.u_max / joint.total_mass * costate[0] + gain * d_oscillation
        bound = gain * (2.0 * zeta + omega) * np.sqrt(d_oscillation**2 + (omega * oscillation) ** 2)
        return sigma, -d_sigma_ds, bound


def costate_of(joint: ViscoElasticJoint, candidate: Candidate) -> FloatArray:
    r"""Least-squares :math:`\lambda_f` of :math:`\sigma(t_i) = 0` and :math:`1 + u_n\lambda_f^T B = 0`."""
    rows = np.vstack([joint.input_response(candidate.final_time - candidate.times), candidate.signs[-1] * joint.input_matrix])
    rhs = np.zeros(rows.shape[0])
    rhs[-1] = -1.0
    column = np.max(np.abs(rows), axis=0)
    column[column == 0.0] = 1.0
    solution = np.linalg.lstsq(rows / column, rhs, rcond=None)[0] / column
    return normalise_costate(joint, solution, candidate.signs[-1])


def normalise_costate(joint: ViscoElasticJoint, costate: FloatArray, last_sign: float) -> FloatArray:
    r"""Scale :math:`\lambda_f` so that :math:`H(t_f) = 1 + u_n\lambda_f^T B = 0` exactly.

    Scaling by a positive factor changes neither the zeros nor the signs of :math:`\sigma`; a
    costate with the wrong sign of :math:`\sigma(t_f)` is left as it is (and fails the certificate).
    """
    value = -last_sign * float(costate @ joint.input_matrix)
    return costate / value if value > 0.0 and math.isfinite(value) else costate


def certify(joint: ViscoElasticJoint, candidate: Candidate, costate: FloatArray) -> Verdict:
    """Check the Pontryagin conditions of ``candidate`` with ``costate``."""
    evaluate = _SwitchingFunction(joint, candidate.final_time, costate)
    sigma_switch, slope_switch, _ = evaluate(candidate.times)
    hamiltonian = 1.0 + candidate.signs[-1] * float(costate @ joint.input_matrix)
    if not np.all(np.isfinite(costate)) or not math.isfinite(hamiltonian):
        return Verdict(False, -math.inf, hamiltonian, sigma_switch, "the costate is not finite")
    if abs(hamiltonian) > ZERO_TOLERANCE:
        return Verdict(False, -math.inf, hamiltonian, sigma_switch, f"H(t_f) = {hamiltonian:.3g} is not zero")
    # Zero to round-off: sigma is a sum of terms that can be far larger than sigma (strongly
    # overdamped joints, where {1, s, h, h'} is nearly dependent), so allow 64 ulps of that sum.
    terms = np.abs(joint.input_response(candidate.final_time - candidate.times) * costate).sum(axis=-1)
    if np.any(np.abs(sigma_switch) > np.maximum(ZERO_TOLERANCE, 64.0 * np.finfo(float).eps * terms)):
        return Verdict(
            False, -math.inf, hamiltonian, sigma_switch, "the switching function does not vanish at a switching time"
        )
    covered = _cover_switching_times(joint, candidate, evaluate, sigma_switch, slope_switch)
    if isinstance(covered, str):
        return Verdict(False, -math.inf, hamiltonian, sigma_switch, covered)
    ok, reason = _check_sign_outside(joint, covered, candidate, evaluate)
    margin = margin_of(joint, candidate, costate)
    if ok and margin <= 0.0:
        ok, reason = False, "the sign condition fails on the grid"
    return Verdict(ok, margin, hamiltonian, sigma_switch, reason)


def _cover_switching_times(
    joint: ViscoElasticJoint,
    candidate: Candidate,
    evaluate: _SwitchingFunction,
    sigma_switch: FloatArray,
    slope_switch: FloatArray,
) -> list[tuple[float, float]] | str:
    """Neighbourhoods of the switching times in which no other zero of sigma lies, or the reason there are none.

    Each switching time is (a) one of three zeros within a Chebyshev interval: a nonzero sigma has
    at most three zeros there, so these are all, and simple; (b) a simple zero isolated by a Taylor
    bound; or (c) one of two zeros within a Chebyshev interval with the same sign of sigma checked
    on both sides: an even number of sign changes, at most three zeros, so exactly these two.
    """
    times, n, chebyshev = candidate.times, candidate.times.size, chebyshev_length(joint)
    covered: list[tuple[float, float]] = []
    i = 0
    while i < n:
        if i + 2 < n and times[i + 2] - times[i] < 0.9 * chebyshev:
            covered.append(_window(joint, candidate, i, i + 2))
            i += 3
            continue
        neighbourhood = _isolated(joint, candidate, i, evaluate, sigma_switch, slope_switch)
        if neighbourhood is not None:
            covered.append(neighbourhood)
            i += 1
            continue
        if i + 1 < n and times[i + 1] - times[i] < 0.9 * chebyshev:
            covered.append(_window(joint, candidate, i, i + 1))
            i += 2
            continue
        return f"switching time {i + 1} is not a simple zero of the right sign or could not be isolated"
    return covered


def _window(joint: ViscoElasticJoint, candidate: Candidate, first: int, last: int) -> tuple[float, float]:
    """An interval around times[first..last] shorter than the Chebyshev length, clear of other switches."""
    times, final_time, chebyshev = candidate.times, candidate.final_time, chebyshev_length(joint)
    pad = min(0.45 * chebyshev - 0.5 * (times[last] - times[first]), final_time)
    others = np.concatenate([times[:first], times[last + 1 :]])
    if others.size:
        pad = min(pad, 0.45 * float(np.min(np.abs(others[:, None] - times[None, first : last + 1]))))
    return times[first] - pad, times[last] + pad


def _isolated(
    joint: ViscoElasticJoint,
    candidate: Candidate,
    i: int,
    evaluate: _SwitchingFunction,
    sigma_switch: FloatArray,
    slope_switch: FloatArray,
) -> tuple[float, float] | None:
    """A neighbourhood of times[i] with no other zero (a simple zero, by a Taylor bound), or None."""
    times, signs, final_time, n = candidate.times, candidate.signs, candidate.final_time, candidate.times.size
    # sigma' must have the sign that makes -sign(sigma) go from signs[i] to signs[i + 1].
    if slope_switch[i] * signs[i] <= 0.0:
        return None
    radius = min(final_time / 50.0, 0.45 * chebyshev_length(joint))
    neighbours = [abs(times[i] - times[j]) for j in (i - 1, i + 1) if 0 <= j < n]
    if neighbours:
        radius = min(radius, 0.45 * min(neighbours))
    for _ in range(60):
        # |sigma(t) - sigma'(t_i)(t - t_i)| <= K (t - t_i)^2 / 2 + |sigma(t_i)| on |t - t_i| <= radius;
        # the bound at the latest time (smallest s = t_f - t) holds on the whole neighbourhood.
        _, _, bound_right = evaluate(np.array([min(times[i] + radius, final_time)]))
        if abs(slope_switch[i]) * radius > float(bound_right[0]) * radius * radius + 2.0 * abs(sigma_switch[i]) + SIGN_NOISE:
            return times[i] - radius, times[i] + radius
        radius *= 0.5
    return None


def _check_sign_outside(joint: ViscoElasticJoint, covered, candidate, evaluate) -> tuple[bool, str]:  # type: ignore[no-untyped-def]
    r"""Prove :math:`-u\sigma > 0` on :math:`[0, t_f]` minus ``covered`` with the bound on :math:`\sigma''`."""
    final_time, times, signs = candidate.final_time, candidate.times, candidate.signs
    edges = np.concatenate([[0.0], times, [final_time]])
    spacing = final_time / 400.0
    if math.isfinite(chebyshev_length(joint)):
        spacing = min(spacing, chebyshev_length(joint) / 16.0)
    _, fast = joint.decay_rates
    spacing = min(spacing, 0.5 / max(fast, 1e-300)) if fast > 0.0 else spacing
    covered = [*covered, _end_interval(joint, candidate, evaluate.costate)]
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
            if not _prove_sign(grid, -signs[arc], evaluate, depth=0):
                return False, f"the sign condition fails on arc {arc + 1}"
    return True, "certified"


def _end_interval(joint: ViscoElasticJoint, candidate: Candidate, costate: FloatArray) -> tuple[float, float]:
    r"""An interval :math:`[t_f - \delta, t_f]` on which :math:`\sigma` keeps the sign of :math:`\sigma(t_f)`.

    :math:`\sigma(t_f) = \lambda_f^T B = -u_n` (:math:`H = 0`), :math:`\dot\sigma(t_f) = -\lambda_f^T A B`
    and the bound on :math:`|\sigma''|` at :math:`s = 0` (it holds for all :math:`s \ge 0`) need no
    model evaluation near :math:`s = 0`; returns an empty interval if the Taylor bound is not conclusive.
    """
    final_time = candidate.final_time
    zeta, omega = joint.damping_rate, joint.natural_frequency
    value = -candidate.signs[-1] * float(costate @ joint.input_matrix)  # -u_n sigma(t_f) = 1 after normalisation
    slope = abs(float(costate @ joint.state_matrix @ joint.input_matrix))
    oscillation, d_oscillation = costate[3], costate[1] - 2.0 * zeta * costate[3]  # o(0), o'(0)
    bound = joint.deflection_gain * (2.0 * zeta + omega) * math.hypot(d_oscillation, omega * oscillation)
    delta = min(final_time - (candidate.times[-1] if candidate.times.size else 0.0), 0.05 / omega)
    for _ in range(40):
        if value - slope * delta - 0.5 * bound * delta * delta > SIGN_NOISE:
            return final_time - delta, final_time
        delta *= 0.5
    return final_time, final_time


def _prove_sign(grid: FloatArray, sign: float, evaluate, depth: int) -> bool:  # type: ignore[no-untyped-def]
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
    return _prove_sign(refined, sign, evaluate, depth + 1)


def margin_of(joint: ViscoElasticJoint, candidate: Candidate, costate: FloatArray) -> float:
    r"""Smallest :math:`-u\sigma` on a grid of :math:`[0, t_f]` away from the switching times and :math:`t_f`."""
    final_time, times = candidate.final_time, candidate.times
    count = 2001
    if math.isfinite(chebyshev_length(joint)):
        count = min(200_001, max(count, int(16 * final_time / chebyshev_length(joint))))
    # Also away from t_f, where sigma(t_f) = -u_n exactly (H = 0) and the proof covers the rest.
    grid = np.linspace(0.0, final_time, count)
    distance = np.min(np.abs(grid[:, None] - np.append(times, final_time)[None, :]), axis=1)
    grid = grid[distance >= final_time / 200.0]
    if grid.size == 0:
        return math.inf
    arc = np.searchsorted(times, grid, side="right")
    sigma = joint.input_response(final_time - grid) @ costate
    return float(np.min(-candidate.signs[arc] * sigma))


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


def two_switching_costates(joint: ViscoElasticJoint, candidate: Candidate) -> list[FloatArray]:
    r"""Costates with :math:`\sigma(t_1) = \sigma(t_2) = 0`, :math:`H = 0` and one more condition.

    First the costate without the slow mode (for real eigenvalues :math:`-\eta_s, -\eta_f`,
    :math:`\lambda_\phi = \eta_s\lambda_{\dot\phi}` leaves :math:`\sigma = c_0 + c_1 s + c_2 e^{-\eta_f s}`,
    an extended Chebyshev system with at most two zeros), then ones with a third zero before :math:`t = 0`.
    """
    extra_rows = []
    if joint.damping_rate > joint.natural_frequency:
        slow, _ = joint.decay_rates
        extra_rows.append(np.array([0.0, 1.0, 0.0, -slow]))
    for virtual in (0.01, 0.1, 1.0, 10.0):
        extra_rows.append(joint.input_response(candidate.final_time * (1.0 + virtual)))
    out = []
    for extra in extra_rows:
        rows = np.vstack(
            [joint.input_response(candidate.final_time - candidate.times), extra, candidate.signs[-1] * joint.input_matrix]
        )
        column = np.max(np.abs(rows), axis=0)
        column[column == 0.0] = 1.0
        try:
            costate = np.linalg.solve(rows / column, np.array([0.0, 0.0, 0.0, -1.0])) / column
        except np.linalg.LinAlgError:
            continue
        if np.all(np.isfinite(costate)):
            out.append(normalise_costate(joint, costate, candidate.signs[-1]))
    return out


def candidate_costates(problem: RestToRestProblem, candidate: Candidate) -> list[FloatArray]:
    """The costates a candidate is tried with, by its structure."""
    joint = problem.joint
    if candidate.structure == "single-switching":
        # The rigid part of the costate alone: sigma linear in t, zero at t_f / 2.
        return [np.array([-2.0 / candidate.final_time, 0.0, 1.0, 0.0]) * joint.total_mass / joint.u_max]
    if candidate.structure == "two-switching":
        return two_switching_costates(joint, candidate)
    # For three switchings the costate solves its 4x4 system at the final switching times.
    use_newton = candidate.costate is not None and candidate.times.size != 3
    return [candidate.costate if use_newton else costate_of(joint, candidate)]  # type: ignore[list-item]


def judge(problem: RestToRestProblem, candidate: Candidate) -> Judgement | str:
    """The residual and the certificate of ``candidate``: a :class:`Judgement` if it is certified, else the reason."""
    residual = normalised_residual(problem, candidate)
    if not residual <= RESIDUAL_TOLERANCE:
        return f"{candidate.structure}: residual {residual:.2e}"
    reason = "no costate"
    for costate in candidate_costates(problem, candidate):
        verdict = certify(problem.joint, candidate, costate)
        if verdict.ok:
            return Judgement(candidate, residual, costate, verdict)
        reason = verdict.reason
    return f"{candidate.structure} ({candidate.times.size} switchings): {reason}"
