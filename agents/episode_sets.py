"""Which episodes are for what: the seeds of validation (model selection) and of the held-out test sets.

Training envs are seeded with a run's own small seed (0, 1, 2, ...) and draw their episodes from
that stream; model selection and the held-out sets reset every episode with its own seed from
ranges far from those, so that no score is measured on episodes that chose the model.
"""

from __future__ import annotations

VALIDATION_SEED = 10_000
"""Episodes ``VALIDATION_SEED + seed, ...`` choose a training run's best model (its evaluations during training)."""
HELD_OUT_SEED = 1_000_000
"""Episodes ``HELD_OUT_SEED, HELD_OUT_SEED + 1, ...`` are the held-out sets of the benchmark's tracks: no training
run (its envs are seeded with the run's small seed) and no model selection sees them."""
HELD_OUT_EPISODES = 100
"""Episodes of a randomised family's held-out set."""
