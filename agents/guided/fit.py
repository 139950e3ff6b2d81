"""Fitting a policy to the expert's labels: its deterministic action (and its value) by mean squared error.

Every algorithm's deterministic action (SB3's ``policy._predict(obs, deterministic=True)``: an
on-policy ``ActorCriticPolicy``'s Gaussian mean, unclipped; an off-policy actor's squashed output)
is fitted to the expert's by the mean squared error, with a fresh Adam optimiser (the RL optimiser's
state is left as it was); going past a bound label in its own direction costs nothing, as the env
clips the action. Not the log-likelihood of the Gaussian: the labels are mostly the bounds and a
deterministic expert has no spread, so the likelihood would drive the policy's standard deviation
towards 0 and end the exploration RL needs. For an ``ActorCriticPolicy`` (the one kind of SB3 policy
with a state-value head) the value function is fitted too (setting ``value``) to the discounted
return-to-go of the rollouts, unless the rewards are normalised. Observations are normalised as the
model normalises them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from stable_baselines3.common.policies import ActorCriticPolicy

from agents.guided.dataset import Dataset

FloatArray = npt.NDArray[np.float64]

TOLERANCE_EVERY = 10
"""Epochs between two looks at the whole dataset's loss when the fit runs to a ``fit_tolerance``."""


def _observation_tensor(model: Any, observations: FloatArray) -> Any:
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        observations = normalizer.normalize_obs(observations)
    return torch.as_tensor(np.asarray(observations, dtype=np.float32), device=model.policy.device)


def deterministic_actions(model: Any, observations: npt.ArrayLike) -> FloatArray:
    """The model's deterministic actions at raw ``observations`` (normalised as the model normalises), clipped to [-1, 1]."""
    obs = np.asarray(observations, dtype=np.float64).reshape(-1, *model.observation_space.shape)
    model.policy.set_training_mode(False)
    with torch.no_grad():
        actions = model.policy._predict(_observation_tensor(model, obs), deterministic=True)
    return np.clip(actions.cpu().numpy().reshape(len(obs), -1)[:, 0].astype(np.float64), -1.0, 1.0)


