"""The paper's path cost, Eq. 1.

.. math::

    C = \\sum_{k=0}^{Q-1} \\left( \\lVert W^k - W^{k+1} \\rVert + k_c V_c^k - k_d V_d^k \\right)

with :math:`V_c^k = \\max(0, z^{k+1} - z^k)` the climb and :math:`V_d^k = \\max(0, z^k - z^{k+1})`
the descent of segment ``k``. Climbing costs extra fuel, descending saves some.

The paper's Algorithm 2 prints ``+ k_d V_d``; Eq. 1 (descent *lowers* the cost) is
the rule implemented here, as the surrounding text ("when the UAV is on the descent
phase, it spends less fuel therefore the segment cost should be reduced") says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CostModel", "path_cost", "path_costs", "breakdown", "path_cost_casadi"]


@dataclass(frozen=True, slots=True)
class CostModel:
    """Gains of Eq. 1.

    Parameters
    ----------
    k_c : float
        Climb gain (cost per metre climbed, on top of the length), >= 0. Paper: 2.
    k_d : float
        Descent gain (cost saved per metre descended), in [0, 1] so that no segment
        has negative cost. Paper: 0.5.

    Raises
    ------
    ValueError
        If a gain is not finite or out of range.
    """

    k_c: float = 2.0
    k_d: float = 0.5

    def __post_init__(self) -> None:
        for name in ("k_c", "k_d"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"CostModel.{name}: expected a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ValueError(f"CostModel.{name}: must be finite, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.k_c < 0:
            raise ValueError(f"CostModel.k_c: must be >= 0, got {self.k_c}")
        if not 0.0 <= self.k_d <= 1.0:
            raise ValueError(f"CostModel.k_d: must be in [0, 1] (a segment may not have negative cost), got {self.k_d}")


def path_cost(path: np.ndarray, cost_model: CostModel | None = None) -> float:
    """Eq. 1 cost of one path, without any collision term.

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
        Start, waypoints, goal.
    cost_model : CostModel, optional
        Defaults to the paper's gains ``k_c = 2``, ``k_d = 0.5``.

    Returns
    -------
    float

    Examples
    --------
    >>> path_cost(np.array([[0, 0, 0], [3, 4, 0], [3, 4, 10]]))
    35.0
    """
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
        raise ValueError(f"path_cost: expected a path of shape (K, 3) with K >= 2, got {p.shape}")
    return float(path_costs(p[None], cost_model)[0])


def path_costs(paths: np.ndarray, cost_model: CostModel | None = None) -> np.ndarray:
    """Eq. 1 cost of a batch of paths, shape (N, K, 3) -> (N,). Pure numpy."""
    cm = cost_model or CostModel()
    p = np.asarray(paths, dtype=float)
    d = np.diff(p, axis=1)
    length = np.sqrt(np.einsum("nki,nki->nk", d, d))
    dz = d[..., 2]
    return (length + cm.k_c * np.maximum(dz, 0.0) - cm.k_d * np.maximum(-dz, 0.0)).sum(axis=1)


def breakdown(path: np.ndarray, cost_model: CostModel | None = None) -> dict[str, float]:
    """The named terms of Eq. 1 for one path, for reports.

    Returns
    -------
    dict
        ``length`` (m), ``climb`` (m), ``descent`` (m), ``climb_cost`` (``k_c * climb``),
        ``descent_credit`` (``k_d * descent``) and ``cost``.
    """
    cm = cost_model or CostModel()
    p = np.asarray(path, dtype=float)
    d = np.diff(p, axis=0)
    length = float(np.sqrt((d * d).sum(axis=1)).sum())
    climb = float(np.maximum(d[:, 2], 0).sum())
    descent = float(np.maximum(-d[:, 2], 0).sum())
    return {
        "length": length,
        "climb": climb,
        "descent": descent,
        "climb_cost": cm.k_c * climb,
        "descent_credit": cm.k_d * descent,
        "cost": length + cm.k_c * climb - cm.k_d * descent,
    }


def path_cost_casadi(path, cost_model: CostModel | None = None, *, abs_dz=None, eps: float = 0.0):
    """Eq. 1 as a CasADi expression, for the NLP (the symbolic twin of :func:`path_cost`).

    Eq. 1 rewritten with ``max(0, dz) = (dz + |dz|) / 2`` and ``max(0, -dz) = (|dz| - dz) / 2``:

    .. math::

        C = \\sum_k \\lVert \\Delta_k \\rVert + \\frac{k_c + k_d}{2} (z_{goal} - z_{start})
            + \\frac{k_c - k_d}{2} \\sum_k |dz_k|

    (the ``dz`` terms telescope). The NLP passes slack variables ``a_k`` as ``abs_dz``
    with the linear constraints ``a_k >= dz_k`` and ``a_k >= -dz_k``: when
    ``k_c > k_d`` the cost grows with every ``a_k``, so at the optimum ``a_k = |dz_k|``
    and the expression *equals* Eq. 1 there (a smooth, convex reformulation of the
    climb/descent split). Without ``abs_dz`` the absolute value is ``sqrt(dz^2 + eps)``
    (``fabs`` when ``eps == 0``), which is what to use when ``k_c < k_d`` (then Eq. 1
    is concave in ``dz`` and a slack would be pushed to infinity).

    Parameters
    ----------
    path : casadi.SX, casadi.MX, casadi.DM or ndarray, shape (K, 3)
        Start, waypoints, goal (symbolic or numeric).
    cost_model : CostModel, optional
        Defaults to the paper's gains.
    abs_dz : casadi expression, shape (K - 1,), optional
        Stand-ins for ``|dz_k|`` (slack variables of the NLP).
    eps : float
        Smoothing inside each square root, in m^2: segment length
        ``sqrt(dx^2 + dy^2 + dz^2 + eps)``. ``eps = 0`` gives Eq. 1 exactly; the NLP
        uses a tiny ``eps`` so that the gradient exists at zero-length segments.

    Returns
    -------
    casadi expression (1 x 1)

    Raises
    ------
    ValueError
        If ``path`` is not (K, 3) with K >= 2, ``abs_dz`` has the wrong length or
        ``eps`` is negative.

    Examples
    --------
    >>> import casadi as ca
    >>> float(path_cost_casadi(ca.DM([[0, 0, 0], [3, 4, 0], [3, 4, 10]])))
    35.0
    """
    import casadi as ca

    cm = cost_model or CostModel()
    if isinstance(path, np.ndarray):
        path = ca.DM(np.asarray(path, dtype=float))
    if path.shape[1] != 3 or path.shape[0] < 2:
        raise ValueError(f"path_cost_casadi: expected a path of shape (K, 3) with K >= 2, got {path.shape}")
    if not (math.isfinite(float(eps)) and eps >= 0):
        raise ValueError(f"path_cost_casadi: eps must be a finite number >= 0, got {eps!r}")
    k = path.shape[0] - 1
    d = path[1:, :] - path[:-1, :]
    sq = ca.sum2(d * d)
    length = ca.sum1(ca.sqrt(sq + eps)) if eps > 0 else ca.sum1(ca.sqrt(sq))
    dz = d[:, 2]
    if abs_dz is None:
        a = ca.sqrt(dz * dz + eps) if eps > 0 else ca.fabs(dz)
    else:
        if abs_dz.numel() != k:
            raise ValueError(f"path_cost_casadi: abs_dz must have {k} entries (one per segment), got {abs_dz.numel()}")
        a = ca.reshape(abs_dz, k, 1)
    rise = path[k, 2] - path[0, 2]
    return length + 0.5 * (cm.k_c + cm.k_d) * rise + 0.5 * (cm.k_c - cm.k_d) * ca.sum1(a)
