"""The benchmark and its report on a tiny budget: numbers in the tables, rebuilds, resumption, Ray."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

from agents.problems import PROBLEMS
from experiments import benchmark as bench
from experiments import orchestration, units
from experiments.benchmark import Protocol, TrainingJob
from experiments.cli import main
from experiments.orchestration import BenchmarkRun
from experiments.protocol_schema import PROTOCOLS_FILE, ProtocolError
from experiments.report import build_report
from experiments.result_files import json_default


def tiny_protocol(name: str = "tiny") -> Protocol:
    jobs = (
        TrainingJob("ViscoElasticRestToRestA-v0", "ppo", 0, 64, 32, test_episodes=3),
        TrainingJob("VSAEnergyPumpingLinearT2-v0", "sac", 0, 64, 32, test_episodes=3),
    )
    presets = ("ViscoElasticRestToRestA-v0", "VSAEnergyPumpingLinearT2-v0", "VSAThrowingLinearT2-v0")
    return Protocol(name, jobs, curve_points=4, presets=presets, budget=bench.Budget(validation_episodes=1, test_episodes=3))


def shrink(resolved_hyperparams):
    """Wrap TrainConfig.resolved_hyperparams so that every training uses tiny networks and batches."""

    def small(self):
        raw, hyperparams = resolved_hyperparams(self)
        if self.algo == "ppo":
            hyperparams.n_envs = 2
            hyperparams.model_kwargs.update(n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]})
        else:
            hyperparams.model_kwargs.update(learning_starts=16, batch_size=16, policy_kwargs={"net_arch": [8]})
        return raw, hyperparams

    return small


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A whole tiny benchmark, run once for the tests of this module."""
    root = tmp_path_factory.mktemp("bench")
    from agents import train as train_module

    mp = pytest.MonkeyPatch()
    mp.setattr(train_module.TrainConfig, "resolved_hyperparams", shrink(train_module.TrainConfig.resolved_hyperparams))
    runner = BenchmarkRun(tiny_protocol(), results_dir=root / "results", runs_dir=root / "runs", log=lambda _: None)
    runner.run_references()
    runner.run_training()
    mp.undo()
    report = build_report(runner.folder, root / "report")
    return {"root": root, "runner": runner, "report": report}


def test_report_tables_hold_the_numbers_of_the_run_files(finished):
    text = finished["report"].read_text()
    folder = finished["runner"].folder
    for path in sorted((folder / "agents").glob("*.json")):
        result = json.loads(path.read_text())
        score = result["selected"]["evaluation"]["summary"]["median"]  # the headline: the selected model
        algo = result["algo"].upper()
        rows = [line for line in text.splitlines() if f"| {algo} (1 seed) |" in line]
        assert rows, f"no row for {algo}"
        assert any(f"| {score:.4f} |" in row for row in rows), (score, rows)
        assert any(f"{result['timesteps']:,}" in row for row in rows)
    reference = json.loads((folder / "references" / "ViscoElasticRestToRestA-v0.json").read_text())
    assert f"{reference['optimum']['final_time']:.4f}" in text
    # the LP's row is on the preset's test episodes, as the agents' rows are: its first test episode's arrival time
    assert f"| {reference['test_policies']['lp']['episodes'][0]['time']:.2f} |" in text
    for figure in re.findall(r"\(figures/([^)]+)\)", text):
        assert (finished["report"].parent / "figures" / figure).exists(), figure


def test_report_says_how_coarse_a_rest_to_rest_score_is(finished):
    text = finished["report"].read_text()
    folder = finished["runner"].folder
    steps = json.loads((folder / "references" / "ViscoElasticRestToRestA-v0.json").read_text())["discrete"]["steps"]
    assert f"N* = {steps} steps of 0.05 s; one step late scores {steps / (steps + 1):.4f}" in text


def test_the_lateness_a_score_of_0_99_allows_is_counted_from_n_star():
    from experiments.sections.rest_to_rest import RestToRestSection

    def notes(steps):
        references = {"X": {"title": "joint", "discrete": {"steps": steps, "dt": 0.05, "success": True}}}
        return "\n".join(RestToRestSection().table_notes({"references": references}, ["X"]))

    # 182/183 = 0.99454 >= 0.99 > 182/184; 300/303 = 0.990099 >= 0.99 > 300/304; 99 would need 100/99 steps
    assert "one step late scores 0.9945, two 0.9891: a score of 0.99 allows 1 step late." in notes(182)
    assert "allows 3 steps late." in notes(300)
    assert "allows 1 step late." in notes(99)
    assert "allows 0 steps late." in notes(98)
    failed = {"X": {"title": "joint", "discrete": {"steps": None, "dt": 0.05, "success": False}}}
    assert RestToRestSection().table_notes({"references": failed}, ["X"]) == []


