"""The indirect method of seed 001 for the VSA: closed forms, the time of eq. (18), the costate, and the optimum.

References are independent of the code under test: closed forms against ``scipy.integrate.quad`` of
the defining integrals written here; the time of eq. (18) and the costate against the shared
model's ``propagate``; the optimum against the direct method of :mod:`optimal.vsa.direct` (which
uses neither the costate nor eq. (18)) and against the environment.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy import integrate, special

from envs.models.vsa import CallableSpring, PowerSpring, VariableStiffnessJoint, cubic_spring, linear_spring
from optimal.vsa import IndirectSolver, PumpingProblem, optimal_curve, preset_joint, solve_indirect
from optimal.vsa.costate import (
    CubicKernel,
    LinearKernel,
    PowerKernel,
    QuadratureKernel,
    arc_costate,
    costate_on_arc,
    kernel_for,
    offset_after_turning_point,
    offset_after_turning_switch,
    ratio_after_interior_switch,
    ratio_after_zero_crossing,
    slope_after_interior_switch,
    slope_after_zero_crossing,
)
from optimal.vsa.direct import direct_curve, final_states, solve_direct

INTERIOR = np.array([-0.999, -0.93, -0.5, -0.05, 0.001, 0.1, 0.37, 0.74, 0.76, 0.9, 0.99, 0.999])


# ---------------------------------------------------------------------- references written from the definitions
# Each takes the kinetic fraction q(xi) = 1 - p(xi) = s(xi)^2, written by the caller without cancellation near
# xi = 1, and p'(xi) = phi_max tau(phi_max xi) / E.
def reference_integral(q, x):
    """I(x) = int_0^x q^(-3/2) dxi, eq. (26), by adaptive quadrature on dyadic pieces towards 1."""
    sign, x = math.copysign(1.0, x), abs(x)
    edges = [0.0]
    while edges[-1] < x:
        edges.append(min(x, 1.0 - 0.5 * (1.0 - edges[-1])) if edges[-1] >= 0.5 else min(x, 0.5))
    total = sum(
        integrate.quad(lambda xi: q(xi) ** -1.5, low, high, epsabs=0.0, epsrel=1e-13)[0]
        for low, high in itertools.pairwise(edges)
    )
    return sign * total


def reference_phase(q, x, dp=None):
    """Theta(x) = int_0^x q^(-1/2): eq. (18) in units of phi_max / phi_dot_max.

    At x = 1, q(xi) / (1 - xi) (which tends to p'(1)) is integrated against the weight (1 - xi)^(-1/2).
    """
    sign = math.copysign(1.0, x)
    if abs(x) == 1.0:

        def smooth(xi):
            return (q(xi) / (1.0 - xi) if xi < 1.0 else dp(1.0)) ** -0.5

        return sign * integrate.quad(smooth, 0.0, 1.0, weight="alg", wvar=(0.0, -0.5), epsabs=0.0, epsrel=1e-13)[0]
    return sign * integrate.quad(lambda xi: q(xi) ** -0.5, 0.0, abs(x), epsabs=0.0, epsrel=1e-13, limit=500)[0]


def reference_rate(q, dp, x):
    """C(x) = I(x) - 2 / (p'(x) s(x)), the definition in eq. (28)."""
    return reference_integral(q, x) - 2.0 / (dp(x) * math.sqrt(q(x)))


def reference_delta(q, dp):
    """Delta = 2 lim_{x -> 1} C(x), extrapolated from C(1 - h) = Delta/2 + c1 h^(1/2) + c2 h + c3 h^(3/2) + O(h^2).

    Accurate to about 1e-7 absolute: C(1 - 1e-6) = I - 2/(p's) cancels three digits of I ~ 1e3, and the
    extrapolation amplifies the quadrature's 1e-13 relative error (DELTA_ACCURACY).
    """
    steps = np.array([1e-6, 4e-6, 1.6e-5, 6.4e-5])
    values = [reference_rate(q, dp, 1.0 - h) for h in steps]
    basis = np.stack([np.ones(4), np.sqrt(steps), steps, steps**1.5], axis=1)
    return 2.0 * np.linalg.solve(basis, values)[0]


DELTA_ACCURACY = 2e-7


def power(n):
    """q = 1 - |xi|^(n+1) = (1 - |xi|)(1 + |xi| + ... + |xi|^n) and p' = (n+1) xi^n."""
    return (lambda xi: (1.0 - abs(xi)) * sum(abs(xi) ** k for k in range(n + 1))), (lambda xi: (n + 1) * xi**n)


# ---------------------------------------------------------------------- closed forms of Table 1 against quadrature
@pytest.mark.parametrize(("kernel", "n"), [(LinearKernel(), 1), (CubicKernel(), 3), (PowerKernel(3), 3), (PowerKernel(5), 5)])
def test_closed_forms_match_quadrature_of_their_definitions(kernel, n):
    q, dp = power(n)
    for x in INTERIOR:
        assert_allclose(kernel.kinetic_fraction(x), q(x), rtol=1e-14)
        assert_allclose(kernel.integral(x), reference_integral(q, x), rtol=1e-11)
        assert_allclose(kernel.scaled_integral(x), math.sqrt(q(x)) * reference_integral(q, x), rtol=1e-11, atol=1e-14)
        assert_allclose(kernel.phase(x), reference_phase(q, x), rtol=1e-12)
        assert_allclose(kernel.rate_function(x), reference_rate(q, dp, x), rtol=1e-10, atol=1e-10)
    assert_allclose(kernel.phase(1.0), reference_phase(q, 1.0, dp), rtol=1e-12)
    assert_allclose(kernel.phase(-1.0), -reference_phase(q, 1.0, dp), rtol=1e-12)
    assert_allclose(kernel.turning_jump(), reference_delta(q, dp), rtol=0, atol=DELTA_ACCURACY)


@pytest.mark.parametrize(("kernel", "n"), [(LinearKernel(), 1), (CubicKernel(), 3), (PowerKernel(5), 5), (PowerKernel(7), 7)])
def test_closed_forms_match_the_solvers_adaptive_quadrature(kernel, n):
    """The closed forms against QuadratureKernel(method="adaptive") of the same profile (any amplitude)."""
    quadrature = QuadratureKernel(PowerSpring(3.0, n), method="adaptive")
    x = np.array([-0.99, -0.4, 0.02, 0.5, 0.8, 0.999])
    for name in ("kinetic_fraction", "scaled_integral", "rate_function", "phase"):
        assert_allclose(getattr(kernel, name)(x), getattr(quadrature, name)(x, 1.7), rtol=1e-12, atol=1e-13)
    assert_allclose(kernel.turning_jump(), quadrature.turning_jump(1.7), rtol=1e-12, atol=1e-13)
    assert_allclose(kernel.quarter(), quadrature.quarter(1.7), rtol=1e-13)


def test_table_1_entries_written_out_independently():
    x = np.array([0.2, 0.55, 0.8, 0.97])
    # linear: I = x / sqrt(1 - x^2), C = -sqrt(1 - x^2) / x
    assert_allclose(LinearKernel().integral(x), x / np.sqrt(1 - x**2), rtol=1e-14)
    assert_allclose(LinearKernel().rate_function(x), -np.sqrt(1 - x**2) / x, rtol=1e-14)
    # cubic: I = (x / sqrt(1 - x^4) + F(x; j)) / 2 with F = ellipkinc(arcsin x, -1)
    elliptic = special.ellipkinc(np.arcsin(x), -1.0)
    assert_allclose(CubicKernel().integral(x), 0.5 * (x / np.sqrt(1 - x**4) + elliptic), rtol=1e-14)
    # quintic: I = x 2F1(1, -1/3; 7/6; x^6) / sqrt(1 - x^6)
    assert_allclose(PowerKernel(5).integral(x), x * special.hyp2f1(1, -1 / 3, 7 / 6, x**6) / np.sqrt(1 - x**6), rtol=1e-13)
    quintic_c = (3 * x**6 * special.hyp2f1(1, -1 / 3, 7 / 6, x**6) - 1) / (3 * x**5 * np.sqrt(1 - x**6))
    assert_allclose(PowerKernel(5).rate_function(x), quintic_c, rtol=1e-12)
    # Delta: 0, F(1; j) = K(-1), sqrt(3) pi^2 2^(8/3) / (27 Gamma(2/3)^3)
    assert LinearKernel().turning_jump() == 0.0
    assert_allclose(CubicKernel().turning_jump(), special.ellipk(-1.0), rtol=1e-14)
    quintic_delta = math.sqrt(3) * math.pi**2 / 27 * 2 ** (8 / 3) / special.gamma(2 / 3) ** 3
    assert_allclose(PowerKernel(5).turning_jump(), quintic_delta, rtol=1e-14)


def test_table_1_cubic_c_disagrees_with_eq_28_inside_and_agrees_at_the_turning_point():
    q, dp = power(3)
    kernel = CubicKernel()

    def table(x):
        return (special.ellipkinc(math.asin(x), -1.0) - math.sqrt(1 - x**4)) / (2 * x**3)

    for x in (0.3, 0.6, 0.9):
        definition = reference_rate(q, dp, x)
        assert_allclose(kernel.rate_function(x), definition, rtol=1e-11)
        assert abs(table(x) - definition) > 0.1 * abs(definition)
    # Delta = 2 lim C: the table's entry and (28) meet at 1, both at F(1; j)
    assert_allclose(2 * table(1 - 1e-12), special.ellipk(-1.0), rtol=1e-5)
    assert_allclose(2 * kernel.rate_function(1 - 1e-12), special.ellipk(-1.0), rtol=1e-5)


@pytest.mark.parametrize("method", ["adaptive", "gauss"])
def test_quadrature_kernel_for_a_general_profile(method):
    """A hardening profile whose normalised functions depend on the amplitude."""
    profile = CallableSpring(lambda q: 2 * q + np.sinh(q), lambda q: q**2 + np.cosh(q) - 1, lambda q: 2 + np.cosh(q))
    kernel = QuadratureKernel(profile, method=method)
    for amplitude in (0.3, 2.0, 6.0):
        energy = amplitude**2 + math.cosh(amplitude) - 1

        def q(xi, amplitude=amplitude, energy=energy):
            # (V(A) - V(A xi)) / E with cosh(A) - cosh(A xi) = 2 sinh(A (1 + xi) / 2) sinh(A (1 - xi) / 2)
            xi = abs(xi)
            difference = 2 * math.sinh(amplitude * (1 + xi) / 2) * math.sinh(amplitude * (1 - xi) / 2)
            return (amplitude**2 * (1 - xi) * (1 + xi) + difference) / energy

        def dp(xi, amplitude=amplitude, energy=energy):
            return amplitude * (2 * amplitude * xi + math.sinh(amplitude * xi)) / energy

        for x in (-0.9, 0.05, 0.5, 0.8, 0.99):
            assert_allclose(kernel.kinetic_fraction(x, amplitude), q(x), rtol=1e-13)
            assert_allclose(kernel.integral(x, amplitude), reference_integral(q, x), rtol=1e-11)
            assert_allclose(kernel.phase(x, amplitude), reference_phase(q, x), rtol=1e-12)
            assert_allclose(kernel.rate_function(x, amplitude), reference_rate(q, dp, x), rtol=1e-10, atol=1e-10)
        assert_allclose(kernel.phase(1.0, amplitude), reference_phase(q, 1.0, dp), rtol=1e-12)
        assert_allclose(kernel.turning_jump(amplitude), reference_delta(q, dp), rtol=0, atol=DELTA_ACCURACY)
    assert_allclose(kernel_for(cubic_spring(3.0)).turning_jump(), special.ellipk(-1.0), rtol=1e-14)


@pytest.mark.parametrize("kernel", [LinearKernel(), CubicKernel(), PowerKernel(5)])
@pytest.mark.parametrize("speed", [0.5, 1e-2, 1e-5, 1e-9])
def test_forms_in_the_speed_are_precise_next_to_the_turning_point(kernel, speed):
    """Theta, I, C and the inverses from (x, s), s = |phi_dot|/phi_dot_max, against 50-digit quadrature.

    Next to a turning point 1 - x is known to one ulp while Theta, I and C vary like sqrt(1 - x):
    the walk depends on these forms there (the limit lambda'_20 -> 0).
    """
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    n = kernel.exponent
    s = mp.mpf(speed)
    x = (1 - s**2) ** (mp.mpf(1) / (n + 1))
    points = [mp.mpf(0)] + [1 - (1 - x) * 2**k for k in range(80, 0, -1) if 1 - (1 - x) * 2**k > 0] + [x]
    phase = mp.quad(lambda xi: (1 - xi ** (n + 1)) ** -0.5, points)
    integral = mp.quad(lambda xi: (1 - xi ** (n + 1)) ** -1.5, points)
    rate = integral - 2 / ((n + 1) * x**n * s)
    x_float = np.array(float(x))
    assert_allclose(kernel.phase_at(x_float, speed), float(phase), rtol=1e-14)
    assert_allclose(kernel.integral_at(x_float, speed), float(integral), rtol=1e-14)
    assert_allclose(kernel.rate_at(x_float, speed), float(rate), rtol=0, atol=1e-14)
    x_back, speed_back = kernel.integral_inverse_at(np.array(float(integral)))
    assert_allclose(speed_back, speed, rtol=1e-14)
    assert_allclose(x_back, float(x), rtol=1e-15)
    # near the turning point C = Delta/2 - c s + ... with c = 4n/(n+1)^2 <= 1 (0 for linear: C = -s/x): s follows
    # from C to about delta C / c, with C itself good to ~1e-15 absolute (hypergeometric series)
    x_back, speed_back = kernel.rate_inverse_at(np.array(float(rate)), 1.0)
    assert_allclose(speed_back, speed, rtol=1e-14, atol=2e-15)


@pytest.mark.parametrize("kernel", [LinearKernel(), CubicKernel(), PowerKernel(5), QuadratureKernel(PowerSpring(1.0, 7))])
def test_inverse_functions(kernel):
    x = np.array([-0.995, -0.4, 0.02, 0.3, 0.8, 0.9999])
    assert_allclose(kernel.integral_inverse(kernel.integral(x)), x, rtol=1e-12, atol=1e-13)
    assert_allclose(kernel.integral_inverse(np.array([np.inf, -np.inf])), [1.0, -1.0])
    values = kernel.rate_function(x)
    assert_allclose(kernel.rate_function_inverse(values, np.sign(x)), x, rtol=1e-10)
    half = 0.5 * float(kernel.turning_jump())
    assert np.isnan(kernel.rate_function_inverse(half + 0.1, 1.0))  # C < Delta/2 on (0, 1]


# ---------------------------------------------------------------------- eq. (18) against the model
@pytest.mark.parametrize(
    "joint",
    [
        VariableStiffnessJoint(1.3, linear_spring(2.0), linear_spring(8.0)),
        VariableStiffnessJoint(0.6, cubic_spring(4.0), cubic_spring(16.0)),
        VariableStiffnessJoint(1.0, PowerSpring(1.0, 5), PowerSpring(3.0, 5), rtol=1e-12),
        VariableStiffnessJoint(
            0.8,
            CallableSpring(lambda q: q + 0.5 * q**3, lambda q: q**2 / 2 + q**4 / 8, lambda q: 1 + 1.5 * q**2),
            CallableSpring(lambda q: 4 * q + 2 * q**3, lambda q: 2 * q**2 + q**4 / 2, lambda q: 4 + 6 * q**2),
            rtol=1e-12,
        ),
    ],
)
def test_time_of_eq_18_agrees_with_the_model(joint):
    """Deflection x_a -> x_b at constant u takes (phi_max / phi_dot_max)(Theta(x_b) - Theta(x_a)): the model lands on x_b."""
    rng = np.random.default_rng(3)
    for u, profile in ((-1.0, joint.soft), (1.0, joint.stiff)):
        kernel = kernel_for(profile)
        for energy in (0.2, 3.0):
            amplitude = float(profile.amplitude(energy))
            speed = math.sqrt(2 * energy / joint.inertia)
            scale = amplitude / speed
            start, end = np.sort(rng.uniform(-1, 1, size=2))
            rate = speed * math.sqrt(float(kernel.kinetic_fraction(start, amplitude)))
            duration = scale * float(kernel.phase(end, amplitude) - kernel.phase(start, amplitude))
            state = joint.propagate(np.array([start * amplitude, rate]), u, duration)
            assert_allclose(state[0], end * amplitude, rtol=1e-9, atol=1e-11 * amplitude)
            # a quarter period from the zero crossing ends at the turning point, at rest
            quarter = scale * float(kernel.quarter(amplitude))
            state = joint.propagate(np.array([0.0, speed]), u, quarter)
            assert_allclose(state, [amplitude, 0.0], atol=1e-9 * max(amplitude, speed))


# ---------------------------------------------------------------------- the costate: jumps and the variational equation
def test_jump_formulas_32_to_40_preserve_lambda_2_and_its_rate():
    """The paper's jumps equal continuity of lambda_2 and d lambda_2 / dt (re-derived with eq. (26), (28))."""
    joint = VariableStiffnessJoint(1.7, cubic_spring(3.0), cubic_spring(11.0))
    kernel = CubicKernel()
    rng = np.random.default_rng(8)

    def arc(profile, energy):
        amplitude = float(profile.amplitude(energy))
        return amplitude, math.sqrt(2 * energy / joint.inertia)

    for _ in range(20):
        energy = rng.uniform(0.1, 5.0)
        offset, slope = rng.normal(size=2)
        direction = rng.choice([-1.0, 1.0])
        # interior switching soft -> stiff at a zero of lambda_2 (32), (37), (38)
        amplitude, speed = arc(joint.soft, energy)
        zero = float(kernel.integral_inverse(-offset / slope))
        deflection = zero * amplitude
        kinetic = energy * float(kernel.kinetic_fraction(zero))
        energy_after = kinetic + float(joint.stiff.potential(deflection))
        amplitude_after, speed_after = arc(joint.stiff, energy_after)
        x_after = deflection / amplitude_after
        slope_after = slope_after_interior_switch(slope, amplitude, amplitude_after, energy, energy_after)
        offset_after = slope_after * ratio_after_interior_switch(kernel, x_after)
        before = costate_on_arc(kernel, zero, direction, offset, slope)
        after = costate_on_arc(kernel, x_after, direction, offset_after, slope_after)
        assert abs(before[0]) < 1e-12 and abs(after[0]) < 1e-12
        assert_allclose(speed_after / amplitude_after * after[1], speed / amplitude * before[1], rtol=1e-10)
        # switching at the zero crossing (33)-(35)
        amplitude_after, _ = arc(joint.stiff, energy)
        slope_after = slope_after_zero_crossing(slope, amplitude, amplitude_after)
        assert_allclose(ratio_after_zero_crossing(offset / slope, amplitude, amplitude_after), offset / slope_after)
        before = costate_on_arc(kernel, 0.0, direction, offset, slope)
        after = costate_on_arc(kernel, 0.0, direction, offset, slope_after)
        assert_allclose(after[0], before[0])
        assert_allclose(speed / amplitude_after * after[1], speed / amplitude * before[1], rtol=1e-12)
        # turning point without switching (27), (29): lambda_2 and its rate continuous while sgn(phi_dot) flips
        side = rng.choice([-1.0, 1.0])
        new_offset = offset_after_turning_point(offset, slope, float(kernel.turning_jump()), side)
        before = costate_on_arc(kernel, side, side, offset, slope)
        after = costate_on_arc(kernel, side, -side, new_offset, slope)
        assert_allclose(after, before, rtol=1e-12, atol=1e-12)
        # switching at the turning point when lambda'_20 = 0 (39), (40)
        energy_after = float(joint.stiff.potential(amplitude))
        _, speed_after = arc(joint.stiff, energy_after)
        new_offset = offset_after_turning_switch(
            offset, energy, energy_after, float(joint.soft.torque(amplitude)), float(joint.stiff.torque(amplitude))
        )
        before = costate_on_arc(kernel, side, side, offset, 0.0)
        after = costate_on_arc(kernel, side, -side, new_offset, 0.0)
        assert_allclose(speed_after / amplitude * after[1], speed / amplitude * before[1], rtol=1e-12)
        # arc_costate inverts costate_on_arc anywhere on the closed interval
        for x in (-1.0, -0.7, 0.0, 0.4, 0.9, 1.0):
            values = costate_on_arc(kernel, x, direction, offset, slope)
            assert_allclose(arc_costate(kernel, x, direction, *values), (offset, slope), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    ("spring", "objective", "final_time"),
    [("linear", "deflection", 4.0), ("cubic", "deflection", 3.0), ("cubic", "link_velocity", 3.0)],
)
def test_costate_is_the_variational_solution_of_the_model(spring, objective, final_time):
    """lambda_2(t) solves eq. (10), the variational equation of the motion for the fixed switching schedule.

    So perturbing the initial state by eps (lambda_2(0), lambda_1(0)) and re-simulating the optimal
    schedule with the model must move phi by eps lambda_2(t): zero at every interior switching and
    at T (deflection), or with zero rate at T (link velocity).
    """
    joint = preset_joint(spring)
    solver = IndirectSolver(joint, (0.0, 1.0), objective)
    solution = solver.solve(final_time)
    assert solution.success
    psi = solution.diagnostics.costate_angle
    direction = np.array([math.sin(psi), math.cos(psi) / solver.walk.time_scale])
    eps = 1e-6
    edges = (0.0, *solution.switching_times, final_time)

    def simulate(start):
        states = [np.asarray(start, dtype=float)]
        for sign, low, high in zip(solution.control_signs, edges[:-1], edges[1:], strict=True):
            states.append(joint.propagate(states[-1], float(sign), high - low))
        return np.array(states)

    plus, minus = simulate(np.array([0.0, 1.0]) + eps * direction), simulate(np.array([0.0, 1.0]) - eps * direction)
    variation = (plus - minus) / (2 * eps)  # (delta phi, delta phi_dot) = (lambda_2, lambda_1) at every edge
    scale = np.max(np.abs(variation[:, 0]))
    nominal = simulate(np.array([0.0, 1.0]))
    assert_allclose(nominal[-1], [solution.final_deflection, solution.final_rate], rtol=1e-12, atol=1e-12)
    for k, t in enumerate(solution.switching_times, start=1):
        at_zero_crossing = abs(nominal[k, 0]) < 1e-6 * np.max(np.abs(nominal[:, 0]))
        if not at_zero_crossing:
            assert abs(variation[k, 0]) < 1e-6 * scale, f"lambda_2 should vanish at the interior switching t = {t}"
        else:
            assert abs(variation[k, 0]) > 1e-3 * scale, "at a switching at phi = 0, lambda_2 is not zero"
    if objective == "deflection":
        assert abs(variation[-1, 0]) < 1e-6 * scale
    else:
        assert abs(variation[-1, 1]) < 1e-6 * np.max(np.abs(variation[:, 1]))


# ---------------------------------------------------------------------- the optimum: analytic cases
def test_short_horizon_optimum_is_the_soft_spring():
    """Before the soft quarter period nothing beats staying soft: phi(T) = sin(omega_1 T) / omega_1 (linear)."""
    joint = preset_joint("linear")
    for final_time in (0.1, 0.5, 1.0):
        solution = solve_indirect(PumpingProblem(joint, final_time))
        assert solution.success and solution.switching_times == () and solution.control_signs == (-1,)
        assert_allclose(solution.max_deflection, math.sin(math.sqrt(2) * final_time) / math.sqrt(2), rtol=1e-13)
        assert_allclose(solution.potential_energy_soft, solution.max_deflection**2, rtol=1e-13)
        assert_allclose(solution.potential_energy_stiff, 4 * solution.max_deflection**2, rtol=1e-13)


def test_linear_switchings_repeat_at_the_same_normalised_deflection():
    """Sect. 4.4 for linear springs (Fig. 7, left): every non-zero switching happens at the same |x_bar|, and
    r changes as r' = sqrt(k'/k) r at the switchings and flips sign at the turning points (Delta = 0)."""
    stiffness = {-1: 2.0, 1: 8.0}
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 4.0))
    arcs = solution.diagnostics.arcs
    interior = [abs(arc.end_normalised) for arc in arcs if arc.control == -1 and 0 < abs(arc.end_normalised) < 1]
    assert len(interior) == 3  # two switchings and the end point
    assert_allclose(interior, interior[0], rtol=1e-12)
    for before, after in itertools.pairwise(arcs):
        if after.control != before.control:
            assert_allclose(
                after.ratio, math.sqrt(stiffness[after.control] / stiffness[before.control]) * before.ratio, rtol=1e-12
            )
        else:
            assert abs(before.end_normalised) == 1.0
            assert_allclose(after.ratio, -before.ratio, rtol=1e-12)


