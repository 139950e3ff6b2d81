"""The README's results table is generated from the committed result files, not typed by hand."""

from __future__ import annotations

import re
from pathlib import Path

from experiments.report import load_results
from experiments.summary import END, START, readme_table

ROOT = Path(__file__).resolve().parent.parent


def test_the_readme_results_table_is_the_one_generated_from_results_full():
    text = (ROOT / "README.md").read_text()
    block = re.search(re.escape(START) + r"\n(.*?)\n" + re.escape(END), text, re.S)
    assert block is not None, "README.md has no generated results block"
    assert block.group(1) == readme_table(load_results(ROOT / "results" / "full"))


def test_every_unit_of_the_full_protocol_has_a_result_trained_under_its_current_job():
    """The committed results are the code's: a changed YAML block, guided setting or default makes a unit stale.

    The benchmark redoes a stale unit when it is run again; until then the README and the report would show a
    number that the code no longer produces, so a change that makes units stale lands with their reruns.
    """
    from experiments.benchmark import full_protocol
    from experiments.orchestration import BenchmarkRun

    messages: list[str] = []
    run = BenchmarkRun(full_protocol(), ROOT / "results", ROOT / "runs", log=messages.append)
    assert [job.name for job in run.pending_training()] == [], messages
    assert [job.name for job in run.pending_evaluations()] == []
