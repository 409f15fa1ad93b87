"""Spheres drawn to scale: orthographic projection, rasterised with a depth buffer, Lambert-shaded.

Each element is a sphere of centre c and radius r.  Seen along the view direction v (unit, from
the scene to the viewer) with screen axes (e_u, e_w), it covers the disc |p - (c.e_u, c.e_w)| < r
exactly (orthographic projection keeps sizes), and the pixel at distance rho from the disc centre
sees the sphere's surface at depth c.v + sqrt(r^2 - rho^2), with surface normal
n = (du / r, dw / r, sqrt(1 - rho^2 / r^2)).  The colour is the element's colour times
``ambient + diffuse * max(n.L, 0)`` (Lambert's cosine law) plus a small Blinn-Phong highlight, and
the nearest surface wins at each pixel.  Everything is numpy over (elements x stencil pixels), in
chunks, so 24,000 elements take a second or two.
"""
from __future__ import annotations

import numpy as np

LIGHT = np.array([-0.45, 0.55, 0.70])  # screen coordinates: left, up, towards the viewer
TILE = 8  # pixels per side of a culling tile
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
                   pixel: float, chunk: int = 512) -> np.ndarray:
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
    r = np.broadcast_to(np.asarray(radius, float), (n,))
    u0, u1, w0, w1 = extent
    wid = int(np.ceil((u1 - u0) / pixel))
    hei = int(np.ceil((w1 - w0) / pixel))
    img = np.zeros((hei * wid, 4))
    if n == 0:
        return img.reshape(hei, wid, 4)
    p = x @ basis.T  # (u, w, depth)
    cu = (p[:, 0] - u0) / pixel  # continuous pixel coordinates of the centres
    cw = (w1 - p[:, 1]) / pixel
    rp = r / pixel
    half = int(np.ceil(rp.max())) + 1
    off = np.arange(-half, half + 1)
    du, dw = (a.ravel() for a in np.meshgrid(off, off))
    zbuf = np.full(hei * wid, -np.inf)
    light = LIGHT / np.linalg.norm(LIGHT)
    halfway = light + np.array([0.0, 0.0, 1.0])
    halfway /= np.linalg.norm(halfway)
    front = np.argsort(-(p[:, 2] + r))  # front to back: hidden spheres are culled early
    p, cu, cw, rp, r = p[front], cu[front], cw[front], rp[front], r[front]
    rgb = np.asarray(rgb)[front]
    tile = TILE
    th, tw = -(-hei // tile), -(-wid // tile)
    for s in range(0, n, chunk):
        if s:  # cull spheres hidden everywhere in their bounding box: per-tile nearest-miss depth
            zt = np.full((th * tile, tw * tile), np.inf)
            zt[:hei, :wid] = zbuf.reshape(hei, wid)
            tmin = zt.reshape(th, tile, tw, tile).min(axis=(1, 3))
            idx = np.arange(s, min(s + chunk, n))
            t0u = np.clip(((cu[idx] - rp[idx]) // tile).astype(int), 0, tw - 1)
            t1u = np.clip(((cu[idx] + rp[idx]) // tile).astype(int), 0, tw - 1)
            t0w = np.clip(((cw[idx] - rp[idx]) // tile).astype(int), 0, th - 1)
            t1w = np.clip(((cw[idx] + rp[idx]) // tile).astype(int), 0, th - 1)
            span = int(max((t1u - t0u).max(), (t1w - t0w).max())) + 1
            front_depth = p[idx, 2] + r[idx]
            visible = np.zeros(len(idx), bool)
            for a_ in range(span):
                for b_ in range(span):
                    tu = np.minimum(t0u + a_, t1u)
                    tv = np.minimum(t0w + b_, t1w)
                    visible |= tmin[tv, tu] < front_depth
            idx = idx[visible]
        else:
            idx = np.arange(0, min(chunk, n))
        if not len(idx):
            continue
        sl = idx
        iu = np.floor(cu[sl])[:, None] + du[None, :]
        iw = np.floor(cw[sl])[:, None] + dw[None, :]
        a = (iu + 0.5 - cu[sl, None]) / rp[sl, None]  # offset / r, screen right
        b = -(iw + 0.5 - cw[sl, None]) / rp[sl, None]  # offset / r, screen up
        rho2 = a * a + b * b
        inside = (rho2 < 1.0) & (iu >= 0) & (iu < wid) & (iw >= 0) & (iw < hei)
        k, j = np.nonzero(inside)
        pix = (iw[k, j] * wid + iu[k, j]).astype(np.int64)
        seen = zbuf[pix] < p[sl, 2][k] + r[sl][k]  # not behind what is drawn already
        k, j, pix = k[seen], j[seen], pix[seen]
        if not len(k):
            continue
        a, b = a[k, j], b[k, j]
        c = np.sqrt(1.0 - rho2[k, j])
        depth = p[sl, 2][k] + r[sl][k] * c
        # the nearest candidate per pixel: sort by (pixel, depth), keep the last of each pixel
        order = np.lexsort((depth, pix))
        pix_o = pix[order]
        last = np.r_[pix_o[1:] != pix_o[:-1], True]
        pick = order[last]
        pix, depth = pix[pick], depth[pick]
        nearer = depth > zbuf[pix]
        pick, pix, depth = pick[nearer], pix[nearer], depth[nearer]
        zbuf[pix] = depth
        nx, ny, nz = a[pick], b[pick], c[pick]
        lam = np.clip(nx * light[0] + ny * light[1] + nz * light[2], 0.0, None)
        spec = SPECULAR * np.clip(nx * halfway[0] + ny * halfway[1] + nz * halfway[2], 0.0,
                                  None) ** SHININESS
        col = rgb[sl][k[pick]] * (AMBIENT + DIFFUSE * lam)[:, None] + spec[:, None]
        img[pix, :3] = np.clip(col, 0.0, 1.0)
        img[pix, 3] = 1.0
    return img.reshape(hei, wid, 4)


def downsample(img: np.ndarray, factor: int) -> np.ndarray:
    """Average ``factor`` x ``factor`` blocks of an RGBA image (anti-aliasing of a supersampled
    render); colours are averaged with alpha weights so the edges do not darken."""
    if factor == 1:
        return img
    h, w = (img.shape[0] // factor) * factor, (img.shape[1] // factor) * factor
    blocks = img[:h, :w].reshape(h // factor, factor, w // factor, factor, 4)
    alpha = blocks[..., 3].mean(axis=(1, 3))
    rgb = (blocks[..., :3] * blocks[..., 3:]).sum(axis=(1, 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        rgb = rgb / (blocks[..., 3].sum(axis=(1, 3))[..., None])
    rgb = np.nan_to_num(rgb, nan=1.0)
    return np.concatenate([rgb, alpha[..., None]], axis=2)
