r"""Behaviour cloning and DAgger from the optimal feedback of the env's problem (issue 13, items 3(b), 3(c)).

**The expert.** The optimal *feedback* of the problem, re-solved from the measured state at every decision
(never the open-loop optimum: DAgger needs labels at states the optimum never visits):

- rest-to-rest (seed 000): the exact discrete-time optimum :math:`N^*(x)` of the env (the LP of
  :class:`optimal.rest_to_rest.feedback.RestToRestFeedback`, as the ``lp`` reference policy of
  :mod:`agents.problems.rest_to_rest`); where the goal box is out of reach of the search it pushes
  towards the target at full force, as that policy does;
- VSA energy pumping and throwing (seed 001): eq. (31) on the extremal through the measured
  :math:`(\phi, \dot\phi, t)`, one solve of the indirect method over the time left
  (:class:`optimal.vsa.feedback.FeedbackPolicy`, the ``optimal`` reference policy of a disturbed env;
  the undisturbed env's ``optimal`` policy replays the open loop by counting its calls, which under an
  action repeat plays the sequence ``repeat`` times too slowly -- measured on VSA linear T = 2 s under
  ``ActionRepeat(4)``: :math:`|\phi(T)|` = 0.218 rad against 0.973 -- so it is not used). While the
  state stays on the last re-solved optimum the feedback reads that optimum's tail instead of solving
  (Bellman: the same action): the expert's own episode on VSA throwing cubic T = 4 s (100 decisions)
  takes 8 solves instead of 100, and an episode under the rollouts' action noise of 0.2 takes 54
  (the noise clipped at the bound leaves the action exact about half the time).

Both read the env's *physical state* (``env.unwrapped.state``, and its clock), not the observation, so
they are blind to the observation scaling, to ``VecNormalize`` and to the reward shaping of the
training wrappers (a potential-based shaping leaves the optimal policy unchanged).

**Decisions and the action repeat.** The training wrappers of most presets hold each action for
``repeat = 4`` env steps (:class:`envs.wrappers.ActionRepeat`); the learner decides at the first env
step of each decision, and the label of a decision is the expert's action for that decision, asked at
that first step. The setting ``expert`` says which optimum answers:

- ``"decision"`` (default): the optimum of a policy with the *learner's* decision period: the LP
  feedback with each control held for ``repeat`` env steps (``RestToRestFeedback(..., hold=repeat)``:
  the LP on block sums of the env's own columns, the goal box checked at every env step as the
  wrapper does); the VSA feedback's action for a step of ``repeat * dt``, the sign that holds for most
  of it. It is optimal among policies that decide when the learner decides. Measured under
  ``ActionRepeat(4)``: rest-to-rest A arrives at 9.15 s (183 steps, against the env's own
  :math:`N^* dt` = 9.1 s: score 0.9945, the best any policy deciding every 4 steps can do,
  :func:`optimal.rest_to_rest.discrete.solve_held_rest_to_rest`), B and C at the env's own 7.80 s and 7.10 s;
  56, 48 and 45 LPs for the 46, 39 and 36 decisions (0.1 s an episode).
- ``"step"``: the optimum at the env's own ``dt``, its first-step action held for the whole
  decision. It is optimal only at the env's ``dt``: held for ``repeat`` steps it is a different,
  suboptimal policy (rest-to-rest A: 12.85 s against 9.1 s, and 3209 LPs for 65 decisions, 7 s, as
  the held action leaves the LP's predicted state and every decision searches cold). Kept to show it.

Without an action repeat both are the same expert. The VSA expert reaches 0.999 of the optimum either
way (linear, T = 2 s); it costs 13-50 ms a decision (one indirect solve), the LP 2-4 ms a decision
near the optimal trajectory and up to 50-140 ms from states far from it (a cold upward search of
:math:`N`): ``max_queries`` budgets the expert.

**Fitting.** Every algorithm's deterministic action (SB3's ``policy._predict(obs, deterministic=True)``:
PPO's Gaussian mean, unclipped; SAC/TQC/CrossQ's squashed actor output) is fitted to the expert's by
the mean squared error, with a fresh Adam optimiser (the RL optimiser's state is left as it was). Not
the log-likelihood of PPO's Gaussian: the labels are mostly the bounds +-1 and a deterministic
expert has no spread, so the likelihood would drive PPO's learned standard deviation towards 0 and
end the exploration RL needs; what is scored is the deterministic action. (CrossQ's actor
normalises with batch renormalisation: the fit runs in training mode and moves its running statistics,
which the deterministic action uses, so it needs a few hundred steps -- epochs times batches -- for
them to settle; batches have at least ``batch_size >= 2`` states.) PPO's ``log_std`` is left
as the model has it unless the setting ``log_std`` sets it. For PPO the value function is also
fitted (setting ``value``) to the discounted return-to-go of the rollouts, in the training env's own
rewards (shaping included) with the model's ``gamma``, so that the first policy update after cloning
does not follow the advantages of a random critic.

**Measured** (2026-12-15, the zoo files' hyperparameters, the defaults, seed 0, one torch thread on
the machine shared with a benchmark; the score of the trainer's validation episodes right after
pretraining, before any RL): VSA linear T = 2 s, PPO 0.999 after BC (8 s, 5 s of it the expert) and
after DAgger (31 s; the clone follows the expert's trajectory, so its rollouts add no new state),
SAC 0.998 after BC (6 s); rest-to-rest A with the held expert, PPO 0.768 after BC (arriving at
11.85 s; 45 s) and 0.989 after DAgger (9.2 s; 49 s, 17 s of it the expert). With the earlier expert
(the LP at 4 dt, arriving on the 0.2 s grid at 9.2 s) the same runs gave 0.634 and 0.973. A
bang-bang policy whose switching decisions are slightly off arrives late, and BC's states do not
teach it to recover; DAgger's do.

**Budgets.** ``max_queries`` caps the expert's decisions; under the run's wall-clock budget
(:class:`agents.guided.GuidedContext`), the rollouts stop and the fit ends its epoch once the run's
clock reaches ``budget_share`` of the budget (default a quarter; the measurements above took 10-54 s),
so that pretraining never eats the RL phase. Behaviour cloning keeps ``fit_share`` of that time
(default 0.3) for the fit: its rollouts stop at ``(1 - fit_share) * budget_share`` of the budget.
Without the reserve an expensive expert starves the fit: the VSA expert at T = 4 s costs 0.3-1.1 s a
decision on a slow machine, and the protocol's BC units of 2026-12-21 spent the whole 75 s in the
rollouts and fitted the clone for one epoch on 18 of 24 units (the cubic and the 4 s presets; a fit loss
of 0.66-0.99 of the unfitted one, against 0.004-0.02 after the 200 epochs of linear T = 2 s). DAgger
refits after every iteration and keeps the clone that validates best, so it has no reserve.
``guided.json`` says what was spent: ``expert_queries``,
``expert_solves`` (LPs or indirect solves), ``expert_seconds``, ``dataset_size``, ``fit_loss`` (per
iteration for DAgger), ``epochs``, ``fit_stopped`` (``tolerance``, ``epochs`` or ``out_of_time``),
``out_of_time`` and ``seconds``.

**Observation normalisation.** When the model has a ``VecNormalize``, its running mean and variance
are updated with the collected raw observations (each observation once, as if the training env had
seen them), and the dataset is normalised with the updated statistics before every fit; the RL phase
starts from the statistics the clone was fitted under. (The RL phase then moves them on, as it always
does.)
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from stable_baselines3.common.running_mean_std import RunningMeanStd

from agents.guided import GuidedMethod
from agents.rollout import decision_period

FloatArray = npt.NDArray[np.float64]


# ---------------------------------------------------------------------- the experts
class Expert:
    """The optimal feedback of one problem, bound to an env, queried once per decision."""

    def __init__(self, env: gym.Env, timing: str) -> None:
        """Bind to ``env`` (wrapped: its action repeat is read); ``timing`` is the setting ``expert``."""
        if timing not in ("decision", "step"):
            raise ValueError(f"expert timing must be 'decision' or 'step', got {timing!r}")
        self.env = env
        self.period = decision_period(env) if timing == "decision" else 1
        self.queries = 0
        """Decisions labelled."""
        self.solves = 0
        """Optimisation problems solved (LPs, or indirect solves)."""
        self.failures = 0
        """Decisions the expert could not label (no label is recorded for them)."""
        self.seconds = 0.0
        """Wall time spent in the expert."""

    def start(self) -> None:
        """A new episode has just been reset."""

    def _action(self) -> float | None:
        raise NotImplementedError

    def label(self) -> float | None:
        """The expert's action for the decision starting at the env's current state (``None``: no label)."""
        started = time.perf_counter()
        try:
            action = self._action()
        finally:
            self.seconds += time.perf_counter() - started
        self.queries += 1
        if action is None:
            self.failures += 1
        return action


class RestToRestExpert(Expert):
    """The LP feedback of :mod:`optimal.rest_to_rest.feedback` with each action held for the expert's period."""

    def start(self) -> None:
        """Bind the LP to the episode's joint and target; controls held for ``period`` env steps."""
        from agents.problems import problem_of
        from agents.problems.rest_to_rest import episode_feedback

        self.feedback = episode_feedback(problem_of(self.env).episode(self.env), hold=self.period)

    def _action(self) -> float | None:
        state = self.env.unwrapped.state
        decision = self.feedback.decide(state)
        self.solves += decision.nit
        if decision.success:
            return float(decision.action)
        return math.copysign(1.0, self.feedback.target - float(state[0]))  # as the lp reference policy does