# ---------------------------------------------------------------------- indirect against direct
GRID = {"linear": (0.7, 1.9, 3.3), "cubic": (1.3, 2.6)}


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_indirect_equals_direct_on_a_small_grid(spring):
    joint = preset_joint(spring)
    curve = optimal_curve(joint, GRID[spring])
    for final_time, value in zip(GRID[spring], curve.objective_values, strict=True):
        direct = solve_direct(PumpingProblem(joint, final_time), random_starts=200, polish=2, seed=1)
        assert_allclose(direct.max_deflection, value, rtol=1e-6)
        indirect = solve_indirect(PumpingProblem(joint, final_time))
        assert_allclose(indirect.max_deflection, value, rtol=1e-12)


@pytest.mark.parametrize(("spring", "final_time"), [("linear", 1.0), ("cubic", 2.0)])
def test_throwing_task_indirect_equals_direct(spring, final_time):
    problem = PumpingProblem(preset_joint(spring), final_time, objective="link_velocity")
    indirect = solve_indirect(problem)
    direct = solve_direct(problem, random_starts=200, polish=2, seed=2)
    assert indirect.success
    assert_allclose(direct.max_link_velocity, indirect.max_link_velocity, rtol=1e-6)


REGRESSIONS = [
    # (spring, objective, inertia, soft constant, stiff / soft, T): cases a randomised campaign once failed on.
    # T just below the soft quarter period: the root lies next to a candidate just after T.
    ("linear", "deflection", 4.0342084584337785, 2.3679971639843425, 5.0960615237714215, 2.0363716489797032),
    ("linear", "deflection", 2.489715728335564, 0.7051583129441106, 3.3712104718269615, 2.943854585108706),
    # very short horizons: the candidate sits next to a label boundary of psi_0
    ("cubic", "link_velocity", 1.9552523328386577, 1.3287049759036673, 5.257196610559129, 0.05636544562947628),
    ("cubic", "link_velocity", 1.1712622301727988, 4.0541875348635354, 4.51636799417023, 0.0704937503745212),
    # zeros of lambda_2 next to a turning point, within rounding (lambda'_20 -> 0)
    ("cubic", "link_velocity", 0.2080627525012238, 1.1409319288570714, 7.7886733139613185, 2.266739866777484),
    ("cubic", "link_velocity", 4.239068989629945, 2.933688078338161, 7.747514404692987, 2.667613470903729),
    ("cubic", "link_velocity", 2.8080977288234474, 2.0418047015544287, 2.66911653888718, 2.598038957590448),
    # the root lies between a valid node and one where the candidate is already invalid (its phi passed 0)
    ("cubic", "deflection", 0.7634650714886604, 1.3400249973667435, 5.570049092895716, 2.3426813951417347,
     (-1.2591583198303653, -0.036400349469754546)),
]  # fmt: skip


