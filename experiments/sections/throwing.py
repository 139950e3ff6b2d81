"""The report's part of the VSA throwing task (seed 001): the link velocity reached at T against its optimum."""

from __future__ import annotations

from experiments.sections.energy_pumping import PumpingSection


class ThrowingSection(PumpingSection):
    r"""The energy-pumping section's table and control figures, for :math:`|\dot q(T)|`."""

    problem = "throwing"
    quantity = "abs(q'(T))"
    achieved_header = "abs(q'(T)) (rad/s)"
    achieved_field = "link_velocity"
    unit = "rad/s"
    figure_prefix = "throwing"
    heading = "VSA throwing"
    plotted_state = (1, "phi' (rad/s)")


SECTION = ThrowingSection()