class _Losses:
    """The dataset as tensors, and the action and value losses of the model's policy on (part of) it."""

    def __init__(self, model: Any, dataset: Dataset, fit_value: bool, interior_weight: float = 1.0) -> None:
        """Normalise the observations as the model does; labels scaled to a squashed policy's output.

        ``interior_weight``: the weight of a label strictly inside the action bounds against 1 for a bound label.
        """
        policy = self.policy = model.policy
        self.obs = _observation_tensor(model, np.asarray(dataset.observations))
        target = torch.as_tensor(np.asarray(dataset.labels, dtype=np.float32), device=policy.device).reshape(-1, 1)
        if getattr(policy, "squash_output", False):
            target = torch.as_tensor(policy.scale_action(target.cpu().numpy()), device=policy.device)
        self.target, self.upper, self.lower = target, target >= 1.0, target <= -1.0
        interior = ~(self.upper | self.lower)
        self.weights = None if interior_weight == 1.0 else torch.where(interior, float(interior_weight), 1.0).float()
        self.fit_value = fit_value
        self.returns = torch.as_tensor(np.asarray(dataset.returns, dtype=np.float32), device=policy.device).reshape(-1, 1)

    def __call__(self, index: Any) -> tuple[Any, Any]:
        """The action loss and the value loss (``None`` when the value is not fitted) at ``index``."""
        residual = self.policy._predict(self.obs[index], deterministic=True) - self.target[index]
        # the env clips the action to [-1, 1]: going past a bound label in its own direction costs nothing
        residual = torch.where(self.upper[index], torch.clamp(residual, max=0.0), residual)
        residual = torch.where(self.lower[index], torch.clamp(residual, min=0.0), residual)
        if self.weights is None:
            action_loss = torch.mean(residual**2)
        else:
            weights = self.weights[index]
            action_loss = torch.sum(weights * residual**2) / torch.sum(weights)
        if not self.fit_value:
            return action_loss, None
        return action_loss, torch.mean((self.policy.predict_values(self.obs[index]) - self.returns[index]) ** 2)

    def full(self) -> tuple[float, float]:
        """Both losses on the whole dataset, in evaluation mode (the value's NaN when it is not fitted)."""
        self.policy.set_training_mode(False)
        with torch.no_grad():
            action_loss, value_loss = self(slice(None))
        return float(action_loss), float(value_loss) if value_loss is not None else math.nan

    def epoch(self, optimizer: Any, rng: np.random.Generator, batch: int) -> None:
        """One pass over the dataset in a random order, one optimiser step a batch."""
        size = len(self.target)
        # batches of at least batch_size states (one of all if fewer): a batch of one would give a policy
        # with batch renormalisation (policy_kwargs batch_norm_*) a variance of NaN
        for chunk in np.array_split(rng.permutation(size), max(1, size // batch)):
            action_loss, value_loss = self(torch.as_tensor(chunk, device=self.policy.device))
            loss = action_loss if value_loss is None else action_loss + value_loss
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()


def fit(
    model: Any,
    dataset: Dataset,
    settings: dict[str, Any],
    rng: np.random.Generator,
    out_of_time: Callable[[], bool] = lambda: False,
    after_epoch: Callable[[int], None] | None = None,
) -> dict[str, float]:
    """Fit the deterministic action (and an ``ActorCriticPolicy``'s value) to the dataset by mean squared error.

    The learning rate is ``settings["learning_rate"]``, or with ``settings["learning_rate_final"]`` a cosine down
    to it over the epochs (:func:`_learning_rate`). Runs ``settings["epochs"]`` epochs, or fewer (at least one)
    once ``out_of_time()`` or, with a ``settings["fit_tolerance"]``, once the action loss on the whole dataset is
    at most that tolerance (looked at every ``TOLERANCE_EVERY`` epochs); ``after_epoch(epochs)`` is called after
    each (e.g. to validate the policy). Returns the losses before and after, the epochs run and why the fit stopped
    (``fit_stopped``: ``"tolerance"``, ``"epochs"`` or ``"out_of_time"``).
    """
    policy = model.policy
    normalizer = model.get_vec_normalize_env()
    rewards_scaled = normalizer is not None and normalizer.norm_reward  # the returns would need its scale
    fit_value = isinstance(policy, ActorCriticPolicy) and bool(settings["value"]) and not rewards_scaled
    losses = _Losses(model, dataset, fit_value, float(settings.get("interior_weight", 1.0)))
    optimizer = torch.optim.Adam(policy.parameters(), lr=float(settings["learning_rate"]))
    rate = _learning_rate(settings)
    before, value_before = losses.full()
    tolerance = settings.get("fit_tolerance")
    stopped = "tolerance" if tolerance is not None and before <= tolerance else "epochs"
    policy.set_training_mode(True)
    epochs = 0
    while stopped == "epochs" and epochs < int(settings["epochs"]):
        if epochs and out_of_time():
            stopped = "out_of_time"
            break
        for group in optimizer.param_groups:
            group["lr"] = rate(epochs)
        epochs += 1
        losses.epoch(optimizer, rng, int(settings["batch_size"]))
        if after_epoch is not None:
            after_epoch(epochs)
            policy.set_training_mode(True)
        if tolerance is not None and epochs % TOLERANCE_EVERY == 0:
            if losses.full()[0] <= tolerance:
                stopped = "tolerance"
            policy.set_training_mode(True)
    policy.set_training_mode(False)
    after, value_after = losses.full()
    if tolerance is not None and after <= tolerance:
        stopped = "tolerance"
    result = {"fit_loss_before": before, "fit_loss": after, "epochs": epochs, "fit_stopped": stopped}
    if losses.fit_value:
        result.update(value_loss_before=value_before, value_loss=value_after)
    return result


def _learning_rate(settings: dict[str, Any]) -> Callable[[int], float]:
    """The fit's learning rate at each epoch (0-based).

    ``learning_rate`` throughout, or, with a ``learning_rate_final``, a cosine from ``learning_rate`` at the first
    epoch to ``learning_rate_final`` at the last of ``epochs`` (so that every fit ends on small steps instead of
    where Adam's noise left it).
    """
    start, final, total = float(settings["learning_rate"]), settings.get("learning_rate_final"), int(settings["epochs"])
    if final is None or total <= 1:
        return lambda epoch: start
    end = float(final)
    return lambda epoch: end + 0.5 * (start - end) * (1.0 + math.cos(math.pi * min(epoch, total - 1) / (total - 1)))


def set_log_std(model: Any, value: float | None) -> None:
    """Set the policy's state-independent log standard deviation (``None``, or a policy without one: unchanged)."""
    log_std = getattr(model.policy, "log_std", None)
    if value is None or not isinstance(log_std, torch.nn.Parameter):
        return
    with torch.no_grad():
        log_std.fill_(float(value))