@pytest.mark.parametrize("case", REGRESSIONS)
def test_regressions_agree_with_the_direct_method(case):
    spring, objective, inertia, k_soft, ratio, final_time, *state = case
    initial_state = state[0] if state else (0.0, 1.0)
    joint = preset_joint(spring, k_soft, k_soft * ratio, inertia)
    problem = PumpingProblem(joint, final_time, initial_state, objective)
    indirect = solve_indirect(problem)
    direct = solve_direct(problem, random_starts=100, polish=2, seed=3)
    assert indirect.success, indirect.message
    assert_allclose(direct.objective_value, indirect.objective_value, rtol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_indirect_equals_direct_on_the_fig_6_grid(spring, objective):
    """40 final times on (0, 4]: the direct method with continuation never beats the indirect one."""
    joint = preset_joint(spring)
    grid = np.linspace(0.1, 4.0, 40)
    indirect = optimal_curve(joint, grid, objective=objective)
    direct = direct_curve(joint, grid, objective=objective)
    assert np.all(indirect.success)
    relative = (direct.objective_values - indirect.objective_values) / indirect.objective_values
    assert np.all(relative <= 1e-6), relative
    assert np.mean(np.abs(relative) <= 1e-6) >= 0.9, relative


PROPERTY = {
    "spring": st.sampled_from(["linear", "cubic"]),
    "objective": st.sampled_from(["deflection", "link_velocity"]),
    "inertia": st.floats(0.2, 5.0),
    "k_soft": st.floats(0.5, 5.0),
    "ratio": st.floats(1.5, 8.0),
    "final_time": st.floats(0.05, 2.5),
    "initial_state": st.one_of(
        st.just((0.0, 1.0)),
        st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)).filter(lambda state: max(map(abs, state)) > 0.05),
    ),
}


