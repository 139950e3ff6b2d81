"""Bad input to the rest-to-rest solvers and task (issue 12): refused by name with the admissible range."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import make_rest_to_rest_task
from optimal.rest_to_rest import (
    MAX_DECAY,
    MAX_PHASE,
    CertifiedDiagnostics,
    DiscreteDiagnostics,
    RestToRestProblem,
    RestToRestSolution,
    solve_rest_to_rest,
)
from optimal.rest_to_rest.discrete import MAX_LP_STEPS, replay, solve_discrete_rest_to_rest


def lp_problem(task):  # type: ignore[no-untyped-def]
    """The rest-to-rest problem of ``task`` with its grid (dt, goal box, time limit), for the discrete-time methods."""
    return RestToRestProblem(task.joint, task.target, task.discretisation())


def test_a_grid_finer_than_the_lp_bound_is_refused_naming_dt():
    """dt = 1e-9 s would need 6.3e9 steps (188 GiB of constraints): refused before anything is allocated."""
    task = make_rest_to_rest_task("A", dt=1e-9)
    with pytest.raises(ValueError, match=r"dt = 1e-09 s needs \d+ steps.*bounded to 10000 steps: dt must be >= 0.000632"):
        solve_discrete_rest_to_rest(lp_problem(task))
    # The bound itself: the least dt the message admits is accepted (case A at 0.001 s: ~9250 steps).
    assert 9.25 / 0.001 < MAX_LP_STEPS


def test_cli_dt_too_fine_is_one_line_exit_2(capsys):
    from experiments.cli import main

    assert main(["solve", "rest-to-rest", "--dt", "1e-9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ejgym: error: --dt must lie in [0.00316, 31.6] s")


@pytest.mark.parametrize(("name", "value"), [("k", 1e300), ("d", 1e300), ("k", 1e12), ("d", 1e16)])
def test_parameters_beyond_double_precision_are_refused_by_name(name, value):
    joint = ViscoElasticJoint(m=0.5, b=0.5, **{"k": 1.0, "d": 1.0, name: value})
    with pytest.raises(ValueError, match=rf"^{name} = .* {name} must lie in [\[(]0, [0-9.e+]+\] N"):
        solve_rest_to_rest(RestToRestProblem(joint, 10.0))


def test_the_precision_limits_follow_from_the_residual_tolerance_and_eps():
    eps = np.finfo(float).eps
    assert MAX_PHASE == pytest.approx(1e-9 / eps) and MAX_DECAY == pytest.approx(1 / eps)
    # For case A's masses and r_f = 10 m: 2 omega T <= MAX_PHASE, i.e. k <= mu (MAX_PHASE / (2 T))^2.
    time_scale = math.sqrt(10.0)
    k_max = 0.25 * (MAX_PHASE / (2.0 * time_scale)) ** 2
    RestToRestProblem(ViscoElasticJoint(k=0.999 * k_max), 10.0)  # accepted
    with pytest.raises(ValueError, match="k must lie in"):
        RestToRestProblem(ViscoElasticJoint(k=1.001 * k_max), 10.0)
    d_max = 0.25 * MAX_DECAY / (2.0 * time_scale)
    RestToRestProblem(ViscoElasticJoint(d=0.999 * d_max), 10.0)
    with pytest.raises(ValueError, match="d must lie in"):
        RestToRestProblem(ViscoElasticJoint(d=1.001 * d_max), 10.0)


def test_a_stiff_lightly_damped_joint_in_range_answers_quickly_and_honestly():
    """k = 1e8, d = 1 (omega T = 6e4) took over 15 minutes in the LP guess (3e5-step LPs); now bounded."""
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=0.5, b=0.5, k=1e8, d=1.0), 10.0))
    assert solution.solve_time < 60.0
    assert solution.success == solution.diagnostics.certified
    if not solution.success:
        assert solution.message.startswith("no certified solution found")


def test_stiff_undamped_joint_is_certified_and_the_env_optimum_exists():
    """k = 1e6, d = 0 ('median time nan s' under --policy optimal): the solvers both answer.

    The continuous optimum is certified and the LP finds N* = 126 steps; what misses the goal box is
    the continuous optimum replayed as step means at dt = 0.05 s: omega dt = 100 rad, so a switching
    inside a step leaves a deflection oscillation far larger than the 1 % box.
    """
    task = make_rest_to_rest_task("A", k=1e6, d=0.0)
    solution = solve_rest_to_rest(RestToRestProblem(task.joint, task.target))
    assert solution.success and solution.diagnostics.certified, solution.message
    assert solution.final_time >= task.joint.rigid_body_time(task.target)
    discrete = solve_discrete_rest_to_rest(lp_problem(task))
    assert discrete.success and discrete.diagnostics.steps == 126, discrete.message
    first, _ = replay(task.discretisation(), task.joint, np.zeros(4), solution.env_actions(task.dt))
    assert first == 0  # the step-mean replay never enters the box: not a solver failure


def test_a_goal_box_larger_than_the_reachable_deflection_is_refused():
    """k = 1e-6: a 1 % box is 5e3 m of deflection, while at most 1e3 m is reachable within the time limit."""
    with pytest.raises(
        ValueError, match=r"tolerance = 0.01 gives a deflection half-width of 5e\+03.*tolerance must be < 0.002"
    ):
        make_rest_to_rest_task("A", k=1e-6)
    make_rest_to_rest_task("A", k=1e-6, tolerance=0.001)  # a box that bounds the motion is accepted
    for case in "ABC":
        make_rest_to_rest_task(case)


def test_every_result_type_has_scipys_fields():
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(), 10.0))
    discrete = solve_discrete_rest_to_rest(lp_problem(make_rest_to_rest_task("A")))
    for result in (solution, discrete):
        assert isinstance(result.success, bool) and isinstance(result.message, str) and isinstance(result.nit, int)
        assert result.fun == result.final_time


def test_every_method_returns_one_result_type_with_its_own_diagnostics():
    continuous = RestToRestProblem(ViscoElasticJoint(), 10.0)
    problem = lp_problem(make_rest_to_rest_task("A"))
    results = {
        "certified": solve_rest_to_rest(continuous, method="certified"),
        "discrete": solve_rest_to_rest(problem, method="discrete"),
        "held": solve_rest_to_rest(problem, method="held", hold=4),
    }
    for method, result in results.items():
        assert type(result) is RestToRestSolution and result.method == method
    assert results["certified"].problem is continuous and results["discrete"].problem is problem
    assert isinstance(results["certified"].diagnostics, CertifiedDiagnostics)
    assert all(isinstance(results[name].diagnostics, DiscreteDiagnostics) for name in ("discrete", "held"))
    discrete = results["discrete"].diagnostics
    assert results["discrete"].final_time == discrete.steps * discrete.dt
    assert np.array_equal(results["discrete"].env_actions(discrete.dt), discrete.controls.astype(np.float32).reshape(-1, 1))
    with pytest.raises(ValueError, match="method 'certified'"):
        results["discrete"].sample(10)


@pytest.mark.parametrize(("name", "value"), [("k", 1e300), ("d", 1e300)])
def test_the_env_optimum_refuses_the_same_parameters_by_name(name, value):
    """The LP used to fail inside linprog ("A_ub must not contain values inf, nan") for d = 1e300.

    The env now refuses such a joint itself (its steps would not be finite); the solver, given the joint
    directly on a valid task's grid, refuses it by name as well.
    """
    with pytest.raises(ValueError, match=rf"{name} = 1e\+300 must lie in"):
        make_rest_to_rest_task("A", **{name: value})
    task = make_rest_to_rest_task("A")
    joint = ViscoElasticJoint(**{**dataclasses.asdict(task.joint), name: value})
    with pytest.raises(ValueError, match=rf"^{name} = .* {name} must lie in"):
        solve_discrete_rest_to_rest(RestToRestProblem(joint, task.target, task.discretisation()))
