r"""A direct method for the VSA problem of seed 001: switching times, many random starts, the shared model.

Independent of the indirect method of :mod:`optimal.vsa` (it uses neither the costate nor
eq. (18) nor :mod:`optimal.vsa.costate`): the control is parameterised as bang-bang with a first
sign :math:`u_0 \in \{-1, +1\}` and :math:`N` switching times :math:`0 \le t_1 \le \dots \le t_N \le T`,
the final state is computed with ``VariableStiffnessJoint.propagate`` (exact for the linear and
cubic pairs, DOP853 otherwise), and :math:`|\phi(T)|` (or :math:`|\dot\phi(T)|`) is maximised by
L-BFGS-B over the times, with central-difference gradients evaluated as one batch.

Why it is global enough to trust (the problem is not convex: every extra half-swing adds local
optima):

* the parameterisation with :math:`N` times contains every schedule with fewer switchings of the
  same parity (two equal times cancel, a time at 0 flips :math:`u_0`, a time at :math:`T` drops
  out), so one :math:`N` large enough covers all schedules up to :math:`N` switchings. The bang-bang
  restriction itself is exact: the dynamics are affine in ``u`` and ``x_1 lambda_2`` vanishes only
  at isolated instants, so no singular arc exists (Sect. 3.1 of seed 001);
* for every :math:`N = 0, \dots, N_{max}` and both first signs, ``random_starts`` schedules
  (uniform order statistics on :math:`[0, T]`) are screened in one vectorised evaluation, and the
  best ``polish`` of each switching count are polished;
* :func:`direct_curve` sweeps a grid of final times and also starts each final time from the
  optima of the previous ones (stretched to the new horizon, with a switching pair inserted at
  random places): a continuation that follows every branch it has found.

The default :math:`N_{max}` allows two switchings per half-swing of the stiff spring at the
largest energy a schedule reaches in the screening, plus four, which is what the extremals need
(at most two per half-swing: at the zero of :math:`\lambda_2` and at the zero crossing).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import optimize

from envs.models.vsa import DEFAULT_INITIAL_STATE, VariableStiffnessJoint
from optimal.vsa.problem import PumpingProblem
from optimal.vsa.result import DirectDiagnostics, PumpingSolution

FloatArray = npt.NDArray[np.float64]

__all__ = ["DirectCurve", "direct_curve", "final_states", "solve_direct"]


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Run OpenBLAS single-threaded inside the block (restored after), best effort.

    Polishing is a long sequence of tiny BLAS calls inside L-BFGS-B; on a loaded machine their
    threads wait for each other (measured: 7x slower on 2 shared cores). This is what
    ``threadpoolctl.threadpool_limits(1)`` does, without the dependency; where the libraries cannot
    be found (not Linux, another BLAS) it does nothing.
    """
    restore = []
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.rsplit("/", 1)[-1].lower()}
    except OSError:
        paths = set()
    for path in sorted(paths):
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("", "64_"):
                getter = getattr(library, f"{prefix}_get_num_threads{suffix}", None)
                setter = getattr(library, f"{prefix}_set_num_threads{suffix}", None)
                if getter is not None and setter is not None:
                    restore.append((setter, int(getter())))
                    setter(1)
                    break
    try:
        yield
    finally:
        for setter, threads in restore:
            setter(threads)


