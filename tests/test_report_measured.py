"""``ejgym report`` on the measured protocol (issue 26): selected and final models on test episodes, honest intervals.

A small results folder is written by hand from the record schema (``/work/notes/record_schema.md``): two
energy-pumping presets (their reference files copied from results/archive/full-wall-clock), PPO on 5 seeds and SAC on 3
seeds per preset, and a guided row (PPO after a BC clone, 3 seeds) whose clone is the selected model
on every seed; 100 test episodes per unit with scores chosen here. Every expected value is computed in
this file from those scores (sorting, slicing, ``statistics.median``), never by the code under test.
"""

from __future__ import annotations

import io
import json
import shutil
import statistics
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main

ROOT = Path(__file__).resolve().parents[1]
ARCHIVE = ROOT / "results" / "archive" / "full-wall-clock"  # the old protocol's committed files, as test data
PRESETS = ("VSAEnergyPumpingLinearT2-v0", "VSAEnergyPumpingCubicT2-v0")
EPISODES = 100
FIRST_TEST_SEED = 1_000_000
SEEDS = {"ppo": 5, "sac": 3, "ppo+bc": 3}


def _cli(argv: list) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


def scores_of(preset: int, label: str, seed: int, part: str) -> list[float]:
    """Per-episode test scores of one unit: a seed-dependent level plus a spread over the episodes (all in [0, 1])."""
    level = {"ppo": 0.80, "sac": 0.60, "ppo+bc": 0.90}[label] + 0.02 * seed - 0.05 * preset
    level -= {"selected": 0.0, "final": 0.07, "clone": 0.0}[part]
    return [round(min(1.0, max(0.0, level + 0.001 * ((7 * i) % 41) - 0.02)), 6) for i in range(EPISODES)]


STATES = [[0.0] * 4] * 3


def evaluation(scores: list[float]) -> dict:
    episodes = [
        {"seed": FIRST_TEST_SEED + i, "score": s, "success": True, "time": 4.0, "actions": [0.5, -0.5], "states": STATES}
        for i, s in enumerate(scores)
    ]
    summary = {"median": statistics.median(scores), "iqm": 0.0, "success_rate": 1.0, "count": len(scores)}
    summary |= {"ci95_low": min(scores), "ci95_high": max(scores)}
    return {"policy": "agent", "env_id": "", "env_kwargs": {}, "summary": summary, "episodes": episodes}


def record(folder: Path, preset: int, label: str, seed: int) -> dict:
    env_id, algo = PRESETS[preset], label.split("+")[0]
    method = label.split("+")[1] if "+" in label else None
    unit = f"{env_id}__{algo}{'__' + method if method else ''}__{seed}"
    shipped = {part: folder / "shipped" / unit / part for part in ("selected", "final")}
    for path in shipped.values():
        path.mkdir(parents=True)
    parts = {
        part: {
            "timesteps": 1000 if part == "selected" else 4000,
            "validation_median": 0.9,
            "evaluation": evaluation(scores_of(preset, label, seed, part)),
            "nominal": evaluation([scores_of(preset, label, seed, part)[0]]),
        }
        for part in ("selected", "final")
    }
    curve = [
        {"timesteps": t, "validation": {"median": 0.5, "scores": [0.5]}, "test": {"median": 0.1 * k + 0.01 * seed}}
        for k, t in enumerate((1000, 2000, 3000, 4000), start=1)
    ]
    data = {
        "job": {"env_id": env_id, "algo": algo, "seed": seed, "env_kwargs": [], "guided": [["method", method]] * bool(method)},
        "env_id": env_id,
        "algo": algo,
        "seed": seed,
        "kind": "guided" if method else "agent",
        "pure_rl": method is None,
        "budget": {"decisions": 4000, "update_ratio": None if algo == "ppo" else 0.25, "source": f"{algo}.yml"},
        "timesteps": 4000,
        "train_seconds": 60.0,
        "cpu_seconds": 55.0,
        "learning_curve": curve,
        "checkpoints_compared": 4,
        "validation": {"episodes": 10, "first_seed": 10_000},
        "test": {"episodes": EPISODES, "first_seed": FIRST_TEST_SEED},
        **parts,
        "evaluation": parts["selected"]["evaluation"],
        "shipped": {part: str(path) for part, path in shipped.items()},
        "guided": None,
        "config": {"hyperparams": {}, "decision_period": 1},
        "run_dir": str(folder / "runs" / unit),
    }
    if method:
        data["guided"] = {
            "method": method,
            "clone": {"timesteps": 0, "validation_median": 0.9, "evaluation": parts["selected"]["evaluation"]},
            "selected_is_clone": True,
        }
    (folder / "agents" / f"{unit}.json").write_text(json.dumps(data))
    return data


