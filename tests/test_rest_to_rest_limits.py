"""The stated limits of the certified rest-to-rest solver are the ones that solve (issue 27, "Unclear").

``k`` is accepted up to :data:`MAX_PHASE` (what double precision can resolve), but certification is only
tested up to :data:`CERTIFIED_PHASE`: inside it every joint of a sweep over the damping certifies; beyond
it a failure says why, and points to the discrete optimum, which needs no certificate.
"""

from __future__ import annotations

import pytest

from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest import RestToRestProblem, solve_rest_to_rest
from optimal.rest_to_rest.limits import CERTIFIED_PHASE, MAX_PHASE, phase

TARGET = 10.0
MASS = 0.5


def joint_at(oscillation: float, d: float) -> ViscoElasticJoint:
    """Case A's masses with the stiffness that makes ``omega t_R`` equal ``oscillation``."""
    unit = ViscoElasticJoint(m=MASS, b=MASS, k=1.0, d=d)
    k = unit.reduced_mass * (oscillation / (2.0 * unit.time_scale(TARGET))) ** 2
    return ViscoElasticJoint(m=MASS, b=MASS, k=k, d=d)


def test_the_phase_is_omega_times_the_rigid_body_time():
    # case A: omega = sqrt(k (1/m + 1/b)) = sqrt(0.5 * 4) = sqrt(2) rad/s, t_R = 2 sqrt(r_f M / u_max) = 2 sqrt(10) s
    joint = ViscoElasticJoint(m=MASS, b=MASS, k=0.5, d=1.0)
    assert phase(joint, TARGET) == pytest.approx(2.0**0.5 * 2.0 * 10.0**0.5, rel=1e-12)
    assert phase(joint_at(1234.5, 0.3), TARGET) == pytest.approx(1234.5, rel=1e-12)
    assert CERTIFIED_PHASE < MAX_PHASE


@pytest.mark.parametrize("d", [0.0, 0.1, 1.0, 3.0, 10.0])
def test_every_joint_up_to_the_tested_phase_certifies(d):
    solution = solve_rest_to_rest(RestToRestProblem(joint_at(CERTIFIED_PHASE, d), TARGET))
    assert solution.success, solution.message
    assert solution.diagnostics.certified


def test_a_failure_beyond_the_tested_phase_says_why_and_points_to_the_discrete_optimum():
    # Case A's damping at k = 1e5 N/m (omega t_R = 4e3 rad): issue 27 found "no certified solution found" alone.
    joint = ViscoElasticJoint(m=MASS, b=MASS, k=1e5, d=1.0)
    solution = solve_rest_to_rest(RestToRestProblem(joint, TARGET))
    assert not solution.success
    assert "no certified solution found" in solution.message
    assert f"{CERTIFIED_PHASE:g} rad" in solution.message and "discrete optimum" in solution.message
