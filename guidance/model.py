"""The paper's 5-state UAV kinematic model (Eq. 4), its physical limits and a fixed-step RK4.

State and input
---------------
``x = [x, y, z, psi, theta]``: position (m), heading ``psi`` (rad, from the x axis
toward the y axis) and pitch / flight-path angle ``theta`` (rad, positive up).
``u = [phi, eta]``: roll (bank) angle ``phi`` (rad, positive turns left, i.e.
increases ``psi``) and load factor ``eta`` (dimensionless, 1 in steady level flight).

Eq. 4, with constant speed ``V``::

    xdot     = V cos(psi) cos(theta)
    ydot     = V sin(psi) cos(theta)
    zdot     = V sin(theta)
    psidot   = (g / V) tan(phi) eta
    thetadot = (g cos(theta) / V) (eta - 1)

This is the paper's model as printed: the heading rate carries no ``1 / cos(theta)``
(the coordinated-turn model would have one). We keep the paper's form; the guidance
law (:mod:`guidance.law`) inverts exactly this model, so the closed loop does what
the law asks for.

Everything here is a pure function of its arguments (no global state) and is
vectorized over a leading axis of UAVs: ``x`` of shape ``(5,)`` or ``(N, 5)``,
``u`` of shape ``(2,)`` or ``(N, 2)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .kernel import NP, derivative, rk4

__all__ = ["UAVParams", "dynamics", "rk4_step", "simulate_open_loop", "STATE_NAMES", "INPUT_NAMES"]

#: Names of the five states, in order.
STATE_NAMES = ("x", "y", "z", "psi", "theta")
#: Names of the two inputs, in order.
INPUT_NAMES = ("phi", "eta")


def _check(name: str, value: float, *, positive: bool = False, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"UAVParams.{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"UAVParams.{name}: must be finite, got {value!r}")
    if positive and v <= 0:
        raise ValueError(f"UAVParams.{name}: must be > 0, got {v}")
    if lo is not None and v < lo:
        raise ValueError(f"UAVParams.{name}: must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"UAVParams.{name}: must be <= {hi}, got {v}")
    return v


@dataclass(frozen=True, slots=True)
class UAVParams:
    """Speed and physical limits of one UAV (SI units, angles in radians).

    The paper (Section IV) names the limits but gives no values; the defaults are
    those of a small fixed-wing UAV and are documented here so that every number in
    the analysis can be traced.

    Parameters
    ----------
    V : float, m/s
        Constant airspeed (the paper's 12 m/s).
    g : float, m/s^2
        Gravitational acceleration (9.81).
    max_bank : float, rad
        Maximum roll angle ``|phi|`` (default 45 deg).
    eta_min, eta_max : float
        Load factor range (default 0.5 to 2.5). ``eta_min > 0`` keeps the bank
        angle of Eq. 13 defined.
    max_climb : float, rad
        Maximum flight-path angle, climbing (default 40 deg, so the paper's Fig. 3
        segment at 35.3 deg is flyable).
    max_descent : float, rad
        Maximum flight-path angle, descending, as a positive number (default 40 deg).
    pitch_limit_tau : float, s
        Time constant of the flight-path envelope protection: near a climb or
        descent limit the vertical acceleration is limited so that ``theta`` closes
        the gap to the limit no faster than in ``pitch_limit_tau`` seconds, so
        ``theta`` never overshoots the limit (default 0.5 s).

    Raises
    ------
    ValueError
        If a value is not finite or out of its range.

    Examples
    --------
    >>> p = UAVParams()
    >>> round(p.min_turn_radius, 2)
    14.68
    """

    V: float = 12.0
    g: float = 9.81
    max_bank: float = math.radians(45.0)
    eta_min: float = 0.5
    eta_max: float = 2.5
    max_climb: float = math.radians(40.0)
    max_descent: float = math.radians(40.0)
    pitch_limit_tau: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "V", _check("V", self.V, positive=True))
        object.__setattr__(self, "g", _check("g", self.g, positive=True))
        object.__setattr__(self, "max_bank", _check("max_bank", self.max_bank, positive=True, hi=math.radians(89.0)))
        object.__setattr__(self, "eta_min", _check("eta_min", self.eta_min, positive=True))
        object.__setattr__(self, "eta_max", _check("eta_max", self.eta_max, positive=True))
        if self.eta_min >= 1.0 or self.eta_max <= 1.0:
            raise ValueError(
                f"UAVParams: the load factor range [{self.eta_min}, {self.eta_max}] must contain 1 strictly (steady flight)"
            )
        object.__setattr__(self, "max_climb", _check("max_climb", self.max_climb, positive=True, hi=math.radians(85.0)))
        object.__setattr__(self, "max_descent", _check("max_descent", self.max_descent, positive=True, hi=math.radians(85.0)))
        object.__setattr__(self, "pitch_limit_tau", _check("pitch_limit_tau", self.pitch_limit_tau, positive=True))

    @property
    def min_turn_radius(self) -> float:
        """Minimum turn radius in level flight, ``V^2 / (g tan(max_bank))`` (m).

        In level flight ``theta`` is constant, so ``eta = 1`` (Eq. 4, last row) and
        ``psidot = (g / V) tan(phi)``; the radius is ``V / psidot``.
        """
        return self.V**2 / (self.g * math.tan(self.max_bank))

    @property
    def max_turn_rate(self) -> float:
        """Maximum heading rate in level flight, ``g tan(max_bank) / V`` (rad/s)."""
        return self.g * math.tan(self.max_bank) / self.V

    def replace(self, **changes: Any) -> "UAVParams":
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain dict (the form python-control passes as ``params``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _vg(params: UAVParams | Mapping[str, Any] | None) -> tuple[float, float]:
    if params is None:
        return 12.0, 9.81
    if isinstance(params, UAVParams):
        return params.V, params.g
    return float(params.get("V", 12.0)), float(params.get("g", 9.81))


def dynamics(t: float, x: np.ndarray, u: np.ndarray, params: UAVParams | Mapping[str, Any] | None = None) -> np.ndarray:
    """Right-hand side of Eq. 4, ``dx/dt = f(t, x, u)``.

    Written with python-control's signature ``updfcn(t, x, u, params)`` so that
    ``control.nlsys(dynamics, states=5, inputs=2, params=...)`` wraps it directly.

    Parameters
    ----------
    t : float
        Time (unused: the model is time-invariant).
    x : array_like, shape (5,) or (N, 5)
        ``[x, y, z, psi, theta]``.
    u : array_like, shape (2,) or (N, 2)
        ``[phi, eta]``. Not saturated here (see :func:`guidance.law.to_controls`).
    params : UAVParams or dict, optional
        Needs ``V`` and ``g`` (defaults 12 m/s and 9.81 m/s^2).

    Returns
    -------
    ndarray, shape of ``x``
        ``[xdot, ydot, zdot, psidot, thetadot]``.
    """
    V, g = _vg(params)
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    phi = u[..., 0]
    eta = u[..., 1]
    rates = derivative(NP, x[..., 3], x[..., 4], (g / V) * np.tan(phi) * eta, eta, V, g)
    out = np.empty(np.broadcast_shapes(x.shape, u.shape[:-1] + (5,)))
    for i in range(5):
        out[..., i] = rates[i]
    return out


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float, params: UAVParams | Mapping[str, Any] | None = None) -> np.ndarray:
    """One classical Runge-Kutta step of Eq. 4 with ``u`` held constant over the step.

    Parameters
    ----------
    x : array_like, shape (5,) or (N, 5)
    u : array_like, shape (2,) or (N, 2)
        Held constant during the step (zero-order hold, as a flight computer does).
    dt : float, s
        Step (> 0).
    params : UAVParams or dict, optional

    Returns
    -------
    ndarray, shape of ``x``
        The state after ``dt`` seconds (:func:`guidance.kernel.rk4`, the one RK4 of
        the package).

    Raises
    ------
    ValueError
        If ``dt`` is not a positive finite number.
    """
    if not (isinstance(dt, (int, float, np.floating, np.integer)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"rk4_step: dt must be a positive finite number, got {dt!r}")
    V, g = _vg(params)
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    new = rk4(NP, *(x[..., i] for i in range(5)), u[..., 0], u[..., 1], float(dt), V, g)
    out = np.empty(np.broadcast_shapes(x.shape, u.shape[:-1] + (5,)))
    for i in range(5):
        out[..., i] = new[i]
    return out


def simulate_open_loop(
    x0: np.ndarray, controls: np.ndarray, dt: float, params: UAVParams | Mapping[str, Any] | None = None
) -> np.ndarray:
    """Integrate Eq. 4 under a given input sequence (used by tests and examples).

    Parameters
    ----------
    x0 : array_like, shape (5,) or (N, 5)
    controls : array_like, shape (S, 2) or (S, N, 2)
        Input held over each of the ``S`` steps.
    dt : float, s
    params : UAVParams or dict, optional

    Returns
    -------
    ndarray, shape (S + 1,) + x0.shape
        The states at ``t = 0, dt, ..., S dt``.
    """
    x = np.asarray(x0, dtype=float)
    controls = np.asarray(controls, dtype=float)
    out = np.empty((controls.shape[0] + 1,) + x.shape)
    out[0] = x
    for k in range(controls.shape[0]):
        x = rk4_step(x, controls[k], dt, params)
        out[k + 1] = x
    return out
