r"""The rest-to-rest problem of seed 000 as one object, whatever method solves it.

One joint, one displacement and, for the discrete-time methods, the environment's time grid and goal
box (:class:`envs.models.goal_box.Discretisation`, built by the task:
``RestToRestProblem(task.joint, task.target, task.discretisation())``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.goal_box import Discretisation
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest.limits import check_solvable

FloatArray = npt.NDArray[np.float64]

__all__ = ["RestToRestProblem"]


@dataclass(frozen=True)
class RestToRestProblem:
    r"""The time-optimal rest-to-rest problem of seed 000 for one joint and displacement.

    The problem depends on the parameters only through :math:`\omega T` and :math:`\zeta T`, with the
    time scale :math:`T = \sqrt{M |r_f| / u_{max}}` (scale time by :math:`T`, :math:`r` by
    :math:`r_f` and :math:`\phi` by :math:`u_{max} T^2 / b`): the solver works in arc fractions of
    :math:`t_f` and in :math:`t_f / T`.
    """

    joint: ViscoElasticJoint
    """The visco-elastic joint (any ``m, b, k > 0``, ``d >= 0``, ``u_max > 0``)."""
    target: float
    r"""The displacement :math:`r_f \ne 0` of the centre of mass in m; a negative one mirrors the control."""
    grid: Discretisation | None = None
    """The environment's step, goal box (centred on ``target``) and time limit: needed by the discrete-time methods."""

    def __post_init__(self) -> None:
        """Validate the joint, the target and the grid, by name."""
        if not isinstance(self.joint, ViscoElasticJoint):
            raise ValueError(f"joint must be a ViscoElasticJoint, got {type(self.joint).__name__}")
        object.__setattr__(self, "target", validation.nonzero("target", self.target))
        if self.grid is not None:
            if not isinstance(self.grid, Discretisation):
                raise ValueError(f"grid must be a Discretisation (task.discretisation()), got {type(self.grid).__name__}")
            if self.grid.target != self.target:
                raise ValueError(
                    f"grid: the goal box is centred on r = {self.grid.target:g}, not on the target {self.target:g}"
                )
        check_solvable(self.joint, self.target)

    @property
    def distance(self) -> float:
        """:math:`|r_f|`."""
        return abs(self.target)

    @cached_property
    def time_scale(self) -> float:
        r""":math:`T = \sqrt{M |r_f| / u_{max}}` (half the rigid-body minimum time)."""
        return self.joint.time_scale(self.target)

    @cached_property
    def scales(self) -> FloatArray:
        """Natural scales of ``(r, phi, r', phi')`` (those of the environment's goal box)."""
        return self.joint.scales(self.target)

    @cached_property
    def end_state(self) -> FloatArray:
        r""":math:`x_f = (|r_f|, 0, 0, 0)`: the solver works with a positive target and mirrors the control."""
        return np.array([self.distance, 0.0, 0.0, 0.0])

    def mirrored(self, joint: ViscoElasticJoint) -> RestToRestProblem:
        """The problem of ``joint`` over :math:`|r_f|` (no grid): the continuation's neighbouring problems."""
        return replace(self, joint=joint, target=self.distance, grid=None)

    def require_grid(self) -> Discretisation:
        """The grid, or a ``ValueError`` saying that the discrete-time methods need one."""
        if self.grid is None:
            raise ValueError(
                "grid must be given for the discrete-time methods: RestToRestProblem(joint, target, task.discretisation())"
            )
        return self.grid