@pytest.fixture
def results(tmp_path):
    folder = tmp_path / "results" / "full"
    (folder / "agents").mkdir(parents=True)
    (folder / "references").mkdir()
    for env_id in PRESETS:
        shutil.copy(ARCHIVE / "references" / f"{env_id}.json", folder / "references")
    for preset in range(len(PRESETS)):
        for label, count in SEEDS.items():
            for seed in range(count):
                record(folder, preset, label, seed)
    return folder


def summary_of(folder: Path) -> dict:
    status, out, err = _cli(["report", folder, "--json"])
    assert status == 0, err
    return json.loads(out)


def iqm(values: list[float]) -> float:
    """The 25 % trimmed mean by hand: drop int(N/4) of the sorted values at each end, average the rest."""
    ordered, cut = sorted(values), len(values) // 4
    middle = ordered[cut : len(ordered) - cut]
    return sum(middle) / len(middle)


def test_the_json_carries_every_rows_measured_fields(results):
    summary = summary_of(results)
    for preset, env_id in enumerate(PRESETS):
        for label, count in SEEDS.items():
            row = summary["presets"][env_id][label]
            assert row["seeds"] == count and row["test_episodes"] == EPISODES
            assert row["budget_decisions"] == 4000 and row["checkpoints_compared"] == 4
            assert row["update_ratio"] == (None if label.startswith("ppo") else 0.25)
            assert row["pure_rl"] is ("+" not in label)
            for part in ("selected", "final"):
                per_seed = [statistics.median(scores_of(preset, label, seed, part)) for seed in range(count)]
                assert [entry[part] for entry in row["per_seed"]] == pytest.approx(per_seed, abs=1e-12)
                assert row[part]["median"] == pytest.approx(statistics.median(per_seed), abs=1e-12)
                pooled = [s for seed in range(count) for s in scores_of(preset, label, seed, part)]
                assert row[part]["iqm"] == pytest.approx(iqm(pooled), abs=1e-12)
                interval = row[part]["ci95"]
                assert interval["n_runs"] == count
                if count == 5:
                    assert interval["label"] == "95 % CI, n = 5 runs" and interval["level"] == 0.95
                else:
                    # 3 seeds: P(a resample is the lowest seed thrice) = 1/27 > 2.5 %, so the ends are min and max
                    assert interval["label"] == "bootstrap range, n = 3 runs: not a CI" and interval["level"] is None
                    assert (interval["low"], interval["high"]) == pytest.approx((min(per_seed), max(per_seed)), abs=1e-12)
            nominal = [scores_of(preset, label, seed, "selected")[0] for seed in range(count)]
            assert row["nominal"]["median"] == pytest.approx(statistics.median(nominal), abs=1e-12)
            assert len(row["shipped"]) == count
            assert all(Path(entry[part]).is_dir() for entry in row["shipped"] for part in ("selected", "final"))


def test_the_guided_row_says_the_clone_was_selected(results):
    row = summary_of(results)["presets"][PRESETS[0]]["ppo+bc"]
    assert row["row"] == "BC clone; RL did not improve it" and row["kind"] == "guided"
    assert row["selected_is_clone"] == {"seeds": 3, "of": 3}
    clone = [statistics.median(scores_of(0, "ppo+bc", seed, "clone")) for seed in range(3)]
    assert row["clone"]["median"] == pytest.approx(statistics.median(clone), abs=1e-12)
    # RL's checkpoint selected on one seed: the row names RL, and says on how many seeds the clone won
    path = results / "agents" / f"{PRESETS[0]}__ppo__bc__1.json"
    data = json.loads(path.read_text())
    data["guided"]["selected_is_clone"] = False
    path.write_text(json.dumps(data))
    row = summary_of(results)["presets"][PRESETS[0]]["ppo+bc"]
    assert row["row"] == "BC clone, then PPO (the clone selected on 2 of 3 seeds)"
    assert summary_of(results)["presets"][PRESETS[1]]["ppo+bc"]["row"] == "BC clone; RL did not improve it"


