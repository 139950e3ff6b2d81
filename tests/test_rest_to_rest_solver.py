"""The certified time-optimal solver of seed 000 against the paper, its certificate, and independent methods."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_task import make_rest_to_rest_task
from optimal.rest_to_rest import RestToRestProblem, solve_rest_to_rest
from optimal.rest_to_rest.discrete import solve_discrete_rest_to_rest


def lp_problem(task):  # type: ignore[no-untyped-def]
    """The rest-to-rest problem of ``task`` with its grid (dt, goal box, time limit), for the discrete-time methods."""
    return RestToRestProblem(task.joint, task.target, task.discretisation())


# Sect. V of seed 000, as printed: (k, t_f*, alpha*, beta*); m = b = 0.5, d = 1, r_f = 10.
PAPER = [(0.5, 9.2474, 2.7705, 1.1913), (1.0, 7.8747, 2.4626, 1.1383), (2.0, 7.1407, 2.2591, 1.0959)]


def independent_matrices(joint: ViscoElasticJoint) -> tuple[np.ndarray, np.ndarray]:
    """A and B of eq. (6) written here from the paper (not taken from the model)."""
    M, mu = joint.m + joint.b, joint.m * joint.b / (joint.m + joint.b)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, -joint.k / mu, 0, -joint.d / mu]], dtype=float)
    B = joint.u_max * np.array([0.0, 0.0, 1.0 / M, 1.0 / joint.b])
    return A, B


def expm_final_state(joint: ViscoElasticJoint, breakpoints, signs, final_time) -> np.ndarray:
    """Arc-by-arc propagation with scipy's matrix exponential of the augmented system (independent of the model)."""
    A, B = independent_matrices(joint)
    augmented = np.zeros((5, 5))
    augmented[:4, :4] = A
    augmented[:4, 4] = B
    x = np.zeros(4)
    edges = [*list(breakpoints), final_time]
    for sign, (a, b) in zip(signs, itertools.pairwise(edges), strict=True):
        step = scipy.linalg.expm(augmented * (b - a))
        x = step[:4, :4] @ x + step[:4, 4] * sign
    return x


def scales(joint: ViscoElasticJoint, target: float) -> np.ndarray:
    static = joint.u_max * joint.m / (joint.total_mass * joint.k)
    return np.array(
        [abs(target), static, math.sqrt(joint.u_max * abs(target) / joint.total_mass), joint.natural_frequency * static]
    )


# ---------------------------------------------------------------------- Sect. V of seed 000
@pytest.mark.parametrize(("k", "final_time", "alpha", "beta"), PAPER)
def test_paper_cases_reproduce_the_printed_digits(k, final_time, alpha, beta):
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=0.5, b=0.5, k=k, d=1.0), 10.0))
    certificate = solution.diagnostics
    print(f"k={k}: t_f*={solution.final_time:.9f} alpha*={certificate.alpha:.9f} beta*={certificate.beta:.9f}")
    assert solution.success and solution.diagnostics.certified
    assert solution.diagnostics.structure == "three-switching"
    assert round(solution.final_time, 4) == final_time
    assert round(solution.diagnostics.alpha, 4) == alpha
    assert round(solution.diagnostics.beta, 4) == beta
    assert_allclose(solution.diagnostics.control_signs, [1, -1, 1, -1])


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_paper_cases_satisfy_eq_17_to_19(k):
    """Switching times and final time are the closed forms (17)-(19) of the solved alpha, beta."""
    s = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=0.5, b=0.5, k=k, d=1.0), 10.0))
    a, b = s.diagnostics.alpha, s.diagnostics.beta
    tf = 2 * a * math.sqrt(b / (a * b * (a + 4) + 4 * a * (2 - a) - 8 * b)) * math.sqrt(1.0 * 10.0)
    assert_allclose(s.final_time, tf, rtol=1e-13)
    assert_allclose(s.diagnostics.switching_times, [tf / a, tf / b, (2 * a + a * b - 2 * b) / (2 * a * b) * tf], rtol=1e-12)
    # The admissibility constraints (24)-(27).
    assert a > 2 and b > 1 and a * b - 2 * (a - b) > 0 and a * b * (a + 4) + 4 * a * (2 - a) - 8 * b > 0


