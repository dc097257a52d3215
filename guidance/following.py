"""Path following: fly a waypoint polyline with a guidance law on the 5-state model.

Waypoint switching
------------------
The UAV flies toward waypoint ``index`` along the segment from waypoint ``index - 1``.
It switches to the next waypoint as soon as either

* it is within the acceptance radius (:attr:`Gains.switch_radius`, by default the
  minimum turn radius) of the current waypoint, or
* it has passed the plane through the waypoint perpendicular to the segment
  (its distance along the segment from its start is at least the segment length).

The second rule means a UAV that misses the acceptance sphere (after a sharp
corner, say) never turns back for it. Zero-length segments (repeated waypoints)
are skipped. The path is done (:attr:`PathFollower.done`) when the last waypoint
is switched past; the state is then no longer advanced.

Stepping API
------------
:class:`PathFollower` advances one UAV by one fixed step at a time and can be given
a new path mid-flight (:meth:`PathFollower.set_path`), which is what the multi-UAV
mission simulation needs. :func:`follow` is a loop over :meth:`PathFollower.step`.
:func:`simulate_batch` flies many UAVs (same number of waypoints each) in lock-step
with one vectorized law call per step; the tuning sweeps use it.

The control is computed at the start of each step and held for the step
(zero-order hold), then the state is advanced with RK4 (:func:`guidance.model.rk4_step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pandas as pd

from .law import Gains, PursuitLOS, segment_errors, to_controls
from .model import UAVParams, rk4_step

__all__ = [
    "Law",
    "Trajectory",
    "PathFollower",
    "follow",
    "simulate_batch",
    "BatchResult",
    "polyline_distance",
    "path_deviation",
    "as_waypoints",
]


class Law(Protocol):
    """A guidance law: ``accelerations(state (N, 5), a (N, 3), b (N, 3), params) -> (a_h, a_v)``.

    ``a`` and ``b`` are the previous and next waypoints of each UAV; the result is the
    horizontal (left +) and vertical (up +) acceleration in m/s^2, turned into
    ``(phi, eta)`` by :func:`guidance.law.to_controls`.
    """

    name: str

    def accelerations(self, state: np.ndarray, a: np.ndarray, b: np.ndarray, params: UAVParams) -> tuple[np.ndarray, np.ndarray]:
        """Horizontal and vertical accelerations (m/s^2), arrays of shape (N,)."""
        ...


def as_waypoints(waypoints: Any, name: str = "waypoints") -> np.ndarray:
    """Validate a waypoint polyline: finite, shape (K, 3) with K >= 2; returns a float copy.

    Raises
    ------
    ValueError
        With a clear message on a malformed polyline.
    """
    try:
        w = np.array(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected an array of shape (K, 3), got {waypoints!r}") from exc
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise ValueError(f"{name}: expected shape (K, 3) with K >= 2, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name}: coordinates must be finite")
    return w


def _check_dt(dt: Any) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    return float(dt)


def _switch(p_state: np.ndarray, index: np.ndarray, done: np.ndarray, wps: np.ndarray, radius: np.ndarray) -> None:
    """Advance ``index``/``done`` in place by the switching rule (vectorized)."""
    n, k = wps.shape[0], wps.shape[1]
    rows = np.arange(n)
    for _ in range(k):
        a = wps[rows, index - 1]
        b = wps[rows, index]
        ab = b - a
        length = np.sqrt(np.einsum("ij,ij->i", ab, ab))
        along = np.einsum("ij,ij->i", p_state[:, :3] - a, ab) / np.where(length > 1e-9, length, 1.0)
        dist = np.linalg.norm(p_state[:, :3] - b, axis=1)
        reached = ~done & ((dist <= radius) | (along >= length) | (length <= 1e-9))
        if not reached.any():
            return
        last = reached & (index >= k - 1)
        done |= last
        index[reached & ~last] += 1


def _controls(law: Law, state: np.ndarray, index: np.ndarray, wps: np.ndarray, params: UAVParams):
    rows = np.arange(state.shape[0])
    a = wps[rows, index - 1]
    b = wps[rows, index]
    a_h, a_v = law.accelerations(state, a, b, params)
    a_h = np.broadcast_to(np.asarray(a_h, dtype=float), (state.shape[0],))
    a_v = np.broadcast_to(np.asarray(a_v, dtype=float), (state.shape[0],))
    phi, eta = to_controls(a_h, a_v, state[:, 4], params)
    return np.stack([phi, eta], axis=1), np.stack([a_h, a_v], axis=1)


# -- scalar fast path for one UAV flown by the paper's law (same arithmetic as the vectorized
#    functions of guidance.law / guidance.model, without numpy's per-call overhead; the tests
#    check that both paths give the same trajectory) ------------------------------------------
_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return math.pi - math.fmod(math.fmod(math.pi - a, _TWO_PI) + _TWO_PI, _TWO_PI)


def _frame_scalar(s, a, b):
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    hor = math.hypot(abx, aby)
    psi_s = math.atan2(aby, abx) if hor > 1e-9 else s[3]
    theta_s = math.atan2(abz, hor)
    cps, sps, cts, sts = math.cos(psi_s), math.sin(psi_s), math.cos(theta_s), math.sin(theta_s)
    rx, ry, rz = s[0] - a[0], s[1] - a[1], s[2] - a[2]
    along = (rx * cps + ry * sps) * cts + rz * sts
    e_h = -rx * sps + ry * cps
    e_v = -(rx * cps + ry * sps) * sts + rz * cts
    return along, math.sqrt(hor * hor + abz * abz), e_h, e_v, psi_s


def _bounded_scalar(k_gain: float, chi: float, r: float, e: float) -> float:
    k = k_gain * chi
    return k * math.tanh(r * e / k) if k > 0 else r * e


def _pursuit_los_scalar(s, a, b, g: Gains) -> tuple[float, float]:
    _, _, e_h, e_v, psi_s = _frame_scalar(s, a, b)
    bpx, bpy, bpz = b[0] - s[0], b[1] - s[1], b[2] - s[2]
    bh = math.hypot(bpx, bpy)
    lam_h = math.atan2(bpy, bpx) if bh > 1e-9 else psi_s
    lam_v = math.atan2(bpz, bh)
    a_h = -g.K1 * _wrap(s[3] - lam_h) - _bounded_scalar(g.K1, g.los_limit, g.R1, e_h)
    a_v = -g.K2 * (s[4] - lam_v) - _bounded_scalar(g.K2, g.los_limit, g.R2, e_v)
    return a_h, a_v


def _to_controls_scalar(a_h: float, a_v: float, theta: float, p: UAVParams) -> tuple[float, float]:
    hi = p.V * (p.max_climb - theta) / p.pitch_limit_tau
    lo = p.V * (-p.max_descent - theta) / p.pitch_limit_tau
    a_v = min(max(a_v, lo), hi)
    gc = p.g * math.cos(theta)
    eta = min(max(1.0 + a_v / gc, p.eta_min), p.eta_max)
    phi = min(max(math.atan2(a_h, eta * gc), -p.max_bank), p.max_bank)
    return phi, eta


def _rk4_scalar(s, phi: float, eta: float, dt: float, p: UAVParams):
    V, g = p.V, p.g
    rate = (g / V) * math.tan(phi) * eta

    def f(x):
        ct = math.cos(x[4])
        return (V * math.cos(x[3]) * ct, V * math.sin(x[3]) * ct, V * math.sin(x[4]), rate, (g * ct / V) * (eta - 1.0))

    k1 = f(s)
    k2 = f([s[i] + 0.5 * dt * k1[i] for i in range(5)])
    k3 = f([s[i] + 0.5 * dt * k2[i] for i in range(5)])
    k4 = f([s[i] + dt * k3[i] for i in range(5)])
    return [s[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(5)]


def _switch_scalar(s, index: int, wps, radius: float) -> tuple[int, bool]:
    k = len(wps)
    for _ in range(k):
        a, b = wps[index - 1], wps[index]
        abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        length = math.sqrt(abx * abx + aby * aby + abz * abz)
        along = ((s[0] - a[0]) * abx + (s[1] - a[1]) * aby + (s[2] - a[2]) * abz) / (length if length > 1e-9 else 1.0)
        dist = math.sqrt((s[0] - b[0]) ** 2 + (s[1] - b[1]) ** 2 + (s[2] - b[2]) ** 2)
        if not (dist <= radius or along >= length or length <= 1e-9):
            return index, False
        if index >= k - 1:
            return index, True
        index += 1
    return index, False


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A flown trajectory sampled every ``dt``.

    Attributes
    ----------
    t : ndarray (n,), s
    states : ndarray (n, 5)
        ``[x, y, z, psi, theta]``.
    controls : ndarray (n, 2)
        ``[phi, eta]`` applied from ``t[i]`` to ``t[i + 1]`` (the last row repeats the
        last applied input).
    accelerations : ndarray (n, 2)
        The law's commanded ``[a_h, a_v]`` (before saturation), m/s^2.
    index : ndarray of int (n,)
        Waypoint being flown to at each sample.
    waypoints : ndarray (K, 3)
    reached : bool
        Whether the last waypoint was reached before the time limit.
    law : str
        Name of the law that flew it.
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    accelerations: np.ndarray
    index: np.ndarray
    waypoints: np.ndarray
    reached: bool
    law: str = "pursuit+LOS (paper)"

    @property
    def positions(self) -> np.ndarray:
        """Positions, shape (n, 3)."""
        return self.states[:, :3]

    @property
    def duration(self) -> float:
        """Flight time in seconds."""
        return float(self.t[-1] - self.t[0])

    def to_frame(self) -> pd.DataFrame:
        """The trajectory as a DataFrame with the columns ``t, x, y, z, psi, theta, phi, eta`` (SI, rad)."""
        data = np.column_stack([self.t, self.states, self.controls])
        return pd.DataFrame(data, columns=["t", "x", "y", "z", "psi", "theta", "phi", "eta"])

    def length(self) -> float:
        """Length of the flown path in metres."""
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())


class PathFollower:
    """One UAV flying a waypoint path, advanced one step at a time.

    Parameters
    ----------
    waypoints : array_like, shape (K, 3), K >= 2
        The path; the UAV flies toward ``waypoints[1]`` along the first segment first
        (after the switching rule has skipped waypoints already passed).
    gains : Gains
        Gains of the paper's law and the acceptance radius.
    params : UAVParams
        Speed and limits.
    state : array_like, shape (5,), optional
        Initial ``[x, y, z, psi, theta]``; by default the first waypoint with the heading
        and pitch of the first segment (pitch clipped to the limits).
    law : Law, optional
        Another guidance law (:mod:`guidance.laws`); by default the paper's
        :class:`guidance.law.PursuitLOS` with ``gains``.
    t0 : float, s
        Initial time.

    Attributes
    ----------
    state : ndarray (5,)
        Current state (assignable, validated).
    index : int
        Index of the waypoint being flown to.
    done : bool
        Whether the last waypoint has been reached.
    t : float
        Current time.
    controls : ndarray (2,)
        Last applied ``[phi, eta]``.
    accelerations : ndarray (2,)
        Last commanded ``[a_h, a_v]``.

    Raises
    ------
    ValueError
        On malformed waypoints or state.
    """

    def __init__(
        self,
        waypoints: Any,
        gains: Gains = Gains(),
        params: UAVParams = UAVParams(),
        state: Any = None,
        *,
        law: Law | None = None,
        t0: float = 0.0,
    ) -> None:
        if not isinstance(gains, Gains):
            raise ValueError(f"PathFollower: gains must be a Gains, got {type(gains).__name__}")
        if not isinstance(params, UAVParams):
            raise ValueError(f"PathFollower: params must be a UAVParams, got {type(params).__name__}")
        self.gains = gains
        self.params = params
        self.law: Law = law if law is not None else PursuitLOS(gains)
        self.radius = gains.acceptance(params)
        w = as_waypoints(waypoints)
        if state is None:
            err = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
            th = float(np.clip(err.theta_s, -params.max_descent, params.max_climb))
            state = np.r_[w[0], float(err.psi_s), th]
        self.state = state
        self.t = float(t0)
        self.controls = np.array([0.0, 1.0])
        self.accelerations = np.zeros(2)
        self.set_path(w)

    @property
    def state(self) -> np.ndarray:
        """Current state ``[x, y, z, psi, theta]``, shape (5,).

        May be assigned (e.g. to re-synchronize with an outside simulation); the value
        is validated and copied.
        """
        return self._state

    @state.setter
    def state(self, value: Any) -> None:
        s = np.array(value, dtype=float).reshape(-1)
        if s.shape != (5,) or not np.all(np.isfinite(s)):
            raise ValueError(f"PathFollower: state must be 5 finite numbers [x, y, z, psi, theta], got {value!r}")
        self._state = s

    @property
    def waypoints(self) -> np.ndarray:
        """The current path, shape (K, 3) (read-only copy)."""
        w = self._wps[0].copy()
        w.setflags(write=False)
        return w

    def set_path(self, new_waypoints: Any) -> None:
        """Replace the path mid-flight.

        The UAV continues from its current state toward the first waypoint of the new
        path that it has not yet reached by the switching rule (usually
        ``new_waypoints[1]`` when ``new_waypoints[0]`` is the current position).

        Raises
        ------
        ValueError
            On a malformed path.
        """
        w = as_waypoints(new_waypoints, "new_waypoints")
        self._wps = w[None]
        self._wpl = w.tolist()
        self._index = np.array([1])
        self._done = np.array([False])
        _switch(self.state[None], self._index, self._done, self._wps, np.array([self.radius]))

    @property
    def index(self) -> int:
        """Index of the waypoint being flown to."""
        return int(self._index[0])

    @property
    def done(self) -> bool:
        """Whether the last waypoint has been reached."""
        return bool(self._done[0])

    def command(self) -> np.ndarray:
        """The input ``[phi, eta]`` the law asks for in the current state (no step)."""
        u, _ = _controls(self.law, self.state[None], self._index, self._wps, self.params)
        return u[0]

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``dt`` seconds: compute the input, hold it, integrate with RK4, switch.

        Parameters
        ----------
        dt : float, s

        Returns
        -------
        state : ndarray (5,)
            The new state (a copy).
        u : ndarray (2,)
            The applied ``[phi, eta]``. When :attr:`done`, the state is not advanced
            and ``u`` is the last applied input.
        """
        dt = _check_dt(dt)
        if self.done:
            return self.state.copy(), self.controls.copy()
        if type(self.law) is PursuitLOS:  # the common case, in plain floats (about 20x faster)
            s = self.state.tolist()
            i = int(self._index[0])
            w = self._wpl
            law = self.law
            a_h, a_v = _pursuit_los_scalar(s, w[i - 1], w[i], law.gains)
            phi, eta = _to_controls_scalar(a_h, a_v, s[4], self.params)
            s = _rk4_scalar(s, phi, eta, dt, self.params)
            self._state = np.array(s)
            self.t += dt
            self.controls = np.array([phi, eta])
            self.accelerations = np.array([a_h, a_v])
            i, done = _switch_scalar(s, i, w, self.radius)
            self._index[0] = i
            self._done[0] = done
            return self.state.copy(), self.controls.copy()
        u, acc = _controls(self.law, self.state[None], self._index, self._wps, self.params)
        self.state = rk4_step(self.state, u[0], dt, self.params)
        self.t += dt
        self.controls = u[0]
        self.accelerations = acc[0]
        _switch(self.state[None], self._index, self._done, self._wps, np.array([self.radius]))
        return self.state.copy(), self.controls.copy()


