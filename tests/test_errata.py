"""The papers' errata as the benchmark computes them, checked by independent methods and stated by the report."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from scipy import integrate, special

from agents.problems.rest_to_rest.errata import ERRATUM_JOINT, ERRATUM_TARGET
from envs.models.visco_elastic import ViscoElasticJoint
from experiments.benchmark import Protocol
from experiments.cli import main
from experiments.orchestration import BenchmarkRun
from experiments.report import build_report
from optimal.rest_to_rest import RestToRestProblem, solve_rest_to_rest, three_switching_extremals

ERRATA_PROBLEMS = ("rest-to-rest", "energy-pumping", "throwing")
PAPER_ENERGIES = {"linear": 26.8, "cubic": 122.0}  # seed 001, Sect. 4.4, as printed
STIFF = {"linear": lambda q: 8.0 * q**2 / 2.0, "cubic": lambda q: 16.0 * q**4 / 4.0}  # the presets' stiff springs


@pytest.fixture(scope="module")
def errata_run(tmp_path_factory):
    """The errata files of every problem, as ``ejgym benchmark`` writes them (no preset, no curve)."""
    root = tmp_path_factory.mktemp("errata")
    protocol = Protocol("errata", (), 0, presets=(), curves=(), errata=ERRATA_PROBLEMS)
    runner = BenchmarkRun(protocol, results_dir=root / "results", runs_dir=root / "runs", log=lambda _: None)
    runner.run_references()
    return runner


def errata_file(runner: BenchmarkRun, problem: str) -> dict:
    return json.loads(runner.errata_path(problem).read_text())


# ---------------------------------------------------------------------- independent dynamics (scipy's expm, not the model)
def matrices(joint: ViscoElasticJoint) -> tuple[np.ndarray, np.ndarray]:
    """A and B of eq. (6) of seed 000, written here from the paper."""
    total, reduced = joint.m + joint.b, joint.m * joint.b / (joint.m + joint.b)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, -joint.k / reduced, 0, -joint.d / reduced]], dtype=float)
    B = joint.u_max * np.array([0.0, 0.0, 1.0 / total, 1.0 / joint.b])
    return A, B


def final_state(joint: ViscoElasticJoint, switching_times, signs, final_time) -> np.ndarray:
    A, B = matrices(joint)
    augmented = np.zeros((5, 5))
    augmented[:4, :4], augmented[:4, 4] = A, B
    x = np.zeros(4)
    for sign, (a, b) in zip(signs, itertools.pairwise([0.0, *switching_times, final_time]), strict=True):
        step = scipy.linalg.expm(augmented * (b - a))
        x = step[:4, :4] @ x + step[:4, 4] * sign
    return x


def natural_scales(joint: ViscoElasticJoint, target: float) -> np.ndarray:
    static = joint.u_max * joint.m / ((joint.m + joint.b) * joint.k)
    omega = math.sqrt(joint.k * (joint.m + joint.b) / (joint.m * joint.b))
    return np.array([abs(target), static, math.sqrt(joint.u_max * abs(target) / (joint.m + joint.b)), omega * static])


def unique_costate(joint: ViscoElasticJoint, switching_times, last_sign, final_time) -> np.ndarray:
    r"""The only :math:`\lambda_f` with :math:`\sigma(t_i) = 0` at three switchings and :math:`H(t_f) = 0` (4 x 4, by expm)."""
    A, B = matrices(joint)
    rows = [scipy.linalg.expm(A * (final_time - t)) @ B for t in switching_times] + [last_sign * B]
    rhs = np.array([0.0] * len(switching_times) + [-1.0])
    return np.linalg.solve(np.array(rows), rhs)


def minus_u_sigma(joint, costate, switching_times, signs, final_time, points=4001):
    A, B = matrices(joint)
    t = np.linspace(0.0, final_time, points)[:-1]
    sigma = np.array([costate @ scipy.linalg.expm(A * (final_time - s)) @ B for s in t])
    u = np.asarray(signs)[np.searchsorted(switching_times, t, side="right")]
    return t, -u * sigma


# ---------------------------------------------------------------------- seed 000: "always three switchings"
def test_the_errata_joint_has_a_certified_optimum_with_at_least_five_switchings():
    joint = ViscoElasticJoint(**ERRATUM_JOINT)
    assert joint.eigenvalue_case == "complex"  # where Theorem 1 of seed 000 bounds nothing
    solution = solve_rest_to_rest(RestToRestProblem(joint, ERRATUM_TARGET))
    assert solution.success and solution.diagnostics.certified, solution.message
    assert solution.diagnostics.switching_times.size >= 5
    # Independently: the control reaches the target at rest (scipy's expm), sigma vanishes at the switching times
    # and u = -sign(sigma) holds on a grid away from them.
    certificate, tf = solution.diagnostics, solution.final_time
    x = final_state(joint, certificate.switching_times, certificate.control_signs, tf)
    assert np.max(np.abs(x - [ERRATUM_TARGET, 0, 0, 0]) / natural_scales(joint, ERRATUM_TARGET)) <= 1e-8
    A, B = matrices(joint)
    sigma_at = [certificate.costate @ scipy.linalg.expm(A * (tf - t)) @ B for t in certificate.switching_times]
    assert np.max(np.abs(sigma_at)) <= 1e-8 * max(1.0, np.max(np.abs(certificate.costate)))
    t, value = minus_u_sigma(joint, certificate.costate, certificate.switching_times, certificate.control_signs, tf)
    far = np.min(np.abs(t[:, None] - certificate.switching_times[None, :]), axis=1) > 1e-3 * tf
    assert np.all(value[far] > 0.0)


def test_every_three_switching_extremal_is_rejected_and_the_fastest_fails_the_sign_condition_independently():
    joint = ViscoElasticJoint(**ERRATUM_JOINT)
    optimum = solve_rest_to_rest(RestToRestProblem(joint, ERRATUM_TARGET))
    extremals = three_switching_extremals(RestToRestProblem(joint, ERRATUM_TARGET))
    assert extremals and not any(extremal.diagnostics.certified or extremal.success for extremal in extremals)
    assert [e.final_time for e in extremals] == sorted(e.final_time for e in extremals)
    best = extremals[0]
    assert best.diagnostics.switching_times.size == 3 and best.diagnostics.structure == "three-switching"
    assert best.diagnostics.certificate_margin < 0.0 and best.message.startswith("rejected by the certificate")
    # It is a genuine candidate: the law + - + - of eq. (17)-(19) reaches the target at rest (scipy's expm) ...
    assert_allclose(best.diagnostics.control_signs, [1, -1, 1, -1])
    a, b, tf = best.diagnostics.alpha, best.diagnostics.beta, best.final_time
    assert_allclose(best.diagnostics.switching_times, [tf / a, tf / b, (2 * a + a * b - 2 * b) / (2 * a * b) * tf], rtol=1e-12)
    x = final_state(joint, best.diagnostics.switching_times, best.diagnostics.control_signs, tf)
    assert np.max(np.abs(x - [ERRATUM_TARGET, 0, 0, 0]) / natural_scales(joint, ERRATUM_TARGET)) <= 1e-8
    # ... so it is feasible and slower than the certified optimum, as an optimum must be ...
    assert tf > optimum.final_time + 0.05
    # ... and the only costate that makes it an extremal violates u = -sign(sigma) inside an arc: no costate can.
    costate = unique_costate(joint, best.diagnostics.switching_times, best.diagnostics.control_signs[-1], tf)
    t, value = minus_u_sigma(joint, costate, best.diagnostics.switching_times, best.diagnostics.control_signs, tf)
    far = np.min(np.abs(t[:, None] - best.diagnostics.switching_times[None, :]), axis=1) > 1e-3 * tf
    assert np.min(value[far]) < -0.1
    assert_allclose(np.min(value), best.diagnostics.certificate_margin, rtol=1e-2)


def test_the_errata_file_of_seed_000_holds_the_optimum_the_rejected_candidate_and_the_lp(errata_run):
    data = errata_file(errata_run, "rest-to-rest")
    assert data["problem"] == "rest-to-rest"
    erratum = data["three_switchings"]
    optimum, best, lp = erratum["optimum"], erratum["three_switching"]["best"], erratum["lp"]
    solution = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(**erratum["joint"]), erratum["target"]))
    assert optimum["final_time"] == solution.final_time and optimum["certified"]
    assert optimum["switchings"] >= 5 and optimum["switching_function"]["violations"] == []
    assert optimum["switching_function"]["sign_changes"] == optimum["switchings"]
    assert erratum["three_switching"]["certified"] == 0 and not best["certified"]
    # sigma changes sign more often than the three-switching control does: the sign condition fails on an arc.
    assert best["switching_function"]["sign_changes"] > best["switchings"]
    assert best["switching_function"]["violations"]
    assert min(v["worst_value"] for v in best["switching_function"]["violations"]) < 0.0
    # The LP, which assumes no structure, confirms the certified time (within a step) and beats the candidate.
    assert lp["success"] and lp["inflation_below"] > 1.0
    assert abs(lp["final_time"] - optimum["final_time"]) <= lp["dt"]
    assert best["final_time"] - lp["final_time"] > 5 * lp["dt"]


# ---------------------------------------------------------------------- seed 001: Table 1 and Sect. 4.4
def eq_28_cubic(x: float) -> float:
    """C = I - 2/(p' s) for p = x^4 (the cubic spring): I = int_0^x (1 - xi^4)^(-3/2) by scipy's quad."""
    integral = integrate.quad(lambda xi: (1.0 - xi**4) ** -1.5, 0.0, x, epsabs=0.0, epsrel=1e-13)[0]
    return integral - 2.0 / (4.0 * x**3 * math.sqrt(1.0 - x**4))


def test_table_1_cubic_c_disagrees_with_eq_28_inside_and_agrees_at_one(errata_run):
    table = errata_file(errata_run, "energy-pumping")["table_1_cubic_c"]
    inside = [row for row in table["points"] if 0.0 < row["x"] < 1.0]
    assert len(inside) >= 3
    for row in inside:
        x = row["x"]
        printed = (special.ellipkinc(math.asin(x), -1.0) - math.sqrt(1.0 - x**4)) / (2.0 * x**3)
        assert_allclose(row["table_1"], printed, rtol=1e-14)
        assert_allclose(row["eq_28_quadrature"], eq_28_cubic(x), rtol=1e-10)
        assert abs(row["table_1"] - row["eq_28_quadrature"]) > 0.1 * abs(row["eq_28_quadrature"])
    (at_one,) = [row for row in table["points"] if row["x"] == 1.0]
    assert_allclose(at_one["table_1"], special.ellipk(-1.0) / 2.0, rtol=1e-14)  # Delta / 2 = F(1; j) / 2
    assert_allclose(at_one["eq_28_quadrature"], at_one["table_1"], rtol=1e-12)
    assert_allclose(table["turning_jump_quadrature"], special.ellipk(-1.0), rtol=1e-12)


def test_sect_4_4_energies_are_below_the_optimum_whose_methods_agree(errata_run):
    energies = errata_file(errata_run, "energy-pumping")["energies"]
    assert energies["final_time"] == 4.0
    for spring, paper in PAPER_ENERGIES.items():
        row = energies["springs"][spring]
        assert row["success"] and row["paper_energy"] == paper
        # The energy at T is the stiff spring's at the optimal deflection; the paper's is 1.9 % / 4.2 % lower.
        assert_allclose(row["potential_energy_stiff"], STIFF[spring](row["max_deflection"]), rtol=1e-13)
        assert_allclose(row["relative_difference"], (row["potential_energy_stiff"] - paper) / paper, rtol=1e-13)
        assert round(100 * row["relative_difference"], 1) == {"linear": 1.9, "cubic": 4.2}[spring]
        # The independent direct method finds the same optimum, and the indirect one re-simulates to round-off.
        assert row["direct_relative_difference"] < 1e-9 and row["resimulation_residual"] < 1e-9
        # The paper's energy is the stiff spring's at a deflection about 1 % lower, reached before T = 4 s.
        assert_allclose(STIFF[spring](row["paper_deflection"]), paper, rtol=1e-12)
        assert -0.02 < row["paper_deflection_relative"] < 0.0
        assert 3.9 < row["paper_deflection_reached_at"] < 4.0
    assert energies["energy_ratio_paper"] == pytest.approx(122.0 / 26.8)


def test_throwing_states_no_errata_of_its_own(errata_run):
    assert not errata_run.errata_path("throwing").exists()
    assert errata_run.errata_path("rest-to-rest").exists() and errata_run.errata_path("energy-pumping").exists()


def test_a_rerun_does_not_recompute_the_errata(errata_run, monkeypatch):
    from agents.problems import PROBLEMS

    def forbidden(*args, **kwargs):
        raise AssertionError("a finished errata file was recomputed")

    for name in ("rest-to-rest", "energy-pumping"):
        monkeypatch.setattr(PROBLEMS[name], "errata", forbidden)
    rerun = BenchmarkRun(errata_run.protocol, errata_run.results_dir, errata_run.runs_dir, log=lambda _: None)
    rerun.run_references()
    assert rerun.done == []


# ---------------------------------------------------------------------- the report states them from the file
def test_the_report_states_the_errata_with_the_numbers_of_the_file(errata_run, tmp_path):
    text = build_report(errata_run.folder, tmp_path / "report").read_text()
    assert "## Errata of the papers" in text
    section = text[text.index("## Errata of the papers") :]
    seed_000 = errata_file(errata_run, "rest-to-rest")["three_switchings"]
    optimum, best, lp = seed_000["optimum"], seed_000["three_switching"]["best"], seed_000["lp"]
    assert f"**Certified optimum: {optimum['switchings']} switchings**" in section
    assert f"t_f* = {optimum['final_time']:.6f} s" in section
    assert ", ".join(f"{t:.6f}" for t in optimum["switching_times"]) in section
    assert f"arrives at t_f = {best['final_time']:.6f} s" in section
    assert f"its margin is {best['certificate_margin']:.4f}" in section
    assert f"N* = {lp['steps']} steps, t_lp = {lp['final_time']:.2f} s" in section
    seed_001 = errata_file(errata_run, "energy-pumping")
    for row in seed_001["table_1_cubic_c"]["points"]:
        assert f"| {row['x']:g} | {row['table_1']:.6f} | {row['eq_28_quadrature']:.6f} |" in section
    for spring, row in seed_001["energies"]["springs"].items():
        assert f"| {spring} | {row['paper_energy']:g} | {row['potential_energy_stiff']:.3f} | " in section
        assert f"{row['relative_difference']:.1%}" in section
    assert "consistency check of the costate walk" in section


def test_the_report_follows_a_changed_errata_file_and_refuses_a_damaged_one(errata_run, tmp_path, capsys):
    import shutil

    folder = tmp_path / "results"
    shutil.copytree(errata_run.folder, folder)
    path = folder / "references" / "errata__rest-to-rest.json"
    data = json.loads(path.read_text())
    data["three_switchings"]["optimum"]["final_time"] = 1.2345678
    path.write_text(json.dumps(data))
    assert "t_f* = 1.234568 s" in build_report(folder, tmp_path / "report").read_text()
    path.write_text('{"problem": "rest-to-rest", "seconds": 1.0}')
    assert main(["report", str(folder), "--out", str(tmp_path / "again")]) == 2
    error = capsys.readouterr().err
    assert str(path) in error and "three_switchings is missing" in error and "Traceback" not in error


# ---------------------------------------------------------------------- what the VSA's check is called where users read it
def test_the_vsa_check_is_named_a_consistency_check_not_a_certificate(capsys):
    from experiments.sections import SECTIONS

    assert main(["solve", "energy-pumping", "--final-time", "2"]) == 0
    out = capsys.readouterr().out
    assert "consistency check of the costate walk" in out and "not a proof of optimality" in out
    assert "--method direct" in out
    for name in ("energy-pumping", "throwing"):
        note = SECTIONS[name].table({"references": {}}, {}, [])[0]
        assert "consistency check of its costate walk" in note and "direct method" in note
        assert "proof in floating point" in note and "certified" not in note.replace("rather than certified", "")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"scans": 24}, "scans"), ({"scans": ()}, "scans"), ({"scans": (24, 2)}, "scans"), ({"starts": 0}, "starts")],
)
def test_three_switching_extremals_refuses_bad_options_by_name(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name} must be"):
        three_switching_extremals(RestToRestProblem(ViscoElasticJoint(**ERRATUM_JOINT), ERRATUM_TARGET), **kwargs)
    with pytest.raises(ValueError, match="target"):
        three_switching_extremals(RestToRestProblem(ViscoElasticJoint(**ERRATUM_JOINT), 0.0))