# ---------------------------------------------------------------------- the certificate, checked independently
def check_certificate_independently(solution, grid_points: int = 20001) -> None:
    joint = solution.problem.joint
    A, B = independent_matrices(joint)
    tf = solution.final_time
    # Boundary conditions by scipy's expm, normalised by the natural scales.
    x = expm_final_state(joint, solution.diagnostics.breakpoints, solution.diagnostics.control_signs, tf)
    error = np.abs(x - [solution.problem.target, 0, 0, 0]) / scales(joint, solution.problem.target)
    assert np.max(error) <= 1e-8, error
    # sigma(t) = lambda_f^T expm(A (t_f - t)) B with scipy, and H(t_f) = 1 + u(t_f) lambda_f^T B.
    lam = solution.diagnostics.costate
    assert abs(1.0 + solution.diagnostics.control_signs[-1] * lam @ B) <= 1e-9
    sigma_at = np.array([lam @ scipy.linalg.expm(A * (tf - t)) @ B for t in solution.diagnostics.switching_times])
    assert np.max(np.abs(sigma_at)) <= 1e-8 * max(1.0, np.max(np.abs(lam)))
    t = np.linspace(0.0, tf, grid_points)[:-1]  # u(t_f) = 0: the motion is over
    sigma = solution.switching_function(t)
    u = solution.control(t)
    distance = np.min(np.abs(t[:, None] - solution.diagnostics.switching_times[None, :]), axis=1)
    far = distance > 1e-3 * tf
    assert np.all(-u[far] * sigma[far] > 0.0)


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_paper_cases_certificate_holds_independently(k):
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=0.5, b=0.5, k=k, d=1.0), 10.0))
    assert solution.diagnostics.residual <= 1e-9
    assert solution.diagnostics.certificate_margin > 1e-3
    check_certificate_independently(solution)
    # A few scipy-expm evaluations of sigma agree with the model's backward propagation.
    A, B = independent_matrices(solution.problem.joint)
    for t in np.linspace(0.0, solution.final_time, 7):
        assert_allclose(
            solution.switching_function(t),
            solution.diagnostics.costate @ scipy.linalg.expm(A * (solution.final_time - t)) @ B,
            atol=1e-10,
        )


def test_a_wrong_switching_time_is_not_certified():
    """The certificate can fail: the paper's rounded alpha, beta do not reach the target to 1e-9."""
    from optimal.rest_to_rest.certificate import certify, judge
    from optimal.rest_to_rest.structures import Candidate, normalised_residual

    problem = RestToRestProblem(ViscoElasticJoint(k=0.5), 10.0)
    a, b = 2.7705, 1.1913
    tf = 2 * a * math.sqrt(b / (a * b * (a + 4) + 4 * a * (2 - a) - 8 * b)) * math.sqrt(10.0)
    times = np.array([tf / a, tf / b, (2 * a + a * b - 2 * b) / (2 * a * b) * tf])
    candidate = Candidate(np.array([1.0, -1, 1, -1]), times, tf, "three-switching", a, b)
    assert normalised_residual(problem, candidate) > 1e-6
    assert isinstance(judge(problem, candidate), str)  # rejected, with the reason
    # And a costate with a sign violation on an arc is rejected.
    good = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=0.5), 10.0))
    exact = Candidate(np.array([1.0, -1, 1, -1]), good.diagnostics.switching_times, good.final_time, "three-switching")
    ok, *_ = certify(problem.joint, exact, -good.diagnostics.costate)
    assert not ok


# ---------------------------------------------------------------------- the undamped joint (seed 000's intro, ref. [1])
def test_undamped_motion_matching_the_natural_period_has_one_switching_at_half_time():
    # m = b = 1, r_f = 1: t_f = 2 sqrt(2) for the rigid body; omega t_f / 2 = 2 pi needs k = mu omega^2 = pi^2.
    joint = ViscoElasticJoint(m=1.0, b=1.0, k=math.pi**2, d=0.0)
    solution = solve_rest_to_rest(RestToRestProblem(joint, 1.0))
    assert solution.success and solution.diagnostics.certified
    assert solution.diagnostics.structure == "single-switching"
    assert_allclose(solution.final_time, 2 * math.sqrt(2), rtol=1e-14)
    assert_allclose(solution.diagnostics.switching_times, [math.sqrt(2)], rtol=1e-14)
    assert solution.diagnostics.alpha is None and solution.diagnostics.beta is None
    check_certificate_independently(solution)


