"""Gymnasium environments of compliant robot joints, and the physical models they share with the solvers.

Importing this package registers the environments (Gymnasium 1.x has no plugin entry points)::

    import gymnasium as gym
    import envs

    gym.register_envs(envs)
    env = gym.make("ViscoElasticRestToRest-v0", case="B")
    vec = gym.make_vec("VSAEnergyPumping-v0", num_envs=64, vectorization_mode="vector_entry_point")

or, without importing it first, ``gym.make("envs:ViscoElasticRestToRest-v0")``.

No id is registered with ``max_episode_steps``: each environment ends its episodes itself, at its
own time limit or final time in seconds, so that ``dt`` can be changed without changing when an
episode ends.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from envs.models import ViscoElasticJoint
from envs.models.vsa import VariableStiffnessJoint
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

__all__ = [
    "ENV_IDS",
    "START_REGIONS",
    "VSA_RATE_SPREAD",
    "VSAEnergyPumpingEnv",
    "VSAEnergyPumpingVectorEnv",
    "VariableStiffnessJoint",
    "ViscoElasticJoint",
    "ViscoElasticRestToRestEnv",
    "ViscoElasticRestToRestVectorEnv",
]

ENV_IDS: dict[str, tuple[str, str, dict[str, object]]] = {
    # id: (entry point, vector entry point, default kwargs)
    "ViscoElasticRestToRest-v0": (
        "envs.rest_to_rest:ViscoElasticRestToRestEnv",
        "envs.rest_to_rest_vector:ViscoElasticRestToRestVectorEnv",
        {},
    ),
    "VSAEnergyPumping-v0": (
        "envs.vsa_energy_pumping:VSAEnergyPumpingEnv",
        "envs.vsa_vector:VSAEnergyPumpingVectorEnv",
        {},
    ),
}
"""Every registered id with its entry points and the keyword arguments it fixes."""

VSA_RATE_SPREAD = 0.3
"""``b``: the VSA presets draw phi'(0) uniformly in ``(1 - b, 1 + b)`` rad/s around the paper's 1 rad/s."""

START_REGIONS: dict[str, float] = {
    "ViscoElasticRestToRestA-v0": 0.25,
    "ViscoElasticRestToRestB-v0": 0.25,
    "ViscoElasticRestToRestC-v0": 0.25,
    "VSAEnergyPumpingLinearT2-v0": 0.7,
    "VSAEnergyPumpingLinearT4-v0": 0.7,
    "VSAEnergyPumpingCubicT2-v0": 0.6,
    "VSAEnergyPumpingCubicT4-v0": 0.1,
    "VSAThrowingLinearT2-v0": 0.5,
    "VSAThrowingLinearT4-v0": 0.6,
    "VSAThrowingCubicT2-v0": 0.6,
    "VSAThrowingCubicT4-v0": 0.1,
}
"""The half-width of each fixed preset's start region: rest-to-rest ``delta`` in m (``start_range = (-delta,
delta)``: r(0) uniform in it, at rest and undeformed), VSA ``a`` in rad (``initial_angle_range = (-a, a)``, with
``initial_rate_range = (1 - b, 1 + b)``, :data:`VSA_RATE_SPREAD`).