class VSAExpert(Expert):
    """Eq. (31) of seed 001 with the optimum re-solved from the measured state (:mod:`optimal.vsa.feedback`)."""

    def start(self) -> None:
        """Bind the feedback to the episode's joint, horizon and objective."""
        from agents.problems import problem_of
        from optimal.vsa.feedback import FeedbackPolicy

        episode = problem_of(self.env).episode(self.env)
        self.feedback = FeedbackPolicy(episode.joint, episode.final_time, episode.objective)
        self.dt = episode.dt * self.period

    def _action(self) -> float | None:
        base = self.env.unwrapped
        solves = self.feedback.solves
        try:
            # on the last re-solved optimum the feedback reads its tail (Bellman) instead of solving again
            return float(self.feedback(base.state, base.elapsed_time, self.dt)[0])
        except RuntimeError:  # the indirect method failed from this state
            return None
        finally:
            self.solves += self.feedback.solves - solves


def make_expert(env: gym.Env, timing: str = "decision") -> Expert:
    """The expert of ``env``'s problem (its :attr:`Problem.expert`; a ``ValueError`` for a problem without one)."""
    import importlib

    from agents.problems import PROBLEMS, problem_of

    problem = problem_of(env)
    if problem.expert is None:
        having = ", ".join(name for name, other in PROBLEMS.items() if other.expert is not None)
        raise ValueError(f"no optimal feedback expert for the {problem.name} problem; experts exist for {having}")
    module, name = problem.expert.split(":")
    return getattr(importlib.import_module(module), name)(env, timing)


