"""The measured protocol (issue 26): budgets in decisions, disjoint episode sets, selected and final models
scored on test episodes and shipped, every row on the robustness track."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from agents.episode_sets import (
    CURVE_TEST_EPISODES,
    HELD_OUT_SEED,
    MAX_TRAINING_ENVS,
    SIZING_SEED,
    TEST_SEED,
    TEST_SPAN,
    TRAINING_SEED_LIMIT,
    VALIDATION_SEED,
    VALIDATION_SPAN,
    held_out_seeds,
    validation_seeds,
)
from agents.evaluate import evaluate_model, evaluate_shipped
from agents.problems import PROBLEMS
from experiments.benchmark import TrainingJob, load_protocol
from experiments.cli import main

FULL = load_protocol("full")
QUICK = load_protocol("quick")


def test_validation_test_and_sizing_seeds_never_overlap_and_training_seeds_stay_below():
    validation, test = set(validation_seeds(VALIDATION_SPAN)), set(held_out_seeds(1000))
    assert not validation & test
    assert max(validation) < TEST_SEED and VALIDATION_SEED + VALIDATION_SPAN <= TEST_SEED
    assert TEST_SEED + TEST_SPAN <= SIZING_SEED
    # a unit's training envs are seeded seed, seed + 1, ... seed + n_envs - 1 (SB3), n_envs below MAX_TRAINING_ENVS
    assert max(job.seed for job in FULL.training) + MAX_TRAINING_ENVS <= TRAINING_SEED_LIMIT <= VALIDATION_SEED
    with pytest.raises(ValueError, match="validation episodes must lie in"):
        validation_seeds(VALIDATION_SPAN + 1)


def test_every_full_unit_trains_for_its_yaml_budget_in_decisions_not_for_seconds():
    for job in FULL.training:
        assert job.timesteps is None and job.wall_clock_budget is None, job.name
        assert job.search == (), job.name  # no post-RL search for one algorithm only
        assert job.eval_episodes == 10 and job.test_seed == TEST_SEED and job.test_episodes >= 100, job.name
        assert job.curve_test_episodes == CURVE_TEST_EPISODES
    assert FULL.wall_clock is None and FULL.budget.kind == "yaml"


def test_every_cell_of_the_full_protocol_has_five_seeds():
    cells = Counter((job.env_id, job.algo, job.guided_method, job.tag) for job in FULL.training)
    assert cells and min(cells.values()) >= 5, [cell for cell, n in cells.items() if n < 5]
    presets = {env_id for problem in PROBLEMS.values() for env_id in problem.presets}
    assert presets <= {env_id for env_id, *_ in cells}


def test_every_row_of_a_quick_preset_is_scored_on_the_robustness_track():
    for protocol in (FULL, QUICK):
        scored = {job.agent for job in protocol.evaluations if job.track == "robustness" and job.agent}
        quick = {env_id for problem in PROBLEMS.values() if problem.disturbance for env_id in problem.quick_presets}
        rows = {job.name for job in protocol.training if job.env_id in quick and not job.env_kwargs and not job.tag}
        assert rows and rows <= scored, sorted(rows - scored)
        guided = [job for job in protocol.training if job.guided and job.env_id in quick]
        assert all(job.name in scored for job in guided)


def test_the_quick_job_trains_for_decisions_too():
    assert QUICK.budget.kind == "quick"
    for job in QUICK.training:
        assert job.timesteps is not None and job.timesteps < 10_000_000 and job.wall_clock_budget is None


@pytest.fixture(scope="module")
def smoke_results(tmp_path_factory):
    """The smoke protocol run once: two tiny PPO units on the cheapest preset."""
    folder = tmp_path_factory.mktemp("smoke")
    argv = ["benchmark", "--protocol", "smoke", "--results", str(folder / "results"), "--runs", str(folder / "runs")]
    argv += ["--out", str(folder / "report"), "--quiet", "--jobs", "1"]
    main(argv)
    return folder / "results" / "smoke"


def test_a_unit_records_its_selected_and_final_models_on_its_test_episodes(smoke_results):
    record = json.loads((smoke_results / "agents" / "VSAEnergyPumpingLinearT2-v0__ppo__0.json").read_text())
    assert TrainingJob(record["env_id"], record["algo"], record["seed"], 64, 32).name == "VSAEnergyPumpingLinearT2-v0__ppo__0"
    assert record["budget"]["decisions"] == 64 and record["timesteps"] == 64
    assert record["checkpoints_compared"] == len(record["learning_curve"]) == 2  # at 32 and at the end
    assert record["test"] == {"episodes": 2, "first_seed": TEST_SEED}
    for name in ("selected", "final"):
        episodes = record[name]["evaluation"]["episodes"]
        assert [episode["seed"] for episode in episodes] == [TEST_SEED, TEST_SEED + 1]
        assert (smoke_results / record["shipped"][name] / "policy.json").is_file()
    best = max(record["learning_curve"], key=lambda point: point["score"])
    assert record["selected"]["timesteps"] == best["timesteps"]
    assert record["final"]["timesteps"] == 64
    assert "test" in record["learning_curve"][0]  # the test subset at each checkpoint, for the curves


def test_a_shipped_agent_rescores_to_its_recorded_test_scores(smoke_results):
    record = json.loads((smoke_results / "agents" / "VSAEnergyPumpingLinearT2-v0__ppo__1.json").read_text())
    for name in ("selected", "final"):
        recorded = [episode["score"] for episode in record[name]["evaluation"]["episodes"]]
        again = evaluate_shipped(smoke_results / record["shipped"][name], 2, TEST_SEED, env_id=record["env_id"])
        assert [episode["score"] for episode in again.episodes] == recorded
    # and the run's own torch model (a pickle this test wrote itself) scores the same episodes alike
    model = Path(record["run_dir"]) / "final_model.zip"
    torch_scores = [e["score"] for e in evaluate_model(model, 2, TEST_SEED).episodes]
    recorded = [episode["score"] for episode in record["final"]["evaluation"]["episodes"]]
    assert torch_scores == pytest.approx(recorded, rel=1e-6, abs=1e-9)


def test_every_family_row_of_the_full_protocol_is_scored_under_the_disturbance_too():
    """Issue 28 asks the distilled policy's score under the default disturbance beside the pure-RL and optimal rows."""
    for problem in PROBLEMS.values():
        for family in problem.families if problem.disturbance else ():
            disturbed = [job for job in FULL.evaluations if job.track == "robustness" and job.env_id == family]
            assert all(dict(job.env_kwargs) == problem.disturbance for job in disturbed)
            assert all(job.episodes >= 100 and job.seed == HELD_OUT_SEED for job in disturbed)
            assert {job.policy for job in disturbed if job.policy} == set(problem.track_policies["robustness"])
            observed = {job.name for job in FULL.training if job.env_id == family and not job.tag}
            assert {job.agent for job in disturbed if job.agent} == observed
            assert any(job.guided for job in FULL.training if job.name in observed)  # the distilled rows among them
    assert not any(job.env_id.endswith("Random-v0") for job in QUICK.evaluations if job.track == "robustness")


def test_every_distilled_family_unit_has_its_worst_episodes_replayed_beside_the_optimum():
    distilled = [job for job in FULL.training if job.guided and job.env_id.endswith("Random-v0") and not job.tag]
    worst = {job.agent: job for job in FULL.evaluations if job.worst}
    assert distilled and all(job.name in worst and worst[job.name].worst == 3 for job in distilled)
    assert all(worst[job.name].env_id == job.env_id and not worst[job.name].env_kwargs for job in distilled)
