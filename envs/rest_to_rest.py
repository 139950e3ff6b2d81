"""The time-optimal rest-to-rest task of seed 000 as a Gymnasium environment."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from envs.actions import scalar_action
from envs.models.visco_elastic import zoh_step
from envs.reset_options import rest_to_rest_options
from envs.rest_to_rest_config import RestToRestConfig
from envs.rest_to_rest_disturbances import EpisodeDisturbance
from envs.rest_to_rest_rendering import RestToRestRenderer
from envs.rest_to_rest_task import RestToRestTask, build_rest_to_rest_task
from envs.task_config import constructor_signature


class ViscoElasticRestToRestEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    r"""Move a two-mass visco-elastic joint from rest to rest over a distance in minimum time.

    ## Description

    The task of seed 000 (Cioffi, Capotondi, De Luca, *Time-optimal control of a visco-elastic
    joint*): a motor of mass ``b`` and a link of mass ``m``, joined by a spring ``k`` and a damper
    ``d``, start at rest; a bounded force on the motor must bring the joint to rest, undeformed, at
    the displacement ``r_f`` of its centre of mass, as fast as possible. The optimum is bang-bang
    (three switchings in the paper's cases); :mod:`optimal` computes and certifies it.

    ## Dynamics

    In the decoupled state :math:`x = (r, \phi, \dot r, \dot\phi)` of eq. (2), with the centre of
    mass :math:`r = (mq + b\theta)/M` and the deflection :math:`\phi = \theta - q`:

    .. math::

        M\ddot r = u_{max} u, \qquad \ddot\phi + 2\zeta\dot\phi + \omega^2\phi = u_{max} u / b,

    :math:`M = m + b`, :math:`\omega^2 = k M/(m b)`, :math:`\zeta = d M/(2 m b)`. The force is held
    constant over each step of ``dt`` seconds and the state is advanced by the exact zero-order-hold
    discretisation (:class:`envs.models.ViscoElasticJoint`), not by a numerical integrator.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``:

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | motor force as a fraction of ``u_max`` | -1 | 1 | 1 |

    Out-of-range actions are clipped to ``[-1, 1]``; a NaN, infinite or complex action, or one whose
    shape is not ``(1,)``, raises ``ValueError``.

    ## Observation Space

    ``Box(-bound, bound, (4 + extras,), float32)``, errors to the goal in the natural scales of the
    joint (:class:`envs.rest_to_rest_task.Scales`):

    | Num | Observation | Scale |
    |-----|-------------|-------|
    | 0 | :math:`(r - r_f)` | :math:`|r_f|` (m) |
    | 1 | deflection :math:`\phi` | static deflection :math:`u_{max} m/(M k)` (m) |
    | 2 | centre-of-mass speed :math:`\dot r` | :math:`\sqrt{u_{max}|r_f|/M}` (m/s) |
    | 3 | deflection rate :math:`\dot\phi` | :math:`\omega` times the static deflection (m/s) |
    | 4... | randomised quantities: ``r_f``, and those of ``m, b, k, d`` with a spread | their nominal values |

    The scales are those of the nominal joint and target. With ``observe_parameters=False`` the
    randomised quantities are left out (the observation is the four errors): the policy must then
    act without knowing the episode's joint, a partially observed task (the target still enters
    through the error ``r - r_f``). The bounds hold for any policy from rest
    within the time limit (see :meth:`RestToRestTask.observation_bound`), the ``impulse`` and the
    ``model_mismatch`` plants included; the observation is clipped to them, which matters for an
    initial state set far away through ``reset(options=...)`` and, rarely, under ``force_noise``
    (unbounded, so not covered by the bounds).

    ## Rewards

    ``-dt`` per step, so the undiscounted return is minus the time to the goal: it ranks policies
    exactly as the objective (7) of seed 000 does. With ``shaping="distance"`` a potential-based
    term :math:`\gamma\Phi(s') - \Phi(s)` (Ng, Harada and Russell, 1999) is added, with
    :math:`\Phi = -w\lVert e\rVert_2` on the normalised errors (observation entries 0-3) and
    :math:`\Phi = 0` at the goal; ``shaping="time"`` uses minus a lower estimate of the time to go
    instead (:meth:`RestToRestTask.shaping_potential`). With ``shaping_gamma`` equal to the agent's
    discount the optimal policy is unchanged, while the learning signal is dense.

    ## Starting State

    At rest at the origin, ``x = 0`` -- or, with ``start_range=(low, high)`` (m), at rest and
    undeformed at :math:`r(0)` drawn uniformly in it, after every other draw (the fixed presets
    ``ViscoElasticRestToRest{A,B,C}-v0`` draw their start so, as Gymnasium's classic-control envs
    do; their region and its sizing rule are in docs/environments.md); ``reset(options={"start":
    "nominal"})`` gives the origin, the paper's exact start, on any of them -- unless
    ``reset(options=...)`` sets ``initial_state``
    (physical ``(q, theta, q', theta')``) or ``initial_decoupled_state``; ``target`` and
    ``parameters`` (a mapping of any of ``m, b, k, d, u_max``) can be set the same way; any other
    option, or a value of the wrong kind, raises ``ValueError`` naming it. With ``target_range`` or
    ``parameter_spread``, each episode draws its own target and parameters from ``self.np_random``
    (then, with disturbances, its impulse time and its plant's mismatch, in this order). After
    ``reset()``, :attr:`episode_joint`, :attr:`episode_target` and :attr:`state` are what a
    controller may know of the episode (the optimum of :mod:`optimal` is computed from them);
    :attr:`plant_joint` and :attr:`impulse_time` are the hidden truth of a disturbed episode.

    ## Episode End

    1. Termination: the state enters the goal box ``|x - (r_f, 0, 0, 0)| <= tolerance * scales``
       (:meth:`RestToRestTask.goal_box`, shared with the discrete-time optimum of
       :mod:`optimal`). The default of 1 % of each scale is a trade-off: the looser the box, the
       earlier a policy can arrive; the tighter, the closer the task is to the paper's exact
       rest-to-rest motion and the harder it is to learn. With the default box the best policy
       (the LP optimum of :mod:`optimal.rest_to_rest.discrete`) arrives at 9.10, 7.80 and 7.10 s in cases A, B,
       C at ``dt = 0.05 s`` (9.09, 7.78, 7.06 s at 0.01 s), 1.6 %, 0.9 % and 0.6 % before the
       continuous optima 9.2474, 7.8747 and 7.1407 s of seed 000.
    2. Truncation: the time limit ``time_limit`` (default five rigid-body minimum times,
       :math:`5 \cdot 2\sqrt{M|r_f|/u_{max}}` = 31.6 s for the presets) is reached, after
       ``ceil(time_limit / dt)`` steps. This is the only time limit: the environment is registered
       without ``max_episode_steps``, so ``gym.make(..., dt=...)`` cannot end an episode elsewhere.

    After either, the episode is over: ``step()`` raises ``RuntimeError`` until ``reset()`` is
    called (as in :class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`). The vector environment
    restarts finished copies itself (autoreset).

    ## Info

    ``time`` (s), ``state`` (decoupled), ``physical_state`` (``q, theta, q', theta'``),
    ``is_success`` (in the goal box), ``target`` (m) and, at reset, ``parameters`` (dict, those of
    :attr:`episode_joint`), so that a solver can compute the optimum of the very episode. With any
    disturbance on, ``disturbance`` too: ``{"force_noise": N, "impulse": bool}``, the force noise
    added over this step in N and whether the impulse was given at its start (at reset
    ``{"force_noise": 0.0, "impulse": False}``). Under ``model_mismatch``, ``state``,
    ``physical_state``, the goal test and the observation are those of the plant's true motion,
    expressed in the coordinates of eq. (2) of the nominal :attr:`episode_joint` (the centre of
    mass of its masses), so that a controller reads the measurement as it knows the joint.

    ## Arguments

    ```python
    import gymnasium as gym
    import envs

    gym.register_envs(envs)
    env = gym.make("ViscoElasticRestToRest-v0", case="C", dt=0.02)
    env = gym.make("ViscoElasticRestToRest-v0", m=1.0, b=0.3, k=4.0, d=0.0, target=-2.0)
    ```

    ``case`` (``"A"``, ``"B"``, ``"C"``: Sect. V of seed 000; default A), ``m``, ``b``, ``k``,
    ``d``, ``u_max``, ``target`` (explicit values override the case), ``dt`` (default 0.05 s),
    ``time_limit`` (s), ``tolerance`` (a fraction, or four: distance, deflection, speed, rate),
    ``shaping``, ``shaping_weight``, ``shaping_gamma``, ``target_range`` (``(low, high)`` in m, one
    side of 0: each episode draws ``r_f`` uniformly), ``start_range`` (``(low, high)`` in m: each episode
    starts at rest at :math:`r(0)` drawn uniformly in it; see Starting State), ``render_mode`` (``"human"`` or
    ``"rgb_array"``; needs the ``render`` extra), and:

    * ``parameter_spread``: a relative spread in ``[0, 1)`` for all of ``m, b, k, d``, or a mapping
      of some of them to their own (the others stay nominal); each episode draws each parameter
      uniformly in ``nominal * [1 - spread, 1 + spread]``. ``ViscoElasticRestToRestRandom-v0`` is
      ``k=1.25, parameter_spread={"m": 0.2, "b": 0.2, "k": 0.6, "d": 0.5}, target_range=(5, 15)``:
      ``k`` in [0.5, 2] N/m (the eigenvalues of cases A-C), ``d`` in [0.5, 1.5] N s/m, ``m`` and
      ``b`` in [0.4, 0.6] kg, ``r_f`` in [5, 15] m.
    * ``observe_parameters`` (default ``True``): whether the observation carries the randomised
      quantities (see Observation Space).

    Disturbances, all off by default (an undisturbed env draws nothing for them, so its episodes
    are those of an env without these arguments, bit for bit), drawn from ``self.np_random``:

    * ``force_noise`` (default 0): standard deviation of a Gaussian force added to the motor's, as a
      fraction of ``u_max`` (N per N), drawn at every step and held over it, so the ZOH step stays
      exact; the force applied is ``u_max * (clip(action) + force_noise * z)``, ``z ~ N(0, 1)``, and
      may exceed ``u_max``. ``force_noise=0.1`` with ``u_max = 1`` N is a noise of 0.1 N rms. The noise
      of every step of the current episode (in N, as ``info["disturbance"]``) is kept in
      :attr:`force_noise_drawn`, also under an action repeat, whose ``info`` shows only its last step.
    * ``impulse`` (default ``None``): ``(velocity, (t_low, t_high))``, a kick of ``velocity`` m/s to
      the motor speed :math:`\dot\theta` (an impulse of ``b * velocity`` N s on the motor, which
      changes :math:`\dot r` by ``b/M * velocity`` and :math:`\dot\phi` by ``velocity``), once per
      episode at the start of step ``j`` (time ``j dt``), ``j`` drawn uniformly per episode among the
      steps with ``t_low <= j dt <= t_high`` s; the window must contain one before the time limit.
      An episode that ends before ``j dt`` receives none.
    * ``model_mismatch`` (default 0): a relative spread ``s`` in ``[0, 1)``; the simulated plant's
      ``m, b, k, d`` are those of the episode's joint times factors drawn per episode uniformly in
      ``[1 - s, 1 + s]`` (:attr:`plant_joint`), while the observation's randomised quantities,
      ``info["parameters"]`` and :attr:`episode_joint` report the unperturbed (nominal) ones.

    A bad value raises ``ValueError`` naming the argument and its admissible range.

    ## Version History

    * v0: initial version; per-parameter ``parameter_spread``, ``observe_parameters``,
      ``force_noise``, ``impulse`` and ``model_mismatch`` added later without changing the defaults.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, case: str | None = None, *, render_mode: str | None = None, **task_arguments: Any) -> None:
        """Build the task: ``case`` and ``task_arguments`` are the fields of :class:`RestToRestConfig` (class docstring)."""
        self.config = RestToRestConfig(case=case, **task_arguments)
        """The arguments as given (the task holds them checked and resolved)."""
        self.task: RestToRestTask = build_rest_to_rest_task(self.config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        bound = self.task.observation_bound().astype(np.float32)
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._renderer: Any = None
        self._disturbed = self.task.disturbances.active
        self._noise = self.task.disturbances.force_noise
        self._set_episode(self.task.target, self.task.joint, np.zeros(4), EpisodeDisturbance(self.task.joint, -1, 0.0))

    def _set_episode(self, target: float, joint: Any, state: npt.NDArray[np.float64], disturbance: EpisodeDisturbance) -> None:
        self.episode_target = target
        self.episode_joint = joint
        plant = disturbance.plant_joint
        self.plant_joint = plant
        self._zoh = plant.zoh(self.task.dt)
        self._to_physical_transposed = joint.decoupled_to_physical.T  # eq. (2) inverted, from the model
        self._ended = False
        self._box = self.task.goal_box(target)
        self._extras = self.task.episode_extras(target, joint)
        # The plant's own centre of mass differs from the episode joint's when their masses differ:
        # r_episode = r_plant + shift * phi (eq. (2): r = q + (b/M) phi), and the same for the speeds.
        self._mismatched = plant is not joint
        self._shift = joint.b / joint.total_mass - plant.b / plant.total_mass if self._mismatched else 0.0
        self._impulse_step = disturbance.impulse_step
        # A kick dv of the motor speed theta' changes r' by (b/M) dv and phi' by dv (eq. (2)).
        self._kick = (plant.b / plant.total_mass * disturbance.impulse_velocity, disturbance.impulse_velocity)
        self.impulse_time = disturbance.impulse_step * self.task.dt if disturbance.impulse_step >= 0 else None
        # The state is kept as four Python floats: a step is then a few dozen float operations.
        # It is the plant's (in the plant's coordinates); the env reports it in the episode joint's.
        r, self._phi, v, self._w = (float(value) for value in state)
        self._r, self._v = (r - self._shift * self._phi, v - self._shift * self._w) if self._mismatched else (r, v)
        self._steps = 0
        self._noise_drawn: list[float] = []
        self._errors = self.task.errors(*self._reported(), target)

    def _reported(self) -> tuple[float, float, float, float]:
        """The state ``(r, phi, r', phi')`` in the coordinates of the episode's (nominal) joint."""
        if self._mismatched:
            return self._r + self._shift * self._phi, self._phi, self._v + self._shift * self._w, self._w
        return self._r, self._phi, self._v, self._w

    @property
    def goal_tolerance(self) -> npt.NDArray[np.float64]:
        """The goal box's half-widths in the units of the observation's first four entries (the scaled errors)."""
        return np.asarray(self.task.tolerance, dtype=np.float64)

    def set_tolerance(self, tolerance: float | Sequence[float]) -> None:
        """Change the goal box's tolerance at once (a curriculum tightens it during training)."""
        self.task = self.task.with_tolerance(tolerance)
        self._box = self.task.goal_box(self.episode_target)

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start an episode at rest (or as ``options`` say); see the class docstring."""
        super().reset(seed=seed)
        options = rest_to_rest_options(options)
        target, joint, state = self.task.episode_options(options, self.np_random)
        disturbance = (
            self.task.sample_disturbance(joint, self.np_random) if self._disturbed else EpisodeDisturbance(joint, -1, 0.0)
        )
        drawn = self.task.sample_start(options, self.np_random)  # last: the other draws are a task's without it
        if drawn is not None:
            state = drawn
        self._set_episode(target, joint, state, disturbance)
        info = self._info(bool(self.task.in_goal(*self._reported(), target)))
        info["parameters"] = joint.parameters()
        if self._disturbed:
            info["disturbance"] = {"force_noise": 0.0, "impulse": False}
        if self.render_mode == "human":
            self.render()
        return self.task.observe(self._errors, self._extras), info

    def step(self, action: npt.NDArray[np.float32]) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold the force ``u_max * action`` for ``dt`` seconds."""
        u = scalar_action(action)
        if self._ended:
            raise RuntimeError("the episode has ended (goal reached or time limit); call reset() before step()")
        task = self.task
        target = self.episode_target
        if self._disturbed:
            u, disturbance = self._disturb(u)
        self._r, self._phi, self._v, self._w = zoh_step(self._r, self._phi, self._v, self._w, u, self._zoh)
        self._steps += 1
        if self._mismatched:
            r, phi, v, w = self._reported()
        else:
            r, phi, v, w = self._r, self._phi, self._v, self._w
        terminated = bool(task.in_goal(r, phi, v, w, target))
        truncated = not terminated and self._steps >= task.max_steps
        errors = task.errors(r, phi, v, w, target)
        reward = -task.dt
        if task.shaping != "none":
            after = 0.0 if terminated else task.shaping_potential(errors)
            reward += task.shaping_gamma * after - task.shaping_potential(self._errors)
        self._errors = errors
        self._ended = terminated or truncated
        if self.render_mode == "human":
            self.render()
        info = self._info(terminated)
        if self._disturbed:
            info["disturbance"] = disturbance
        return task.observe(errors, self._extras), reward, terminated, truncated, info

    def _disturb(self, u: float) -> tuple[float, dict[str, Any]]:
        """Add this step's force noise to ``u`` and give the impulse if its step has come (before the ZOH step)."""
        noise = 0.0
        if self._noise > 0.0:
            noise = self._noise * float(self.np_random.standard_normal())
            u = u + noise
            self._noise_drawn.append(noise * self.episode_joint.u_max)
        fired = self._steps == self._impulse_step
        if fired:
            self._v = self._v + self._kick[0]
            self._w = self._w + self._kick[1]
        return u, {"force_noise": noise * self.episode_joint.u_max, "impulse": fired}

    def _info(self, success: bool) -> dict[str, Any]:
        state = np.array(self._reported())
        return {
            "time": self._steps * self.task.dt,
            "state": state,
            "physical_state": state @ self._to_physical_transposed,
            "is_success": success,
            "target": self.episode_target,
        }

    @property
    def state(self) -> npt.NDArray[np.float64]:
        """The decoupled state ``(r, phi, r', phi')`` (in the coordinates of :attr:`episode_joint`)."""
        return np.array(self._reported())

    @property
    def force_noise_drawn(self) -> tuple[float, ...]:
        """The force noise of every step of the current episode so far, in N (empty without ``force_noise``)."""
        return tuple(self._noise_drawn)

    @property
    def elapsed_time(self) -> float:
        """Time since the start of the episode, in s."""
        return self._steps * self.task.dt

    def goal_box(self) -> Any:
        """The goal set of the current episode (:class:`envs.rest_to_rest_task.GoalBox`)."""
        return self._box

    def render(self) -> npt.NDArray[np.uint8] | None:
        """Draw the two masses, the spring and the damper (pygame, imported on first use)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human' to gym.make")
            return None
        if self._renderer is None:
            self._renderer = RestToRestRenderer(self.render_mode, self.metadata["render_fps"], self.task)
        joint = self.episode_joint
        return self._renderer.render(joint.to_physical(self.state), self.episode_target, self.elapsed_time, joint=joint)

    def close(self) -> None:
        """Close the rendering window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# The keywords and defaults of the constructor are the fields of RestToRestConfig, shown as such to introspection.
ViscoElasticRestToRestEnv.__signature__ = constructor_signature(  # type: ignore[attr-defined]
    RestToRestConfig, "case", inspect.Parameter("render_mode", inspect.Parameter.KEYWORD_ONLY, default=None)
)