# ---------------------------------------------------------------------- the dataset
@dataclass
class Dataset:
    """Decisions labelled by the expert: raw observations, expert actions and what RL needs of them."""

    observations: list[FloatArray] = field(default_factory=list)
    """The env's observations (not normalised)."""
    labels: list[float] = field(default_factory=list)
    """The expert's action at each observation."""
    returns: list[float] = field(default_factory=list)
    """The discounted return-to-go of the rollout from each observation (the value fit's target)."""
    transitions: list[tuple[Any, ...]] = field(default_factory=list)
    """``(obs, next_obs, executed action, reward, terminated, truncated)`` of the expert's own decisions."""

    def __len__(self) -> int:
        return len(self.labels)


def collect(
    env: gym.Env,
    expert: Expert,
    act: Callable[[FloatArray, float | None], float],
    episodes: int,
    seed: int,
    gamma: float,
    max_queries: int,
    dataset: Dataset,
    out_of_time: Callable[[], bool] = lambda: False,
) -> dict[str, Any]:
    """Roll out ``episodes`` episodes, the executed action ``act(observation, label)``; label every decision.

    Decisions the expert cannot label are executed but not recorded. Stops early when the expert has
    answered ``max_queries`` queries in this call, or when ``out_of_time()`` (checked at every decision).
    The return-to-go of a decision sums the rewards of
    the rest of its episode as it was run (no bootstrap at a time-limit truncation, nor where the budget
    cut the episode short). Returns what the rollouts were (episodes run, decisions,
    how many were labelled, the expert's time).
    """
    queries_before, seconds_before = expert.queries, expert.seconds
    run, decisions, arrived, late = 0, 0, 0, False
    for episode in range(episodes):
        if expert.queries - queries_before >= max_queries or late:
            break
        observation, _ = env.reset(seed=seed + episode)
        expert.start()
        rewards: list[float] = []
        labelled: list[int] = []  # the step index of each recorded decision
        while True:
            if expert.queries - queries_before >= max_queries:
                break
            if out_of_time():
                late = True
                break
            label = expert.label()
            action = float(np.clip(act(observation, label), -1.0, 1.0))
            executed = np.array([action], dtype=np.float32)
            next_observation, reward, terminated, truncated, _ = env.step(executed)
            if label is not None:
                dataset.observations.append(np.asarray(observation, dtype=np.float64).copy())
                dataset.labels.append(label)
                labelled.append(len(rewards))
                if action == label:
                    dataset.transitions.append(
                        (np.asarray(observation).copy(), np.asarray(next_observation).copy(), action, float(reward),
                         bool(terminated), bool(truncated))
                    )  # fmt: skip
            rewards.append(float(reward))
            decisions += 1
            observation = next_observation
            if terminated or truncated:
                arrived += bool(terminated)
                break
        run += 1
        to_go, returns = 0.0, np.zeros(len(rewards))
        for step in range(len(rewards) - 1, -1, -1):
            to_go = rewards[step] + gamma * to_go
            returns[step] = to_go
        dataset.returns.extend(float(returns[step]) for step in labelled)
    return {
        "episodes": run,
        "decisions": decisions,
        "terminated": arrived,
        "expert_queries": expert.queries - queries_before,
        "expert_seconds": expert.seconds - seconds_before,
        "out_of_time": late,
    }