def test_the_problem_aggregate_and_the_probability_of_improvement(results):
    problem = summary_of(results)["problems"]["energy-pumping"]
    assert problem["presets"] == sorted(PRESETS)
    means = {
        label: {p: [float(np.mean(scores_of(p, label, seed, "selected"))) for seed in range(SEEDS[label])] for p in (0, 1)}
        for label in SEEDS
    }
    # the aggregate IQM pools runs x presets (each run: the mean of its episodes), 10 values for PPO: cut 2 each end
    assert problem["rows"]["ppo"]["iqm"]["estimate"] == pytest.approx(iqm(means["ppo"][0] + means["ppo"][1]), abs=1e-12)
    assert problem["rows"]["ppo"]["iqm"]["label"] == "95 % CI, n = 5 runs x 2 tasks"
    assert problem["rows"]["sac"]["iqm"]["label"] == "bootstrap range, n = 3 runs x 2 tasks: not a CI"

    def improvement(x: str, y: str) -> float:
        per_preset = []
        for p in (0, 1):
            wins = [(a > b) + 0.5 * (a == b) for a in means[x][p] for b in means[y][p]]
            per_preset.append(sum(wins) / len(wins))
        return sum(per_preset) / 2

    pure = problem["probability_of_improvement"]
    assert list(pure) == ["ppo > sac"] and pure["ppo > sac"]["estimate"] == pytest.approx(improvement("ppo", "sac"))
    guided = problem["guided_vs_pure"]
    assert set(guided) == {"ppo+bc > ppo", "ppo+bc > sac"}  # the guided row is compared apart, never pooled
    assert guided["ppo+bc > sac"]["estimate"] == pytest.approx(improvement("ppo+bc", "sac"))


def test_the_readme_table_says_what_the_headline_is(results, tmp_path):
    readme = tmp_path / "README.md"
    from experiments.summary import END, START

    readme.write_text(f"# title\n\n{START}\nstale\n{END}\n")
    status, _, err = _cli(["report", results, "--readme", readme])
    assert status == 0, err
    text = readme.read_text()
    assert "stale" not in text
    assert "the **selected** model of each seed, chosen on validation episodes only among 4 checkpoints" in text
    ppo = next(line for line in text.splitlines() if line.startswith("| PPO |"))
    per_seed = [statistics.median(scores_of(0, "ppo", seed, "selected")) for seed in range(5)]
    final = [statistics.median(scores_of(0, "ppo", seed, "final")) for seed in range(5)]
    assert f"| {statistics.median(per_seed):.3f} [" in ppo and "(95 % CI, n = 5 runs); final " in ppo
    assert f"; final {statistics.median(final):.3f}" in ppo
    sac = next(line for line in text.splitlines() if line.startswith("| SAC |"))
    assert "(bootstrap range, n = 3 runs: not a CI)" in sac and "95 % CI" not in sac
    assert any(line.startswith("| BC clone; RL did not improve it | no |") for line in text.splitlines())


def test_the_readme_names_a_guided_row_by_what_happened_only_where_it_holds_in_every_column(results, tmp_path):
    readme = tmp_path / "README.md"
    from experiments.summary import END, START

    readme.write_text(f"{START}\n{END}\n")
    assert _cli(["report", results, "--readme", readme])[0] == 0
    guided = next(line for line in readme.read_text().splitlines() if "| no |" in line)
    assert guided.startswith("| BC clone; RL did not improve it | no |")  # the clone selected on 3 of 3 seeds, both presets
    assert guided.count("; clone selected on 3 of 3 seeds") == 2
    # RL's checkpoint selected on one seed of one preset: that name no longer holds for the other column
    path = results / "agents" / f"{PRESETS[0]}__ppo__bc__1.json"
    data = json.loads(path.read_text())
    data["guided"]["selected_is_clone"] = False
    path.write_text(json.dumps(data))
    assert _cli(["report", results, "--readme", readme])[0] == 0
    guided = next(line for line in readme.read_text().splitlines() if "| no |" in line)
    cells = [cell.strip() for cell in guided.strip("|").split("|")]
    assert cells[0] == "BC clone, then PPO (each cell: on how many seeds the clone was selected)"
    columns = sorted(PRESETS)  # the table's columns: env ids in sorted order
    assert cells[2 + columns.index(PRESETS[0])].endswith("; clone selected on 2 of 3 seeds")
    assert cells[2 + columns.index(PRESETS[1])].endswith("; clone selected on 3 of 3 seeds")
    assert not any(line.startswith("| PPO |") and "clone selected" in line for line in readme.read_text().splitlines())


