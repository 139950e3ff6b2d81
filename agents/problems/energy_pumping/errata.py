r"""The errata of seed 001 computed: Table 1's cubic :math:`C(\bar x)` and the energies of Sect. 4.4.

1. Table 1 prints, for the cubic spring, :math:`C(\bar x) = (F(\bar x; j) - \sqrt{1 - \bar x^4})/(2\bar x^3)`.
   Its own definition after eq. (28), :math:`C = I - 2/(p's)`, gives :math:`F/2 - s/(2\bar x^3)`
   (:class:`optimal.vsa.closed_forms.CubicKernel`); :func:`table_1_cubic_erratum` evaluates Table 1's
   formula against eq. (28) by adaptive quadrature of the cubic profile
   (:class:`optimal.vsa.quadrature.QuadratureKernel`, ``method="adaptive"``) inside ``(0, 1)`` and at 1,
   where both give :math:`\Delta/2 = F(1; j)/2` (so Table 1's :math:`\Delta` stands).
2. Sect. 4.4 gives the energy stored at :math:`T = 4` s as about 26.8 J (linear springs) and 122 J
   (cubic); :func:`energies_erratum` sets them against the optimum of the indirect method
   (:func:`optimal.vsa.solve_indirect`), its re-simulation, the independent direct method
   (:mod:`optimal.vsa.direct`), the deflections the paper's energies correspond to and the final
   times at which the optimal curve reaches them.

Both take about 3 s together (the direct method on the cubic spring is most of it); the benchmark
writes them to ``references/errata__energy-pumping.json`` and the report states them from there.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy import special
from scipy.optimize import brentq

from envs.models.vsa import preset_joint
from optimal.vsa import PumpingProblem, optimal_curve, solve_indirect, solve_pumping
from optimal.vsa.closed_forms import CubicKernel
from optimal.vsa.quadrature import QuadratureKernel

TABLE_1_POINTS = (0.3, 0.6, 0.9)
r"""Normalised deflections :math:`\bar x` inside ``(0, 1)`` at which the two forms of :math:`C` are compared."""
PAPER_FINAL_TIME = 4.0
"""The final time of Sect. 4.4's energies, in s."""
PAPER_ENERGIES = {"linear": 26.8, "cubic": 122.0}
"""Sect. 4.4 of seed 001: "for t_f = 4 s ... the maximum potential energy stored in the linear spring is
approximately 26.8J, whereas for the cubic spring this energy becomes 122J", in J."""
PAPER_ENERGY_QUOTE = (
    "for t_f = 4 s, we see that the maximum potential energy stored in the linear spring is approximately 26.8J, "
    "whereas for the cubic spring this energy becomes 122J and thus more than four times higher (seed 001, Sect. 4.4)"
)
CURVE_WINDOW = (3.8, 4.0, 81)
"""Final times ``(first, last, count)`` on which the optimal curve is solved to find where it reaches the
deflections of the paper's energies (one table of the indirect method, about 0.1 s)."""


def table_1_formula(x: float) -> float:
    r"""Table 1's cubic entry as printed: :math:`(F(\bar x; j) - \sqrt{1 - \bar x^4})/(2\bar x^3)`."""
    return float((special.ellipkinc(np.arcsin(x), -1.0) - np.sqrt(1.0 - x**4)) / (2.0 * x**3))


