"""Linearization of the closed loop (Eq. 4 model + pursuit/LOS law) with python-control.

The closed loop as a time-invariant system
------------------------------------------
:func:`closed_loop_system` wraps model plus law as a ``control.nlsys`` with the five
model states, two inputs ``r_h, r_v`` and two outputs ``e_h, e_v``:

* the inputs shift the segment ``A -> B`` sideways by ``r_h`` along its horizontal
  normal and by ``r_v`` along its vertical normal (:mod:`guidance.law`), so a step in
  ``r_h`` is a 1 m jump of the path to the left and the step response is the
  classic "how fast does the UAV get back onto a path that moved" test;
* the outputs are the UAV's horizontal and vertical deviation from the *nominal*
  segment.

The law depends on the state only through the deviations from the segment
(``e_h, e_v``), the heading and pitch, and the line of sight to ``B``. With ``B``
far ahead (distance ``D`` from the operating point) the line-of-sight angles are
``atan(-e / D)`` to first order, so the pursuit terms add a small stiffness
``K / D`` to the LOS stiffness ``R``: steady flight along the segment is a
(relative) equilibrium. The along-track coordinate does not enter the law to first
order, so the linearization has one zero eigenvalue (the along-track drift, not
a guidance mode) and the other four split into two decoupled channels::

    horizontal:  e_h'' = a_h = -(K1 / (V cos theta_s)) e_h' - (K1 / D_h + R1) e_h
    vertical:    e_v'' = a_v = -(K2 / V) e_v'            - (K2 / D  + R2) e_v

(``D_h`` the horizontal distance to ``B``). So the pole sum is fixed by the pursuit
gain and the speed (``2 zeta omega_n = K / V_c``, ``V_c = V cos theta_s`` horizontally),
the stiffness ``omega_n^2 = K / D + R`` mostly by the LOS gain. While the loop is
underdamped, K sets the decay rate (so the settling time) and R the damping ratio
(more R, less damping); once ``R < (K / 2 V_c)^2`` it is overdamped and the slow pole,
about ``-R V_c / K``, makes a larger K *slower*.

:func:`operating_point` finds the equilibrium with ``control.find_operating_point``
(inputs fixed, one coordinate fixed at ``D`` before ``B``, on the line, heading and
pitch rates zero); :func:`analyze` linearizes with ``control.linearize``, transforms the
state to ``[along, e_h, psi, e_v, theta]`` and reads each 2x2 channel's poles,
damping ratio and natural frequency (``control.damp``) and the settling time
(``control.step_info``, 2 % band), and sets beside it the settling time measured on
the nonlinear simulation (:class:`guidance.following.PathFollower`, RK4, zero-order
hold) from a small offset ``e0`` of the path.

Where linear and nonlinear settling times differ: the pursuit stiffness ``K / D``
grows as the UAV approaches ``B`` (a few per cent over a settling time with
``D = 2000 m``), the control is held for ``dt`` (a delay of ``dt / 2``), and the 2 %
band makes the settling time jump when a response peak sits near the band edge
(an underdamped response settles on the envelope, in steps of half a period).
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from . import kernel
from .following import PathFollower
from .tracking import track_accelerations
from .law import Gains, pursuit_los_accelerations, segment_errors, to_controls, wrap_angle
from .model import STATE_NAMES, UAVParams, dynamics

__all__ = [
    "closed_loop_system",
    "operating_point",
    "channel_systems",
    "linear_channels",
    "analyze",
    "measured_settling",
    "segment_frame",
    "tracker_system",
    "analyze_tracker",
]


def segment_frame(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Unit direction, horizontal normal (left) and vertical normal (up) of segment ``a -> b``.

    Returns
    -------
    d, n_h, n_v : ndarray (3,)
    psi_s, theta_s : float, rad
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ab = b - a
    hor = math.hypot(ab[0], ab[1])
    if hor < 1e-9:
        raise ValueError(
            "segment_frame: the segment must have a horizontal extent (a vertical segment has no heading)"
        )
    psi = math.atan2(ab[1], ab[0])
    th = math.atan2(ab[2], hor)
    d = np.array([math.cos(th) * math.cos(psi), math.cos(th) * math.sin(psi), math.sin(th)])
    n_h = np.array([-math.sin(psi), math.cos(psi), 0.0])
    n_v = np.array([-math.sin(th) * math.cos(psi), -math.sin(th) * math.sin(psi), math.cos(th)])
    return d, n_h, n_v, psi, th


def closed_loop_system(
    gains: Gains, params: UAVParams, a: Any, b: Any, *, name: str = "uav_closed_loop"
) -> control.NonlinearIOSystem:
    """Model (Eq. 4) plus pursuit/LOS law (Eqs. 8-13) on segment ``a -> b`` as a ``control.nlsys``.

    Parameters
    ----------
    gains : Gains
    params : UAVParams
    a, b : array_like (3,)
        The nominal segment.
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        States ``x, y, z, psi, theta``; inputs ``r_h, r_v`` (sideways shifts of the
        segment, m); outputs ``e_h, e_v`` (deviation from the nominal segment, m).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    _, n_h, n_v, _, _ = segment_frame(a, b)
    g = gains

    def updfcn(t, x, u, prm):
        off = u[0] * n_h + u[1] * n_v
        s = np.asarray(x, dtype=float)[None]
        a_h, a_v = pursuit_los_accelerations(s, (a + off)[None], (b + off)[None], g.K1, g.K2, g.R1, g.R2, g.los_limit)
        phi, eta = to_controls(a_h, a_v, s[:, 4], params)
        return dynamics(t, s[0], np.array([phi[0], eta[0]]), params)

    def outfcn(t, x, u, prm):
        err = segment_errors(np.asarray(x, dtype=float), a, b)
        return np.array([float(err.e_h), float(err.e_v)])

    return control.nlsys(
        updfcn, outfcn, states=list(STATE_NAMES), inputs=["r_h", "r_v"], outputs=["e_h", "e_v"], name=name
    )


