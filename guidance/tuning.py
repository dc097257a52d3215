"""Gain tuning and the deviation margin the planner needs (paper Section IV, last paragraph).

The standard corner set
-----------------------
:func:`corner_set` builds the path-following cases every gain set is judged on:
level horizontal turns of 30, 60, 90 and 120 degrees, and the vertical corners at
the flight-path limits (level to the maximum climb, maximum climb back to level,
level to the maximum descent, maximum descent back to level). Each case is three
waypoints: a ``lead`` metre segment flown from an aligned start, the corner, and a
``runout`` metre segment long enough for the UAV to settle.

Metrics (per case, :func:`corner_metrics`)
------------------------------------------
* ``max_dev``, ``rms_dev``, ``final_dev``: worst, RMS and final distance (m) from the
  waypoint polyline;
* ``settle``: time (s) from the switch onto the last segment until the distance to the
  polyline stays below ``band`` (1 m by default); ``nan`` if it never does (the
  corners onto a segment at a flight-path limit never do, see
  :attr:`CornerCase.recoverable`; aggregates of ``settle`` leave them out);
* ``overshoot``: how far (m) the UAV swings beyond the new segment's line, on the far
  side from where it came;
* ``peak_eta``, ``min_eta``, ``peak_bank``: the extremes of the inputs the law asks
  for, before the load factor and bank limits clip them (after the flight-path
  envelope protection, which is part of the vehicle's limits);
* ``effort``: control effort, ``integral |a| dt`` of the acceleration actually applied
  (m/s);
* ``saturated``: fraction of the time an input was clipped.

A gain set *meets the limits* when on every case the asked-for load factor stays in
``[eta_min, eta_max]`` and the asked-for bank within ``max_bank`` (except on the turns
sharper than 90 degrees, where any useful gain banks at the limit, see
:attr:`CornerCase.bank_may_saturate`), so the law does not rely on saturation on
the standard corners.

The deviation margin
--------------------
:func:`deviation_margin` is the worst ``max_dev`` over the corner set for given gains:
before the mission the gains are fixed, this deviation is computed, and
``Problem(..., clearance=margin)`` inflates every obstacle by it so that a planned
path whose segments avoid the inflated boxes is flown clear of the real ones
(as long as its corners are no sharper than the corner set's; for a given path
:func:`path_margin` flies that very path).

The tracker of the rounded geometry
-----------------------------------
With ``Problem(turn_radius=R)`` the planned path is the rounded geometry and the UAV
flies it with the tracker of :mod:`guidance.tracking`. :func:`flyable_corner_set` is its
corner set (turns 30-150 degrees and a right turn, corners into and out of 20-degree
climbs and descents, straight and in a turn, a first turn of 180 degrees from the start
heading), :func:`evaluate_tracking` flies it (per case: the worst distance from the
geometry, not from the polyline), and ``deviation_margin(..., turn_radius=R)`` is its
worst case: at most 2 m at ``R = 1.2 x`` the minimum turn radius and 12 m/s, for this
kinematic model (no wind, no roll lag). ``sweep(..., turn_radius=R)`` adds it per gain set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd

from .following import BatchResult, as_waypoints, polyline_distance, simulate_batch
from .law import Gains, applied_accelerations, asked_controls, segment_errors
from .laws import PursuitLOSBatch
from .model import UAVParams

__all__ = [
    "CornerCase",
    "corner_set",
    "corner_metrics",
    "fly_corners",
    "evaluate_gains",
    "sweep",
    "meets_limits",
    "recommend",
    "deviation_margin",
    "path_margin",
    "compare_laws",
    "TURN_ANGLES_DEG",
    "FIG3_WAYPOINTS",
    "fig3",
    "settling_time",
    "flyable_corner_set",
    "default_turn_radius",
    "tracking_metrics",
    "evaluate_tracking",
    "FLYABLE_TURNS_DEG",
    "FLYABLE_SLOPE_DEG",
    "TURN_RADIUS_FACTOR",
]

#: Horizontal turn angles of the standard corner set (degrees).
TURN_ANGLES_DEG = (30.0, 60.0, 90.0, 120.0)


@dataclass(frozen=True, eq=False)
class CornerCase:
    """One standard path-following case.

    Attributes
    ----------
    name : str
    waypoints : ndarray (3, 3)
    channel : str
        ``"horizontal"`` or ``"vertical"``: the plane of the corner.
    recoverable : bool
        False for the corners onto a segment *at* a flight-path limit (level to the
        maximum climb or descent): the UAV cuts the corner on the inside, ends up on
        the side of the new line it could only regain by flying steeper than the
        limit, and so flies parallel to it at a small steady offset instead of
        settling. Those cases count for the deviation (and the margin) but not for
        the settling time.
    bank_may_saturate : bool
        True for horizontal turns sharper than 90 degrees: their initial heading
        error alone asks for ``K1 * angle`` m/s^2, more than ``g tan(max_bank)`` for any
        useful ``K1`` (above 4.7 m/s^2/rad for 120 degrees at the default limits), so a
        turn at the bank limit is part of the manoeuvre there, not a tuning failure;
        :func:`meets_limits` does not hold the bank against such cases (the
        simulation includes the saturation, so the deviation still counts).
    start_heading : float or None, rad
        The UAV's initial heading; ``None``: aligned with the first segment.
    """

    name: str
    waypoints: np.ndarray
    channel: str
    recoverable: bool = True
    bank_may_saturate: bool = False
    start_heading: float | None = None

    @property
    def start_state(self) -> np.ndarray:
        """The start: first waypoint, pitch of the first segment, heading ``start_heading`` or the segment's."""
        err = segment_errors(np.r_[self.waypoints[0], 0.0, 0.0], self.waypoints[0], self.waypoints[1])
        psi = float(err.psi_s) if self.start_heading is None else float(self.start_heading)
        return np.r_[self.waypoints[0], psi, float(err.theta_s)]


