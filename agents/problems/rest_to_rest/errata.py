r"""The erratum of seed 000 computed: "always three switchings" against a lightly damped joint.

Seed 000 concludes (Sect. VI) that "the optimal control law is always bang-bang with three
switchings"; Theorem 1 bounds the number of switchings only for real eigenvalues, and for complex
ones (Sect. III: "we cannot infer anything a priori") the claim is false. The evidence, for one joint
with the paper's masses, force bound and distance (Sect. V) but a stiffer, less damped spring:

1. the certified optimum (:func:`optimal.rest_to_rest.solve_rest_to_rest`) has five switchings;
2. every three-switching extremal of the paper's construction (the roots of its eq. (22) that reach
   the target, :func:`optimal.rest_to_rest.three_switching_extremals`) is rejected by the certificate,
   the fastest of them with the places where :math:`u = -\mathrm{sign}\,\sigma` fails;
3. the discrete-time LP of the same joint (:func:`optimal.rest_to_rest.discrete.solve_discrete_rest_to_rest`, a
   method that knows no switching structure) arrives within a step of the certified time and well
   before the fastest three-switching extremal.

:func:`three_switchings_erratum` computes it in about 0.3 s; the benchmark writes it to
``references/errata__rest-to-rest.json`` and the report states it from there.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import make_rest_to_rest_task
from optimal.rest_to_rest import (
    RestToRestProblem,
    solve_discrete_rest_to_rest,
    solve_rest_to_rest,
    three_switching_extremals,
)

ERRATUM_JOINT = {"m": 0.5, "b": 0.5, "k": 10.0, "d": 0.3, "u_max": 1.0}
"""The joint of the erratum: Sect. V's masses and force bound, ``k = 10 N/m`` (the paper: 0.5-2) and
``d = 0.3 N s/m`` (the paper: 1), so complex eigenvalues with a damping ratio of 0.095. Found on a
small grid of stiffness and damping (``k`` in 5, 10, 20 and ``d`` in 0.2, 0.3, 0.4 N s/m all but
``d = 0.2`` need five switchings); this one puts the fastest three-switching extremal seven LP
steps behind the optimum."""
ERRATUM_TARGET = 10.0
"""Sect. V's displacement :math:`r_f` in m."""
LP_DT = 0.01
"""Step of the discrete-time LP in s (647 steps: about 0.15 s of HiGHS)."""
LP_TOLERANCE = 1e-6
"""Half-widths of the LP's goal box relative to the natural scales (the env's box is 1e-2): small
enough that the LP measures the continuous time, not the box."""
SIGN_GRID = 20_001
r"""Points of :math:`[0, t_f]` on which the sign of :math:`\sigma` is tabulated for the report."""
_ROUND_OFF = 1e-9
r"""Values of :math:`-u\sigma` above :math:`-10^{-9}` (with :math:`|\sigma(t_f)| = 1`) are not counted as violations."""

PAPER_CLAIM = (
    "The optimal control law is always bang-bang with three switchings (seed 000, Sect. VI; Sects. IV-V solve "
    "only the three-switching law (17)-(19) with the conditions (22))"
)


def _sign_table(solution: Any) -> dict[str, Any]:
    r"""Where :math:`u = -\mathrm{sign}\,\sigma` fails on a grid, and how often :math:`\sigma` changes sign."""
    final_time = solution.final_time
    t = np.linspace(0.0, final_time, SIGN_GRID)[:-1]  # u(t_f) = 0: the motion is over
    sigma = solution.switching_function(t)
    value = -solution.control(t) * sigma
    signs = np.sign(sigma[np.abs(sigma) > 1e-12])
    changes = int(np.count_nonzero(signs[1:] != signs[:-1]))
    # One interval per arc and run of grid points where the sign is wrong (arcs counted from 1).
    arc = np.searchsorted(solution.diagnostics.switching_times, t, side="right") + 1
    label = np.where(value < -_ROUND_OFF, arc, 0)
    starts = np.flatnonzero((label != 0) & (np.concatenate([[0], label[:-1]]) != label))
    intervals = []
    for first in starts:
        last = first
        while last + 1 < label.size and label[last + 1] == label[first]:
            last += 1
        worst = first + int(np.argmin(value[first : last + 1]))
        intervals.append(
            {
                "start": float(t[first]),
                "end": float(t[last]),
                "arc": int(arc[first]),
                "worst_time": float(t[worst]),
                "worst_value": float(value[worst]),
            }
        )
    return {"grid_points": SIGN_GRID, "sign_changes": changes, "violations": intervals}


def _solution_record(solution: Any) -> dict[str, Any]:
    """What the report states of one bang-bang answer (certified or rejected)."""
    certificate = solution.diagnostics
    return {
        "final_time": solution.final_time,
        "switching_times": [float(t) for t in certificate.switching_times],
        "control_signs": [int(u) for u in certificate.control_signs],
        "switchings": int(certificate.switching_times.size),
        "structure": certificate.structure,
        "alpha": certificate.alpha,
        "beta": certificate.beta,
        "residual": certificate.residual,
        "certified": bool(certificate.certified),
        "certificate_margin": certificate.certificate_margin,
        "message": solution.message,
        "switching_function": _sign_table(solution),
    }


def three_switchings_erratum() -> dict[str, Any]:
    """The evidence against "always three switchings" for :data:`ERRATUM_JOINT` (JSON-ready)."""
    started = time.perf_counter()
    joint = ViscoElasticJoint(**ERRATUM_JOINT)
    optimum = solve_rest_to_rest(RestToRestProblem(joint, ERRATUM_TARGET))
    extremals = three_switching_extremals(RestToRestProblem(joint, ERRATUM_TARGET))
    task = make_rest_to_rest_task(**ERRATUM_JOINT, target=ERRATUM_TARGET, dt=LP_DT, tolerance=LP_TOLERANCE)
    discrete = solve_discrete_rest_to_rest(RestToRestProblem(task.joint, task.target, task.discretisation()))
    best = extremals[0] if extremals else None
    return {
        "claim": PAPER_CLAIM,
        "joint": dict(ERRATUM_JOINT),
        "target": ERRATUM_TARGET,
        "eigenvalue_case": joint.eigenvalue_case,
        "natural_frequency": joint.natural_frequency,
        "damping_rate": joint.damping_rate,
        "damping_ratio": joint.damping_rate / joint.natural_frequency,
        "optimum": _solution_record(optimum),
        "three_switching": {
            "extremals": len(extremals),
            "certified": sum(bool(extremal.diagnostics.certified) for extremal in extremals),
            "final_times": [extremal.final_time for extremal in extremals],
            "best": None if best is None else _solution_record(best),
        },
        "lp": {
            "dt": LP_DT,
            "tolerance": LP_TOLERANCE,
            "steps": discrete.diagnostics.steps,
            "final_time": discrete.final_time,
            "inflation": discrete.diagnostics.inflation,
            "inflation_below": discrete.diagnostics.inflation_below,
            "success": bool(discrete.success),
            "message": discrete.message,
            "lp_minus_optimum_steps": (discrete.final_time - optimum.final_time) / LP_DT,
            "three_switching_minus_lp_steps": math.nan if best is None else (best.final_time - discrete.final_time) / LP_DT,
        },
        "seconds": time.perf_counter() - started,
    }
