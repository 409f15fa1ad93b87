"""Spheres drawn to scale: orthographic projection, rasterised with a depth buffer, Lambert-shaded.

Each element is a sphere of centre c and radius r.  Seen along the view direction v (unit, from
the scene to the viewer) with screen axes (e_u, e_w), it covers the disc |p - (c.e_u, c.e_w)| < r
exactly (orthographic projection keeps sizes), and the pixel at distance rho from the disc centre
sees the sphere's surface at depth c.v + sqrt(r^2 - rho^2), with surface normal
n = (du / r, dw / r, sqrt(1 - rho^2 / r^2)).  The colour is the element's colour times
``ambient + diffuse * max(n.L, 0)`` (Lambert's cosine law) plus a small Blinn-Phong highlight, and
the nearest surface wins at each pixel.  The raster is a compiled loop over spheres and the
pixels of each disc (:func:`_rasterise`): a snapshot of the paper's bed (two renders of 24,168
elements) took 0.84 s, 0.31 s of it rendering, where the numpy version before it took 2.3 s, 1.7 s
of it rendering (benchmarks/measurements/issue31_snapshot_raster.json).
"""
from __future__ import annotations

import numpy as np
from numba import njit

LIGHT = np.array([-0.45, 0.55, 0.70])  # screen coordinates: left, up, towards the viewer
AMBIENT, DIFFUSE, SPECULAR, SHININESS = 0.38, 0.62, 0.22, 24.0


def view_basis(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Rows e_u (screen right), e_w (screen up), v (towards the viewer) for a camera at
    ``azimuth`` (from +x towards +y) and ``elevation`` above the x-y plane, looking at the origin.

    >>> np.round(view_basis(-90.0, 0.0), 12).tolist()   # seen from -y: x right, z up
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    """
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    v = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.array([-np.sin(e) * np.cos(a), -np.sin(e) * np.sin(a), np.cos(e)])
    return np.vstack([right, up, v]) + 0.0


def render_spheres(x: np.ndarray, radius, rgb: np.ndarray, basis: np.ndarray, extent,
                   pixel: float) -> np.ndarray:
    """RGBA image (H, W, 4) of spheres drawn to scale, transparent where there is none.

    Parameters
    ----------
    x : (n, 3) float [m]
        Sphere centres.
    radius : float or (n,) float [m]
    rgb : (n, 3) float in [0, 1]
        Base colour of each sphere.
    basis : (3, 3) float
        Rows e_u, e_w, v of :func:`view_basis`.
    extent : (u0, u1, w0, w1) [m]
        Screen window; the image's pixel (0, 0) is its top-left corner (u0, w1).
    pixel : float [m]
        Pixel size; the image is ceil((u1 - u0) / pixel) wide.
    """
    x = np.asarray(x, float)
    n = len(x)
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, float), (n,)))
    u0, u1, w0, w1 = extent
    wid = int(np.ceil((u1 - u0) / pixel))
    hei = int(np.ceil((w1 - w0) / pixel))
    img = np.zeros((hei * wid, 4))
    if n == 0:
        return img.reshape(hei, wid, 4)
    p = x @ basis.T  # (u, w, depth)
    light = LIGHT / np.linalg.norm(LIGHT)
    halfway = light + np.array([0.0, 0.0, 1.0])
    halfway /= np.linalg.norm(halfway)
    front = np.argsort(-(p[:, 2] + r), kind="stable")  # front to back: hidden pixels not shaded
    _rasterise((p[front, 0] - u0) / pixel, (w1 - p[front, 1]) / pixel, r[front] / pixel,
               np.ascontiguousarray(p[front, 2]), r[front],
               np.ascontiguousarray(np.asarray(rgb, float)[front]), light, halfway,
               np.full(hei * wid, -np.inf), img, wid, hei)
    return img.reshape(hei, wid, 4)


@njit(cache=True)
def _rasterise(cu, cw, rp, centre_depth, r, rgb, light, halfway, zbuf, img, wid, hei):
    """Each sphere k (screen centre (cu, cw) and radius rp in pixels, depth of its centre and
    radius [m]) into the depth buffer ``zbuf`` and the RGBA rows ``img`` (pixel iw wid + iu): a
    pixel whose centre lies inside the disc sees the surface at centre_depth + r sqrt(1 - rho^2)
    and takes its shade (module docstring) where that is nearer than what it holds.  In front-to-
    back order the hidden pixels fail the depth test before they are shaded."""
    for k in range(cu.shape[0]):
        u_lo = max(int(np.floor(cu[k] - rp[k] - 0.5)), 0)
        u_hi = min(int(np.floor(cu[k] + rp[k] - 0.5)) + 1, wid - 1)
        w_lo = max(int(np.floor(cw[k] - rp[k] - 0.5)), 0)
        w_hi = min(int(np.floor(cw[k] + rp[k] - 0.5)) + 1, hei - 1)
        for iw in range(w_lo, w_hi + 1):
            b = -(iw + 0.5 - cw[k]) / rp[k]  # offset / r, screen up
            for iu in range(u_lo, u_hi + 1):
                a = (iu + 0.5 - cu[k]) / rp[k]  # offset / r, screen right
                rho2 = a * a + b * b
                if rho2 >= 1.0:
                    continue
                c = np.sqrt(1.0 - rho2)
                depth = centre_depth[k] + r[k] * c
                pix = iw * wid + iu
                if not depth > zbuf[pix]:
                    continue
                zbuf[pix] = depth
                lam = max(a * light[0] + b * light[1] + c * light[2], 0.0)
                spec = SPECULAR * max(a * halfway[0] + b * halfway[1] + c * halfway[2],
                                      0.0) ** SHININESS
                for ch in range(3):
                    img[pix, ch] = min(max(rgb[k, ch] * (AMBIENT + DIFFUSE * lam) + spec, 0.0),
                                       1.0)
                img[pix, 3] = 1.0


def downsample(img: np.ndarray, factor: int) -> np.ndarray:
    """Average ``factor`` x ``factor`` blocks of an RGBA image (anti-aliasing of a supersampled
    render); colours are averaged with alpha weights so the edges do not darken (a block with no
    sphere in it is transparent white)."""
    if factor == 1:
        return img
    h, w = img.shape[0] // factor, img.shape[1] // factor
    out = np.empty((h, w, 4))
    _block_means(np.ascontiguousarray(img), factor, out)
    return out


@njit(cache=True)
def _block_means(img, factor, out):
    """out[i, j] = the alpha-weighted colour mean and the mean alpha of img's block (i, j)."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            weight = 0.0
            red = green = blue = 0.0
            for bi in range(i * factor, (i + 1) * factor):
                for bj in range(j * factor, (j + 1) * factor):
                    alpha = img[bi, bj, 3]
                    weight += alpha
                    red += img[bi, bj, 0] * alpha
                    green += img[bi, bj, 1] * alpha
                    blue += img[bi, bj, 2] * alpha
            if weight > 0.0:
                out[i, j, 0] = red / weight
                out[i, j, 1] = green / weight
                out[i, j, 2] = blue / weight
            else:
                out[i, j, 0] = out[i, j, 1] = out[i, j, 2] = 1.0
            out[i, j, 3] = weight / (factor * factor)
