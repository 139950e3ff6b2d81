"""Both environments: registration, API checks, task semantics, exactness, bad input."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs
from envs.models.vsa import CallableSpring
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv

REST_TO_REST_CONFIGS = [
    {},
    {"case": "B"},
    {"case": "C", "dt": 0.02, "tolerance": [0.01, 0.05, 0.05, 0.05]},
    {"m": 1.0, "b": 0.3, "k": 4.0, "d": 0.0, "target": -2.0},
    {"case": "A", "shaping": "distance", "shaping_gamma": 0.99},
    {"case": "C", "target_range": (5.0, 15.0), "parameter_spread": 0.2},
]
VSA_CONFIGS = [
    {},
    {"spring": "cubic", "final_time": 4.0},
    {"spring": "linear", "objective": "link_velocity", "reward": "terminal"},
    {
        "soft": CallableSpring(lambda p: np.sinh(p), label="sinh"),
        "stiff": CallableSpring(lambda p: 4 * np.sinh(p)),
        "final_time": 0.5,
    },
]


def run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, timeout=120).stdout


def test_registration_works_in_a_fresh_interpreter():
    out = run(
        "import gymnasium as gym, envs\n"
        "gym.register_envs(envs)\n"
        "e = gym.make('ViscoElasticRestToRest-v0', case='B'); e.reset(seed=0)\n"
        "v = gym.make('VSAEnergyPumping-v0', spring='cubic'); v.reset(seed=0)\n"
        "print(e.unwrapped.task.joint.k, v.unwrapped.task.spring)"
    )
    assert out.split() == ["1.0", "cubic"]
    out = run(
        "import gymnasium as gym\n"
        "e = gym.make('envs:ViscoElasticRestToRest-v0'); print(type(e.unwrapped).__name__)\n"
        "v = gym.make('envs:VSAEnergyPumping-v0'); print(type(v.unwrapped).__name__)"
    )
    assert out.split() == ["ViscoElasticRestToRestEnv", "VSAEnergyPumpingEnv"]


def test_make_vec_uses_the_native_vector_env():
    vec = gym.make_vec("ViscoElasticRestToRest-v0", num_envs=3, vectorization_mode="vector_entry_point", case="C")
    assert isinstance(vec, envs.ViscoElasticRestToRestVectorEnv) and vec.num_envs == 3
    assert vec.task.joint.k == 2.0
    vec = gym.make_vec("VSAEnergyPumping-v0", num_envs=2, vectorization_mode="vector_entry_point", spring="cubic")
    assert isinstance(vec, envs.VSAEnergyPumpingVectorEnv) and vec.task.spring == "cubic"


@pytest.mark.parametrize("kwargs", REST_TO_REST_CONFIGS)
def test_rest_to_rest_passes_both_checkers_without_warnings(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("ViscoElasticRestToRest-v0", **kwargs)
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("kwargs", VSA_CONFIGS)
def test_vsa_passes_both_checkers_without_warnings(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("VSAEnergyPumping-v0", **kwargs)
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)


def rollout(env, seed, steps, actions_seed=0):
    rng = np.random.default_rng(actions_seed)
    observation, _ = env.reset(seed=seed)
    trace = [observation]
    for _ in range(steps):
        observation, reward, terminated, truncated, _ = env.step(rng.uniform(-1.5, 1.5, size=1).astype(np.float32))
        trace.append(np.append(observation, reward))
        if terminated or truncated:
            observation, _info = env.reset()
            trace.append(observation)
    return trace


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("ViscoElasticRestToRest-v0", REST_TO_REST_CONFIGS[-1]), ("VSAEnergyPumping-v0", {"final_time": 0.5})],
)
def test_same_seed_gives_identical_rollouts(env_id, kwargs):
    first = rollout(gym.make(env_id, **kwargs), seed=3, steps=300)
    second = rollout(gym.make(env_id, **kwargs), seed=3, steps=300)
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    if env_id.startswith("ViscoElastic"):
        other = rollout(gym.make(env_id, **kwargs), seed=4, steps=300)
        assert not all(np.array_equal(a, b) for a, b in zip(first, other, strict=True))


# ---------------------------------------------------------------------- rest-to-rest semantics
def test_physical_state_follows_eq_1_exactly():
    """info['physical_state'] after random steps matches solve_ivp of eq. (1) in physical coordinates."""
    env = ViscoElasticRestToRestEnv(case="C", u_max=2.0, dt=0.05)
    env.reset(seed=0)
    joint = env.task.joint
    rng = np.random.default_rng(1)
    y = np.zeros(4)
    for _ in range(60):
        u = float(rng.uniform(-1, 1))
        _, _, _, _, info = env.step(np.array([u], dtype=np.float32))
        force = joint.u_max * float(np.float32(u))

        def rhs(_t, x, force=force, m=joint.m, b=joint.b, k=joint.k, d=joint.d):
            q, theta, dq, dtheta = x
            return [dq, dtheta, (-d * (dq - dtheta) - k * (q - theta)) / m, (force - d * (dtheta - dq) - k * (theta - q)) / b]

        y = solve_ivp(rhs, (0.0, 0.05), y, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]
    assert_allclose(info["physical_state"], y, rtol=1e-10, atol=1e-10 * np.max(np.abs(y)))
    assert_allclose(info["state"], joint.to_decoupled(info["physical_state"]), rtol=1e-12, atol=1e-12)
    assert info["time"] == pytest.approx(3.0)


def test_time_limit_is_the_only_source_of_episode_length():
    """gym.make with another dt truncates at the env's time limit, not at a registered step count."""
    for dt in (0.05, 0.02, 0.1):
        env = gym.make("ViscoElasticRestToRest-v0", dt=dt, time_limit=3.0)
        env.reset(seed=0)
        steps = 0
        while True:
            steps += 1
            _, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
            if terminated or truncated:
                break
        assert truncated and not terminated
        assert steps == round(3.0 / dt)
        assert info["time"] == pytest.approx(3.0)
    assert gym.spec("ViscoElasticRestToRest-v0").max_episode_steps is None


