"""The paper's pursuit + line-of-sight guidance law in 3D (Eqs. 5-13).

Geometry of one waypoint segment
--------------------------------
The UAV at ``p = (x, y, z)`` flies the segment from waypoint ``A`` (the previous
one, ``W^k``) to ``B`` (the next one, ``W^{k+1}``). The segment has heading
``psi_s = atan2(By - Ay, Bx - Ax)`` and pitch ``theta_s`` (the paper's ``psi_o`` and
``theta_o``), unit direction ``d``, horizontal normal ``n_h = (-sin psi_s, cos psi_s, 0)``
(to the left) and vertical normal ``n_v = (-sin theta_s cos psi_s, -sin theta_s sin psi_s,
cos theta_s)`` (up, in the vertical plane of the segment).

* **Pursuit** (Eq. 5): the desired heading ``psi`` and pitch ``theta`` of Eqs. 8-9 are the
  angles of the line of sight from the UAV to ``B``:
  ``lambda_h = atan2(By - y, Bx - x)``, ``lambda_v = atan2(Bz - z, |B - p|_xy)``.
  The pursuit terms are ``-K1 wrap(psi_1 - lambda_h)`` and ``-K2 (theta_1 - lambda_v)``
  (``psi_1, theta_1`` the UAV's heading and pitch, the heading error wrapped to
  ``(-pi, pi]``). ``K1, K2`` are in m/s^2 per radian.
* **Line of sight** (Eq. 6): ``delta_1`` is the angle at which the UAV is seen from
  ``A`` and ``rho`` its range from ``A``; ``rho sin(delta_1 - psi_o)`` is the signed
  horizontal deviation from the line ``A -> B`` (the paper's ``R_0``), ``e_h = n_h . (p - A)``;
  likewise ``e_v = n_v . (p - A)`` in the vertical plane. We read the printed
  ``R_1 sin(delta_1 - psi_o)`` as *gain times deviation*: ``R1, R2`` are gains in
  m/s^2 per metre (1/s^2) on ``e_h, e_v``. Two reasons: a gain on ``sin(delta_1 - psi_o)``
  alone would fade as the UAV moves away from ``A`` (the same metre off the line
  gives a smaller angle), and the closed loop would then not be time-invariant, so
  steady flight along the segment would not be an equilibrium to linearize about
  (:mod:`guidance.linearize`). To keep the LOS term from overruling the pursuit term
  far from the path, it is bounded smoothly:
  ``LOS_h = K1 chi tanh(R1 e_h / (K1 chi))`` with ``chi = Gains.los_limit`` (rad),
  which has slope ``R1`` at ``e_h = 0`` (so it is the paper's linear term near the
  path) and never asks for more than a ``chi``-radian heading correction.

The combined accelerations (Eqs. 8-9)::

    a_h = -K1 wrap(psi_1 - lambda_h) - LOS_h(e_h)
    a_v = -K2 (theta_1 - lambda_v)   - LOS_v(e_v)

From accelerations to the model's inputs (Eqs. 10-13)
-----------------------------------------------------
Eq. 10 equates the model's heading rate with the rate the horizontal acceleration
asks for, Eq. 11 the pitch rates::

    (g / V) tan(phi) eta      = a_h / (V cos theta)      (10)
    (g cos theta / V)(eta - 1) = a_v / V                  (11)

Eq. 11 alone gives ``eta = 1 + a_v / (g cos theta)`` (the printed Eq. 12 is garbled:
its second line drops the ``1 / (g cos theta)`` and the ``+ 1``). Putting this ``eta``
into Eq. 10 gives ``tan(phi) = a_h / (eta g cos theta)``, i.e. Eq. 13,
``phi = atan(a_h / (eta g cos theta))``. :func:`to_controls` computes ``eta`` first,
clips it to ``[eta_min, eta_max]``, and then computes ``phi`` with the *clipped*
``eta`` (so the heading rate is still the one asked for whenever ``phi`` itself is
not saturated) and clips ``phi`` to ``+-max_bank``. Before that, ``a_v`` is limited by
the flight-path envelope protection (:class:`guidance.model.UAVParams`,
``pitch_limit_tau``) so that ``theta`` stays within ``[-max_descent, max_climb]``.

All functions are vectorized over a leading axis of UAVs and accept gains as
scalars or arrays broadcastable to ``(N,)`` (the tuning sweeps fly many gain sets at
once).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernel
from .kernel import NP
from .model import UAVParams

__all__ = [
    "Gains",
    "wrap_angle",
    "SegmentErrors",
    "segment_errors",
    "pursuit_los_accelerations",
    "to_controls",
    "asked_controls",
    "applied_accelerations",
    "PursuitLOS",
]


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]`` (radians)."""
    return NP.wrap(a)