def corner_set(
    params: UAVParams = UAVParams(),
    *,
    angles_deg: Sequence[float] = TURN_ANGLES_DEG,
    lead: float = 120.0,
    runout: float = 300.0,
    altitude: float = 300.0,
    vertical: bool = True,
) -> list[CornerCase]:
    """The standard corners (see the module docstring).

    Parameters
    ----------
    params : UAVParams
        Its ``max_climb`` and ``max_descent`` set the vertical corners.
    angles_deg : sequence of float
        Horizontal turn angles (left turns; the law is symmetric).
    lead, runout : float, m
        Lengths of the segments before and after the corner.
    altitude : float, m
    vertical : bool
        Include the four vertical corners.

    Returns
    -------
    list of CornerCase
    """
    cases = []
    for ang in angles_deg:
        t = math.radians(float(ang))
        w = np.array([[0.0, 0.0, altitude], [lead, 0.0, altitude],
                      [lead + runout * math.cos(t), runout * math.sin(t), altitude]])
        cases.append(CornerCase(f"turn {ang:g} deg", w, "horizontal", True, float(ang) > 90.0))
    if vertical:
        c, d = params.max_climb, params.max_descent
        cd, dd = math.degrees(c), math.degrees(d)
        up = np.array([math.cos(c), 0.0, math.sin(c)])
        dn = np.array([math.cos(d), 0.0, -math.sin(d)])
        p0 = np.array([0.0, 0.0, altitude])
        p1 = p0 + [lead, 0.0, 0.0]
        cases.append(CornerCase(f"level to climb {cd:.0f} deg", np.array([p0, p1, p1 + runout * up]), "vertical",
                                False))
        cases.append(CornerCase(f"level to descent {dd:.0f} deg", np.array([p0, p1, p1 + runout * dn]), "vertical",
                                False))
        q1 = p0 + lead * up
        cases.append(CornerCase(f"climb {cd:.0f} deg to level", np.array([p0, q1, q1 + [runout, 0.0, 0.0]]),
                                "vertical"))
        r1 = p0 + lead * dn
        cases.append(CornerCase(f"descent {dd:.0f} deg to level", np.array([p0, r1, r1 + [runout, 0.0, 0.0]]),
                                "vertical"))
    return cases