def final_states(
    joint: VariableStiffnessJoint,
    initial_state: Sequence[float],
    first_controls: npt.ArrayLike,
    switching_times: npt.ArrayLike,
    final_time: float,
) -> FloatArray:
    """States at ``final_time`` of a batch of bang-bang schedules, by ``joint.propagate``.

    ``switching_times`` has shape ``(batch, N)`` (sorted here); ``first_controls`` shape
    ``(batch,)``, entries ±1. Returns shape ``(batch, 2)``.
    """
    times = np.sort(np.clip(np.atleast_2d(np.asarray(switching_times, dtype=np.float64)), 0.0, final_time), axis=1)
    batch, count = times.shape
    controls = np.broadcast_to(np.asarray(first_controls, dtype=np.float64), (batch,)).copy()
    edges = np.concatenate([np.zeros((batch, 1)), times, np.full((batch, 1), final_time)], axis=1)
    durations = np.diff(edges, axis=1)
    state = np.broadcast_to(np.asarray(initial_state, dtype=np.float64), (batch, 2)).copy()
    exact = joint.exact_kind is not None
    for segment in range(count + 1):
        if exact:
            phi, rate = joint.propagate_components(state[:, 0], state[:, 1], controls, durations[:, segment])
            state = np.stack([phi, rate], axis=1)
        else:
            for i in range(batch):
                state[i] = joint.propagate(state[i], controls[i], float(durations[i, segment]))
        controls = -controls
    return state


def _value(states: FloatArray, objective: str) -> FloatArray:
    return np.abs(states[:, 0]) if objective == "deflection" else np.abs(states[:, 1])


def _clean(first: float, times: FloatArray, final_time: float, tolerance: float) -> tuple[float, FloatArray]:
    """Drop switchings that cancel (equal times), flip the first sign for a time at 0, drop times at ``T``."""
    times = list(np.sort(times))
    changed = True
    while changed:
        changed = False
        if times and times[0] <= tolerance:
            times.pop(0)
            first = -first
            changed = True
        if times and times[-1] >= final_time - tolerance:
            times.pop()
            changed = True
        for i in range(len(times) - 1):
            if times[i + 1] - times[i] <= tolerance:
                del times[i : i + 2]
                changed = True
                break
    return first, np.array(times)


class _Objective:
    """Negative objective and its central-difference gradient, one batch per call."""

    def __init__(self, problem: PumpingProblem, first: float, count: int) -> None:
        self.problem = problem
        self.first = first
        self.count = count
        self.step = 1e-6 * problem.final_time
        self.evaluations = 0

    def values(self, times: FloatArray) -> FloatArray:
        p = self.problem
        states = final_states(p.joint, p.initial_state, np.full(times.shape[0], self.first), times, p.final_time)
        self.evaluations += times.shape[0]
        return _value(states, p.objective)

    def __call__(self, times: FloatArray) -> tuple[float, FloatArray]:
        n = self.count
        if n == 0:
            return -float(self.values(np.zeros((1, 0)))[0]), np.zeros(0)
        batch = np.repeat(times[None, :], 2 * n + 1, axis=0)
        offsets = np.arange(n)
        batch[1 + offsets, offsets] += self.step
        batch[1 + n + offsets, offsets] -= self.step
        # a time pushed past a bound is evaluated at the bound (the one-sided difference below)
        upper = np.minimum(batch[1 + offsets, offsets], self.problem.final_time)
        lower = np.maximum(batch[1 + n + offsets, offsets], 0.0)
        batch[1 + offsets, offsets] = upper
        batch[1 + n + offsets, offsets] = lower
        values = self.values(batch)
        gradient = (values[1 : 1 + n] - values[1 + n :]) / (upper - lower)
        return -float(values[0]), -gradient


@dataclass(frozen=True)
class _Local:
    value: float
    first: float
    times: FloatArray
    evaluations: int
    iterations: int = 0


def _polish(problem: PumpingProblem, first: float, start: FloatArray) -> _Local:
    objective = _Objective(problem, first, start.size)
    if start.size == 0:
        return _Local(-objective(start)[0], first, start, objective.evaluations, 0)
    result = optimize.minimize(
        objective,
        np.sort(start),
        jac=True,
        method="L-BFGS-B",
        bounds=[(0.0, problem.final_time)] * start.size,
        options={"maxiter": 600, "ftol": 1e-15, "gtol": 1e-10, "maxcor": 30},
    )
    times = np.sort(result.x)
    value = float(objective.values(times[None, :])[0])
    return _Local(value, first, times, objective.evaluations, int(result.nit))


