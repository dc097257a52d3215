"""The guidance arithmetic, written once, for one UAV (floats) or a batch (numpy arrays).

Every function here takes a math namespace ``xp`` first:

* :data:`PY` evaluates with the :mod:`math` module on Python floats. It is the
  follower of one UAV (:class:`guidance.following.PathFollower`, the mission's step),
  where numpy's per-call overhead would cost about 20 times the arithmetic;
* :data:`NP` evaluates with numpy ufuncs on arrays of shape ``(N,)`` (or 0-d): the batch
  simulations of the tuning sweeps, :func:`guidance.law.pursuit_los_accelerations`,
  :func:`guidance.law.to_controls`, :func:`guidance.model.rk4_step` and the
  python-control linearization.

The two evaluate the same expressions in the same order, so they differ only where
numpy's and the C library's elementary functions round differently (last bits).
States are passed as components (``x, y, z, psi, theta``) so that one expression
serves both. The model (Eq. 4), the paper's law (Eqs. 5-9), the conversion to inputs
(Eqs. 10-13) and the RK4 step live here and nowhere else; the modules around them
(:mod:`guidance.law`, :mod:`guidance.model`, :mod:`guidance.tracking`) document them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "PY",
    "NP",
    "segment_frame",
    "line_of_sight",
    "bounded",
    "feedback",
    "pursuit_los",
    "controls",
    "derivative",
    "rk4",
    "passed_waypoint",
]

_TWO_PI = 2.0 * math.pi


class _Py:
    """The math namespace on Python floats."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    tan = staticmethod(math.tan)
    tanh = staticmethod(math.tanh)
    atan2 = staticmethod(math.atan2)
    hypot = staticmethod(math.hypot)
    sqrt = staticmethod(math.sqrt)
    abs = staticmethod(abs)

    @staticmethod
    def where(cond: bool, a: float, b: float) -> float:
        return a if cond else b

    @staticmethod
    def clip(v: float, lo: float, hi: float) -> float:
        return min(max(v, lo), hi)

    @staticmethod
    def wrap(a: float) -> float:
        """``a`` wrapped to ``(-pi, pi]``."""
        return math.pi - math.fmod(math.fmod(math.pi - a, _TWO_PI) + _TWO_PI, _TWO_PI)