def operating_point(sys: control.NonlinearIOSystem, a: Any, b: Any, distance: float) -> control.OperatingPoint:
    """Steady flight along ``a -> b`` at ``distance`` metres before ``b``.

    Uses ``control.find_operating_point`` with the inputs fixed at 0 (``iu = [0, 1]``),
    one position coordinate fixed (``ix = [k]``, the axis along which the segment
    advances most), the outputs required to vanish (``iy = [0, 1]``: the UAV is on
    the line) and only the heading and pitch rates required to vanish
    (``idx = [3, 4]``): the position rates are ``V d``, not zero. That is four
    equations in the four free unknowns (two positions, heading, pitch).

    Raises
    ------
    ValueError
        If the root finder does not converge.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    d, _, _, psi, th = segment_frame(a, b)
    p = b - distance * d
    k = int(np.argmax(np.abs(d)))
    # The guess is off the line on purpose (the solver places the UAV on it through the
    # outputs); heading and pitch start at the segment's angles, because with K1 = K2 = 0
    # the rates do not depend on them and the solver could not move them.
    x0 = np.r_[p, psi, th]
    x0[[i for i in range(3) if i != k]] += 0.5
    op = control.find_operating_point(
        sys, x0, [0.0, 0.0], [0.0, 0.0], iu=[0, 1], iy=[0, 1], ix=[k], idx=[3, 4], return_result=True
    )
    if not op.result.success:
        raise ValueError(f"operating_point: no equilibrium found ({op.result.message})")
    if abs(wrap_angle(op.states[3] - psi)) > 1e-6 or abs(op.states[4] - th) > 1e-6:
        # With K1 = K2 = 0 heading and pitch do not enter the rates: the equations are
        # singular in them and the solver may drift. Steady flight along the segment is
        # still an equilibrium; use it if it satisfies the same equations.
        xs = np.r_[p, psi, th]
        rates = sys.dynamics(0.0, xs, np.zeros(2))
        outs = sys.output(0.0, xs, np.zeros(2))
        if max(abs(rates[3]), abs(rates[4]), *np.abs(outs)) > 1e-9:
            raise ValueError("operating_point: the equilibrium found is not steady flight along the segment")
        return control.OperatingPoint(xs, np.zeros(2), result=op.result)
    return op


def channel_systems(lin: control.StateSpace, a: Any, b: Any) -> dict[str, Any]:
    """Split the linearized closed loop into its horizontal and vertical channels.

    The state is transformed to ``z = [along, e_h, psi, e_v, theta]``; the channel
    blocks are ``z[1:3]`` (input ``r_h``, output ``e_h``) and ``z[3:5]`` (``r_v``, ``e_v``).

    Returns
    -------
    dict
        ``horizontal`` and ``vertical``: ``control.StateSpace`` (2 states, SISO);
        ``coupling``: largest magnitude of the off-diagonal blocks of the transformed
        ``A`` (0 for decoupled channels); ``A``: the transformed matrix.
    """
    d, n_h, n_v, _, _ = segment_frame(a, b)
    T = np.zeros((5, 5))
    T[0, :3] = d
    T[1, :3] = n_h
    T[2, 3] = 1.0
    T[3, :3] = n_v
    T[4, 4] = 1.0
    Ti = np.linalg.inv(T)
    A = T @ np.asarray(lin.A) @ Ti
    B = T @ np.asarray(lin.B)
    C = np.asarray(lin.C) @ Ti
    h, v = [1, 2], [3, 4]
    coupling = float(
        max(np.abs(A[np.ix_(h, v)]).max(), np.abs(A[np.ix_(v, h)]).max(), np.abs(A[np.ix_(h + v, [0])]).max())
    )
    hs = control.ss(A[np.ix_(h, h)], B[np.ix_(h, [0])], C[np.ix_([0], h)], 0.0)
    vs = control.ss(A[np.ix_(v, v)], B[np.ix_(v, [1])], C[np.ix_([1], v)], 0.0)
    return {"horizontal": hs, "vertical": vs, "coupling": coupling, "A": A}


def linear_channels(
    gains: Gains, params: UAVParams, *, direction: Any = (1.0, 0.0, 0.0), distance: float = 2000.0
) -> dict[str, Any]:
    """The linearized horizontal and vertical channels (``control.StateSpace``) about steady flight.

    Same construction as :func:`analyze` (segment along ``direction``, operating point
    ``distance`` before its end), without the metrics.
    """
    d = np.asarray(direction, dtype=float).reshape(3)
    d = d / np.linalg.norm(d)
    a = np.zeros(3)
    b = a + (distance + 1000.0) * d
    sys = closed_loop_system(gains, params, a, b)
    op = operating_point(sys, a, b, distance)
    return channel_systems(control.linearize(sys, op.states, op.inputs), a, b)


def measured_settling(
    gains: Gains,
    params: UAVParams,
    a: Any,
    b: Any,
    distance: float,
    channel: str,
    *,
    offset: float = 1.0,
    dt: float = 0.01,
    t_end: float = 60.0,
    threshold: float = 0.02,
) -> dict[str, Any]:
    """Settling time of the nonlinear closed loop from a small offset of the path.

    The UAV starts aligned with the segment, ``offset`` metres to the side
    (``channel='horizontal'``) or below (``'vertical'``) at ``distance`` before ``b``;
    this is the nonlinear twin of a unit step of ``r_h`` (``r_v``). The settling time
    is the first time after which ``|e| <= threshold * offset`` for the rest of the run,
    the definition ``control.step_info`` uses; it counts only if the band then holds for
    at least ``max(5 s, 20 %)`` of the run (so an undamped oscillation crossing zero at
    the end is not "settled").

    Returns
    -------
    dict
        ``settling_time`` (s, ``nan`` if not settled by ``t_end``), ``overshoot`` (%),
        ``t`` and ``y`` (the normalized response ``1 - e / e(0)``, comparable with a
        unit step response).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    d, n_h, n_v, psi, th = segment_frame(a, b)
    n = n_h if channel == "horizontal" else n_v
    p0 = b - distance * d - offset * n
    f = PathFollower(np.array([a, b]), gains, params, np.r_[p0, psi, th])
    steps = int(round(t_end / dt))
    e = np.empty(steps + 1)
    e[0] = -offset
    nx, ny, nz = (float(c) for c in n)
    ax_, ay_, az_ = (float(c) for c in a)
    for k in range(steps):
        st, _ = f.step(dt)
        e[k + 1] = nx * (st[0] - ax_) + ny * (st[1] - ay_) + nz * (st[2] - az_)
        if f.done:
            e = e[: k + 2]
            break
    t = np.arange(len(e)) * dt
    y = 1.0 + e / offset
    bad = np.nonzero(np.abs(e) > threshold * offset)[0]
    hold = max(5.0, 0.2 * t[-1])  # must stay in the band this long at the end of the run
    if len(bad) and t[-1] - t[bad[-1]] < hold:
        ts = math.nan
    else:
        ts = float(t[bad[-1] + 1]) if len(bad) else 0.0
    over = float(max(0.0, (y.max() - 1.0) * 100.0))
    return {"settling_time": ts, "overshoot": over, "t": t, "y": y}