def _num(name: str, v: Any, *, lo: float = 0.0, strict: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"Gains.{name}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"Gains.{name}: must be finite, got {v!r}")
    if f < lo or (strict and f == lo):
        raise ValueError(f"Gains.{name}: must be {'>' if strict else '>='} {lo}, got {f}")
    return f


@dataclass(frozen=True, slots=True)
class Gains:
    """Gains and settings of the pursuit + LOS law.

    Parameters
    ----------
    K1, K2 : float, m/s^2 per rad
        Pursuit gains on the heading and pitch errors toward the next waypoint
        (Eqs. 8-9; the paper uses K1 = K2 = 10).
    R1, R2 : float, 1/s^2 (m/s^2 per metre)
        LOS gains on the horizontal and vertical deviation from the segment
        (the paper's R1, R2; see the module notes for this reading). The default
        0.5 makes the Fig. 3 case settle in under 8 s, as the paper reports; with
        K = 10 at 12 m/s it gives a damping ratio of about 0.6 in level flight
        (see :mod:`guidance.linearize` and :mod:`guidance.tuning`).
    los_limit : float, rad
        Bound of the LOS term expressed as a heading (pitch) correction: the LOS
        term never exceeds ``K * los_limit`` in magnitude (default 1 rad).
    switch_radius : float or None, m
        Waypoint acceptance radius: the UAV switches to the next waypoint when it is
        within this distance of the current one, or when it passes the plane
        perpendicular to the segment at the waypoint, whichever comes first.
        ``None`` (default) uses the UAV's minimum turn radius.

    Raises
    ------
    ValueError
        On a negative or non-finite gain.
    """

    K1: float = 10.0
    K2: float = 10.0
    R1: float = 0.5
    R2: float = 0.5
    los_limit: float = 1.0
    switch_radius: float | None = None

    def __post_init__(self) -> None:
        for n in ("K1", "K2", "R1", "R2"):
            object.__setattr__(self, n, _num(n, getattr(self, n)))
        object.__setattr__(self, "los_limit", _num("los_limit", self.los_limit, strict=True))
        if self.switch_radius is not None:
            object.__setattr__(self, "switch_radius", _num("switch_radius", self.switch_radius))

    def replace(self, **changes: Any) -> "Gains":
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def acceptance(self, params: UAVParams) -> float:
        """The switch radius in metres for ``params`` (resolves ``None``)."""
        return params.min_turn_radius if self.switch_radius is None else float(self.switch_radius)

    def as_dict(self) -> dict[str, float | None]:
        """The gains as a plain dict (for JSON and tables)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class SegmentErrors:
    """The UAV's state relative to a segment ``A -> B`` (arrays of shape (N,)).

    Attributes
    ----------
    e_h, e_v : horizontal (left +) and vertical (up +) deviation from the line, m
    along : distance along the segment from ``A``, m
    length : segment length, m
    psi_s, theta_s : segment heading and pitch, rad
    lambda_h, lambda_v : heading and pitch of the line of sight UAV -> B, rad
    psi_err, theta_err : ``wrap(psi - psi_s)``, ``theta - theta_s``, rad
    """

    e_h: np.ndarray
    e_v: np.ndarray
    along: np.ndarray
    length: np.ndarray
    psi_s: np.ndarray
    theta_s: np.ndarray
    lambda_h: np.ndarray
    lambda_v: np.ndarray
    psi_err: np.ndarray
    theta_err: np.ndarray


def segment_errors(state: np.ndarray, a: np.ndarray, b: np.ndarray) -> SegmentErrors:
    """Deviations and angles of UAV states relative to segments.

    Parameters
    ----------
    state : array_like, shape (N, 5) or (5,)
    a, b : array_like, shape (N, 3) or (3,)
        Segment start (previous waypoint) and end (next waypoint).

    Returns
    -------
    SegmentErrors
        With arrays of shape (N,) (or 0-d for a single state).

    Notes
    -----
    A segment with no horizontal extent (vertical) has no heading; its heading is
    taken as the UAV's own heading so that the horizontal deviation is zero.
    The arithmetic is :func:`guidance.kernel.segment_frame` and
    :func:`guidance.kernel.line_of_sight`.
    """
    s = np.asarray(state, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    x, y, z, psi, theta = (s[..., i] for i in range(5))
    ends = (a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2])
    e_h, e_v, along, length, psi_s, theta_s = kernel.segment_frame(NP, x, y, z, psi, *ends)
    lam_h, lam_v = kernel.line_of_sight(NP, x, y, z, ends[3], ends[4], ends[5], psi_s)
    return SegmentErrors(
        e_h=e_h,
        e_v=e_v,
        along=along,
        length=length,
        psi_s=psi_s,
        theta_s=theta_s,
        lambda_h=lam_h,
        lambda_v=lam_v,
        psi_err=wrap_angle(psi - psi_s),
        theta_err=theta - theta_s,
    )


def pursuit_los_accelerations(
    state: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    K1: Any = 10.0,
    K2: Any = 10.0,
    R1: Any = 0.5,
    R2: Any = 0.5,
    los_limit: Any = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal and vertical accelerations of Eqs. 8-9 (m/s^2).

    Parameters
    ----------
    state : array_like, shape (N, 5) or (5,)
    a, b : array_like, shape (N, 3) or (3,)
        Previous and next waypoint.
    K1, K2, R1, R2, los_limit : float or array_like broadcastable to (N,)
        See :class:`Gains`.

    Returns
    -------
    a_h, a_v : ndarray, shape (N,)
        ``a_h`` positive turns left (increases ``psi``), ``a_v`` positive pitches up.
        Computed by :func:`guidance.kernel.pursuit_los`.
    """
    s = np.asarray(state, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    g = [np.asarray(v, dtype=float) for v in (K1, K2, R1, R2, los_limit)]
    return kernel.pursuit_los(
        NP, *(s[..., i] for i in range(5)), a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2], *g
    )


def to_controls(
    a_h: np.ndarray, a_v: np.ndarray, theta: np.ndarray, params: UAVParams
) -> tuple[np.ndarray, np.ndarray]:
    """Roll angle and load factor from the accelerations (Eqs. 10-13), saturated.

    Parameters
    ----------
    a_h, a_v : array_like, shape (N,), m/s^2
        Horizontal (positive left) and vertical (positive up) accelerations.
    theta : array_like, shape (N,), rad
        Current pitch.
    params : UAVParams
        Speed and limits.

    Returns
    -------
    phi, eta : ndarray, shape (N,)
        ``eta = clip(1 + a_v' / (g cos theta), eta_min, eta_max)`` with ``a_v'`` the
        envelope-protected vertical acceleration, then
        ``phi = clip(atan2(a_h, eta g cos theta), -max_bank, max_bank)``.
        The derivation from Eqs. 10-11 is in the module docstring; the arithmetic is
        :func:`guidance.kernel.controls`.
    """
    phi, eta, _, _ = kernel.controls(
        NP, np.asarray(a_h, dtype=float), np.asarray(a_v, dtype=float), np.asarray(theta, dtype=float), params
    )
    return phi, eta


def asked_controls(a_h: np.ndarray, a_v: np.ndarray, theta: np.ndarray, params: UAVParams) -> tuple[np.ndarray, np.ndarray]:
    """The bank and load factor the law asks for, before the bank and load-factor clipping.

    Returns
    -------
    phi_cmd, eta_cmd : ndarray
        As :func:`to_controls` computes them on the way (after the envelope protection).
    """
    _, _, phi_cmd, eta_cmd = kernel.controls(
        NP, np.asarray(a_h, dtype=float), np.asarray(a_v, dtype=float), np.asarray(theta, dtype=float), params
    )
    return phi_cmd, eta_cmd


def applied_accelerations(phi: np.ndarray, eta: np.ndarray, theta: np.ndarray, params: UAVParams) -> tuple[np.ndarray, np.ndarray]:
    """The accelerations the saturated inputs actually produce (inverse of Eqs. 10-11).

    Returns
    -------
    a_h, a_v : ndarray
        ``a_h = g eta tan(phi) cos(theta)``, ``a_v = g cos(theta) (eta - 1)`` (m/s^2).
    """
    gc = params.g * np.cos(np.asarray(theta, dtype=float))
    eta = np.asarray(eta, dtype=float)
    return gc * eta * np.tan(np.asarray(phi, dtype=float)), gc * (eta - 1.0)


@dataclass(frozen=True)
class PursuitLOS:
    """The paper's combined law as a law object (see :mod:`guidance.laws` for others).

    A law object maps ``(state, a, b)`` (arrays over UAVs) to the accelerations
    ``(a_h, a_v)``; :class:`guidance.following.PathFollower` turns them into inputs with
    :func:`to_controls`.

    Parameters
    ----------
    gains : Gains
    """

    gains: Gains = dataclasses.field(default_factory=Gains)
    name: str = "pursuit+LOS (paper)"

    def accelerations(self, state: np.ndarray, a: np.ndarray, b: np.ndarray, params: UAVParams) -> tuple[np.ndarray, np.ndarray]:
        """Eqs. 8-9 for states ``(N, 5)`` and segments ``a, b`` of shape ``(N, 3)``."""
        g = self.gains
        return pursuit_los_accelerations(state, a, b, g.K1, g.K2, g.R1, g.R2, g.los_limit)
