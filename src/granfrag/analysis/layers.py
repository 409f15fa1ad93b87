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


LAYERS = ("bottom", "middle", "top")


def breakage_by_layer(layers: np.ndarray, bond_grain: np.ndarray, bond_break_time: np.ndarray,
                      grain_broken_time: np.ndarray, times) -> list[dict]:
    """Broken bonds and fragmented grains per third of the bed at each of ``times`` [s] (the
    paper's account of where the bed breaks, Jiang et al. 2014 section 6).

    Parameters
    ----------
    layers : (g,) str
        The third of each grain (:func:`layer_of`).
    bond_grain : (b,) int
        The grain of each bond.
    bond_break_time : (b,) float
        When each bond broke [s] (NaN: intact).
    grain_broken_time : (g,) float
        When a piece first came off each grain [s] (NaN: never).

    Returns
    -------
    One row per time and third: ``time_s``, ``layer``, ``grains``, ``fragmented_grains``,
    ``bonds``, ``broken_bonds`` and ``broken_fraction`` (of that third's bonds).

    >>> rows = breakage_by_layer(np.array(["bottom", "top"]), np.array([0, 0, 1]),
    ...                          np.array([1.0, np.nan, 2.0]), np.array([np.nan, 2.0]), [1.5, 2.0])
    >>> [(r["time_s"], r["layer"], r["broken_bonds"], r["fragmented_grains"]) for r in rows
    ...  if r["grains"]]
    [(1.5, 'bottom', 1, 0), (1.5, 'top', 0, 0), (2.0, 'bottom', 1, 0), (2.0, 'top', 1, 1)]
    """
    layers = np.asarray(layers)
    bond_layer = layers[np.asarray(bond_grain)]
    broke = np.asarray(bond_break_time, dtype=float)
    came_off = np.asarray(grain_broken_time, dtype=float)
    rows = []
    for t in times:
        for third in LAYERS:
            own, grains = bond_layer == third, layers == third
            bonds = int(np.count_nonzero(own))
            broken = int(np.count_nonzero(own & (broke <= t)))
            rows.append({"time_s": float(t), "layer": third, "grains": int(grains.sum()),
                         "fragmented_grains": int(np.count_nonzero(grains & (came_off <= t))),
                         "bonds": bonds, "broken_bonds": broken,
                         "broken_fraction": broken / bonds if bonds else 0.0})
    return rows
