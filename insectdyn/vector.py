"""Small vector arithmetic shared by the dynamics and the aerodynamics."""

from __future__ import annotations

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b along the last axis (broadcast): np.cross's products in its order, so the same
    bits, without its axis handling, which costs more than the products for the few rows of a
    lattice or a single 3-vector (a UVLM time step makes hundreds of these calls). Two
    3-vectors take a scalar path (1.2 against 4.8 µs for the broadcast one)."""
    if np.ndim(a) == 1 and np.ndim(b) == 1:
        return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                         a[0] * b[1] - a[1] * b[0]])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(np.shape(a), np.shape(b)))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out