def solve_direct(
    problem: PumpingProblem,
    *,
    max_switches: int | None = None,
    random_starts: int = 300,
    polish: int = 2,
    seed: int = 0,
    initial_guesses: Sequence[tuple[float, Sequence[float]]] = (),
    switch_cap: int = 48,
) -> PumpingSolution:
    """Maximise the objective over bang-bang schedules by multi-start L-BFGS-B (see the module docstring).

    For every switching count up to ``max_switches`` and both first signs, ``random_starts``
    random schedules are screened and the best ``polish`` polished; ``initial_guesses`` (pairs
    ``(first sign, times)``) are polished too. With ``max_switches=None`` the count grows in
    steps of four until the best polished schedule leaves at least three of the allowed
    switchings unused (up to ``switch_cap``); the previous best, with a pair of switchings
    inserted at random instants, seeds each new step. Returns a :class:`PumpingSolution` with
    ``method='direct'``.
    """
    if not isinstance(problem, PumpingProblem):
        raise ValueError(f"problem must be a PumpingProblem, got {problem!r}")
    if random_starts < 1 or polish < 1:
        raise ValueError("random_starts and polish must be >= 1")
    if max_switches is not None and max_switches < 0:
        raise ValueError(f"max_switches must be >= 0, got {max_switches!r}")
    rng = np.random.default_rng(seed)
    final_time = problem.final_time
    guesses = [
        (float(first), np.clip(np.asarray(times, dtype=np.float64), 0.0, final_time)) for first, times in initial_guesses
    ]
    with _one_blas_thread():
        best, evaluations, polished, high, iterations, saturated = _search(
            problem, rng, guesses, random_starts, polish, max_switches, switch_cap
        )
    solution = _as_solution(problem, best, evaluations, polished, high, iterations)
    if saturated:
        message = (
            f"FAILED: the best schedule uses {len(solution.switching_times)} of the {high} switchings allowed "
            f"(switch_cap = {switch_cap}): the optimum needs more, so this is not it; " + solution.message
        )
        solution = dataclasses.replace(solution, success=False, message=message)
    return solution


def _search(problem, rng, guesses, random_starts, polish, max_switches, switch_cap):  # type: ignore[no-untyped-def]
    """The growing multi-start search of :func:`solve_direct`."""
    final_time = problem.final_time
    evaluations, polished, iterations = 0, 0, 0
    best: _Local | None = None
    low, high = 0, (max_switches if max_switches is not None else 4)
    while True:
        screened, count = _screen(problem, rng, range(low, high + 1), random_starts, keep=polish)
        evaluations += count
        starts = [(first, times) for _, first, times in screened] + guesses
        if best is not None:
            for _ in range(3):
                moment = rng.uniform(0.0, final_time, size=2)
                starts.append((best.first, np.sort(np.concatenate([best.times, moment]))))
        guesses = []
        for first, times in starts:
            local = _polish(problem, first, times)
            evaluations += local.evaluations
            iterations += local.iterations
            polished += 1
            if best is None or local.value > best.value:
                best = local
        assert best is not None
        used = _clean(best.first, best.times, final_time, 1e-9 * final_time)[1].size
        if max_switches is not None or used <= high - 3 or high >= switch_cap:
            break
        low, high = high + 1, high + 4
    # with the count left to grow, an optimum that uses (nearly) every allowed switching may need more
    saturated = max_switches is None and used > high - 3
    return best, evaluations, polished, high, iterations, saturated


def _screen(problem: PumpingProblem, rng: np.random.Generator, counts, samples: int, keep: int = 1):  # type: ignore[no-untyped-def]
    """Random schedules for each switching count and first sign; the best ``keep`` of each (value, first, times)."""
    out = []
    evaluations = 0
    for n in counts:
        for first in (-1.0, 1.0):
            times = np.sort(rng.uniform(0.0, problem.final_time, size=(samples if n else 1, n)), axis=1)
            states = final_states(
                problem.joint, problem.initial_state, np.full(times.shape[0], first), times, problem.final_time
            )
            evaluations += times.shape[0]
            values = _value(states, problem.objective)
            for index in np.argsort(values)[::-1][:keep]:
                out.append((float(values[index]), first, times[index]))
    return out, evaluations


