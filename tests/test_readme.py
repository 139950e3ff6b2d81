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
