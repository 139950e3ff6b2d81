"""A NumPy-batched ``VectorEnv`` of the rest-to-rest task, on the same model and task code as the single env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

from envs.models.visco_elastic import PARAMETER_NAMES, ZohCoefficients, zoh_step_batch
from envs.reset_options import rest_to_rest_options
from envs.rest_to_rest_task import make_rest_to_rest_task
from envs.vector_base import Advance, TaskVectorEnv, autoreset_mode_of, copy_seeds

__all__ = ["ViscoElasticRestToRestVectorEnv", "autoreset_mode_of"]

_ONE = np.asarray(1.0)  # 0-d: a faster ufunc operand than the float
_FEW = 8  # up to this many copies at the target distance, the rest of the goal test is done copy by copy


class ViscoElasticRestToRestVectorEnv(TaskVectorEnv):
    """``num_envs`` copies of :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, stepped as one batch.

    Same arguments as the single environment (its docstring documents the task), plus
    ``num_envs`` and ``autoreset_mode`` (``"next_step"``, Gymnasium's default, or ``"same_step"``;
    see :class:`envs.vector_base.TaskVectorEnv`). The physics is the single env's: one ZOH step
    shared by all copies, or one per copy when parameters are randomised, applied by
    :func:`envs.models.visco_elastic.zoh_step_batch` with the single env's operations, so that
    every copy equals a single env bit for bit. The goal test, errors and observation are the
    task's (:meth:`RestToRestTask.in_goal`, :meth:`~RestToRestTask.errors`,
    :meth:`~RestToRestTask.observe`), computed row by row on the ``(4, num_envs)`` state into
    preallocated buffers, with the same operations; the clip to the observation bounds is skipped
    where they are proven to hold (from rest, undisturbed) and applied after a start set by reset
    options and always under disturbances.
    ``infos`` holds per-copy arrays ``time``, ``state``, ``physical_state``, ``is_success`` and
    ``target``, and with disturbances ``disturbance_force_noise`` (N) and ``disturbance_impulse``
    (bool), the entries of the single env's ``info["disturbance"]``. Episodes never outlive their end: a
    finished copy restarts (autoreset). No rendering.

    Randomness: copy ``i`` draws its episodes (target, parameters, impulse, mismatch, start) and its force
    noise from its own generator, seeded with ``seed + i`` by ``reset(seed=seed)`` (as Gymnasium's
    ``SyncVectorEnv`` seeds its copies), in the order the single env draws them, and a copy that
    restarts draws no noise for the step it ignores: copy ``i`` equals a single env reset with
    ``seed + i`` bit for bit, randomised and disturbed ones included. ``reset()`` without a seed
    before any seeded one seeds the copies from ``self.np_random``. The attributes ``joints``
    (each copy's :attr:`~envs.rest_to_rest.ViscoElasticRestToRestEnv.episode_joint`) and
    ``plant_joints`` (each copy's simulated joint) mirror the single env's.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = "next_step",
        render_mode: str | None = None,
        **task_kwargs: Any,
    ) -> None:
        """Build ``num_envs`` copies of the task; ``task_kwargs`` are the single env's arguments."""
        task = make_rest_to_rest_task(**task_kwargs)
        bound = task.observation_bound()
        super().__init__(num_envs, autoreset_mode, render_mode, -bound, bound)
        self.task = task
        n = self.num_envs
        # Rows r, phi, r', phi': each a contiguous array of the copies; a step writes the other buffer.
        self._state = np.zeros((4, n))
        self._next_state = np.zeros((4, n))
        # The same rows as tuples of views, made once: unpacking a (4, n) array makes four views each time.
        self._rows = tuple(self._state)
        self._next_rows = tuple(self._next_state)
        self._work = np.zeros(n)
        self._targets = np.full(n, task.target)
        self._errors = np.zeros((4, n))  # the task's errors (r - r_f, phi, r', phi') / scales
        self._error_rows = tuple(self._errors)
        self._distance = np.zeros(n)
        # Step counts as floats (exact integers): steps * dt is then one float multiply, as in the single env.
        self._steps = np.zeros(n)
        self._oldest = 0
        self._joints = [task.joint] * n
        self._extras = np.zeros((n, len(task.extra_names)))
        self._extras32 = self._extras.astype(np.float32)
        self._own_joints = False  # whether copies have joints other than the nominal one
        self._rngs: list[np.random.Generator] | None = None  # one per copy, seeded by reset(seed=...)
        self._normals: tuple[list[Any], list[Any]] | None = None  # (the rngs, their bound standard_normal)
        disturbances = task.disturbances
        self._disturbed = disturbances.active
        self._noise = disturbances.force_noise
        self._mismatched = disturbances.model_mismatch > 0.0
        self._plants = [task.joint] * n  # the simulated joints (the episode joints unless mismatched)
        self._shift = np.zeros(n)  # r_episode = r_plant + shift * phi (and the same for the speeds)
        self._reported = np.zeros((4, n))  # the state in the episode joints' coordinates, if mismatched
        self._reported_rows = tuple(self._reported)
        self._impulse_steps = np.full(n, -1.0)
        self._kick = np.zeros((2, n))  # the impulse's change of r' and phi'
        self._u_max = np.full(n, task.joint.u_max)
        self._force_noise = np.zeros(n)  # this step's noise in N
        self._fired = np.zeros(n, dtype=bool)
        self._set_zoh()
        self._set_task_constants()
        self._success = np.zeros(n, dtype=bool)
        self._potential: Any = 0.0
        self._clip = False
        self._width = self.single_observation_space.shape[0]
        self._rewards = np.full(n, -task.dt)  # copied for every step's rewards

    def _set_task_constants(self) -> None:
        """Goal box, scales, step count and dt as numbers (one per row), the observation's bounds."""
        task = self.task
        # 0-d arrays rather than floats: faster as ufunc operands, the same bits.
        self._half_widths = tuple(np.asarray(v) for v in task.goal_box().half_widths)
        self._other_half_widths = task.goal_box().half_widths[1:, None]  # phi, r', phi' (a column)
        self._other_half_width_floats = tuple(float(v) for v in task.goal_box().half_widths[1:])
        self._inverse_scales = tuple(np.asarray(v) for v in 1.0 / task.scales.as_array())
        self._max_steps = task.max_steps
        self._dt = np.asarray(task.dt)
        self._bound = task.observation_bound()[:4].astype(np.float32)

    def _set_zoh(self) -> None:
        """The ZOH coefficients of :func:`zoh_step_batch`: 0-d arrays for all copies, or arrays, one entry per copy."""
        dt = self.task.dt
        if self._own_joints:
            self._zoh = ZohCoefficients.stack([joint.zoh(dt) for joint in self._plants])
            self._to_physical = np.stack([joint.decoupled_to_physical for joint in self._joints])
        else:
            # 0-d arrays: NumPy multiplies an array by them faster than by Python floats (same bits).
            self._zoh = ZohCoefficients(*(np.asarray(value) for value in self.task.joint.zoh(dt)))
            self._to_physical = self.task.joint.decoupled_to_physical
            self._state_and_physical = np.hstack([np.eye(4), self._to_physical.T])

    def set_tolerance(self, tolerance: float | Sequence[float]) -> None:
        """Change the goal box's tolerance at once (a curriculum tightens it during training)."""
        self.task = self.task.with_tolerance(tolerance)
        self._set_task_constants()
        self._success = self._evaluate()

    @property
    def joints(self) -> list[Any]:
        """Each copy's episode joint (the single env's ``episode_joint``: what its observation reports)."""
        return list(self._joints)

    @property
    def plant_joints(self) -> list[Any]:
        """Each copy's simulated joint (the single env's ``plant_joint``; differs only with ``model_mismatch``)."""
        return list(self._plants)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every copy; ``seed`` seeds copy ``i`` with ``seed + i`` (or ``seed[i]``, a list); ``options`` apply to all.

        The infos carry, besides the step's keys, ``parameters``: the single env's ``info["parameters"]``
        (``m, b, k, d, u_max`` of each copy's episode joint) in Gymnasium's layout, a dict of arrays with
        their ``_key`` masks.
        """
        seeds = copy_seeds(seed, self.num_envs)
        if seeds is not None:
            self._rngs = [seeding.np_random(value)[0] for value in seeds]
        observations, infos = super().reset(seed=seed, options=options)
        parameters: dict[str, Any] = {}
        for name in PARAMETER_NAMES:
            parameters[name] = np.array([getattr(joint, name) for joint in self._joints])
            parameters[f"_{name}"] = self._all
        infos["parameters"], infos["_parameters"] = parameters, self._all
        if self._disturbed:  # the single env's reset info["disturbance"], in the step's flat keys
            infos["disturbance_force_noise"] = np.zeros(self.num_envs)
            infos["disturbance_impulse"] = np.zeros(self.num_envs, dtype=bool)
        return observations, infos

    def _copy_normals(self) -> list[Any]:
        """Each copy's ``standard_normal``, bound once per set of generators (one scalar draw each, as the single env)."""
        rngs = self._copy_rngs()
        if self._normals is None or self._normals[0] is not rngs:
            self._normals = (rngs, [rng.standard_normal for rng in rngs])
        return self._normals[1]

    def _copy_rngs(self) -> list[np.random.Generator]:
        if self._rngs is None:
            seeds = self.np_random.integers(0, 2**63, size=self.num_envs)
            self._rngs = [seeding.np_random(int(value))[0] for value in seeds]
        return self._rngs

    # ------------------------------------------------------------------ episodes
    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start new episodes in the copies ``indices`` (copy ``i`` drawing from its own generator)."""
        task = self.task
        if options is not None:
            options = rest_to_rest_options(options)
        if task.randomized or options or self._disturbed or task.start_range is not None:
            rngs = self._copy_rngs()
            for i in indices:
                target, joint, state = task.episode_options(options, rngs[i])
                self._targets[i] = target
                self._joints[i] = joint
                self._extras[i] = task.episode_extras(target, joint)
                self._u_max[i] = joint.u_max
                plant = joint
                if self._disturbed:  # the single env's draws and arithmetic, per copy
                    disturbance = task.sample_disturbance(joint, rngs[i])
                    plant = disturbance.plant_joint
                    self._impulse_steps[i] = disturbance.impulse_step
                    self._kick[:, i] = (
                        plant.b / plant.total_mass * disturbance.impulse_velocity,
                        disturbance.impulse_velocity,
                    )
                drawn = task.sample_start(options, rngs[i])  # last, as in the single env
                if drawn is not None:
                    state = drawn
                self._plants[i] = plant
                if plant is not joint:
                    shift = joint.b / joint.total_mass - plant.b / plant.total_mass
                    self._shift[i] = shift
                    r, phi, v, w = (float(value) for value in state)
                    state = (r - shift * phi, phi, v - shift * w, w)
                else:
                    self._shift[i] = 0.0
                self._state[:, i] = state
            self._extras32 = self._extras.astype(np.float32)
            self._force_noise[indices] = 0.0
            self._fired[indices] = False
        else:
            self._targets[indices] = task.target
            if self._own_joints:  # otherwise every copy has the nominal joint already
                for i in indices:
                    self._joints[i] = task.joint
                    self._plants[i] = task.joint
                self._u_max[indices] = task.joint.u_max
            self._state[:, indices] = 0.0
        self._steps[indices] = 0
        self._oldest = int(self._steps.max())  # the longest-running copy's steps, for the truncation test
        # Observations from rest stay within the task's bounds (RestToRestTask.observation_bound), so the
        # clip is a no-op there; a start set by reset options may be anywhere, so it is clipped until the
        # next reset without options.
        if len(indices) == self.num_envs:
            self._clip = bool(options)
        # Under disturbances the bounds are not proven (the force noise is unbounded): always clip.
        self._clip = self._clip or bool(options) or self._disturbed
        own = (task.randomized or bool(options) or self._own_joints or self._mismatched) and any(
            joint is not task.joint for joint in (*self._joints, *self._plants)
        )
        if own or self._own_joints:
            self._own_joints = own
            self._set_zoh()
        self._success = self._evaluate()
        if task.shaping != "none":
            self._potential = task.shaping_potential(self._error_rows)

    def _evaluate(self) -> npt.NDArray[np.bool_]:
        """The task's errors into ``self._errors`` and its goal test, with the task's operations, row by row.

        Rows times floats rather than whole arrays times arrays of constants (twice the memory traffic).
        Sets ``self._any_inside``: whether some copy ended in the goal box.
        """
        r, phi, v, w = self._reported_rows_now()
        e_r, e_phi, e_v, e_w = self._error_rows
        distance, multiply = self._distance, np.multiply
        s_r, s_phi, s_v, s_w = self._inverse_scales
        np.subtract(r, self._targets, distance)  # r - r_f
        multiply(distance, s_r, e_r)
        multiply(phi, s_phi, e_phi)
        multiply(v, s_v, e_v)
        multiply(w, s_w, e_w)
        np.abs(distance, distance)
        inside = np.less_equal(distance, self._half_widths[0])
        if not np.count_nonzero(inside):  # most steps: no copy is at the target distance, so none is in the box
            self._any_inside = False
            return inside
        # The other three conditions only for the few copies at the target distance.
        near = inside.nonzero()[0]
        if len(near) <= _FEW:  # one float test per copy beats five NumPy calls on fancy-indexed rows
            h_phi, h_v, h_w = self._other_half_width_floats
            self._any_inside = False
            for i in near.tolist():
                if abs(phi[i]) <= h_phi and abs(v[i]) <= h_v and abs(w[i]) <= h_w:
                    self._any_inside = True
                else:
                    inside[i] = False
        else:
            state = self._reported_state()
            inside[near] = np.logical_and.reduce(np.abs(state[1:, near]) <= self._other_half_widths, axis=0)
            self._any_inside = bool(np.count_nonzero(inside))
        return inside

    def _reported_state(self) -> npt.NDArray[np.float64]:
        """The state rows in the episode joints' coordinates: the plant's own unless ``model_mismatch``.

        Up to date after :meth:`_reported_rows_now` (which :meth:`_evaluate` calls first).
        """
        return self._reported if self._mismatched else self._state

    def _reported_rows_now(self) -> tuple[npt.NDArray[np.float64], ...]:
        """Compute the reported state (if ``model_mismatch``) and return its rows."""
        if not self._mismatched:
            return self._rows
        r, phi, v, w = self._rows
        reported = self._reported_rows
        reported[1][...] = phi
        reported[3][...] = w
        np.add(r, np.multiply(self._shift, phi), reported[0])
        np.add(v, np.multiply(self._shift, w), reported[2])
        return reported

    def _disturb(self, u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Add this step's force noise to ``u`` and give the impulses that are due, as the single env's ``_disturb``.

        Copies that restart this step (next-step autoreset) ignore their action: their single env
        would reset instead of stepping, so they draw no noise and take no kick.
        """
        skip = self._autoreset if self._next_step and self._restart_pending else None
        if self._noise > 0.0:
            normals = self._copy_normals()
            if skip is None:
                draws = np.array([normal() for normal in normals])
            else:
                draws = np.array(
                    [0.0 if skipped else normal() for normal, skipped in zip(normals, skip.tolist(), strict=True)]
                )
            noise = self._noise * draws
            u = u + noise
            self._force_noise = noise * self._u_max
        fired = self._steps == self._impulse_steps
        if skip is not None:
            fired &= ~skip
        if fired.any():
            kicked = np.flatnonzero(fired)
            self._state[2, kicked] = self._state[2, kicked] + self._kick[0, kicked]
            self._state[3, kicked] = self._state[3, kicked] + self._kick[1, kicked]
        self._fired = fired
        return u

    def _advance(self, u: npt.NDArray[np.float64]) -> Advance:
        task = self.task
        if self._disturbed:
            u = self._disturb(u)
        # Tuples of row views (what zoh_step_batch unpacks the (4, n) arrays into), made once.
        zoh_step_batch(self._rows, u, self._zoh, self._next_rows, self._work)  # type: ignore[arg-type]
        self._state, self._next_state = self._next_state, self._state
        self._rows, self._next_rows = self._next_rows, self._rows
        np.add(self._steps, _ONE, self._steps)
        self._oldest += 1
        terminated = self._evaluate()
        if self._oldest >= self._max_steps:
            truncated = self._steps >= self._max_steps
            np.greater(truncated, terminated, out=truncated)  # truncated and not terminated
        else:  # no copy has reached the time limit (the usual case): skip the comparisons
            truncated = np.zeros(self.num_envs, dtype=bool)
        self._maybe_ended = self._any_inside or self._oldest >= self._max_steps
        rewards = self._rewards.copy()
        if task.shaping != "none":
            potential = task.shaping_potential(self._error_rows)
            after = np.where(terminated, 0.0, potential)
            rewards += task.shaping_gamma * after - self._potential
            self._potential = potential
        self._success = terminated
        return rewards, terminated, truncated

    def _observe(self) -> npt.NDArray[np.float32]:
        width = self._width
        if width == 4:
            observation = self._errors.T.astype(np.float32)
        else:
            observation = np.empty((self.num_envs, width), dtype=np.float32)
            observation[:, :4] = self._errors.T
            observation[:, 4:] = self._extras32
        if self._clip:
            # After the rounding to float32, as good as the single env's clip before it (rounding is monotone).
            core = observation[:, :4]
            np.minimum(core, self._bound, out=core)
            np.maximum(core, -self._bound, out=core)
        return observation

    def _infos(self) -> dict[str, Any]:
        if self._own_joints:
            # astype of the transposed view is NumPy's fast path for a contiguous (n, 4) copy.
            state = self._reported_state().T.astype(np.float64)
            physical = np.einsum("nij,nj->ni", self._to_physical, state)
        else:
            # One product gives both: x [I | T^T] = (x, T x), the identity columns exactly (products
            # by 1 and 0 of finite numbers, sums with 0), and it costs less than a copy and a product.
            both = self._state.T @ self._state_and_physical
            state, physical = both[:, :4], both[:, 4:]
        mask = self._all
        infos = {
            "time": self._steps * self._dt,
            "_time": mask,
            "state": state,
            "_state": mask,
            "physical_state": physical,
            "_physical_state": mask,
            "is_success": self._success.copy(),
            "_is_success": mask,
            "target": self._targets.copy(),
            "_target": mask,
        }
        if self._disturbed:
            # Flat keys, not a nested dict: envs.sb3.VectorEnvAdapter splits one level of arrays.
            infos.update(
                disturbance_force_noise=self._force_noise.copy(),
                _disturbance_force_noise=mask,
                disturbance_impulse=self._fired.copy(),
                _disturbance_impulse=mask,
            )
        return infos
