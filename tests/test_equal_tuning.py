"""Equal tuning (issue 26, items 3 and 4): one block per problem, the same env side for every algorithm, discounts that agree.

Every block of every hyperparameter file is read with the project's loader (:func:`agents.hyperparams.load_hyperparams`)
and built into its env as training builds it; the env-side discount is read back from the env's task, the decision
period from its wrappers, and the agent's gamma from the block (or the algorithm's own default).
"""

from __future__ import annotations

import inspect
from typing import Any

import pytest
import yaml

import envs  # noqa: F401  (registers the ids)
from agents.algorithms import ALGORITHMS, benchmarked, eval_freq, quick_budget
from agents.hyperparams import HYPERPARAMS_DIR, Hyperparams, load_hyperparams
from agents.problems import PROBLEMS
from agents.rollout import decision_period
from agents.training_envs import make_evaluation_env

DISCOUNT_KEYS = ("shaping_gamma", "reward_gamma")
"""The env's own discounts: rest-to-rest's shaping, the VSA's dense reward."""


def _env_ids(algo: str) -> list[str]:
    # only the names of the blocks come from the raw file; each block is read with the project's loader
    with open(HYPERPARAMS_DIR / f"{algo}.yml") as stream:
        return list(yaml.safe_load(stream))


BLOCKS = [(algo, env_id) for algo in ALGORITHMS for env_id in _env_ids(algo)]


def _gamma(algo: str, hyperparams: Hyperparams) -> float:
    default = inspect.signature(ALGORITHMS[algo].load_class()).parameters["gamma"].default
    return float(hyperparams.model_kwargs.get("gamma", default))


def _env_side(algo: str, env_id: str) -> dict[str, Any]:
    """What the block decides on the env's side, read from the built env: discount, period, reward, wrappers."""
    hyperparams = Hyperparams.from_block(load_hyperparams(algo, env_id))
    env = make_evaluation_env(env_id, hyperparams, hyperparams.env_kwargs)
    try:
        task = env.unwrapped.task
        rest_to_rest = hasattr(task, "shaping_gamma")
        discount = task.shaping_gamma if rest_to_rest else task.reward_gamma
        reward = (task.shaping,) if rest_to_rest else (task.reward, task.reward_measure)
        period = decision_period(env)
    finally:
        env.close()
    normalize = hyperparams.normalize
    return {
        "discount": float(discount),
        "period": period,
        "gamma": _gamma(algo, hyperparams),
        "reward": reward,
        "wrappers": [(wrapper.__name__, kwargs) for wrapper, kwargs in hyperparams.env_wrappers],
        "env_kwargs": {key: value for key, value in hyperparams.env_kwargs.items() if key not in DISCOUNT_KEYS},
        "norm_obs": normalize is not None and bool(normalize.get("norm_obs", True)),
    }


def test_every_problem_and_family_has_a_block_in_every_file():
    wanted = {env_id for problem in PROBLEMS.values() for env_id in (*problem.presets, *problem.families)}
    for algo in ALGORITHMS:
        assert wanted <= set(_env_ids(algo)), algo


@pytest.mark.parametrize("algo, env_id", BLOCKS)
def test_the_env_side_discount_is_the_agent_gamma_per_env_step(algo, env_id):
    side = _env_side(algo, env_id)
    # gamma per decision, a decision every `period` env steps: the env discounts each env step by gamma ** (1/period),
    # so that the shaping (the dense reward) telescopes over a decision and leaves the optimal policy unchanged
    assert side["period"] == 4
    assert abs(side["discount"] - side["gamma"] ** (1.0 / side["period"])) <= 1e-12, (algo, env_id, side)