def test_report_rebuilds_identically_from_the_files(finished, tmp_path, capsys):
    folder = finished["runner"].folder
    assert main(["report", str(folder), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "report.md").read_text() == finished["report"].read_text()


def test_report_json_holds_the_numbers_of_the_run_files(finished, capsys):
    folder = finished["runner"].folder
    assert main(["report", str(folder), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["presets"]
    assert set(summary) == set(finished["runner"].protocol.presets)
    for path in sorted((folder / "agents").glob("*.json")):
        result = json.loads(path.read_text())
        entry = summary[result["env_id"]][result["algo"]]
        assert entry["kind"] == "agent" and entry["seeds"] == 1 and entry["pure_rl"] is True
        # the selected and the final model, each scored on the unit's test episodes
        assert entry["test_episodes"] == result["test"]["episodes"] == len(result["selected"]["evaluation"]["episodes"])
        for part in ("selected", "final"):
            assert entry[part]["median"] == result[part]["evaluation"]["summary"]["median"], part
            assert entry[part]["ci95"]["n_runs"] == 1 and entry[part]["ci95"]["level"] is None  # one seed: no CI
        (seed,) = entry["per_seed"]
        assert seed["seed"] == result["seed"] and seed["selected"] == result["selected"]["evaluation"]["summary"]["median"]
        assert seed["final"] == result["final"]["evaluation"]["summary"]["median"]
        assert entry["decisions"] == result["timesteps"] and entry["budget_decisions"] == result["budget"]["decisions"]
        assert entry["checkpoints_compared"] == result["checkpoints_compared"]
        # the measured clocks (which no longer stop a unit: its budget is in decisions)
        assert entry["train_seconds"] == pytest.approx(result["train_seconds"])
        assert entry["cpu_seconds"] == pytest.approx(result["cpu_seconds"])
        # the shipped models, found from the protocol folder the record names them relative to
        assert entry["shipped_missing"] == []
        assert all(Path(entry["shipped"][0][part]).is_dir() for part in ("selected", "final"))
    reference = json.loads((folder / "references" / "VSAThrowingLinearT2-v0.json").read_text())
    throwing = summary["VSAThrowingLinearT2-v0"]
    assert throwing["optimal"]["kind"] == "reference" and throwing["stiff"]["kind"] == "baseline"
    assert throwing["optimal"]["median"] == reference["policies"]["optimal"]["summary"]["median"]
    # a reference's recorded interval is its IQM's, and the summary names it so (an agent's ``ci95`` is its median's)
    for name, entry in throwing.items():
        if entry["kind"] in ("reference", "baseline"):
            tested = reference.get("test_policies") or {}
            s = (tested[name] if name in tested else reference["policies"][name])["summary"]
            assert entry["iqm_ci95"] == [s["ci95_low"], s["ci95_high"]] and "ci95" not in entry, name


def test_report_rewrites_the_readme_table_from_the_json(finished, tmp_path, capsys):
    from experiments.summary import END, START

    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{START}\nstale\n{END}\n\nafter\n")
    assert main(["report", str(finished["runner"].folder), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "stale" not in text and text.startswith("# title") and text.endswith("after\n")
    result = json.loads((finished["runner"].folder / "agents" / "VSAEnergyPumpingLinearT2-v0__sac__0.json").read_text())
    header = next(line for line in text.splitlines() if line.startswith("| row | pure RL |"))
    column = [cell.strip() for cell in header.split("|")].index("`VSAEnergyPumpingLinearT2-v0`")
    row = next(line for line in text.splitlines() if line.startswith("| SAC | yes |"))  # pure RL
    cell = [cell.strip() for cell in row.split("|")][column]
    selected, final = (result[part]["evaluation"]["summary"]["median"] for part in ("selected", "final"))
    assert cell.startswith(f"{selected:.3f} [") and "(bootstrap range, n = 1 run: not a CI)" in cell  # 1 seed: no CI
    assert cell.endswith(f"; final {final:.3f}; {result['budget']['decisions']} decisions"), cell
    assert "rewritten" in capsys.readouterr().out
    assert main(["report", str(finished["runner"].folder), "--readme", str(readme)]) == 0
    assert "already up to date" in capsys.readouterr().out
    readme.write_text("no markers\n")
    assert main(["report", str(finished["runner"].folder), "--readme", str(readme)]) == 2
    assert "no results block" in capsys.readouterr().err


def test_the_figures_replay_the_learned_episode_at_every_env_step(finished):
    """The recorded decisions, replayed in the env, pass through every recorded state; a changed record does not."""
    import copy

    from experiments.report import decision_period, replay_at_env_steps
    from experiments.report_tools import learned_source

    for path in sorted((finished["runner"].folder / "agents").glob("*.json")):
        run = json.loads(path.read_text())
        # the figures draw the selected model's episode from the paper's exact start, the optimum's start
        episode, options = learned_source(run)
        assert episode is run["selected"]["nominal"]["episodes"][0] and options == {"start": "nominal"}, path.name
        assert episode["actions"], f"{path.name}: the selected model's nominal episode records no trajectory"
        replayed = replay_at_env_steps(run, episode, options)
        assert replayed is not None, path.name
        states, _ = replayed
        repeat = decision_period(run)
        assert states.shape[0] > len(episode["actions"]) * (repeat - 1)
        assert states[0].tolist() == pytest.approx(episode["states"][0])
        assert states[-1].tolist() == pytest.approx(episode["states"][-1])
        tampered = copy.deepcopy(episode)
        tampered["actions"][0] = -tampered["actions"][0] if tampered["actions"][0] != 0 else 1.0
        assert replay_at_env_steps(run, tampered, options) is None
        assert replay_at_env_steps(run, episode) is None  # from the start the seed draws, it is another episode


def test_a_rerun_on_finished_runs_does_no_training(finished, monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("a finished unit was redone")

    monkeypatch.setattr(orchestration, "training_result", forbidden)
    monkeypatch.setattr(orchestration, "reference_result", forbidden)
    monkeypatch.setattr(orchestration, "curve_result", forbidden)
    runner = finished["runner"]
    rerun = BenchmarkRun(runner.protocol, runner.results_dir, runner.runs_dir, log=lambda _: None)
    assert rerun.pending_training() == []
    rerun.run_references()
    rerun.run_training()
    assert rerun.done == []


def test_a_unit_whose_job_changed_is_trained_again(finished):
    from dataclasses import replace

    runner = finished["runner"]
    first, second = runner.protocol.training
    changed = replace(runner.protocol, training=(replace(first, wall_clock_budget=300.0), second))
    lines: list[str] = []
    rerun = BenchmarkRun(changed, runner.results_dir, runner.runs_dir, log=lines.append)
    assert rerun.pending_training() == [changed.training[0]]  # same name, another budget: not done
    assert any("wall_clock_budget differ" in line for line in lines)
    # a file recorded before a field existed counts as that field's default
    path = rerun.agent_path(second)
    record = json.loads(path.read_text())
    record["job"].pop("guided")
    path.write_text(json.dumps(record))
    assert second not in rerun.pending_training()
    # a change of the YAML block (e.g. tuned settings) is another job too
    original = path.read_text()
    record["config"]["hyperparams"]["learning_rate"] = 0.123
    path.write_text(json.dumps(record))
    assert second in rerun.pending_training()
    assert any("hyperparameters (the YAML block)" in line for line in lines)
    path.write_text(original)


def test_a_rerun_of_the_full_command_on_finished_runs_does_no_training(finished, monkeypatch, tmp_path, capsys):
    def forbidden(*args, **kwargs):
        raise AssertionError("a finished unit was redone")

    runner = finished["runner"]
    monkeypatch.setitem(
        bench.PROTOCOLS, "full", lambda: Protocol("tiny", runner.protocol.training, 4, runner.protocol.presets)
    )
    monkeypatch.setattr(orchestration, "training_result", forbidden)
    monkeypatch.setattr(orchestration, "reference_result", forbidden)
    monkeypatch.setattr(orchestration, "curve_result", forbidden)
    arguments = ["benchmark", "--full", "--results", str(runner.results_dir), "--runs", str(runner.runs_dir)]
    assert main([*arguments, "--out", str(tmp_path / "report"), "--quiet"]) == 0
    assert "2 of 2 training runs already finished; 0 to go" in capsys.readouterr().out
    assert (tmp_path / "report" / "report.md").exists()


def test_a_presets_own_guided_settings_and_hyperparameters_apply_to_it_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    from agents.problems import PROBLEMS

    problem = PROBLEMS["rest-to-rest"]
    first, *others = problem.presets
    monkeypatch.setattr(type(problem), "guided_preset_settings", {first: {"epochs": 7}})
    monkeypatch.setattr(type(problem), "guided_preset_hyperparameters", {first: {"gamma": 0.9}})
    jobs = [job for job in bench.guided_jobs(bench.Budget()) if job.env_id in problem.presets]
    for job in jobs:
        settings, overrides = dict(job.guided), dict(job.overrides)
        mine = job.env_id == first
        assert (settings["epochs"] == 7) is mine and (overrides.get("gamma") == 0.9) is mine
        # the problem's own settings and hyperparameters stay under the preset's
        assert {key: settings[key] for key in problem.guided_settings if key != "epochs"} == {
            key: value for key, value in problem.guided_settings.items() if key != "epochs"
        }
        assert all(overrides[key] == value for key, value in problem.guided_hyperparameters.items())
    assert {job.env_id for job in jobs} == {first, *others}
    monkeypatch.setattr(type(problem), "guided_preset_settings", {"ViscoElasticRestToRestZ-v0": {"epochs": 7}})
    with pytest.raises(ValueError, match=r"guided_preset_settings names ViscoElasticRestToRestZ-v0, not among its presets"):
        bench.guided_jobs(bench.Budget())


def test_the_full_protocol_covers_every_preset_algorithm_and_seed():
    protocol = bench.full_protocol()
    presets = [job for job in protocol.training if job.env_id in bench.ALL_PRESETS and not job.tag and not job.guided]
    assert {(job.env_id, job.algo, job.seed) for job in presets} == {
        (env_id, algo, seed) for env_id in bench.ALL_PRESETS for algo in ("ppo", "sac", "tqc") for seed in range(5)
    }  # TQC: the tuned third algorithm (docs/tuning.md)
    families = [job for job in protocol.training if job.env_id not in bench.ALL_PRESETS and not job.tag and not job.guided]
    assert {job.algo for job in families} == {"ppo", "sac", "tqc"}  # pure RL on the families: all three (issue 28)
    assert {job.algo for job in protocol.training if job.tag} == {"ppo", "sac"}  # hidden and disturbed: two
    from agents.guided import GUIDED
    from agents.problems import PROBLEMS

    guided = [job for job in protocol.training if job.guided]
    families = {family for problem in PROBLEMS.values() for family in problem.families}
    on_presets = [job for job in guided if job.env_id in bench.ALL_PRESETS]
    expected = {(env_id, seed) for env_id in bench.ALL_PRESETS for seed in range(5)}
    assert {(job.env_id, job.seed) for job in on_presets} == expected
    # and the distilled agents of the families (issue 28): DAgger, 5 seeds each
    distilled = [job for job in guided if job.env_id not in bench.ALL_PRESETS]
    assert {(job.env_id, job.seed, job.guided_method) for job in distilled} == {
        (family, seed, "dagger") for family in families for seed in range(5)
    }
    assert all(job.guided_method in GUIDED for job in guided)
    from agents.guided import GuidedContext, guided_method

    for job in guided:  # every problem's guided settings are its method's, in range (the method checks them by name)
        context = GuidedContext(job.env_id, {}, job.seed, 64, lambda: None)  # type: ignore[arg-type,return-value]
        method = guided_method(dict(job.guided), context)
        # a setting introduced since units were recorded is left out of the record at its neutral value
        assert method.settings == {**method.settings_introduced, **units.current_guided_settings(job)}
    tracks = [job for job in protocol.training if job not in presets and not job.guided]
    assert {job.env_id for job in tracks if not job.tag} == families
    assert {job.env_id for job in tracks if job.tag == "disturbed"} == {
        env_id for problem in PROBLEMS.values() if problem.disturbance for env_id in problem.quick_presets
    }
    assert len({job.name for job in protocol.training}) == len(protocol.training)
    # every agent, pure RL or guided, on a preset or a track, trains for its YAML block's decisions (issue 26)
    assert protocol.wall_clock is None and {job.wall_clock_budget for job in protocol.training} == {None}
    assert all(job.timesteps is None for job in protocol.training)
    assert all(job.test_episodes == 100 for job in tracks if not job.tag)  # a family's held-out set
    quick = bench.quick_protocol()
    assert {job.env_id for job in quick.training} == {
        "ViscoElasticRestToRestA-v0",
        "VSAEnergyPumpingLinearT2-v0",
        "VSAThrowingLinearT2-v0",
    }
    assert {job.algo for job in quick.training} == {"ppo", "sac"}
    from agents.algorithms import quick_budget

    assert all(job.timesteps == quick_budget(job.algo, PROBLEMS_OF[job.env_id]) for job in quick.training)
    assert {job.wall_clock_budget for job in quick.training} == {None}


PROBLEMS_OF = {env_id: name for name, problem in PROBLEMS.items() for env_id in problem.presets}
"""Each preset's problem name."""

TINY = (("n_envs", 2), ("n_steps", 16), ("batch_size", 16), ("policy_kwargs", "dict(net_arch=[8])"))


def test_parallel_jobs_and_ray_give_result_files(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is in the 'cluster' extra")
    protocol = Protocol(
        "parallel",
        (TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", 0, 32, 32, overrides=TINY, test_episodes=1),),
        2,
        presets=(),
    )
    pooled = BenchmarkRun(protocol, tmp_path / "results", tmp_path / "runs", jobs=2, log=lambda _: None)
    pooled.run_training()
    assert len(pooled.done) == 1
    # The same sweep on a local Ray instance (a cluster of one machine).
    job = TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", 1, 32, 32, overrides=TINY, test_episodes=1)
    protocol = Protocol("ray", (job,), 2, presets=())
    on_ray = BenchmarkRun(protocol, tmp_path / "results", tmp_path / "runs", jobs=1, ray_address="local", log=lambda _: None)
    try:
        on_ray.run_training()
    finally:
        ray.shutdown()
    result = json.loads(on_ray.agent_path(protocol.training[0]).read_text())
    assert result["seed"] == 1 and result["evaluation"]["summary"]["count"] == 1


def test_benchmark_command_rejects_bad_arguments(capsys):
    assert main(["benchmark"]) == 2
    assert "--quick" in capsys.readouterr().err
    assert main(["benchmark", "--quick", "--jobs", "0"]) == 2


def test_commit_mode_commits_each_result_file_alone_and_waits_for_a_busy_index(tmp_path, monkeypatch):
    import subprocess
    import threading

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.email", "test@example.com"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.name", "test"], check=True)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "unrelated.txt").write_text("staged by someone else")
    subprocess.run(["git", "add", "unrelated.txt"], check=True)
    lock = tmp_path / ".git" / "index.lock"
    lock.write_text("")  # another git command is running ...
    threading.Timer(1.5, lock.unlink).start()  # ... and finishes a moment later
    monkeypatch.setattr(orchestration, "training_result", lambda job, runs_dir: {"env_id": job.env_id, "seed": job.seed})
    protocol = Protocol("commits", (TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", 0, 32, 32),), 2, presets=())
    runner = BenchmarkRun(protocol, tmp_path / "results", tmp_path / "runs", commit=True, log=lambda _: None)
    runner.run_training()
    log = subprocess.run(["git", "log", "--name-only", "--format=%s"], capture_output=True, text=True, check=True).stdout
    assert "benchmark commits: VSAEnergyPumpingLinearT2-v0__ppo__0" in log
    assert "results/commits/agents/VSAEnergyPumpingLinearT2-v0__ppo__0.json" in log
    assert "unrelated.txt" not in log  # only the result file went into the commit
    runner._commit(runner.agent_path(protocol.training[0]), "again")  # already committed: no error, no commit
    assert subprocess.run(["git", "log", "--format=%s"], capture_output=True, text=True).stdout.count("\n") == 1


def test_the_benchmark_command_commits_its_meta_file(tmp_path, monkeypatch, capsys):
    import subprocess

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.email", "test@example.com"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.name", "test"], check=True)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(bench.PROTOCOLS, "full", lambda: Protocol("empty", (), 2, presets=()))
    monkeypatch.setattr(orchestration, "curve_result", lambda problem, points: {"final_times": []})
    assert main(["benchmark", "--full", "--commit", "--quiet", "--out", "report"]) == 0
    log = subprocess.run(["git", "log", "--name-only", "--format=%s"], capture_output=True, text=True, check=True).stdout
    assert "results/empty/meta.json" in log and "results/empty/references/fig6.json" in log
    meta = json.loads((tmp_path / "results" / "empty" / "meta.json").read_text())
    assert len(meta["invocations"]) == 1 and "--full --commit" in meta["invocations"][0]["command"]


def test_only_trains_the_matching_agents_of_the_protocol(finished, monkeypatch, tmp_path, capsys):
    runner = finished["runner"]
    trained: list[str] = []

    def record(job, runs_dir):
        trained.append(job.name)
        return as_trained(runner, job)

    import shutil

    protocol = Protocol("tiny", runner.protocol.training, 4, runner.protocol.presets)
    monkeypatch.setitem(bench.PROTOCOLS, "full", lambda: protocol)
    monkeypatch.setattr(orchestration, "training_result", record)
    results = tmp_path / "results"
    shutil.copytree(runner.results_dir, results)  # the references are done: only the agents are at stake
    for job in protocol.training:
        (results / "tiny" / "agents" / f"{job.name}.json").unlink()
    arguments = ["benchmark", "--full", "--jobs", "1", "--results", str(results), "--runs", str(runner.runs_dir)]
    assert main([*arguments, "--out", str(tmp_path / "report"), "--quiet", "--only", "*__sac__*"]) == 0
    assert trained == ["VSAEnergyPumpingLinearT2-v0__sac__0"]
    assert main([*arguments, "--out", str(tmp_path / "report"), "--only", "nothing*"]) == 2
    assert "--only nothing* matches none" in capsys.readouterr().err


def as_trained(runner, job) -> dict:
    """The finished unit's record as ``units.training_result`` returns it, before the sweep ships it: its shipped
    models' folders absolute (the record names them relative to the protocol folder)."""
    result = json.loads(runner.agent_path(job).read_text())
    return {**result, "shipped": {part: str(runner.folder / path) for part, path in result["shipped"].items()}}


def with_variant(finished, tmp_path, suffix, field, value, median):
    """A copy of the finished results with a variant of the pure PPO agent on rest-to-rest A: the job's
    ``field`` set to ``value`` and another median, under the name ``..__suffix``; returns (results, pure)."""
    import shutil

    results = tmp_path / "results"
    shutil.copytree(finished["runner"].results_dir, results)
    folder = results / "tiny" / "agents"
    pure = json.loads((folder / "ViscoElasticRestToRestA-v0__ppo__0.json").read_text())
    variant = json.loads(json.dumps(pure))
    variant["job"][field] = value
    if field == "guided":  # a guided unit's record says so
        variant.update(kind="guided", pure_rl=False)
    evaluation = variant["selected"]["evaluation"]  # the selected model's test episodes, each scoring ``median``
    for episode in evaluation["episodes"]:
        episode["score"] = median
    evaluation["summary"].update(median=median, mean=median, iqm=median, minimum=median, maximum=median)
    variant["evaluation"] = evaluation  # the record's copy of the selected model's, for old readers
    (folder / f"ViscoElasticRestToRestA-v0__ppo__0__{suffix}.json").write_text(json.dumps(variant))
    return results, pure


def test_guided_agents_get_rows_of_their_own_and_the_summary_labels_them(finished, tmp_path, capsys):
    # another median than the pure agent's: the rows must not be pooled
    results, pure = with_variant(finished, tmp_path, "curriculum", "guided", [["method", "curriculum"]], 0.5)
    assert main(["report", str(results / "tiny"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["presets"]["ViscoElasticRestToRestA-v0"]
    assert summary["ppo"]["kind"] == "agent" and summary["ppo+curriculum"]["kind"] == "guided"
    assert summary["ppo+curriculum"]["selected"]["median"] == 0.5 and summary["ppo+curriculum"]["pure_rl"] is False
    assert summary["ppo"]["selected"]["median"] == pure["selected"]["evaluation"]["summary"]["median"]
    report = build_report(results / "tiny", tmp_path / "report").read_text()
    assert "PPO + start-state curriculum (guided)" in report
    assert "Rows marked (guided) used the optimum in training" in report
    # the summary names the best pure-RL agent, and the guided one apart
    sentence = next(line for line in report.splitlines() if line.startswith("- ") and "PPO is closest" in line)
    assert "Trained with the optimum (not pure RL): PPO + start-state curriculum (guided) 0.500." in sentence


def test_commit_file_reports_an_index_that_stays_busy_instead_of_raising(tmp_path, monkeypatch):
    import subprocess

    from experiments.processes import commit_file

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.email", "test@example.com"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "config", "user.name", "test"], check=True)
    monkeypatch.chdir(tmp_path)
    journal = tmp_path / "study.log"
    journal.write_text("trial 0\n")
    (tmp_path / ".git" / "index.lock").write_text("")  # a git command that never finishes
    assert commit_file(journal, "tuning: trial 0", attempts=2) is False
    (tmp_path / ".git" / "index.lock").unlink()
    journal.write_text("trial 0\ntrial 1\n")
    assert commit_file(journal, "tuning: trial 1") is True  # the next commit takes the file along as it is now
    shown = subprocess.run(["git", "show", "HEAD:study.log"], capture_output=True, text=True, check=True).stdout
    assert shown == "trial 0\ntrial 1\n"


def test_a_tuned_third_algorithm_joins_the_presets_and_the_families_but_not_the_other_tracks():
    from agents.problems import PROBLEMS

    protocol = bench.full_protocol()
    tqc = [job for job in protocol.training if job.algo == "tqc"]
    families = {family for problem in PROBLEMS.values() for family in problem.families}
    assert {(job.env_id, job.seed) for job in tqc} == {
        (env_id, seed) for env_id in (*bench.ALL_PRESETS, *families) for seed in range(5)
    }
    assert not any(job.tag or job.guided for job in tqc)  # neither the hidden or disturbed tracks nor the guided rows
    assert {job.algo for job in bench.quick_protocol().training} == {"ppo", "sac"}  # the quick job keeps its 10 minutes


def test_a_guided_unit_is_trained_again_when_its_methods_defaults_change(tmp_path, monkeypatch):
    from dataclasses import asdict

    from agents.guided.dagger import DAgger

    job = bench.budgeted("ViscoElasticRestToRestA-v0", "ppo", 0, bench.Budget(), guided=(("method", "dagger"),))
    lines: list[str] = []
    runner = BenchmarkRun(Protocol("g", (job,), 2, presets=()), tmp_path / "results", tmp_path / "runs", log=lines.append)
    path = tmp_path / "agent.json"
    record = {
        "job": json.loads(json.dumps(asdict(job), default=json_default)),
        "config": {"hyperparams": units.current_hyperparameters(job)},
        "guided_settings": units.current_guided_settings(job),
    }
    path.write_text(json.dumps(record))
    assert runner._same_job(path, job)
    assert record["guided_settings"]["freeze_statistics"] is True  # the defaults are recorded, not only the job's
    monkeypatch.setitem(DAgger.settings_defaults, "iterations", 12)  # a new default of the method
    assert not runner._same_job(path, job)
    assert any("the guided method's settings" in line for line in lines)
    record.pop("guided_settings")  # a guided agent from before the settings were recorded: redone too
    path.write_text(json.dumps(record))
    assert not runner._same_job(path, job)


def test_a_setting_introduced_later_redoes_only_the_units_that_set_it_to_another_value(tmp_path, monkeypatch):
    """``interior_weight`` did not exist when the first distilled units were recorded: at its neutral value (1, the
    fit as it was) they are the same job; a job that sets another value is another job."""
    from dataclasses import asdict

    from agents.guided.imitation import Imitation

    assert Imitation.settings_introduced == {"interior_weight": 1.0}
    assert Imitation.settings_defaults["interior_weight"] == 1.0
    job = bench.budgeted("ViscoElasticRestToRestA-v0", "ppo", 0, bench.Budget(), guided=(("method", "dagger"),))
    runner = BenchmarkRun(Protocol("g", (job,), 2, presets=()), tmp_path / "results", tmp_path / "runs", log=print)
    settings = units.current_guided_settings(job)
    assert "interior_weight" not in settings and settings["freeze_statistics"] is True
    path = tmp_path / "agent.json"
    record = {
        "job": json.loads(json.dumps(asdict(job), default=json_default)),
        "config": {"hyperparams": units.current_hyperparameters(job)},
        "guided_settings": settings,  # as a unit recorded before the setting existed has them
    }
    path.write_text(json.dumps(record))
    assert runner._same_job(path, job)
    weighted = bench.budgeted(
        "ViscoElasticRestToRestA-v0", "ppo", 0, bench.Budget(), guided=(("method", "dagger"), ("interior_weight", 10.0))
    )
    assert units.current_guided_settings(weighted)["interior_weight"] == 10.0
    record["job"] = json.loads(json.dumps(asdict(weighted), default=json_default))
    path.write_text(json.dumps(record))
    assert not runner._same_job(path, weighted)


def test_a_run_folder_of_another_job_is_moved_aside_not_resumed(tmp_path):
    """A unit redone because its job changed must train afresh: resuming the old run's finished checkpoint
    would hand in the old training under the new job's name (it did, for two guided units, 2026-12-15)."""
    from dataclasses import replace

    job = TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", 0, 64, 32, overrides=TINY)
    runs = tmp_path / "runs"
    first = units.training_result(job, str(runs))
    assert json.loads((runs / job.name / "job.json").read_text()) == units.job_identity(job)
    again = units.training_result(job, str(runs))  # the same job: its finished run is resumed, nothing retrained
    assert again["timesteps"] == first["timesteps"] and not (runs / ".stale").exists()
    changed = replace(job, overrides=(*TINY, ("learning_rate", 0.123)))
    result = units.training_result(changed, str(runs))
    assert result["config"]["hyperparams"]["learning_rate"] == 0.123  # trained under the new job ...
    stale = list((runs / ".stale").iterdir())
    assert len(stale) == 1 and stale[0].name.startswith(job.name)  # ... and the old run kept aside
    assert json.loads((stale[0] / "job.json").read_text()) == units.job_identity(job)


def test_each_unit_records_the_machine_and_its_speed_probe(finished):
    for path in sorted((finished["runner"].folder / "agents").glob("*.json")):
        machine = json.loads(path.read_text())["machine"]
        assert machine["cpus"] >= 1 and machine["platform"]
        assert set(machine["speed"]) == {"torch_ms", "python_ms"}
        assert all(0.0 < value < 60_000.0 for value in machine["speed"].values())
    assert "| machine (platform) | agents |" in finished["report"].read_text()


def test_the_speed_probe_leaves_torch_threads_as_they_were():
    import torch

    from experiments.machine import speed_probe

    before = torch.get_num_threads()
    probe = speed_probe(repeats=3)
    assert torch.get_num_threads() == before and probe["torch_ms"] > 0.0 and probe["python_ms"] > 0.0


def test_the_machines_table_attributes_old_units_to_the_invocation_they_ran_in():
    from experiments.report import machine_lines, unit_machine

    invocations = [
        {"date": "2026-12-13 15:19 UTC", "machine": "x86_64, 2 cores, Linux-fast, Python 3.11.7"},
        {"date": "2026-12-21 12:53 UTC", "machine": "x86_64, 2 cores, Linux-slow, Python 3.11.7"},
    ]

    def run(name, created, rate, machine=None, algo="ppo"):
        record = {"run_dir": name, "algo": algo, "kind": "agent", "wall_clock_budget": 300.0, "timesteps": rate * 300,
                  "train_seconds": 300.0, "config": {"created": created}}  # fmt: skip
        return {**record, "machine": machine} if machine else record

    old = run("a", "2026-12-15T06:58:12+00:00", 4000)
    new = run("b", "2026-12-21T13:00:00+00:00", 800, {"platform": "Linux-slow", "speed": {"torch_ms": 40.0, "python_ms": 9.0}})
    assert unit_machine(old, invocations) == ("Linux-fast", None)
    assert unit_machine(new, invocations) == ("Linux-slow", {"torch_ms": 40.0, "python_ms": 9.0})
    sac = run("c", "2026-12-15T07:30:00+00:00", 500, algo="sac")
    text = "\n".join(machine_lines({"meta": {"invocations": invocations}, "agents": [old, new, sac], "track_agents": []}))
    assert "| Linux-fast | 2 | not recorded | PPO 4,000 (1 agent); SAC 500 (1 agent) |" in text
    assert "| Linux-slow | 1 | 40.0, 9.0 (1 agent) | PPO 800 (1 agent) |" in text


def test_decision_counts_are_written_in_two_significant_figures():
    from experiments.report_tools import decisions_text

    cases = {0: "0", 64: "64", 999: "999", 1_000: "1 k", 18_229: "18 k", 250_123: "250 k", 999_999: "1 M", 1_449_728: "1.4 M"}
    assert {count: decisions_text(count) for count in cases} == cases


WALL_CLOCK = bench.Budget("wall_clock", 300.0)
"""The old protocols' budget: the output-layer search runs in a share of its seconds."""


def test_the_searched_row_is_a_wall_clock_protocols_and_the_measured_protocol_has_none(monkeypatch):
    from agents.problems import PROBLEMS
    from agents.search import SEARCH_DEFAULTS

    assert not [job for job in bench.full_protocol().training if job.search]  # a post-RL search for all or none: none
    with pytest.raises(ValueError, match="a searched row needs a wall_clock protocol"):
        bench.search_jobs(bench.Budget())
    searched = bench.search_jobs(WALL_CLOCK, (0, 1, 2))
    assert {(job.env_id, job.seed) for job in searched} == {
        (env_id, seed) for problem in PROBLEMS.values() for env_id in problem.searched_presets for seed in (0, 1, 2)
    }
    assert searched and all(job.algo == "ppo" and not job.guided and not job.tag for job in searched)  # pure RL
    assert all(job.name.endswith("__search") for job in searched)
    assert all(job.wall_clock_budget == 300.0 and job.timesteps == bench.STEP_CAP for job in searched)
    assert all(set(dict(job.search)) == set(SEARCH_DEFAULTS) for job in searched)  # every setting is in the job
    problem = PROBLEMS["rest-to-rest"]
    monkeypatch.setattr(type(problem), "searched_presets", ("ViscoElasticRestToRestZ-v0",))
    with pytest.raises(ValueError, match=r"searched_presets names ViscoElasticRestToRestZ-v0, not among its presets"):
        bench.search_jobs(WALL_CLOCK)


def test_a_searched_unit_is_trained_again_when_a_search_default_changes(tmp_path, monkeypatch):
    from dataclasses import asdict

    from agents import search

    (job,) = [job for job in bench.search_jobs(WALL_CLOCK) if job.env_id == "ViscoElasticRestToRestB-v0" and job.seed == 1]
    lines: list[str] = []
    runner = BenchmarkRun(Protocol("s", (job,), 2, presets=()), tmp_path / "results", tmp_path / "runs", log=lines.append)
    path = tmp_path / "agent.json"
    record = {
        "job": json.loads(json.dumps(asdict(job), default=json_default)),
        "config": {"hyperparams": units.current_hyperparameters(job)},
        "guided_settings": None,
    }
    path.write_text(json.dumps(record))
    assert runner._same_job(path, job)
    monkeypatch.setitem(search.SEARCH_DEFAULTS, "sigma", 0.1)
    (changed,) = [j for j in bench.search_jobs(WALL_CLOCK) if j.name == job.name]
    assert dict(changed.search)["sigma"] == 0.1
    assert not runner._same_job(path, changed)
    assert any("search differ" in line for line in lines)


def test_a_searched_unit_records_its_search_and_counts_as_pure_rl(tmp_path):
    from agents.search import check_search
    from experiments.report_tools import agent_label

    settings = tuple(sorted(check_search({"share": 0.5, "candidates": 4}).items()))
    job = TrainingJob(
        "VSAEnergyPumpingLinearT2-v0", "ppo", 0, bench.STEP_CAP, 32, overrides=TINY, wall_clock_budget=6.0, search=settings,
        test_episodes=3,
    )  # fmt: skip
    result = units.training_result(job, str(tmp_path / "runs"))
    assert result["kind"] == "agent" and dict(result["job"]["search"]) == dict(settings)
    assert result["search"]["candidates"] >= 1 and result["search"]["score"] >= result["search"]["score_before"]
    assert (tmp_path / "runs" / "VSAEnergyPumpingLinearT2-v0__ppo__0__search" / "search.json").exists()
    assert agent_label(result) == "ppo-search"
    # the selected model the result ships and scores is the searched one: on the validation episodes the search
    # scored it on, it scores the search's result (its test episodes are others, from other starts)
    from agents.episode_sets import TEST_SEED, VALIDATION_SEED
    from agents.evaluate import evaluate_shipped

    again = evaluate_shipped(result["shipped"]["selected"], job.eval_episodes, VALIDATION_SEED, env_id=job.env_id)
    # the search scored the torch model (float32 layers), the shipped one runs them in float64: they agree to float32
    # rounding (agents/shipping, about 1e-7 relative), as test_measured_protocol compares them; 1e-9 held by luck only
    assert again.as_dict()["summary"]["median"] == pytest.approx(result["search"]["score"], rel=1e-6, abs=1e-9)
    assert [e["seed"] for e in result["selected"]["evaluation"]["episodes"]] == [TEST_SEED + i for i in range(3)]


def test_searched_agents_get_a_pure_rl_row_of_their_own(finished, tmp_path, capsys):
    from experiments.summary import readme_table

    settings = [["candidates", 32], ["share", 0.2], ["sigma", 0.3]]
    # above the pure agent's median: the rows must not be pooled
    results, pure = with_variant(finished, tmp_path, "search", "search", settings, 0.999)
    assert main(["report", str(results / "tiny"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["presets"]["ViscoElasticRestToRestA-v0"]
    assert summary["ppo-search"]["kind"] == "agent" and summary["ppo-search"]["selected"]["median"] == 0.999
    assert summary["ppo-search"]["pure_rl"] is True
    assert summary["ppo"]["selected"]["median"] == pure["selected"]["evaluation"]["summary"]["median"]
    report = build_report(results / "tiny", tmp_path / "report").read_text()
    assert "Rows '... + output-layer search' are pure RL" in report  # the report says what the row is
    assert "Rows marked (guided)" not in report  # and says nothing of rows it does not have
    # pure RL: the summary may name it the closest agent, and never among those trained with the optimum
    sentence = next(line for line in report.splitlines() if line.startswith("- Rest-to-rest") and "is closest" in line)
    assert "PPO + output-layer search is closest, median score 0.999" in sentence
    assert "Trained with the optimum" not in sentence
    from experiments.report import load_results

    lines = readme_table(load_results(results / "tiny")).splitlines()  # one row per algorithm, pure PPO first
    pure_row = next(i for i, line in enumerate(lines) if line.startswith("| PPO | yes |"))
    assert pure_row < next(i for i, line in enumerate(lines) if line.startswith("| PPO + output-layer search | yes |"))


# ---------------------------------------------------------------------- the protocols as data
def _protocols_file(tmp_path: Path, edit) -> Path:
    """A copy of the protocols' data file with ``edit`` applied to its parsed content."""
    data = yaml.safe_load(PROTOCOLS_FILE.read_text())
    edit(data)
    path = tmp_path / "protocols.yml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _set(*keys_and_value):
    *keys, value = keys_and_value

    def edit(data):
        for key in keys[:-1]:
            data = data[key]
        data[keys[-1]] = value

    return edit


def _delete(*keys):
    def edit(data):
        for key in keys[:-1]:
            data = data[key]
        del data[keys[-1]]

    return edit


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            _set("full", "training", 0, "seeds", "x"),
            "full.training[0].seeds must be a non-empty list of integers >= 0, got 'x",
        ),
        (_set("full", "training", 0, "seeds", [0, -1]), "full.training[0].seeds must be a non-empty list of integers >= 0"),
        (_set("full", "training", 0, "seedz", [0]), "full.training[0].seedz is not a key here"),
        (_delete("full", "curve_points"), "full.curve_points is missing"),
        (_set("full", "curve_points", 2.5), "full.curve_points must be an integer >= 0, got 2.5"),
        (_set("quick", "wall_clock", -90), "quick.wall_clock must be a number of seconds > 0 or null, got -90"),
        (_set("quick", "wall_clock", "90"), "quick.wall_clock must be a number of seconds > 0 or null, got '90'"),
        (_set("smoke", "training", 0, "algorithms", ["nope"]), "smoke.training[0].algorithms names 'nope', not one of"),
        (_set("quick", "training", 0, "algorithms", {"with": ["fast"]}), "quick.training[0].algorithms.with names 'fast'"),
        (_set("smoke", "training", 0, "presets", ["NoSuchPreset-v0"]), "smoke.training[0].presets names 'NoSuchPreset-v0'"),
        (_set("smoke", "presets", "some"), "smoke.presets must be all or a list of presets, got 'some'"),
        (_set("smoke", "errata", ["no-problem"]), "smoke.errata names 'no-problem', not one of"),
        (_set("full", "training", 1, "kind", "other"), "full.training[1].kind must be one of presets, searched, guided"),
        (_set("full", "budget", "seconds"), "full.budget must be one of yaml, quick, without a wall_clock, got 'seconds'"),
        (_set("smoke", "test_episodes", 0), "smoke.test_episodes must be an integer >= 1, got 0"),
        (_set("full", "tracks", "robustness", "episodes", "held_out"), "full.tracks.robustness.episodes must be an integer"),
        (_delete("full", "tracks", "generalisation", "training", "worst"), "full.tracks.generalisation.training.worst is"),
        (_set("full", "tracks", "robustness", "families", "yes"), "full.tracks.robustness.families must be true or false"),
        (_set("full", "tracks", "generalisation", "distilled", "worst", -1), "full.tracks.generalisation.distilled.worst"),
        (_set("smoke", "training", 0, "overrides", [1, 2]), "smoke.training[0].overrides must map hyperparameters to values"),
        (_set("smoke", "training", "rows"), "smoke.training must be a list of rows"),
    ],
)
def test_a_protocol_off_its_schema_is_one_error_naming_the_key(tmp_path, edit, message):
    path = _protocols_file(tmp_path, edit)
    name = next(name for name in ("full", "quick", "smoke") if f"{name}." in message)
    with pytest.raises(ProtocolError) as error:
        bench.load_protocol(name, path)
    assert str(error.value) == f"{path}: {message}" or str(error.value).startswith(f"{path}: {message}")
    assert "\n" not in str(error.value)


def test_a_protocols_file_that_is_not_a_mapping_of_protocols_is_refused(tmp_path):
    path = tmp_path / "protocols.yml"
    path.write_text("- quick\n- full\n")
    with pytest.raises(ProtocolError, match=r"the file must map protocol names to protocols, got list"):
        bench.load_protocol("quick", path)
    path.write_text("!!python/object/apply:os.system ['true']\n")  # data, never code: safe_load refuses it
    with pytest.raises(ProtocolError, match=r"the file cannot be read as YAML"):
        bench.load_protocol("quick", path)


def test_the_protocols_jobs_follow_their_data(tmp_path):
    """A changed row changes the jobs: the data, not code, says which agents a protocol trains."""
    path = _protocols_file(tmp_path, _set("smoke", "training", 0, "seeds", [3, 4, 5]))
    assert [job.seed for job in bench.load_protocol("smoke", path).training] == [3, 4, 5]
    path = _protocols_file(tmp_path, _set("smoke", "test_episodes", 7))
    assert {job.test_episodes for job in bench.load_protocol("smoke", path).training} == {7}
    path = _protocols_file(tmp_path, _set("full", "budget", "quick"))
    assert all(job.timesteps for job in bench.load_protocol("full", path).training)
    path = _protocols_file(tmp_path, _set("full", "tracks", "robustness", "training", "validation_episodes", 7))
    disturbed = [job for job in bench.load_protocol("full", path).training if job.tag == "disturbed"]
    assert disturbed and {job.eval_episodes for job in disturbed} == {7}


def test_the_generic_benchmark_code_names_no_problem_preset_or_algorithm():
    """Problems, presets and algorithms come from the registries or the protocols' data, not from the code."""
    from agents.algorithms import ALGORITHMS
    from agents.problems import PROBLEMS

    names = {*ALGORITHMS, *PROBLEMS, *bench.ALL_PRESETS, *(f for p in PROBLEMS.values() for f in p.families)}
    root = Path(bench.__file__).parent
    modules = ["benchmark.py", "protocol_schema.py", "units.py", "orchestration.py", "ray_cluster.py", "result_files.py"]
    for module in modules:
        text = (root / module).read_text()
        found = sorted(name for name in names if re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text))
        assert not found, f"experiments/{module} names {found}"


def test_the_machine_record_names_the_rl_libraries_and_torchs_build():
    """A unit's ``machine`` record says which torch (and its build) and which stable-baselines3 trained it."""
    from importlib import metadata

    import torch

    from experiments.machine import machine_info

    info = machine_info()
    assert info["torch"] == torch.__version__  # imported: its own version, with the build's tag if it has one
    assert info["stable-baselines3"] == metadata.version("stable-baselines3")
    assert info["sb3-contrib"] == metadata.version("sb3-contrib")
    assert {"numpy", "scipy", "gymnasium", "python", "cpus"} <= set(info)
