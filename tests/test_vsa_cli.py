"""``ejgym solve energy-pumping`` and ``ejgym bench energy-pumping``.

Expected values are analytic: before the soft quarter period the optimum stays soft, so
:math:`\\phi(T) = \\sin(\\omega_1 T)/\\omega_1` and :math:`\\dot\\phi(T) = \\cos(\\omega_1 T)` for the linear
spring; the energies follow from the deflection by :math:`V_i = k_i\\phi^2/2` or :math:`c_i\\phi^4/4`.
"""

from __future__ import annotations

import json
import math

import pytest
from numpy.testing import assert_allclose

from experiments.cli import main

REQUIRED = (
    "max_deflection",
    "final_deflection",
    "switching_times",
    "control_signs",
    "potential_energy_soft",
    "potential_energy_stiff",
    "success",
    "message",
)


def run_json(capsys, *argv):
    status = main(["solve", "energy-pumping", *argv, "--json"])
    out = capsys.readouterr().out
    return status, json.loads(out)


def test_linear_json_has_the_contract_fields_and_physics(capsys):
    status, data = run_json(capsys, "--spring", "linear", "--final-time", "4")
    assert status == 0
    for key in REQUIRED:
        assert key in data
    assert data["success"] is True
    phi = data["final_deflection"]
    assert data["max_deflection"] == abs(phi)
    assert_allclose(data["potential_energy_soft"], 2.0 * phi**2 / 2, rtol=1e-14)
    assert_allclose(data["potential_energy_stiff"], 8.0 * phi**2 / 2, rtol=1e-14)
    assert len(data["control_signs"]) == len(data["switching_times"]) + 1
    assert data["control_signs"][-1] == -1  # the last arc of a deflection optimum is soft (Sect. 4.4)
    assert all(0 < a < b < 4 for a, b in zip(data["switching_times"], data["switching_times"][1:], strict=False))


def test_short_horizon_is_analytic(capsys):
    omega = math.sqrt(2.0)
    status, data = run_json(capsys, "--final-time", "1")
    assert status == 0 and data["switching_times"] == [] and data["control_signs"] == [-1]
    assert_allclose(data["max_deflection"], math.sin(omega) / omega, rtol=1e-13)
    status, data = run_json(capsys, "--final-time", "0.3", "--task", "link-velocity")
    assert status == 0 and data["objective"] == "link_velocity"
    assert_allclose(data["max_link_velocity"], math.cos(omega * 0.3), rtol=1e-13)


def test_cubic_constants_inertia_and_initial_state(capsys):
    status, data = run_json(
        capsys, "--spring", "cubic", "--k-soft", "3", "--k-stiff", "10", "--inertia", "2", "--phi0", "0.2", "--dphi0", "-0.5",
        "--final-time", "2.5",
    )  # fmt: skip
    assert status == 0 and data["success"]
    assert data["parameters"] == {
        "spring": "cubic", "k_soft": 3.0, "k_stiff": 10.0, "inertia": 2.0, "phi0": 0.2, "dphi0": -0.5, "task": "deflection",
    }  # fmt: skip
    phi = data["final_deflection"]
    assert_allclose(data["potential_energy_soft"], 3.0 * phi**4 / 4, rtol=1e-14)
    assert_allclose(data["potential_energy_stiff"], 10.0 * phi**4 / 4, rtol=1e-14)
    assert data["initial_state"] == [0.2, -0.5]


def test_curve(capsys):
    status, data = run_json(capsys, "--spring", "linear", "--curve", "0.02:4:5")
    assert status == 0
    assert_allclose(data["final_times"], [0.02, 1.015, 2.01, 3.005, 4.0])
    assert len(data["max_deflection"]) == 5 and all(data["success"])
    omega = math.sqrt(2.0)
    assert_allclose(data["max_deflection"][:2], [math.sin(omega * t) / omega for t in (0.02, 1.015)], rtol=1e-13)
    energies = zip(data["final_deflection"], data["potential_energy_soft"], data["potential_energy_stiff"], strict=True)
    for phi, soft, stiff in energies:
        assert_allclose([soft, stiff], [phi**2, 4 * phi**2], rtol=1e-14)
    status, data = run_json(capsys, "--spring", "cubic", "--curve", "1:1:1", "--task", "link-velocity")
    assert status == 0 and "max_link_velocity" in data and len(data["final_times"]) == 1


