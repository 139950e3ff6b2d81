"""``ejgym bench envs --clock cpu``: the same measurement on the process's CPU time."""

from __future__ import annotations

import json

import pytest

from experiments.cli import main
from experiments.commands.bench_envs import measure


def test_bench_envs_can_measure_cpu_time(capsys):
    arguments = ["bench", "envs", "--json", "--clock", "cpu", "--rounds", "1", "--single-steps", "200", "--vector-steps", "5"]
    assert main(arguments) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["machine"]["clock"] == "cpu"
    assert result["ViscoElasticRestToRest-v0"]["vector_steps_per_s"] > 0
    assert all(value > 0 for value in result["ratios"].values())


def test_bench_envs_names_an_unknown_clock():
    with pytest.raises(ValueError, match="clock must be one of"):
        measure(single_steps=10, vector_steps=1, rounds=1, clock="sundial")