def analyze(gains: Gains = Gains(), params: UAVParams = UAVParams(), *, direction: Any = (1.0, 0.0, 0.0),
            distance: float = 2000.0, offset: float = 1.0, dt: float = 0.01, t_end: float = 60.0,
            measure: bool = True) -> dict[str, Any]:
    """Linearize the closed loop about steady flight and compare with the nonlinear loop.

    Parameters
    ----------
    gains, params
    direction : array_like (3,)
        Direction of the straight segment (e.g. ``(1, 1, 1)`` for Fig. 3's
        ``[0, 0, 0] -> [200, 200, 200]``); its pitch must be within the limits.
    distance : float, m
        Distance from the operating point to the segment's end ``B`` (the pursuit
        target). Large values make the pursuit stiffness ``K / D`` small and nearly
        constant during the measurement.
    offset : float, m
        Initial offset of the nonlinear simulation.
    dt : float, s
        Step of the nonlinear simulation.
    t_end : float, s
        Longest nonlinear run (each run lasts ``max(20, 3 x`` the linear settling
        time), at most ``t_end``).
    measure : bool
        Also run the nonlinear simulations (else only the linear model).

    Returns
    -------
    dict
        ``operating_point`` (state, inputs), ``coupling``, ``zero_eigenvalue``, and for
        ``horizontal`` and ``vertical``: ``poles`` (list of [re, im]), ``stable``
        (``settling_time_linear`` is ``inf`` when not), ``damping_ratio``,
        ``natural_frequency`` (rad/s), ``settling_time_linear`` (s), ``overshoot_linear``
        (%), ``settling_time_nonlinear`` (s), ``overshoot_nonlinear`` (%),
        ``relative_difference`` (|nonlinear - linear| / linear), and the step responses
        under ``_curves`` (not JSON: arrays).

    Raises
    ------
    ValueError
        If the direction is not usable or its pitch is outside the limits.
    """
    d, th = _segment_direction(direction, params)
    length = distance + 1000.0
    a = np.zeros(3)
    b = a + length * d
    op, lin, parts = _linearize_segment(gains, params, a, b, distance)
    out = _analysis_header(gains, params, d, th, distance, op, lin, parts)
    for ch in ("horizontal", "vertical"):
        rec = _linear_metrics(parts[ch])
        curves: dict[str, np.ndarray] = {}
        if measure:
            nonlinear, curves = _measure_channel(parts[ch], rec, gains, params, a, b, distance, ch,
                                                 offset=offset, dt=dt, t_end=t_end)
            rec.update(nonlinear)
        out[ch] = rec
        out["_curves"][ch] = curves
    return out


