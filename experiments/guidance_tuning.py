"""Guidance experiments: the Fig. 3 case, the gain sweep, the law comparison.

Runnable as ``python -m experiments.guidance_tuning --out DIR [--quick]`` (all three);
``uavplan guidance`` calls the same functions one at a time. Every file is written
atomically through :mod:`experiments.io` after the inputs were validated.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from guidance import Gains, UAVParams
from guidance.linearize import analyze
from guidance.laws import comparison_laws
from guidance.tuning import (
    compare_laws,
    corner_set,
    deviation_margin,
    fig3,
    fly_corners,
    recommend,
    sweep,
)
from guidance.laws import PursuitLOSBatch
from guidance.tuning import default_turn_radius, evaluate_tracking, flyable_corner_set

from .script_args import ScriptParser
from .io import ensure_out_dir, save_figure, write_csv, write_json, write_text

__all__ = [
    "run_fig3",
    "run_sweep",
    "run_compare",
    "run_tracking",
    "linearization_table",
    "linearization_grid",
    "markdown_table",
    "main",
    "SWEEP_GRID",
    "QUICK_GRID",
]

#: Full sweep grid: K1 values, K2 values, R values (R1 = R2 = R).
SWEEP_GRID = ((2.5, 5.0, 10.0, 20.0, 40.0), (2.5, 5.0, 10.0, 20.0, 40.0), (0.1, 0.25, 0.5, 1.0))
#: Quick grid (tests, ``--quick``).
QUICK_GRID = ((5.0, 10.0, 20.0), (5.0, 10.0, 20.0), (0.25, 0.5))


def _fmt(v: Any, digits: int = 2) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(float(v)):
            return "n/s" if math.isnan(float(v)) else "inf"
        return f"{float(v):.{digits}f}"
    return str(v)


def markdown_table(frame: pd.DataFrame, digits: int = 2) -> str:
    """A GitHub Markdown table of ``frame`` (no index); NaN shows as ``n/s`` (not settled)."""
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "| " + " | ".join("---" for _ in cols) + " |"]
    for _, r in frame.iterrows():
        lines.append("| " + " | ".join(_fmt(r[c], digits) for c in frame.columns) + " |")
    return "\n".join(lines) + "\n"


def _json_ready(a: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in a.items() if not k.startswith("_")}


def run_fig3(
    out: Path, gains: Gains = Gains(), params: UAVParams = UAVParams(), *, dt: float = 0.02, lin_dt: float = 0.01, dpi: int = 120
) -> dict[str, Any]:
    """Reproduce Fig. 3 and linearize along its segment; write the contract files.

    Writes ``trajectory.csv`` (``t, x, y, z, psi, theta, phi, eta``), ``linearization.json``
    (per channel: poles, damping ratio, natural frequency, settling time of the linear
    model and of the nonlinear simulation; the same for a level segment under
    ``level``), ``fig3.json`` (the Fig. 3 numbers), ``fig3_trajectory.png``,
    ``fig3_states.png`` and ``step_responses.png``.

    Returns
    -------
    dict
        ``metrics`` (Fig. 3 numbers), ``linearization`` (Fig. 3 direction) and
        ``level`` (level segment) analyses, ``files``.
    """
    from guidance.plots import states_figure, step_response_figure, trajectory_3d_figure

    out = ensure_out_dir(out)
    traj, m = fig3(gains, params, dt=dt)
    lin = analyze(gains, params, direction=(1.0, 1.0, 1.0), dt=lin_dt)
    lev = analyze(gains, params, direction=(1.0, 0.0, 0.0), dt=lin_dt)
    write_csv(out / "trajectory.csv", traj.to_frame())
    doc = _json_ready(lin)
    doc["note"] = (
        "Closed loop (Eq. 4 model + pursuit/LOS law) linearized with python-control about steady flight "
        f"along the Fig. 3 direction, {lin['distance_to_waypoint']:.0f} m before the pursued waypoint; inputs "
        "r_h, r_v shift the path sideways, outputs e_h, e_v are the deviations. settling_time_linear from "
        "control.step_info (2 % band); settling_time_nonlinear from the RK4 simulation of the same law starting "
        "1 m off the path (2 % of the offset)."
    )
    doc["level"] = _json_ready(lev)
    write_json(out / "linearization.json", doc)
    write_json(out / "fig3.json", {"gains": gains.as_dict(), "speed": params.V, "dt": dt, **m})
    seg = (math.radians(m["segment_heading_deg"]), math.radians(m["segment_pitch_deg"]))
    save_figure(out / "fig3_trajectory.png", trajectory_3d_figure(traj, title=f"Fig. 3: K1 = {gains.K1:g}, K2 = {gains.K2:g}, V = {params.V:g} m/s"), dpi=dpi)
    save_figure(out / "fig3_states.png", states_figure(traj, reference=seg, title=f"Fig. 3: on the path (< 1 m) after {m['settling_time']:.2f} s"), dpi=dpi)
    save_figure(out / "step_responses.png", step_response_figure(lin, title="Fig. 3 direction: 1 m sideways jump of the path, linear vs nonlinear"), dpi=dpi)
    files = ["trajectory.csv", "linearization.json", "fig3.json", "fig3_trajectory.png", "fig3_states.png", "step_responses.png"]
    return {"metrics": m, "linearization": lin, "level": lev, "trajectory": traj, "files": files}


def linearization_table(analyses: Sequence[tuple[str, dict[str, Any]]]) -> pd.DataFrame:
    """Rows (case, channel): poles, damping ratio, natural frequency, predicted and measured settling."""
    rows = []
    for name, a in analyses:
        for ch in ("horizontal", "vertical"):
            r = a[ch]
            p = r["poles"][0]
            rows.append(
                {
                    "segment": name,
                    "channel": ch,
                    "poles": f"{p[0]:.3f} ± {abs(p[1]):.3f}j" if abs(p[1]) > 1e-9 else ", ".join(f"{q[0]:.3f}" for q in r["poles"]),
                    "zeta": r["damping_ratio"],
                    "wn (rad/s)": r["natural_frequency"],
                    "Ts linear (s)": r["settling_time_linear"],
                    "Ts nonlinear (s)": r.get("settling_time_nonlinear", math.nan),
                    "difference": f"{100 * r.get('relative_difference', math.nan):.1f} %",
                    "overshoot lin/nonlin (%)": f"{r['overshoot_linear']:.1f} / {r.get('overshoot_nonlinear', math.nan):.1f}",
                }
            )
    return pd.DataFrame(rows)


def linearization_grid(
    params: UAVParams = UAVParams(),
    K_values: Sequence[float] = (2.5, 5.0, 10.0, 20.0, 40.0),
    R_values: Sequence[float] = (0.1, 0.25, 0.5, 1.0),
    *,
    dt: float = 0.02,
    distance: float = 2000.0,
) -> pd.DataFrame:
    """Linear against nonlinear settling time over a grid of gains (level segment, K1 = K2, R1 = R2).

    Each row also names the likely cause when the two differ by more than 3 %: a
    lightly damped loop (``zeta < 0.3``: the 2 % band is left on a response peak, so the
    settling time moves in steps of half a damped period) or a slow one (the pursued waypoint comes ``V Ts`` metres closer
    while it settles, so the pursuit stiffness ``K / D`` grows).

    Returns
    -------
    pandas.DataFrame
        ``K, R, zeta, wn, ts_linear, ts_nonlinear, difference, cause`` (horizontal channel;
        in level flight with equal gains the vertical channel is the same system).
    """
    rows = []
    for k in K_values:
        for r in R_values:
            a = analyze(Gains(K1=float(k), K2=float(k), R1=float(r), R2=float(r)), params, dt=dt, distance=distance, t_end=240.0)
            h = a["horizontal"]
            diff = h["relative_difference"]
            cause = ""
            if diff > 0.03:
                travelled = params.V * h["settling_time_linear"]
                z, wn = h["damping_ratio"], h["natural_frequency"]
                if z < 0.3:
                    half = math.pi / (wn * math.sqrt(1.0 - z * z))
                    cause = f"lightly damped (zeta {z:.2f}): the band is left on a peak, settling moves in steps of {half:.1f} s"
                elif travelled > 0.2 * distance:
                    cause = f"slow: D shrinks by {travelled:.0f} of {distance:.0f} m while settling, K/D grows"
                else:
                    cause = "discretization and band edge"
            rows.append(
                {
                    "K": float(k),
                    "R": float(r),
                    "zeta": h["damping_ratio"],
                    "wn": h["natural_frequency"],
                    "ts_linear": h["settling_time_linear"],
                    "ts_nonlinear": h["settling_time_nonlinear"],
                    "difference": diff,
                    "cause": cause,
                }
            )
    return pd.DataFrame(rows)


def _pole_rows(params: UAVParams, K_values: Sequence[float], R_values: Sequence[float]) -> pd.DataFrame:
    rows = []
    for r in R_values:
        for k in K_values:
            a = analyze(Gains(K1=float(k), K2=float(k), R1=float(r), R2=float(r)), params, measure=False)
            for p in a["horizontal"]["poles"]:
                rows.append({"K1": float(k), "R1": float(r), "re": p[0], "im": p[1]})
    return pd.DataFrame(rows)


def _tracking_figure(gains: Gains, params: UAVParams, turn_radius: float, names: Sequence[str], dt: float):
    """Plan views (and one side view) of the tracker on some corners: geometry against flight."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from guidance import follow
    from guidance.tracking import geometry_distance
    from planners.flyable import flyable_path

    cases = {c.name: c for c in flyable_corner_set(params)}
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 4.2))
    for ax, name in zip(np.atleast_1d(axes), names):
        c = cases[name]
        x0 = c.start_state
        tr = follow(c.waypoints, params.V, gains, dt, float(x0[3]), float(x0[4]), params=params, turn_radius=turn_radius)
        geo = flyable_path(c.waypoints, turn_radius, float(x0[3]))
        dense = geo.densify(0.01)
        dev = geometry_distance(geo, tr.positions, overrun=2.0 * params.V * dt).max()
        side = c.channel == "vertical"
        i, j = (0, 2) if side else (0, 1)
        ax.plot(c.waypoints[:, i], c.waypoints[:, j], ":", color="0.6", label="waypoints")
        ax.plot(dense[:, i], dense[:, j], "-", color="C0", lw=3, alpha=0.5, label=f"geometry (R = {turn_radius:.1f} m)")
        ax.plot(tr.positions[:, i], tr.positions[:, j], "-", color="C3", lw=1, label="flown")
        ax.set_title(f"{name}: worst {dev:.2f} m", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)" if side else "y (m)")
        ax.set_aspect("equal", adjustable="datalim")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def run_tracking(
    out: Path, gains: Gains = Gains(), params: UAVParams = UAVParams(), *, turn_radius: float | None = None,
    dt: float = 0.1, dpi: int = 120,
) -> dict[str, Any]:
    """The tracker of the rounded geometry on its corner set; its linearization on a line and on arcs.

    Writes ``tracking.csv`` and ``tracking.md`` (per corner: worst and RMS deviation from the
    planned geometry, asked-for bank and load factor), ``tracking_linearization.json``
    (line, left and right arc, climbing arc: poles, damping ratio, natural frequency,
    linear settling time) and ``tracking.png``. The bound is for the kinematic model
    (no wind, no roll lag).

    Returns
    -------
    dict
        ``per_case`` (DataFrame), ``margin`` (worst deviation, m), ``turn_radius``,
        ``linearization``, ``files``.
    """
    from guidance.linearize import analyze_tracker

    out = ensure_out_dir(out)
    r = default_turn_radius(params) if turn_radius is None else float(turn_radius)
    per = evaluate_tracking([gains], params, turn_radius=r, dt=dt).drop(columns=["set"])
    cols = ["case", "max_dev", "rms_dev", "peak_bank", "min_eta", "peak_eta", "saturated", "reached"]
    write_csv(out / "tracking.csv", per)
    write_text(out / "tracking.md", markdown_table(per[cols], digits=3))
    slope = math.tan(math.radians(20.0))
    lin = {name: analyze_tracker(gains, params, curvature=k, slope=m)
           for name, k, m in (("line", 0.0, 0.0), ("left arc", 1.0 / r, 0.0), ("right arc", -1.0 / r, 0.0),
                              ("left arc climbing 20 deg", 1.0 / r, slope))}
    write_json(out / "tracking_linearization.json", {
        "turn_radius_m": r, "speed": params.V, "gains": gains.as_dict(),
        "note": "tracker linearized in path (Frenet) coordinates about steady flight on the piece; "
                "horizontal e_h'' = -(K1/Vc) e_h' - (R1 + (Vc/R)^2) e_h on an arc",
        **lin})
    names = ["turn 150 deg", "first turn 180 deg", "turn 90 deg, level to descent 20 deg", "level to descent 20 deg"]
    save_figure(out / "tracking.png", _tracking_figure(gains, params, r, names, dt), dpi=dpi)
    files = ["tracking.csv", "tracking.md", "tracking_linearization.json", "tracking.png"]
    return {"per_case": per, "margin": float(per["max_dev"].max()), "turn_radius": r, "linearization": lin, "files": files}


