"""The paper's equations written out by hand, independently of gyroctl.

Shared by the tests that compare gyroctl's systems and simulations with them.
"""

from __future__ import annotations

import numpy as np


def plant_matrix(p) -> np.ndarray:
    """``A`` of eq (5) from non-dimensional parameters."""
    return np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-p.wx2, -p.dxx, -p.wxy, -(p.dxy - 2.0 * p.omega_z)],
        [0.0, 0.0, 0.0, 1.0],
        [-p.wxy, -(p.dxy + 2.0 * p.omega_z), -p.wy2, -p.dyy],
    ])


def reference_matrix(ref) -> np.ndarray:
    """``Am`` of eq (6)."""
    w1, w2 = ref.x_frequency, ref.y_frequency
    return np.array([[0.0, 1.0, 0.0, 0.0], [-w1**2, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -w2**2, 0.0]])


def reference_state(ref, t) -> np.ndarray:
    """``Xm(t)``, closed form of eq (6); shape (4,) or (4, n)."""
    a1, w1, a2, w2 = ref.x_amplitude, ref.x_frequency, ref.y_amplitude, ref.y_frequency
    t = np.asarray(t, dtype=float)
    return np.array([a1 * np.sin(w1 * t), a1 * w1 * np.cos(w1 * t),
                     a2 * np.sin(w2 * t), a2 * w2 * np.cos(w2 * t)])


def ideal_gain_T(p, ref) -> np.ndarray:
    """``K*^T`` of paper-notes section 3."""
    w1s, w2s = ref.x_frequency**2, ref.y_frequency**2
    return np.array([[p.wx2 - w1s, p.dxx, p.wxy, p.dxy - 2.0 * p.omega_z],
                     [p.wxy, p.dxy + 2.0 * p.omega_z, p.wy2 - w2s, p.dyy]])


def estimates_from(KT: np.ndarray, ref) -> np.ndarray:
    """Paper-notes section 3: the parameters read back from ``K^T``."""
    return np.array([KT[0, 1], KT[1, 3], 0.5 * (KT[1, 1] + KT[0, 3]),
                     KT[0, 0] + ref.x_frequency**2, KT[1, 2] + ref.y_frequency**2,
                     0.5 * (KT[0, 2] + KT[1, 0]), 0.25 * (KT[1, 1] - KT[0, 3])])