@pytest.mark.parametrize("env_id", sorted({env_id for _, env_id in BLOCKS}))
def test_the_env_side_choices_are_the_same_for_every_benchmarked_algorithm(env_id):
    sides = {spec.name: _env_side(spec.name, env_id) for spec in benchmarked()}
    first = next(iter(sides.values()))
    for algo, side in sides.items():
        for key in ("period", "reward", "wrappers", "env_kwargs", "norm_obs"):
            assert side[key] == first[key], (env_id, algo, key, side[key], first[key])
    # over the rest-to-rest family every algorithm also sees the goal errors at 3 and 30 goal boxes (issue 28)
    zooms = (
        [("GoalZoom", {"factor": 3.0}), ("GoalZoom", {"factor": 30.0})] if env_id == "ViscoElasticRestToRestRandom-v0" else []
    )
    assert first["wrappers"] == [("ActionRepeat", {"repeat": 4}), *zooms]
    assert first["norm_obs"] is True
    # rest-to-rest: the shaping on a lower estimate of the time to go; the VSA: the dense reward of the objective
    expected = ("time",) if env_id.startswith("ViscoElastic") else ("dense", "objective")
    assert first["reward"] == expected


@pytest.mark.parametrize("algo", list(ALGORITHMS))
@pytest.mark.parametrize("problem", list(PROBLEMS))
def test_one_block_per_problem(algo, problem):
    presets = PROBLEMS[problem].presets
    blocks = [load_hyperparams(algo, env_id) for env_id in presets]
    for env_id, block in zip(presets, blocks, strict=True):
        assert block == blocks[0], f"{algo}: {env_id} has a block of its own: {block} against {blocks[0]}"


@pytest.mark.parametrize("spec", benchmarked(), ids=lambda spec: spec.name)
@pytest.mark.parametrize("problem", list(PROBLEMS))
def test_budgets_and_evaluations_in_decisions(spec, problem):
    block = load_hyperparams(spec.name, PROBLEMS[problem].presets[0])
    budget = int(block["n_timesteps"])
    # about 10-12 validation evaluations per unit, and a quick unit shorter than a full one
    assert 10 <= budget / eval_freq(spec.name, problem) <= 12.5, (spec.name, problem, budget)
    assert 0 < quick_budget(spec.name, problem) < budget
    if spec.off_policy:  # the update ratio is part of the budget: fixed by the block, not left to defaults
        assert {"n_envs", "train_freq", "gradient_steps"} <= set(block), (spec.name, problem)


def test_quick_and_eval_budgets_refuse_unknown_names():
    with pytest.raises(ValueError, match="problem"):
        quick_budget("ppo", "no-such-problem")
    with pytest.raises(ValueError, match="algo"):
        eval_freq("no-such-algo", "rest-to-rest")


def test_budgets_round_to_two_significant_figures():
    from experiments.commands.bench_budgets import significant

    assert [significant(v) for v in (12_345.0, 99_500.0, 1_049.9, 7.0, 0.4)] == [12_000, 100_000, 1_000, 7, 1]


def test_bench_budgets_measures_a_rate_and_proposes_rate_times_the_reference_unit(capsys):
    """One short calibration (SAC on the VSA, about 2 k decisions in three runs): budget = rate x 150 s, quick = x 60 s."""
    import json

    from experiments.cli import main

    assert main(["bench", "budgets", "--seconds", "1", "--algo", "sac", "--problem", "energy-pumping", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    (row,) = record["rows"]
    assert row["env_id"] == "VSAEnergyPumpingCubicT4-v0" and record["reference_seconds"] == 150.0
    short, long = row["decisions"]
    assert long > short and row["decisions_per_second"] > 0
    assert row["budget"] == int(float(f"{row['decisions_per_second'] * 150:.2g}"))
    assert row["quick_budget"] == int(float(f"{row['decisions_per_second'] * 60:.2g}"))


@pytest.mark.parametrize("flag, value", [("--seconds", "0"), ("--seconds", "nan"), ("--algo", "crossq"), ("--problem", "x")])
def test_bench_budgets_refuses_bad_input(flag, value, capsys):
    from experiments.cli import main

    assert main(["bench", "budgets", flag, value]) == 2
    assert flag in capsys.readouterr().err
