"""Energy pumping in a variable-stiffness actuator (seed 001, Sect. 4.4) as a Gymnasium environment."""

from __future__ import annotations

import inspect
from dataclasses import replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from envs.actions import scalar_action
from envs.models.vsa import VariableStiffnessJoint
from envs.reset_options import vsa_initial_state, vsa_start_step
from envs.task_config import constructor_signature
from envs.vsa_config import VSAConfig
from envs.vsa_limits import check_start
from envs.vsa_rendering import VSARenderer
from envs.vsa_task import VSATask, build_vsa_task


class VSAEnergyPumpingEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    r"""Pump energy into a link through a spring whose stiffness is switched, to a fixed final time.

    ## Description

    The task of seed 001 (Özparpucu, Haddadin, Albu-Schäffer, *Optimal Control of Variable
    Stiffness Actuators with Nonlinear Springs*, Sect. 4.4): a link of inertia ``M`` hangs on a
    fixed motor through a variable-stiffness spring. Starting from zero deflection with a link
    velocity of 1 rad/s, choose the stiffness at every instant so that the deflection -- the
    energy stored in the spring -- is as large as possible at the final time ``T``. The optimum is
    bang-bang in the stiffness; :mod:`optimal` computes it.

    ## Dynamics

    With the deflection :math:`\phi = \theta - q = -q` (motor fixed at :math:`\theta = 0`) and the
    blended torque of eq. (1),

    .. math::

        M\ddot\phi = -\tau_J(\phi, u), \qquad
        \tau_J = \tfrac{1+u}{2}\tau_2(\phi) + \tfrac{1-u}{2}\tau_1(\phi).

    ``u`` is held over each step of ``dt`` and the motion is advanced exactly for the linear and
    cubic presets (harmonic oscillator; Jacobi elliptic functions), and with DOP853 at
    ``integrator_rtol`` for other profiles (:class:`envs.models.vsa.VariableStiffnessJoint`).

    ## Action Space

    ``Box(-1, 1, (1,), float32)``:

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | stiffness command ``u`` of eq. (1): -1 soft profile, +1 stiff, between a blend | -1 | 1 | 1 |

    Out-of-range actions are clipped; NaN, infinite, complex or wrongly shaped actions raise ``ValueError``.

    ## Observation Space

    ``Box([-100, -100, 0], [100, 100, 1], (3,), float32)``, and for a randomised family up to two more
    entries (``observe_parameters=True``, the default):

    | Num | Observation | Scale |
    |-----|-------------|-------|
    | 0 | deflection :math:`\phi` | soft-spring amplitude at the initial energy (rad) |
    | 1 | deflection rate :math:`\dot\phi` | peak rate at the initial energy, :math:`\sqrt{2E_0/M}` (rad/s) |
    | 2 | time remaining :math:`(T - t)/T` of the episode's own ``T`` | 1 |
    | 3 | with ``final_time_range``: the episode's :math:`T/T_{max}`, in (0, 1] | longest admissible ``T`` (s) |
    | 4 | with ``inertia_spread``: the episode's :math:`M/M_{nom}`, in [1 - s, 1 + s] (bound [0, 2]) | nominal ``inertia`` |

    The scales are those of the nominal task (``task``: nominal inertia and initial state), the same
    for every episode, so entries 0 and 1 are the physical state in fixed units. For the presets the
    deflection scale is 0.707 rad (linear) or 0.841 rad (cubic) and the rate scale 1 rad/s. Entries
    0 and 1 are clipped to +-100 (the optimum at ``T = 4 s`` stays below 20), or +-1000 for a
    randomised family (its most energetic cubic episode -- ``M = 0.8``, :math:`\dot\phi(0) = 1.5`,
    ``T = 4 s`` -- reaches 13 and 190 scales at the optimum, 360 for the throwing objective). With
    entries 2-4 (:math:`T - t` is entry 2 times entry 3 times :math:`T_{max}`) the task stays fully
    observed; ``observe_parameters=False`` drops entries 3 and 4, which makes a randomised family
    partially observed (an observation no longer tells the time to go or the inertia). Only the
    randomised quantities are appended, in this order (the inertia is entry 3 without ``final_time_range``).

    ## Rewards

    ``reward="dense"`` (default): the change of the normalised objective
    :math:`f = |\phi|/\phi_s` each step, so the undiscounted return is :math:`f(T) - f(0)`, the
    terminal objective up to a constant (potential-based shaping of a terminal reward, which keeps
    the optimal policy). ``reward_gamma`` (default 1) makes it :math:`\gamma f(s') - f(s)`: with the
    agent's discount the discounted return is :math:`\gamma^N f(T) - f(0)`, still maximised by the
    optimal policy. ``reward="terminal"``: :math:`f(T)` at the last step, 0 before. With
    ``objective="link_velocity"`` (the throwing task of seed 001's introduction),
    :math:`f = |\dot\phi|/\dot\phi_s = |\dot q|/\dot\phi_s`. ``reward_measure="energy"`` puts the
    energy that goes with :math:`f` in its place -- :math:`V_2(\phi)/E_0`, the energy the stiff profile
    stores at :math:`\phi`, over the initial energy (or :math:`M\dot\phi^2/(2E_0)`) -- which increases
    strictly with :math:`f`, so it ranks policies alike and weighs the late pumps more.
    ``reward_measure="total_energy"`` is potential-based shaping on the total energy instead: before
    the final time the potential is the objective that the state's energy
    :math:`E_i = M\dot\phi^2/2 + V_i(\phi)` gives at its turning point (at zero deflection for the
    link velocity), averaged over the two profiles, and at the final time it is :math:`f(T)`; the
    return is still :math:`\gamma^N f(T)` minus a constant, but a pump pays in its own step.

    ## Starting State

    :math:`\phi(0) = 0`, :math:`\dot\phi(0) = 1` rad/s (``initial_deflection``, ``initial_rate``,
    or ``reset(options={"initial_state": (phi, phi_dot)})``; any option other than ``initial_state``,
    ``start_step`` and ``start`` raises ``ValueError``). A start at rest at zero deflection is rejected: no
    stiffness can move it.

    The fixed presets (``VSAEnergyPumping{Linear,Cubic}T{2,4}-v0``, ``VSAThrowing...``) draw their start
    at each reset from a small region around this one (``initial_angle_range`` and
    ``initial_rate_range``, see the registration in :mod:`envs` and docs/environments.md), as
    Gymnasium's classic-control envs do, so that different seeds give different episodes;
    ``reset(options={"start": "nominal"})`` gives the paper's exact start (the task's
    ``initial_deflection``, ``initial_rate``) instead, every other draw unchanged.

    ``reset(options={"initial_state": x, "start_step": s})`` starts the episode part-way, at
    :math:`t = s\,dt` in the state ``x`` (e.g. on the optimal trajectory, for a start-state
    curriculum): the episode still ends at its final time ``T``, after ``T/dt - s`` steps, and its
    clock, observation (time remaining :math:`1 - s\,dt/T` at the reset), rewards and torque noise
    are those of the whole episode from step ``s`` on, so that the same actions from the same state
    give the same trajectory as the tail of an episode started at ``t = 0``. ``s`` is a whole number
    with ``0 <= s < T/dt`` (for a randomised family, below the shortest episode's number of steps),
    else ``ValueError``; without ``initial_state`` the episode's own start state is used at step
    ``s``. ``info["time"]`` is the episode's clock :math:`t` (``s dt`` at the reset), while
    :attr:`episode_task` and :attr:`elapsed_time` describe the rest of the episode as an episode of
    its own (final time ``T - s dt`` from ``x``), from which its optimum is computed.

    ## Randomised families (off by default)

    Each ``reset`` draws the episode from ``self.np_random``
    (:meth:`envs.vsa_task.VSATask.sample_episode`, in this order): ``final_time_range=(low, high)``
    (s): the final time :math:`T = N\,dt`, ``N`` uniform over the whole numbers of steps with
    ``low <= N dt <= high``; ``inertia_spread=s`` (in [0, 1)): the inertia uniform in
    :math:`[1 - s, 1 + s]` times ``inertia``; ``initial_rate_range=(low, high)`` (rad/s):
    :math:`\dot\phi(0)` uniform in it (:math:`\phi(0)` stays ``initial_deflection``; the range may
    not contain 0 when that is 0); ``initial_angle_range=(low, high)`` (rad): :math:`\phi(0)` uniform in
    it, drawn after everything else (after the disturbances' draws too). An ``initial_state`` or
    ``start="nominal"`` reset option replaces the drawn start after the draws.
    ``VSAEnergyPumpingLinearRandom-v0`` and ``VSAEnergyPumpingCubicRandom-v0`` are the families of
    issue 11: ``T`` in [1, 4] s, ``M`` +-20 % around 1 kg m^2, :math:`\dot\phi(0)` in [0.5, 1.5] rad/s.

    ``episode_task`` (set at every reset) is the current episode's own task -- its joint, final
    time, ``dt``, initial state and objective, nothing randomised -- from which the episode's
    optimum is computed; it is ``task`` itself when nothing is randomised and no reset option is
    given. The reward and the observation scales are always the nominal ``task``'s.

    ## Disturbances (off by default)

    * ``torque_noise=sigma`` (N m, >= 0): a torque :math:`\tau_d` on the link,
      :math:`M\ddot q = \tau_J + \tau_d` (so :math:`M\ddot\phi = -\tau_J - \tau_d`), Gaussian with
      standard deviation ``sigma``, independent from step to step and held over each step. The
      episode's torques are drawn from ``np_random`` at the reset, one per step (after the family's
      draws). Under a constant torque the linear springs' step stays exact (the harmonic motion about
      the shifted equilibrium :math:`-\tau_d/k_u`); for the cubic springs the elliptic closed form no
      longer holds, and the disturbed step is **integrated** with DOP853 at ``integrator_rtol``
      (:meth:`envs.models.vsa.VariableStiffnessJoint.propagate_disturbed`). For scale: the preset
      springs' torque at the deflection scale is 1.4-5.7 N m (linear) and 2.4-9.5 N m (cubic).
    * ``model_mismatch=s`` (in [0, s_max), s_max = (r - 1)/(r + 1) for a stiff/soft ratio r of the
      constants, 0.6 for the presets; presets only): per episode, the plant's inertia, soft and stiff
      constants are each multiplied by a factor uniform in [1 - s, 1 + s] (three draws from
      ``np_random`` after the family's, before the noise). The physics steps the plant
      (``plant_joint``); the observation, the reward, ``episode_task`` and the info report the
      nominal joint.

    ## Episode End

    1. Termination: the episode's final time ``T`` is reached, after ``T / dt`` steps. Time is part of the
       state (observation entry 2), so this is termination, not truncation. Any ``T`` is
       accepted; note that a hardening spring can be pumped without bound in finite time (for
       the cubic preset the optimum diverges beyond T = 5.55 s, see ``docs/vsa_solver.md``), where
       the deflection observation saturates at its clipping bound.
    2. Truncation: none.

    After the final time the episode is over: ``step()`` raises ``RuntimeError`` until ``reset()``
    is called (as in :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`). The vector environment
    restarts finished copies itself (autoreset).

    ## Info

    ``time`` (s, the episode's clock :math:`t`), ``state`` (``phi, phi_dot``), ``deflection``, ``deflection_rate``,
    ``link_velocity`` (:math:`\dot q = -\dot\phi`), ``potential_energy_soft`` and
    ``potential_energy_stiff`` (J, the energy the nominal spring stores at the current deflection
    under each profile), ``objective`` (the normalised objective now). With a disturbance on,
    ``disturbance``: ``{"torque": tau_d}``, the noise torque in N m held over the step just taken
    (0.0 at the reset and without ``torque_noise``).

    ## Arguments

    ```python
    import gymnasium as gym
    import envs

    gym.register_envs(envs)
    env = gym.make("VSAEnergyPumping-v0", spring="cubic", final_time=4.0)
    env = gym.make("VSAEnergyPumping-v0", soft=lambda p: np.sinh(p), stiff=lambda p: 4 * np.sinh(p))
    ```

    ``spring`` (``"linear"``: k = 2, 8 Nm/rad; ``"cubic"``: c = 4, 16 Nm/rad^3), ``k_soft``,
    ``k_stiff`` (the preset's constants), ``soft``/``stiff`` (any profiles), ``inertia``
    (kg m^2, default 1), ``final_time`` (s, default 2, a whole number of steps), ``dt`` (s,
    default 0.01), ``initial_deflection``, ``initial_rate``, ``objective``
    (``"deflection"`` or ``"link_velocity"``), ``reward`` (``"dense"`` or ``"terminal"``), ``reward_gamma``,
    ``reward_measure`` (``"objective"``, ``"energy"`` or ``"total_energy"``), ``integrator_rtol`` (general profiles and
    disturbed cubic steps), ``final_time_range``, ``inertia_spread``, ``initial_rate_range``, ``initial_angle_range``,
    ``observe_parameters``, ``torque_noise``, ``model_mismatch`` (above), ``render_mode``. Every bad
    value raises ``ValueError`` naming the keyword and its admissible range.

    ```python
    env = gym.make("VSAEnergyPumpingCubicRandom-v0", observe_parameters=False, torque_noise=0.1)
    ```

    ## Version History

    * v0: initial version; the randomised families, the disturbances and the ``start_step`` reset
      option added later, off by default (every trajectory without them unchanged).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, spring: str = "linear", *, render_mode: str | None = None, **task_arguments: Any) -> None:
        """Build the task: ``spring`` and ``task_arguments`` are the fields of :class:`VSAConfig` (class docstring)."""
        self.config = VSAConfig(spring=spring, **task_arguments)
        """The arguments as given (the task holds them checked and resolved)."""
        self.task: VSATask = build_vsa_task(self.config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.joint = self.task.joint
        self.observation_space = spaces.Box(
            self.task.observation_low.astype(np.float32), self.task.observation_high.astype(np.float32), dtype=np.float32
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._renderer: Any = None
        self._last_u = 0.0
        self._last_torque = 0.0
        self._start_episode(self.task, self.task.joint, np.zeros(0))

    def _start_episode(
        self, episode: VSATask, plant: VariableStiffnessJoint, noise: npt.NDArray[np.float64], start_step: int = 0
    ) -> None:
        # The clock, the observation and the noise are those of the whole episode; episode_task is what is left of it.
        self._episode_steps = episode.steps
        self._extras = self.task.episode_extras(episode)
        self._start_step = start_step
        if start_step:
            episode = replace(episode, final_time=(episode.steps - start_step) * episode.dt)
        self.episode_task: VSATask = episode
        """The current episode's own task: its joint (nominal under ``model_mismatch``), final time, ``dt``,
        start and objective; ``task`` itself when nothing is randomised. After a reset at ``start_step``
        ``s``, the rest of the episode as an episode of its own: from the state at the reset over the
        final time ``T - s dt`` (the dynamics do not depend on time, so its optimum is the episode's from there)."""
        self.plant_joint: VariableStiffnessJoint = plant
        """The joint the physics steps this episode (``episode_task.joint`` unless ``model_mismatch``)."""
        self._exact = plant.exact_kind is not None
        self._noise = noise
        self._deflection, self._rate = (float(v) for v in np.asarray(episode.initial_state, dtype=np.float64))
        self._steps = start_step
        self._value = self.task.reward_value(self._deflection, self._rate)  # the reward measure of the current state

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start an episode (drawn from ``np_random`` if randomised) at its initial state, or as ``options`` say.

        ``options["initial_state"]``: ``(phi, phi_dot)`` at the start; ``options["start_step"]``: the step
        ``s`` of the episode's clock the start is at (see the class docstring, Starting State).
        """
        super().reset(seed=seed)
        state = vsa_initial_state(options, None, self.task.initial_state)
        if state is not None:
            check_start(self.task, state)
        start_step = vsa_start_step(options, self.task.step_range[0])
        self._start_episode(*self.task.sample_episode(self.np_random, state), start_step=start_step)
        self._last_u = 0.0
        self._last_torque = 0.0
        if self.render_mode == "human":
            self.render()
        return self._observe(), self._info()

    def step(self, action: npt.NDArray[np.float32]) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold the stiffness command ``u`` for ``dt`` seconds."""
        u = scalar_action(action)
        task = self.task
        if self._steps >= self._episode_steps:
            raise RuntimeError("the episode has ended (final time reached); call reset() before step()")
        before = self._value  # the reward measure of the current state, kept from the last step (or the reset)
        plant = self.plant_joint
        if self._noise.size:
            self._last_torque = torque = float(self._noise[self._steps])
            self._deflection, self._rate = plant.propagate_disturbed(self._deflection, self._rate, u, task.dt, torque)
        elif self._exact:
            self._deflection, self._rate = plant.propagate_components(self._deflection, self._rate, u, task.dt)
        else:
            self._deflection, self._rate = (float(v) for v in plant.propagate((self._deflection, self._rate), u, task.dt))
        self._steps += 1
        self._last_u = u
        terminated = self._steps >= self._episode_steps
        after = self._value = task.reward_value(self._deflection, self._rate, terminated)
        if task.reward == "dense":
            reward = task.reward_gamma * after - before
        else:
            reward = after if terminated else 0.0
        if self.render_mode == "human":
            self.render()
        return self._observe(), float(reward), terminated, False, self._info()

    def _observe(self) -> npt.NDArray[np.float32]:
        return self.task.observe(self._deflection, self._rate, self._steps, self._episode_steps, self._extras)

    def _info(self) -> dict[str, Any]:
        task = self.task
        info = {
            "time": self._steps * task.dt,
            "state": np.array([self._deflection, self._rate]),
            "deflection": self._deflection,
            "deflection_rate": self._rate,
            "link_velocity": -self._rate,
            "potential_energy_soft": float(task.joint.soft.potential(self._deflection)),
            "potential_energy_stiff": float(task.joint.stiff.potential(self._deflection)),
            "objective": float(task.objective_value(self._deflection, self._rate)),
        }
        if task.disturbed:
            info["disturbance"] = {"torque": self._last_torque}
        return info

    @property
    def state(self) -> npt.NDArray[np.float64]:
        """``(phi, phi_dot)`` (a copy)."""
        return np.array([self._deflection, self._rate])

    @property
    def torque_noise_drawn(self) -> npt.NDArray[np.float64]:
        """The noise torque of every step of the episode's whole clock in N m, drawn at the reset (a copy).

        Empty without ``torque_noise``. After a reset at ``start_step`` the steps already gone come first.
        """
        return np.array(self._noise, dtype=np.float64)

    @property
    def elapsed_time(self) -> float:
        """Time since the reset, in s (``info["time"]`` minus ``start_step * dt``: the time into :attr:`episode_task`)."""
        return (self._steps - self._start_step) * self.task.dt

    def render(self) -> npt.NDArray[np.uint8] | None:
        """Draw the link, the fixed motor and the spring (pygame, imported on first use)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human' to gym.make")
            return None
        if self._renderer is None:
            self._renderer = VSARenderer(self.render_mode, self.metadata["render_fps"], self.task)
        return self._renderer.render(self.state, self._last_u, self.elapsed_time)

    def close(self) -> None:
        """Close the rendering window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# The keywords and defaults of the constructor are the fields of VSAConfig, shown as such to introspection.
VSAEnergyPumpingEnv.__signature__ = constructor_signature(  # type: ignore[attr-defined]
    VSAConfig, "spring", inspect.Parameter("render_mode", inspect.Parameter.KEYWORD_ONLY, default=None)
)
