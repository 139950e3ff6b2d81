r"""Optimal energy pumping in the VSA of seed 001: the indirect method of Sect. 4, checked.

The problem (Sect. 4.4 of seed 001): the joint :math:`M\ddot\phi = -\tau_J(\phi, u)` of
:class:`envs.models.vsa.VariableStiffnessJoint`, from :math:`(\phi(0), \dot\phi(0))`, with
:math:`u(t) \in [-1, 1]`; maximise :math:`|\phi(T)|` at a fixed final time (``objective="deflection"``,
the potential energy in a fixed profile) or :math:`|\dot q(T)| = |\dot\phi(T)|` (``"link_velocity"``,
the throwing task the paper names in its abstract).

The method
----------
Pontryagin's principle gives the bang-bang law :math:`u^* = -\mathrm{sgn}(\lambda_2^* x_1^*)`
(eq. (13)); the costate is written along the deflection, arc by arc, with :math:`I`, :math:`C` and
:math:`\Delta` of eq. (26)-(29) (:mod:`optimal.vsa.costate`). An extremal is fixed by the initial
costate direction, which this module parameterises by the Prüfer angle

.. math::

    \psi_0 = \operatorname{atan2}\bigl(\lambda_2(0),\ t_s\lambda_1(0)\bigr), \qquad
    \dot\psi = t_s\,\frac{\lambda_1^2 + \partial_\phi\tau_J\,\lambda_2^2/M}{\lambda_2^2 + t_s^2\lambda_1^2} > 0

(:math:`t_s` a fixed time scale, :math:`\lambda_1 = \dot\lambda_2`). This is the paper's pair
:math:`(\mathrm{sgn}\,\lambda'_{20},\ r(0))` on one circle, with :math:`\lambda'_{20} = 0` (the
limit :math:`r \to \pm\infty`) included. :math:`\psi` increases along every extremal (Sturm), so
the zeros of :math:`\lambda_2` are where :math:`\psi` crosses a multiple of :math:`\pi`: the
:math:`L`-th zero depends continuously on :math:`\psi_0`, and ``label = L`` names it across the
whole family.

Walking an extremal (:class:`optimal.vsa.walk.ExtremalWalk`, vectorised over many :math:`\psi_0`) visits, per
half-swing between turning points, at most three events (eq. (30)-(40)):

* the zero of :math:`\lambda_2` at :math:`I(\bar x^*) = -r` (30), if it lies ahead: a switching,
  with the jumps (32), (37), (38);
* the zero crossing :math:`\bar x = 0`: a switching (:math:`x_1` changes sign, :math:`\lambda_2`
  does not), with (33)-(35);
* the turning point :math:`\bar x = \pm1`: :math:`r \to -r \mp \Delta` (29) if
  :math:`\lambda'_{20} \ne 0`; a switching with (39)-(40) if :math:`\lambda'_{20} = 0`.

The time between events is eq. (18) in closed form (:meth:`ArcKernel.phase`); the events and their jumps
are :mod:`optimal.vsa.switching`.

Candidates (Sect. 4.4): the terminal condition of (11)-(12) is :math:`\lambda_2(T) = 0`,
:math:`\lambda_1(T) = \mp1` for the deflection, so a candidate end point is a zero of
:math:`\lambda_2` that is left by a soft arc (:math:`\lambda_1(T) = -\mathrm{sgn}\,\phi(T)` makes
:math:`u = -1` just before :math:`T`); for the link velocity, :math:`\lambda_1(T) = 0` and
:math:`\mathrm{sgn}\,\lambda_2(T) = \mathrm{sgn}\,\dot\phi(T)`, i.e. a zero of
:math:`a + bC(\bar x)` of (28). Each candidate ``label`` traces a continuous curve
:math:`(t_L(\psi_0), \phi_L(\psi_0))`; for a final time :math:`T` the solver brackets every root of
:math:`t_L(\psi_0) = T` on a grid of :math:`\psi_0` (refined at the folds of :math:`t_L`, where two
roots could hide between nodes), pins the promising ones down by regula falsi, and returns the
candidate with the largest objective (:mod:`optimal.vsa.indirect`). Every answer is re-simulated with the
shared model (``VariableStiffnessJoint.propagate``), the check the result carries
(:mod:`optimal.vsa.certificate`): a consistency check of the costate walk (the schedule read off the
extremal reproduces the walked end state at the final time), not a proof of optimality like the
rest-to-rest certificate of :mod:`optimal.rest_to_rest.certificate`; that the chosen candidate is the
best is cross-checked by the independent direct method (``method="direct"``). The curve of Fig. 6 is
:mod:`optimal.vsa.curve`.

One problem, a method, one result
---------------------------------
:func:`solve_pumping` solves a :class:`PumpingProblem` by a method named in :data:`METHODS`:
``"indirect"`` (this method, :func:`solve_indirect`) or ``"direct"`` (multi-start over switching
times, :func:`optimal.vsa.direct.solve_direct`, independent of the costate). Both return a
:class:`PumpingSolution` with scipy's ``success``, ``message``, ``nit`` and ``fun``; what only one
method knows is in ``solution.diagnostics`` (:class:`IndirectDiagnostics` or
:class:`DirectDiagnostics`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from envs.models.vsa import SPRING_PRESETS, preset_joint
from optimal.vsa.curve import optimal_curve
from optimal.vsa.direct import solve_direct
from optimal.vsa.indirect import DEFAULT_GRID_POINTS, MAX_GRID_POINTS, IndirectSolver
from optimal.vsa.problem import Objective, PumpingProblem
from optimal.vsa.result import ArcRecord, DirectDiagnostics, IndirectDiagnostics, PumpingCurve, PumpingSolution
from optimal.vsa.walk import ENERGY_LIMIT

__all__ = [
    "ENERGY_LIMIT",
    "MAX_GRID_POINTS",
    "METHODS",
    "PRESETS",
    "ArcRecord",
    "DirectDiagnostics",
    "IndirectDiagnostics",
    "IndirectSolver",
    "Objective",
    "PumpingCurve",
    "PumpingProblem",
    "PumpingSolution",
    "optimal_curve",
    "preset_joint",
    "solve_direct",
    "solve_indirect",
    "solve_pumping",
]

PRESETS = SPRING_PRESETS
"""The presets of Sect. 4.4 (:data:`envs.models.vsa.SPRING_PRESETS`), by their old name."""


def solve_indirect(problem: PumpingProblem, *, grid_points: int = DEFAULT_GRID_POINTS) -> PumpingSolution:
    """Solve ``problem`` by the indirect method of seed 001 (see the module docstring)."""
    if not isinstance(problem, PumpingProblem):
        raise ValueError(f"problem must be a PumpingProblem, got {problem!r}")
    solver = IndirectSolver(problem.joint, problem.initial_state, problem.objective, grid_points=grid_points)
    return solver.solve(problem.final_time)


METHODS: dict[str, Callable[..., PumpingSolution]] = {"indirect": solve_indirect, "direct": solve_direct}
"""The methods of :func:`solve_pumping`, by name; each takes the problem and its own keyword options."""


def solve_pumping(problem: PumpingProblem, method: str = "indirect", **options: Any) -> PumpingSolution:
    """Solve ``problem`` by ``method`` (a key of :data:`METHODS`), passing ``options`` to it.

    ``"indirect"`` takes ``grid_points``; ``"direct"`` takes the options of
    :func:`optimal.vsa.direct.solve_direct` (``max_switches``, ``random_starts``, ``polish``, ``seed``, ...).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    return METHODS[method](problem, **options)
