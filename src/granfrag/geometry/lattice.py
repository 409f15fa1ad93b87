"""Regular packings of equal elements filling a spherical grain (docs/physics.md section 1).

A grain of radius R is filled with elements of radius r on a lattice of nearest-neighbour spacing
a = 2 r (touching elements), centred on a lattice site at the grain centre, keeping every element
wholly inside: |c| + r <= R (1 + tol).  Lattices:

* ``"hcp"``: hexagonal close packing, ABAB stacking of triangular layers, layer spacing
  a sqrt(2/3) (12 neighbours).  At R/r = 5 the shells at |c|/a = 0, 1, sqrt 2, sqrt(8/3), sqrt 3,
  sqrt(11/3), 2 hold 1 + 12 + 6 + 2 + 18 + 12 + 6 = 57 elements (the paper's grain).
* ``"fcc"``: face-centred cubic (ABC stacking; cube edge a sqrt 2, 12 neighbours); 55 elements at
  R/r = 5 (shells 1 + 12 + 6 + 24 + 12).
* ``"cubic"``: simple cubic, cube edge a (6 neighbours); 33 elements at R/r = 5 (1 + 6 + 12 + 8 + 6).

Lattice axes (before any rotation): hcp layers lie in the xy plane with one neighbour along +x;
fcc and cubic have their cube axes along x, y, z.
"""
from __future__ import annotations

import math

import numpy as np

LATTICES = ("hcp", "fcc", "cubic")

#: Relative tolerance on |c| + r <= R that lets the outer shell touch the boundary.
BOUNDARY_TOLERANCE = 1e-9
#: Relative tolerance on d <= 2 r for two elements to count as touching (docs/physics.md section 1).
TOUCH_TOLERANCE = 1e-6


def _sites(kind: str, n: int) -> np.ndarray:
    """Lattice sites with unit spacing (nearest neighbours at distance 1), indices in [-n, n]."""
    idx = np.arange(-n, n + 1, dtype=float)
    i, j, k = (g.ravel() for g in np.meshgrid(idx, idx, idx, indexing="ij"))
    if kind == "cubic":
        return np.column_stack([i, j, k])
    if kind == "fcc":
        keep = (i + j + k) % 2 == 0          # fcc: integer points with an even sum, cube edge 2
        return np.column_stack([i[keep], j[keep], k[keep]]) / math.sqrt(2.0)
    if kind == "hcp":
        # triangular layer: i a1 + j a2 with a1 = (1, 0, 0), a2 = (1/2, sqrt(3)/2, 0);
        # odd layers (B) shifted by (1/2, 1/(2 sqrt 3)); layer spacing sqrt(2/3)
        b = (np.abs(k) % 2 == 1).astype(float)
        x = i + 0.5 * j + 0.5 * b
        y = (math.sqrt(3.0) / 2.0) * j + b / (2.0 * math.sqrt(3.0))
        z = math.sqrt(2.0 / 3.0) * k
        return np.column_stack([x, y, z])
    raise ValueError(f"lattice kind = {kind!r}: must be one of {LATTICES}")


def sphere_lattice(grain_radius: float, element_radius: float, kind: str = "hcp",
                   rotation=None) -> np.ndarray:
    """Centres of the elements that fill a spherical grain, relative to its centre.

    Parameters
    ----------
    grain_radius : float
        R [m].
    element_radius : float
        r [m], 0 < r <= R.
    kind : {"hcp", "fcc", "cubic"}
        Lattice (spacing 2 r, one site at the centre).
    rotation : (3, 3) array, optional
        Rotation matrix applied to the lattice (offsets become ``offsets @ rotation.T``).

    Returns
    -------
    (k, 3) float64 array [m]
        Offsets c with |c| + r <= R (1 + 1e-9), sorted by distance from the centre (ties by z, y, x
        of the unrotated lattice), so the centre element comes first.

    Examples
    --------
    >>> len(sphere_lattice(5.0, 1.0, "hcp")), len(sphere_lattice(5.0, 1.0, "fcc"))
    (57, 55)
    """
    if kind not in LATTICES:
        raise ValueError(f"lattice kind = {kind!r}: must be one of {LATTICES}")
    R = float(grain_radius)
    r = float(element_radius)
    if not (r > 0 and R >= r):
        raise ValueError(f"need 0 < element_radius <= grain_radius, got r = {r!r}, R = {R!r}")
    a = 2.0 * r
    reach = (R - r) / a                      # largest |c| in units of the spacing
    n = int(math.ceil(reach / math.sqrt(2.0 / 3.0))) + 2
    s = _sites(kind, n)
    dist = np.sqrt(np.einsum("ij,ij->i", s, s))
    keep = dist * a + r <= R * (1.0 + BOUNDARY_TOLERANCE)
    s, dist = s[keep], dist[keep]
    order = np.lexsort((s[:, 0], s[:, 1], s[:, 2], np.round(dist, 9)))
    c = s[order] * a
    c[np.abs(c) < 1e-12 * a] = 0.0
    if rotation is not None:
        rot = np.asarray(rotation, dtype=float)
        if rot.shape != (3, 3):
            raise ValueError(f"rotation: expected a (3, 3) matrix, got shape {rot.shape}")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise ValueError("rotation must be a proper orthogonal matrix (R R^T = I, det R = +1)")
        c = c @ rot.T
    return c