@pytest.mark.parametrize("detuning", [1e-3, -1e-3, 0.05, -0.05, 0.3])
def test_undamped_motion_near_the_natural_period_is_antisymmetric(detuning):
    joint = ViscoElasticJoint(m=1.0, b=1.0, k=math.pi**2 * (1 + detuning), d=0.0)
    solution = solve_rest_to_rest(RestToRestProblem(joint, 1.0))
    assert solution.success and solution.diagnostics.certified, solution.message
    assert solution.diagnostics.switching_times.size == 3
    tf = solution.final_time
    # Time-reversal symmetry of the undamped joint: u(t) = -u(t_f - t).
    assert_allclose(solution.diagnostics.switching_times[1], tf / 2, rtol=1e-9)
    assert_allclose(solution.diagnostics.switching_times[0] + solution.diagnostics.switching_times[2], tf, rtol=1e-9)
    assert tf > 2 * math.sqrt(2)
    check_certificate_independently(solution)


def test_solution_is_continuous_at_the_matched_undamped_motion():
    times = [
        solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=1.0, b=1.0, k=math.pi**2 * (1 + e), d=0.0), 1.0)).final_time
        for e in (-1e-4, 1e-4)
    ]
    assert_allclose(times, 2 * math.sqrt(2), rtol=1e-6)


def test_lightly_damped_stiff_joint_needs_more_than_three_switchings():
    """The paper's 'always three switchings' fails for complex eigenvalues: Theorem 1 bounds nothing there."""
    joint = ViscoElasticJoint(
        m=0.3364264384633264, b=2.9245122969003843, k=20.22121207140758, d=0.159885254851274, u_max=6.63004781924794
    )
    solution = solve_rest_to_rest(RestToRestProblem(joint, 92.41557210107459))
    assert solution.success and solution.diagnostics.certified
    assert solution.diagnostics.switching_times.size == 5
    assert solution.diagnostics.alpha is None
    check_certificate_independently(solution, grid_points=200001)


# ---------------------------------------------------------------------- symmetry, scaling, bad input
@pytest.mark.parametrize("k", [0.5, 2.0])
def test_negative_target_mirrors_the_control(k):
    joint = ViscoElasticJoint(k=k)
    forward, backward = solve_rest_to_rest(RestToRestProblem(joint, 10.0)), solve_rest_to_rest(RestToRestProblem(joint, -10.0))
    assert backward.success and backward.diagnostics.certified
    assert_allclose(backward.final_time, forward.final_time, rtol=1e-14)
    assert_allclose(backward.diagnostics.switching_times, forward.diagnostics.switching_times, rtol=1e-14)
    assert_allclose(backward.diagnostics.control_signs, -forward.diagnostics.control_signs)
    assert_allclose(backward.diagnostics.costate, -forward.diagnostics.costate)
    _, x, _ = backward.sample([backward.final_time])
    assert_allclose(x[0], [-10.0, 0, 0, 0], atol=1e-8)
    check_certificate_independently(backward)


def test_scale_invariance_in_time():
    """The problem depends on omega T and zeta T only (T = sqrt(M r_f / u_max))."""
    base = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=2.0), 10.0))
    # Scaling all masses, stiffness and damping by c^2, c^2, c^2... : t -> c t with u_max fixed and r_f -> r_f.
    c = 3.0
    scaled = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(m=0.5 * c**2, b=0.5 * c**2, k=2.0, d=1.0 * c), 10.0))
    assert_allclose(scaled.final_time, c * base.final_time, rtol=1e-10)
    assert_allclose(scaled.diagnostics.alpha, base.diagnostics.alpha, rtol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"target": 0.0}, "target"),
        ({"target": float("nan")}, "target"),
        ({"target": "x"}, "target"),
        ({"max_switchings": 2}, "max_switchings"),
    ],
)
def test_bad_input_raises_value_error_naming_the_parameter(kwargs, name):
    arguments = {"joint": ViscoElasticJoint(), "target": 10.0, **kwargs}
    options = {"max_switchings": arguments.pop("max_switchings")} if "max_switchings" in arguments else {}
    with pytest.raises(ValueError, match=name):
        solve_rest_to_rest(RestToRestProblem(**arguments), **options)