def test_default_time_limit_leaves_room_for_a_poor_policy():
    env = ViscoElasticRestToRestEnv(case="A")
    joint = env.task.joint
    assert env.task.time_limit == pytest.approx(5 * 2 * np.sqrt(joint.total_mass * 10.0 / joint.u_max))
    # several times the optimal time of case A (9.2474 s in seed 000)
    assert env.task.time_limit > 3 * 9.2474


def test_entering_the_goal_box_terminates_and_succeeds():
    env = ViscoElasticRestToRestEnv(case="A")
    box = env.task.goal_box()
    inside = box.center + 0.5 * box.half_widths * np.array([1, -1, 0, 0])
    env.reset(options={"initial_decoupled_state": inside})
    _, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert terminated and not truncated and info["is_success"]
    assert reward == pytest.approx(-env.task.dt)
    # A state just outside along the speed axis does not count.
    outside = box.center + np.array([0.0, 0.0, 1.01 * box.half_widths[2], 0.0])
    assert not box.contains(outside) and box.contains(box.center + box.half_widths)


def test_goal_box_is_one_per_cent_of_each_natural_scale_by_default():
    env = ViscoElasticRestToRestEnv(case="A")
    joint = env.task.joint
    scales = [10.0, joint.u_max * joint.m / (joint.total_mass * joint.k), np.sqrt(joint.u_max * 10.0 / joint.total_mass)]
    scales.append(joint.natural_frequency * scales[1])
    assert_allclose(env.task.goal_box().half_widths, 0.01 * np.array(scales), rtol=1e-15)
    observation, _ = env.reset()
    assert_allclose(observation, [-1.0, 0.0, 0.0, 0.0])


