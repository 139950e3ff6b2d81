"""Behaviour cloning: roll out the expert, fit the policy to its actions at the states it visits, then RL."""

from __future__ import annotations

from typing import Any, ClassVar

from agents.guided.dataset import FloatArray, collect, update_normalizer
from agents.guided.fit import deterministic_actions, fit
from agents.guided.imitation import Imitation, check_float


class BehaviourCloning(Imitation):
    """Roll out the expert, fit the policy to its actions at the states it visits (then RL).

    Settings (:attr:`settings_defaults`): ``episodes`` expert episodes (reset with seeds ``seed, seed + 1,
    ...``); ``action_noise``, the standard deviation of a Gaussian noise added to the *executed* action in
    every episode but the first (the label stays the expert's: states beside the optimal trajectory, as
    DART does; a fixed preset's episodes are all alike without it); ``epochs``, ``batch_size`` and
    ``learning_rate`` of the fit; ``fit_tolerance`` (``None``: run the ``epochs``), the action loss on the whole
    dataset at which the fit stops before its ``epochs``, which are then a cap; ``max_queries``, the expert's
    budget; ``value`` (a policy with a value function, SB3's ``ActorCriticPolicy``: fit it too); ``log_std``
    (a policy with a state-independent ``log_std``: set it after the fit; ``None``: unchanged);
    ``replay`` (off-policy: put the decisions that executed the expert's own action -- the noise clipped
    away at a bound included -- in the replay buffer); ``freeze_statistics`` (keep the observation
    normalisation the clone was fitted under for the rest of the run, :func:`~agents.guided.dataset.
    freeze_observation_statistics`); ``budget_share``, under a wall-clock budget the
    share of it after which the rollouts stop and the fit ends its current epoch (the run's clock
    counts from the start of the run; RL gets the rest); ``fit_share``, the share of that pretraining
    time kept for the fit (the rollouts stop at ``(1 - fit_share) * budget_share`` of the budget: an
    expensive expert would otherwise leave no time to fit). The expert: :mod:`agents.guided.experts`;
    the fit: :mod:`agents.guided.fit`.
    """

    settings_defaults: ClassVar[dict[str, Any]] = {**Imitation.settings_defaults, "action_noise": 0.2, "fit_share": 0.3}

    def __init__(self, context: Any, settings: Any) -> None:
        """Check the settings (those of every imitation method and ``fit_share``)."""
        super().__init__(context, settings)
        check_float("fit_share", self.settings["fit_share"], 0.0, 1.0, high_open=True)  # 1: no time for rollouts

    def out_of_rollout_time(self) -> bool:
        """Whether the run's clock has reached the rollouts' share of the pretraining time (never without a budget)."""
        return self._past(float(self.settings["budget_share"]) * (1.0 - float(self.settings["fit_share"])))

    def pretrain(self, model: Any) -> dict[str, Any]:
        """Collect, update the observation statistics, fit; the report for ``guided.json``."""
        started, env, expert, rng = self._begin()
        s, dataset = self.settings, self.dataset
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
            **self._expert_report("bc", expert),
            "episodes": len(rollouts),
            "dataset_size": len(dataset),
            "expert_episodes_terminated": sum(r["terminated"] for r in rollouts),
            "observation_statistics_updated": normalised,
            "rollouts_out_of_time": any(r["out_of_time"] for r in rollouts),
            "out_of_time": self.out_of_time(),
            **fitted,
        }
        return self._finish(model, dataset, report, started)