def test_the_report_names_the_rows_and_keeps_old_records_out(results, tmp_path):
    old = json.loads((ARCHIVE / "agents" / "VSAEnergyPumpingLinearT2-v0__ppo__0.json").read_text())
    (results / "agents" / "VSAEnergyPumpingLinearT2-v0__ppo__7.json").write_text(json.dumps({**old, "seed": 7}))
    summary = summary_of(results)
    assert summary["presets"][PRESETS[0]]["ppo"]["seeds"] == 5  # the old record is not pooled
    assert summary["not_scored"]["units"] == ["VSAEnergyPumpingLinearT2-v0__ppo__7"]
    status, _, err = _cli(["report", results, "--out", tmp_path / "report"])
    assert status == 0, err
    text = (tmp_path / "report" / "report.md").read_text()
    old_line = "1 agent record (`VSAEnergyPumpingLinearT2-v0__ppo__7`): record of the old protocol (no test episodes)"
    assert f"{old_line}: not scored" in text
    assert "| BC clone; RL did not improve it | no | 100 x 3 | 4 |" in text
    assert "## Sample efficiency" in text and "## Algorithms and budgets" in text
    assert "95 % CI, n = 3" not in text  # three seeds are never a 95 % CI
    assert "then RL" not in text  # RL's checkpoints were selected on no seed: nothing says RL contributed
    assert "- P(BC clone; RL did not improve it > SAC) (guided vs pure RL): " in text


# ---------------------------------------------------------------------- --reevaluate on a real shipped agent
REEVALUATED = "VSAEnergyPumpingLinearT2-v0"
TEST_EPISODES = 5