def corner_metrics(
    res: BatchResult, i: int, channel: str, params: UAVParams, *, band: float = 1.0, hold: float = 3.0
) -> dict[str, float]:
    """The metrics of UAV ``i`` of a batch run (module docstring).

    ``settle`` counts only if the UAV then stays within ``band`` for at least ``hold``
    seconds before the end of the run (else ``nan``).

    Returns
    -------
    dict
        ``max_dev, rms_dev, final_dev, settle, overshoot, peak_eta, min_eta, peak_bank (deg),
        effort, saturated, reached``.
    """
    act = res.active[:, i].copy()
    n = int(act.sum()) + (0 if act.all() else 1)
    n = max(2, min(n, len(res.t)))
    st = res.states[:n, i]
    w = res.waypoints[i]
    dist = polyline_distance(w, st[:, :3])
    dt = float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0
    idx = res.index[:n, i]
    k = w.shape[0] - 1
    on_last = np.nonzero(idx == k)[0]
    settle = math.nan
    overshoot = 0.0
    if len(on_last):
        j0 = int(on_last[0])
        bad = np.nonzero(dist[j0:] > band)[0]
        if len(bad) == 0:
            settle = 0.0
        elif res.t[n - 1] - res.t[j0 + bad[-1]] >= hold:
            settle = float(res.t[j0 + bad[-1] + 1] - res.t[j0])
        err = segment_errors(st[j0:], w[k - 1], w[k])
        e = err.e_h if channel == "horizontal" else err.e_v
        sgn = np.sign(e[0]) if e[0] != 0 else 1.0
        overshoot = float(max(0.0, np.max(-sgn * e)))
    ctrl = res.controls[:n, i]
    acc = res.accelerations[:n, i]
    bank_cmd, eta_cmd = asked_controls(acc[:, 0], acc[:, 1], st[:, 4], params)
    ah, av = applied_accelerations(ctrl[:, 0], ctrl[:, 1], st[:, 4], params)
    sat = (np.abs(eta_cmd - ctrl[:, 1]) > 1e-9) | (np.abs(bank_cmd - ctrl[:, 0]) > 1e-9)
    return {
        "max_dev": float(dist.max()),
        "final_dev": float(dist[-1]),
        "rms_dev": float(np.sqrt(np.mean(dist**2))),
        "settle": settle,
        "overshoot": overshoot,
        "peak_eta": float(eta_cmd[:-1].max()) if n > 2 else float(eta_cmd.max()),
        "min_eta": float(eta_cmd[:-1].min()) if n > 2 else float(eta_cmd.min()),
        "peak_bank": float(np.degrees(np.abs(bank_cmd).max())),
        "effort": float(np.sum(np.hypot(ah, av)[:-1]) * dt),
        "saturated": float(sat[:-1].mean()) if n > 2 else float(sat.mean()),
        "reached": bool(res.reached[i]),
    }


def fly_corners(
    law: Any,
    params: UAVParams,
    cases: Sequence[CornerCase],
    n_sets: int = 1,
    *,
    dt: float = 0.05,
    switch_radius: Any = None,
) -> BatchResult:
    """Fly every case with ``n_sets`` gain sets in one batch.

    UAV ``j * len(cases) + c`` flies case ``c`` with gain set ``j``; ``law``'s gains must
    then be arrays of that layout (or scalars when ``n_sets == 1``).
    """
    w = np.array([c.waypoints for c in cases] * n_sets)
    x0 = np.array([c.start_state for c in cases] * n_sets)
    t_max = (max(float(np.linalg.norm(np.diff(c.waypoints, axis=0), axis=1).sum()) for c in cases)
             / params.V * 1.6 + 20.0)
    return simulate_batch(w, law, params, x0, dt=dt, t_max=t_max, switch_radius=switch_radius)


def evaluate_gains(
    gain_sets: Sequence[Gains],
    params: UAVParams = UAVParams(),
    *,
    cases: Sequence[CornerCase] | None = None,
    dt: float = 0.05,
    band: float = 1.0,
) -> pd.DataFrame:
    """Fly the corner set with every gain set (one vectorized batch).

    Returns
    -------
    pandas.DataFrame
        One row per (gain set, case): ``set, K1, K2, R1, R2, case, channel`` and the
        :func:`corner_metrics`.
    """
    cases = corner_set(params) if cases is None else list(cases)
    gs = list(gain_sets)
    if not gs:
        raise ValueError("evaluate_gains: no gain sets given")
    nc = len(cases)

    def col(attr: str) -> np.ndarray:
        return np.repeat([getattr(g, attr) for g in gs], nc).astype(float)

    law = PursuitLOSBatch(col("K1"), col("K2"), col("R1"), col("R2"), col("los_limit"))
    radius = np.repeat([g.acceptance(params) for g in gs], nc)
    res = fly_corners(law, params, cases, len(gs), dt=dt, switch_radius=radius)
    rows = []
    for j, g in enumerate(gs):
        for c, case in enumerate(cases):
            m = corner_metrics(res, j * nc + c, case.channel, params, band=band)
            rows.append(
                {"set": j, "K1": g.K1, "K2": g.K2, "R1": g.R1, "R2": g.R2, "case": case.name, "channel": case.channel,
                 "recoverable": case.recoverable, **m,
                 "within_limits": _within(m, params, case.bank_may_saturate)}
            )
    return pd.DataFrame(rows)