The sizing rule (issue 26, item 1; ``ejgym bench starts`` measures it, docs/environments.md has its output): the
smallest region on the grid (delta = 0.05, 0.10, ... m; a = 0.1, 0.2, ... rad) such that replaying the nominal
optimal open-loop sequence (rest-to-rest ``lp-open-loop``, VSA ``open-loop``, recorded on the episode of
``reset(options={"start": "nominal"})``) on 100 sizing episodes (reset seeds 3,000,000 to 3,000,099) scores a
median <= 0.9, and over which the optimum keeps the paper's switching structure (rest-to-rest: the certified
structure at r_f -+ delta; VSA: the number of switchings at the corners and edge midpoints of the box); if the
structure changes first, the largest region that keeps it (a miss of the rule, said in docs/environments.md).
The rest-to-rest regions meet the rule. The VSA regions are the replay's alone, a deviation from it: no VSA
region keeps the number of switchings -- a start moving towards zero deflection (phi(0) phi'(0) < 0, any a > 0)
adds one switching, at its first zero crossing, which the paper's start has at t = 0; and the cubic springs'
period depends on the energy, so the rates 1 -+ b alone change their number of pumps. The rule's own answer
(a = 0, or no region at all for the cubic springs) would leave the memorised sequence scoring 1 (docs/environments.md).
``reset(options={"start": "nominal"})`` gives the paper's exact start on any of them."""

# One id per preset of the benchmark: rl-baselines3-zoo keys its hyperparameters by env id alone,
# so presets that need their own settings need their own ids. They are the generic ids with
# default keyword arguments (which gym.make can still override). Each fixed preset draws its start at
# reset(seed=...) from its region of START_REGIONS (sized by the rule stated there); the generic ids start
# at the nominal start by default.
for _case in ("A", "B", "C"):
    _delta = START_REGIONS[f"ViscoElasticRestToRest{_case}-v0"]
    ENV_IDS[f"ViscoElasticRestToRest{_case}-v0"] = (
        *ENV_IDS["ViscoElasticRestToRest-v0"][:2],
        {"case": _case, "start_range": (-_delta, _delta)},
    )
# The randomised family of issue 11: k in [0.5, 2] N/m (the real-distinct, coincident and complex
# eigenvalues of cases A-C all occur), d in [0.5, 1.5] N s/m, m and b within 20 % of 0.5 kg,
# r_f in [5, 15] m, drawn at each reset (relative spreads around m = b = 0.5, k = 1.25, d = 1).
ENV_IDS["ViscoElasticRestToRestRandom-v0"] = (
    *ENV_IDS["ViscoElasticRestToRest-v0"][:2],
    {"k": 1.25, "target_range": (5.0, 15.0), "parameter_spread": {"m": 0.2, "b": 0.2, "k": 0.6, "d": 0.5}},
)
_RATES = (1.0 - VSA_RATE_SPREAD, 1.0 + VSA_RATE_SPREAD)
for _spring in ("linear", "cubic"):
    for _final_time in (2, 4):
        _pumping = f"VSAEnergyPumping{_spring.capitalize()}T{_final_time}-v0"
        _a = START_REGIONS[_pumping]
        ENV_IDS[_pumping] = (
            *ENV_IDS["VSAEnergyPumping-v0"][:2],
            {
                "spring": _spring,
                "final_time": float(_final_time),
                "initial_angle_range": (-_a, _a),
                "initial_rate_range": _RATES,
            },
        )
        # The throwing task of seed 001: the same env maximising the link velocity |q'(T)|.
        _throwing = f"VSAThrowing{_spring.capitalize()}T{_final_time}-v0"
        _a = START_REGIONS[_throwing]
        ENV_IDS[_throwing] = (
            *ENV_IDS["VSAEnergyPumping-v0"][:2],
            {
                "spring": _spring,
                "final_time": float(_final_time),
                "objective": "link_velocity",
                "initial_angle_range": (-_a, _a),
                "initial_rate_range": _RATES,
            },
        )
# The randomised families of issue 11: each episode draws its final time (a whole number of steps in
# [1, 4] s), its inertia (+-20 % around 1 kg m^2) and its initial rate phi'(0) in [0.5, 1.5] rad/s.
for _spring in ("linear", "cubic"):
    ENV_IDS[f"VSAEnergyPumping{_spring.capitalize()}Random-v0"] = (
        *ENV_IDS["VSAEnergyPumping-v0"][:2],
        {"spring": _spring, "final_time_range": (1.0, 4.0), "inertia_spread": 0.2, "initial_rate_range": (0.5, 1.5)},
    )

for _env_id, (_entry_point, _vector_entry_point, _kwargs) in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, vector_entry_point=_vector_entry_point, kwargs=dict(_kwargs))
