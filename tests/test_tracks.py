"""The benchmark's tracks on a tiny budget: held-out episode sets, evaluations under other settings, their report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.episode_sets import HELD_OUT_SEED
from experiments import benchmark as bench
from experiments.benchmark import EvaluationJob, Protocol, TrainingJob
from experiments.orchestration import BenchmarkRun
from experiments.report import build_report, load_results
from tests.test_benchmark import as_trained, shrink

FAMILY = (("case", "C"), ("target_range", (5.0, 15.0)), ("parameter_spread", 0.3))
HISTORY = [{"envs.wrappers.ActionRepeat": {"repeat": 4}}, {"envs.wrappers.ObservationHistory": {"length": 3}}]
OTHER = (("tolerance", 0.02),)  # stands in for a disturbance: the machinery only sees env keyword arguments


def tracks_protocol() -> Protocol:
    training = (
        TrainingJob("ViscoElasticRestToRestA-v0", "ppo", 0, 64, 32, test_episodes=3),
        TrainingJob(
            "ViscoElasticRestToRest-v0", "ppo", 0, 64, 32, env_kwargs=FAMILY, test_episodes=3, test_seed=HELD_OUT_SEED
        ),
        TrainingJob("ViscoElasticRestToRestA-v0", "ppo", 0, 64, 32, env_kwargs=OTHER, test_episodes=2, tag="disturbed"),
        TrainingJob(
            "ViscoElasticRestToRest-v0",
            "ppo",
            0,
            64,
            32,
            env_kwargs=(*FAMILY, ("observe_parameters", False)),
            overrides=(("env_wrapper", HISTORY),),
            test_episodes=2,
            test_seed=HELD_OUT_SEED,
            tag="hidden",
        ),
        TrainingJob(
            "ViscoElasticRestToRest-v0",
            "ppo",
            0,
            64,
            32,
            env_kwargs=FAMILY,
            test_episodes=2,
            test_seed=HELD_OUT_SEED,
            guided=(("method", "dagger"), ("iterations", 2), ("episodes", 1), ("epochs", 2), ("max_queries", 200)),
        ),
    )
    evaluations = (
        EvaluationJob("family__lp", "generalisation", "ViscoElasticRestToRest-v0", FAMILY, 3, HELD_OUT_SEED, policy="lp"),
        EvaluationJob("A__lp__other", "robustness", "ViscoElasticRestToRestA-v0", OTHER, 2, HELD_OUT_SEED, policy="lp"),
        EvaluationJob(
            "A__ppo__other", "robustness", "ViscoElasticRestToRestA-v0", OTHER, 2, HELD_OUT_SEED, agent=training[0].name
        ),
        EvaluationJob(
            "family__ppo__worst",
            "generalisation",
            "ViscoElasticRestToRest-v0",
            FAMILY,
            2,
            HELD_OUT_SEED,
            agent=training[1].name,
            worst=2,
        ),
        EvaluationJob(  # a second replay on the same env: one worker writes both files before it returns
            "family__dagger__worst",
            "generalisation",
            "ViscoElasticRestToRest-v0",
            FAMILY,
            2,
            HELD_OUT_SEED,
            agent=training[-1].name,
            worst=1,
        ),
    )
    budget = bench.Budget(validation_episodes=1, test_episodes=3)  # small episode sets: the tests stay fast
    return Protocol(
        "tracks", training, 0, presets=("ViscoElasticRestToRestA-v0",), curves=(), evaluations=evaluations, budget=budget
    )


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    root = tmp_path_factory.mktemp("tracks")
    from agents import train as train_module

    mp = pytest.MonkeyPatch()
    mp.setattr(train_module.TrainConfig, "resolved_hyperparams", shrink(train_module.TrainConfig.resolved_hyperparams))
    runner = BenchmarkRun(tracks_protocol(), results_dir=root / "results", runs_dir=root / "runs", log=lambda _: None)
    runner.run_references()
    runner.run_training()
    runner.run_evaluations()
    mp.undo()
    return {"runner": runner, "report": build_report(runner.folder, root / "report")}


def test_held_out_episodes_are_the_held_out_seeds_and_each_is_scored_against_its_own_optimum(finished):
    folder = finished["runner"].folder
    family = json.loads((folder / "evaluations" / "family__lp.json").read_text())
    episodes = family["evaluation"]["episodes"]
    assert [e["seed"] for e in episodes] == [HELD_OUT_SEED, HELD_OUT_SEED + 1, HELD_OUT_SEED + 2]
    assert len({round(e["target"], 9) for e in episodes}) == 3  # three different episodes of the family
    assert all(e["score"] == pytest.approx(1.0, abs=1e-12) for e in episodes)  # the LP feedback is each one's optimum
    agent = json.loads((folder / "agents" / "ViscoElasticRestToRest-v0__ppo__0.json").read_text())
    assert [e["seed"] for e in agent["evaluation"]["episodes"]] == [e["seed"] for e in episodes]
    assert [e["target"] for e in agent["evaluation"]["episodes"]] == [e["target"] for e in episodes]
    # the best model was chosen on validation episodes, which are other episodes
    config = json.loads((folder / "agents" / "ViscoElasticRestToRest-v0__ppo__0.json").read_text())["config"]
    assert config["config"]["eval_episodes"] == 1


def test_agents_are_evaluated_under_other_settings_and_trained_under_them(finished):
    folder = finished["runner"].folder
    other = json.loads((folder / "evaluations" / "A__ppo__other.json").read_text())
    assert other["kind"] == "agent" and other["evaluation"]["env_kwargs"] == {"tolerance": 0.02}
    disturbed = json.loads((folder / "agents" / "ViscoElasticRestToRestA-v0__ppo__0__disturbed.json").read_text())
    assert disturbed["evaluation"]["env_kwargs"]["tolerance"] == 0.02 and disturbed["job"]["tag"] == "disturbed"


def test_the_report_keeps_track_agents_out_of_the_preset_tables_and_shows_the_tracks(finished):
    text = finished["report"].read_text()
    results = load_results(finished["runner"].folder)
    assert not any(run["job"].get("tag") for run in results["agents"])  # the disturbed one is a track's only
    assert {run["job"].get("tag", "") for run in results["track_agents"]} == {"", "disturbed", "hidden"}
    preset_table = text.split("## Generalisation")[0]
    assert preset_table.count("| PPO (1 seed) |") == 1
    assert "## Generalisation: randomised families, held-out episodes" in text
    assert "## Robustness: the presets and the families under their default disturbance" in text
    assert "| `ViscoElasticRestToRest-v0` | lp | 3 | 1.0000 |" in text
    assert "PPO, trained disturbed" in text and "PPO, trained undisturbed" in text
    assert (finished["report"].parent / "figures" / "generalisation_ViscoElasticRestToRest-v0.png").exists()


def test_a_hidden_family_unit_and_a_distilled_one_train_ship_and_show_as_their_own_rows(finished):
    from agents.shipping import load
    from experiments.tracks import track_summary

    folder = finished["runner"].folder
    hidden = json.loads((folder / "agents" / "ViscoElasticRestToRest-v0__ppo__0__hidden.json").read_text())
    assert ["observe_parameters", False] in hidden["job"]["env_kwargs"]
    policy = load(folder / hidden["shipped"]["selected"])
    assert policy.wrappers[-1] == {"name": "ObservationHistory", "kwargs": {"length": 3}}
    assert policy.observation_space.shape == (3 * 4 + 2,)  # 3 observations of the hidden family and 2 actions
    assert [e["seed"] for e in hidden["selected"]["evaluation"]["episodes"]] == [HELD_OUT_SEED, HELD_OUT_SEED + 1]
    distilled = json.loads((folder / "agents" / "ViscoElasticRestToRest-v0__ppo__0__dagger.json").read_text())
    assert distilled["guided"]["clone"]["evaluation"]["episodes"]
    rows = track_summary(load_results(folder))["generalisation"]["ViscoElasticRestToRest-v0"]
    assert rows["PPO + DAgger (guided)"]["kind"] == "guided" and rows["PPO + DAgger (guided)"]["episodes"] == 2
    assert rows["PPO, parameters hidden (a history of its observations)"]["kind"] == "agent"
    text = finished["report"].read_text()
    assert "PPO, parameters hidden (a history of its observations)" in text
    # the distilled row is named by what happened to its one unit's clone
    kept = distilled["guided"]["selected_is_clone"]
    named = "DAgger clone; RL did not improve it" if kept else "DAgger clone, then PPO"
    assert rows["PPO + DAgger (guided)"]["row"] == named and f"| {named} |" in text


def test_the_worst_held_out_episodes_are_replayed_beside_their_optimum(finished):
    folder = finished["runner"].folder
    agent = json.loads((folder / "agents" / "ViscoElasticRestToRest-v0__ppo__0.json").read_text())
    worst = json.loads((folder / "evaluations" / "family__ppo__worst.json").read_text())
    scored = sorted(agent["evaluation"]["episodes"], key=lambda e: e["score"])[:2]
    replayed = worst["evaluation"]["episodes"]
    # the replays are the two lowest-scoring held-out episodes, the same episodes with the same outcome
    assert [e["seed"] for e in replayed] == [e["seed"] for e in scored]
    assert [e["target"] for e in replayed] == [e["target"] for e in scored]
    assert [e["score"] for e in replayed] == [e["score"] for e in scored]
    assert all(len(e["states"]) == e["steps"] + 1 and len(e["actions"]) == e["steps"] for e in replayed)
    optimum = worst["optimum"]
    assert [e["target"] for e in optimum] == [e["target"] for e in scored]  # the optimum of the same episodes
    assert all(e["score"] == pytest.approx(1.0, abs=1e-12) and e["states"] for e in optimum)
    text = finished["report"].read_text()
    assert "beside the optimum (lp) of the same episode" in text
    assert (finished["report"].parent / "figures" / "worst_ViscoElasticRestToRest-v0.png").exists()
    # the replays are not scored a second time in the track's table: the family's PPO row has its 3 held-out episodes
    generalisation = text.split("## Generalisation")[1].split("## Robustness")[0]
    assert "| `ViscoElasticRestToRest-v0` | PPO | 3 (1 seed) |" in generalisation
    assert "trained undisturbed" not in generalisation
    # a pooled row's worst episodes say which agent played them (the same episode seed recurs across agent seeds)
    assert f"- episode seed {scored[0]['seed']} (agent seed 0): score {scored[0]['score']:.3f}" in generalisation


def test_an_agent_trained_again_makes_its_evaluations_stale(finished, tmp_path):
    import shutil

    runner = finished["runner"]
    results = tmp_path / "results"
    shutil.copytree(runner.results_dir, results)
    copy = BenchmarkRun(runner.protocol, results, runner.runs_dir, log=lambda _: None)
    agent = runner.protocol.training[0]
    evaluation = next(job for job in runner.protocol.evaluations if job.agent == agent.name)
    assert copy.evaluation_path(evaluation).exists()
    copy._trained(agent, as_trained(runner, agent))  # as training returns it: its shipped models in the run's folder
    assert not copy.evaluation_path(evaluation).exists()
    assert evaluation in copy.pending_evaluations()
    others = [job for job in runner.protocol.evaluations if job.agent != agent.name]
    assert all(copy.evaluation_path(job).exists() for job in others)


def test_the_protocols_hold_the_tracks():
    full = bench.full_protocol()
    quick = bench.quick_protocol()
    assert {job.track for job in quick.evaluations} <= {"generalisation", "robustness"}
    for job in full.evaluations:
        assert job.seed == HELD_OUT_SEED
        if job.agent is not None:
            assert job.agent in {training.name for training in full.training}
    assert all(not job.tag for job in quick.training)  # the quick protocol trains nothing for the tracks


def test_the_full_protocol_distils_the_optimal_feedback_over_every_family():
    from agents.problems import PROBLEMS

    full = bench.full_protocol()
    distilled = [job for job in full.training if dict(job.guided).get("method") == "dagger" and not job.tag]
    families = {family for problem in PROBLEMS.values() if problem.expert is not None for family in problem.families}
    assert families == {"ViscoElasticRestToRestRandom-v0", "VSAEnergyPumpingLinearRandom-v0", "VSAEnergyPumpingCubicRandom-v0"}
    assert {job.env_id for job in distilled} == families
    for family in families:
        jobs = [job for job in distilled if job.env_id == family]
        assert sorted(job.seed for job in jobs) == [0, 1, 2, 3, 4]
        # scored on the family's held-out episodes, chosen on its validation episodes, at the PPO block's budget
        assert all(job.test_seed == HELD_OUT_SEED and job.test_episodes == 100 and job.eval_episodes == 10 for job in jobs)
        pure = next(job for job in full.training if job.env_id == family and job.algo == "ppo" and not job.guided)
        assert all(job.timesteps == pure.timesteps for job in jobs)
    assert len({job.name for job in full.training}) == len(full.training)


def test_the_issue_checks_on_the_families(capsys):
    """`evaluate --policy lp` on the rest-to-rest family and `--policy optimal` on the cubic VSA family, per episode."""
    from experiments.cli import main

    assert main(["evaluate", "--policy", "lp", "--env", "ViscoElasticRestToRestRandom-v0", "--episodes", "5", "--json"]) == 0
    episodes = json.loads(capsys.readouterr().out)["episodes"]
    assert len(episodes) == 5 and all(e["score"] >= 0.999 for e in episodes)
    assert len({round(e["parameters"]["k"], 9) for e in episodes}) == 5
    assert (
        main(["evaluate", "--policy", "optimal", "--env", "VSAEnergyPumpingCubicRandom-v0", "--episodes", "4", "--json"]) == 0
    )
    episodes = json.loads(capsys.readouterr().out)["episodes"]
    assert len(episodes) == 4 and all(e["score"] >= 0.99 for e in episodes)
    assert len({e["steps"] for e in episodes}) > 1  # episodes of their own final times


def test_the_lp_feedback_arrives_in_every_episode_under_the_default_force_noise(capsys):
    """The issue's check: `evaluate --policy lp --env ViscoElasticRestToRestA-v0 --env-kwargs force_noise=0.1`.

    About 1 s per episode since the dual bounds pass the infeasible horizons (it was 28 s, a slow test)."""
    from experiments.cli import main

    assert (
        main(
            ["evaluate", "--policy", "lp", "--env", "ViscoElasticRestToRestA-v0", "--env-kwargs", "force_noise=0.1", "--json"]
        )
        == 0
    )
    episodes = json.loads(capsys.readouterr().out)["episodes"]
    assert len(episodes) == 10 and all(e["success"] for e in episodes)


def test_no_training_scores_the_references_and_trains_nothing(tmp_path, monkeypatch, capsys):
    from experiments.cli import main

    def forbidden(*args, **kwargs):
        raise AssertionError("--no-training trained an agent")

    job = EvaluationJob("A__rigid", "robustness", "ViscoElasticRestToRestA-v0", OTHER, 1, HELD_OUT_SEED, policy="rigid")
    protocol = Protocol(
        "notrain",
        (TrainingJob("ViscoElasticRestToRestA-v0", "ppo", 0, 64, 32, test_episodes=3),),
        0,
        presets=("ViscoElasticRestToRestA-v0",),
        curves=(),
        evaluations=(job,),
        budget=bench.Budget(validation_episodes=1, test_episodes=3),
    )
    monkeypatch.setitem(bench.PROTOCOLS, "full", lambda: protocol)
    monkeypatch.setattr("experiments.orchestration.training_result", forbidden)
    arguments = [
        "benchmark",
        "--full",
        "--no-training",
        "--results",
        str(tmp_path / "results"),
        "--runs",
        str(tmp_path / "runs"),
    ]
    assert main([*arguments, "--out", str(tmp_path / "report"), "--quiet"]) == 0
    assert "1 agents left to train another time" in capsys.readouterr().out
    assert (tmp_path / "results" / "notrain" / "evaluations" / "A__rigid.json").exists()
    assert not (tmp_path / "results" / "notrain" / "agents").exists()


def _episode(seed, score, clairvoyant=None):
    episode = {"seed": seed, "score": score, "success": score > 0, "task": "rest-to-rest"}
    if clairvoyant is not None:
        episode["score_clairvoyant"] = clairvoyant
    return episode


def test_the_json_summary_gives_every_track_row_its_median_p05_and_clairvoyant_score():
    from experiments.tracks import track_summary

    def agent(seed, scores, clairvoyant, guided):
        job = {"tag": "", "guided": [["method", "dagger"]] if guided else []}
        unit = f"F-v0__ppo__{seed}" + ("__dagger" if guided else "")
        episodes = [_episode(1000 + i, s, c) for i, (s, c) in enumerate(zip(scores, clairvoyant, strict=True))]
        return {"unit": unit, "env_id": "F-v0", "algo": "ppo", "seed": seed, "job": job, "evaluation": {"episodes": episodes}}

    results = {
        "agents": [],
        "evaluations": [
            {
                "track": "robustness",
                "kind": "policy",
                "policy": "lp",
                "env_id": "A-v0",
                "job": {"agent": None},
                "evaluation": {"episodes": [_episode(1, 1.05, 1.0), _episode(2, 0.9, 0.8), _episode(3, 1.0, 0.95)]},
            }
        ],
        "track_agents": [
            agent(0, [0.2, 0.4, 0.6], [0.1, 0.3, 0.5], True),
            agent(1, [0.8, 1.0, 0.0], [0.7, 0.9, 0.0], True),
            agent(0, [0.5, 0.5, 0.5], [0.5, 0.5, 0.5], False),
        ],
    }
    summary = track_summary(results)
    lp = summary["robustness"]["A-v0"]["lp"]
    assert lp["kind"] == "reference" and lp["seeds"] == 1 and lp["median"] == 1.0
    assert lp["clairvoyant"]["median"] == 0.95
    assert lp["p05"] == pytest.approx(0.9 + 0.1 * (1.0 - 0.9))  # 5 % of the way from the lowest to the next
    rows = summary["generalisation"]["F-v0"]
    guided = next(row for label, row in rows.items() if "guided" in label)
    pure = next(row for label, row in rows.items() if "guided" not in label)
    assert guided["kind"] == "guided" and pure["kind"] == "agent"  # never pooled with pure RL
    assert guided["seeds"] == 2 and guided["episodes"] == 3
    assert guided["per_seed"] == [0.4, 0.8] and guided["median"] == pytest.approx(0.6)  # median of the seeds' medians
    # pooled 0.0 0.2 0.4 0.6 0.8 1.0: the 5th percentile is a quarter of the way from 0.0 to 0.2
    assert guided["p05"] == pytest.approx(0.05)
    assert guided["clairvoyant"]["per_seed"] == [0.3, 0.7]
    assert guided["success_rate"] == pytest.approx(5 / 6)
    assert pure["median"] == 0.5 and pure["seeds"] == 1


def test_the_full_protocol_trains_every_family_with_its_parameters_hidden_and_a_history():
    from envs.wrappers import wrappers_from_spec

    full = bench.full_protocol()
    hidden = [job for job in full.training if job.tag == bench.HIDDEN_TAG]
    from agents.algorithms import ALGORITHMS

    observed = {
        (job.env_id, job.algo, job.guided_method)
        for job in full.training
        if job.env_id.endswith("Random-v0") and not job.tag and (job.guided or ALGORITHMS[job.algo].on_tracks)
    }
    # every observed family row (pure RL of the on_tracks algorithms, and distilled) has its hidden twin, 5 seeds,
    # on the same held-out episodes
    assert {(job.env_id, job.algo, job.guided_method) for job in hidden} == observed
    for job in hidden:
        assert dict(job.env_kwargs) == {"observe_parameters": False}
        assert job.test_seed == HELD_OUT_SEED and job.test_episodes == 100
        wrappers = dict(job.overrides)["env_wrapper"]
        assert list(wrappers[-1]) == ["envs.wrappers.ObservationHistory"] and wrappers[-1][
            "envs.wrappers.ObservationHistory"
        ] == {"length": 8}
        assert wrappers_from_spec(wrappers)  # a spec the trainer accepts
    assert len(hidden) == 5 * len(observed)


def test_a_hidden_family_row_is_its_own_row_on_the_track():
    from experiments.tracks import track_entries

    def run(tag):
        episodes = [_episode(1000, 0.5)]
        return {
            "unit": f"F-v0__ppo__0{'__' + tag if tag else ''}",
            "env_id": "F-v0",
            "algo": "ppo",
            "seed": 0,
            "job": {"tag": tag},
            "evaluation": {"episodes": episodes},
        }

    entries = track_entries({"agents": [], "evaluations": [], "track_agents": [run(""), run("hidden")]}, "generalisation")
    labels = sorted(row["label"] for row in entries["F-v0"])
    assert labels == ["PPO", "PPO, parameters hidden (a history of its observations)"]


def test_evaluations_in_two_workers_score_what_one_process_scores(finished, tmp_path):
    """``jobs`` 2: each env's evaluations are one worker's task; every file is the one the sequential run wrote."""
    import shutil

    runner = finished["runner"]
    results = tmp_path / "results"
    shutil.copytree(runner.results_dir, results)
    shutil.rmtree(results / runner.protocol.name / "evaluations")
    lines: list[str] = []
    # parts of 2 episodes: the 3-episode evaluations in two parts (episodes 0-1 and 2), the 2-episode ones in one
    copy = BenchmarkRun(runner.protocol, results, tmp_path / "runs", jobs=2, log=lines.append, evaluation_part_episodes=2)
    pending = copy.pending_evaluations()
    replays = {(job.env_id, job.env_kwargs) for job in pending if job.worst}
    parts = {(job.env_id, job.env_kwargs, start) for job in pending if not job.worst for start in range(0, job.episodes, 2)}
    assert replays and any(job.episodes == 3 and not job.worst for job in pending)  # so that both kinds of task run
    copy.run_evaluations()
    assert copy.pending_evaluations() == []
    assert sum("in worker pid" in line for line in lines) == len(replays) + len(parts)
    assert any(", episodes 2-2 (" in line for line in lines)
    done = [line for line in lines if line.startswith("done: ")]
    total = len(runner.protocol.evaluations)
    assert len(done) == total and not any("agents finished" in line for line in done)
    # counted as evaluations, not agents, one more on every line (a worker's batch of replays too)
    assert [line.rsplit("(", 1)[1] for line in done] == [
        f"{k}/{total} track evaluations finished)" for k in range(1, total + 1)
    ]
    assert not (tmp_path / "runs" / runner.protocol.name / "evaluation_parts").exists() or not any(
        (tmp_path / "runs" / runner.protocol.name / "evaluation_parts").iterdir()
    )  # put together, then removed
    for job in runner.protocol.evaluations:
        ours, theirs = (json.loads(run.evaluation_path(job).read_text()) for run in (copy, runner))
        for record in (ours, theirs):
            record.pop("seconds", None)
            record["evaluation"].pop("model", None)  # the copy's own folder
        assert ours == theirs, (job.name, _difference(ours, theirs))


def _difference(first, second, where=""):
    """The first path at which two JSON values differ, with both values (for the assertion's message)."""
    if isinstance(first, dict) and isinstance(second, dict):
        for key in sorted(set(first) | set(second)):
            if first.get(key) != second.get(key):
                return _difference(first.get(key), second.get(key), f"{where}.{key}")
    if isinstance(first, list) and isinstance(second, list) and len(first) == len(second):
        for index, (a, b) in enumerate(zip(first, second, strict=True)):
            if a != b:
                return _difference(a, b, f"{where}[{index}]")
    return where, first, second


def test_the_report_gives_each_family_row_its_score_per_eigenvalue_regime():
    """Issue 28: where a policy loses, per regime of k. Joints chosen by hand: with m = b = 1 the reduced mass is
    mu = 1/2, so d = 1 gives zeta = d / (2 mu) = 1 against omega = sqrt(k / mu): real eigenvalues for k < 1/2,
    coincident at k = 1/2, complex above."""
    from experiments.sections import SECTIONS
    from experiments.tracks import _regimes

    def episode(k, score):
        parameters = {"m": 1.0, "b": 1.0, "k": k, "d": 1.0, "u_max": 1.0}
        return {**_episode(0, score), "parameters": parameters}

    rows = [
        {
            "label": "PPO + DAgger",
            "kind": "guided",
            "episodes": [episode(0.25, 0.9), episode(0.25, 0.7), episode(0.5, 0.0), episode(2.0, 0.95)],
        }
    ]
    section = SECTIONS["rest-to-rest"]
    assert [section.family_group(e) for e in rows[0]["episodes"]] == [
        "real eigenvalues",
        "real eigenvalues",
        "coincident eigenvalues",
        "complex eigenvalues",
    ]
    lines = _regimes(rows, section)
    assert lines[2] == "| policy | real eigenvalues | coincident eigenvalues | complex eigenvalues |"
    assert lines[4] == "| PPO + DAgger | 0.800, 100% arrive (2) | 0.000, 0% arrive (1) | 0.950, 100% arrive (1) |"
    assert _regimes([{**rows[0], "episodes": [_episode(0, 0.5)]}], section) == []  # episodes without parameters


def test_a_track_agents_row_has_its_units_selected_and_final_models_budget_and_shipped_folders(tmp_path):
    """A family's agent row carries what a preset's agent row has (issue 26's fields), from its units' records."""
    from experiments.tracks import track_summary

    def evaluation(scores):
        return {"episodes": [_episode(1_000_000 + i, s) for i, s in enumerate(scores)]}

    def unit(seed, selected, final, clone):
        name = f"F-v0__ppo__{seed}__dagger"
        shipped = {}
        for part in ("selected", "final"):
            (tmp_path / "shipped" / name / part).mkdir(parents=True)
            shipped[part] = f"shipped/{name}/{part}"
        return {
            "unit": name,
            "env_id": "F-v0",
            "algo": "ppo",
            "seed": seed,
            "job": {"tag": "", "guided": [["method", "dagger"]]},
            "pure_rl": False,
            "timesteps": 1024,
            "budget": {"decisions": 1000, "source": "n_timesteps of its block in ppo.yml"},
            "checkpoints_compared": 7,
            "test": {"first_seed": 1_000_000},
            "evaluation": evaluation(selected),
            "selected": {"evaluation": evaluation(selected), "timesteps": 512},
            "final": {"evaluation": evaluation(final), "timesteps": 1024},
            "guided": {"clone": {"evaluation": evaluation(clone)}, "selected_is_clone": seed == 0},
            "shipped": shipped,
        }

    results = {
        "folder": str(tmp_path),
        "agents": [],
        "evaluations": [],
        "track_agents": [
            unit(1, [0.8, 1.0, 0.0], [0.1, 0.2, 0.3], [0.0, 0.0, 0.9]),
            unit(0, [0.2, 0.4, 0.6], [0.9, 0.9, 0.9], [0.2, 0.4, 0.6]),
        ],
    }
    row = next(iter(track_summary(results)["generalisation"]["F-v0"].values()))
    assert row["kind"] == "guided" and row["pure_rl"] is False
    assert row["test_episodes"] == 3 and row["test_first_seed"] == 1_000_000
    assert row["median"] == row["selected"]["median"] == pytest.approx(0.6)  # the track's score is the selected model's
    assert row["final"]["median"] == pytest.approx((0.2 + 0.9) / 2)  # medians 0.9 (seed 0) and 0.2 (seed 1)
    assert row["clone"]["median"] == pytest.approx((0.4 + 0.0) / 2)
    assert row["selected_is_clone"] == {"seeds": 1, "of": 2}
    assert row["row"] == "DAgger clone, then PPO (the clone selected on 1 of 2 seeds)"  # named by what happened
    assert row["budget_decisions"] == 1000 and row["decisions"] == 1024 and row["checkpoints_compared"] == 7
    assert [entry["seed"] for entry in row["units"]] == [0, 1]
    assert [entry["final"] for entry in row["units"]] == [pytest.approx(0.9), pytest.approx(0.2)]
    assert row["shipped_missing"] == []
    for entry in row["shipped"]:
        for part in ("selected", "final"):
            assert Path(entry[part]).is_dir() and entry[part].endswith(f"F-v0__ppo__{entry['seed']}__dagger/{part}")


def test_a_guided_track_row_is_named_by_what_happened_on_either_track():
    """Issue 26 item 5 on the tracks: a distilled row whose clone every unit kept says RL did not improve it, in the
    generalisation table and in the robustness table (there from the units scored under the disturbance)."""
    from experiments.tracks import _table_line, track_entries, track_summary

    def unit(seed):
        episodes = [_episode(1_000_000 + i, 0.9) for i in range(3)]
        return {
            "unit": f"F-v0__ppo__{seed}__dagger",
            "env_id": "F-v0",
            "algo": "ppo",
            "seed": seed,
            "job": {"tag": "", "guided": [["method", "dagger"]]},
            "evaluation": {"episodes": episodes},
            "guided": {"clone": {"evaluation": {"episodes": episodes}}, "selected_is_clone": True},
        }

    units = [unit(0), unit(1)]
    disturbed = [
        {
            "track": "robustness",
            "kind": "agent",
            "env_id": "F-v0",
            "job": {"agent": run["unit"]},
            "evaluation": {"algo": "ppo", "episodes": run["evaluation"]["episodes"]},
        }
        for run in units
    ]
    results = {"folder": ".", "agents": units, "evaluations": disturbed, "track_agents": units}
    named = "DAgger clone; RL did not improve it"
    assert [row["row"] for row in track_summary(results)["generalisation"]["F-v0"].values()] == [named]
    assert [row["row"] for row in track_summary(results)["robustness"]["F-v0"].values()] == [f"{named}, trained undisturbed"]
    for track, name in (("generalisation", named), ("robustness", f"{named}, trained undisturbed")):
        (row,) = track_entries(results, track)["F-v0"]
        assert _table_line("F-v0", row, False).split("|")[2].strip() == name
    units[1]["guided"] = {}  # a unit that recorded no clone: the row is named by its method only
    (row,) = track_entries(results, "generalisation")["F-v0"]
    assert _table_line("F-v0", row, False).split("|")[2].strip() == "PPO + DAgger (guided)"


def test_the_track_table_gives_a_seeded_row_its_interval_over_seeds_and_a_policy_its_interval_over_episodes():
    """Two seeds of medians 0.4 and 0.8: the row's median is 0.6 with an interval over n = 2 runs (not over its six
    pooled episodes, which would ignore the spread between seeds); a policy's is over its episodes."""
    from experiments.tracks import _table_line

    def episodes(run, scores):
        return [{**_episode(1000 + i, s), "run": run} for i, s in enumerate(scores)]

    seeded = {"label": "PPO", "kind": "agent", "runs": {0, 1}, "records": [],
              "episodes": episodes(0, [0.2, 0.4, 0.6]) + episodes(1, [0.8, 1.0, 0.0])}  # fmt: skip
    cells = [cell.strip() for cell in _table_line("F-v0", seeded, False).split("|")[1:-1]]
    assert cells[2] == "6 (2 seeds)" and cells[3] == "0.6000"  # not the pooled median 0.5
    assert cells[4].endswith("(bootstrap range, n = 2 runs: not a CI)")  # two seeds: not called a 95 % CI
    low, high = (float(v) for v in cells[4].split("]")[0].strip("[").split(","))
    assert 0.4 <= low <= 0.6 <= high <= 0.8  # a resample of the two seeds' medians
    policy = {"label": "lp", "kind": "reference", "runs": {None}, "records": [], "episodes": episodes(None, [0.9, 1.0, 0.95])}
    cells = [cell.strip() for cell in _table_line("F-v0", policy, False).split("|")[1:-1]]
    assert cells[2] == "3" and cells[3] == "0.9500" and cells[4].endswith("(95 % CI, n = 3 episodes)")


def test_a_policy_row_of_the_track_table_gives_the_interval_of_its_median_not_of_its_iqm():
    """70 episodes at 1 and 30 at 0: the median is 1, and a resample of 100 has at most 50 ones with probability
    below 1e-4, so the 95 % interval of the median is [1, 1]; the IQM (middle 50 episodes: 5 zeros) is 0.9 and its
    interval lies below 1. The column is named the interval of the median (it had shown the IQM's)."""
    from experiments.tracks import _table_line

    scores = [1.0] * 70 + [0.0] * 30
    policy = {"label": "lp", "kind": "reference", "runs": {None}, "records": [],
              "episodes": [{**_episode(1000 + i, s), "run": None} for i, s in enumerate(scores)]}  # fmt: skip
    cells = [cell.strip() for cell in _table_line("F-v0", policy, False).split("|")[1:-1]]
    assert cells[3] == "1.0000" and cells[5] == "0.9000"
    assert cells[4] == "[1.0000, 1.0000] (95 % CI, n = 100 episodes)"


DISTURBED = (
    ("ViscoElasticRestToRestA-v0", (("force_noise", 0.1),), ("lp", "lp-open-loop")),
    ("VSAEnergyPumpingLinearT2-v0", (("torque_noise", 0.2),), ("open-loop", "optimal")),
)


def _fresh_caches(monkeypatch):
    """Empty optimum and clairvoyant caches, as a worker process starts with (a bound reused from another test's
    episode records that test's LP count, not the one a fresh solve gives)."""
    from agents.problems import base
    from agents.problems.energy_pumping import problem as pumping
    from agents.problems.rest_to_rest import problem as rest

    monkeypatch.setattr(base, "_OPTIMA", {})
    monkeypatch.setattr(rest, "_CLAIRVOYANT", {})
    monkeypatch.setattr(pumping, "_BOUNDS", {})


def test_evaluations_in_parts_give_disturbed_episodes_the_scores_and_bounds_of_one_process(tmp_path, monkeypatch):
    """Issue 28's clairvoyant bounds are cached per episode and shared by the policies scored on it; in parts (here
    of 2 of 3 episodes, each part one worker's task) every file is the one-process file, episode for episode."""
    evaluations = tuple(
        EvaluationJob(f"{env_id}__{policy}__disturbed", "robustness", env_id, kwargs, 3, HELD_OUT_SEED, policy=policy)
        for env_id, kwargs, policies in DISTURBED
        for policy in policies
    )
    protocol = Protocol("parts", (), 0, presets=(), curves=(), evaluations=evaluations)
    _fresh_caches(monkeypatch)
    one = BenchmarkRun(protocol, results_dir=tmp_path / "one", runs_dir=tmp_path / "runs", log=lambda _: None)
    one.run_evaluations()
    lines: list[str] = []
    parted = BenchmarkRun(
        protocol, tmp_path / "parted", tmp_path / "runs", jobs=2, log=lines.append, evaluation_part_episodes=2
    )
    parted.run_evaluations()
    assert sum("in worker pid" in line for line in lines) == 4  # two envs, two parts each
    for job in evaluations:
        ours, theirs = (json.loads(run.evaluation_path(job).read_text()) for run in (parted, one))
        assert [e["episode"] for e in ours["evaluation"]["episodes"]] == [0, 1, 2]
        assert all("score_clairvoyant" in e for e in ours["evaluation"]["episodes"])
        for record in (ours, theirs):
            record.pop("seconds")
        assert ours == theirs, (job.name, _difference(ours, theirs))


def test_an_interrupted_evaluations_written_parts_are_kept_and_a_stale_part_is_redone(tmp_path):
    """After an interruption the parts already written are put together without running them again; a part of
    another model (or job) is not taken for one of this evaluation's."""
    from experiments.units import evaluation_part

    job = EvaluationJob(
        "A__lp", "robustness", "ViscoElasticRestToRestA-v0", (("force_noise", 0.1),), 3, HELD_OUT_SEED, policy="lp"
    )
    protocol = Protocol("parts", (), 0, presets=(), curves=(), evaluations=(job,))
    lines: list[str] = []
    run = BenchmarkRun(protocol, tmp_path / "results", tmp_path / "runs", jobs=2, log=lines.append, evaluation_part_episodes=2)
    written = evaluation_part(job, None, 0, 2)
    run.part_path(job, 0, 2).parent.mkdir(parents=True)
    run.part_path(job, 0, 2).write_text(json.dumps(written))
    stale = evaluation_part(job, None, 2, 3)
    stale["model"] = "somewhere/else"  # the part of another model: redone
    run.part_path(job, 2, 3).write_text(json.dumps(stale))
    run.run_evaluations()
    assert (
        [line for line in lines if "in worker pid" in line]
        == [line for line in lines if "episodes 2-2 (1 evaluations) in worker pid" in line]
        != []
    )  # only the stale part ran
    result = json.loads(run.evaluation_path(job).read_text())
    assert [e["seed"] for e in result["evaluation"]["episodes"]] == [HELD_OUT_SEED, HELD_OUT_SEED + 1, HELD_OUT_SEED + 2]
    assert result["evaluation"]["episodes"][:2] == [
        {**record, **score} for record, score in zip(written["records"], written["scores"], strict=True)
    ]
    assert not run.parts_folder(job).exists()


def test_parts_that_do_not_cover_an_evaluation_once_are_refused():
    from experiments.units import assembled_evaluation

    job = EvaluationJob("A__lp", "robustness", "ViscoElasticRestToRestA-v0", (), 4, HELD_OUT_SEED, policy="lp")
    part = {"policy": "lp", "extra": {}, "records": [], "scores": [], "seconds": 0.0}
    for ranges in ([(0, 2)], [(0, 2), (1, 4)], [(0, 2), (3, 4)], [(0, 2), (2, 5)]):
        with pytest.raises(ValueError, match="cover episodes"):
            assembled_evaluation(job, [{**part, "start": a, "stop": b} for a, b in ranges])
    with pytest.raises(ValueError, match="evaluation_part_episodes"):
        BenchmarkRun(Protocol("parts", (), 0, presets=(), curves=()), Path("r"), Path("s"), evaluation_part_episodes=0)


def test_the_worst_episodes_of_an_agent_scored_under_a_disturbance_name_its_training_seed():
    """An evaluation of a preset's agent under the disturbance names the agent by its unit (``..__ppo__3__bc``): the
    worst episodes give the seed of the unit's record (3), not the last part of that name ("bc", as they did)."""
    from experiments.tracks import _add, _worst

    entries: dict = {}
    for seed, scores in ((3, [0.9, 0.2]), (4, [0.5, 0.95])):
        unit = {"seed": seed, "algo": "ppo"}
        episodes = [_episode(1000 + i, s) for i, s in enumerate(scores)]
        _add(entries, "F-v0", "BC clone, then PPO", "guided", episodes, f"F-v0__ppo__{seed}__bc", named_by=unit)
    _add(entries, "F-v0", "PPO", "agent", [_episode(1000, 0.1)], 0, record={"seed": 0, "algo": "ppo"})
    lines = _worst(entries["F-v0"], None, kind="guided")
    assert lines[2:5] == [
        "- episode seed 1001 (agent seed 3): score 0.200",
        "- episode seed 1000 (agent seed 4): score 0.500",
        "- episode seed 1000 (agent seed 3): score 0.900",
    ]
    assert _worst(entries["F-v0"], None)[2] == "- episode seed 1000 (agent seed 0): score 0.100"
