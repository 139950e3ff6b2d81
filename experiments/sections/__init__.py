"""The report's part of each problem, by problem name (:mod:`agents.problems`).

A new problem adds a module here defining its :class:`ReportSection` and registers it
(:func:`register_section`), as this project's own are below.
"""

from __future__ import annotations

from experiments.sections import energy_pumping, rest_to_rest, throwing
from experiments.sections.base import ReportSection

SECTIONS: dict[str, ReportSection] = {}
"""Every problem's report section, by problem name."""


def register_section(section: ReportSection) -> ReportSection:
    """Add the report section of a problem (one per problem)."""
    if section.problem in SECTIONS and SECTIONS[section.problem] is not section:
        raise ValueError(f"a report section of problem {section.problem!r} is already registered")
    SECTIONS[section.problem] = section
    return section


for _section in (rest_to_rest.SECTION, energy_pumping.SECTION, throwing.SECTION):
    register_section(_section)

__all__ = ["SECTIONS", "ReportSection", "register_section"]
