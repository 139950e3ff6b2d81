"""Bad input to the VSA solver and ``ejgym solve energy-pumping`` (issue 12): bounded, named, never NaN.

The horizon test is analytic: with linear springs nothing blows up in finite time, so a message that
says "hardening spring blows up" is wrong for them; and the energy of the optimum grows geometrically
with the final time, so at T = 1e6 s no double-precision answer exists: the solver must refuse in words.
"""

from __future__ import annotations

import json
import math

import pytest

from experiments.cli import main
from optimal.vsa import MAX_GRID_POINTS, IndirectSolver, PumpingProblem, preset_joint, solve_indirect, solve_pumping


def test_grid_points_has_an_upper_bound_named_with_its_range(capsys):
    assert main(["solve", "energy-pumping", "--grid-points", "100000000"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "--grid-points" in lines[0] and f"[16, {MAX_GRID_POINTS}]" in lines[0]
    assert captured.out == ""
    with pytest.raises(ValueError, match="grid_points"):
        IndirectSolver(preset_joint("linear"), grid_points=MAX_GRID_POINTS + 1)


def test_curve_count_has_an_upper_bound(capsys):
    assert main(["solve", "energy-pumping", "--curve", "1:2:100000000"]) == 2
    assert "--curve" in capsys.readouterr().err


def test_long_horizon_with_linear_springs_is_refused_in_true_words(capsys):
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 1e6))
    assert not solution.success
    assert "hardening" not in solution.message and "blows up" not in solution.message
    assert "linear" in solution.message and "geometrically" in solution.message
    assert main(["solve", "energy-pumping", "--final-time", "1e6"]) == 1
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "hardening" not in out
    assert main(["solve", "energy-pumping", "--final-time", "1e6", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["success"] is False and "geometrically" in data["message"]
    assert all(not (isinstance(value, float) and math.isnan(value)) for value in data.values())


def test_cubic_blow_up_still_says_unbounded():
    solution = solve_indirect(PumpingProblem(preset_joint("cubic"), 7.0))
    assert not solution.success and solution.message.startswith("unbounded") and "hardening" in solution.message


def test_linear_optimum_below_the_energy_limit_is_still_answered():
    """Below the limit the answer exists and is certified (the optimum grows, it does not blow up)."""
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 20.0))
    assert solution.success and solution.max_deflection > 1e3


def test_curve_text_prints_no_nan_for_unsolved_final_times(capsys):
    assert main(["solve", "energy-pumping", "--curve", "1:1e300:3"]) == 1
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and out.count("no answer") == 2 and "1 of 3 final times solved" in out
    assert main(["solve", "energy-pumping", "--curve", "1e-300:1e-300:1"]) == 1
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "not resolved" in out


def test_a_final_time_below_the_resolution_says_so():
    """T = 1e-11 s is 1.4e-11 soft time scales: no bracket, and the message says why."""
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 1e-11))
    assert not solution.success and "no bracket" in solution.message and "time scale" in solution.message
    # 1e-10 s is still resolved, and analytic: before the soft quarter period the optimum stays soft
    solution = solve_indirect(PumpingProblem(preset_joint("linear"), 1e-10))
    assert solution.success and solution.control_signs == (-1,)
    assert math.isclose(solution.max_deflection, math.sin(math.sqrt(2.0) * 1e-10) / math.sqrt(2.0), rel_tol=1e-13)


def test_extreme_parameters_print_no_warning(capsys):
    for argv in (["--inertia", "1e-300"], ["--phi0", "1e300"], ["--k-stiff", "1e300"]):
        status = main(["solve", "energy-pumping", *argv])
        captured = capsys.readouterr()
        assert status in (1, 2) and "Warning" not in captured.err and "nan" not in captured.out.lower()


def test_direct_method_does_not_pass_off_a_capped_schedule_as_the_optimum():
    """The linear optimum switches 92 times at T = 70 s (indirect method), more at 100 s: 48 switchings cannot do."""
    solution = solve_pumping(PumpingProblem(preset_joint("linear"), 100.0), method="direct", random_starts=20, polish=1)
    assert not solution.success and solution.message.startswith("FAILED") and "switch_cap" in solution.message
