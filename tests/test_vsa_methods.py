"""One problem, a ``method=`` choice, one result type (issue 10 item 6) for the VSA of seed 001.

The two methods are independent (the direct one uses neither the costate nor eq. (18)), so their
agreement on the pinned optima is a check of each; the result type must not carry a field that one
method fills with NaN for want of a value.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from optimal.vsa import (
    METHODS,
    DirectDiagnostics,
    IndirectDiagnostics,
    PumpingProblem,
    PumpingSolution,
    optimal_curve,
    preset_joint,
    solve_indirect,
    solve_pumping,
)
from optimal.vsa.direct import direct_curve

PINNED = {("linear", 2.0): 0.973191938, ("cubic", 2.0): 0.836417826}
"""max |phi(T)| of Sect. 4.4 (docs/vsa_solver.md, Fig. 6 table), 9 digits."""


def _float_fields(solution: PumpingSolution) -> dict[str, float]:
    return {
        f.name: getattr(solution, f.name) for f in dataclasses.fields(solution) if isinstance(getattr(solution, f.name), float)
    }


@pytest.mark.parametrize(("spring", "final_time"), sorted(PINNED))
def test_both_methods_return_one_result_type_with_scipy_fields(spring, final_time):
    problem = PumpingProblem(preset_joint(spring), final_time)
    indirect = solve_pumping(problem, method="indirect")
    direct = solve_pumping(problem, method="direct")
    for solution, kind, diagnostics in ((indirect, "indirect", IndirectDiagnostics), (direct, "direct", DirectDiagnostics)):
        assert isinstance(solution, PumpingSolution) and solution.method == kind and solution.success
        assert isinstance(solution.diagnostics, diagnostics)
        assert isinstance(solution.message, str) and solution.message
        assert isinstance(solution.nit, int) and solution.nit >= 1
        assert solution.fun == solution.objective_value == solution.max_deflection
        assert_allclose(solution.fun, PINNED[spring, final_time], atol=5e-10)
        assert all(math.isfinite(value) for value in _float_fields(solution).values()), _float_fields(solution)
    assert_allclose(direct.fun, indirect.fun, rtol=1e-9)
    # the objective is stationary in the switching times (quadratic in their error): an optimum equal to 1e-9
    # pins the direct method's times only to about 1e-5 s
    assert direct.switching_times == pytest.approx(indirect.switching_times, abs=1e-4)


def test_solve_pumping_indirect_is_solve_indirect():
    problem = PumpingProblem(preset_joint("cubic"), 3.0, objective="link_velocity")
    assert solve_pumping(problem) == solve_indirect(problem)
    assert set(METHODS) == {"indirect", "direct"}


def test_unknown_method_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="method must be one of"):
        solve_pumping(PumpingProblem(preset_joint("linear"), 1.0), method="shooting")


def test_failure_carries_no_diagnostics_and_says_why():
    solution = solve_pumping(PumpingProblem(preset_joint("cubic"), 7.0))
    assert not solution.success and solution.diagnostics is None and solution.message.startswith("unbounded")
    data = json.loads(json.dumps(solution.to_dict()))
    assert data["fun"] is None and data["diagnostics"] is None


def test_json_has_the_diagnostics_without_arcs():
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 4.0))
    data = json.loads(json.dumps(solution.to_dict()))
    assert data["method"] == "indirect" and data["nit"] == solution.nit and data["fun"] == solution.fun
    assert data["diagnostics"]["candidate_label"] == solution.diagnostics.candidate_label
    assert "arcs" not in data["diagnostics"] and len(solution.diagnostics.arcs) >= 1


def test_curves_have_scipy_fields():
    joint = preset_joint("linear")
    times = np.array([0.5, 2.0, 80.0])
    curve = optimal_curve(joint, times)
    assert curve.success.tolist() == [True, True, False]  # 80 s: past the energy limit (78.46 s)
    assert "2 of 3" in curve.message and "geometrically" in curve.message and curve.nit >= 1
    assert_allclose(curve.fun[1], PINNED["linear", 2.0], atol=5e-10)
    direct = direct_curve(joint, times[:2], random_starts=40, polish=1)
    assert direct.success.tolist() == [True, True] and direct.nit >= 1 and "2 of 2" in direct.message
    assert_allclose(direct.fun, curve.fun[:2], rtol=1e-9)