def run_sweep(
    out: Path, params: UAVParams = UAVParams(), *, quick: bool = False, dt: float = 0.05, dpi: int = 120,
    turn_radius: float | None = None,
) -> dict[str, Any]:
    """The gain sweep over the corner set; write tables and figures.

    Every gain set is also flown with the tracker of the rounded geometry (radius
    ``turn_radius``, default 1.2 x the minimum): ``track_dev`` in ``sweep.csv``, and the
    recommended gains' :func:`run_tracking` files.

    Writes ``sweep.csv`` (one row per gain set), ``sweep_cases.csv`` (per case),
    ``limits.csv``/``limits.md`` (the gain sets that meet the limits), ``recommended.json``
    (recommended gains, their deviation margin and per-case metrics), ``heatmap.png``
    (worst settling time and peak load factor over (K1, K2)), ``pole_map.png``,
    ``step_responses.png`` (linear step responses around the recommended gains) and
    ``corners.png`` (the recommended gains on the corner set).
    """
    import control

    from guidance.linearize import linear_channels
    from guidance.plots import corners_figure, gain_step_figure, heatmap_figure, pole_map_figure

    out = ensure_out_dir(out)
    k1s, k2s, rs = QUICK_GRID if quick else SWEEP_GRID
    r = default_turn_radius(params) if turn_radius is None else float(turn_radius)
    summary, per = sweep(k1s, k2s, rs, params, dt=dt, turn_radius=r)
    write_csv(out / "sweep.csv", summary)
    write_csv(out / "sweep_cases.csv", per)
    cols = ["K1", "K2", "R1", "R2", "settle", "max_dev", "track_dev", "overshoot", "peak_eta", "min_eta", "peak_bank", "ts_h", "zeta_h", "ts_v", "zeta_v"]
    ok = summary[summary["meets_limits"]].sort_values(["settle", "max_dev"])[cols]
    write_csv(out / "limits.csv", ok)
    write_text(out / "limits.md", markdown_table(ok))
    rec = recommend(summary)
    g = Gains(K1=float(rec["K1"]), K2=float(rec["K2"]), R1=float(rec["R1"]), R2=float(rec["R2"]))
    cases = corner_set(params)
    margin = deviation_margin(g, params, dt=dt)
    rec_cases = per[per["set"] == rec["set"]].drop(columns=["set"])
    write_json(
        out / "recommended.json",
        {
            "gains": g.as_dict(),
            "deviation_margin_m": margin,
            "worst_settling_s": float(rec["settle"]),
            "max_deviation_m": float(rec["max_dev"]),
            "peak_eta": float(rec["peak_eta"]),
            "min_eta": float(rec["min_eta"]),
            "peak_bank_deg": float(rec["peak_bank"]),
            "linear": {k: float(rec[k]) for k in ("ts_h", "ts_v", "zeta_h", "zeta_v", "wn_h", "wn_v") if k in rec},
            "rule": "shortest worst-case corner settling among the gain sets within the limits; ties (5 %) by smaller deviation",
            "cases": rec_cases.to_dict(orient="records"),
            "tracking": {
                "turn_radius_m": r,
                "deviation_margin_m": float(rec["track_dev"]),
                "note": "worst distance from the rounded geometry of Problem(turn_radius=R) over the flyable corner set, "
                        "tracker at the mission step 0.1 s; kinematic model, no wind, no roll lag",
            },
        },
    )
    r_mid = float(rec["R1"])
    save_figure(out / "heatmap.png", heatmap_figure(summary, r_mid, title=f"corner set at R1 = R2 = {r_mid:g} 1/s^2 (n/s: a corner never settles)"), dpi=dpi)
    kk = np.array([2.0, 5.0, 10.0, 20.0, 40.0]) if quick else np.geomspace(1.0, 60.0, 14)
    save_figure(out / "pole_map.png", pole_map_figure(_pole_rows(params, kk, rs)), dpi=dpi)
    curves = []
    T = np.linspace(0.0, 40.0, 801)
    for label, gs in [
        (f"K1 = {k:g}, R1 = {g.R1:g}", Gains(K1=k, K2=g.K2, R1=g.R1, R2=g.R2)) for k in (5.0, g.K1, 2 * g.K1)
    ] + [(f"K1 = {g.K1:g}, R1 = {r:g}", Gains(K1=g.K1, K2=g.K2, R1=r, R2=g.R2)) for r in (g.R1 / 2, 2 * g.R1)]:
        resp = control.step_response(linear_channels(gs, params)["horizontal"], T=T)
        curves.append((label, np.asarray(resp.time), np.asarray(resp.outputs).reshape(-1)))
    save_figure(out / "step_responses.png", gain_step_figure(curves, title="linearized horizontal channel, level flight: K sets the decay, R the damping"), dpi=dpi)
    law = PursuitLOSBatch(g.K1, g.K2, g.R1, g.R2, g.los_limit)
    batch = fly_corners(law, params, cases, 1, dt=dt, switch_radius=g.acceptance(params))
    save_figure(out / "corners.png", corners_figure(batch, cases, title=f"recommended gains K1 = {g.K1:g}, K2 = {g.K2:g}, R = {g.R1:g}: margin {margin:.1f} m"), dpi=dpi)
    trk = run_tracking(out, g, params, turn_radius=r, dpi=dpi)
    files = ["sweep.csv", "sweep_cases.csv", "limits.csv", "limits.md", "recommended.json", "heatmap.png", "pole_map.png",
             "step_responses.png", "corners.png"] + trk["files"]
    return {"summary": summary, "per_case": per, "limits": ok, "recommended": rec, "gains": g, "margin": margin,
            "tracking": trk, "files": files}