def _segment_direction(direction: Any, params: UAVParams) -> tuple[np.ndarray, float]:
    """:func:`analyze`'s segment: the unit ``direction`` and its pitch (rad), checked against the limits.

    Raises
    ------
    ValueError
        If the direction is zero or not finite, or its pitch is outside the limits.
    """
    d = np.asarray(direction, dtype=float).reshape(3)
    nrm = float(np.linalg.norm(d))
    if not math.isfinite(nrm) or nrm == 0:
        raise ValueError(f"analyze: direction must be a non-zero finite vector, got {direction!r}")
    d = d / nrm
    th = math.atan2(d[2], math.hypot(d[0], d[1]))
    if not (-params.max_descent < th < params.max_climb):
        raise ValueError(f"analyze: segment pitch {math.degrees(th):.1f} deg is outside the flight-path limits")
    return d, th


def _linearize_segment(
    gains: Gains, params: UAVParams, a: np.ndarray, b: np.ndarray, distance: float
) -> tuple[control.OperatingPoint, control.StateSpace, dict[str, Any]]:
    """The operating point ``distance`` before ``b``, the linearization there and its channels.

    Returns
    -------
    op : control.OperatingPoint
    lin : control.StateSpace
        The closed loop (:func:`closed_loop_system`) linearized at ``op``.
    parts : dict
        :func:`channel_systems` of ``lin``.
    """
    sys = closed_loop_system(gains, params, a, b)
    op = operating_point(sys, a, b, distance)
    lin = control.linearize(sys, op.states, op.inputs)
    return op, lin, channel_systems(lin, a, b)


