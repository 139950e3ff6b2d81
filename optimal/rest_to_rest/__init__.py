r"""Time-optimal rest-to-rest motion of the visco-elastic joint (seed 000): one problem, its methods, their answers.

:func:`solve_rest_to_rest` solves a :class:`RestToRestProblem` by a method named in :data:`METHODS` and returns
one :class:`RestToRestSolution` whatever the method, the method's own fields in its ``diagnostics``:

- ``"certified"`` (default): the continuous-time optimum with its Pontryagin certificate
  (:func:`optimal.rest_to_rest.solver.solve_certified`, the method in :mod:`optimal.rest_to_rest.solver`),
  its :class:`CertifiedDiagnostics`;
- ``"discrete"``: the least number of the environment's steps to its goal box, by LP feasibility
  (:func:`optimal.rest_to_rest.discrete.solve_discrete_rest_to_rest`), its :class:`DiscreteDiagnostics`;
  the problem needs its ``grid`` (``task.discretisation()``);
- ``"held"``: the same with each control held for ``hold`` steps (:func:`solve_held_rest_to_rest`).

:func:`three_switching_extremals` is the paper's construction alone (every three-switching extremal,
each with its certificate) and :class:`RestToRestFeedback` the optimal feedback of the environment.

The package: :mod:`~optimal.rest_to_rest.problem` (the problem), :mod:`~optimal.rest_to_rest.limits`
(the tolerances and what double precision can solve), :mod:`~optimal.rest_to_rest.structures`,
:mod:`~optimal.rest_to_rest.newton`, :mod:`~optimal.rest_to_rest.certificate`,
:mod:`~optimal.rest_to_rest.fallbacks` (the parts of the certified solver),
:mod:`~optimal.rest_to_rest.solver` (its driver), :mod:`~optimal.rest_to_rest.result` (the answer of every method),
:mod:`~optimal.rest_to_rest.discrete` (the env's LP optimum) and :mod:`~optimal.rest_to_rest.feedback`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from optimal.rest_to_rest.discrete import solve_discrete_rest_to_rest, solve_held_rest_to_rest
from optimal.rest_to_rest.feedback import FeedbackDecision, RestToRestFeedback, earliest_arrivals
from optimal.rest_to_rest.limits import MAX_DECAY, MAX_PHASE, RESIDUAL_TOLERANCE, ZERO_TOLERANCE, check_solvable
from optimal.rest_to_rest.problem import RestToRestProblem
from optimal.rest_to_rest.result import CertifiedDiagnostics, DiscreteDiagnostics, RestToRestSolution
from optimal.rest_to_rest.solver import solve_certified, three_switching_extremals

__all__ = [
    "MAX_DECAY",
    "MAX_PHASE",
    "METHODS",
    "RESIDUAL_TOLERANCE",
    "ZERO_TOLERANCE",
    "CertifiedDiagnostics",
    "DiscreteDiagnostics",
    "FeedbackDecision",
    "RestToRestFeedback",
    "RestToRestProblem",
    "RestToRestSolution",
    "check_solvable",
    "earliest_arrivals",
    "solve_certified",
    "solve_discrete_rest_to_rest",
    "solve_held_rest_to_rest",
    "solve_rest_to_rest",
    "three_switching_extremals",
]

METHODS: dict[str, Callable[..., RestToRestSolution]] = {
    "certified": solve_certified,
    "discrete": solve_discrete_rest_to_rest,
    "held": solve_held_rest_to_rest,
}
"""The methods of :func:`solve_rest_to_rest`, by name; each takes the problem and its own keyword options."""


def solve_rest_to_rest(problem: RestToRestProblem, method: str = "certified", **options: Any) -> RestToRestSolution:
    """Solve ``problem`` by ``method`` (a key of :data:`METHODS`), passing ``options`` to it.

    ``"certified"`` takes ``max_switchings``; ``"discrete"`` takes ``initial_state`` and ``max_steps``;
    ``"held"`` takes ``hold`` and ``max_steps``.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    return METHODS[method](problem, **options)