# ---------------------------------------------------------------------- fitting
def _observation_tensor(model: Any, observations: FloatArray) -> Any:
    import torch

    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        observations = normalizer.normalize_obs(observations)
    return torch.as_tensor(np.asarray(observations, dtype=np.float32), device=model.policy.device)


def deterministic_actions(model: Any, observations: npt.ArrayLike) -> FloatArray:
    """The model's deterministic actions at raw ``observations`` (normalised as the model normalises), clipped to [-1, 1]."""
    import torch

    obs = np.asarray(observations, dtype=np.float64).reshape(-1, *model.observation_space.shape)
    model.policy.set_training_mode(False)
    with torch.no_grad():
        actions = model.policy._predict(_observation_tensor(model, obs), deterministic=True)
    return np.clip(actions.cpu().numpy().reshape(len(obs), -1)[:, 0].astype(np.float64), -1.0, 1.0)


class FrozenRunningMeanStd(RunningMeanStd):
    """Observation statistics that RL no longer moves: SB3's ``RunningMeanStd`` with ``update`` a no-op.

    A module-level subclass (``VecNormalize`` checks the type), so that the ``VecNormalize`` holding
    it pickles, saves with the run and loads for evaluation and resume, where it stays frozen.
    """

    def __init__(self, statistics: RunningMeanStd) -> None:
        """Take over the mean, variance and count of ``statistics``."""
        super().__init__(shape=np.shape(statistics.mean))
        self.mean = np.array(statistics.mean, dtype=np.float64)
        self.var = np.array(statistics.var, dtype=np.float64)
        self.count = float(statistics.count)

    def update(self, arr: np.ndarray) -> None:
        """Nothing: the statistics stay those the clone was fitted under."""

    def combine(self, other: RunningMeanStd) -> None:
        """Nothing, as :meth:`update`."""

    def copy(self) -> FrozenRunningMeanStd:
        """A frozen copy."""
        return FrozenRunningMeanStd(self)


def freeze_observation_statistics(model: Any) -> bool:
    """Stop the model's ``VecNormalize`` observation statistics from moving (rewards keep normalising); whether frozen.

    The clone was fitted to inputs normalised by the statistics of the expert's states. RL's first
    rollouts (16 envs of its own states) would outweigh them at once and shift every input the
    clone sees: on rest-to-rest case A the cloned policy (0.963) scored 0 under the statistics of
    the end of its fine-tuning run, 2026-12-15.
    """
    normalizer = model.get_vec_normalize_env()
    if normalizer is None or not normalizer.norm_obs or not isinstance(normalizer.obs_rms, RunningMeanStd):
        return False
    normalizer.obs_rms = FrozenRunningMeanStd(normalizer.obs_rms)
    return True


def update_normalizer(model: Any, observations: npt.ArrayLike) -> bool:
    """Move the model's ``VecNormalize`` observation statistics on by ``observations`` (raw); whether it has one."""
    normalizer = model.get_vec_normalize_env()
    if normalizer is None or not normalizer.norm_obs or len(observations) == 0:
        return False
    normalizer.obs_rms.update(np.asarray(observations, dtype=np.float64))
    return True


def _statistics(model: Any) -> Any:
    """A copy of the model's ``VecNormalize`` observation statistics (``None`` without them)."""
    normalizer = model.get_vec_normalize_env()
    return None if normalizer is None or not normalizer.norm_obs else normalizer.obs_rms.copy()


def _restore_statistics(model: Any, statistics: Any) -> None:
    """Put back statistics taken by :func:`_statistics`: a policy is only right under those it was fitted under."""
    normalizer = model.get_vec_normalize_env()
    if statistics is not None and normalizer is not None:
        normalizer.obs_rms = statistics


TOLERANCE_EVERY = 10
"""Epochs between two looks at the whole dataset's loss when the fit runs to a ``fit_tolerance``."""


