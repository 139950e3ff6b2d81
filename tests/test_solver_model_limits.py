"""The solvers refuse what the model itself cannot step, with the same limits as the envs (issue 27).

``solve rest-to-rest --u-max 1e308`` passed the solver's precision checks and failed inside linprog
("A_ub must not contain values inf"); ``solve energy-pumping --k-soft 1e-320`` ran for a minute with
RuntimeWarnings and answered "no answer". Both now go through the model's finite-step limits of
``envs.models`` before any solving.
"""

from __future__ import annotations

import pytest

from envs.models.visco_elastic import ViscoElasticJoint
from envs.models.vsa import PowerSpring, VariableStiffnessJoint
from experiments.cli import main
from optimal.rest_to_rest import RestToRestProblem
from optimal.vsa import PumpingProblem


def one_error_line(capsys, argv):  # type: ignore[no-untyped-def]
    status = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("ejgym: error:"), captured.err
    assert "Traceback" not in captured.err and "Warning" not in captured.err
    return lines[0]


def test_a_force_whose_gain_overflows_is_refused_by_flag_with_its_range(capsys):
    line = one_error_line(capsys, ["solve", "rest-to-rest", "--u-max", "1e308"])
    assert "--u-max in (" in line


def test_the_rest_to_rest_problem_refuses_a_joint_the_model_cannot_step():
    joint = ViscoElasticJoint(m=0.5, b=0.5, k=0.5, d=1.0, u_max=1e308)
    with pytest.raises(ValueError, match="u_max / b = inf"):
        RestToRestProblem(joint, 10.0)


def test_a_soft_stiffness_whose_frequency_underflows_is_refused(capsys):
    line = one_error_line(capsys, ["solve", "energy-pumping", "--k-soft", "1e-320"])
    assert "k_soft / inertia = 1e-320 is not a normal double" in line
    joint = VariableStiffnessJoint(1.0, PowerSpring(1e-320, 1), PowerSpring(8.0, 1))
    with pytest.raises(ValueError, match="k_soft / inertia"):
        PumpingProblem(joint, 2.0)
