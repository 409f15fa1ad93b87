"""Where a grain sits in the bed: the bottom, middle or top third by height (the paper's Fig. 8)."""
from __future__ import annotations

import numpy as np


def layer_of(centres: np.ndarray) -> np.ndarray:
    """'bottom', 'middle' or 'top': the third of the bed (by z) of each grain centre [m].

    >>> layer_of(np.array([[0, 0, 1.0], [0, 0, 2.0], [0, 0, 3.0]])).tolist()
    ['bottom', 'middle', 'top']
    """
    z = centres[:, 2]
    lo, hi = np.quantile(z, [1 / 3, 2 / 3])
    return np.where(z <= lo, "bottom", np.where(z <= hi, "middle", "top"))
