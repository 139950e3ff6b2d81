"""The README's results table is generated from the committed result files, not typed by hand."""

from __future__ import annotations

import json
import re
from pathlib import Path

from experiments.report import load_results
from experiments.summary import END, START, readme_table

ROOT = Path(__file__).resolve().parent.parent
FULL = ROOT / "results" / "full"


def test_the_readme_results_table_is_the_one_generated_from_results_full():
    text = (ROOT / "README.md").read_text()
    block = re.search(re.escape(START) + r"\n(.*?)\n" + re.escape(END), text, re.S)
    assert block is not None, "README.md has no generated results block"
    assert block.group(1) == readme_table(load_results(FULL))


def test_every_committed_unit_of_the_full_protocol_was_trained_under_its_current_job():
    """The committed results are the code's: a changed YAML block, guided setting or default makes a unit stale.

    The measured protocol's campaign is committed unit by unit and resumed across sessions, so units may be
    missing; but no committed unit may be stale (the README and the report would show a number that the code no
    longer produces), and no result file may be of a unit the protocol does not have.
    """
    from experiments.benchmark import full_protocol
    from experiments.orchestration import BenchmarkRun

    messages: list[str] = []
    run = BenchmarkRun(full_protocol(), ROOT / "results", ROOT / "runs", log=messages.append)
    present = {path.stem for path in (FULL / "agents").glob("*.json")}
    assert present <= {job.name for job in run.protocol.training}
    assert not [job.name for job in run.pending_training() if job.name in present], messages
    evaluations = {path.stem for path in (FULL / "evaluations").glob("*.json")}
    assert not [job.name for job in run.pending_evaluations() if job.name in evaluations], messages


def test_every_committed_unit_ships_its_selected_and_final_models():
    for path in sorted((FULL / "agents").glob("*.json")):
        record = json.loads(path.read_text())
        for name in ("selected", "final"):
            assert (FULL / record["shipped"][name] / "policy.npz").is_file(), (path.name, name)
