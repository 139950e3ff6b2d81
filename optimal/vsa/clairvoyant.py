r"""The clairvoyant bound of a disturbed VSA episode: the best objective any control reaches knowing the disturbance.

A disturbed episode of the VSA envs (:class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`) steps a *plant*
(the episode's joint, or under ``model_mismatch`` a perturbed one) under a torque on the link drawn for the whole
episode at the reset and held over each env step (``torque_noise``), :math:`M\ddot\phi = -\tau_J(\phi, u) - \tau_k`
on step ``k``. Knowing both in advance, the best any control can do is an open-loop optimal-control problem with a
known, piecewise-constant input; :func:`solve_clairvoyant` solves it.

* **No noise** (model mismatch alone): the plant's own optimum from the episode's start, by the certified indirect
  method (:func:`optimal.vsa.solve_indirect` with the plant's joint).
* **Torque noise**: the direct method of :mod:`optimal.vsa.direct` with the noise as a known input -- bang-bang
  schedules with a first sign and :math:`N` *continuous* switching times, screened from random starts for every
  :math:`N` up to a bound that grows until the best schedule leaves three switchings unused, polished by L-BFGS-B
  with central-difference gradients, and polished also from the nominal optimum's schedule (and the plant's optimum
  under a mismatch too) and from the policy's own realised schedule (:func:`polish_with_policy`).

**Continuous switching times, not per-step choices.** The env holds one command ``u`` in ``[-1, 1]`` per step, so an
env policy is a piecewise-constant control on the step grid. The dynamics are affine in ``u`` and the switching
function :math:`\phi\lambda_2` has no singular arcs, so the relaxation theorem puts every such control's final state
in the closure of the bang-bang schedules' final states (a blended step is the limit of chattering inside it):
optimising over continuous switching times bounds **every** env policy, blended commands included, whereas the best
per-step sign choice would not bound a policy that switches inside no step but blends.

**The bound is not certified global** (the multistart is a search, not a proof). So that it is at least what the
policy reached, the policy's own commands are replayed step by step with the env's own step
(:meth:`VariableStiffnessJoint.propagate_disturbed` with the same operands, bit for bit the env's trajectory) and the
bound is the best of that replay and every polished schedule: ``clairvoyant_objective >= achieved`` holds by
construction. A score against it can still overstate the policy if the search missed the global optimum.

**Tolerance** (relative to the objective, stated in every result as ``tolerance``): for two linear springs each
piece of a schedule (a constant command over a constant torque) is advanced in closed form -- the search composes
whole env steps as precomputed affine maps -- so the objective is exact up to rounding (measured: 2.4e-15 relative
against the env's own replay of the same schedule, 20 episodes of ``VSAEnergyPumpingLinearT2-v0``);
:data:`CLOSED_FORM_TOLERANCE` = 1e-9 bounds it with room for the optimiser's convergence (``ftol`` 1e-15). Any other
spring pair (the cubic presets) is searched with a vectorised RK4 model (:data:`SEARCH_SUBSTEPS` steps per piece,
measured 1e-9 relative to DOP853 on ``VSAEnergyPumpingCubicT2-v0``), but every objective it reports is the found
schedule integrated piece by piece with the plant's DOP853 at its ``rtol`` (the env's own integrator and
``integrator_rtol``); its tolerance is ``rtol`` times the number of env steps (the per-piece errors summed, an
estimate, not a guarantee; measured 2e-16 between ``rtol`` 1e-10 and 1e-13 on that preset). An integrated episode
still costs tens of seconds (about 5 s a polish): its search screens :data:`INTEGRATED_RANDOM_STARTS` schedules per
count and sign and polishes only the best :data:`INTEGRATED_POLISHED` of them with the guesses.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt
from scipy import optimize

from envs.models.vsa import VariableStiffnessJoint
from envs.models.vsa_steps import harmonic_step
from optimal.vsa import solve_indirect
from optimal.vsa.direct import _clean, _one_blas_thread
from optimal.vsa.problem import PumpingProblem, validate_objective

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "CLOSED_FORM_TOLERANCE",
    "ClairvoyantBound",
    "ClairvoyantProblem",
    "polish_with_policy",
    "replay",
    "solve_clairvoyant",
]

CLOSED_FORM_TOLERANCE = 1e-9
"""Relative tolerance of the bound for two linear springs (closed-form pieces; see the module docstring)."""
RANDOM_STARTS = 300
"""Random schedules screened per switching count and first sign (closed-form pieces)."""
INTEGRATED_RANDOM_STARTS = 100
"""The same where the pieces are integrated (screened with the search's RK4 model, :func:`final_states`)."""
INTEGRATED_POLISHED = 4
"""Screened schedules polished per growth of the switching count where the pieces are integrated (the best of all)."""
POLISH = 2
"""Screened schedules polished per switching count and first sign."""
SWITCH_CAP = 48
"""Most switchings the growing search allows."""
SEARCH_SUBSTEPS = 4
"""RK4 steps per piece (at most one env step) of the search's model of an integrated pair (:func:`final_states`)."""


@dataclass(frozen=True)
class ClairvoyantProblem:
    """One disturbed episode as the bound sees it: the plant, the start, the step and the torque of every step."""

    plant: VariableStiffnessJoint
    """The joint the env steps (the episode's, or the perturbed one of a model mismatch)."""
    initial_state: tuple[float, float]
    r""":math:`(\phi, \dot\phi)` at the episode's start."""
    dt: float
    """The env's step in s."""
    noise: tuple[float, ...]
    """The torque on the link in N m held over each env step of the episode (zeros: none); one per step."""
    objective: str = "deflection"
    """``'deflection'`` or ``'link_velocity'``."""

    def __post_init__(self) -> None:
        """Validate the step, the noise and the objective."""
        validate_objective(self.objective)
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"dt must be a finite step > 0 s, got {self.dt!r}")
        if not self.noise or not all(np.isfinite(self.noise)):
            raise ValueError("noise must hold one finite torque (N m) per env step, at least one")

    @property
    def steps(self) -> int:
        """Env steps of the episode."""
        return len(self.noise)

    @property
    def final_time(self) -> float:
        """The final time :math:`T = N dt` in s."""
        return self.steps * self.dt

    @property
    def exact(self) -> bool:
        """Whether each piece has a closed form (two linear springs)."""
        return self.plant.exact_kind == "linear"

    @property
    def tolerance(self) -> float:
        """The relative tolerance of the bound (module docstring)."""
        return CLOSED_FORM_TOLERANCE if self.exact else max(CLOSED_FORM_TOLERANCE, self.plant.rtol * self.steps)

    @cached_property
    def _tables(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per sign (index 0: ``u = -1``, 1: ``u = +1``): ``omega^2``, the shifts, the prefix maps and their inverses.

        The full step ``k`` under ``u`` is the affine map ``x -> R_u(dt) (x + s_uk) - s_uk``, with the equilibrium
        shift ``s_uk = (tau_k / k_u, 0)``; ``prefix[i, k]`` is the composition of steps ``0 .. k-1`` (3x3,
        homogeneous), so a run of full steps ``a .. b-1`` is ``prefix[b] @ inverse[a]``.
        """
        plant, count = self.plant, self.steps
        constants = np.array([plant.blended_constant(-1.0), plant.blended_constant(1.0)])
        omega2 = constants / plant.inertia
        shifts = np.asarray(self.noise)[None, :] / constants[:, None]  # (2, N)
        prefix = np.empty((2, count + 1, 3, 3))
        prefix[:, 0] = np.eye(3)
        for i in range(2):
            omega = np.sqrt(omega2[i])
            c, s = np.cos(omega * self.dt), np.sin(omega * self.dt)
            rotation = np.array([[c, s / omega], [-omega * s, c]])
            for k in range(count):
                step = np.eye(3)
                step[:2, :2] = rotation
                step[:2, 2] = rotation @ np.array([shifts[i, k], 0.0]) - np.array([shifts[i, k], 0.0])
                prefix[i, k + 1] = step @ prefix[i, k]
        return omega2, shifts, prefix, np.linalg.inv(prefix)


def _piece(problem: ClairvoyantProblem, state: FloatArray, sign: FloatArray, step: FloatArray, duration: FloatArray):  # type: ignore[no-untyped-def]
    """Advance ``state`` (B, 2) in env step ``step`` under ``sign`` for ``duration`` (closed form)."""
    omega2, shifts, _, _ = problem._tables
    index = (sign > 0).astype(int)
    shift = shifts[index, step]
    phi, rate = harmonic_step(state[:, 0] + shift, state[:, 1], omega2[index], duration)
    return np.stack([phi - shift, rate], axis=1)


def _segment_exact(problem: ClairvoyantProblem, state: FloatArray, sign: FloatArray, start: FloatArray, end: FloatArray):  # type: ignore[no-untyped-def]
    """Advance ``state`` from ``start`` to ``end`` under a constant ``sign``: partial step, full steps, partial step."""
    dt, last = problem.dt, problem.steps - 1
    _, _, prefix, inverse = problem._tables
    first_step = np.minimum(np.floor(start / dt).astype(int), last)
    last_step = np.minimum(np.floor(end / dt).astype(int), last)
    same = first_step == last_step
    head_end = np.where(same, end, (first_step + 1) * dt)
    state = _piece(problem, state, sign, first_step, np.maximum(head_end - start, 0.0))
    index = (sign > 0).astype(int)
    run_from, run_to = np.where(same, 0, first_step + 1), np.where(same, 0, last_step)
    run = prefix[index, run_to] @ inverse[index, run_from]  # identity where a == b, or where the run is empty
    state = np.einsum("bij,bj->bi", run[:, :2, :2], state) + run[:, :2, 2]
    tail = np.where(same, 0.0, np.maximum(end - last_step * dt, 0.0))
    return _piece(problem, state, sign, np.where(same, first_step, last_step), tail)


def _segment_integrated(problem: ClairvoyantProblem, state: FloatArray, sign: float, start: float, end: float) -> FloatArray:
    """Advance one state from ``start`` to ``end`` under ``sign``, each env step's piece by the plant's integrator."""
    dt, last = problem.dt, problem.steps - 1
    phi, rate = float(state[0]), float(state[1])
    k = min(int(np.floor(start / dt)), last)
    time = start
    while time < end:
        piece_end = min(end, (k + 1) * dt) if k < last else end
        if piece_end > time:
            phi, rate = problem.plant.propagate_disturbed(phi, rate, sign, piece_end - time, problem.noise[k])
        time, k = piece_end, k + 1
    return np.array([phi, rate])


def final_states(
    problem: ClairvoyantProblem, first_controls: npt.ArrayLike, switching_times: npt.ArrayLike, *, accurate: bool = True
) -> FloatArray:
    """States at the final time of a batch of bang-bang schedules under the episode's torques, ``(batch, 2)``.

    ``switching_times`` ``(batch, N)`` (clipped to ``[0, T]`` and sorted here), ``first_controls`` ``(batch,)`` of ±1.
    Two linear springs: closed-form pieces either way. Other pairs: ``accurate`` integrates each piece with the
    plant's DOP853 at its ``rtol`` (the env's integrator, one schedule at a time); ``accurate=False`` with
    :data:`SEARCH_SUBSTEPS` RK4 steps per piece, all schedules at once (the search's fast, approximate model).
    """
    final_time = problem.final_time
    times = np.sort(np.clip(np.atleast_2d(np.asarray(switching_times, dtype=np.float64)), 0.0, final_time), axis=1)
    batch, count = times.shape
    signs = np.broadcast_to(np.asarray(first_controls, dtype=np.float64), (batch,)).copy()
    state = np.broadcast_to(np.asarray(problem.initial_state, dtype=np.float64), (batch, 2)).copy()
    if not problem.exact and not accurate:
        return _stepped_rk4(problem, state, signs, times)
    edges = np.concatenate([np.zeros((batch, 1)), times, np.full((batch, 1), final_time)], axis=1)
    for segment in range(count + 1):
        if problem.exact:
            state = _segment_exact(problem, state, signs, edges[:, segment], edges[:, segment + 1])
        else:
            for i in range(batch):
                state[i] = _segment_integrated(problem, state[i], signs[i], edges[i, segment], edges[i, segment + 1])
        signs = -signs
    return state


def _stepped_rk4(problem: ClairvoyantProblem, state: FloatArray, first: FloatArray, times: FloatArray) -> FloatArray:
    """:func:`final_states` of the search for integrated pairs: env step by env step, each cut at the switchings inside.

    The angle and the rate are kept apart and each piece's spring weights are worked out once, which spares the
    per-stage stacking and look-ups (a polish of a cubic family episode: 8.6-11.6 s of CPU against 16-17 s, three
    runs each beside the campaign, 2026-12-24) and gives the same bits as stepping the stacked state with
    :meth:`VariableStiffnessJoint.torque`: the same operations on the same numbers, element by element
    (``tests/test_clairvoyant_vsa.py`` checks it against that plain form).
    """
    plant, dt, last = problem.plant, problem.dt, problem.steps - 1
    stiff, soft, inertia = plant.stiff.torque, plant.soft.torque, plant.inertia
    phi, rate = state[:, 0].copy(), state[:, 1].copy()
    for k, torque in enumerate(problem.noise):
        start, end = k * dt, (problem.final_time if k == last else (k + 1) * dt)
        inside = (times > start) & (times < end)
        cuts = np.sort(np.where(inside, times, end), axis=1)[:, : int(inside.sum(axis=1).max(initial=0))]
        edges = np.concatenate([np.full((len(phi), 1), start), cuts, np.full((len(phi), 1), end)], axis=1)
        switched = (times <= start).sum(axis=1)
        for piece in range(edges.shape[1] - 1):
            u = first * np.where((switched + piece) % 2 == 0, 1.0, -1.0)
            weight_stiff, weight_soft = 0.5 * (1.0 + u), 0.5 * (1.0 - u)  # VariableStiffnessJoint.torque's weights
            h = (edges[:, piece + 1] - edges[:, piece]) / SEARCH_SUBSTEPS
            half, sixth = 0.5 * h, h / 6.0

            def acceleration(
                angle: FloatArray, ws: FloatArray = weight_stiff, wf: FloatArray = weight_soft, torque: float = torque
            ) -> FloatArray:
                return -(ws * stiff(angle) + wf * soft(angle) + torque) / inertia

            for _ in range(SEARCH_SUBSTEPS):
                a1 = acceleration(phi)
                p2, r2 = phi + half * rate, rate + half * a1
                a2 = acceleration(p2)
                p3, r3 = phi + half * r2, rate + half * a2
                a3 = acceleration(p3)
                p4, r4 = phi + h * r3, rate + h * a3
                a4 = acceleration(p4)
                phi, rate = phi + sixth * (rate + 2.0 * r2 + 2.0 * r3 + r4), rate + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.stack([phi, rate], axis=1)


def _value(problem: ClairvoyantProblem, states: FloatArray) -> FloatArray:
    return np.abs(states[:, 0]) if problem.objective == "deflection" else np.abs(states[:, 1])


def replay(problem: ClairvoyantProblem, commands: Sequence[float]) -> float:
    """The objective of the env's own commands, one per env step, stepped as the env steps them (bit for bit)."""
    if len(commands) != problem.steps:
        raise ValueError(f"commands must hold one command per env step ({problem.steps}), got {len(commands)}")
    phi, rate = (float(v) for v in problem.initial_state)
    plant, noisy = problem.plant, any(problem.noise)
    for u, torque in zip(commands, problem.noise, strict=True):
        if noisy:  # the env's branches (VSAEnergyPumpingEnv.step): noise drawn, exact kinds, integrated otherwise
            phi, rate = plant.propagate_disturbed(phi, rate, float(u), problem.dt, float(torque))
        elif plant.exact_kind is not None:
            phi, rate = plant.propagate_components(phi, rate, float(u), problem.dt)
        else:
            phi, rate = (float(v) for v in plant.propagate((phi, rate), float(u), problem.dt))
    return abs(phi) if problem.objective == "deflection" else abs(rate)


@dataclass(frozen=True)
class ClairvoyantBound:
    """The best schedule found for a disturbed episode, and the objective it reaches."""

    objective_value: float
    """The bound: the best objective found (>= the replayed policy's when a policy was polished in)."""
    tolerance: float
    """Its relative tolerance (module docstring)."""
    first_control: float
    """The best bang-bang schedule's first sign (``nan`` when the policy's replay is the best)."""
    switching_times: tuple[float, ...]
    """Its switching times in s."""
    method: str
    """``'indirect'`` (no noise: the plant's certified optimum), ``'direct'`` or ``'policy replay'``."""
    polished_starts: int
    """Schedules polished by L-BFGS-B."""


@dataclass(frozen=True)
class _Local:
    value: float
    first: float
    times: FloatArray


def _polish(problem: ClairvoyantProblem, first: float, start: FloatArray) -> _Local:
    """L-BFGS-B over the switching times from ``start`` (central differences, one batch per gradient)."""
    n, final_time = start.size, problem.final_time
    if n == 0:
        return _Local(
            float(_value(problem, final_states(problem, [first], np.zeros((1, 0)), accurate=False))[0]), first, start
        )
    step = 1e-6 * final_time

    def objective(times: FloatArray) -> tuple[float, FloatArray]:
        batch = np.repeat(times[None, :], 2 * n + 1, axis=0)
        offsets = np.arange(n)
        upper = np.minimum(batch[1 + offsets, offsets] + step, final_time)
        lower = np.maximum(batch[1 + n + offsets, offsets] - step, 0.0)
        batch[1 + offsets, offsets], batch[1 + n + offsets, offsets] = upper, lower
        values = _value(problem, final_states(problem, np.full(2 * n + 1, first), batch, accurate=False))
        return -float(values[0]), -(values[1 : 1 + n] - values[1 + n :]) / (upper - lower)

    result = optimize.minimize(
        objective,
        np.sort(np.clip(start, 0.0, final_time)),
        jac=True,
        method="L-BFGS-B",
        bounds=[(0.0, final_time)] * n,
        options={"maxiter": 600, "ftol": 1e-15, "gtol": 1e-10, "maxcor": 30},
    )
    times = np.sort(result.x)
    return _Local(float(_value(problem, final_states(problem, [first], times[None, :], accurate=False))[0]), first, times)


def _screen(
    problem: ClairvoyantProblem, rng: np.random.Generator, counts: range, samples: int
) -> list[tuple[float, FloatArray]]:
    """The best :data:`POLISH` random schedules of each switching count and first sign, as ``(first, times)``.

    For an integrated pair only the best :data:`INTEGRATED_POLISHED` of them all (its polish costs ~5 s).
    """
    out = []
    for n in counts:
        for first in (-1.0, 1.0):
            times = np.sort(rng.uniform(0.0, problem.final_time, size=(samples if n else 1, n)), axis=1)
            values = _value(problem, final_states(problem, np.full(times.shape[0], first), times, accurate=False))
            out += [(float(values[i]), first, times[i]) for i in np.argsort(values)[::-1][:POLISH]]
    out.sort(key=lambda row: -row[0])
    return [(first, times) for _, first, times in (out if problem.exact else out[:INTEGRATED_POLISHED])]


def solve_clairvoyant(
    problem: ClairvoyantProblem,
    guesses: Sequence[tuple[float, Sequence[float]]] = (),
    *,
    random_starts: int | None = None,
    seed: int = 0,
    method: str = "auto",
) -> ClairvoyantBound:
    """The bound of one disturbed episode by the direct method with the known torques (module docstring).

    ``guesses``: ``(first sign, switching times)`` polished besides the random starts (the nominal optimum's
    schedule, the plant's). Without noise (all torques 0) the plant's certified indirect optimum instead. The count
    of switchings starts at four more than the longest guess and grows by four until three are left unused (at most
    :data:`SWITCH_CAP`). The policy's own schedule is added by :func:`polish_with_policy`, on top of this (cacheable) result.
    ``method``: ``'auto'`` (as above) or ``'direct'`` (the search even without noise, to check it against the optimum).
    """
    if method not in ("auto", "direct"):
        raise ValueError(f"method must be 'auto' or 'direct', got {method!r}")
    if method == "auto" and not any(problem.noise):
        solution = solve_indirect(
            PumpingProblem(problem.plant, problem.final_time, problem.initial_state, problem.objective)  # type: ignore[arg-type]
        )
        if not solution.success:
            raise RuntimeError(f"no optimum of the plant for this episode: {solution.message}")
        signs = solution.control_signs
        return ClairvoyantBound(
            solution.objective_value, problem.tolerance, float(signs[0]), tuple(solution.switching_times), "indirect", 0
        )
    samples = random_starts if random_starts is not None else (RANDOM_STARTS if problem.exact else INTEGRATED_RANDOM_STARTS)
    rng = np.random.default_rng(seed)
    starts = [(float(first), np.asarray(times, dtype=np.float64)) for first, times in guesses]
    low, high = 0, min(SWITCH_CAP, 4 + max((t.size for _, t in starts), default=0))
    best: _Local | None = None
    polished = 0
    with _one_blas_thread():
        while True:
            candidates = _screen(problem, rng, range(low, high + 1), samples) + starts
            if best is not None:  # the best so far with a pair of switchings inserted: the seed of another half-swing
                candidates += [(best.first, np.sort(np.concatenate([best.times, rng.uniform(0.0, problem.final_time, 2)])))]
            starts = []
            for first, times in candidates:
                local = _polish(problem, first, times)
                polished += 1
                if best is None or local.value > best.value:
                    best = local
            assert best is not None
            first, times = _clean(best.first, best.times, problem.final_time, 1e-9 * problem.final_time)
            if times.size <= high - 3 or high >= SWITCH_CAP:
                break
            low, high = high + 1, min(SWITCH_CAP, high + 4)
    value = float(_value(problem, final_states(problem, [first], times[None, :]))[0])  # the env's integrator
    return ClairvoyantBound(value, problem.tolerance, first, tuple(times.tolist()), "direct", polished)


def policy_schedule(commands: Sequence[float], dt: float) -> tuple[float, FloatArray]:
    """The bang-bang schedule closest to per-step commands: each step's sign (``u >= 0``: stiff), its switching times."""
    signs = np.where(np.asarray(commands, dtype=np.float64) >= 0.0, 1.0, -1.0)
    changes = np.flatnonzero(signs[1:] != signs[:-1]) + 1
    return float(signs[0]), changes * dt


def polish_with_policy(problem: ClairvoyantProblem, bound: ClairvoyantBound, commands: Sequence[float]) -> ClairvoyantBound:
    """``bound`` raised, if they beat it, to the policy's replayed commands and to the schedule polished from them.

    ``commands``: the env's command of every env step (each decision's held for its decision period). The replay
    steps them as the env did, so the result is at least the policy's achieved objective (bit for bit the env's).
    """
    achieved = replay(problem, commands)
    first, times = policy_schedule(commands, problem.dt)
    best = bound
    if any(problem.noise) and times.size <= SWITCH_CAP:
        with _one_blas_thread():
            local = _polish(problem, first, times)
        first, cleaned = _clean(local.first, local.times, problem.final_time, 1e-9 * problem.final_time)
        value = float(_value(problem, final_states(problem, [first], cleaned[None, :]))[0])  # the env's integrator
        if value > best.objective_value:
            best = ClairvoyantBound(
                value, bound.tolerance, first, tuple(cleaned.tolist()), "direct", bound.polished_starts + 1
            )
    if achieved > best.objective_value:
        best = ClairvoyantBound(achieved, bound.tolerance, float("nan"), (), "policy replay", best.polished_starts)
    return best