def _independent_scores(run_dir: Path, stem: str, record: dict) -> list[dict]:
    """The model's own test episodes: SB3's ``predict`` behind the run's own VecNormalize, scored against each optimum."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.rollout import run_episodes
    from agents.scoring import score_episodes
    from envs.wrappers import wrappers_from_spec

    model = PPO.load(run_dir / f"{stem}_model.zip", device="cpu")
    env = gym.make(REEVALUATED, **record["env_kwargs"])
    for wrapper, kwargs in wrappers_from_spec(record["hyperparams"].get("env_wrapper"), "test"):
        env = wrapper(env, **kwargs)
    statistics_file = run_dir / f"{stem}_vecnormalize.pkl"
    normalize = None
    if statistics_file.exists():
        normalize = VecNormalize.load(str(statistics_file), DummyVecEnv([lambda: gym.make(REEVALUATED)])).normalize_obs
    records = run_episodes(model, env, TEST_EPISODES, seed=FIRST_TEST_SEED, normalize_observation=normalize)
    scores = score_episodes(records)
    return [{"seed": r.seed, "score": s["score"], "success": bool(r.success)} for r, s in zip(records, scores, strict=True)]


@pytest.fixture(scope="module")
def shipped_unit(tmp_path_factory):
    """A tiny PPO (256 steps, net_arch [8]) trained, shipped, and recorded with independently scored test episodes."""
    torch = pytest.importorskip("torch")
    from agents.shipping import export_run
    from agents.train import train
    from agents.train_config import TrainConfig

    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("reevaluate")
    config = TrainConfig(
        algo="ppo",
        env_id=REEVALUATED,
        timesteps=256,
        out=str(root / "runs"),
        run_name="run",
        eval_freq=128,
        eval_episodes=1,
        progress_bar=False,
        overrides={"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 2, "policy_kwargs": "dict(net_arch=[8])"},
    )
    run_dir = train(config, scorer=lambda records: [{"score": 0.5} for _ in records])
    unit = f"{REEVALUATED}__ppo__0"
    folder = root / "results" / "tiny"
    (folder / "agents").mkdir(parents=True)
    shipped = export_run(run_dir, folder / "shipped" / unit)
    run_record = json.loads((run_dir / "config.json").read_text())
    parts = {}
    for part, stem in (("selected", "best"), ("final", "final")):
        episodes = _independent_scores(run_dir, stem, run_record)
        values = [e["score"] for e in episodes]
        summary = {"median": statistics.median(values), "success_rate": 0.0, "count": len(values)}
        parts[part] = {"timesteps": 256, "evaluation": {"summary": summary, "episodes": episodes}}
    data = {
        "job": {"env_id": REEVALUATED, "algo": "ppo", "seed": 0, "env_kwargs": sorted(run_record["env_kwargs"].items())},
        "env_id": REEVALUATED,
        "algo": "ppo",
        "seed": 0,
        "timesteps": 256,
        "train_seconds": 1.0,
        "learning_curve": [],
        "budget": {"decisions": 256, "update_ratio": None},
        "checkpoints_compared": 2,
        "test": {"episodes": TEST_EPISODES, "first_seed": FIRST_TEST_SEED},
        **parts,
        "evaluation": parts["selected"]["evaluation"],
        "shipped": {part: str(path) for part, path in shipped.items()},
        "config": {"hyperparams": run_record["hyperparams"]},
    }
    return {"folder": folder, "unit": unit, "record": data}


def test_reevaluate_rescores_the_shipped_agents_and_names_a_unit_that_differs(shipped_unit):
    folder, unit, data = shipped_unit["folder"], shipped_unit["unit"], shipped_unit["record"]
    path = folder / "agents" / f"{unit}.json"
    path.write_text(json.dumps(data))
    status, out, err = _cli(["report", folder, "--reevaluate"])
    assert status == 0, out + err
    assert f"{unit} selected: recorded test median" in out and f"{unit} final: recorded test median" in out
    # one recorded score off by 1e-6: the unit is named and the exit code is 1
    tampered = json.loads(json.dumps(data))
    tampered["selected"]["evaluation"]["episodes"][2]["score"] += 1e-6
    other = f"{REEVALUATED}__ppo__1"
    (folder / "agents" / f"{other}.json").write_text(json.dumps(tampered))
    status, out, _ = _cli(["report", folder, "--reevaluate"])
    assert status == 1
    assert f"{other} selected:" in out and "DIFFERS" in out
    assert out.strip().splitlines()[-1].endswith(other)  # the closing line names the unit, and only it
    # --units limits the re-scoring to the units its glob matches
    status, out, _ = _cli(["report", folder, "--reevaluate", "--units", "*__0"])
    assert status == 0 and other not in out
    status, _, err = _cli(["report", folder, "--reevaluate", "--units", "nothing*"])
    assert status == 2 and "--units" in err and "Traceback" not in err
    (folder / "agents" / f"{other}.json").unlink()


def test_rescoring_the_first_test_episodes_compares_those_episodes_only(shipped_unit):
    from experiments.reevaluate import rescore

    folder, data = shipped_unit["folder"], shipped_unit["record"]
    outcome = rescore(data, "selected", folder, episodes=2)
    recorded = [e["score"] for e in data["selected"]["evaluation"]["episodes"][:2]]
    assert outcome.passed and outcome.recorded_median == statistics.median(recorded)
    late = json.loads(json.dumps(data))
    late["selected"]["evaluation"]["episodes"][2]["score"] += 1e-6  # an episode it does not re-score
    assert rescore(late, "selected", folder, episodes=2).passed
    early = json.loads(json.dumps(data))
    early["selected"]["evaluation"]["episodes"][1]["score"] += 1e-6
    assert not rescore(early, "selected", folder, episodes=2).passed
    with pytest.raises(ValueError, match="episodes"):
        rescore(data, "selected", folder, episodes=0)


def test_a_unit_whose_final_model_is_its_selected_one_is_played_once_and_compared_twice(shipped_unit, monkeypatch):
    """Both records point at one shipped folder: one evaluation, each part compared with its own recorded scores."""
    import experiments.reevaluate as reevaluate_module

    folder, data = shipped_unit["folder"], shipped_unit["record"]
    one = json.loads(json.dumps(data))
    one["shipped"]["final"] = one["shipped"]["selected"]
    one["final"] = json.loads(json.dumps(one["selected"]))
    one["final"]["evaluation"]["episodes"][3]["score"] += 1e-6  # the final record differs: it must still be compared
    calls = []
    real = reevaluate_module.evaluate_shipped
    monkeypatch.setattr(reevaluate_module, "evaluate_shipped", lambda *a, **k: calls.append(a) or real(*a, **k))
    played: dict = {}
    selected = reevaluate_module.rescore(one, "selected", folder, played=played)
    final = reevaluate_module.rescore(one, "final", folder, played=played)
    assert len(calls) == 1 and selected.passed and not final.passed
    # the unit's own selected and final folders, when they differ, are each played
    calls.clear()
    played = {}
    assert reevaluate_module.rescore(data, "selected", folder, played=played).passed
    assert reevaluate_module.rescore(data, "final", folder, played=played).passed
    assert len(calls) == 2


def test_reevaluate_in_two_processes_gives_the_outcomes_of_one(shipped_unit):
    """--jobs 2: the same outcomes in the units' order (the lines come as each env's task ends); bad --jobs exit 2."""
    from experiments.reevaluate import reevaluate

    folder, unit, data = shipped_unit["folder"], shipped_unit["unit"], shipped_unit["record"]
    (folder / "agents" / f"{unit}.json").write_text(json.dumps(data))
    other = f"{REEVALUATED}__ppo__7"
    tampered = json.loads(json.dumps(data))
    tampered["final"]["evaluation"]["episodes"][0]["score"] += 1e-6
    (folder / "agents" / f"{other}.json").write_text(json.dumps(tampered))
    try:
        lines: list[str] = []
        one = reevaluate(folder, log=lambda line: None)
        two = reevaluate(folder, log=lines.append, jobs=2)
        assert two == one and len(lines) == 4
        assert [(o.unit, o.part, o.passed) for o in two] == [
            (unit, "selected", True), (unit, "final", True), (other, "selected", True), (other, "final", False)
        ]  # fmt: skip
        for bad in ("0", "65", "two"):
            status, _, err = _cli(["report", folder, "--reevaluate", "--jobs", bad])
            assert status == 2 and "--jobs" in err and "Traceback" not in err
        status, _, err = _cli(["report", folder, "--json", "--jobs", "2"])
        assert status == 2 and "--jobs" in err
    finally:
        (folder / "agents" / f"{other}.json").unlink()


def test_worst_episode_replays_are_named_for_what_they_hold():
    """A track's worst-episode replays (median 0 by their nature) are not shown as the row's score on the track."""
    from experiments.measured_report import robustness_lines

    env_id = "ViscoElasticRestToRestRandom-v0"
    runs = [
        {
            "unit": f"{env_id}__ppo__{seed}",
            "env_id": env_id,
            "algo": "ppo",
            "seed": seed,
            "job": {},
            "test": {},
            "selected": {"evaluation": {}},
            "final": {},
        }
        for seed in (0, 1)
    ]

    def item(seed: int, track: str, kind: str, scores: list[float]) -> dict:
        return {
            "job": {"agent": f"{env_id}__ppo__{seed}"},
            "track": track,
            "kind": kind,
            "evaluation": {
                "episodes": [{"score": s} for s in scores],
                "summary": {"median": statistics.median(scores), "success_rate": sum(s > 0 for s in scores) / len(scores)},
            },
        }

    evaluations = [
        item(0, "generalisation", "worst", [0.0, 0.0, 0.2]),
        item(1, "generalisation", "worst", [0.0, 0.1, 0.3]),
        item(0, "robustness", "agent", [0.6, 0.8, 0.7, 0.0]),
        item(1, "robustness", "agent", [0.5, 0.9, 0.4, 0.3]),
    ]
    text = "\n".join(robustness_lines({"agents": runs, "evaluations": evaluations}))
    rows = [line for line in text.splitlines() if line.startswith(f"| `{env_id}`")]
    assert rows == [
        # medians of the units' medians: (0.0 + 0.1) / 2, (0.65 + 0.45) / 2; success: mean of 1/3, 2/3 and of 3/4, 1
        f"| `{env_id}` | PPO | generalisation: worst episodes, replayed | 2 | 6 | 0.0500 | 50% |",
        f"| `{env_id}` | PPO | robustness (agent) | 2 | 8 | 0.5500 | 88% |",
    ]
    assert "its median is the median of those worst episodes, not the row's score" in " ".join(text.split())
    without = "\n".join(robustness_lines({"agents": runs, "evaluations": evaluations[2:]}))
    assert "replayed" not in without


def test_a_reference_row_says_its_interval_is_the_iqms_over_its_episodes():
    from agents.metrics import bootstrap_interval, summarize
    from experiments.report_tools import reference_policy_row

    scores = [1.0] * 60 + [0.0] * 40  # median 1; IQM 0.7 (the middle 50: 15 zeros and 35 ones)
    s = summarize(scores).as_dict()
    assert s["median"] == 1.0 and s["iqm"] == pytest.approx(0.7)
    low, high = bootstrap_interval(np.asarray(scores), statistic="iqm")
    cells = [cell.strip() for cell in reference_policy_row("preset", "lp", {"summary": s}, "x").split("|")[1:-1]]
    assert cells[2] == "1.0000" and cells[3] == "0.7000"
    assert cells[4] == f"[{low:.4f}, {high:.4f}] (95 % CI of the IQM, n = 100 episodes)"
    assert high < 1.0  # the median lies outside it: unlabelled, it would read as the median's interval
    one = summarize([0.8]).as_dict()  # a preset without test episodes: the paper's start only
    assert reference_policy_row("preset", "lp", {"summary": one}, "x").split("|")[5].strip() == "- (1 episode)"


def test_the_sample_efficiency_table_gives_each_row_its_last_checkpoint_at_each_count_within_its_budget(results):
    """PPO (5 seeds) evaluated at 1000-4000 decisions, test-subset medians 0.1 k + 0.01 seed; SAC (3 seeds) given one
    checkpoint at 1500 (0.3 + 0.01 seed) and a budget of 2000. On the grid 1000, 2000: PPO 0.120 and 0.220 (the median
    seed is 2); SAC '-' at 1000 (no checkpoint yet) and 0.310 at 2000 (its checkpoint at 1500; median seed 1); with one
    SAC seed's budget ended at 1500, '-' at 2000. The table had been empty whenever no decision count was common to
    every row's checkpoints, as on every preset of the campaign."""
    from experiments.measured_report import decision_grid, efficiency_lines
    from experiments.report import load_results

    assert decision_grid(1000, 4000) == [1000, 2000]
    assert decision_grid(1600, 483_328) == [2000, 5000, 10_000, 20_000, 50_000, 100_000, 200_000]

    def sac_row(budgets: dict[int, int]) -> list[str]:
        for path in (results / "agents").glob(f"{PRESETS[0]}__sac__*.json"):
            data = json.loads(path.read_text())
            data["learning_curve"] = [{"timesteps": 1500, "test": {"median": 0.3 + 0.01 * data["seed"]}}]
            data["timesteps"] = budgets[data["seed"]]
            path.write_text(json.dumps(data))
        lines = efficiency_lines(load_results(results))
        table = lines[lines.index(f"| `{PRESETS[0]}` | 1 k | 2 k |") :]
        ppo = next(line for line in table if line.startswith("| PPO (5 seeds; budget 4 k) |"))
        assert ppo.split("|")[2:4] == [" 0.120 ", " 0.220 "], ppo
        return next(line for line in table if line.startswith("| SAC (3 seeds; budget ")).split("|")[1:4]

    assert sac_row({0: 2000, 1: 2000, 2: 2000}) == [" SAC (3 seeds; budget 2 k) ", " - ", " 0.310 "]
    assert sac_row({0: 2000, 1: 2000, 2: 1500}) == [" SAC (3 seeds; budget 1.5 k-2 k) ", " - ", " - "]
