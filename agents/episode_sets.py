"""Which episodes are for what: training, validation (model selection), test (the reported scores), sizing.

Every task -- a fixed preset (whose start is drawn from a region around the paper's, issue 26) or a
randomised family -- draws its episode from the seed of its reset, so an episode *is* its seed. The
seed ranges below never overlap, so that no score is measured on episodes that chose the model:

- training envs are seeded with a run's own small seed (0, 1, 2, ... times at most a few hundred
  copies) and draw their later episodes from that stream;
- the validation episodes ``VALIDATION_SEED + i`` (``i < VALIDATION_EPISODES``) choose a run's
  selected model among its checkpoints, the same set for every run of an env;
- the test episodes ``TEST_SEED + i`` (``i < TEST_EPISODES``) are scored once training is over, by
  the selected and the final model alike, the same set for every run of an env (paired comparisons);
  the first ``CURVE_TEST_EPISODES`` of them are scored at every checkpoint too, for the sample-efficiency
  view (never for a choice);
- the sizing episodes ``SIZING_SEED + i`` size the start regions of the fixed presets (``ejgym bench starts``).
"""

from __future__ import annotations

VALIDATION_SEED = 10_000
"""Seed of the first validation episode."""
VALIDATION_EPISODES = 10
"""Validation episodes of a benchmark unit: each checkpoint evaluation scores the policy on all of them."""
VALIDATION_SPAN = 100_000
"""Seeds ``[VALIDATION_SEED, VALIDATION_SEED + VALIDATION_SPAN)`` are reserved for validation."""
TEST_SEED = 1_000_000
"""Seed of the first test episode (the held-out set of every task)."""
TEST_EPISODES = 100
"""Test episodes of a benchmark unit (its selected and its final model are each scored on all of them)."""
TEST_SPAN = 1_000_000
"""Seeds ``[TEST_SEED, TEST_SEED + TEST_SPAN)`` are reserved for test episodes."""
CURVE_TEST_EPISODES = 20
"""The first test episodes, scored at every checkpoint for the learning curves on test episodes."""
SIZING_SEED = 3_000_000
"""Seed of the first episode that sizes a preset's start region (used for nothing else)."""

HELD_OUT_SEED = TEST_SEED
"""The held-out (test) set of the tracks: the same seeds as every task's test set."""
HELD_OUT_EPISODES = TEST_EPISODES
"""Episodes of a randomised family's held-out set."""

TRAINING_SEED_LIMIT = VALIDATION_SEED
"""Training envs' seeds stay below the validation range."""
MAX_TRAINING_ENVS = 1000
"""A run's envs are seeded ``seed + rank`` (stable-baselines3's ``make_vec_env``), ``rank`` below this many: a
benchmark unit's seed must leave room for them below :data:`TRAINING_SEED_LIMIT`."""


def validation_seeds(episodes: int = VALIDATION_EPISODES) -> range:
    """The seeds of the first ``episodes`` validation episodes (``ValueError`` past the reserved range)."""
    return _seeds("validation", VALIDATION_SEED, VALIDATION_SPAN, episodes)


def held_out_seeds(episodes: int = TEST_EPISODES) -> range:
    """The seeds of the first ``episodes`` test episodes (``ValueError`` past the reserved range)."""
    return _seeds("test", TEST_SEED, TEST_SPAN, episodes)


def _seeds(kind: str, first: int, span: int, episodes: int) -> range:
    if not 1 <= episodes <= span:
        raise ValueError(f"{kind} episodes must lie in [1, {span}], got {episodes!r}")
    return range(first, first + episodes)
