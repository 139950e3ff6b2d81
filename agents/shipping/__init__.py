r"""Shipped agents: a trained policy as data (NumPy weights and a JSON config), loaded back without pickle.

A stable-baselines3 / sb3-contrib model file is a pickle: loading it runs the code it holds, so it
cannot go into the repository for anyone to re-score (issue 26, item 7). :func:`export` writes what
the *deterministic* action of a trained agent needs, as data, into one folder:

``policy.npz``
    The actor's arrays, saved with ``allow_pickle=False`` semantics (plain float arrays only):
    ``layers.<k>.weight`` / ``layers.<k>.bias`` of each linear layer ``k`` (PyTorch's
    ``(out, in)`` layout), ``layers.<k>.ra_mean`` / ``ra_var`` / ``scale`` / ``bias`` of a
    batch-renormalisation layer (CrossQ), ``log_std`` (PPO's state-independent log standard
    deviation, kept for completeness; the deterministic action does not use it) and, when the run
    normalised its observations, ``obs_rms.mean`` / ``obs_rms.var`` (VecNormalize's statistics).
``policy.json``
    The rest, as plain JSON: ``format`` and ``version``; ``algorithm``; ``layers`` (the actor as a
    list of ``{"type": "linear", "in", "out", "bias"}``, ``{"type": "activation", "name", ...}`` with
    a name of :data:`ACTIVATIONS`, ``{"type": "batch_renorm", "features", "eps", "affine"}``);
    ``architecture`` (hidden layer sizes and activation name, a summary); ``output`` (how the last
    layer becomes an action, a key of :data:`OUTPUT_RULES`); ``observation_space`` and
    ``action_space`` (``Box`` with ``shape``, ``dtype``, flat ``low``/``high``; ``Discrete`` with
    ``n``); ``normalizer`` (``null``, or ``norm_obs``, ``epsilon``, ``clip_obs``, ``count``);
    ``env_id``, ``env_kwargs``, ``wrappers`` (``[{"name": "ActionRepeat", "kwargs": {"repeat": 2}}]``:
    registry names as data, never imported); ``decision_period`` (env steps per decision) and
    free-form ``metadata`` (seed, budget, ``"checkpoint": "selected"`` or ``"final"``, ...).

:func:`load` reads the folder back with ``np.load(..., allow_pickle=False)`` and :mod:`json` and
refuses anything unexpected (unknown activation or output rule, missing or extra keys, shapes that do
not chain, non-finite numbers, object arrays) with a ``ValueError`` naming the file and the key. The
:class:`ShippedPolicy` it returns has stable-baselines3's ``predict`` signature and runs on NumPy
alone (no torch): it applies the observation normaliser as ``VecNormalize.normalize_obs`` does
(``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``, rounded to float32), the network,
and the action rule of the policy's ``predict``:

- ``"clip"`` (PPO, a ``Box`` action, ``squash_output=False``): ``clip(mean, low, high)``;
- ``"tanh_scale"`` (SAC, TQC, CrossQ): :math:`a = \mathrm{low} + (\tanh(\mu) + 1)(\mathrm{high} - \mathrm{low})/2`;
- ``"argmax"`` (PPO on a ``Discrete`` action, e.g. through ``DiscreteActions``): the largest logit.

The arithmetic: the network input is rounded to float32 as SB3's ``obs_to_tensor`` does, then the
layers run in **float64** on the stored float32 weights, and the action is rounded to the action
space's dtype at the end. SB3 runs the same layers in float32, so the two differ by float32 rounding
only (about 1e-7 relative on the networks used here).
"""

from agents.shipping.actors import ACTORS
from agents.shipping.files import ACTIVATIONS, FORMAT, OUTPUT_RULES, POLICY_JSON, POLICY_NPZ, VERSION, canonical_wrappers
from agents.shipping.policy import ShippedPolicy
from agents.shipping.reading import load, same_policy
from agents.shipping.runs import CHECKPOINTS, export_run
from agents.shipping.writing import export

__all__ = [
    "ACTIVATIONS",
    "ACTORS",
    "CHECKPOINTS",
    "FORMAT",
    "OUTPUT_RULES",
    "POLICY_JSON",
    "POLICY_NPZ",
    "VERSION",
    "ShippedPolicy",
    "canonical_wrappers",
    "export",
    "export_run",
    "load",
    "same_policy",
]
