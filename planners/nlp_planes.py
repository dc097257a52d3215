"""Separating planes between a path's segments and boxes: the obstacle model of the NLP
refinement (:mod:`planners.nlp`).

For each segment and nearby box, :func:`separating_planes` picks a plane that keeps the
segment's end points on one side and the whole box on the other: a box face, an edge plane,
or the plane through the closest points (found by a golden-section search along the
segment); a box cut by several segments gets one shared face plane. The NLP keeps the
waypoints on the free side of these planes, re-chosen between solves.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["separating_planes"]

#: Golden-section steps of the closest-point search along a segment.
_GOLDEN_STEPS = 40

def _support(n: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``max_{x in box} n . x`` for normals (..., 3) and boxes (..., 3)."""
    return np.maximum(n * lo, n * hi).sum(axis=-1)


def separating_planes(
    path: np.ndarray, boxes: np.ndarray, *, fixed_first: bool = True, fixed_last: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best separating plane of every segment of ``path`` against every box.

    Parameters
    ----------
    path : ndarray, shape (K, 3)
    boxes : ndarray, shape (M, 6)
        ``xmin, ymin, zmin, xmax, ymax, zmax`` (already inflated).
    fixed_first, fixed_last : bool
        The first / last point is fixed (start / goal): only planes that already
        have it strictly on their outer side are eligible for the first / last segment.

    Returns
    -------
    normals : ndarray, shape (K - 1, M, 3)
        Unit normals pointing away from the box.
    offsets : ndarray, shape (K - 1, M)
        ``c = max_{x in box} n . x``: the box lies in ``n . x <= c``.
    separation : ndarray, shape (K - 1, M)
        ``min(n . p, n . q) - c``: positive when the plane separates the segment from
        the box (the segment then misses it), negative when the segment cuts the box
        (the least penetrating plane).

    Notes
    -----
    Candidates: the 6 face planes, the planes with normals ``±(q - p) x e_a``
    (through box edges; the separating axis theorem says one of these 12 separates a
    segment and a box that are disjoint) and the plane through the box point closest
    to the segment (maximum margin). The largest ``separation`` wins; a box cut by
    several segments gets one face plane shared by all of them when one is eligible.
    """
    P = np.asarray(path, dtype=float)
    B = np.asarray(boxes, dtype=float).reshape(-1, 6)
    ns, m = P.shape[0] - 1, B.shape[0]
    p = P[:-1, None, :]  # (ns, 1, 3)
    q = P[1:, None, :]
    lo = np.broadcast_to(B[None, :, :3], (ns, m, 3))
    hi = np.broadcast_to(B[None, :, 3:], (ns, m, 3))
    cands_n = _axis_normals((q - p)[:, 0, :], m)
    cands_n.append(_closest_point_normal(p, q, lo, hi))
    N = np.stack(cands_n)  # (C, ns, m, 3)
    off = _support(N, lo[None], hi[None])  # (C, ns, m)
    normals, offsets, seps = _largest_separation(N, off, p, q, fixed_first, fixed_last)
    _share_face_planes(P, N, off, normals, offsets, seps, fixed_first, fixed_last)
    return normals, offsets, seps


def _unit_or_zero(v: np.ndarray) -> np.ndarray:
    """``v`` scaled to unit length along its last axis (0 where its norm is at most 1e-12)."""
    nrm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(nrm > 1e-12, v / np.where(nrm > 0, nrm, 1.0), 0.0)


def _axis_normals(d: np.ndarray, m: int) -> list[np.ndarray]:
    """The separating axis theorem's 12 candidate normals for segment directions ``d`` (ns, 3),
    each broadcast to (ns, m, 3): ``±e_a``, then ``±d x e_a`` (0 when ``d`` is parallel to ``e_a``)."""
    ns = d.shape[0]
    cands_n = []
    eye = np.eye(3)
    for a in range(3):
        for sgn in (1.0, -1.0):
            cands_n.append(np.broadcast_to(sgn * eye[a], (ns, m, 3)))
    for a in range(3):
        c = _unit_or_zero(np.cross(d, eye[a]))  # (ns, 3)
        for sgn in (1.0, -1.0):
            cands_n.append(np.broadcast_to(sgn * c[:, None, :], (ns, m, 3)))
    return cands_n


def _box_dist2(pp: np.ndarray, dd: np.ndarray, lo: np.ndarray, hi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Squared distance between the boxes ``[lo, hi]`` and the segment points ``pp + t dd``."""
    s = pp + t[..., None] * dd
    e = np.maximum(lo - s, 0.0) + np.maximum(s - hi, 0.0)
    return (e * e).sum(axis=-1)


def _golden_bracket(pp: np.ndarray, dd: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bracket ``(a, b)`` of the segment parameter closest to each box after ``_GOLDEN_STEPS``
    golden-section steps (the distance is convex along the segment)."""
    dist2 = functools.partial(_box_dist2, pp, dd, lo, hi)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a0 = np.zeros(pp.shape[:-1])
    b0 = np.ones(pp.shape[:-1])
    x1 = b0 - g * (b0 - a0)
    x2 = a0 + g * (b0 - a0)
    f1, f2 = dist2(x1), dist2(x2)
    for _ in range(_GOLDEN_STEPS):
        left = f1 < f2
        b0 = np.where(left, x2, b0)
        a0 = np.where(left, a0, x1)
        x2n = np.where(left, x1, a0 + g * (b0 - a0))
        x1n = np.where(left, b0 - g * (b0 - a0), x2)
        x1, x2 = x1n, x2n
        f1, f2 = dist2(x1), dist2(x2)
    return a0, b0


def _closest_point_normal(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Unit normals (ns, m, 3) from each box's point closest to the segment ``(p, q)`` to the
    segment's (the maximum-margin plane; 0 where they touch): the best of the segment's
    end points and the middle of the golden-section bracket."""
    ns, m = lo.shape[:2]
    pp = np.broadcast_to(p, (ns, m, 3))
    dd = np.broadcast_to((q - p), (ns, m, 3))
    a0, b0 = _golden_bracket(pp, dd, lo, hi)
    ts = [np.zeros((ns, m)), np.ones((ns, m)), 0.5 * (a0 + b0)]
    f = [_box_dist2(pp, dd, lo, hi, t) for t in ts]
    t_best = np.choose(np.argmin(np.stack(f), axis=0), ts)
    s = pp + t_best[..., None] * dd
    return _unit_or_zero(s - np.clip(s, lo, hi))


def _largest_separation(
    N: np.ndarray, off: np.ndarray, p: np.ndarray, q: np.ndarray, fixed_first: bool, fixed_last: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per (segment, box), the candidate plane (normals ``N`` (C, ns, m, 3), offsets ``off``
    (C, ns, m)) of largest separation among the non-zero normals that have a fixed end point
    strictly outside: its normals, offsets and separations."""
    ns, m = off.shape[1:]
    npp = (N * p[None]).sum(-1)
    nqq = (N * q[None]).sum(-1)
    sep = np.minimum(npp, nqq) - off
    valid = np.linalg.norm(N, axis=-1) > 0.5
    if ns > 0 and fixed_first:
        valid[:, 0] &= npp[:, 0] > off[:, 0]
    if ns > 0 and fixed_last:
        valid[:, -1] &= nqq[:, -1] > off[:, -1]
    sep = np.where(valid, sep, -np.inf)
    best = np.argmax(sep, axis=0)  # (ns, m)
    ii, jj = np.meshgrid(np.arange(ns), np.arange(m), indexing="ij")
    return N[best, ii, jj], off[best, ii, jj], sep[best, ii, jj]


def _share_face_planes(
    P: np.ndarray,
    N: np.ndarray,
    off: np.ndarray,
    normals: np.ndarray,
    offsets: np.ndarray,
    seps: np.ndarray,
    fixed_first: bool,
    fixed_last: bool,
) -> None:
    """Give every box cut by several segments one face plane shared by all of them, in place
    (each segment's own least-penetrating plane may push a shared waypoint two ways)."""
    ns = seps.shape[0]
    for j in np.flatnonzero((seps < 0).sum(axis=0) >= 2):
        ks = np.flatnonzero(seps[:, j] < 0)
        pts = np.concatenate([P[ks], P[ks + 1]])
        fixed = np.zeros(pts.shape[0], dtype=bool)
        fixed[: ks.size] = (ks == 0) & fixed_first
        fixed[ks.size :] = (ks + 1 == ns) & fixed_last
        best_face = _best_face(pts, fixed, N[:, 0, j], off[:, 0, j])
        if best_face >= 0:
            n, c = N[best_face, 0, j], off[best_face, 0, j]
            normals[ks, j] = n
            offsets[ks, j] = c
            seps[ks, j] = [min(P[k] @ n, P[k + 1] @ n) - c for k in ks]


def _best_face(pts: np.ndarray, fixed: np.ndarray, N: np.ndarray, off: np.ndarray) -> int:
    """Index of the face plane (the first 6 rows of ``N``, ``off``) with the largest clearance
    of ``pts`` among those with every ``fixed`` point strictly outside (-1 if none)."""
    best_face, best_val = -1, -math.inf
    for f in range(6):
        val = pts @ N[f] - off[f]
        if np.any(val[fixed] <= 0):
            continue
        if val.min() > best_val:
            best_face, best_val = f, float(val.min())
    return best_face
