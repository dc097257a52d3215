"""Path following: fly a waypoint path with a guidance law on the 5-state model.

Two geometries
--------------
``turn_radius=None`` (the default) flies the waypoint *polyline* with the paper's
pursuit + LOS law (or a comparison law), switching waypoints as below: this is the
paper's follower, kept bit for bit. ``turn_radius=R`` flies the *rounded geometry* of
``planners.Problem(turn_radius=R)`` (corners rounded with radius ``R``, a first turn
from the UAV's heading) with the tracker of :mod:`guidance.tracking`, which switches
pieces at the tangent points and feeds the arcs' curvature forward; on the standard
corners it stays within 2 m of the geometry (for this kinematic model: no wind, no
roll lag; :func:`guidance.tuning.evaluate_tracking`).

Both are one implementation: the law, the conversion to inputs and the RK4 step are
the functions of :mod:`guidance.kernel`, evaluated on floats for one UAV
(:class:`PathFollower`, the mission's step) and on arrays for a batch
(:func:`simulate_batch`).

Waypoint switching (polylines)
------------------------------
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
(zero-order hold), then the state is advanced with RK4 (:func:`guidance.kernel.rk4`).
:func:`simulate_batch` flies polylines; the tracker's sweeps fly :class:`PathFollower`
per case (:func:`guidance.tuning.evaluate_tracking`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pandas as pd

from . import kernel
from .kernel import NP, PY
from .law import Gains, PursuitLOS, segment_errors, to_controls
from .model import UAVParams, rk4_step
from .tracking import Track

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

    def accelerations(
        self, state: np.ndarray, a: np.ndarray, b: np.ndarray, params: UAVParams
    ) -> tuple[np.ndarray, np.ndarray]:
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
    """``dt`` as a float if it is a positive finite number of seconds (not a bool), else ``ValueError``."""
    if (isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating))
            or not math.isfinite(dt) or dt <= 0):
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    return float(dt)


def _switch(p_state: np.ndarray, index: np.ndarray, done: np.ndarray, wps: np.ndarray, radius: np.ndarray) -> None:
    """Advance ``index``/``done`` in place by the switching rule (vectorized)."""
    n, k = wps.shape[0], wps.shape[1]
    rows = np.arange(n)
    x, y, z = p_state[:, 0], p_state[:, 1], p_state[:, 2]
    for _ in range(k):
        a = wps[rows, index - 1]
        b = wps[rows, index]
        hit = kernel.passed_waypoint(NP, x, y, z, a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2], radius)
        reached = ~done & hit
        if not reached.any():
            return
        last = reached & (index >= k - 1)
        done |= last
        index[reached & ~last] += 1


def _switch_py(s: Any, index: int, wps: list, radius: float) -> tuple[int, bool]:
    """The switching rule for one UAV in plain floats: ``(index, done)``."""
    k = len(wps)
    for _ in range(k):
        a, b = wps[index - 1], wps[index]
        if not kernel.passed_waypoint(PY, s[0], s[1], s[2], a[0], a[1], a[2], b[0], b[1], b[2], radius):
            return index, False
        if index >= k - 1:
            return index, True
        index += 1
    return index, False


def _controls(law: Law, state: np.ndarray, index: np.ndarray, wps: np.ndarray, params: UAVParams):
    """``law``'s inputs ``[phi, eta]`` and commanded ``[a_h, a_v]`` (each (N, 2)) on each UAV's segment."""
    rows = np.arange(state.shape[0])
    a = wps[rows, index - 1]
    b = wps[rows, index]
    a_h, a_v = law.accelerations(state, a, b, params)
    a_h = np.broadcast_to(np.asarray(a_h, dtype=float), (state.shape[0],))
    a_v = np.broadcast_to(np.asarray(a_v, dtype=float), (state.shape[0],))
    phi, eta = to_controls(a_h, a_v, state[:, 4], params)
    return np.stack([phi, eta], axis=1), np.stack([a_h, a_v], axis=1)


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
        :class:`guidance.law.PursuitLOS` with ``gains``. Not with ``turn_radius``.
    t0 : float, s
        Initial time.
    turn_radius : float, m, optional
        ``None`` (default): fly the polyline with the paper's law (module notes).
        A radius ``R``: fly the rounded geometry of ``planners.Problem(turn_radius=R)``
        starting with a turn from the current heading (:mod:`guidance.tracking`);
        :meth:`set_path` rebuilds it from the heading at that moment.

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
    track : guidance.tracking.Track or None
        The tracked geometry (with ``turn_radius``).

    Raises
    ------
    ValueError
        On malformed waypoints or state, or a turn radius below the minimum.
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
        turn_radius: float | None = None,
    ) -> None:
        if not isinstance(gains, Gains):
            raise ValueError(f"PathFollower: gains must be a Gains, got {type(gains).__name__}")
        if not isinstance(params, UAVParams):
            raise ValueError(f"PathFollower: params must be a UAVParams, got {type(params).__name__}")
        if turn_radius is not None:
            from planners.flyable import check_turn_radius

            if law is not None:
                raise ValueError("PathFollower: a comparison law flies polylines only (turn_radius=None)")
            turn_radius = check_turn_radius(turn_radius)
            if turn_radius < params.min_turn_radius:
                raise ValueError(
                    f"PathFollower: turn_radius {turn_radius:g} m is below the minimum turn radius "
                    f"{params.min_turn_radius:.2f} m of these UAVParams (plan with headroom, e.g. 1.2 x)"
                )
        self.gains = gains
        self.params = params
        self.turn_radius = turn_radius
        self.law: Law = law if law is not None else PursuitLOS(gains)
        self._scalar = type(self.law) is PursuitLOS  # the paper's law in plain floats (about 20x faster)
        self.radius = gains.acceptance(params)
        w = as_waypoints(waypoints)
        if state is None:
            err = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
            th = float(np.clip(err.theta_s, -params.max_descent, params.max_climb))
            state = np.r_[w[0], float(err.psi_s), th]
        self.state = state
        self.t = float(t0)
        self._u = (0.0, 1.0)
        self._acc = (0.0, 0.0)
        self.track: Track | None = None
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
    def controls(self) -> np.ndarray:
        """Last applied ``[phi, eta]`` (a new array)."""
        return np.array(self._u)

    @controls.setter
    def controls(self, value: Any) -> None:
        self._u = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(2))

    @property
    def accelerations(self) -> np.ndarray:
        """Last commanded ``[a_h, a_v]`` (a new array)."""
        return np.array(self._acc)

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
        ``new_waypoints[1]`` when ``new_waypoints[0]`` is the current position). With a
        turn radius the new geometry starts with a turn from the current heading.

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
        if self.turn_radius is not None:
            self.track = Track(w, self.turn_radius, float(self._state[3]), self.params)
            self._done[0] = self.track.advance(float(self._state[0]), float(self._state[1]))
            self._index[0] = self.track.index
            return
        _switch(self.state[None], self._index, self._done, self._wps, np.array([self.radius]))

    @property
    def index(self) -> int:
        """Index of the waypoint being flown to."""
        return int(self._index[0])

    @property
    def done(self) -> bool:
        """Whether the last waypoint has been reached."""
        return bool(self._done[0])

    def _accelerations_py(self, s: list[float], dt: float) -> tuple[float, float]:
        """The commanded ``(a_h, a_v)`` in plain floats: the tracker's, or the paper's law on the segment."""
        if self.track is not None:
            return self.track.accelerations(s, self.gains, self.params.V, dt)
        i = int(self._index[0])
        a, b = self._wpl[i - 1], self._wpl[i]
        g = self.law.gains
        return kernel.pursuit_los(PY, s[0], s[1], s[2], s[3], s[4], a[0], a[1], a[2], b[0], b[1], b[2],
                                  g.K1, g.K2, g.R1, g.R2, g.los_limit)

    def command(self, dt: float = 0.1) -> np.ndarray:
        """The input ``[phi, eta]`` the law asks for in the current state (no step).

        ``dt`` is the step the input would be held for (it matters only with a turn
        radius, at the end of a piece).
        """
        if self._scalar:
            s = self._state.tolist()
            a_h, a_v = self._accelerations_py(s, dt)
            phi, eta, _, _ = kernel.controls(PY, a_h, a_v, s[4], self.params)
            return np.array([phi, eta])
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
        if self._done[0]:
            return self._state.copy(), np.array(self._u)
        p = self.params
        if self._scalar:
            s = self._state.tolist()
            a_h, a_v = self._accelerations_py(s, dt)
            phi, eta, _, _ = kernel.controls(PY, a_h, a_v, s[4], p)
            s = kernel.rk4(PY, s[0], s[1], s[2], s[3], s[4], phi, eta, dt, p.V, p.g)
            self._state = np.array(s)
            self.t += dt
            self._u = (phi, eta)
            self._acc = (a_h, a_v)
            if self.track is not None:
                self._done[0] = self.track.advance(s[0], s[1])
                self._index[0] = self.track.index
            else:
                self._index[0], self._done[0] = _switch_py(s, int(self._index[0]), self._wpl, self.radius)
            return self._state.copy(), np.array(self._u)
        u, acc = _controls(self.law, self.state[None], self._index, self._wps, p)
        self.state = rk4_step(self.state, u[0], dt, p)
        self.t += dt
        self._u = (float(u[0, 0]), float(u[0, 1]))
        self._acc = (float(acc[0, 0]), float(acc[0, 1]))
        _switch(self.state[None], self._index, self._done, self._wps, np.array([self.radius]))
        return self.state.copy(), np.array(self._u)


def follow(waypoints: Any, speed: float = 12.0, gains: Gains = Gains(), dt: float = 0.02, heading: float = 0.0,
           pitch: float = 0.0, *, params: UAVParams | None = None, t_max: float | None = None, law: Law | None = None,
           start: Any = None, turn_radius: float | None = None) -> Trajectory:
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
    turn_radius : float, m, optional
        Fly the rounded geometry of ``planners.Problem(turn_radius=turn_radius,
        start_heading=heading)`` with the tracker of :mod:`guidance.tracking` instead of
        the polyline (``None``, the default, flies the polyline as the paper does).

    Returns
    -------
    Trajectory
        Sampled at ``t = 0, dt, 2 dt, ...`` until the last waypoint is reached (the end
        of the geometry with ``turn_radius``) or ``t_max``; ``reached`` tells which.

    Raises
    ------
    ValueError
        On malformed input.

    Examples
    --------
    >>> traj = follow([[0, 0, 0], [200, 200, 200]], speed=12.0, gains=Gains(K1=10.0, K2=10.0))
    >>> list(traj.to_frame().columns)
    ['t', 'x', 'y', 'z', 'psi', 'theta', 'phi', 'eta']
    >>> traj = follow([[0, 0, 100], [200, 0, 100], [200, 200, 100]], turn_radius=17.6, heading=0.0, dt=0.05)
    >>> traj.reached
    True
    """
    w, p, dt, p0, t_max = _follow_inputs(waypoints, speed, dt, heading, pitch, params, t_max, start)
    f = PathFollower(w, gains, p, np.r_[p0, float(heading), float(pitch)], law=law, turn_radius=turn_radius)
    samples = _fly_samples(f, dt, int(math.ceil(float(t_max) / dt)))
    name = "flyable tracker" if turn_radius is not None else getattr(f.law, "name", type(f.law).__name__)
    return _trajectory(samples, w, dt, f.done, name)