def test_text_output(capsys):
    assert main(["solve", "energy-pumping", "--spring", "cubic", "--final-time", "2"]) == 0
    out = capsys.readouterr().out
    assert "switching times" in out and "stiff profile" in out
    assert main(["solve", "energy-pumping", "--curve", "0.5:1:2"]) == 0
    assert "V_stiff" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["--inertia", "0"], "--inertia"),
        (["--final-time", "-1"], "--final-time"),
        (["--k-soft", "8", "--k-stiff", "2"], "soft"),
        (["--spring", "cubic", "--k-soft", "-1"], "--k-soft"),
        (["--phi0", "0", "--dphi0", "0"], "initial_state"),
        (["--curve", "1:2"], "--curve"),
        (["--curve", "2:1:5"], "--curve"),
        (["--curve", "a:b:c"], "--curve"),
        (["--grid-points", "3"], "--grid-points"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, name):
    assert main(["solve", "energy-pumping", *argv]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ejgym: error:") and name in lines[0]
    assert captured.out == ""


def test_help_describes_the_command(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["solve", "energy-pumping", "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "--curve" in out and "link-velocity" in out and "seed 001" in out


def test_bench_reports_json(capsys):
    argv = ["bench", "energy-pumping", "--springs", "linear", "--solves", "2", "--curve-points", "3", "--direct-solves", "1"]
    assert main([*argv, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    entry = data["linear"]
    assert entry["indirect_solves"] == 2 and entry["curve_points"] == 3 and entry["indirect_solve_success"]
    assert entry["indirect_solve_median_s"] > 0 and entry["curve_s"] > 0 and entry["direct_solve_median_s"] > 0
    assert abs(entry["direct_minus_indirect_relative"][0]) < 1e-6
    assert data["targets"] == {"solve_median_s": 0.05, "curve_s": 10.0}


def test_figures_are_drawn_by_ejgym(capsys, tmp_path):
    """Fig. 6 (with --curve) and Fig. 7 (one final time) come from ``ejgym solve energy-pumping --figure``."""
    pytest.importorskip("matplotlib")
    curve_path, ratio_path = tmp_path / "fig6.png", tmp_path / "fig7.png"
    assert main(["solve", "energy-pumping", "--curve", "0.1:4:20", "--figure", str(curve_path)]) == 0
    assert main(["solve", "energy-pumping", "--spring", "cubic", "--final-time", "2", "--figure", str(ratio_path)]) == 0
    capsys.readouterr()
    for path in (curve_path, ratio_path):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_direct_method_from_the_command_line(capsys):
    status, data = run_json(capsys, "--method", "direct", "--final-time", "2")
    assert status == 0 and data["method"] == "direct" and data["success"]
    assert_allclose(data["max_deflection"], 0.973191938, atol=5e-10)
    assert data["diagnostics"]["polished_starts"] >= 1 and data["fun"] == data["max_deflection"]
    assert main(["solve", "energy-pumping", "--method", "direct", "--curve", "1:2:3"]) == 2
    assert "--curve" in capsys.readouterr().err


def test_bench_feedback_episode():
    """The feedback's cost per decision over one (short) episode, and its score against the open-loop optimum."""
    from experiments.commands.bench_energy_pumping import bench_feedback

    entry = bench_feedback("linear", "deflection", final_time=1.5, dt=0.05)
    assert entry["decisions"] == 30 and 0 < entry["decision_median_s"] <= entry["decision_max_s"]
    assert 0.999 <= entry["score_against_open_loop_optimum"] <= 1 + 1e-9
    reuse = entry["reuse"]  # the same episode reading the last optimum's tail while on it: the same score
    assert reuse["solves"] + reuse["reused"] == 30 and reuse["solves"] < 30
    assert reuse["score_against_open_loop_optimum"] == entry["score_against_open_loop_optimum"]