def test_bad_joint_parameters_raise_value_error():
    with pytest.raises(ValueError, match="k"):
        solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=-1.0), 1.0))
    with pytest.raises(ValueError, match="joint"):
        RestToRestProblem("not a joint", 1.0)  # type: ignore[arg-type]


# ---------------------------------------------------------------------- the result object
def test_sample_starts_and_ends_at_rest_and_control_is_bang_bang():
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=1.0), 10.0))
    _, x, u = solution.sample(1001)
    assert_allclose(x[0], 0.0, atol=0)
    assert_allclose(x[-1], [10.0, 0, 0, 0], atol=1e-9)
    assert set(np.unique(u[:-1])) == {-1.0, 1.0}
    assert_allclose(solution.fun, solution.final_time)
    # After t_f the joint stays at rest at the target.
    _, after, _ = solution.sample([solution.final_time + 1.0])
    assert_allclose(after[0], [10.0, 0, 0, 0], atol=1e-9)


def test_env_actions_are_the_step_means_of_the_control():
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=2.0), 10.0))
    dt = 0.05
    actions = solution.env_actions(dt)
    assert actions.dtype == np.float32 and actions.shape == (math.ceil(solution.final_time / dt), 1)
    fine = np.linspace(0, dt, 2001)
    for step in (0, 10, int(solution.diagnostics.switching_times[0] / dt)):
        assert_allclose(actions[step, 0], np.trapezoid(solution.control(step * dt + fine), fine) / dt, atol=2e-3)


def test_open_loop_policy_reaches_the_goal_box_in_the_env():
    """At a fine step the continuous optimum, executed as step means, ends in the env's goal box."""
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=0.5), 10.0))
    env = ViscoElasticRestToRestEnv(case="A", dt=0.005)
    env.reset(seed=0)
    terminated = False
    steps = 0
    for action in solution.env_actions(0.005):
        _, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    assert terminated
    # The 1 % box lets it in a little before t_f* (the discrete optimum is earlier still).
    assert 0.95 * solution.final_time <= info["time"] <= solution.final_time + 0.005


# ---------------------------------------------------------------------- against the direct method (LP)
@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_paper_cases_agree_with_the_lp_on_a_fine_grid(case):
    task = make_rest_to_rest_task(case, dt=0.01, tolerance=1e-4)
    solution = solve_rest_to_rest(RestToRestProblem(task.joint, task.target))
    discrete = solve_discrete_rest_to_rest(lp_problem(task))
    assert discrete.success
    # The LP's resolution is dt; the 1e-4 box lets it arrive at most a fraction of a step early.
    assert abs(discrete.final_time - solution.final_time) <= 2 * task.dt


def random_joint(rng: np.random.Generator) -> tuple[ViscoElasticJoint, float]:
    joint = ViscoElasticJoint(
        m=10 ** rng.uniform(-1, 1),
        b=10 ** rng.uniform(-1, 1),
        k=10 ** rng.uniform(-1, 1),
        d=0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-1.5, 1),
        u_max=10 ** rng.uniform(-0.5, 0.5),
    )
    return joint, float(10 ** rng.uniform(-1, 1) * rng.choice([-1, 1]))