def _follow_inputs(
    waypoints: Any,
    speed: float,
    dt: Any,
    heading: float,
    pitch: float,
    params: UAVParams | None,
    t_max: Any,
    start: Any,
) -> tuple[np.ndarray, UAVParams, float, np.ndarray, Any]:
    """Validate :func:`follow`'s inputs: ``(waypoints, params with V = speed, dt, start position, t_max)``.

    ``t_max`` defaults to ``2 L / V + 60`` for the polyline length ``L``.

    Raises
    ------
    ValueError
        On malformed waypoints, ``dt``, heading, pitch or ``t_max``.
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
    return w, p, dt, p0, t_max


def _fly_samples(f: PathFollower, dt: float, n_max: int) -> tuple[list, list, list, list]:
    """Step ``f`` until done or ``n_max`` steps: the sampled ``(states, index, controls, accelerations)``.

    The controls and accelerations get one more row so that every list has one entry
    per sample: the last applied input repeated, or, if ``f`` never stepped, the input
    it would apply now with zero acceleration.
    """
    states = [f.state]
    idx = [f.index]
    ctrl: list[tuple[float, float]] = []
    acc: list[tuple[float, float]] = []
    for _ in range(n_max):
        if f.done:
            break
        f.step(dt)
        ctrl.append(f._u)
        acc.append(f._acc)
        states.append(f.state)
        idx.append(f.index)
    if ctrl:
        ctrl.append(ctrl[-1])
        acc.append(acc[-1])
    else:
        ctrl.append(tuple(f.command()))
        acc.append((0.0, 0.0))
    return states, idx, ctrl, acc


def _trajectory(
    samples: tuple[list, list, list, list], w: np.ndarray, dt: float, reached: bool, law: str
) -> Trajectory:
    """The :class:`Trajectory` of :func:`_fly_samples`'s lists, sampled every ``dt`` from 0."""
    states, idx, ctrl, acc = samples
    n = len(states)
    return Trajectory(
        t=np.arange(n) * dt,
        states=np.array(states),
        controls=np.array(ctrl),
        accelerations=np.array(acc),
        index=np.array(idx, dtype=int),
        waypoints=w,
        reached=reached,
        law=law,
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


def simulate_batch(waypoints: np.ndarray, law: Law, params: UAVParams, state0: np.ndarray, *, dt: float = 0.05,
                   t_max: float = 120.0, switch_radius: Any = None) -> BatchResult:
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
    wps, x, radius = _batch_inputs(waypoints, state0, params, switch_radius)
    n = wps.shape[0]
    index = np.ones(n, dtype=int)
    done = np.zeros(n, dtype=bool)
    _switch(x, index, done, wps, radius)
    log = _fly_batch(law, params, x, index, done, wps, radius, dt, int(math.ceil(t_max / dt)))
    return BatchResult(
        t=np.arange(len(log["S"])) * dt,
        states=np.array(log["S"]),
        controls=np.array(log["U"]),
        accelerations=np.array(log["A"]),
        active=np.array(log["ACT"]),
        index=np.array(log["IDX"]),
        waypoints=wps,
        reached=done.copy(),
    )


def _batch_inputs(
    waypoints: Any, state0: Any, params: UAVParams, switch_radius: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate :func:`simulate_batch`'s inputs: waypoints (N, K, 3), states (N, 5), radii (N,).

    Raises
    ------
    ValueError
        If the waypoints do not have the shape (N, K, 3) with K >= 2.
    """
    wps = np.asarray(waypoints, dtype=float)
    if wps.ndim != 3 or wps.shape[2] != 3 or wps.shape[1] < 2:
        raise ValueError(f"simulate_batch: waypoints must have shape (N, K, 3), got {wps.shape}")
    n = wps.shape[0]
    x = np.array(state0, dtype=float).reshape(n, 5)
    r = params.min_turn_radius if switch_radius is None else switch_radius
    radius = np.broadcast_to(np.asarray(r, dtype=float), (n,))
    return wps, x, radius


def _fly_batch(
    law: Law,
    params: UAVParams,
    x: np.ndarray,
    index: np.ndarray,
    done: np.ndarray,
    wps: np.ndarray,
    radius: np.ndarray,
    dt: float,
    steps: int,
) -> dict[str, list[np.ndarray]]:
    """Step the batch until every UAV is done or ``steps`` steps; ``index`` and ``done`` advance in place.

    Returns
    -------
    dict
        The samples as lists: ``S`` states, ``U`` applied inputs and ``A`` commanded
        accelerations (each with one more row, the last repeated, or the initial input
        and zero acceleration if nothing flew), ``ACT`` not done, ``IDX`` waypoint index.
    """
    n = x.shape[0]
    log: dict[str, list[np.ndarray]] = {"S": [x.copy()], "U": [], "A": [], "ACT": [~done], "IDX": [index.copy()]}
    last_u = np.tile([0.0, 1.0], (n, 1))
    for _ in range(steps):
        if done.all():
            break
        x, u, acc = _batch_step(law, params, x, last_u, index, done, wps, dt)
        last_u = u
        log["U"].append(u)
        log["A"].append(acc)
        _switch(x, index, done, wps, radius)
        log["S"].append(x.copy())
        log["ACT"].append(~done)
        log["IDX"].append(index.copy())
    log["U"].append(last_u)
    log["A"].append(log["A"][-1] if log["A"] else np.zeros((n, 2)))
    return log


def _batch_step(
    law: Law,
    params: UAVParams,
    x: np.ndarray,
    last_u: np.ndarray,
    index: np.ndarray,
    done: np.ndarray,
    wps: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One lock-step RK4 step: ``(new states, applied inputs, commanded accelerations)``.

    UAVs already done keep their state and last input, with zero acceleration.
    """
    u, acc = _controls(law, x, index, wps, params)
    u[done] = last_u[done]
    acc[done] = 0.0
    xn = rk4_step(x, u, dt, params)
    xn[done] = x[done]
    return xn, u, acc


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
