"""The ``ejgym`` command line: help texts, JSON output, one-line errors."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from experiments.cli import build_parser, main


def subcommands(parser):
    actions = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return actions[0].choices if actions else {}


def test_every_command_has_a_help_text(capsys):
    parser = build_parser()
    for name, sub in subcommands(parser).items():
        assert sub.description, name
        with pytest.raises(SystemExit) as exit_info:
            main([name, "--help"])
        assert exit_info.value.code == 0
        assert "usage: ejgym" in capsys.readouterr().out
        for target, leaf in subcommands(sub).items():
            assert leaf.description, f"{name} {target}"
            with pytest.raises(SystemExit) as exit_info:
                main([name, target, "--help"])
            assert exit_info.value.code == 0
            assert "usage: ejgym" in capsys.readouterr().out


def test_console_script_is_installed():
    executable = shutil.which("ejgym")
    assert executable is not None, "pip install -e . should install the ejgym console script"
    out = subprocess.run([executable, "--help"], check=True, capture_output=True, text=True, timeout=120).stdout
    assert "bench" in out and "benchmark" in out


def test_bench_envs_prints_one_json_object(capsys):
    assert main(["bench", "envs", "--json", "--rounds", "1", "--single-steps", "200", "--vector-steps", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    for name in ("ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0 (cubic)", "CartPole-v1", "Pendulum-v1"):
        assert result[name]["single_steps_per_s"] > 0
    assert result["ViscoElasticRestToRest-v0"]["vector_steps_per_s"] > 0
    assert "vector_steps_per_s" not in result["Pendulum-v1"]
    assert len(result["ratios"]) >= 4 and all(value > 0 for value in result["ratios"].values())


def test_a_closed_pipe_ends_the_command_without_a_traceback():
    """``ejgym ... --json | head -c 10``: the reader leaves early; no BrokenPipeError traceback."""
    executable = shutil.which("ejgym")
    if executable is None:
        pytest.skip("the console script is not installed")
    process = subprocess.Popen(
        [executable, "solve", "rest-to-rest", "--case", "A", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    process.stdout.close()  # the reader is gone before anything is written
    _, stderr = process.communicate(timeout=120)
    assert b"Traceback" not in stderr, stderr.decode()
    assert process.returncode in (0, 141)
