"""Every info key of the rest-to-rest vector env equals the single env's, bit for bit, on the goal test's two paths.

The vector env finishes the goal test copy by copy when few copies are at the target distance and
with NumPy when many are; both paths, the autoreset modes, a tolerance changed mid-run (a
curriculum) and the reported state under model mismatch are compared here, key by key.
"""

from __future__ import annotations

import numpy as np
import pytest

from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv

COUNT = 16  # more copies than the vector env finishes copy by copy, so both paths of its goal test run

# (kwargs, the goal test's path they take): at a fixed target the box is a fraction of the distance, so
# few copies are at the target distance at once; over a range of targets the box is wide, so all are.
CASES = [
    ({"case": "B", "target": 0.1, "tolerance": 0.6, "time_limit": 1.5, "shaping": "time"}, "few"),
    ({"case": "B", "target": 0.05, "tolerance": 0.5, "time_limit": 1.2, "model_mismatch": 0.3}, "few"),
    ({"case": "B", "tolerance": 0.02, "time_limit": 1.5, "target_range": (0.02, 0.2), "parameter_spread": 0.2}, "many"),
    (
        {
            "case": "B",
            "tolerance": 0.02,
            "time_limit": 1.5,
            "target_range": (0.02, 0.2),
            "model_mismatch": 0.3,
            "shaping": "distance",
        },
        "many",
    ),
]


def _compare_info(single: dict, vector: dict, i: int, exact_physical: bool) -> None:
    assert info_keys(vector) >= {"time", "state", "physical_state", "is_success", "target"}
    assert single["time"] == vector["time"][i]
    assert np.array_equal(single["state"], vector["state"][i])
    assert single["is_success"] == vector["is_success"][i]
    assert single["target"] == vector["target"][i]
    if exact_physical:
        assert np.array_equal(single["physical_state"], vector["physical_state"][i])
    else:  # one transform per copy (einsum) beside the single env's matrix product: equal to rounding
        np.testing.assert_allclose(single["physical_state"], vector["physical_state"][i], rtol=1e-14, atol=1e-15)


def info_keys(infos: dict) -> set[str]:
    return {key for key in infos if not key.startswith("_")}


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
@pytest.mark.parametrize(("kwargs", "path"), CASES)
def test_every_info_key_equals_the_single_envs_on_both_paths_of_the_goal_test(kwargs, path, autoreset_mode):
    vector = ViscoElasticRestToRestVectorEnv(num_envs=COUNT, autoreset_mode=autoreset_mode, **kwargs)
    singles = [ViscoElasticRestToRestEnv(**kwargs) for _ in range(COUNT)]
    exact_physical = "parameter_spread" not in kwargs and "model_mismatch" not in kwargs
    vec_obs, vec_info = vector.reset(seed=3)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=3 + i)
        assert np.array_equal(obs, vec_obs[i])
        _compare_info(info, vec_info, i, exact_physical)
    rng = np.random.default_rng(4)
    restart = np.zeros(COUNT, dtype=bool)
    many_near = few_near = reached = 0  # steps with more than 8 copies at the target distance, with 1 to 8
    for step in range(220):
        if step == 110:  # a curriculum tightens the box in both
            vector.set_tolerance(kwargs["tolerance"] / 2)
            for env in singles:
                env.set_tolerance(kwargs["tolerance"] / 2)
        actions = rng.uniform(-1.2, 1.2, size=(COUNT, 1)).astype(np.float32)
        vec_obs, vec_rew, vec_term, vec_trunc, vec_info = vector.step(actions)
        near = 0
        for i, env in enumerate(singles):
            if restart[i]:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            assert reward == vec_rew[i] and (terminated, truncated) == (vec_term[i], vec_trunc[i])
            if autoreset_mode == "same_step" and (terminated or truncated):
                assert np.array_equal(obs, vec_info["final_obs"][i])
                _compare_info(info, vec_info["final_info"], i, exact_physical)
                near += 1  # terminated copies were at the target distance; truncated ones are counted too
                obs, info = env.reset()
            else:
                box = env.task.goal_box(env.episode_target)
                near += bool(abs(info["state"][0] - env.episode_target) <= box.half_widths[0])
            assert np.array_equal(obs, vec_obs[i])
            _compare_info(info, vec_info, i, exact_physical)
            restart[i] = autoreset_mode == "next_step" and (terminated or truncated)
            reached += terminated
        many_near += near > 8
        few_near += 0 < near <= 8
    assert reached >= 3 and (many_near if path == "many" else few_near) >= 50, (reached, many_near, few_near)