def test_return_is_minus_the_time_and_shaping_only_adds_a_potential_difference():
    plain = ViscoElasticRestToRestEnv(case="B", time_limit=4.0)
    shaped = ViscoElasticRestToRestEnv(case="B", time_limit=4.0, shaping="distance", shaping_weight=2.0)
    plain.reset(seed=0)
    shaped.reset(seed=0)
    rng = np.random.default_rng(0)
    plain_return = shaped_return = 0.0
    for _ in range(80):
        action = rng.uniform(-1, 1, size=1).astype(np.float32)
        _, r1, *_ = plain.step(action)
        observation, r2, terminated, truncated, _info = shaped.step(action)
        plain_return += r1
        shaped_return += r2
    assert truncated and not terminated
    assert plain_return == pytest.approx(-4.0)
    # With gamma = 1 the shaping telescopes: Phi(s_T) - Phi(s_0), Phi = -w |normalised error|.
    potential = -2.0 * np.linalg.norm(observation[:4].astype(np.float64))
    assert shaped_return == pytest.approx(plain_return + potential - (-2.0 * 1.0), rel=1e-6)


def test_observation_bounds_hold_for_a_resonant_policy():
    """Pumping the undamped joint at resonance for the whole time limit stays inside the bounds."""
    env = ViscoElasticRestToRestEnv(m=0.5, b=0.5, k=2.0, d=0.0)
    env.reset(seed=0)
    bound = env.observation_space.high
    largest = np.zeros(4)
    while True:
        rate = env.state[3]
        _, _, terminated, truncated, info = env.step(np.array([1.0 if rate >= 0 else -1.0], dtype=np.float32))
        errors = np.array(env.task.errors(*info["state"], env.episode_target))
        largest = np.maximum(largest, np.abs(errors))
        if terminated or truncated:
            break
    assert np.all(largest <= bound[:4])
    assert largest[1] > 10  # the deflection really was pumped far beyond its static value


def test_randomised_episodes_report_their_own_target_and_parameters():
    env = ViscoElasticRestToRestEnv(case="C", target_range=(2.0, 20.0), parameter_spread=0.3)
    observation, info = env.reset(seed=5)
    assert 2.0 <= info["target"] <= 20.0
    nominal = env.task.joint
    for name in "mbkd":
        assert 0.7 * getattr(nominal, name) <= info["parameters"][name] <= 1.3 * getattr(nominal, name)
    assert_allclose(observation[4], info["target"] / 10.0, rtol=1e-6)
    assert_allclose(observation[5:], [info["parameters"][n] / getattr(nominal, n) for n in "mbkd"], rtol=1e-6)
    assert env.episode_joint.k == info["parameters"]["k"]


def test_reset_options_set_target_parameters_and_initial_state():
    env = ViscoElasticRestToRestEnv(case="A")
    _, info = env.reset(options={"target": -3.0, "parameters": {"k": 5.0}, "initial_state": [0.1, 0.2, 0.0, 0.0]})
    assert info["target"] == -3.0 and info["parameters"]["k"] == 5.0
    assert_allclose(info["physical_state"], [0.1, 0.2, 0.0, 0.0], atol=1e-15)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"goal": 1.0})
    with pytest.raises(ValueError, match=r"^k must"):
        env.reset(options={"parameters": {"k": -1.0}})
    with pytest.raises(ValueError, match="initial_state must have shape"):
        env.reset(options={"initial_state": [0.0, 0.0]})