def _within(m: Any, params: UAVParams, bank_exempt: bool) -> bool:
    """Whether one case's metrics ``m`` keep the asked-for load factor (and bank, unless exempt) in the limits."""
    eta_ok = m["peak_eta"] <= params.eta_max + 1e-9 and m["min_eta"] >= params.eta_min - 1e-9
    bank_ok = bank_exempt or m["peak_bank"] <= math.degrees(params.max_bank) + 1e-9
    return bool(eta_ok and bank_ok)


def meets_limits(per_case: pd.DataFrame) -> bool:
    """Whether one gain set's :func:`evaluate_gains` rows all stay within the limits.

    See the module docstring: asked-for load factor in range on every case, asked-for
    bank within the limit on every case but the turns sharper than 90 degrees.
    """
    return bool(per_case["within_limits"].all())


def sweep(K1_values: Iterable[float], K2_values: Iterable[float], R_values: Iterable[float],
          params: UAVParams = UAVParams(), *, dt: float = 0.05, band: float = 1.0, linear: bool = True,
          cases: Sequence[CornerCase] | None = None,
          turn_radius: float | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Sweep ``K1 x K2 x R`` (``R1 = R2 = R``) over the corner set.

    Parameters
    ----------
    K1_values, K2_values, R_values : iterables of float
    params : UAVParams
    dt : float, s
    band : float, m
        Settling band for the corner metrics.
    linear : bool
        Also linearize each gain set (:func:`guidance.linearize.analyze`, level
        segment, no nonlinear measurement) for the predicted settling time,
        overshoot, damping ratio and natural frequency per channel.
    cases : sequence of CornerCase, optional
    turn_radius : float, m, optional
        Also fly each gain set with the tracker of the rounded geometry on
        :func:`flyable_corner_set` (radius ``turn_radius``) and add its worst and RMS
        deviation from the geometry as ``track_dev`` and ``track_rms``.

    Returns
    -------
    summary : pandas.DataFrame
        One row per gain set: the gains, the worst case over the corner set of each
        metric (``max_dev``, ``settle`` (over the recoverable cases), ``overshoot``,
        ``peak_eta``, ``peak_bank``, the lowest ``min_eta``, mean ``rms_dev``, total
        ``effort``), ``meets_limits``, and the linear-model columns
        ``ts_h, ts_v, os_h, os_v, zeta_h, zeta_v, wn_h, wn_v``.
    per_case : pandas.DataFrame
        The :func:`evaluate_gains` rows.
    """
    grid = _gain_grid(K1_values, K2_values, R_values)
    per = evaluate_gains(grid, params, cases=cases, dt=dt, band=band)
    agg, per = _summarize_sets(per)
    if turn_radius is not None:
        tr = evaluate_tracking(grid, params, turn_radius=turn_radius).groupby("set")
        agg["track_dev"] = tr["max_dev"].max().to_numpy()
        agg["track_rms"] = tr["rms_dev"].mean().to_numpy()
    if linear:
        agg = pd.concat([agg, _linear_table(grid, params)], axis=1)
    return agg, per


def _gain_grid(K1_values: Iterable[float], K2_values: Iterable[float], R_values: Iterable[float]) -> list[Gains]:
    """The gain sets of :func:`sweep`: every ``(K1, K2, R)`` with ``R1 = R2 = R``, ``R`` varying fastest."""
    return [Gains(K1=float(k1), K2=float(k2), R1=float(r), R2=float(r))
            for k1 in K1_values for k2 in K2_values for r in R_values]


def _summarize_sets(per: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One row per gain set of :func:`evaluate_gains` rows ``per``: the worst cases and ``meets_limits``.

    ``settle`` is the worst over the recoverable cases (``nan`` if one never settles).
    Returns the summary and the rows (a copy of ``per``, as :func:`sweep` returns them).
    """
    per = per.assign(settle_r=per["settle"].where(per["recoverable"], 0.0))
    agg = per.groupby("set").agg(
        K1=("K1", "first"),
        K2=("K2", "first"),
        R1=("R1", "first"),
        R2=("R2", "first"),
        max_dev=("max_dev", "max"),
        rms_dev=("rms_dev", "mean"),
        settle=("settle_r", _max_or_nan),
        overshoot=("overshoot", "max"),
        peak_eta=("peak_eta", "max"),
        min_eta=("min_eta", "min"),
        peak_bank=("peak_bank", "max"),
        effort=("effort", "sum"),
        saturated=("saturated", "max"),
    )
    agg = agg.reset_index()
    per = per.drop(columns="settle_r")
    agg["meets_limits"] = [meets_limits(per[per["set"] == j]) for j in agg["set"]]
    return agg, per


def _max_or_nan(s: pd.Series) -> float:
    """The largest value, ``nan`` if any is missing."""
    return float(s.max()) if s.notna().all() else math.nan


def _linear_table(grid: Sequence[Gains], params: UAVParams) -> pd.DataFrame:
    """The linear-model columns of :func:`sweep`, one row per gain set (:func:`guidance.linearize.analyze`)."""
    from .linearize import analyze

    lin_rows = []
    for g in grid:
        a = analyze(g, params, measure=False)
        lin_rows.append(
            {
                "ts_h": a["horizontal"]["settling_time_linear"],
                "ts_v": a["vertical"]["settling_time_linear"],
                "os_h": a["horizontal"]["overshoot_linear"],
                "os_v": a["vertical"]["overshoot_linear"],
                "zeta_h": a["horizontal"]["damping_ratio"],
                "zeta_v": a["vertical"]["damping_ratio"],
                "wn_h": a["horizontal"]["natural_frequency"],
                "wn_v": a["vertical"]["natural_frequency"],
            }
        )
    return pd.DataFrame(lin_rows)


def recommend(summary: pd.DataFrame) -> pd.Series:
    """The recommended gain set of a :func:`sweep` summary.

    Among the gain sets that meet the limits and settle on every corner, the one
    with the shortest worst-case corner settling time; ties (within 5 %) are broken
    by the smaller worst deviation. If none meets the limits, the same rule over all
    gain sets that settle, preferring the least saturation.

    Raises
    ------
    ValueError
        If no gain set settles on every corner.
    """
    ok = summary[summary["settle"].notna()]
    if ok.empty:
        raise ValueError("recommend: no gain set settles on every corner of the set")
    good = ok[ok["meets_limits"]]
    pool = good if not good.empty else ok[ok["saturated"] <= ok["saturated"].min() + 1e-9]
    best = pool["settle"].min()
    near = pool[pool["settle"] <= best * 1.05]
    return near.sort_values(["max_dev", "settle"]).iloc[0]


#: Turn angles (degrees) of the corner set the tracker is judged on (:func:`flyable_corner_set`).
FLYABLE_TURNS_DEG = (30.0, 60.0, 90.0, 120.0, 150.0)
#: Slope (degrees) of the climbs and descents of :func:`flyable_corner_set`.
FLYABLE_SLOPE_DEG = 20.0
#: Turn radius headroom of the tracker's corner set: ``R = 1.2 x`` the minimum turn radius.
TURN_RADIUS_FACTOR = 1.2


def flyable_corner_set(
    params: UAVParams = UAVParams(),
    *,
    angles_deg: Sequence[float] = FLYABLE_TURNS_DEG,
    slope_deg: float = FLYABLE_SLOPE_DEG,
    lead: float = 120.0,
    runout: float = 300.0,
    altitude: float = 300.0,
) -> list[CornerCase]:
    """The corners the tracker of the rounded geometry is judged on (:mod:`guidance.tracking`).

    Level left turns of ``angles_deg`` and one right turn of 90 degrees; straight corners
    into and out of a climb and a descent of ``slope_deg``; 90-degree turns into and out
    of that climb and descent; and a first turn of 180 degrees from the start heading
    (the UAV heads away from the first waypoint, then turns 90 degrees there). Every
    case starts on its geometry (at the first waypoint, with the start heading and the
    first segment's pitch).

    The slope: a change of slope ``dm`` at a corner must be smoothed by the tracker
    (the load factor limits the pitch rate), which costs a vertical deviation growing
    like ``dm^2`` (:mod:`guidance.tracking`); 20 degrees keeps it within the 2 m bound
    with a turn at ``1.2 x`` the minimum radius; 30 and 40 degree slope changes in a turn
    deviate more (see the README).
    """
    cases = []
    h = altitude
    for ang in list(angles_deg) + [-90.0]:
        t = math.radians(float(ang))
        w = np.array([[0.0, 0.0, h], [lead, 0.0, h], [lead + runout * math.cos(t), runout * math.sin(t), h]])
        name = f"turn {ang:g} deg" if ang > 0 else f"right turn {-ang:g} deg"
        cases.append(CornerCase(name, w, "horizontal", True, abs(float(ang)) > 90.0))
    c = math.tan(math.radians(float(slope_deg)))
    sd = f"{float(slope_deg):g} deg"
    for label, z1, z2 in (("level to climb", 0.0, runout * c), ("level to descent", 0.0, -runout * c),
                          ("climb to level", lead * c, lead * c), ("descent to level", -lead * c, -lead * c)):
        straight = np.array([[0.0, 0.0, h], [lead, 0.0, h + z1],
                             [lead + runout, 0.0, h + z1 + (z2 if z1 == 0 else 0.0)]])
        turned = np.array([[0.0, 0.0, h], [lead, 0.0, h + z1], [lead, runout, h + z1 + (z2 if z1 == 0 else 0.0)]])
        cases.append(CornerCase(f"{label} {sd}", straight, "vertical"))
        cases.append(CornerCase(f"turn 90 deg, {label} {sd}", turned, "horizontal"))
    w = np.array([[0.0, 0.0, h], [lead + 30.0, 0.0, h], [lead + 30.0, runout, h]])
    cases.append(CornerCase("first turn 180 deg", w, "horizontal", True, True, start_heading=math.pi))
    return cases


def default_turn_radius(params: UAVParams = UAVParams()) -> float:
    """The turn radius the tracker's corner set is flown with: ``1.2 x`` the minimum turn radius (m)."""
    return TURN_RADIUS_FACTOR * params.min_turn_radius


def tracking_metrics(
    case: CornerCase, gains: Gains, params: UAVParams, turn_radius: float, *, dt: float = 0.1
) -> dict[str, Any]:
    """Fly ``case`` on its rounded geometry (radius ``turn_radius``) with the tracker; the metrics.

    Returns
    -------
    dict
        ``max_dev`` (worst distance from the planned geometry, m; the last step's overrun
        past the end is not counted, :func:`guidance.tracking.geometry_distance`),
        ``rms_dev``, ``peak_bank`` (deg, asked for), ``peak_eta``, ``min_eta`` (asked
        for), ``saturated`` (fraction of steps with an input clipped), ``reached``.
    """
    from planners.flyable import flyable_path

    from .following import follow
    from .tracking import geometry_distance

    x0 = case.start_state
    tr = follow(case.waypoints, params.V, gains, dt, float(x0[3]), float(x0[4]), params=params,
                turn_radius=turn_radius)
    geo = flyable_path(case.waypoints, turn_radius, float(x0[3]))
    dist = geometry_distance(geo, tr.positions, overrun=2.0 * params.V * dt)
    bank_cmd, eta_cmd = asked_controls(tr.accelerations[:, 0], tr.accelerations[:, 1], tr.states[:, 4], params)
    sat = (np.abs(eta_cmd - tr.controls[:, 1]) > 1e-9) | (np.abs(bank_cmd - tr.controls[:, 0]) > 1e-9)
    return {
        "max_dev": float(dist.max()),
        "rms_dev": float(np.sqrt(np.mean(dist**2))),
        "peak_bank": float(np.degrees(np.abs(bank_cmd[:-1]).max())),
        "peak_eta": float(eta_cmd[:-1].max()),
        "min_eta": float(eta_cmd[:-1].min()),
        "saturated": float(sat[:-1].mean()),
        "reached": bool(tr.reached),
    }


def evaluate_tracking(
    gain_sets: Sequence[Gains],
    params: UAVParams = UAVParams(),
    *,
    turn_radius: float | None = None,
    cases: Sequence[CornerCase] | None = None,
    dt: float = 0.1,
) -> pd.DataFrame:
    """Fly the tracker's corner set (:func:`flyable_corner_set`) with every gain set.

    Parameters
    ----------
    gain_sets : sequence of Gains
    params : UAVParams
    turn_radius : float, m, optional
        Default :func:`default_turn_radius` (1.2 x the minimum).
    cases : sequence of CornerCase, optional
    dt : float, s
        The mission's step (0.1 s) by default.

    Returns
    -------
    pandas.DataFrame
        One row per (gain set, case): ``set, K1, K2, R1, R2, case, turn_radius`` and the
        :func:`tracking_metrics`.
    """
    r = default_turn_radius(params) if turn_radius is None else float(turn_radius)
    cases = flyable_corner_set(params) if cases is None else list(cases)
    gs = list(gain_sets)
    if not gs:
        raise ValueError("evaluate_tracking: no gain sets given")
    rows = []
    for j, g in enumerate(gs):
        for case in cases:
            m = tracking_metrics(case, g, params, r, dt=dt)
            rows.append({"set": j, "K1": g.K1, "K2": g.K2, "R1": g.R1, "R2": g.R2, "case": case.name,
                         "turn_radius": r, **m})
    return pd.DataFrame(rows)


def deviation_margin(
    gains: Gains = Gains(),
    params: UAVParams = UAVParams(),
    *,
    cases: Sequence[CornerCase] | None = None,
    dt: float = 0.05,
    turn_radius: float | None = None,
) -> float:
    """Worst deviation (m) from the planned path over the standard corner set.

    Parameters
    ----------
    gains : Gains
    params : UAVParams
    cases : sequence of CornerCase, optional
        Default :func:`corner_set` (turns up to 120 degrees, climbs and descents at
        the limits), or :func:`flyable_corner_set` with ``turn_radius``.
    dt : float, s
    turn_radius : float, m, optional
        ``None``: the polyline law's deviation from the waypoint polyline. A radius:
        the tracker's deviation from the rounded geometry of
        ``Problem(turn_radius=turn_radius)`` (for this kinematic model: no wind, no roll lag).

    Returns
    -------
    float
        The clearance to give :class:`planners.Problem` for these gains.
    """
    if turn_radius is not None:
        return float(evaluate_tracking([gains], params, turn_radius=turn_radius, cases=cases, dt=dt)["max_dev"].max())
    per = evaluate_gains([gains], params, cases=cases, dt=dt)
    return float(per["max_dev"].max())


def path_margin(
    waypoints: Any, gains: Gains = Gains(), params: UAVParams = UAVParams(), *, dt: float = 0.05, state: Any = None
) -> float:
    """Worst deviation (m) when flying this very path (aligned start unless ``state``)."""
    from .following import follow, path_deviation

    w = as_waypoints(waypoints)
    if state is None:
        err = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
        heading, pitch = float(err.psi_s), float(np.clip(err.theta_s, -params.max_descent, params.max_climb))
    else:
        s = np.asarray(state, dtype=float).reshape(5)
        heading, pitch = float(s[3]), float(s[4])
    traj = follow(w, params.V, gains, dt, heading, pitch, params=params)
    return path_deviation(w, traj)


def _worst_settle(rows: pd.DataFrame) -> float:
    """Worst settling time over the recoverable cases of ``rows``, ``nan`` if one never settles."""
    r = rows[rows["recoverable"]]["settle"]
    return float(r.max()) if r.notna().all() else math.nan


def compare_laws(
    laws: Sequence[Any],
    params: UAVParams = UAVParams(),
    *,
    cases: Sequence[CornerCase] | None = None,
    dt: float = 0.05,
    band: float = 1.0,
    switch_radius: float | None = None,
    batches: dict[str, BatchResult] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Fly the corner set with each law (same model, limits and switching).

    ``batches``, if given, receives each law's :class:`BatchResult` under its name (UAV
    ``c`` of a batch flew case ``c``).

    Returns
    -------
    table : pandas.DataFrame
        One row per law: ``law``, ``rms_xtrack`` (mean over cases of the RMS distance),
        ``max_xtrack`` (worst), ``settle`` (worst over the recoverable cases, ``nan`` if
        one of them never settles), ``settled_cases`` (of the recoverable ones), ``effort``
        (total ``integral |a| dt`` over the cases, m/s), ``peak_eta`` (asked for), ``peak_bank``
        (deg, asked for), ``saturated``.
    per_case : pandas.DataFrame
    """
    cases = corner_set(params) if cases is None else list(cases)
    rows = []
    for law in laws:
        res = fly_corners(law, params, cases, 1, dt=dt, switch_radius=switch_radius)
        if batches is not None:
            batches[law.name] = res
        for c, case in enumerate(cases):
            m = corner_metrics(res, c, case.channel, params, band=band)
            rows.append({"law": law.name, "case": case.name, "recoverable": case.recoverable, **m})
    per = pd.DataFrame(rows)
    order = [law.name for law in laws]
    g = per.groupby("law", sort=False)
    table = pd.DataFrame(
        {
            "law": order,
            "rms_xtrack": [float(g.get_group(n)["rms_dev"].mean()) for n in order],
            "max_xtrack": [float(g.get_group(n)["max_dev"].max()) for n in order],
            "settle": [_worst_settle(g.get_group(n)) for n in order],
            "settled_cases": [
                f"{int((g.get_group(n)['settle'].notna() & g.get_group(n)['recoverable']).sum())}"
                f"/{sum(c.recoverable for c in cases)}"
                for n in order
            ],
            "effort": [float(g.get_group(n)["effort"].sum()) for n in order],
            "peak_eta": [float(g.get_group(n)["peak_eta"].max()) for n in order],
            "peak_bank": [float(g.get_group(n)["peak_bank"].max()) for n in order],
            "saturated": [float(g.get_group(n)["saturated"].max()) for n in order],
        }
    )
    return table, per


#: The paper's Fig. 3 segment.
FIG3_WAYPOINTS = ((0.0, 0.0, 0.0), (200.0, 200.0, 200.0))


def settling_time(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """First time after which ``|x| <= band`` for the rest of the record (``nan`` if never)."""
    bad = np.nonzero(np.abs(np.asarray(x)) > band)[0]
    if len(bad) == 0:
        return 0.0
    if bad[-1] == len(x) - 1:
        return math.nan
    return float(t[bad[-1] + 1])


def fig3(gains: Gains = Gains(), params: UAVParams = UAVParams(), *, dt: float = 0.02) -> tuple[Any, dict[str, float]]:
    """The paper's Fig. 3: from ``[0, 0, 0]`` with heading and pitch 0, fly ``[0,0,0] -> [200,200,200]``.

    Returns
    -------
    trajectory : Trajectory
    metrics : dict
        ``settling_time`` (s, distance to the segment stays below 1 m), ``settle_heading``
        and ``settle_pitch`` (s, within 1 deg of the segment's angles), ``settle_eta`` (s,
        within 0.01 of 1), ``final_heading_deg``, ``final_pitch_deg``, ``final_eta``,
        ``segment_heading_deg``, ``segment_pitch_deg``, ``max_deviation`` (m),
        ``peak_eta``, ``peak_bank_deg``, ``flight_time`` (s).
    """
    from .following import follow

    w = np.array(FIG3_WAYPOINTS)
    traj = follow(w, params.V, gains, dt, 0.0, 0.0, params=params)
    err = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
    psi_s, th_s = float(err.psi_s), float(err.theta_s)
    dist = polyline_distance(w, traj.positions)
    t = traj.t
    st = traj.states
    eta = traj.controls[:, 1]
    m = {
        "settling_time": settling_time(t, dist, 1.0),
        "settle_heading": settling_time(t, np.degrees(st[:, 3] - psi_s), 1.0),
        "settle_pitch": settling_time(t, np.degrees(st[:, 4] - th_s), 1.0),
        "settle_eta": settling_time(t, eta - 1.0, 0.01),
        "final_heading_deg": float(np.degrees(st[-1, 3])),
        "final_pitch_deg": float(np.degrees(st[-1, 4])),
        "final_eta": float(eta[-1]),
        "segment_heading_deg": math.degrees(psi_s),
        "segment_pitch_deg": math.degrees(th_s),
        "max_deviation": float(dist.max()),
        "peak_eta": float(eta.max()),
        "peak_bank_deg": float(np.degrees(np.abs(traj.controls[:, 0]).max())),
        "flight_time": float(t[-1]),
    }
    return traj, m