def check_against_direct(spring, objective, inertia, k_soft, ratio, final_time, initial_state):
    """A successful answer is (1) re-simulated by the model, (2) not improved by polishing its own schedule with the
    direct method and (3) not beaten by the direct method's random starts; an unsuccessful one says why."""
    joint = preset_joint(spring, k_soft, k_soft * ratio, inertia)
    problem = PumpingProblem(joint, final_time, initial_state, objective)
    solution = solve_indirect(problem)
    if not solution.success:  # it says so: a failed certificate, no candidate, or an unbounded problem
        assert solution.message.startswith(("FAILED", "no candidate", "unbounded"))
        return "unbounded" if solution.message.startswith("unbounded") else "failed"
    state = final_states(joint, initial_state, [solution.control_signs[0]], [solution.switching_times], final_time)[0]
    assert_allclose(state, [solution.final_deflection, solution.final_rate], rtol=1e-9, atol=1e-12)
    guess = [(solution.control_signs[0], solution.switching_times)]
    direct = solve_direct(problem, random_starts=60, polish=1, seed=3, initial_guesses=guess)
    assert direct.objective_value <= solution.objective_value * (1 + 1e-6)
    assert direct.objective_value >= solution.objective_value * (1 - 1e-6)
    return "agrees"


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**PROPERTY)
def test_every_answer_agrees_with_the_direct_method_or_says_it_failed(**case):
    check_against_direct(**case)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**PROPERTY)
