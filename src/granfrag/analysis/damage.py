"""Element damage: the share of an element's bonds that are broken.

One definition, used by the run's outputs (the ParaView frames, the snapshots) and by the viewer,
which reads it back from results.h5: an element with b bonds at the start of the run (every bond
of the set-up, those a prepared bed's weight broke included) of which k are intact has damage
1 - k/b; an element that never had bonds has damage 0.
"""
from __future__ import annotations

import numpy as np


def element_bond_counts(bond_i: np.ndarray, bond_j: np.ndarray, count: int) -> np.ndarray:
    """(count,) the bonds of each element, from the bonds' end elements ``bond_i``, ``bond_j``."""
    return (np.bincount(np.asarray(bond_i, np.int64), minlength=count)
            + np.bincount(np.asarray(bond_j, np.int64), minlength=count))


def element_damage(intact_bonds: np.ndarray, bond_counts: np.ndarray) -> np.ndarray:
    """(n,) 1 - intact/bonds of each element, in [0, 1] (0 for an element without bonds)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        d = 1.0 - np.asarray(intact_bonds, np.float64) / bond_counts
    return np.nan_to_num(d, nan=0.0)
