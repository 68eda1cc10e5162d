"""Small NumPy helpers for the vectorised cores: cheap on the one-element arrays of a node.

``np.clip`` and ``np.broadcast_to`` cost several microseconds per call on tiny arrays; a node
calls the cores a thousand times a second, so these two helpers stand in for them.
"""

from __future__ import annotations

import numpy as np


def as_vector(x, n: int) -> np.ndarray:
    """``x`` as a float array of shape (n,) (no copy when it already is one; read-only view
    for other shapes that broadcast)."""
    if isinstance(x, np.ndarray):
        if x.shape == (n,) and x.dtype == np.float64:
            return x
        return np.broadcast_to(x.astype(float, copy=False), (n,))
    return np.full(n, x, dtype=float)


def clamp(x, lo, hi) -> np.ndarray:
    """``np.clip(x, lo, hi)`` for lo <= hi, faster on small arrays."""
    return np.minimum(np.maximum(x, lo), hi)