def test_every_answer_agrees_with_the_direct_method_or_says_it_failed_many(**case):
    check_against_direct(**case)


# ---------------------------------------------------------------------- general profiles
def test_general_profile_path_reproduces_the_closed_form_path():
    """The same cubic pair given as callables (quadrature kernels, DOP853 in the model) gives the same optimum."""
    closed = solve_indirect(PumpingProblem(preset_joint("cubic"), 2.0))
    soft = CallableSpring(lambda q: 4 * q**3, lambda q: q**4, lambda q: 12 * q**2, label="4 phi^3")
    stiff = CallableSpring(lambda q: 16 * q**3, lambda q: 4 * q**4, lambda q: 48 * q**2, label="16 phi^3")
    general = solve_indirect(PumpingProblem(VariableStiffnessJoint(1.0, soft, stiff, rtol=1e-12), 2.0), grid_points=64)
    assert general.success
    assert_allclose(general.max_deflection, closed.max_deflection, rtol=1e-8)
    assert_allclose(general.switching_times, closed.switching_times, rtol=1e-6)


@pytest.mark.slow
def test_hardening_profile_agrees_with_the_direct_method():
    soft = CallableSpring(lambda q: q + q**3, lambda q: q**2 / 2 + q**4 / 4, lambda q: 1 + 3 * q**2)
    stiff = CallableSpring(lambda q: 3 * q + 2 * q**3, lambda q: 1.5 * q**2 + q**4 / 2, lambda q: 3 + 6 * q**2)
    problem = PumpingProblem(VariableStiffnessJoint(1.0, soft, stiff, rtol=1e-11), 2.5)
    indirect = solve_indirect(problem, grid_points=96)
    direct = solve_direct(problem, max_switches=4, random_starts=20, polish=1, seed=5)
    assert indirect.success
    assert direct.max_deflection <= indirect.max_deflection * (1 + 1e-6)
    assert_allclose(direct.max_deflection, indirect.max_deflection, rtol=1e-6)