def _analysis_header(
    gains: Gains,
    params: UAVParams,
    d: np.ndarray,
    th: float,
    distance: float,
    op: control.OperatingPoint,
    lin: control.StateSpace,
    parts: dict[str, Any],
) -> dict[str, Any]:
    """The channel-independent part of :func:`analyze`'s result (with an empty ``_curves``)."""
    eig = np.linalg.eigvals(np.asarray(lin.A))
    return {
        "gains": gains.as_dict(),
        "speed": params.V,
        "segment_direction": d.tolist(),
        "segment_pitch_deg": math.degrees(th),
        "distance_to_waypoint": distance,
        "operating_point": {"states": np.asarray(op.states).tolist(), "inputs": np.asarray(op.inputs).tolist()},
        "coupling": parts["coupling"],
        "zero_eigenvalue": float(np.abs(eig).min()),
        "_curves": {},
    }


def _linear_metrics(s: control.StateSpace) -> dict[str, Any]:
    """Poles, stability, damping ratio, natural frequency, step settling time, overshoot and DC gain of a channel.

    An unstable channel (``K = 0``: no damping, or ``R = K = 0``) never settles: its
    settling time is ``inf``, its overshoot and DC gain ``nan``.
    """
    wn, zeta, poles = control.damp(s, doprint=False)
    stable = bool(np.max(np.real(np.asarray(poles))) < -1e-9)
    if stable:
        info = control.step_info(s)
        ts_lin, os_lin = float(info["SettlingTime"]), float(info["Overshoot"])
    else:  # K = 0 (no damping) or R = K = 0: the step response never settles
        ts_lin, os_lin = math.inf, math.nan
    return {
        "poles": [[float(p.real), float(p.imag)] for p in np.asarray(poles)],
        "stable": stable,
        "damping_ratio": float(np.min(zeta)),
        "natural_frequency": float(np.sqrt(np.prod(np.abs(np.asarray(poles))))),
        "settling_time_linear": ts_lin,
        "overshoot_linear": os_lin,
        "dc_gain": float(np.real(control.dcgain(s))) if stable else math.nan,
    }