def fit(
    model: Any,
    dataset: Dataset,
    settings: dict[str, Any],
    rng: np.random.Generator,
    out_of_time: Callable[[], bool] = lambda: False,
    after_epoch: Callable[[int], None] | None = None,
) -> dict[str, float]:
    """Fit the deterministic action (and PPO's value) to the dataset by mean squared error.

    Runs ``settings["epochs"]`` epochs, or fewer (at least one) once ``out_of_time()`` or, with a
    ``settings["fit_tolerance"]``, once the action loss on the whole dataset is at most that tolerance (looked at
    every ``TOLERANCE_EVERY`` epochs); ``after_epoch(epochs)`` is called after each (e.g. to validate the policy).
    Returns the losses before and after, the epochs run and why the fit stopped (``fit_stopped``: ``"tolerance"``,
    ``"epochs"`` or ``"out_of_time"``).
    """
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    policy = model.policy
    obs = _observation_tensor(model, np.asarray(dataset.observations))
    target = torch.as_tensor(np.asarray(dataset.labels, dtype=np.float32), device=policy.device).reshape(-1, 1)
    if getattr(policy, "squash_output", False):
        target = torch.as_tensor(policy.scale_action(target.cpu().numpy()), device=policy.device)
    upper, lower = target >= 1.0, target <= -1.0
    normalizer = model.get_vec_normalize_env()
    rewards_scaled = normalizer is not None and normalizer.norm_reward  # the returns would need its scale
    fit_value = isinstance(policy, ActorCriticPolicy) and bool(settings["value"]) and not rewards_scaled
    returns = torch.as_tensor(np.asarray(dataset.returns, dtype=np.float32), device=policy.device).reshape(-1, 1)
    optimizer = torch.optim.Adam(policy.parameters(), lr=float(settings["learning_rate"]))

    def losses(index: Any) -> tuple[Any, Any]:
        residual = policy._predict(obs[index], deterministic=True) - target[index]
        # the env clips the action to [-1, 1]: going past a bound label in its own direction costs nothing
        residual = torch.where(upper[index], torch.clamp(residual, max=0.0), residual)
        residual = torch.where(lower[index], torch.clamp(residual, min=0.0), residual)
        action_loss = torch.mean(residual**2)
        value_loss = torch.mean((policy.predict_values(obs[index]) - returns[index]) ** 2) if fit_value else None
        return action_loss, value_loss

    def full() -> tuple[float, float]:
        policy.set_training_mode(False)
        with torch.no_grad():
            action_loss, value_loss = losses(slice(None))
        return float(action_loss), float(value_loss) if value_loss is not None else math.nan

    before, value_before = full()
    size, batch = len(dataset), int(settings["batch_size"])
    tolerance = settings.get("fit_tolerance")
    stopped = "tolerance" if tolerance is not None and before <= tolerance else "epochs"
    policy.set_training_mode(True)
    epochs = 0
    while stopped == "epochs" and epochs < int(settings["epochs"]):
        if epochs and out_of_time():
            stopped = "out_of_time"
            break
        epochs += 1
        # batches of at least batch_size states (one of all if fewer): a batch of one would give CrossQ's
        # batch renormalisation a variance of NaN
        for chunk in np.array_split(rng.permutation(size), max(1, size // batch)):
            action_loss, value_loss = losses(torch.as_tensor(chunk, device=policy.device))
            loss = action_loss if value_loss is None else action_loss + value_loss
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        if after_epoch is not None:
            after_epoch(epochs)
            policy.set_training_mode(True)
        if tolerance is not None and epochs % TOLERANCE_EVERY == 0:
            if full()[0] <= tolerance:
                stopped = "tolerance"
            policy.set_training_mode(True)
    policy.set_training_mode(False)
    after, value_after = full()
    if tolerance is not None and after <= tolerance:
        stopped = "tolerance"
    result = {"fit_loss_before": before, "fit_loss": after, "epochs": epochs, "fit_stopped": stopped}
    if fit_value:
        result.update(value_loss_before=value_before, value_loss=value_after)
    return result


def set_log_std(model: Any, value: float | None) -> None:
    """Set PPO's state-independent log standard deviation (``None``, or an off-policy model: unchanged)."""
    import torch

    log_std = getattr(model.policy, "log_std", None)
    if value is None or not isinstance(log_std, torch.nn.Parameter):
        return
    with torch.no_grad():
        log_std.fill_(float(value))


def fill_replay_buffer(model: Any, dataset: Dataset) -> int:
    """Put the expert's own transitions in an off-policy model's replay buffer, ``n_envs`` at a time; how many."""
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        return 0
    n = model.n_envs
    added = 0
    for start in range(0, len(dataset.transitions) - n + 1, n):
        chunk = dataset.transitions[start : start + n]
        obs, next_obs, actions, rewards, terminated, truncated = (np.asarray(part) for part in zip(*chunk, strict=True))
        done = terminated | truncated
        infos = [{"TimeLimit.truncated": bool(cut and not end)} for cut, end in zip(truncated, terminated, strict=True)]
        buffer.add(obs, next_obs, actions.reshape(n, -1).astype(np.float32), rewards, done, infos)
        added += n
    return added


# ---------------------------------------------------------------------- settings
def _check_int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"setting {name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def _check_float(name: str, value: Any, low: float, high: float, low_open: bool = False, high_open: bool = False) -> float:
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.floating) and math.isfinite(value)
    ok = ok and (low < value if low_open else low <= value) and (value < high if high_open else value <= high)
    if not ok:
        left, right = "(" if low_open else "[", ")" if high_open else "]"
        raise ValueError(f"setting {name} must be a number in {left}{low:g}, {high:g}{right}, got {value!r}")
    return float(value)


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"setting {name} must be true or false, got {value!r}")
    return value