class _Np:
    """The math namespace on numpy arrays."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    tan = staticmethod(np.tan)
    tanh = staticmethod(np.tanh)
    atan2 = staticmethod(np.arctan2)
    hypot = staticmethod(np.hypot)
    sqrt = staticmethod(np.sqrt)
    abs = staticmethod(np.abs)
    where = staticmethod(np.where)
    clip = staticmethod(np.clip)

    @staticmethod
    def wrap(a: Any) -> np.ndarray:
        """``a`` wrapped to ``(-pi, pi]``."""
        return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), _TWO_PI)


#: Python floats (one UAV).
PY = _Py()
#: numpy arrays (a batch).
NP = _Np()


def segment_frame(xp: Any, x, y, z, psi, ax, ay, az, bx, by, bz):
    """Deviations of the UAV at ``(x, y, z)`` from the line ``A -> B`` (:class:`guidance.law.SegmentErrors`).

    Returns
    -------
    e_h, e_v, along, length, psi_s, theta_s
        Horizontal (left +) and vertical (up +) deviation, distance along the segment,
        its length, heading and pitch (a segment with no horizontal extent takes the
        UAV's heading ``psi``).
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    hor = xp.hypot(abx, aby)
    length = xp.sqrt(hor * hor + abz * abz)
    psi_s = xp.where(hor > 1e-9, xp.atan2(aby, abx), psi)
    theta_s = xp.atan2(abz, hor)
    cps, sps, cts, sts = xp.cos(psi_s), xp.sin(psi_s), xp.cos(theta_s), xp.sin(theta_s)
    rx, ry, rz = x - ax, y - ay, z - az
    along = (rx * cps + ry * sps) * cts + rz * sts
    e_h = -rx * sps + ry * cps
    e_v = -(rx * cps + ry * sps) * sts + rz * cts
    return e_h, e_v, along, length, psi_s, theta_s


def line_of_sight(xp: Any, x, y, z, bx, by, bz, psi_s):
    """Heading and pitch of the line of sight from the UAV to ``B`` (``psi_s`` when above it)."""
    bpx, bpy, bpz = bx - x, by - y, bz - z
    bh = xp.hypot(bpx, bpy)
    return xp.where(bh > 1e-9, xp.atan2(bpy, bpx), psi_s), xp.atan2(bpz, bh)


def bounded(xp: Any, k_gain, chi, r, e):
    """The bounded LOS term ``K chi tanh(R e / (K chi))`` (slope R at 0); ``R e`` when ``K chi = 0``."""
    k = k_gain * chi
    return xp.where(k > 0, k * xp.tanh(r * e / xp.where(k > 0, k, 1.0)), r * e)


def feedback(xp: Any, psi_err, theta_err, e_h, e_v, K1, K2, R1, R2, chi):
    """The law's feedback: ``a_h = -K1 psi_err - LOS_h(e_h)``, ``a_v = -K2 theta_err - LOS_v(e_v)`` (m/s^2).

    With the angle errors taken to the line of sight to the next waypoint it is the
    paper's pursuit + LOS law (Eqs. 8-9, :func:`pursuit_los`); with the errors taken
    to the tangent of a rounded path it is the feedback part of the tracker
    (:mod:`guidance.tracking`).
    """
    a_h = -K1 * psi_err - bounded(xp, K1, chi, R1, e_h)
    a_v = -K2 * theta_err - bounded(xp, K2, chi, R2, e_v)
    return a_h, a_v


def pursuit_los(xp: Any, x, y, z, psi, theta, ax, ay, az, bx, by, bz, K1, K2, R1, R2, chi):
    """The paper's law (Eqs. 8-9) on segment ``A -> B``: ``(a_h, a_v)`` in m/s^2."""
    e_h, e_v, _, _, psi_s, _ = segment_frame(xp, x, y, z, psi, ax, ay, az, bx, by, bz)
    lam_h, lam_v = line_of_sight(xp, x, y, z, bx, by, bz, psi_s)
    return feedback(xp, xp.wrap(psi - lam_h), theta - lam_v, e_h, e_v, K1, K2, R1, R2, chi)


def controls(xp: Any, a_h, a_v, theta, p):
    """Accelerations to inputs (Eqs. 10-13) with the vehicle's limits (:func:`guidance.law.to_controls`).

    Returns
    -------
    phi, eta
        The applied, saturated inputs.
    phi_cmd, eta_cmd
        The bank and load factor asked for before the bank and load-factor clipping
        (after the flight-path envelope protection, part of the vehicle).
    """
    V, tau = p.V, p.pitch_limit_tau
    a_v = xp.clip(a_v, V * (-p.max_descent - theta) / tau, V * (p.max_climb - theta) / tau)
    gc = p.g * xp.cos(theta)
    eta_cmd = 1.0 + a_v / gc
    eta = xp.clip(eta_cmd, p.eta_min, p.eta_max)
    phi_cmd = xp.atan2(a_h, eta * gc)
    return xp.clip(phi_cmd, -p.max_bank, p.max_bank), eta, phi_cmd, eta_cmd


def derivative(xp: Any, psi, theta, rate, eta, V, g):
    """Eq. 4 with the heading rate ``rate = (g / V) tan(phi) eta`` given: the five state rates."""
    ct = xp.cos(theta)
    return V * xp.cos(psi) * ct, V * xp.sin(psi) * ct, V * xp.sin(theta), rate, (g * ct / V) * (eta - 1.0)


def rk4(xp: Any, x, y, z, psi, theta, phi, eta, dt: float, V: float, g: float):
    """One classical RK4 step of Eq. 4 with ``(phi, eta)`` held; returns the five new components.

    The rates depend on ``psi`` and ``theta`` only, so the intermediate positions are
    not formed.
    """
    rate = (g / V) * xp.tan(phi) * eta
    h = 0.5 * dt
    k1 = derivative(xp, psi, theta, rate, eta, V, g)
    k2 = derivative(xp, psi + h * k1[3], theta + h * k1[4], rate, eta, V, g)
    k3 = derivative(xp, psi + h * k2[3], theta + h * k2[4], rate, eta, V, g)
    k4 = derivative(xp, psi + dt * k3[3], theta + dt * k3[4], rate, eta, V, g)
    c = dt / 6.0
    s = (x, y, z, psi, theta)
    return tuple(s[i] + c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(5))


def passed_waypoint(xp: Any, x, y, z, ax, ay, az, bx, by, bz, radius):
    """The polyline switching rule: within ``radius`` of ``B``, past the plane through ``B``, or a zero-length segment."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    length = xp.sqrt(abx * abx + aby * aby + abz * abz)
    along = ((x - ax) * abx + (y - ay) * aby + (z - az) * abz) / xp.where(length > 1e-9, length, 1.0)
    dx, dy, dz = x - bx, y - by, z - bz
    dist = xp.sqrt(dx * dx + dy * dy + dz * dz)
    return (dist <= radius) | (along >= length) | (length <= 1e-9)