def _as_solution(  # type: ignore[no-untyped-def]
    problem: PumpingProblem, best: _Local, evaluations: int, starts: int, max_switches: int, iterations: int
) -> PumpingSolution:
    joint, final_time = problem.joint, problem.final_time
    first, times = _clean(best.first, best.times, final_time, 1e-9 * final_time)
    state = final_states(joint, problem.initial_state, np.array([first]), times[None, :], final_time)[0]
    signs = tuple(int(first * (-1) ** k) for k in range(times.size + 1))
    value = float(_value(state[None, :], problem.objective)[0])
    residual = abs(value - best.value) / max(best.value, 1e-300)
    return PumpingSolution.from_final_state(
        joint=joint,
        final_state=state,
        control_signs=signs,
        success=bool(np.isfinite(value) and residual < 1e-9),
        message=(
            f"best of {starts} polished starts (up to {max_switches} switchings, {evaluations} simulated schedules); "
            f"cleaned schedule changes the objective by {residual:.1e}"
        ),
        nit=iterations,
        method="direct",
        objective=problem.objective,
        final_time=final_time,
        initial_state=problem.initial_state,
        switching_times=tuple(float(t) for t in times),
        diagnostics=DirectDiagnostics(
            polished_starts=starts, max_switches=max_switches, simulated_schedules=evaluations, cleaning_change=residual
        ),
    )


@dataclass(frozen=True)
class DirectCurve:
    """The direct optimum over a grid of final times (with continuation)."""

    final_times: FloatArray
    """s."""
    objective_values: FloatArray
    """Best objective found at each final time."""
    solutions: tuple[PumpingSolution, ...]
    """The direct solution at each final time."""

    @property
    def success(self) -> npt.NDArray[np.bool_]:
        """Per final time."""
        return np.array([s.success for s in self.solutions], dtype=bool)

    @property
    def message(self) -> str:
        """How many final times were solved."""
        return f"{int(self.success.sum())} of {len(self.solutions)} final times solved by the direct method"

    @property
    def nit(self) -> int:
        """L-BFGS-B iterations over all final times."""
        return sum(s.nit for s in self.solutions)

    @property
    def fun(self) -> FloatArray:
        """The objective at each final time."""
        return self.objective_values


def direct_curve(
    joint: VariableStiffnessJoint,
    final_times: npt.ArrayLike,
    initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
    objective: str = "deflection",
    *,
    random_starts: int = 300,
    polish: int = 2,
    carried: int = 3,
    seed: int = 0,
) -> DirectCurve:
    """:func:`solve_direct` at increasing final times, each also started from the optima at the ``carried`` previous ones.

    A schedule found at :math:`T'` is stretched by :math:`T/T'`, and used again with a close pair
    of switchings inserted at a random instant (the seed of the next half-swing's pair).
    """
    final_times = np.sort(np.asarray(final_times, dtype=np.float64).reshape(-1))
    rng = np.random.default_rng(seed)
    previous: list[tuple[float, FloatArray, float]] = []
    solutions = []
    for index, final_time in enumerate(final_times):
        problem = PumpingProblem(joint, float(final_time), tuple(initial_state), objective)  # type: ignore[arg-type]
        guesses: list[tuple[float, FloatArray]] = []
        for first, times, earlier in previous:
            stretched = times * (final_time / earlier)
            moment = rng.uniform(0.0, final_time)
            pair = [moment, min(moment + 1e-3 * final_time, final_time)]
            guesses += [(first, stretched), (first, np.sort(np.concatenate([stretched, pair])))]
        solution = solve_direct(
            problem, random_starts=random_starts, polish=polish, seed=seed + index, initial_guesses=guesses
        )
        solutions.append(solution)
        schedule = (float(solution.control_signs[0]), np.asarray(solution.switching_times), float(final_time))
        previous = [*previous, schedule][-carried:]
    return DirectCurve(final_times, np.array([s.objective_value for s in solutions]), tuple(solutions))