class _Imitation(GuidedMethod):
    """What behaviour cloning and DAgger share: the expert, the settings' checks, the fit."""

    pretrains = True

    settings_defaults: ClassVar[dict[str, Any]] = {
        "expert": "decision",
        "episodes": 10,
        "action_noise": 0.0,
        "epochs": 200,
        "fit_tolerance": None,
        "batch_size": 64,
        "learning_rate": 1e-3,
        "max_queries": 20_000,
        "value": True,
        "log_std": None,
        "replay": False,
        "budget_share": 0.25,
        "freeze_statistics": True,
    }

    def __init__(self, context: Any, settings: Any) -> None:
        """Check every setting by name and range."""
        super().__init__(context, settings)
        self.dataset = Dataset()
        """The labelled decisions of the last :meth:`pretrain`."""
        s = self.settings
        if s["expert"] not in ("decision", "step"):
            raise ValueError(f"setting expert must be 'decision' or 'step', got {s['expert']!r}")
        _check_int("episodes", s["episodes"], 1, 10_000)
        _check_float("action_noise", s["action_noise"], 0.0, 2.0)
        _check_int("epochs", s["epochs"], 1, 100_000)
        _check_int("batch_size", s["batch_size"], 2, 1_000_000)
        _check_float("learning_rate", s["learning_rate"], 0.0, 1.0, low_open=True)
        _check_int("max_queries", s["max_queries"], 1, 10_000_000)
        _check_bool("value", s["value"])
        _check_bool("replay", s["replay"])
        _check_bool("freeze_statistics", s["freeze_statistics"])
        if s["log_std"] is not None:
            _check_float("log_std", s["log_std"], -10.0, 2.0)
        if s["fit_tolerance"] is not None:
            _check_float("fit_tolerance", s["fit_tolerance"], 0.0, 1.0, low_open=True)
        _check_float("budget_share", s["budget_share"], 0.0, 1.0, low_open=True)

    def out_of_time(self) -> bool:
        """Whether the run's clock has reached ``budget_share`` of its wall-clock budget (never without one)."""
        return self._past(float(self.settings["budget_share"]))

    def _past(self, share: float) -> bool:
        """Whether the run's clock has reached ``share`` of its wall-clock budget (never without one)."""
        budget, clock = self.context.wall_clock_budget, self.context.train_seconds
        return budget is not None and clock is not None and clock() >= share * budget

    def _nothing_fitted(self, method: str, expert: Expert, started: float, late: bool | None = None) -> dict[str, Any]:
        """The report when no decision was labelled: out of time (the model is left as it was), else an error.

        ``late``: whether the time is out (default :meth:`out_of_time`).
        """
        if not (self.out_of_time() if late is None else late):
            raise RuntimeError(f"{method}: the expert labelled no decision ({expert.failures} failures)")
        return {
            "method": method,
            "expert": type(expert).__name__,
            "expert_queries": expert.queries,
            "expert_seconds": expert.seconds,
            "dataset_size": 0,
            "out_of_time": True,
            "seconds": time.perf_counter() - started,
        }

    def _finish(self, model: Any, dataset: Dataset, report: dict[str, Any]) -> dict[str, Any]:
        set_log_std(model, self.settings["log_std"])
        if self.settings["freeze_statistics"]:
            report["observation_statistics_frozen"] = freeze_observation_statistics(model)
        if self.settings["replay"]:
            report["replay_transitions"] = fill_replay_buffer(model, dataset)
        return report


