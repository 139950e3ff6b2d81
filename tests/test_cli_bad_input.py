"""Bad input to ``ejgym`` found by a hostile user (issue 27): one line naming the flag, exit 2, nothing left behind.

Each case runs :func:`experiments.cli.main` in-process in a fresh folder (``tmp_path``) that holds a
plain file, a folder, a results folder with an empty ``references/``, a text file that is no journal,
an Optuna journal, and a run folder with a config and a checkpoint state (no model: nothing is
trained, every refusal happens before training).
"""

from __future__ import annotations

import json
import math

import pytest

from experiments.cli import main

VSA = "VSAEnergyPumpingLinearT2-v0"
TINY = "n_envs=2,n_steps=16,batch_size=32"
TRAIN = ["train", "--algo", "ppo", "--env", VSA, "--timesteps", "64", "--out", "runs", "--no-progress-bar"]
# (what old code did not refuse trained: a tiny PPO, so that checking these cases on it stays quick)
EVALUATE = ["evaluate", "--policy", "stiff", "--env", VSA, "--episodes", "1"]


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A fresh working folder with the files the cases name."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "notes.txt").write_text("this is not an optuna journal\n")
    (tmp_path / "folder").mkdir()
    (tmp_path / "results" / "references").mkdir(parents=True)
    run = tmp_path / "run"
    (run / "checkpoint").mkdir(parents=True)
    config = {"algo": "ppo", "env_id": VSA, "seed": 0, "timesteps": 64, "out": "runs", "run_name": "run"}
    (run / "config.json").write_text(json.dumps({"config": config}))
    (run / "checkpoint" / "state.json").write_text(json.dumps({"num_timesteps": 64}))
    from experiments.tuning import StudySpec, open_study

    open_study(tmp_path / "journal.log", StudySpec("sac", VSA, 1, 60))
    return tmp_path


CASES = [
    # Tracebacks
    (["solve", "rest-to-rest", "--rf", "1e308"], ["--rf"]),
    (["solve", "rest-to-rest", "--rf=-1e308"], ["--rf"]),
    (["solve", "rest-to-rest", "--rf", "-1e308"], ["--rf"]),  # a negative exponent number is a value, not a flag
    (["solve", "rest-to-rest", "--dt", "1e-320"], ["--dt"]),
    ([*TRAIN, "--set", TINY, "--env-kwargs", "dt=1e-320"], ["dt"]),
    (["solve", "energy-pumping", "--figure", "afile/fig.png"], ["--figure"]),
    (["solve", "energy-pumping", "--figure", "nodir/x/fig.png"], ["--figure"]),
    (["solve", "energy-pumping", "--figure", "folder"], ["--figure"]),
    (["bench", "envs", "--single-steps", "0"], ["--single-steps"]),
    (["bench", "envs", "--vector-steps", "0"], ["--vector-steps"]),
    ([*TRAIN, "--run-name", "r" * 300, "--set", TINY], ["--run-name"]),
    ([*TRAIN, "--set", f"{TINY},ent_coef=nan"], ["ent_coef"]),
    ([*TRAIN, "--set", f"{TINY},policy_kwargs='dict(net_arch=[-1])'"], ["net_arch"]),
    (["report", "results", "--readme", "missing.md"], ["--readme"]),
    (["report", "results", "--readme", "folder"], ["--readme"]),
    (["tune", "--show", "notes.txt"], ["--show"]),
    ([*TRAIN, "--threads", "100000", "--set", TINY], ["--threads"]),
    # Silent nonsense
    (["report", "", "--json"], ["results", "must name a folder"]),
    (["report", "results", "--out", ""], ["--out"]),
    ([*TRAIN[:-3], "--out", "", "--no-progress-bar", "--set", TINY], ["--out"]),
    (["tune", "--algo", "sac", "--env", VSA, "--out", ""], ["--out"]),
    (["tune", "--algo", "sac", "--env", VSA, "--runs", ""], ["--runs"]),
    (["train", "--resume", ""], ["--resume", "must name a folder"]),
    ([*TRAIN, "--run-name", "two\nlines", "--set", TINY], ["--run-name"]),
    ([*TRAIN, "--run-name", "-dash", "--set", TINY], ["--run-name"]),
    (["solve", "rest-to-rest", "--tolerance", "0.1"], ["--tolerance", "--dt"]),
    ([*TRAIN, "--set", TINY, "--env-kwargs", "dt=0.01,dt=0.02"], ["--env-kwargs", "dt", "twice"]),
    ([*EVALUATE, "--env-kwargs", "final_time=2,final_time=4"], ["--env-kwargs", "final_time", "twice"]),
    ([*TRAIN, "--set", TINY, "--env-kwargs", "dt=0x10"], ["--env-kwargs", "0x10"]),
    ([*TRAIN, "--set", f"{TINY},n_epochs=0x2"], ["--set", "0x2"]),
    ([*TRAIN, "--set", f"{TINY},n_steps=16"], ["--set", "n_steps", "twice"]),
    (["solve", "rest-to-rest", "--rf", "0x10"], ["--rf", "decimal"]),
    (["train", "--resume", "run", "--seed", "1"], ["--seed"]),
    (["train", "--resume", "run", "--out", "elsewhere"], ["--out"]),
    (["train", "--resume", "run", "--timesteps", "32"], ["--timesteps", "64"]),
    (["report", "results", "--out", "report"], ["references"]),
    (["tune", "--show", "journal.log", "--env", "NoSuch-v0"], ["--env"]),
    (["tune", "--show", "journal.log", "--algo", "sac"], ["--algo"]),
    # Unclear
    (["evaluate", "--model", "run/config.json"], ["--model", ".zip model file"]),
    (["solve", "rest-to-rest", "--rf", "abc"], ["--rf", "finite decimal number"]),
    ([*EVALUATE[:-1], "x"], ["--episodes", "[1, "]),
    (["bench", "envs", "--rounds", "0"], ["--rounds", "[1, "]),
    (["solve", "rest-to-rest", "--k", "1e308"], ["--k"]),
    (["solve", "rest-to-rest", "--d", "1e300"], ["--d"]),
    (["solve", "rest-to-rest", "--u-max", "1e-320"], ["--u-max"]),
    (["solve", "rest-to-rest", "--rf", "1e-320", "--dt", "0.05"], ["--dt"]),
    (["solve", "energy-pumping", "--grid-points", "x"], ["--grid-points", "[16, "]),
    # found beyond the list: numbers at 0, -1, nan, inf, 1e308, 1e-320, '' and out of their range
    ([*TRAIN, "--seed", "-1", "--set", TINY], ["--seed"]),
    ([*TRAIN, "--seed", "99999999999", "--set", TINY], ["--seed"]),
    ([*TRAIN, "--verbose", "7", "--set", TINY], ["--verbose"]),
    ([*TRAIN, "--wall-clock", "1e308", "--set", TINY], ["--wall-clock"]),
    ([*TRAIN, "--wall-clock", "nan", "--set", TINY], ["--wall-clock"]),
    ([*TRAIN, "--timesteps", "1e3"], ["--timesteps"]),
    (["evaluate", "--policy", "stiff", "--env", VSA, "--episodes", "1000000000000"], ["--episodes"]),
    (["tune", "--algo", "sac", "--env", VSA, "--decisions", "1e308"], ["--decisions"]),
    (["tune", "--algo", "sac", "--env", VSA, "--json"], ["--json"]),
    (["bench", "rest-to-rest", "--lp-dt", "1e-320"], ["--lp-dt"]),
    (["bench", "rest-to-rest", "--lp-dt", "inf"], ["--lp-dt"]),
    (["bench", "rest-to-rest", "--repeats", "0"], ["--repeats"]),
    (["solve", "rest-to-rest", "--m", "inf"], ["--m"]),
    (["solve", "rest-to-rest", "--dt", "nan"], ["--dt"]),
    (["solve", "rest-to-rest", "--dt", "0.05", "--tolerance", "1"], ["--tolerance"]),
    (["solve", "energy-pumping", "--phi0", "1e308"], ["--phi0"]),
    (["solve", "energy-pumping", "--final-time", "inf"], ["--final-time"]),
    (["solve", "energy-pumping", "--inertia", ""], ["--inertia"]),
    (["diagnose", "rest-to-rest", ""], ["FILE"]),
    (["diagnose", "rest-to-rest", "afile", "--episode", "-1"], ["--episode"]),
]


