"""The report's part of each problem, by problem name (:mod:`agents.problems`).

A new problem adds a module here defining ``SECTION`` and its name in :data:`SECTION_MODULES`.
"""

from __future__ import annotations

import importlib

from experiments.sections.base import ReportSection

SECTION_MODULES = ("rest_to_rest", "energy_pumping", "throwing")
"""The section modules, one per problem."""

SECTIONS: dict[str, ReportSection] = {}
"""Every problem's report section, by problem name."""

for _module in SECTION_MODULES:
    _section = importlib.import_module(f"experiments.sections.{_module}").SECTION
    SECTIONS[_section.problem] = _section

__all__ = ["SECTIONS", "ReportSection"]