class BehaviourCloning(_Imitation):
    """Roll out the expert, fit the policy to its actions at the states it visits (then RL).

    Settings (:attr:`settings_defaults`): ``episodes`` expert episodes (reset with seeds ``seed, seed + 1,
    ...``); ``action_noise``, the standard deviation of a Gaussian noise added to the *executed* action in
    every episode but the first (the label stays the expert's: states beside the optimal trajectory, as
    DART does; a fixed preset's episodes are all alike without it); ``epochs``, ``batch_size`` and
    ``learning_rate`` of the fit; ``fit_tolerance`` (``None``: run the ``epochs``), the action loss on the whole
    dataset at which the fit stops before its ``epochs``, which are then a cap; ``max_queries``, the expert's
    budget; ``value`` (PPO: fit the value
    function too); ``log_std`` (PPO: set the log standard deviation after the fit; ``None``: unchanged);
    ``replay`` (off-policy: put the decisions that executed the expert's own action -- the noise clipped
    away at a bound included -- in the replay buffer); ``freeze_statistics`` (keep the observation
    normalisation the clone was fitted under for the rest of the run, :func:`freeze_observation_statistics`);
    ``budget_share``, under a wall-clock budget the
    share of it after which the rollouts stop and the fit ends its current epoch (the run's clock
    counts from the start of the run; RL gets the rest); ``fit_share``, the share of that pretraining
    time kept for the fit (the rollouts stop at ``(1 - fit_share) * budget_share`` of the budget). The
    expert and the fit: see the module docstring.
    """

    settings_defaults: ClassVar[dict[str, Any]] = {**_Imitation.settings_defaults, "action_noise": 0.2, "fit_share": 0.3}

    def __init__(self, context: Any, settings: Any) -> None:
        """Check the settings (those of every imitation method and ``fit_share``)."""
        super().__init__(context, settings)
        _check_float("fit_share", self.settings["fit_share"], 0.0, 1.0, high_open=True)  # 1: no time for rollouts

    def out_of_rollout_time(self) -> bool:
        """Whether the run's clock has reached the rollouts' share of the pretraining time (never without a budget)."""
        return self._past(float(self.settings["budget_share"]) * (1.0 - float(self.settings["fit_share"])))

    def pretrain(self, model: Any) -> dict[str, Any]:
        """Collect, update the observation statistics, fit; the report for ``guided.json``."""
        started = time.perf_counter()
        s = self.settings
        env = self.context.make_env()
        expert = make_expert(env, s["expert"])
        rng = np.random.default_rng(self.context.seed)
        dataset = self.dataset = Dataset()
        rollouts: list[dict[str, Any]] = []
        budget = int(s["max_queries"])
        for episode in range(int(s["episodes"])):
            sigma = 0.0 if episode == 0 else float(s["action_noise"])

            def act(observation: FloatArray, label: float | None, sigma: float = sigma) -> float:
                if label is None:  # no label: the learner acts
                    return float(deterministic_actions(model, observation)[0])
                return label + sigma * float(rng.normal()) if sigma > 0.0 else label

            used = sum(r["expert_queries"] for r in rollouts)
            if used >= budget or (rollouts and rollouts[-1]["out_of_time"]):
                break
            seed = self.context.seed + episode
            rollouts.append(collect(env, expert, act, 1, seed, model.gamma, budget - used, dataset, self.out_of_rollout_time))
        env.close()
        if not len(dataset):
            return self._nothing_fitted("bc", expert, started, self.out_of_rollout_time())
        normalised = update_normalizer(model, dataset.observations)
        fitted = fit(model, dataset, s, rng, self.out_of_time)
        report = {
            "method": "bc",
            "expert": type(expert).__name__,
            "expert_period": expert.period,
            "episodes": len(rollouts),
            "expert_queries": expert.queries,
            "expert_solves": expert.solves,
            "expert_failures": expert.failures,
            "expert_seconds": expert.seconds,
            "dataset_size": len(dataset),
            "expert_episodes_terminated": sum(r["terminated"] for r in rollouts),
            "observation_statistics_updated": normalised,
            "rollouts_out_of_time": any(r["out_of_time"] for r in rollouts),
            "out_of_time": self.out_of_time(),
            **fitted,
        }
        report = self._finish(model, dataset, report)
        report["seconds"] = time.perf_counter() - started
        return report


