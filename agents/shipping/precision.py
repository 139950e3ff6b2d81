"""A shipped policy with its weights rounded to a lower precision: what storing them smaller would change.

The shipped agents store their linear layers' weights as float32, as training left them. Storing them as float16
(half the bytes) or as int8 with one float32 scale per output row (a quarter, the usual post-training
quantisation) would make the files smaller, but the rounded network is another policy: its actions differ, and so,
through the closed loop, may its episodes. :func:`with_weights` builds that other policy, so that
``ejgym diagnose weights`` can measure the change on validation episodes before anyone decides to store it.

Only the ``layers.<k>.weight`` matrices are rounded (they hold almost all the bytes); biases, batch-renormalisation
statistics and the observation normaliser are kept as stored.
"""

from __future__ import annotations

import numpy as np

from agents.shipping.policy import ShippedPolicy

PRECISIONS = ("float32", "float16", "int8")
"""The weight precisions: as stored, rounded to float16, and int8 with a float32 scale per output row."""
BYTES_PER_WEIGHT = {"float32": 4, "float16": 2, "int8": 1}
"""What one weight takes stored at each precision (int8 adds one float32 scale per output row)."""
INT8_LEVELS = 127
"""Symmetric int8: the integers -127 to 127 (-128 unused, so that a row's largest weight maps to +-127 exactly)."""


def rounded_weight(weight: np.ndarray, precision: str) -> np.ndarray:
    """``weight`` (a layer's ``(out, in)`` matrix) as stored at ``precision``, read back as float32.

    ``"float16"``: each weight rounded to the nearest float16 (round half to even). ``"int8"``: row ``i`` scaled by
    ``s_i = max_j |w_ij| / 127`` (a row of zeros keeps scale 1), each weight rounded to the nearest integer
    ``q_ij = round(w_ij / s_i)`` (half to even) and read back as ``q_ij * s_i``. ``"float32"``: unchanged.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"weights: the precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    w = np.asarray(weight, dtype=np.float32)
    if precision == "float32":
        return w.copy()
    if precision == "float16":
        return w.astype(np.float16).astype(np.float32)
    if w.ndim != 2:
        raise ValueError(f"weight: int8 rounding takes an (out, in) matrix, got shape {w.shape}")
    scale = np.abs(w).max(axis=1, keepdims=True) / np.float32(INT8_LEVELS)
    scale[scale == 0] = 1.0
    q = np.clip(np.rint(w / scale), -INT8_LEVELS, INT8_LEVELS)
    return (q * scale).astype(np.float32)


def stored_bytes(policy: ShippedPolicy, precision: str) -> int:
    """The bytes of ``policy``'s arrays with its weight matrices stored at ``precision`` (the rest as they are)."""
    if precision not in PRECISIONS:
        raise ValueError(f"weights: the precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    total = 0
    for key, array in policy._arrays.items():
        if _is_weight(key):
            total += array.size * BYTES_PER_WEIGHT[precision] + (array.shape[0] * 4 if precision == "int8" else 0)
        else:
            total += array.nbytes
    return total


def with_weights(policy: ShippedPolicy, precision: str) -> ShippedPolicy:
    """``policy`` with every linear layer's weight matrix rounded by :func:`rounded_weight` (a new policy)."""
    arrays = {key: rounded_weight(a, precision) if _is_weight(key) else a for key, a in policy._arrays.items()}
    return ShippedPolicy(policy.path, policy.config, arrays, (policy.observation_space, policy.action_space))


def _is_weight(key: str) -> bool:
    parts = key.split(".")
    return len(parts) == 3 and parts[0] == "layers" and parts[2] == "weight"
