"""Where to spot-check a labelled chart: grid points far from every boundary, spread over each region."""

from __future__ import annotations

import numpy as np

__all__ = ["boundary_distance", "edge_mask", "farthest_points"]


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point ``p`` (k, 2) to the nearest segment ``a[s] -> b[s]`` (s, 2)."""
    out = np.full(len(p), np.inf)
    ab = b - a
    ll = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    for lo in range(0, len(a), 512):          # chunks keep the (k, 512) work arrays small
        sa, sab, sl = a[lo:lo + 512], ab[lo:lo + 512], ll[lo:lo + 512]
        t = np.clip(((p[:, None, :] - sa[None]) * sab[None]).sum(-1) / sl[None], 0.0, 1.0)
        d = np.hypot(*np.moveaxis(p[:, None, :] - sa[None] - t[..., None] * sab[None], -1, 0))
        out = np.minimum(out, d.min(axis=1))
    return out


def boundary_distance(chart) -> np.ndarray:
    """Distance of every grid point to the nearest Hopf or fold curve or grid point of another region.

    Distances are in box units (each axis scaled to ``[0, 1]`` over the grid).

    Parameters
    ----------
    chart : DangerChart
        Uses ``gx``, ``gy``, ``regions``, ``hopf_curves`` and ``fold_curves``
        (each with arrays ``x``, ``y``; non-finite entries split a curve).

    Returns
    -------
    ndarray, shape (len(gy), len(gx))
    """
    gx, gy = np.asarray(chart.gx, float), np.asarray(chart.gy, float)
    sx, sy = gx[-1] - gx[0], gy[-1] - gy[0]
    X, Y = np.meshgrid((gx - gx[0]) / sx, (gy - gy[0]) / sy)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    a, b = [], []
    for c in list(chart.hopf_curves) + list(chart.fold_curves):
        q = np.column_stack([(np.asarray(c.x, float) - gx[0]) / sx, (np.asarray(c.y, float) - gy[0]) / sy])
        ok = np.all(np.isfinite(q), axis=1)
        seg = ok[:-1] & ok[1:]
        a.append(q[:-1][seg])
        b.append(q[1:][seg])
        a.append(q[ok])                      # isolated points count as zero-length segments
        b.append(q[ok])
    d = _segment_distance(pts, np.concatenate(a), np.concatenate(b)) if a and sum(map(len, a)) else \
        np.full(len(pts), np.inf)
    reg = np.asarray(chart.regions).ravel()
    for code in np.unique(reg):
        mine, other = reg == code, reg != code
        if other.any():
            dd = np.hypot(pts[mine, None, 0] - pts[None, other, 0], pts[mine, None, 1] - pts[None, other, 1])
            d[mine] = np.minimum(d[mine], dd.min(axis=1))
    return d.reshape(len(gy), len(gx))


def farthest_points(margin: np.ndarray, mask: np.ndarray, n: int,
                    spread: bool = False) -> list[tuple[int, int]]:
    """Up to ``n`` grid indices ``(j, i)`` of ``mask``, by greedy farthest-point sampling.

    The first point has the largest ``margin``; each next one maximises the
    smaller of its margin and its distance (box units) to the points already
    chosen, or with ``spread`` that distance alone (for a band of nearly equal
    margins).  Ties go to the first in row-major order, so the choice is
    deterministic.
    """
    ny, nx = mask.shape
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return []
    xs, ys = cols / max(nx - 1, 1), rows / max(ny - 1, 1)
    score = margin[rows, cols].astype(float).copy()
    chosen: list[tuple[int, int]] = []
    for _ in range(min(n, len(rows))):
        k = int(np.argmax(score))
        chosen.append((int(rows[k]), int(cols[k])))
        d = np.hypot(xs - xs[k], ys - ys[k])
        score = d if spread and len(chosen) == 1 else np.minimum(score, d)
        score[k] = -np.inf
    return chosen


def edge_mask(margin: np.ndarray, mask: np.ndarray, lo: float = 0.5, hi: float = 1.5) -> np.ndarray:
    """Points of ``mask`` whose margin lies between ``lo`` and ``hi`` grid steps from a boundary.

    The band just outside a region boundary: where a region drawn too small
    (a misplaced or missing fold curve) would show.  One grid step is the
    larger of the two axis steps in box units.
    """
    ny, nx = mask.shape
    step = max(1 / max(nx - 1, 1), 1 / max(ny - 1, 1))
    return mask & (margin >= lo * step) & (margin <= hi * step)