class DAgger(_Imitation):
    r"""DAgger (Ross, Gordon and Bagnell 2011): label the states the learner's own rollouts visit, aggregate, refit.

    Iteration :math:`i = 0, 1, \dots` rolls out ``episodes`` episodes in which each decision executes the
    expert's action with probability :math:`\beta_i = \beta\,\delta^i` (``beta``, ``beta_decay``) and the
    learner's deterministic action otherwise (plus ``action_noise``); every visited state is labelled by
    the expert, added to the dataset, and the policy is refitted on the whole dataset (``epochs``). With
    the default :math:`\beta = 1` the first iteration is behaviour cloning. ``max_queries`` is the
    expert's budget over all iterations, each iteration getting an equal share (states off the optimal
    trajectory are the expensive ones for the LP). The other settings are those of
    :class:`BehaviourCloning`.
    """

    settings_defaults: ClassVar[dict[str, Any]] = {
        **_Imitation.settings_defaults,
        "iterations": 5,
        "episodes": 4,
        "beta": 1.0,
        "beta_decay": 0.5,
        "select": True,
        "validate_every": 25,
    }

    def __init__(self, context: Any, settings: Any) -> None:
        """Check the settings (those of :class:`BehaviourCloning` and the schedule's)."""
        super().__init__(context, settings)
        _check_int("iterations", self.settings["iterations"], 1, 1000)
        _check_float("beta", self.settings["beta"], 0.0, 1.0)
        _check_float("beta_decay", self.settings["beta_decay"], 0.0, 1.0)
        _check_bool("select", self.settings["select"])
        _check_int("validate_every", self.settings["validate_every"], 0, 100_000)

    def pretrain(self, model: Any) -> dict[str, Any]:
        """The DAgger iterations; the report for ``guided.json`` (one entry per iteration)."""
        started = time.perf_counter()
        s = self.settings
        env = self.context.make_env()
        expert = make_expert(env, s["expert"])
        rng = np.random.default_rng(self.context.seed)
        share = max(1, int(s["max_queries"]) // int(s["iterations"]))
        dataset = self.dataset = Dataset()
        iterations: list[dict[str, Any]] = []
        normalised = False
        validate = self.context.validate if s["select"] else None
        every = int(s["validate_every"])
        # (score, return), iteration, epoch, policy weights, observation statistics
        best: tuple[tuple[float, float], int, int, Any, Any] | None = None
        validations: list[tuple[int, float, float]] = []  # (epoch, score, return) of the current iteration's fit

        def consider(iteration: int, epoch: int) -> None:
            nonlocal best
            if validate is None or (validations and validations[-1][0] == epoch):
                return
            score, episode_return = (float(value) for value in validate(model))
            validations.append((epoch, score, episode_return))
            # by score, then return; a tie: the later clone, fitted on more states or longer
            if best is None or (score, episode_return) >= best[0]:
                weights = copy.deepcopy(model.policy.state_dict())
                best = ((score, episode_return), iteration, epoch, weights, _statistics(model))

        for iteration in range(int(s["iterations"])):
            beta = float(s["beta"]) * float(s["beta_decay"]) ** iteration
            sigma = float(s["action_noise"])
            expert_steps = {"count": 0, "decisions": 0}

            def act(
                observation: FloatArray,
                label: float | None,
                beta: float = beta,
                sigma: float = sigma,
                expert_steps: dict[str, int] = expert_steps,
            ) -> float:
                expert_steps["decisions"] += 1
                if label is not None and rng.random() < beta:
                    expert_steps["count"] += 1
                    action = label
                else:
                    action = float(deterministic_actions(model, observation)[0])
                return action + sigma * float(rng.normal()) if sigma > 0.0 else action

            size_before = len(dataset)
            tic = time.perf_counter()
            rollout = collect(
                env, expert, act, int(s["episodes"]), self.context.seed + iteration * int(s["episodes"]), model.gamma,
                share, dataset, self.out_of_time,
            )  # fmt: skip
            if len(dataset) == size_before:  # the expert's budget or the time is spent: nothing new to fit
                break
            normalised = update_normalizer(model, dataset.observations[size_before:]) or normalised
            validations.clear()

            def after_epoch(epoch: int, iteration: int = iteration) -> None:
                if every and epoch % every == 0:
                    consider(iteration, epoch)

            fitted = fit(model, dataset, s, rng, self.out_of_time, after_epoch)
            consider(iteration, int(fitted["epochs"]))
            iterations.append(
                {
                    "iteration": iteration,
                    "beta": beta,
                    "expert_actions_executed": expert_steps["count"],
                    **rollout,
                    "new_states": len(dataset) - size_before,
                    "dataset_size": len(dataset),
                    **fitted,
                    "seconds": time.perf_counter() - tic,
                }
            )
            if validate is not None:
                iterations[-1]["validation_score"] = validations[-1][1]  # of the iteration's fitted clone
                iterations[-1]["validations"] = [list(v) for v in validations]
            if self.out_of_time():
                break
        env.close()
        kept = None
        if best is not None:
            kept = [best[1], best[2]]
            model.policy.load_state_dict(best[3])
            _restore_statistics(model, best[4])
        if not len(dataset):
            return self._nothing_fitted("dagger", expert, started)
        report = {
            "method": "dagger",
            "expert": type(expert).__name__,
            "expert_period": expert.period,
            "expert_queries": expert.queries,
            "expert_solves": expert.solves,
            "expert_failures": expert.failures,
            "expert_seconds": expert.seconds,
            "dataset_size": len(dataset),
            "observation_statistics_updated": normalised,
            "out_of_time": self.out_of_time(),
            "iterations": iterations,
            "fit_loss": iterations[-1]["fit_loss"],
            "kept": kept,
            "validation_score": best[0][0] if best is not None else None,
        }
        report = self._finish(model, dataset, report)
        report["seconds"] = time.perf_counter() - started
        return report