def random_rotation(rng=None) -> np.ndarray:
    """A rotation matrix drawn uniformly (Haar measure) from SO(3).

    A unit quaternion with four independent standard normal components, normalised, is uniform on
    the 3-sphere, hence its rotation is uniform on SO(3) (Shoemake 1992, Graphics Gems III).

    Parameters
    ----------
    rng : numpy.random.Generator or int or None
        Random source, or a seed for one.
    """
    rng = np.random.default_rng(rng)
    q = rng.standard_normal(4)
    return quaternion_matrix(q / np.linalg.norm(q))


def random_rotations(rng, count: int) -> np.ndarray:
    """``count`` independent uniform rotation matrices, as a (count, 3, 3) array (vectorised)."""
    rng = np.random.default_rng(rng)
    q = rng.standard_normal((count, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return quaternion_matrix(q)


def quaternion_matrix(q) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of unit quaternion(s) q = (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def touching_pairs(offsets, element_radius: float, tolerance: float = TOUCH_TOLERANCE) -> np.ndarray:
    """All pairs of equal elements that touch: d < 2 r (1 + tolerance) (the tolerance lets
    elements at d = 2 r up to round-off count as touching).

    The candidates come from scipy's k-d tree (``cKDTree.query_pairs``, a slightly larger
    radius); each is then kept by the engine's own test, in the same floating-point operations
    (:func:`granfrag.engine.neighbours.pairs_within` with a skin of 2 r tolerance:
    ``dx dx + dy dy + dz dz < ((r + skin) + r)^2``), so that the pairs are exactly those of the
    engine's cell search.  Plain numpy and scipy: building a grain, and checking a scenario,
    compile no kernel (a cold start validates its scenario at once).

    Parameters
    ----------
    offsets : (k, 3) array [m]
        Element centres.
    element_radius : float
        r [m].
    tolerance : float
        Relative tolerance on the contact distance (default 1e-6, docs/physics.md section 1).

    Returns
    -------
    (b, 2) int64 array
        Pairs (i, j), i < j, sorted by i then j.
    """
    x = np.ascontiguousarray(np.asarray(offsets, dtype=float).reshape(-1, 3))
    if len(x) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    r = float(element_radius)
    cutoff = 2.0 * r * (1.0 + tolerance)
    if not (cutoff > 0 and math.isfinite(cutoff)):
        raise ValueError(f"element_radius = {element_radius!r}: must be a finite length > 0 m")
    if not np.isfinite(x).all():
        bad = int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])
        raise ValueError(f"offsets[{bad}] = {x[bad].tolist()}: element centres must be finite")
    from scipy.spatial import cKDTree

    skin = cutoff - 2.0 * r
    cut = (r + skin) + r  # as the cell search forms it: (r_i + skin) + r_j
    candidates = cKDTree(x).query_pairs(cut * (1.0 + 1e-9), output_type="ndarray")
    candidates = candidates.astype(np.int64, copy=False).reshape(-1, 2)
    i, j = candidates[:, 0], candidates[:, 1]
    d = x[j] - x[i]
    keep = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2] < cut * cut
    i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    return np.column_stack([i[order], j[order]])