def follow(
    waypoints: Any,
    speed: float = 12.0,
    gains: Gains = Gains(),
    dt: float = 0.02,
    heading: float = 0.0,
    pitch: float = 0.0,
    *,
    params: UAVParams | None = None,
    t_max: float | None = None,
    law: Law | None = None,
    start: Any = None,
) -> Trajectory:
    """Fly ``waypoints`` with the pursuit + LOS law (or ``law``) from the first waypoint.

    Parameters
    ----------
    waypoints : array_like, shape (K, 3), K >= 2
    speed : float, m/s
        Constant speed ``V`` (overrides ``params.V``).
    gains : Gains
    dt : float, s
        Fixed integration and control step (default 0.02 s).
    heading, pitch : float, rad
        Initial heading and pitch.
    params : UAVParams, optional
        Limits (default :class:`UAVParams`), with ``V = speed``.
    t_max : float, s, optional
        Time limit; default ``2 L / V + 60`` for a polyline of length ``L``.
    law : Law, optional
        A comparison law from :mod:`guidance.laws` instead of the paper's.
    start : array_like (3,), optional
        Initial position (default ``waypoints[0]``).

    Returns
    -------
    Trajectory
        Sampled at ``t = 0, dt, 2 dt, ...`` until the last waypoint is reached or
        ``t_max``; ``reached`` tells which.

    Raises
    ------
    ValueError
        On malformed input.

    Examples
    --------
    >>> traj = follow([[0, 0, 0], [200, 200, 200]], speed=12.0, gains=Gains(K1=10.0, K2=10.0))
    >>> list(traj.to_frame().columns)
    ['t', 'x', 'y', 'z', 'psi', 'theta', 'phi', 'eta']
    """
    w = as_waypoints(waypoints)
    p = (params or UAVParams()).replace(V=float(speed))
    dt = _check_dt(dt)
    for n, v in (("heading", heading), ("pitch", pitch)):
        if not math.isfinite(float(v)):
            raise ValueError(f"follow: {n} must be finite, got {v!r}")
    p0 = w[0] if start is None else np.asarray(start, dtype=float).reshape(3)
    if t_max is None:
        t_max = 2.0 * float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum()) / p.V + 60.0
    if not (math.isfinite(float(t_max)) and t_max > 0):
        raise ValueError(f"follow: t_max must be a positive number of seconds, got {t_max!r}")
    f = PathFollower(w, gains, p, np.r_[p0, float(heading), float(pitch)], law=law)
    n_max = int(math.ceil(float(t_max) / dt))
    states = [f.state.copy()]
    idx = [f.index]
    ctrl: list[np.ndarray] = []
    acc: list[np.ndarray] = []
    for _ in range(n_max):
        if f.done:
            break
        f.step(dt)
        ctrl.append(f.controls.copy())
        acc.append(f.accelerations.copy())
        states.append(f.state.copy())
        idx.append(f.index)
    if ctrl:
        ctrl.append(ctrl[-1])
        acc.append(acc[-1])
    else:
        ctrl.append(f.command())
        acc.append(np.zeros(2))
    n = len(states)
    return Trajectory(
        t=np.arange(n) * dt,
        states=np.array(states),
        controls=np.array(ctrl),
        accelerations=np.array(acc),
        index=np.array(idx, dtype=int),
        waypoints=w,
        reached=f.done,
        law=getattr(f.law, "name", type(f.law).__name__),
    )


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Many UAVs flown in lock-step by :func:`simulate_batch`.

    Attributes
    ----------
    t : ndarray (S,)
    states : ndarray (S, N, 5)
    controls : ndarray (S, N, 2)
        Applied ``[phi, eta]`` from ``t[i]`` to ``t[i + 1]`` (last row repeated).
    accelerations : ndarray (S, N, 2)
        Commanded ``[a_h, a_v]``.
    active : ndarray of bool (S, N)
        Whether each UAV was still flying (not done) at each sample.
    index : ndarray of int (S, N)
    waypoints : ndarray (N, K, 3)
    reached : ndarray of bool (N,)
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    accelerations: np.ndarray
    active: np.ndarray
    index: np.ndarray
    waypoints: np.ndarray
    reached: np.ndarray

    def trajectory(self, i: int, law: str = "") -> Trajectory:
        """UAV ``i``'s trajectory up to its arrival, as a :class:`Trajectory`."""
        act = self.active[:, i]
        n = int(act.sum()) + 1 if not act.all() else len(self.t)
        n = min(n, len(self.t))
        return Trajectory(
            t=self.t[:n].copy(),
            states=self.states[:n, i].copy(),
            controls=self.controls[:n, i].copy(),
            accelerations=self.accelerations[:n, i].copy(),
            index=self.index[:n, i].copy(),
            waypoints=self.waypoints[i].copy(),
            reached=bool(self.reached[i]),
            law=law,
        )