def run_cli(argv, capsys):
    try:
        status = main(argv)
    except SystemExit as exit_info:  # argparse's own errors
        status = exit_info.code
    except Exception as error:  # a traceback, reported by the test
        status = f"{type(error).__name__} raised: {error}"
    captured = capsys.readouterr()
    return status, captured.err


def listing(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def case_id(argv):
    for common, short in ((TRAIN, "train ..."), (EVALUATE, "evaluate ...")):
        if argv[: len(common)] == common:
            argv = [short, *argv[len(common) :]]
    return " ".join(argv).replace("\n", "\\n")[:100]


@pytest.mark.parametrize(("argv", "words"), CASES, ids=[case_id(argv) for argv, _ in CASES])
def test_bad_input_gives_one_line_naming_the_flag_and_exit_2(folder, capsys, argv, words):
    before = listing(folder)
    status, err = run_cli(argv, capsys)
    lines = err.strip().splitlines()
    assert status == 2, (status, err)
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert "error:" in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert listing(folder) == before  # nothing created, not even an empty folder


def test_a_tiny_displacement_is_solved_not_refused_for_a_step_it_was_not_given(folder, capsys):
    # Without --dt no env step is involved: r_f = 1e-320 m is the rigid-body motion, t_f* = 2 sqrt(M r_f / u_max).
    assert main(["solve", "rest-to-rest", "--rf", "1e-320", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"]
    assert out["final_time"] == pytest.approx(2.0 * math.sqrt(1.0 * 1e-320 / 1.0), rel=1e-6)


def test_the_stated_range_of_rf_is_one_that_solves(folder, capsys):
    # The refusal of --rf 1e308 states |--rf| <= X; a value just inside X is solved (not refused again).
    assert main(["solve", "rest-to-rest", "--rf", "1e308"]) == 2
    line = capsys.readouterr().err.strip()
    high = float(line.split("|--rf| in (0, ")[1].split("]")[0])
    assert 1e6 < high < 1e308
    status = main(["solve", "rest-to-rest", "--rf", repr(0.999 * high), "--json"])
    err = capsys.readouterr().err
    assert "error" not in err and status in (0, 1)  # solved: certified or an answer saying why not


def test_a_negative_number_with_an_exponent_is_a_value(folder, capsys):
    assert main(["solve", "rest-to-rest", "--rf", "-1e1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["final_time"] == pytest.approx(9.247380324, abs=1e-8)  # case A


def test_env_kwargs_keep_decimal_numbers_and_words():
    from experiments.commands.train import parse_kwargs

    assert parse_kwargs("dt=0.05,final_time=2,case=A,tolerance=[0.01, 1e-3],x=-1_000") == {
        "dt": 0.05,
        "final_time": 2,
        "case": "A",
        "tolerance": [0.01, 1e-3],
        "x": -1000,
    }
