"""Other path-following laws, for comparison with the paper's pursuit + LOS law.

Every law here has the same interface as :class:`guidance.law.PursuitLOS`:
``accelerations(state (N, 5), a (N, 3), b (N, 3), params) -> (a_h, a_v)`` (horizontal
positive left, vertical positive up, m/s^2), and is flown by the same
:class:`guidance.following.PathFollower` (same model, saturation, envelope protection,
waypoint switching), so only the law differs. Gains may be arrays of shape (N,).

* :class:`PurePursuit`: the pursuit terms of Eqs. 8-9 alone (``R1 = R2 = 0``).
* :class:`LOSOnly`: the LOS term of Eq. 6 alone (``K1 = K2 = 0``), as printed. It has
  no term on the heading error, so it has no damping: linearized, ``e'' = -R e``,
  an undamped oscillation. It shows why the paper adds the pursuit term.
* :class:`CarrotChasing`: the virtual target ("carrot") is the point ``lookahead``
  metres ahead of the UAV's projection on the segment line; heading and pitch are
  steered toward it with the pursuit gains: ``a_h = K1 wrap(psi_d - psi)``.
  Linearized it is ``e'' = -(K1 / V) e' - (K1 / lookahead) e``, identical to the
  paper's law with ``R = K / lookahead`` (far from the waypoint), so with the default
  ``lookahead = K1 / R1`` the two differ only in their nonlinear behaviour.
* :class:`NLGL`: the nonlinear guidance law of Park, Deyst and How (2004) in the
  form used by ArduPilot's L1 controller. The reference point is where the sphere
  of radius ``L1 = damping * period * V / pi`` around the UAV meets the segment line
  ahead (the projection on the line when the UAV is farther than ``L1``). With
  ``eta`` the angle between the velocity and the line of sight to the reference
  point, the acceleration ``4 damping^2 V^2 / L1 * sin(eta)`` acts perpendicular to
  the velocity, toward the reference point, in the plane they span; its horizontal
  and vertical components are ``a_h`` and ``a_v``; with the reference point behind
  (``eta`` beyond 90 degrees) the full ``4 damping^2 V^2 / L1`` is used, as ArduPilot
  limits ``eta`` to 90 degrees. ``period`` is the natural period of the linearized
  loop (ArduPlane's current defaults are a 17 s period and 0.75 damping; older
  releases used 20 or 25 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .law import Gains, PursuitLOS, segment_errors, wrap_angle
from .model import UAVParams

__all__ = ["PurePursuit", "LOSOnly", "CarrotChasing", "NLGL", "PursuitLOSBatch", "comparison_laws"]


def _frame(state: np.ndarray):
    s = np.asarray(state, dtype=float)
    psi, theta = s[..., 3], s[..., 4]
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
    v = np.stack([ct * cp, ct * sp, st], axis=-1)
    h = np.stack([-sp, cp, np.zeros_like(sp)], axis=-1)
    u = np.stack([-st * cp, -st * sp, ct], axis=-1)
    return v, h, u


def _steer(state: np.ndarray, target: np.ndarray, K1: Any, K2: Any) -> tuple[np.ndarray, np.ndarray]:
    """Pursuit of a point: ``a_h = K1 wrap(lambda_h - psi)``, ``a_v = K2 (lambda_v - theta)``."""
    s = np.asarray(state, dtype=float)
    r = target - s[..., :3]
    lam_h = np.arctan2(r[..., 1], r[..., 0])
    lam_v = np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1]))
    return np.asarray(K1) * wrap_angle(lam_h - s[..., 3]), np.asarray(K2) * (lam_v - s[..., 4])


def _line(a: np.ndarray, b: np.ndarray):
    a = np.asarray(a, dtype=float)
    ab = np.asarray(b, dtype=float) - a
    ln = np.linalg.norm(ab, axis=-1, keepdims=True)
    return a, ab / np.where(ln > 0, ln, 1.0)


@dataclass(frozen=True, eq=False)
class PursuitLOSBatch:
    """The paper's law with gains as arrays (one gain set per UAV), for sweeps.

    Parameters
    ----------
    K1, K2, R1, R2, los_limit : float or ndarray (N,)
        As in :class:`guidance.law.Gains`.
    """

    K1: Any = 10.0
    K2: Any = 10.0
    R1: Any = 0.5
    R2: Any = 0.5
    los_limit: Any = 1.0
    name: str = "pursuit+LOS (paper)"

    def accelerations(self, state, a, b, params: UAVParams):
        """Eqs. 8-9 with per-UAV gains."""
        from .law import pursuit_los_accelerations

        return pursuit_los_accelerations(state, a, b, self.K1, self.K2, self.R1, self.R2, self.los_limit)


@dataclass(frozen=True, eq=False)
class PurePursuit:
    """Pursuit of the next waypoint only (Eq. 5 per channel).

    Parameters
    ----------
    K1, K2 : float or ndarray, m/s^2 per rad
    """

    K1: Any = 10.0
    K2: Any = 10.0
    name: str = "pure pursuit"

    def accelerations(self, state, a, b, params: UAVParams):
        """``-K1 wrap(psi - lambda_h)``, ``-K2 (theta - lambda_v)``."""
        return _steer(state, np.asarray(b, dtype=float), self.K1, self.K2)


@dataclass(frozen=True, eq=False)
class LOSOnly:
    """The LOS term of Eq. 6 alone: ``a_h = -R1 e_h``, ``a_v = -R2 e_v`` (no damping).

    Parameters
    ----------
    R1, R2 : float or ndarray, 1/s^2
    """

    R1: Any = 0.5
    R2: Any = 0.5
    name: str = "LOS only"

    def accelerations(self, state, a, b, params: UAVParams):
        """Accelerations proportional to the deviations from the segment line."""
        err = segment_errors(state, a, b)
        return -np.asarray(self.R1) * err.e_h, -np.asarray(self.R2) * err.e_v


@dataclass(frozen=True, eq=False)
class CarrotChasing:
    """Carrot chasing: steer toward a point ``lookahead`` metres ahead on the segment line.

    Parameters
    ----------
    K1, K2 : float or ndarray, m/s^2 per rad
        Gains on the heading and pitch errors toward the carrot.
    lookahead : float or ndarray, m
        Default 20 m = K1 / R1 of the default :class:`Gains` (same linearization).
    """

    K1: Any = 10.0
    K2: Any = 10.0
    lookahead: Any = 20.0
    name: str = "carrot chasing"

    def accelerations(self, state, a, b, params: UAVParams):
        """Pursuit of the carrot point."""
        a0, d = _line(a, b)
        s = np.asarray(state, dtype=float)
        along = np.einsum("...i,...i->...", s[..., :3] - a0, d)
        carrot = a0 + (along + np.asarray(self.lookahead, dtype=float))[..., None] * d
        return _steer(s, carrot, self.K1, self.K2)


@dataclass(frozen=True, eq=False)
class NLGL:
    """Park-Deyst-How nonlinear guidance (the L1 law), in 3D.

    Parameters
    ----------
    period : float, s
        Natural period of the linearized loop (ArduPlane default 17 s).
    damping : float
        Damping ratio (ArduPlane default 0.75).

    Notes
    -----
    ``L1 = damping * period * V / pi`` and ``|a| = 4 damping^2 V^2 / L1 * sin(eta)``.
    """

    period: Any = 17.0
    damping: Any = 0.75
    name: str = "NLGL (L1)"

    def l1(self, params: UAVParams) -> np.ndarray:
        """The L1 distance in metres."""
        return np.asarray(self.damping) * np.asarray(self.period) * params.V / math.pi

    def accelerations(self, state, a, b, params: UAVParams):
        """The L1 acceleration's horizontal and vertical components."""
        a0, d = _line(a, b)
        s = np.asarray(state, dtype=float)
        p = s[..., :3]
        r = p - a0
        along = np.einsum("...i,...i->...", r, d)
        perp2 = np.maximum(np.einsum("...i,...i->...", r, r) - along**2, 0.0)
        L1 = self.l1(params)
        ahead = np.sqrt(np.maximum(L1**2 - perp2, 0.0))
        ref = a0 + (along + ahead)[..., None] * d
        los = ref - p
        ln = np.linalg.norm(los, axis=-1, keepdims=True)
        los = los / np.where(ln > 0, ln, 1.0)
        v, h, u = _frame(s)
        along_v = np.einsum("...i,...i->...", los, v)
        perp = los - along_v[..., None] * v  # |perp| = sin(eta)
        # reference point behind (eta beyond 90 deg): full acceleration, as ArduPilot's
        # constraint of eta to +-90 deg; straight behind, turn left
        pn = np.linalg.norm(perp, axis=-1, keepdims=True)
        unit = np.where(pn > 1e-12, perp / np.where(pn > 1e-12, pn, 1.0), h)
        perp = np.where((along_v < 0)[..., None], unit, perp)
        k = 4.0 * np.asarray(self.damping) ** 2 * params.V**2 / L1
        acc = np.asarray(k)[..., None] * perp
        return np.einsum("...i,...i->...", acc, h), np.einsum("...i,...i->...", acc, u)


def comparison_laws(gains: Gains = Gains(), params: UAVParams = UAVParams()) -> list[Any]:
    """The laws of the comparison table, tuned alike where the laws allow it.

    The paper's law with ``gains``; pure pursuit and LOS alone with the same gains;
    carrot chasing with the same ``K`` and ``lookahead = K1 / R1`` (identical
    linearization); NLGL with its period matched to the paper law's natural period
    ``2 pi / sqrt(R1)`` (far from the waypoint) and damping 0.75; and NLGL with
    ArduPlane's defaults (17 s, 0.75).
    """
    laws: list[Any] = [
        PursuitLOS(gains),
        PurePursuit(gains.K1, gains.K2),
        LOSOnly(gains.R1, gains.R2),
        CarrotChasing(gains.K1, gains.K2, gains.K1 / gains.R1 if gains.R1 > 0 else 1e9),
    ]
    if gains.R1 > 0:
        t = 2.0 * math.pi / math.sqrt(gains.R1)
        laws.append(NLGL(period=t, damping=0.75, name=f"NLGL (L1, period {t:.1f} s)"))
    laws.append(NLGL(period=17.0, damping=0.75, name="NLGL (L1, ArduPlane 17 s)"))
    return laws