# ---------------------------------------------------------------------- the result as a policy
@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
@pytest.mark.parametrize("spring", ["linear", "cubic"])
@pytest.mark.parametrize("final_time", [2.0, 4.0])
def test_reference_policy_in_the_environment(spring, objective, final_time):
    from envs.vsa_energy_pumping import VSAEnergyPumpingEnv

    env = VSAEnergyPumpingEnv(spring=spring, final_time=final_time, objective=objective)
    solution = solve_indirect(PumpingProblem(env.joint, final_time, objective=objective))
    actions = solution.env_actions(env.task.dt)
    assert actions.shape == (env.task.steps, 1) and actions.dtype == np.float32
    env.reset(seed=0)
    terminated = False
    for action in actions:
        assert not terminated
        _, _, terminated, truncated, info = env.step(action)
        assert not truncated
    assert terminated
    achieved = abs(info["deflection"]) if objective == "deflection" else abs(info["deflection_rate"])
    assert achieved >= 0.999 * solution.objective_value
    assert achieved <= solution.objective_value * (1 + 1e-9)  # no discrete policy beats the continuous optimum


def test_solution_sampling_control_and_json():
    solution = solve_indirect(PumpingProblem(preset_joint("cubic"), 3.0))
    times, states, controls = solution.sample(np.linspace(0.0, 3.0, 301))
    assert_allclose(states[0], [0.0, 1.0])
    assert_allclose(states[-1], [solution.final_deflection, solution.final_rate], rtol=1e-12)
    switches = np.asarray(solution.switching_times)
    assert_allclose(solution.control(switches - 1e-9), solution.control_signs[:-1])
    assert_allclose(solution.control(switches + 1e-9), solution.control_signs[1:])
    assert set(np.unique(controls)) <= {-1.0, 1.0}
    # energy (15) is conserved on every arc (the model) and jumps only at the switchings
    joint = solution.joint
    energy = joint.energy(states, controls)
    for low, high in zip((0.0, *switches), (*switches, 3.0), strict=True):
        inside = (times > low + 1e-9) & (times < high - 1e-9)
        if inside.sum() > 1:
            assert np.ptp(energy[inside]) < 1e-10 * np.max(energy)
    data = json.loads(json.dumps(solution.to_dict()))
    for key in (
        "max_deflection",
        "final_deflection",
        "switching_times",
        "control_signs",
        "potential_energy_soft",
        "potential_energy_stiff",
        "success",
        "message",
    ):
        assert key in data
    mean = solution.env_actions(0.01, mode="mean")
    assert np.all(np.abs(mean) <= 1.0) and np.any(np.abs(mean) < 1.0)


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: PumpingProblem(preset_joint("linear", inertia=0.0), 1.0), "inertia"),
        (lambda: PumpingProblem(VariableStiffnessJoint(-1.0), 1.0), "inertia"),
        (lambda: PumpingProblem(preset_joint("linear"), 0.0), "final_time"),
        (lambda: PumpingProblem(preset_joint("cubic"), -2.0), "final_time"),
        (lambda: PumpingProblem(preset_joint("linear"), 1.0, (0.0, 0.0)), "initial_state"),
        (lambda: PumpingProblem(preset_joint("linear"), 1.0, (0.0, math.nan)), "initial_state"),
        (lambda: PumpingProblem(preset_joint("linear"), 1.0, objective="energy"), "objective"),
        (lambda: preset_joint("linear", k_soft=8.0, k_stiff=2.0), "soft"),
        (lambda: preset_joint("cubic", k_soft=0.0), "k_soft"),
        (lambda: preset_joint("quartic"), "spring"),
        (lambda: VariableStiffnessJoint(1.0, lambda q: 3 * q, lambda q: q**3), "soft"),
        (lambda: VariableStiffnessJoint(1.0, lambda q: q**2, lambda q: 3 * q**3), "odd"),
        (lambda: VariableStiffnessJoint(1.0, lambda q: np.sin(q), lambda q: 8 * q), "increasing"),
        (lambda: IndirectSolver(preset_joint("linear"), grid_points=4), "grid_points"),
        (lambda: IndirectSolver(preset_joint("linear")).solve(0.0), "final_time"),
        (lambda: optimal_curve(preset_joint("linear"), [1.0, -1.0]), "final_times"),
    ],
)
def test_bad_input_raises_value_error_naming_the_parameter(build, name):
    with pytest.raises(ValueError, match=name):
        build()