def _measure_channel(
    s: control.StateSpace,
    rec: dict[str, Any],
    gains: Gains,
    params: UAVParams,
    a: np.ndarray,
    b: np.ndarray,
    distance: float,
    channel: str,
    *,
    offset: float,
    dt: float,
    t_end: float,
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Measure one channel of :func:`analyze` on the nonlinear loop beside its linear model ``s``.

    Returns
    -------
    nonlinear : dict
        ``settling_time_nonlinear``, ``overshoot_nonlinear``, ``relative_difference``
        (from the linear metrics ``rec``).
    curves : dict
        The linear step response ``t_lin, y_lin`` and the nonlinear one ``t_nl, y_nl``.
    """
    curves = _step_curves(s, t_end)
    m = measured_settling(gains, params, a, b, distance, channel, offset=offset, dt=dt, t_end=_horizon(rec, t_end))
    curves["t_nl"] = m["t"]
    curves["y_nl"] = m["y"]
    return _nonlinear_metrics(rec, m), curves


def _step_curves(s: control.StateSpace, t_end: float) -> dict[str, np.ndarray]:
    """The channel's linear unit step response on ``[0, t_end]`` (1201 samples): ``t_lin``, ``y_lin``."""
    tl = control.step_response(s, T=np.linspace(0, t_end, 1201))
    return {"t_lin": np.asarray(tl.time), "y_lin": np.asarray(tl.outputs).reshape(-1)}


def _horizon(rec: dict[str, Any], t_end: float) -> float:
    """Length of the nonlinear run: ``max(20 s, 3 x`` linear settling time), 60 s if unstable; at most ``t_end``."""
    return min(t_end, max(20.0, 3.0 * rec["settling_time_linear"])) if rec["stable"] else min(t_end, 60.0)


def _nonlinear_metrics(rec: dict[str, Any], m: dict[str, Any]) -> dict[str, float]:
    """Nonlinear settling time and overshoot (:func:`measured_settling` ``m``), relative difference from ``rec``."""
    lin_ts = rec["settling_time_linear"]
    return {
        "settling_time_nonlinear": m["settling_time"],
        "overshoot_nonlinear": m["overshoot"],
        "relative_difference": abs(m["settling_time"] - lin_ts) / lin_ts if 0 < lin_ts < math.inf else math.nan,
    }


# -- the tracker of the rounded geometry (guidance.tracking) -------------------------------


def tracker_system(gains: Gains, params: UAVParams, *, curvature: float = 0.0, slope: float = 0.0,
                   name: str = "uav_tracker") -> control.NonlinearIOSystem:
    """Model (Eq. 4) plus the tracker's law on one piece, in path coordinates, as a ``control.nlsys``.

    On a piece of constant horizontal curvature ``kappa`` (0 on a line, ``+-1 / R`` on an
    arc) and constant slope ``m`` the UAV's place relative to the path is time-invariant
    (Frenet coordinates): with progress rate ``s' = V cos(theta) cos(psi_e) / (1 - kappa e_h)``,

        e_h'   = V cos(theta) sin(psi_e)
        psi_e' = psi' - kappa s'
        e_v'   = cos(gamma) (V sin(theta) - m s')

    with ``psi'`` and ``theta'`` those of Eq. 4 under the tracker's inputs
    (:func:`guidance.tracking.track_accelerations` and :func:`guidance.kernel.controls`,
    the same functions the follower flies). Steady flight on the piece,
    ``(e_h, psi_e, e_v, theta) = (0, 0, 0, atan m)``, is an equilibrium thanks to the
    feed-forward. Linearized, the horizontal channel is
    ``e_h'' = -(K1 / V_c) e_h' - (R1 + kappa^2 V_c^2) e_h`` (``V_c = V cos gamma``): the arc
    stiffens it by ``(V_c / R)^2`` and so lowers its damping.

    Returns
    -------
    control.NonlinearIOSystem
        States ``e_h, psi_e, e_v, theta``; inputs ``r_h, r_v`` (the path shifted left and
        up, m); outputs ``e_h, e_v``.
    """
    gamma = math.atan(slope)
    cg = math.cos(gamma)
    g = gains
    V = params.V

    def updfcn(t, x, u, prm):
        e_h, psi_e, e_v, theta = (float(v) for v in x)
        a_h, a_v = track_accelerations(kernel.PY, e_v / cg, psi_e, theta, 0.0, e_h - float(u[0]), curvature,
                                       float(u[1]) / cg, slope, 0.0, g.K1, g.K2, g.R1, g.R2, g.los_limit, V)
        phi, eta, _, _ = kernel.controls(kernel.PY, a_h, a_v, theta, params)
        _, _, _, psi_dot, theta_dot = kernel.derivative(kernel.PY, psi_e, theta, (params.g / V) * math.tan(phi) * eta,
                                                        eta, V, params.g)
        ct = math.cos(theta)
        s_dot = V * ct * math.cos(psi_e) / (1.0 - curvature * e_h)
        return np.array([V * ct * math.sin(psi_e), psi_dot - curvature * s_dot,
                         cg * (V * math.sin(theta) - slope * s_dot), theta_dot])

    def outfcn(t, x, u, prm):
        return np.array([x[0], x[2]])

    return control.nlsys(updfcn, outfcn, states=["e_h", "psi_e", "e_v", "theta"], inputs=["r_h", "r_v"],
                         outputs=["e_h", "e_v"], name=name)


def analyze_tracker(gains: Gains = Gains(), params: UAVParams = UAVParams(), *, curvature: float = 0.0,
                    slope: float = 0.0) -> dict[str, Any]:
    """Linearize the tracker on a line (``curvature=0``) or an arc (``curvature=+-1/R``).

    Returns
    -------
    dict
        ``curvature``, ``slope``, ``equilibrium_residual`` (largest state rate at the
        equilibrium: 0 up to rounding), ``coupling`` (largest off-channel entry of ``A``),
        and for ``horizontal`` (``e_h, psi_e``) and ``vertical`` (``e_v, theta``): ``poles``,
        ``stable``, ``damping_ratio``, ``natural_frequency`` (rad/s), ``settling_time_linear``
        (s, 2 %), ``overshoot_linear`` (%).
    """
    sys = tracker_system(gains, params, curvature=curvature, slope=slope)
    x0 = np.array([0.0, 0.0, 0.0, math.atan(slope)])
    residual = float(np.abs(sys.dynamics(0.0, x0, np.zeros(2))).max())
    lin = control.linearize(sys, x0, np.zeros(2))
    A, B, C = np.asarray(lin.A), np.asarray(lin.B), np.asarray(lin.C)
    h, v = [0, 1], [2, 3]
    out: dict[str, Any] = {
        "curvature": float(curvature),
        "slope": float(slope),
        "equilibrium_residual": residual,
        "coupling": float(max(np.abs(A[np.ix_(h, v)]).max(), np.abs(A[np.ix_(v, h)]).max())),
    }
    for ch, idx, j in (("horizontal", h, 0), ("vertical", v, 1)):
        s = control.ss(A[np.ix_(idx, idx)], B[np.ix_(idx, [j])], C[np.ix_([j], idx)], 0.0)
        wn, zeta, poles = control.damp(s, doprint=False)
        stable = bool(np.max(np.real(np.asarray(poles))) < -1e-9)
        info = control.step_info(s) if stable else {"SettlingTime": math.inf, "Overshoot": math.nan}
        out[ch] = {
            "poles": [[float(p.real), float(p.imag)] for p in np.asarray(poles)],
            "stable": stable,
            "damping_ratio": float(np.min(zeta)),
            "natural_frequency": float(np.sqrt(np.prod(np.abs(np.asarray(poles))))),
            "settling_time_linear": float(info["SettlingTime"]),
            "overshoot_linear": float(info["Overshoot"]),
        }
    return out