def simulate_batch(
    waypoints: np.ndarray,
    law: Law,
    params: UAVParams,
    state0: np.ndarray,
    *,
    dt: float = 0.05,
    t_max: float = 120.0,
    switch_radius: Any = None,
) -> BatchResult:
    """Fly ``N`` UAVs in lock-step, one vectorized law call per step.

    Parameters
    ----------
    waypoints : array_like, shape (N, K, 3)
        One path per UAV (same ``K``).
    law : Law
        Vectorized law; its gains may be arrays of shape (N,).
    params : UAVParams
        Shared speed and limits.
    state0 : array_like, shape (N, 5)
    dt, t_max : float, s
    switch_radius : float or array_like (N,), optional
        Acceptance radius; default ``params.min_turn_radius``.

    Returns
    -------
    BatchResult
        The run stops when every UAV is done or at ``t_max``.
    """
    dt = _check_dt(dt)
    wps = np.asarray(waypoints, dtype=float)
    if wps.ndim != 3 or wps.shape[2] != 3 or wps.shape[1] < 2:
        raise ValueError(f"simulate_batch: waypoints must have shape (N, K, 3), got {wps.shape}")
    n = wps.shape[0]
    x = np.array(state0, dtype=float).reshape(n, 5)
    radius = np.broadcast_to(np.asarray(params.min_turn_radius if switch_radius is None else switch_radius, dtype=float), (n,))
    index = np.ones(n, dtype=int)
    done = np.zeros(n, dtype=bool)
    _switch(x, index, done, wps, radius)
    steps = int(math.ceil(t_max / dt))
    S: list[np.ndarray] = [x.copy()]
    U: list[np.ndarray] = []
    A: list[np.ndarray] = []
    ACT: list[np.ndarray] = [~done]
    IDX: list[np.ndarray] = [index.copy()]
    last_u = np.tile([0.0, 1.0], (n, 1))
    for _ in range(steps):
        if done.all():
            break
        u, acc = _controls(law, x, index, wps, params)
        u[done] = last_u[done]
        acc[done] = 0.0
        xn = rk4_step(x, u, dt, params)
        xn[done] = x[done]
        x = xn
        last_u = u
        U.append(u)
        A.append(acc)
        _switch(x, index, done, wps, radius)
        S.append(x.copy())
        ACT.append(~done)
        IDX.append(index.copy())
    U.append(last_u)
    A.append(A[-1] if A else np.zeros((n, 2)))
    return BatchResult(
        t=np.arange(len(S)) * dt,
        states=np.array(S),
        controls=np.array(U),
        accelerations=np.array(A),
        active=np.array(ACT),
        index=np.array(IDX),
        waypoints=wps,
        reached=done.copy(),
    )