@pytest.mark.parametrize("seed", range(4))
def test_random_parameters_agree_with_the_lp(seed):
    joint, target = random_joint(np.random.default_rng(seed))
    solution = solve_rest_to_rest(RestToRestProblem(joint, target))
    assert solution.success and solution.diagnostics.certified, solution.message
    dt = solution.final_time / 400
    task = make_rest_to_rest_task(
        m=joint.m, b=joint.b, k=joint.k, d=joint.d, u_max=joint.u_max, target=target, dt=dt, tolerance=1e-5
    )
    discrete = solve_discrete_rest_to_rest(lp_problem(task))
    assert discrete.success
    assert abs(discrete.final_time - solution.final_time) <= 3 * dt, (discrete.final_time, solution.final_time)


# ---------------------------------------------------------------------- property-based: certified or says so
joints = st.builds(
    lambda m, b, k, ratio, u_max, target, sign: (
        ViscoElasticJoint(m=m, b=b, k=k, d=ratio * 2.0 * math.sqrt(k * m * b / (m + b)), u_max=u_max),
        sign * target,
    ),
    m=st.floats(0.03, 30.0),
    b=st.floats(0.03, 30.0),
    k=st.floats(0.03, 30.0),
    # Damping ratio zeta / omega from 0 (elastic) to 30 (strongly overdamped); exactly 0 often.
    ratio=st.one_of(st.just(0.0), st.floats(0.0, 1.0), st.floats(1.0, 30.0)),
    u_max=st.floats(0.1, 10.0),
    target=st.floats(1e-3, 1e3),
    sign=st.sampled_from([-1.0, 1.0]),
)


