"""Bad input to ``ejgym``: every command and argument gives one line naming it and exit status 2, no traceback.

Run in-process through :func:`experiments.cli.main` (no training, no slow solve); one tiny 64-step
PPO run on the VSA is made once for the ``--model`` and ``--resume`` cases.
"""

from __future__ import annotations

import json
import sys

import pytest

from agents.train import TrainConfig, Trainer
from experiments.cli import main

VSA = "VSAEnergyPumpingLinearT2-v0"
TINY_SET = "n_envs=2,n_steps=16,batch_size=32,policy_kwargs='dict(net_arch=[8])'"


def constant_scorer(records):
    return [{"score": 0.5} for _ in records]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A finished tiny VSA run, a text file that is not YAML, a plain file, a folder that is no run."""
    root = tmp_path_factory.mktemp("inputs")
    config = TrainConfig(
        algo="ppo",
        env_id=VSA,
        timesteps=64,
        out=str(root / "runs"),
        run_name="vsa",
        eval_freq=32,
        eval_episodes=1,
        checkpoint_freq=32,
        progress_bar=False,
        overrides={"policy_kwargs": "dict(net_arch=[8])", "n_steps": 16, "batch_size": 32, "n_envs": 2},
    )
    run_dir = Trainer(config, scorer=constant_scorer).run()
    (root / "notes.txt").write_text("this: is: not\n  - yaml [\n")
    (root / "scalar.yml").write_text("just a sentence\n")
    (root / "afile").write_text("")
    (root / "norun").mkdir()
    (root / "results").mkdir()
    (root / "results" / "references").mkdir()
    return {"root": root, "run": run_dir}


def cases(root, run):
    """(command line, words the one-line error must hold)."""
    out = str(root / "out")
    model = str(run / "best_model.zip")
    train = ["train", "--algo", "ppo", "--env", VSA, "--timesteps", "64", "--out", out, "--no-progress-bar"]
    return [
        # the command itself
        (["nosuchcommand"], ["invalid choice"]),
        ([], ["required"]),
        (["solve"], ["required"]),
        (["bench", "nosuch"], ["invalid choice"]),
        # evaluate
        (["evaluate", "--policy", "lp"], ["--env"]),
        (["evaluate", "--policy", "lp", "--env", "NoSuchEnv-v0"], ["--env", "NoSuchEnv-v0"]),
        (["evaluate", "--model", model, "--env", "NoSuchEnv-v0"], ["--env", "NoSuchEnv-v0"]),
        (["evaluate", "--policy", "lp", "--env", "ViscoElasticRestToRestA-v0", "--env-kwargs", "bogus=1"], ["bogus"]),
        (["evaluate", "--policy", "stiff", "--env", VSA, "--env-kwargs", "bogus"], ["--env-kwargs"]),
        (["evaluate", "--model", model, "--env-kwargs", "bogus=1"], ["bogus"]),
        (["evaluate", "--model", model, "--env", "ViscoElasticRestToRestA-v0"], ["--env", "space"]),
        (["evaluate", "--model", str(root / "missing.zip")], ["--model", "missing.zip"]),
        (["evaluate", "--model", str(root / "afile")], ["--model", "run folder"]),
        (["evaluate", "--policy", "nosuch", "--env", VSA], ["--policy"]),
        (["evaluate", "--policy", "lp", "--model", model], ["exactly one"]),
        (["evaluate", "--policy", "stiff", "--env", VSA, "--episodes", "0"], ["--episodes"]),
        (["evaluate", "--policy", "stiff", "--env", VSA, "--episodes", "x"], ["--episodes"]),
        (["evaluate", "--policy", "stiff", "--env", VSA, "--seed", "-1"], ["--seed"]),
        # train
        ([*train[:4], "NoSuchEnv-v0", *train[5:]], ["env", "NoSuchEnv-v0"]),
        (["train", "--algo", "dqn", "--env", VSA], ["--algo"]),
        (["train", "--env", VSA], ["--algo"]),
        ([*train, "--env-kwargs", "bogus=1"], ["bogus"]),
        ([*train, "--set", "bogus_hp=3"], ["bogus_hp"]),
        ([*train, "--search", "share=0.2"], ["search needs a wall_clock_budget"]),
        ([*train, "--wall-clock", "1", "--search", "share=2"], ["search share", "(0, 1)"]),
        ([*train, "--wall-clock", "1", "--search", "spread=1"], ["unknown setting spread"]),
        (["train", "--algo", "sac", "--env", VSA, "--wall-clock", "1", "--out", out, "--search", ""], ["needs algo 'ppo'"]),
        ([*train, "--set", "n_steps=0"], ["n_steps"]),
        ([*train, "--set", "learning_rate=-1"], ["learning_rate"]),
        ([*train, "--set", "gamma=2"], ["gamma"]),
        ([*train, "--set", "batch_size=abc"], ["batch_size"]),
        ([*train, "--set", "n_envs=0"], ["n_envs"]),
        ([*train, "--set", "policy_kwargs='dict(net_arch=['"], ["hyperparameters"]),
        ([*train, "--set", "novalue"], ["--set"]),
        ([*train, "--set", "normalize='dict(bogus=1)'"], ["bogus"]),
        ([*train, "--set", "policy=NoPolicy"], ["NoPolicy"]),
        ([*train, "--set", "env_wrapper=nosuch.Wrapper"], ["nosuch"]),
        ([*train, "--set", "env_wrapper=[{'envs.wrappers.ActionRepeat': {'bogus': 1}}]"], ["bogus"]),
        ([*train, "--hyperparams", str(root / "missing.yml")], ["--hyperparams", "missing.yml"]),
        ([*train, "--hyperparams", str(root / "notes.txt")], ["--hyperparams", "notes.txt"]),
        ([*train, "--hyperparams", str(root / "scalar.yml")], ["--hyperparams", "scalar.yml"]),
        ([*train[:-2], str(root / "afile"), "--no-progress-bar"], ["--out", "afile"]),
        ([*train[:-2], str(root / "afile" / "below"), "--no-progress-bar"], ["--out"]),
        ([*train, "--run-name", "../../escape"], ["--run-name"]),
        ([*train, "--run-name", ".."], ["--run-name"]),
        ([*train, "--timesteps", "0"], ["--timesteps"]),
        ([*train, "--eval-episodes", "0"], ["--eval-episodes"]),
        ([*train, "--eval-freq", "-1"], ["--eval-freq"]),
        ([*train, "--checkpoint-freq", "-5"], ["--checkpoint-freq"]),
        ([*train, "--threads", "0"], ["--threads"]),
        ([*train, "--seed", "x"], ["--seed"]),
        (["train", "--resume", str(root / "missing")], ["--resume", "missing"]),
        (["train", "--resume", str(root / "norun")], ["--resume", "config.json"]),
        (["train", "--resume", str(run), "--algo", "sac"], ["--algo", "ppo"]),
        (["train", "--resume", str(run), "--env", "ViscoElasticRestToRestA-v0"], ["--env", VSA]),
        (["train", "--resume", str(run), "--set", "n_steps=8"], ["--set"]),
        # benchmark and report
        (["benchmark"], ["--quick"]),
        (["benchmark", "--quick", "--full"], ["--quick"]),
        (["benchmark", "--quick", "--jobs", "0"], ["--jobs"]),
        (["benchmark", "--quick", "--jobs", "two"], ["--jobs"]),
        (["benchmark", "--protocol", "nosuch"], ["--protocol"]),
        (["benchmark", "--quick", "--results", str(root / "afile"), "--out", out, "--runs", out], ["--results", "afile"]),
        (["benchmark", "--quick", "--out", str(root / "afile")], ["--out", "afile"]),
        (["benchmark", "--quick", "--runs", str(root / "afile"), "--out", out], ["--runs", "afile"]),
        (["report", str(root / "missing"), "--out", out], ["missing"]),
        (["report", str(root / "results")], ["--out"]),
        (["report", str(root / "results"), "--out", str(root / "afile")], ["afile"]),
        # solve and bench: wrong types and choices (their ranges are the solvers' own tests)
        (["solve", "rest-to-rest", "--case", "Z"], ["--case"]),
        (["solve", "rest-to-rest", "--m", "heavy"], ["--m"]),
        (["solve", "rest-to-rest", "--m", "-1"], ["m"]),
        (["solve", "rest-to-rest", "--u-max", "0"], ["--u-max"]),
        (["solve", "energy-pumping", "--spring", "rubber"], ["--spring"]),
        (["solve", "energy-pumping", "--final-time", "-1"], ["final"]),
        (["solve", "energy-pumping", "--inertia", "0"], ["inertia"]),
        (["solve", "energy-pumping", "--curve", "a:b"], ["--curve"]),
        (["bench", "envs", "--rounds", "many"], ["--rounds"]),
        (["bench", "energy-pumping", "--springs", "rubber"], ["--springs"]),
        (["bench", "rest-to-rest", "--seed", "x"], ["--seed"]),
    ]


def run_cli(argv, capsys):
    try:
        status = main(argv)
    except SystemExit as exit_info:  # argparse's own errors
        status = exit_info.code
    except Exception as error:  # reported with the others below
        status = f"{type(error).__name__} raised"
    captured = capsys.readouterr()
    return status, captured.err


def test_every_bad_input_gives_one_line_and_exit_2(files, capsys):
    root, run = files["root"], files["run"]
    before = sorted(p.name for p in (root / "out").iterdir()) if (root / "out").exists() else []
    failures = []
    for argv, words in cases(root, run):
        status, err = run_cli(argv, capsys)
        last = err.strip().splitlines()[-1] if err.strip() else ""
        problems = []
        if status != 2:
            problems.append(f"exit {status}")
        if "Traceback" in err:
            problems.append("a traceback")
        if not last.startswith(("ejgym: error:", "ejgym ")) and "error:" not in last:
            problems.append("no error line")
        problems += [f"no {word!r}" for word in words if word not in last]
        if problems:
            failures.append(f"{' '.join(argv)}: {', '.join(problems)}\n    {last}")
    assert not failures, "\n".join(failures)
    # refused settings leave no run folder behind (not even one holding only config.json)
    after = sorted(p.name for p in (root / "out").iterdir()) if (root / "out").exists() else []
    assert after == before
    assert not (root.parent / "escape").exists() and not (root / "escape").exists()


def test_resume_takes_algo_and_env_from_the_run(files, capsys):
    run = files["run"]
    record = json.loads((run / "config.json").read_text())
    # A finished run resumed: no --algo, no --env, nothing trained, the run's own settings.
    assert main(["train", "--resume", str(run), "--no-progress-bar"]) == 0
    assert "run folder" in capsys.readouterr().out
    assert json.loads((run / "config.json").read_text()) == record


def test_resuming_a_finished_run_writes_nothing_outside_its_folder(files, tmp_path, monkeypatch, capsys):
    import tempfile

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert main(["train", "--resume", str(files["run"]), "--no-progress-bar"]) == 0
    assert list(tmp_path.iterdir()) == []  # SB3's configure(None, []) made an empty SB3-<date> folder here


def test_a_run_name_is_one_folder_inside_out(tmp_path):
    for name in ("../escape", "a/b", "..", ".", "", "/abs"):
        with pytest.raises(ValueError, match="--run-name"):
            TrainConfig(algo="ppo", env_id=VSA, out=str(tmp_path), run_name=name)
    assert list(tmp_path.iterdir()) == []


def test_help_texts_say_that_model_files_are_pickles(capsys):
    for command in (["evaluate", "--help"], ["train", "--help"]):
        with pytest.raises(SystemExit):
            main(command)
        text = " ".join(capsys.readouterr().out.split())
        assert "pickle" in text and "trust" in text, command


def test_an_unknown_command_module_is_an_error_not_hidden(monkeypatch):
    from experiments import cli

    monkeypatch.setattr(cli, "_COMMANDS", (*cli._COMMANDS, "no_such_command_module"))
    with pytest.raises(ModuleNotFoundError):
        cli.build_parser()


def test_ctrl_c_during_train_saves_a_checkpoint_and_prints_one_line(tmp_path, monkeypatch, capsys):
    from stable_baselines3 import PPO

    def interrupted(self, *args, **kwargs):
        self.num_timesteps = 16
        raise KeyboardInterrupt

    monkeypatch.setattr(PPO, "learn", interrupted)
    argv = ["train", "--algo", "ppo", "--env", VSA, "--timesteps", "64", "--out", str(tmp_path), "--run-name", "run"]
    assert main([*argv, "--set", TINY_SET.replace("'", ""), "--no-progress-bar"]) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "checkpoint saved" in lines[0] and "--resume" in lines[0], err
    state = json.loads((tmp_path / "run" / "checkpoint" / "state.json").read_text())
    assert state["num_timesteps"] == 16


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


def test_key_value_settings_read_true_and_false_as_yaml_writes_them():
    from experiments.commands.train import parse_kwargs

    text = "select=true,value=False,freeze=TRUE,shaping=none,log_std=-2,tolerance=[0.01, 0.02]"
    parsed = parse_kwargs(text, "--guided-set")
    assert parsed == {
        "select": True,
        "value": False,
        "freeze": True,
        "shaping": "none",
        "log_std": -2,
        "tolerance": [0.01, 0.02],
    }