def polyline_distance(waypoints: Any, points: Any) -> np.ndarray:
    """Euclidean distance of each point to the polyline through ``waypoints``.

    Parameters
    ----------
    waypoints : array_like, shape (K, 3)
    points : array_like, shape (n, 3)

    Returns
    -------
    ndarray, shape (n,), metres
    """
    w = as_waypoints(waypoints)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    a = w[:-1][None]  # (1, S, 3)
    d = (w[1:] - w[:-1])[None]
    ll = np.einsum("...i,...i->...", d, d)
    r = p[:, None, :] - a
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ll > 0, np.einsum("...i,...i->...", r, d) / np.where(ll > 0, ll, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    q = a + s[..., None] * d
    return np.linalg.norm(p[:, None, :] - q, axis=2).min(axis=1)


def path_deviation(waypoints: Any, trajectory: Trajectory | Any) -> float:
    """Worst distance (m) of a flown trajectory from the waypoint polyline.

    Parameters
    ----------
    waypoints : array_like, shape (K, 3)
    trajectory : Trajectory or array_like (n, 3) of positions

    Returns
    -------
    float
        ``max_i dist(p_i, polyline)`` over the trajectory samples.
    """
    pts = trajectory.positions if isinstance(trajectory, Trajectory) else np.asarray(trajectory, dtype=float)
    return float(polyline_distance(waypoints, pts).max())
