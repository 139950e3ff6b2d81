"""Disturbances of the VSA env (issue 11): torque noise on the link and model mismatch, off by default."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from envs.models.vsa import preset_joint
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

FAMILY = {"final_time_range": (0.05, 0.3), "inertia_spread": 0.2, "initial_rate_range": (0.5, 1.5)}


def _trajectory(env, seed, steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    rows = [(obs, info["state"])]
    for _ in range(steps):
        obs, reward, terminated, _, info = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        rows.append((obs, info["state"], reward, terminated))
        if terminated:
            break
    return rows


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_zero_disturbances_change_nothing_and_draw_nothing(spring):
    plain = VSAEnergyPumpingEnv(spring=spring, final_time=0.5)
    explicit = VSAEnergyPumpingEnv(spring=spring, final_time=0.5, torque_noise=0.0, model_mismatch=0.0)
    first, second = _trajectory(plain, 0, 60), _trajectory(explicit, 0, 60)
    assert len(first) == len(second) == 51
    for a, b in zip(first, second, strict=True):
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    state = plain.np_random.bit_generator.state
    _, info = plain.reset()
    assert plain.np_random.bit_generator.state == state  # an undisturbed, fixed task draws nothing
    assert "disturbance" not in info and plain.plant_joint is plain.task.joint


def test_torque_noise_statistics_and_its_info():
    sigma = 0.3
    env = VSAEnergyPumpingEnv(spring="linear", final_time=4.0, torque_noise=sigma)
    torques = []
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert info["disturbance"] == {"torque": 0.0}  # nothing applied before the first step
        terminated = False
        while not terminated:
            _, _, terminated, _, info = env.step(np.array([0.0], dtype=np.float32))
            torques.append(info["disturbance"]["torque"])
    torques = np.array(torques)
    count = torques.size
    assert count == 2000
    assert abs(torques.mean()) < 4.0 * sigma / math.sqrt(count)
    # The sample standard deviation of 2000 normal draws has a relative spread of 1/sqrt(2 n) = 1.6 %.
    assert abs(torques.std(ddof=1) / sigma - 1.0) < 4.0 / math.sqrt(2 * count)
    lag = np.corrcoef(torques[:-1], torques[1:])[0, 1]
    assert abs(lag) < 4.0 / math.sqrt(count)  # independent from step to step
    assert len(np.unique(torques)) == count


def test_the_linear_step_under_a_constant_torque_is_the_closed_form_of_the_shifted_oscillator():
    """phi'' = -(k_u phi + tau)/M: harmonic motion about phi_e = -tau/k_u, written here independently."""
    env = VSAEnergyPumpingEnv(spring="linear", inertia=1.3, torque_noise=0.5)
    _, info = env.reset(seed=2)
    rng = np.random.default_rng(3)
    for _ in range(50):
        u = float(rng.uniform(-1, 1))
        phi, rate = info["state"]
        _, _, _, _, info = env.step(np.array([u], dtype=np.float32))
        u = float(np.float32(u))
        tau = info["disturbance"]["torque"]
        k_u = 0.5 * (1 + u) * 8.0 + 0.5 * (1 - u) * 2.0
        omega = math.sqrt(k_u / 1.3)
        phi_e = -tau / k_u
        t = 0.01
        expected_phi = phi_e + (phi - phi_e) * math.cos(omega * t) + rate / omega * math.sin(omega * t)
        expected_rate = -(phi - phi_e) * omega * math.sin(omega * t) + rate * math.cos(omega * t)
        assert_allclose(info["state"], [expected_phi, expected_rate], rtol=1e-12, atol=1e-14)


def test_the_cubic_step_under_a_constant_torque_is_integrated_accurately():
    """Against an independent integration (LSODA at rtol 1e-12) of M phi'' = -c_u phi^3 - tau."""
    env = VSAEnergyPumpingEnv(spring="cubic", final_time=1.0, torque_noise=1.0)
    _, info = env.reset(seed=5)
    rng = np.random.default_rng(4)
    for _ in range(30):
        u = float(np.float32(rng.uniform(-1, 1)))
        state = info["state"]
        _, _, _, _, info = env.step(np.array([u], dtype=np.float32))
        tau = info["disturbance"]["torque"]
        c_u = 0.5 * (1 + u) * 16.0 + 0.5 * (1 - u) * 4.0
        reference = solve_ivp(
            lambda _t, y, c=c_u, d=tau: [y[1], -(c * y[0] ** 3 + d)],
            (0.0, 0.01),
            state,
            method="LSODA",
            rtol=1e-12,
            atol=1e-14,
        ).y[:, -1]
        assert_allclose(info["state"], reference, rtol=1e-8, atol=1e-10)
    # Without torque the integrated step agrees with the exact elliptic one.
    joint = preset_joint("cubic")
    exact = joint.propagate_components(0.3, -0.7, 0.4, 0.01)
    integrated = joint.propagate_disturbed(0.3, -0.7, 0.4, 0.01, 0.0)
    assert_allclose(integrated, exact, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_model_mismatch_reports_the_nominal_joint_while_the_plant_differs(spring):
    spread = 0.2
    env = VSAEnergyPumpingEnv(spring=spring, final_time=0.3, model_mismatch=spread)
    nominal = env.task.joint
    plants = []
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        plant = env.plant_joint
        plants.append(plant)
        assert env.episode_task is env.task and env.episode_task.joint == nominal  # the nominal task, reported
        assert plant != nominal
        for value, reference in (
            (plant.inertia, nominal.inertia),
            (plant.soft.coefficient, nominal.soft.coefficient),
            (plant.stiff.coefficient, nominal.stiff.coefficient),
        ):
            assert (1 - spread) * reference <= value <= (1 + spread) * reference
        assert info["disturbance"] == {"torque": 0.0}
    factors = np.array([p.inertia for p in plants])
    assert factors.min() < 0.9 and factors.max() > 1.1  # the draws spread over the range
    # The physics is the plant's: a fixed env with the plant's constants runs the same trajectory bit for bit,
    # while the observation and info use the nominal scales and energies.
    env.reset(seed=7)
    plant = env.plant_joint
    twin = VSAEnergyPumpingEnv(
        spring=spring, final_time=0.3, inertia=plant.inertia, k_soft=plant.soft.coefficient, k_stiff=plant.stiff.coefficient
    )
    untouched = VSAEnergyPumpingEnv(spring=spring, final_time=0.3)
    twin.reset(seed=0)
    untouched.reset(seed=0)
    rng = np.random.default_rng(1)
    differs = False
    for _ in range(30):
        action = rng.uniform(-1, 1, size=1).astype(np.float32)
        obs, _, _, _, info = env.step(action)
        _, _, _, _, twin_info = twin.step(action)
        _, _, _, _, nominal_info = untouched.step(action)
        assert np.array_equal(info["state"], twin_info["state"])
        differs = differs or not np.array_equal(info["state"], nominal_info["state"])
        assert obs[0] == np.float32(info["deflection"] / env.task.deflection_scale)
        assert info["potential_energy_stiff"] == float(nominal.stiff.potential(info["deflection"]))
    assert differs


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
@pytest.mark.parametrize(
    "kwargs",
    [
        {"spring": "linear", "torque_noise": 0.4, **FAMILY},
        {"spring": "cubic", "torque_noise": 0.4, "model_mismatch": 0.2, **FAMILY},
        {"spring": "linear", "model_mismatch": 0.3, "final_time": 0.2},
        {"spring": "cubic", "model_mismatch": 0.3, "final_time": 0.2},
        {"soft": np.sinh, "stiff": lambda p: 4.0 * np.sinh(p), "torque_noise": 0.2, "final_time": 0.1},
    ],
)
def test_the_vector_env_equals_single_envs_bit_for_bit_under_disturbances(kwargs, autoreset_mode):
    from test_vsa_family import _compare_vector_with_singles  # tests/ is on sys.path (pytest prepend import mode)

    _, ended = _compare_vector_with_singles(kwargs, autoreset_mode, steps=60)
    assert ended >= 6


def test_the_vector_env_reports_each_copys_torque():
    vector = VSAEnergyPumpingVectorEnv(num_envs=3, torque_noise=0.5, final_time=0.1)
    _, infos = vector.reset(seed=0)
    assert np.array_equal(infos["disturbance"]["torque"], np.zeros(3))
    _, _, _, _, infos = vector.step(np.zeros((3, 1), dtype=np.float32))
    torques = infos["disturbance"]["torque"]
    assert torques.shape == (3,) and len(set(torques.tolist())) == 3 and infos["_disturbance"].all()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"torque_noise": -0.1}, r"torque_noise must lie in \[0, inf\) N m, got -0.1"),
        ({"torque_noise": np.inf}, r"torque_noise must be a finite real number in \[0, inf\) N m"),
        ({"torque_noise": "0.1"}, r"torque_noise must be a finite real number in \[0, inf\) N m"),
        ({"model_mismatch": -0.1}, r"model_mismatch must lie in \[0, 0\.6\) for these springs"),
        ({"model_mismatch": 0.6}, r"model_mismatch must lie in \[0, 0\.6\) for these springs"),
        ({"model_mismatch": np.nan}, r"model_mismatch must be a finite real number in \[0, 0\.6\)"),
        ({"spring": "cubic", "k_soft": 10.0, "model_mismatch": 0.3}, r"model_mismatch must lie in \[0, 0\.230769\)"),
        (
            {"soft": np.sinh, "stiff": lambda p: 4.0 * np.sinh(p), "model_mismatch": 0.1},
            r"model_mismatch must lie in \{0\} for custom",
        ),
    ],
)
def test_bad_disturbances_raise_naming_the_keyword_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VSAEnergyPumpingEnv(**kwargs)
    with pytest.raises(ValueError, match=match):
        VSAEnergyPumpingVectorEnv(num_envs=2, **kwargs)
