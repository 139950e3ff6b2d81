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

# One id per preset of the benchmark: rl-baselines3-zoo keys its hyperparameters by env id alone,
# so presets that need their own settings need their own ids. They are the generic ids with
# default keyword arguments (which gym.make can still override).
for _case in ("A", "B", "C"):
    ENV_IDS[f"ViscoElasticRestToRest{_case}-v0"] = (*ENV_IDS["ViscoElasticRestToRest-v0"][:2], {"case": _case})
# The randomised family of issue 11: k in [0.5, 2] N/m (the real-distinct, coincident and complex
# eigenvalues of cases A-C all occur), d in [0.5, 1.5] N s/m, m and b within 20 % of 0.5 kg,
# r_f in [5, 15] m, drawn at each reset (relative spreads around m = b = 0.5, k = 1.25, d = 1).
ENV_IDS["ViscoElasticRestToRestRandom-v0"] = (
    *ENV_IDS["ViscoElasticRestToRest-v0"][:2],
    {"k": 1.25, "target_range": (5.0, 15.0), "parameter_spread": {"m": 0.2, "b": 0.2, "k": 0.6, "d": 0.5}},
)
for _spring in ("linear", "cubic"):
    for _final_time in (2, 4):
        ENV_IDS[f"VSAEnergyPumping{_spring.capitalize()}T{_final_time}-v0"] = (
            *ENV_IDS["VSAEnergyPumping-v0"][:2],
            {"spring": _spring, "final_time": float(_final_time)},
        )
        # The throwing task of seed 001: the same env maximising the link velocity |q'(T)|.
        ENV_IDS[f"VSAThrowing{_spring.capitalize()}T{_final_time}-v0"] = (
            *ENV_IDS["VSAEnergyPumping-v0"][:2],
            {"spring": _spring, "final_time": float(_final_time), "objective": "link_velocity"},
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