@pytest.mark.parametrize("cls", [ViscoElasticRestToRestEnv, VSAEnergyPumpingEnv])
def test_bad_actions_raise_and_out_of_range_actions_are_clipped(cls):
    env = cls()
    env.reset(seed=0)
    for bad in (np.array([np.nan], dtype=np.float32), np.array([np.inf], dtype=np.float32), np.zeros(2, np.float32), 0.5, "a"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    clipped, other = cls(), cls()
    clipped.reset(seed=0)
    other.reset(seed=0)
    for _ in range(5):
        a = clipped.step(np.array([7.0], dtype=np.float32))
        b = other.step(np.array([1.0], dtype=np.float32))
        assert np.array_equal(a[0], b[0]) and a[1] == b[1]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"m": 0.0}, "m"),
        ({"k": -2.0}, "k"),
        ({"d": -1.0}, "d"),
        ({"dt": 0.0}, "dt"),
        ({"dt": 50.0, "time_limit": 10.0}, "dt"),
        ({"time_limit": -1.0}, "time_limit"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": [0.01, 0.02]}, "tolerance"),
        ({"target": 0.0}, "target"),
        ({"case": "D"}, "case"),
        ({"parameter_spread": 1.0}, "parameter_spread"),
        ({"target_range": (-1.0, 1.0)}, "target_range"),
        ({"shaping": "bonus"}, "shaping"),
        ({"shaping_gamma": 0.0}, "shaping_gamma"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_invalid_rest_to_rest_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        ViscoElasticRestToRestEnv(**kwargs)


# ---------------------------------------------------------------------- VSA semantics
@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_vsa_episode_ends_at_the_final_time_with_termination(spring):
    env = gym.make("VSAEnergyPumping-v0", spring=spring, final_time=1.5, dt=0.01)
    observation, info = env.reset(seed=0)
    assert_allclose(observation, [0.0, 1.0, 1.0], atol=1e-7)
    total = 0.0
    for step in range(150):
        observation, reward, terminated, truncated, info = env.step(np.array([np.sin(step)], dtype=np.float32))
        total += reward
        assert terminated == (step == 149) and not truncated
    assert observation[2] == 0.0 and info["time"] == pytest.approx(1.5)
    # Dense reward: the return is the normalised objective at T minus its initial value (0).
    task = env.unwrapped.task
    assert total == pytest.approx(abs(info["deflection"]) / task.deflection_scale, rel=1e-12)
    joint = task.joint
    assert info["potential_energy_soft"] == pytest.approx(float(joint.soft.potential(info["deflection"])))
    assert info["potential_energy_stiff"] > info["potential_energy_soft"] > 0.0
    assert info["link_velocity"] == -info["deflection_rate"]


def test_vsa_terminal_reward_and_link_velocity_objective():
    env = VSAEnergyPumpingEnv(final_time=0.3, objective="link_velocity", reward="terminal")
    env.reset(seed=0)
    rewards = [env.step(np.array([1.0], dtype=np.float32))[1] for _ in range(30)]
    assert all(r == 0.0 for r in rewards[:-1])
    assert rewards[-1] == pytest.approx(abs(env.state[1]) / env.task.rate_scale)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([1.0], dtype=np.float32))


def _return_of_random_stiffness(env, steps=100):
    """The return of one episode of ``steps`` random stiffness commands (seeded), from the start of seed 0."""
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    return sum(env.step(rng.uniform(-1, 1, size=1).astype(np.float32))[1] for _ in range(steps))


@pytest.mark.parametrize("spring", ["linear", "cubic"])
@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
def test_vsa_energy_reward_telescopes_to_the_final_energy(spring, objective):
    """reward_measure="energy": the return is the final energy over E0 (hand formulas), minus its initial value."""
    env = VSAEnergyPumpingEnv(spring=spring, final_time=1.0, objective=objective, reward_measure="energy")
    total = _return_of_random_stiffness(env)
    phi, rate = env.state
    c = env.joint.stiff.coefficient  # stiff profile c phi^n: V_2 = c |phi|^(n+1) / (n+1)
    n = 1 if spring == "linear" else 3
    initial_energy = 0.5  # J: phi(0) = 0, phi'(0) = 1 rad/s, M = 1 kg m^2
    if objective == "deflection":
        expected = c * abs(phi) ** (n + 1) / (n + 1) / initial_energy
    else:
        expected = (0.5 * rate**2 - 0.5) / initial_energy
    assert total == pytest.approx(expected, rel=1e-10)
    with pytest.raises(ValueError, match=r"^reward_measure must"):
        VSAEnergyPumpingEnv(reward_measure="joules")


@pytest.mark.parametrize("spring", ["linear", "cubic"])
@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
def test_vsa_total_energy_reward_telescopes_to_the_final_objective(spring, objective):
    """reward_measure="total_energy": the return is f(T) minus the potential of the start (hand formulas)."""
    env = VSAEnergyPumpingEnv(spring=spring, final_time=1.0, objective=objective, reward_measure="total_energy")
    total = _return_of_random_stiffness(env)
    phi, rate = env.state
    n = 1 if spring == "linear" else 3
    c_soft, c_stiff = env.joint.soft.coefficient, env.joint.stiff.coefficient
    # phi(0) = 0, phi'(0) = 1 rad/s, M = 1 kg m^2: E_1 = E_2 = E_0 = 1/2 J at the start
    if objective == "deflection":
        scale = ((n + 1) * 0.5 / c_soft) ** (1 / (n + 1))  # the soft amplitude at E_0
        start = 0.5 * (1.0 + (c_soft / c_stiff) ** (1 / (n + 1)))  # mean of the two amplitudes over it
        expected = abs(phi) / scale - start
    else:
        expected = abs(rate) / 1.0 - 1.0  # sqrt(2 E_0 / M) = 1 rad/s on both profiles
    assert total == pytest.approx(expected, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_vsa_total_energy_potential_pays_a_pump_within_its_step(spring):
    """The potential equals the objective at a turning point, is conserved by free motion on one profile
    only in that profile's half, and a stiff stroke inwards raises it within the step."""
    env = VSAEnergyPumpingEnv(spring=spring, reward_measure="total_energy")
    task = env.task
    phi = 0.8 * task.deflection_scale
    assert float(task.energy_reach(phi, 0.0)) == pytest.approx(float(task.objective_value(phi, 0.0)), rel=1e-14)
    env.reset(seed=0, options={"initial_state": (phi, 0.0)})
    stiff_inwards = env.step(np.array([1.0], dtype=np.float32))[1]  # from rest at phi > 0 the link moves inwards
    env.reset(seed=0, options={"initial_state": (phi, 0.0)})
    soft_inwards = env.step(np.array([-1.0], dtype=np.float32))[1]
    assert stiff_inwards > 0.0 > soft_inwards
    with pytest.raises(ValueError, match=r"^reward_measure must be 'objective', 'energy' or 'total_energy'"):
        VSAEnergyPumpingEnv(reward_measure="energies")


def test_vsa_constant_stiffness_conserves_energy_in_the_env():
    env = VSAEnergyPumpingEnv(spring="cubic", final_time=4.0)
    env.reset(seed=0)
    joint = env.task.joint
    initial = float(joint.energy(env.state, 1.0))
    for _ in range(400):
        env.step(np.array([1.0], dtype=np.float32))
    assert abs(float(joint.energy(env.state, 1.0)) - initial) <= 1e-9 * initial


def test_vsa_scales_and_presets():
    linear, cubic = VSAEnergyPumpingEnv(spring="linear"), VSAEnergyPumpingEnv(spring="cubic")
    assert (linear.joint.soft.coefficient, linear.joint.stiff.coefficient) == (2.0, 8.0)
    assert (cubic.joint.soft.coefficient, cubic.joint.stiff.coefficient) == (4.0, 16.0)
    # E0 = 0.5 J: the soft amplitudes are sqrt(2 E0 / 2) = 0.707 rad and (4 E0 / 4)^(1/4) = 0.841 rad.
    assert linear.task.deflection_scale == pytest.approx(np.sqrt(0.5), rel=1e-14)
    assert cubic.task.deflection_scale == pytest.approx(0.5**0.25, rel=1e-14)
    assert linear.task.rate_scale == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"inertia": 0.0}, "inertia"),
        ({"final_time": 0.0}, "final_time"),
        ({"final_time": 1.005, "dt": 0.01}, "final_time"),
        ({"dt": -0.01}, "dt"),
        ({"k_soft": 8.0, "k_stiff": 2.0}, "the soft profile"),
        ({"k_soft": -1.0}, "k_soft"),
        ({"spring": "quartic"}, "spring"),
        ({"initial_rate": 0.0}, "initial_deflection and initial_rate"),
        ({"soft": lambda p: p**2, "stiff": lambda p: 4 * p**3}, "the soft profile"),
        ({"objective": "energy"}, "objective"),
        ({"reward": "sparse"}, "reward"),
        ({"integrator_rtol": 1.0}, "rtol"),
    ],
)
def test_invalid_vsa_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        VSAEnergyPumpingEnv(**kwargs)


def test_vsa_reset_rejects_a_start_at_rest():
    env = VSAEnergyPumpingEnv()
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(options={"initial_state": [0.0, 0.0]})
    _observation, info = env.reset(options={"initial_state": [0.3, 0.0]})
    assert_allclose(info["state"], [0.3, 0.0])