def run_compare(out: Path, gains: Gains = Gains(), params: UAVParams = UAVParams(), *, dt: float = 0.05, dpi: int = 120) -> dict[str, Any]:
    """Fly the corner set with every comparison law; write ``laws.csv``, ``laws.md``, ``laws_cases.csv``, ``laws.png``."""
    from guidance.plots import laws_figure

    out = ensure_out_dir(out)
    laws = comparison_laws(gains, params)
    cases = corner_set(params)
    batches: dict[str, Any] = {}
    table, per = compare_laws(laws, params, cases=cases, dt=dt, switch_radius=gains.acceptance(params), batches=batches)
    write_csv(out / "laws.csv", table)
    write_csv(out / "laws_cases.csv", per)
    write_text(out / "laws.md", markdown_table(table))
    c90 = next(i for i, c in enumerate(cases) if c.name == "turn 90 deg")
    case = cases[c90]
    trajs = [batches[law.name].trajectory(c90, law=law.name) for law in laws]
    save_figure(out / "laws.png", laws_figure(trajs, case.waypoints, title="the laws on the 90 degree turn"), dpi=dpi)
    return {"table": table, "per_case": per, "files": ["laws.csv", "laws_cases.csv", "laws.md", "laws.png"]}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m experiments.guidance_tuning --out DIR [--quick]``: Fig. 3, sweep and law comparison."""
    p = ScriptParser(prog="python -m experiments.guidance_tuning", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/guidance", help="output directory (default: out/guidance)")
    p.add_argument("--quick", action="store_true", help="small sweep grid (seconds)")
    args = p.parse_args(argv)
    try:
        out = ensure_out_dir(args.out)
        f3 = run_fig3(out / "fig3")
        sw = run_sweep(out / "sweep", quick=args.quick)
        cmp_ = run_compare(out / "laws")
    except ValueError as exc:
        print(f"guidance_tuning: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    print(json.dumps({"fig3": f3["metrics"], "recommended": sw["gains"].as_dict(), "margin_m": sw["margin"],
                      "tracking_margin_m": sw["tracking"]["margin"], "turn_radius_m": sw["tracking"]["turn_radius"]}, indent=2))
    print(markdown_table(cmp_["table"]))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
