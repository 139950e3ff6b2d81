"""The shared physical models against independent integrations of the papers' equations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from envs.models.visco_elastic import ViscoElasticJoint, ZohCoefficients, zoh_step, zoh_step_batch
from envs.models.vsa import CallableSpring, PowerSpring, VariableStiffnessJoint, cubic_spring, linear_spring


def physical_rhs(joint: ViscoElasticJoint, force: float):
    """Eq. (1) of seed 000 in physical coordinates, written here independently of the model."""
    m, b, k, d = joint.m, joint.b, joint.k, joint.d

    def rhs(_t, y):
        q, theta, dq, dtheta = y
        ddq = (-d * (dq - dtheta) - k * (q - theta)) / m
        ddtheta = (force - d * (dtheta - dq) - k * (theta - q)) / b
        return [dq, dtheta, ddq, ddtheta]

    return rhs


def random_joints(count: int, seed: int = 0) -> list[ViscoElasticJoint]:
    rng = np.random.default_rng(seed)
    joints = [ViscoElasticJoint(k=k) for k in (0.5, 1.0, 2.0)] + [ViscoElasticJoint(d=0.0)]
    for _ in range(count):
        joints.append(
            ViscoElasticJoint(
                m=10 ** rng.uniform(-1.5, 1.5),
                b=10 ** rng.uniform(-1.5, 1.5),
                k=10 ** rng.uniform(-1.5, 1.5),
                d=0.0 if rng.random() < 0.2 else 10 ** rng.uniform(-2, 2),
                u_max=10 ** rng.uniform(-1, 1),
            )
        )
    return joints


# ---------------------------------------------------------------------- visco-elastic joint
def test_presets_fall_in_the_three_eigenvalue_cases():
    cases = [ViscoElasticJoint(k=k).eigenvalue_case for k in (0.5, 1.0, 2.0)]
    assert cases == ["real-distinct", "coincident", "complex"]
    # Case A: eigenvalues -2 +- sqrt(2) (the costate grows like exp(3.4 t) forward in time).
    assert_allclose(sorted(ViscoElasticJoint(k=0.5).eigenvalues.real), [-2 - np.sqrt(2), -2 + np.sqrt(2), 0, 0], atol=1e-14)


def test_eigenvalues_are_those_of_the_state_matrix():
    for joint in random_joints(20):
        assert_allclose(
            np.sort_complex(np.linalg.eigvals(joint.state_matrix)),
            np.sort_complex(joint.eigenvalues),
            atol=1e-9 * max(1.0, joint.damping_rate, joint.natural_frequency),
        )


def test_coordinates_round_trip_and_match_eq_2():
    joint = ViscoElasticJoint(m=0.3, b=1.7)
    physical = np.array([[0.4, 1.1, -0.2, 3.0], [2.0, -1.0, 0.5, 0.25]])
    decoupled = joint.to_decoupled(physical)
    q, theta = physical[:, 0], physical[:, 1]
    assert_allclose(decoupled[:, 0], (0.3 * q + 1.7 * theta) / 2.0)
    assert_allclose(decoupled[:, 1], theta - q)
    assert_allclose(joint.to_physical(decoupled), physical, rtol=1e-15, atol=1e-15)


def test_closed_form_transition_matches_the_matrix_exponential():
    """Phi and Gamma in closed form agree with expm of the augmented matrix in every regime."""
    rng = np.random.default_rng(1)
    for joint in random_joints(300):
        times = 10 ** rng.uniform(-5, 1.5, size=6)
        phi, gamma = joint.transition(times)
        augmented = np.zeros((5, 5))
        augmented[:4, :4] = joint.state_matrix
        augmented[:4, 4] = joint.input_matrix
        omega, gain = joint.natural_frequency, joint.deflection_gain
        for i, t in enumerate(times):
            reference = scipy.linalg.expm(augmented * t)
            # Entries are compared on the scale they have at this t (a relative test of values
            # that are zero at t = 0 would only measure the reference's own rounding).
            phi_scale = np.maximum(np.abs(reference[:4, :4]), 1.0)
            rigid = joint.u_max / joint.total_mass
            gamma_scale = np.array(
                [
                    rigid * t * t / 2,
                    gain / omega**2 * min(1.0, (omega * t) ** 2),
                    rigid * t,
                    gain / omega * min(1.0, omega * t),
                ]
            )
            assert np.all(np.abs(phi[i] - reference[:4, :4]) <= 1e-11 * phi_scale * max(1.0, omega * t)), (joint, t)
            assert np.all(np.abs(gamma[i] - reference[:4, 4]) <= 1e-11 * gamma_scale * max(1.0, omega * t)), (joint, t)


def test_zoh_step_matches_high_accuracy_integration_of_eq_1():
    """A step agrees with solve_ivp (rtol 1e-12) on the physical equations to 1e-10 relative."""
    rng = np.random.default_rng(2)
    for joint in random_joints(40, seed=3):
        dt = 10 ** rng.uniform(-3, 0)
        physical0 = rng.normal(size=4)
        u = rng.uniform(-1, 1)
        stepped = joint.to_physical(joint.step(joint.to_decoupled(physical0), u, dt))
        reference = solve_ivp(
            physical_rhs(joint, joint.u_max * u), (0.0, dt), physical0, method="DOP853", rtol=1e-13, atol=1e-15
        ).y[:, -1]
        assert_allclose(stepped, reference, rtol=1e-10, atol=1e-10 * np.max(np.abs(reference)))


def test_piecewise_propagation_matches_repeated_steps():
    joint = ViscoElasticJoint(k=2.0)
    state = joint.propagate(np.zeros(4), [1.0, -1.0, 1.0], [1.0, 2.0, 0.5])[-1]
    stepped = np.zeros(4)
    for u, steps in ((1.0, 100), (-1.0, 200), (1.0, 50)):
        for _ in range(steps):
            stepped = joint.step(stepped, u, 0.01)
    assert_allclose(state, stepped, rtol=1e-12, atol=1e-12)
    times = np.array([0.0, 0.5, 1.0, 2.9, 3.5, 4.0])
    samples = joint.sample_piecewise_constant(np.zeros(4), [0.0, 1.0, 3.0], [1.0, -1.0, 1.0], times)
    assert_allclose(samples[4], state, rtol=1e-12, atol=1e-12)


def test_zoh_is_cached_and_equals_the_transition():
    joint = ViscoElasticJoint()
    assert joint.zoh(0.05) is joint.zoh(0.05)
    phi, gamma = joint.transition(0.05)
    c = joint.zoh(0.05)
    assert_allclose(phi[[1, 1, 3, 3], [1, 3, 1, 3]], [c.p11, c.p12, c.p21, c.p22], rtol=0, atol=0)
    assert_allclose(gamma, [c.gamma_r, c.gamma_phi, c.gamma_v, c.gamma_w], rtol=0, atol=0)
    assert phi[0, 2] == c.dt and phi[0, 0] == phi[2, 2] == 1.0
    assert np.array_equal(c.matrices()[0], phi) and np.array_equal(c.matrices()[1], gamma)
    # Phi is block diagonal: the zoh_step form drops only exact zeros.
    structural = np.zeros((4, 4), dtype=bool)
    structural[[0, 0, 2, 1, 1, 3, 3], [0, 2, 2, 1, 3, 1, 3]] = True
    assert np.all(phi[~structural] == 0.0)


def test_zoh_step_on_floats_equals_on_arrays_bit_for_bit():
    from envs.models.visco_elastic import zoh_step

    joint = ViscoElasticJoint(k=2.0)
    c = joint.zoh(0.05)
    rng = np.random.default_rng(7)
    states = rng.normal(size=(16, 4))
    controls = rng.uniform(-1, 1, 16)
    batch = zoh_step(*states.T, controls, c)
    for i in range(16):
        single = zoh_step(*(float(v) for v in states[i]), float(controls[i]), c)
        assert [float(b[i]) for b in batch] == list(single)


def test_static_deflection_is_the_steady_state_under_full_force():
    joint = ViscoElasticJoint(m=0.7, b=0.2, k=3.0, d=2.0, u_max=2.5)
    state = joint.propagate(np.zeros(4), [1.0], [200.0])[-1]
    assert_allclose(state[1], joint.static_deflection, rtol=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"m": 0.0}, "m"),
        ({"b": -1.0}, "b"),
        ({"k": 0.0}, "k"),
        ({"d": -0.1}, "d"),
        ({"u_max": 0.0}, "u_max"),
        ({"k": float("nan")}, "k"),
    ],
)
def test_invalid_joint_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        ViscoElasticJoint(**kwargs)


# ---------------------------------------------------------------------- VSA joint
def vsa_reference(joint: VariableStiffnessJoint, state, u, duration):
    def rhs(_t, y):
        return [y[1], -float(joint.torque(y[0], u)) / joint.inertia]

    return solve_ivp(rhs, (0.0, duration), state, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]


@pytest.mark.parametrize("kind", ["linear", "cubic"])
def test_exact_vsa_steps_match_integration(kind):
    if kind == "linear":
        joint = VariableStiffnessJoint(1.3, linear_spring(2.0), linear_spring(8.0))
    else:
        joint = VariableStiffnessJoint(0.7, cubic_spring(4.0), cubic_spring(16.0))
    assert joint.exact_kind == kind
    rng = np.random.default_rng(4)
    for _ in range(50):
        state = rng.normal(size=2) * 1.5
        u = rng.uniform(-1, 1)
        duration = rng.uniform(0.0, 0.1)
        assert_allclose(joint.propagate(state, u, duration), vsa_reference(joint, state, u, duration), rtol=1e-11, atol=1e-12)


def test_vsa_vectorised_propagation_equals_scalar():
    joint = VariableStiffnessJoint(1.0, cubic_spring(4.0), cubic_spring(16.0))
    rng = np.random.default_rng(5)
    states = rng.normal(size=(7, 2))
    states[3] = 0.0  # at rest at zero deflection: stays there, no NaN
    controls = rng.uniform(-1, 1, 7)
    batch = joint.propagate(states, controls, 0.01)
    for i in range(7):
        phi, rate = joint.propagate_components(float(states[i, 0]), float(states[i, 1]), float(controls[i]), 0.01)
        assert_allclose(batch[i], [phi, rate], rtol=1e-15, atol=1e-300)
    assert np.all(batch[3] == 0.0)


@pytest.mark.parametrize("spring", [linear_spring, cubic_spring])
def test_energy_is_conserved_over_an_episode(spring):
    """At constant u over a whole episode (4 s in steps of 10 ms) the energy (15) drifts < 1e-9."""
    joint = VariableStiffnessJoint(1.0, spring(4.0), spring(16.0))
    for u in (-1.0, 0.3, 1.0):
        state = np.array([0.0, 1.0])
        initial = float(joint.energy(state, u))
        for _ in range(400):
            state = joint.step(state, u, 0.01)
        assert abs(float(joint.energy(state, u)) - initial) <= 1e-9 * initial


def test_callable_profiles_are_integrated_to_the_requested_tolerance():
    exact = VariableStiffnessJoint(1.0, cubic_spring(4.0), cubic_spring(16.0))
    state = np.array([0.2, 1.0])
    reference = exact.propagate(state, 0.4, 2.0)
    errors = []
    for rtol in (1e-6, 1e-9, 1e-12):
        general = VariableStiffnessJoint(1.0, lambda p: 4.0 * p**3, lambda p: 16.0 * p**3, rtol=rtol)
        assert general.exact_kind is None
        errors.append(np.max(np.abs(general.propagate(state, 0.4, 2.0) - reference)))
        assert errors[-1] <= 100 * rtol
    assert errors[2] < errors[0]


def test_callable_potential_and_stiffness_default_to_numerical_ones():
    spring = CallableSpring(lambda p: np.sinh(p))
    phi = np.array([-1.0, 0.3, 2.0])
    assert_allclose(spring.potential(phi), np.cosh(phi) - 1.0, rtol=1e-12)
    assert_allclose(spring.stiffness(phi), np.cosh(phi), rtol=1e-8)
    assert_allclose(spring.amplitude(np.cosh(2.0) - 1.0), 2.0, rtol=1e-12)
    assert_allclose(PowerSpring(3.0, 5).amplitude(PowerSpring(3.0, 5).potential(1.7)), 1.7, rtol=1e-14)


@pytest.mark.parametrize(
    ("soft", "stiff", "message"),
    [
        (linear_spring(8.0), linear_spring(2.0), "softer"),
        (lambda p: p**2, lambda p: 3 * p**3, "odd"),
        (lambda p: np.sin(p), lambda p: 8 * p, "increasing"),
        (lambda p: 3 * p, lambda p: p**3, "softer"),
    ],
)
def test_invalid_profiles_are_rejected(soft, stiff, message):
    with pytest.raises(ValueError, match=message):
        VariableStiffnessJoint(1.0, soft, stiff)


def test_invalid_vsa_parameters_are_named():
    with pytest.raises(ValueError, match=r"^inertia must"):
        VariableStiffnessJoint(0.0)
    with pytest.raises(ValueError, match=r"^coefficient must"):
        linear_spring(-1.0)
    with pytest.raises(ValueError, match=r"^exponent must"):
        PowerSpring(1.0, 2)
    with pytest.raises(ValueError, match=r"^rtol must"):
        VariableStiffnessJoint(rtol=0.5)


def test_input_response_is_the_transition_times_b():
    for joint in random_joints(30, seed=9):
        times = np.array([0.0, 1e-4, 0.01, 0.3, 2.0, 15.0])
        phi, _ = joint.transition(times)
        assert_allclose(joint.input_response(times), phi @ joint.input_matrix, rtol=1e-14, atol=1e-300)


def test_batched_zoh_step_equals_the_scalar_step_bit_for_bit():
    """zoh_step_batch (the vector env) and zoh_step on floats (the single env) give the same bits."""
    rng = np.random.default_rng(5)
    joints = [ViscoElasticJoint(m=m, b=b, k=k, d=d) for m, b, k, d in rng.uniform(0.1, 3.0, size=(6, 4))]
    state = rng.normal(scale=5.0, size=(4, 6))
    u = rng.uniform(-1.0, 1.0, 6)
    for coefficients in (joints[0].zoh(0.05), ZohCoefficients.stack([joint.zoh(0.05) for joint in joints])):
        out = np.empty((4, 6))
        zoh_step_batch(state, u, coefficients, out, np.empty(6))
        for i in range(6):
            own = coefficients if isinstance(coefficients.p11, float) else joints[i].zoh(0.05)
            expected = zoh_step(*(float(x) for x in state[:, i]), float(u[i]), own)
            assert tuple(out[:, i]) == expected