def check_answer(joint: ViscoElasticJoint, target: float) -> None:
    solution = solve_rest_to_rest(RestToRestProblem(joint, target))
    if not solution.success:
        assert not solution.diagnostics.certified
        assert solution.message.startswith("no certified solution")
        pytest.fail(f"failed: {joint}, target={target}: {solution.message}")
    assert solution.diagnostics.certified
    assert solution.diagnostics.residual <= 1e-9
    assert solution.final_time >= joint.rigid_body_time(target) * (1 - 1e-12)
    assert np.all(np.diff(np.concatenate([[0.0], solution.diagnostics.switching_times, [solution.final_time]])) > 0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(joints)
def test_every_answer_is_certified(case):
    check_answer(*case)


wide_joints = st.builds(
    lambda m, b, k, ratio, u_max, target, sign: (
        ViscoElasticJoint(m=m, b=b, k=k, d=ratio * 2.0 * math.sqrt(k * m * b / (m + b)), u_max=u_max),
        sign * target,
    ),
    m=st.floats(0.03, 30.0),
    b=st.floats(0.03, 30.0),
    k=st.floats(0.03, 30.0),
    ratio=st.one_of(st.just(0.0), st.floats(0.0, 1.0), st.floats(1.0, 1000.0)),
    u_max=st.floats(0.1, 10.0),
    target=st.floats(1e-3, 1e3),
    sign=st.sampled_from([-1.0, 1.0]),
)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(wide_joints)
def test_every_answer_is_certified_large_sweep(case):
    check_answer(*case)


# ---------------------------------------------------------------------- the command line
def test_cli_solve_prints_one_json_object(capsys):
    import json

    from experiments.cli import main

    status = main(["solve", "rest-to-rest", "--m", "0.5", "--b", "0.5", "--k", "0.5", "--d", "1", "--rf", "10", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert status == 0
    for key in ("final_time", "switching_times", "control_signs", "certified", "residual", "success", "message"):
        assert key in out
    assert round(out["final_time"], 4) == 9.2474 and out["certified"] and out["success"]
    assert out["control_signs"] == [1.0, -1.0, 1.0, -1.0] and len(out["switching_times"]) == 3


def test_cli_solve_with_dt_adds_the_discrete_optimum(capsys):
    import json

    from experiments.cli import main

    assert main(["solve", "rest-to-rest", "--case", "C", "--dt", "0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    task = make_rest_to_rest_task("C", dt=0.05)
    assert out["discrete_steps"] == solve_discrete_rest_to_rest(lp_problem(task)).diagnostics.steps
    assert out["discrete_final_time"] == pytest.approx(out["discrete_steps"] * 0.05)
    # Explicit parameters override the preset; --u-max scales time by 1/sqrt(u_max).
    assert main(["solve", "rest-to-rest", "--case", "C", "--k", "0.5", "--u-max", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["parameters"]["k"] == 0.5 and out["parameters"]["u_max"] == 4.0
    expected = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=0.5, u_max=4.0), 10.0)).final_time
    assert out["final_time"] == pytest.approx(expected)


def test_cli_solve_text_summary(capsys):
    from experiments.cli import main

    assert main(["solve", "rest-to-rest", "--case", "B", "--rf", "-3"]) == 0
    text = capsys.readouterr().out
    assert "t_f* =" in text and "certified: True" in text and "-1 +1 -1 +1" in text


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        (["--m", "-1"], "m"),
        (["--rf", "0"], "--rf"),
        (["--d", "-0.1"], "d"),
        (["--dt", "0"], "dt"),
        (["--tolerance", "2"], "tolerance"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(capsys, arguments, name):
    from experiments.cli import main

    assert main(["solve", "rest-to-rest", *arguments, "--json"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ejgym: error:") and name in lines[0]
    assert captured.out == ""


def test_cli_bench_reports_both_methods(capsys):
    import json

    from experiments.cli import main

    assert main(["bench", "rest-to-rest", "--repeats", "2", "--lp-repeats", "1", "--lp-dt", "0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["cases"]) == {"A", "B", "C"}
    for row in out["cases"].values():
        assert row["semi_analytic"]["certified"] and row["lp_over_semi_analytic"] > 0
        assert abs(row["lp"]["error_in_steps"]) <= 2
    assert "casadi" not in out  # no placeholder for a method that is not benchmarked


def test_lightly_damped_joint_near_the_matched_motion_has_five_switchings():
    """Two ultra-short pulse pairs around t_f/7 and 6 t_f/7 correct the single switching for a little damping."""
    joint = ViscoElasticJoint(m=1.0, b=1.0, k=math.pi**2 * (1 + 1e-7), d=1e-3)
    solution = solve_rest_to_rest(RestToRestProblem(joint, 1.0))
    assert solution.success and solution.diagnostics.certified, solution.message
    assert solution.diagnostics.switching_times.size == 5
    assert_allclose(solution.diagnostics.switching_times[2], solution.final_time / 2, rtol=1e-6)
    # The single switching misses the target by far more than the tolerance here.
    x = expm_final_state(joint, [0.0, math.sqrt(2)], [1.0, -1.0], 2 * math.sqrt(2))
    assert np.max(np.abs(x - [1, 0, 0, 0]) / scales(joint, 1.0)) > 1e-7
    check_certificate_independently(solution, grid_points=200001)


def test_strongly_overdamped_joint_is_followed_by_continuation():
    """Damping ratio ~1000: the exact optimum is a long motion (t_f ~ 35 T) that cancels the spring's creep."""
    joint = ViscoElasticJoint(m=1.0, b=1.0, k=1.0, d=1401.4856403117374)
    solution = solve_rest_to_rest(RestToRestProblem(joint, -0.5))
    assert solution.success and solution.diagnostics.certified, solution.message
    assert solution.diagnostics.switching_times.size == 3 and solution.final_time > 20 * math.sqrt(2 * 0.5)
    check_certificate_independently(solution)


def test_a_solver_whose_certificates_all_fail_says_so(monkeypatch):
    """If no candidate certifies, the answer is success=False, never an uncertified 'certified' one."""
    from optimal.rest_to_rest import certificate, solver
    from optimal.rest_to_rest.certificate import Verdict

    def never(joint, candidate, costate):
        return Verdict(False, -math.inf, 0.0, np.zeros(candidate.times.size), "forced failure")

    monkeypatch.setattr(certificate, "certify", never)
    monkeypatch.setattr(solver, "lp_guess", lambda problem, per_horizon=300: None)
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=2.0), 10.0))
    assert not solution.success and not solution.diagnostics.certified
    assert solution.message.startswith("no certified solution found") and "forced failure" in solution.message
    assert solution.diagnostics.structure.startswith("failed")
    # What it returns is the rigid-body bang-bang: a lower bound on t_f, labelled as such.
    assert solution.final_time == pytest.approx(ViscoElasticJoint(k=2.0).rigid_body_time(10.0))