def table_1_cubic_erratum() -> dict[str, Any]:
    r"""Table 1's cubic :math:`C(\bar x)` against eq. (28) by quadrature and the closed form, inside (0, 1) and at 1."""
    profile = preset_joint("cubic").soft
    quadrature = QuadratureKernel(profile, method="adaptive")
    closed = CubicKernel()
    rows = []
    for x in (*TABLE_1_POINTS, 1.0):
        table, definition = table_1_formula(x), float(quadrature.rate_function(x))
        rows.append(
            {
                "x": x,
                "table_1": table,
                "eq_28_quadrature": definition,
                "closed_form": float(closed.rate_function(x)),
                "difference": table - definition,
            }
        )
    return {
        "table_1_formula": "C(x) = (F(x; j) - sqrt(1 - x^4)) / (2 x^3)",
        "eq_28": "C(x) = I(x) - 2 / (p'(x) s(x))",
        "closed_form_formula": "C(x) = F(x; j)/2 - sqrt(1 - x^4) / (2 x^3)",
        "profile": profile.name,
        "quadrature": "scipy.integrate.quad to a relative tolerance of 1e-13: QuadratureKernel(method='adaptive')",
        "points": rows,
        "turning_jump_quadrature": float(quadrature.turning_jump()),
        "turning_jump_table_1": float(special.ellipk(-1.0)),
    }


def _deflection_of_energy(profile: Any, energy: float, upper: float) -> float:
    """The deflection at which ``profile`` stores ``energy`` (J), on ``(0, upper)``."""
    return float(brentq(lambda q: float(profile.potential(q)) - energy, 0.0, upper, xtol=1e-14, rtol=1e-14))


def _time_reaching(final_times: np.ndarray, values: np.ndarray, level: float) -> float:
    """The latest final time of the grid at which the curve rises through ``level`` (linear interpolation)."""
    below = np.flatnonzero((values[:-1] < level) & (values[1:] >= level))
    if below.size == 0:
        return float("nan")
    i = int(below[-1])
    return float(final_times[i] + (level - values[i]) * (final_times[i + 1] - final_times[i]) / (values[i + 1] - values[i]))


def energies_erratum() -> dict[str, Any]:
    """Sect. 4.4's energies at T = 4 s against the optimum, with the evidence that the optimum is right."""
    springs = {}
    for spring, paper in PAPER_ENERGIES.items():
        joint = preset_joint(spring)
        problem = PumpingProblem(joint, PAPER_FINAL_TIME)
        indirect = solve_indirect(problem)
        direct = solve_pumping(problem, "direct")
        deflection = indirect.max_deflection
        paper_deflection = _deflection_of_energy(joint.stiff, paper, 2.0 * deflection)
        times = np.linspace(*CURVE_WINDOW)
        curve = optimal_curve(joint, times)
        springs[spring] = {
            "paper_energy": paper,
            "success": bool(indirect.success and direct.success),
            "max_deflection": deflection,
            "potential_energy_stiff": indirect.potential_energy_stiff,
            "potential_energy_soft": indirect.potential_energy_soft,
            "relative_difference": (indirect.potential_energy_stiff - paper) / paper,
            "control_signs": [int(u) for u in indirect.control_signs],
            "resimulation_residual": indirect.diagnostics.resimulation_residual,
            "indirect_message": indirect.message,
            "direct_max_deflection": direct.max_deflection,
            "direct_potential_energy_stiff": direct.potential_energy_stiff,
            "direct_relative_difference": abs(direct.max_deflection - deflection) / deflection,
            "direct_message": direct.message,
            "paper_deflection": paper_deflection,
            "paper_deflection_relative": (paper_deflection - deflection) / deflection,
            "paper_deflection_reached_at": _time_reaching(times, curve.objective_values, paper_deflection),
        }
    return {
        "claim": PAPER_ENERGY_QUOTE,
        "final_time": PAPER_FINAL_TIME,
        "springs": springs,
        "energy_ratio_optimum": springs["cubic"]["potential_energy_stiff"] / springs["linear"]["potential_energy_stiff"],
        "energy_ratio_paper": PAPER_ENERGIES["cubic"] / PAPER_ENERGIES["linear"],
    }


def seed_001_errata() -> dict[str, Any]:
    """Both errata of seed 001 (JSON-ready)."""
    started = time.perf_counter()
    return {
        "table_1_cubic_c": table_1_cubic_erratum(),
        "energies": energies_erratum(),
        "seconds": time.perf_counter() - started,
    }
