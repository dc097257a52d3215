"""The guidance section of ``uavplan report``.

:func:`write_guidance_section` computes everything the section shows (the Fig. 3
reproduction, the linear-versus-nonlinear table, the gain sweep with its limits
table, recommended gains and deviation margin, the law comparison and a check of
the margin on planned paths), writes figures and tables under ``OUT/guidance/`` and
returns the Markdown of the section with links relative to ``OUT``. The section
heading itself is added by the report.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from guidance import Gains, UAVParams
from guidance.following import follow, path_deviation
from guidance.law import segment_errors

from .guidance_tuning import linearization_grid, linearization_table, markdown_table, run_compare, run_fig3, run_sweep
from .io import ensure_out_dir, write_csv

__all__ = ["write_guidance_section", "margin_check", "wall_check"]


def margin_check(
    margin: float, gains: Gains, params: UAVParams, *, uavs: int = 5, evaluations: int = 5000, seed: int = 0
) -> pd.DataFrame:
    """Plan with ``clearance = margin`` on the paper scenario (seed ``seed``), fly, check the real obstacles.

    For each UAV: PSO with an evaluation budget on ``paper(seed).problem(i, clearance=margin)``,
    the path flown with :func:`guidance.follow` from an aligned start, every flown
    segment tested against the un-inflated obstacles with the exact kernel, and the
    same path planned without clearance for contrast.

    Returns
    -------
    pandas.DataFrame
        ``uav, clearance, feasible, cost, flown_deviation, hits_real_obstacles, reached``
        (one row per UAV and clearance 0 / ``margin``).
    """
    from planners import Budget, make
    from planners.collision import segments_hit_boxes

    from .scenarios import paper

    sc = paper(seed)
    rows = []
    for i in range(min(uavs, len(sc.uavs))):
        real = sc.problem(i).world.box_array
        for clearance in (0.0, margin):
            pr = sc.problem(i, clearance=clearance)
            res = make("pso", seed=seed).solve(pr, Budget(evaluations=evaluations))
            w = res.path
            e = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
            pitch = float(np.clip(e.theta_s, -params.max_descent, params.max_climb))
            tr = follow(w, params.V, gains, 0.05, float(e.psi_s), pitch, params=params)
            p = tr.positions
            hits = int(segments_hit_boxes(p[:-1], p[1:], real).any(axis=1).sum())
            rows.append(
                {
                    "uav": i,
                    "clearance": clearance,
                    "feasible": bool(res.feasible),
                    "cost": float(res.cost),
                    "flown_deviation": path_deviation(w, tr),
                    "hits_real_obstacles": hits,
                    "reached": bool(tr.reached),
                }
            )
    return pd.DataFrame(rows)


#: The wall world of the margin demonstration: the straight line is blocked, the detour passes
#: close to the wall's end with two sharp corners.
WALL_BOUNDS = ((0.0, 600.0), (0.0, 600.0), (0.0, 300.0))
WALL_BOX = (250.0, 0.0, 0.0, 350.0, 420.0, 300.0)
WALL_START, WALL_GOAL = (60.0, 120.0, 100.0), (540.0, 120.0, 100.0)


def wall_check(
    margin: float, gains: Gains, params: UAVParams, *, seeds=(1, 2, 3), evaluations: int = 20000
) -> pd.DataFrame:
    """Plan around a wall with clearance 0 and ``margin``, fly, measure the gap to the real wall.

    Returns
    -------
    pandas.DataFrame
        ``seed, clearance, feasible, cost, flown_deviation, min_gap_m, hits_real_obstacles``.
    """
    from planners import Box, Budget, Problem, World, make
    from planners.collision import segments_hit_boxes

    box = Box(*WALL_BOX)
    world = World(WALL_BOUNDS, [box])
    rows = []
    for clearance in (0.0, margin):
        pr = Problem(world, WALL_START, WALL_GOAL, n_waypoints=4, clearance=clearance)
        for seed in seeds:
            res = make("pso", seed=seed).solve(pr, Budget(evaluations=evaluations))
            w = res.path
            e = segment_errors(np.r_[w[0], 0.0, 0.0], w[0], w[1])
            tr = follow(w, params.V, gains, 0.05, float(e.psi_s), float(e.theta_s), params=params)
            p = tr.positions
            gap = np.maximum.reduce(
                [box.xmin - p[:, 0], p[:, 0] - box.xmax, box.ymin - p[:, 1], p[:, 1] - box.ymax,
                 box.zmin - p[:, 2], p[:, 2] - box.zmax, np.zeros(len(p))]
            )
            hits = int(segments_hit_boxes(p[:-1], p[1:], world.box_array).any(axis=1).sum())
            rows.append(
                {
                    "seed": seed,
                    "clearance": clearance,
                    "feasible": bool(res.feasible),
                    "cost": float(res.cost),
                    "flown_deviation": path_deviation(w, tr),
                    "min_gap_m": float(gap.min()),
                    "hits_real_obstacles": hits,
                }
            )
    return pd.DataFrame(rows)


@dataclass(frozen=True, eq=False)
class _Results:
    """What the guidance section shows, computed once by :func:`_compute`."""

    quick: bool
    params: UAVParams
    gains: Gains
    fig3: dict
    sweep: dict
    laws: dict
    margin: pd.DataFrame
    wall: pd.DataFrame
    lin_table: pd.DataFrame
    lin_grid: pd.DataFrame


def write_guidance_section(out_dir: Path, *, quick: bool = False) -> str:
    """Compute the guidance results, write them under ``out_dir/guidance``, return the Markdown.

    Parameters
    ----------
    out_dir : pathlib.Path
        The report directory; files go to ``out_dir/guidance/{fig3,sweep,laws}``.
    quick : bool
        A small sweep grid, coarser steps and low-resolution figures (for tests,
        about 10 s).

    Returns
    -------
    str
        The section's Markdown (links relative to ``out_dir``).
    """
    t0 = time.perf_counter()
    res = _compute(ensure_out_dir(Path(out_dir) / "guidance"), quick)
    lines = [
        *_intro_md(res),
        *_fig3_md(res),
        *_linearization_md(res),
        *_tuning_md(res),
        *_margin_md(res),
        *_laws_md(res, time.perf_counter() - t0),
    ]
    return "\n".join(lines)


def _compute(g: Path, quick: bool) -> _Results:
    """Run every study of the section, writing its files under ``g``; collect the results."""
    params = UAVParams()
    gains = Gains()
    dpi = 60 if quick else 120
    f3 = run_fig3(g / "fig3", gains, params, dt=0.05 if quick else 0.02, lin_dt=0.05 if quick else 0.01, dpi=dpi)
    sw = run_sweep(g / "sweep", params, quick=quick, dpi=dpi)
    cm = run_compare(g / "laws", gains, params, dpi=dpi)
    mc, wc = _planned_path_checks(g, sw, params, quick)
    lin_tab, grid = _linearization_tables(g, f3, params, quick)
    return _Results(quick, params, gains, f3, sw, cm, mc, wc, lin_tab, grid)


def _planned_path_checks(g: Path, sw: dict, params: UAVParams, quick: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`margin_check` and :func:`wall_check` with the sweep's gains and margin, written as CSV."""
    rec = sw["gains"]
    mc = margin_check(sw["margin"], rec, params, uavs=1 if quick else 5, evaluations=1500 if quick else 5000)
    write_csv(g / "margin_check.csv", mc)
    wc = wall_check(sw["margin"], rec, params, seeds=(1,) if quick else (1, 2, 3))
    write_csv(g / "wall_check.csv", wc)
    return mc, wc


def _linearization_tables(g: Path, f3: dict, params: UAVParams, quick: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The linear-versus-nonlinear table of the Fig. 3 run and the grid over gains, written as CSV."""
    lin_tab = linearization_table([("Fig. 3 direction (35.3 deg climb)", f3["linearization"]), ("level", f3["level"])])
    write_csv(g / "linearization_table.csv", lin_tab)
    ks = (5.0, 10.0) if quick else (2.5, 5.0, 10.0, 20.0, 40.0)
    rs = (0.25, 1.0) if quick else (0.1, 0.25, 0.5, 1.0)
    grid = linearization_grid(params, ks, rs, dt=0.02)
    write_csv(g / "linearization_grid.csv", grid)
    return lin_tab, grid


def _rel(path: str) -> str:
    """A file of the section as a link relative to the report directory."""
    return f"guidance/{path}"


def _hits(frame: pd.DataFrame) -> int:
    """How many flown paths of ``frame`` touch a real obstacle."""
    return int((frame["hits_real_obstacles"] > 0).sum())


def _intro_md(res: _Results) -> list[str]:
    """The section's opening paragraph: model, law, limits, gains, switching."""
    params, gains = res.params, res.gains
    return [
        "The guidance law is the paper's pursuit + line-of-sight law (Eqs. 5-13) on the 5-state model (Eq. 4), "
        "flown with RK4 at a fixed step. The LOS term is read as gain x deviation from the segment "
        "(`R1`, `R2` in 1/s^2); Eq. 12 is used in its derived form `eta = 1 + a_v / (g cos theta)`, then "
        "`phi = atan(a_h / (eta g cos theta))`, both saturated (bank 45 deg, load factor 0.5-2.5, climb and "
        f"descent 40 deg at 12 m/s; minimum turn radius {params.min_turn_radius:.1f} m). Gains: K1 = K2 = 10 "
        f"(paper), R1 = R2 = {gains.R1:g}; waypoints switch inside the minimum turn radius or past the plane "
        "at the waypoint. Code: `guidance/`; command: `uavplan guidance`.",
        "",
    ]


def _time_at_climb_limit(f3: dict, params: UAVParams) -> float:
    """Seconds the Fig. 3 run holds the pitch at the climb limit (0 without a trajectory)."""
    if "trajectory" not in f3:
        return 0.0
    tr = f3["trajectory"]
    return float(np.sum(tr.states[:, 4] >= params.max_climb - 1e-3) * (tr.t[1] - tr.t[0]))


def _fig3_md(res: _Results) -> list[str]:
    """Subsection "Fig. 3 reproduced": the settling of the paper's climb example, figures, files."""
    params, m = res.params, res.fig3["metrics"]
    at_limit = _time_at_climb_limit(res.fig3, params)
    return [
        "#### Fig. 3 reproduced",
        "",
        f"From [0, 0, 0] with heading and pitch 0, following [0, 0, 0] -> [200, 200, 200] at {params.V:g} m/s "
        f"with K1 = K2 = 10: the UAV is within 1 m of the path after **{m['settling_time']:.2f} s** "
        f"(the paper: less than 8 s); heading within 1 deg after {m['settle_heading']:.2f} s, final "
        f"**{m['final_heading_deg']:.2f} deg** (segment {m['segment_heading_deg']:.2f}); pitch within 1 deg after "
        f"{m['settle_pitch']:.2f} s, final **{m['final_pitch_deg']:.2f} deg** (segment {m['segment_pitch_deg']:.2f}); "
        f"load factor within 0.01 of 1 after {m['settle_eta']:.2f} s, final **{m['final_eta']:.4f}** "
        f"(peak {m['peak_eta']:.2f}, peak bank {m['peak_bank_deg']:.1f} deg, worst deviation "
        f"{m['max_deviation']:.1f} m; the pitch is held at the {math.degrees(params.max_climb):.0f} deg climb "
        f"limit for {at_limit:.1f} s).",
        "",
        f"![Fig. 3a]({_rel('fig3/fig3_trajectory.png')}) ![Fig. 3b]({_rel('fig3/fig3_states.png')})",
        "",
        f"Files: [`trajectory.csv`]({_rel('fig3/trajectory.csv')}), "
        f"[`linearization.json`]({_rel('fig3/linearization.json')}), [`fig3.json`]({_rel('fig3/fig3.json')}).",
        "",
    ]


def _worst_linearization_difference(f3: dict) -> float:
    """The largest relative settling-time difference, linear against nonlinear, of the Fig. 3 run."""
    worst = float(max(f3["linearization"][c]["relative_difference"] for c in ("horizontal", "vertical")))
    return max(worst, float(max(f3["level"][c]["relative_difference"] for c in ("horizontal", "vertical"))))


def _grid_summary(grid: pd.DataFrame) -> str:
    """The sentence after the gain grid: its largest difference and how many gain sets reach 15 %."""
    worst_row = grid.sort_values("difference", ascending=False).iloc[0]
    text = f"Largest difference {100 * worst_row['difference']:.1f} % at K = {worst_row['K']:g}, "
    text += f"R = {worst_row['R']:g}"
    text += f" ({worst_row['cause']})." if worst_row["cause"] else "."
    if (grid["difference"] < 0.15).all():
        return text + " Every gain set agrees within 15 %."
    return text + f" {int((grid['difference'] >= 0.15).sum())} gain sets differ by 15 % or more."


def _linearization_md(res: _Results) -> list[str]:
    """Subsection "Linearization against the nonlinear simulation": the Fig. 3 table and the gain grid."""
    grid = res.lin_grid
    grid_show = grid.assign(difference=[f"{100 * v:.1f} %" for v in grid["difference"]])
    worst = _worst_linearization_difference(res.fig3)
    return [
        "#### Linearization (python-control) against the nonlinear simulation",
        "",
        "The closed loop (model + law) is a `control.nlsys` whose inputs shift the path sideways; "
        "`find_operating_point` gives steady flight along the segment 2000 m before the pursued waypoint, "
        "`linearize` the linear model, whose two channels decouple (one zero eigenvalue: the along-track drift). "
        "Per channel `e'' = -(K/V_c) e' - (K/D + R) e`, so K sets `zeta wn = K / (2 V_c)` and R the stiffness. "
        "Settling times (2 % band) of the step response (`step_info`) beside the nonlinear RK4 simulation "
        "started 1 m off the path:",
        "",
        markdown_table(res.lin_table),
        f"Worst difference {100 * worst:.1f} % (target: within 15 %). The small remaining differences come from the "
        "control held over each step (a `dt/2` delay), the pursuit stiffness `K/D` growing as the waypoint comes "
        "closer, and the 2 % band: an underdamped response settles on its envelope, so a peak just inside or "
        "outside the band moves the settling time by up to half a period.",
        "",
        f"![step responses]({_rel('fig3/step_responses.png')})",
        "",
        "The same comparison over a grid of gains (level segment, K1 = K2 = K, R1 = R2 = R, nonlinear step "
        "0.02 s; horizontal channel, the vertical one is the same system here):",
        "",
        markdown_table(grid_show),
        _grid_summary(grid),
        "",
    ]


def _recommended_cases(sw: dict) -> pd.DataFrame:
    """The sweep's per-case rows of the recommended gain set."""
    per = sw["per_case"]
    return per[per["set"] == sw["recommended"]["set"]]


def _limit_failures(per: pd.DataFrame, params: UAVParams) -> tuple[int, int]:
    """Gain sets asking for a load factor out of range, and for too much bank on a turn up to 90 deg."""
    sets = per.groupby("set")
    eta_fail = int(
        sum(
            not ((grp["peak_eta"] <= params.eta_max + 1e-9) & (grp["min_eta"] >= params.eta_min - 1e-9)).all()
            for _, grp in sets
        )
    )
    bank_fail = int(
        sum(
            not ((grp["peak_bank"] <= math.degrees(params.max_bank) + 1e-9) | grp["case"].str.contains("120")).all()
            for _, grp in sets
        )
    )
    return eta_fail, bank_fail


def _settling_summary(summ: pd.DataFrame) -> str:
    """The end of the recommendation: how many sets never settle; the slowest that settles, or those that don't."""
    unsettled = summ[summ["settle"].isna()]
    text = f"{len(unsettled)} gain sets never settle on some corner"
    if len(unsettled) == 0:
        slowest = summ.sort_values("settle", ascending=False).iloc[0]
        return text + (
            f"; the slowest that settles is K1 = {slowest['K1']:g}, K2 = {slowest['K2']:g}, R = {slowest['R1']:g} "
            f"({slowest['settle']:.1f} s)."
        )
    names = ", ".join(f"K1 = {u['K1']:g}/K2 = {u['K2']:g}/R = {u['R1']:g}" for _, u in unsettled.head(4).iterrows())
    return text + " (" + names + (", ..." if len(unsettled) > 4 else "") + ")."


def _tuning_intro(res: _Results) -> str:
    """The paragraph before the limits table: the sweep, its settling rule and its limits."""
    summ = res.sweep["summary"]
    stuck = _recommended_cases(res.sweep)
    stuck = stuck[~stuck["recoverable"]]
    stuck_txt = ", ".join(f"{row['case']}: {row['final_dev']:.1f} m" for _, row in stuck.iterrows())
    return (
        f"{len(summ)} gain sets (K1 x K2 x R, R1 = R2 = R) flown on level turns of 30, 60, 90 and 120 deg and on "
        "corners into and out of climbs and descents at the 40 deg limits. Settling: time from the switch onto "
        "the last segment until the UAV stays within 1 m of the path (the two corners *into* a limit slope never "
        "settle: having cut the corner the UAV would need to fly steeper than the limit to regain the line, so it "
        f"flies parallel to it, with the recommended gains {stuck_txt} off at the end; those count for the "
        "deviation, not the settling). Within the limits: "
        "the asked-for load factor stays in [0.5, 2.5] and the asked-for bank within 45 deg (except on the 120 deg "
        "turn, whose heading error alone asks for more bank than 45 deg for any K1 > 4.7). "
        f"{int(summ['meets_limits'].sum())} of {len(summ)} gain sets are within the limits; the best ones "
        "(worst settling first):"
    )


def _recommendation(res: _Results) -> str:
    """The paragraph after the limits table: the recommended gains, the deviation margin, the failing sets."""
    params, sw = res.params, res.sweep
    rec, r = sw["gains"], sw["recommended"]
    worst_case = _recommended_cases(sw).sort_values("max_dev", ascending=False).iloc[0]["case"]
    eta_fail, bank_fail = _limit_failures(sw["per_case"], params)
    return (
        f"**Recommended: K1 = {rec.K1:g}, K2 = {rec.K2:g}, R1 = R2 = {rec.R1:g}** (shortest worst-case corner "
        f"settling within the limits, ties by smaller deviation): worst corner settling {float(r['settle']):.2f} s, "
        f"peak load factor {float(r['peak_eta']):.2f}, lowest {float(r['min_eta']):.2f}, linear damping ratio "
        f"{float(r['zeta_h']):.2f}; **deviation margin {sw['margin']:.2f} m** (the worst deviation over the corner "
        f"set, set by the case {worst_case!r}). This is the `clearance` to give `Problem` "
        "(`guidance.deviation_margin(gains, params)`). "
        f"{eta_fail} gain sets ask for a load factor outside [{params.eta_min:g}, {params.eta_max:g}] (large K2 on "
        f"the pitch-down corners), {bank_fail} for more bank than {math.degrees(params.max_bank):.0f} deg on a turn "
        "up to 90 deg (large K1); " + _settling_summary(sw["summary"])
    )


def _tuning_md(res: _Results) -> list[str]:
    """Subsection "Gain tuning on the standard corner set": sweep, limits table, recommendation, figures."""
    return [
        "#### Gain tuning on the standard corner set",
        "",
        _tuning_intro(res),
        "",
        markdown_table(res.sweep["limits"].head(12)),
        _recommendation(res),
        "",
        f"![heat map]({_rel('sweep/heatmap.png')}) ![pole map]({_rel('sweep/pole_map.png')}) "
        f"![step responses over gains]({_rel('sweep/step_responses.png')})",
        "",
        f"![corners]({_rel('sweep/corners.png')})",
        "",
        f"Files: [`sweep.csv`]({_rel('sweep/sweep.csv')}), [`sweep_cases.csv`]({_rel('sweep/sweep_cases.csv')}), "
        f"[`limits.md`]({_rel('sweep/limits.md')}), [`recommended.json`]({_rel('sweep/recommended.json')}).",
        "",
    ]


def _paper_margin_md(res: _Results) -> list[str]:
    """The margin on the paper scenario's planned paths: the table of :func:`margin_check` and its summary."""
    mc, margin = res.margin, res.sweep["margin"]
    mc_margin, mc_zero = mc[mc["clearance"] > 0], mc[mc["clearance"] == 0]
    return [
        f"PSO paths planned on the paper scenario (seed 0) with `clearance` = {margin:.2f} m "
        f"({'1 UAV' if res.quick else '5 UAVs'}, evaluation budget), flown with the recommended gains from an aligned "
        "start and checked segment by segment against the real (un-inflated) obstacles with the exact kernel; "
        "the same planned without clearance for contrast:",
        "",
        markdown_table(mc),
        f"With the margin: {_hits(mc_margin)} of {len(mc_margin)} flown paths touch an "
        f"obstacle; without: {_hits(mc_zero)} of {len(mc_zero)}. The margin covers "
        "paths whose corners are no sharper than 120 deg and whose slopes stay within the climb and descent limits; "
        "the planner does not bound either, so `guidance.path_margin(path, gains)` checks a given path exactly.",
        "",
    ]


def _wall_margin_md(res: _Results) -> list[str]:
    """The margin on paths planned around a wall: the table of :func:`wall_check` and its summary."""
    wc, margin = res.wall, res.sweep["margin"]
    wc_m, wc_0 = wc[wc["clearance"] > 0], wc[wc["clearance"] == 0]
    return [
        "The paper scenario's paths are nearly straight, so the margin hardly matters there. A harder case: a wall "
        f"{WALL_BOX} blocks the straight line from {list(WALL_START)} to {list(WALL_GOAL)}, and the detour passes its "
        "end with two sharp corners (PSO, 4 waypoints, 20000 evaluations per seed):",
        "",
        markdown_table(wc),
        f"Planned without clearance, {_hits(wc_0)} of {len(wc_0)} flown paths cut into "
        f"the wall (the planned polylines themselves are clear: the UAV cuts the corners); planned with the "
        f"{margin:.2f} m margin, {_hits(wc_m)} of {len(wc_m)} do, the closest "
        f"flown approach being {wc_m['min_gap_m'].min():.1f} m. The test `tests/guidance/test_margin.py` checks both.",
        "",
    ]


def _margin_md(res: _Results) -> list[str]:
    """Subsection "The margin on planned paths": the paper scenario, then the wall."""
    return ["#### The margin on planned paths", "", *_paper_margin_md(res), *_wall_margin_md(res)]


def _law_ranking(law_tab: pd.DataFrame) -> str:
    """The laws ranked by RMS deviation, and those that never settle on some corner."""
    ranked = law_tab.sort_values("rms_xtrack")
    rank_txt = ", ".join(f"{row['law']} ({row['rms_xtrack']:.2f} m)" for _, row in ranked.iterrows())
    never = [row["law"] for _, row in law_tab.iterrows() if not math.isfinite(row["settle"])]
    text = f"Ranked by RMS deviation: {rank_txt}. "
    return text + (f"Never settling on some corner: {', '.join(never)}. " if never else "")


def _tighter_than_paper(law_tab: pd.DataFrame) -> str:
    """The laws whose RMS deviation is more than 5 % below the paper law's (the first row)."""
    paper_row = law_tab.iloc[0]
    better = [
        row["law"]
        for _, row in law_tab.iterrows()
        if row["rms_xtrack"] < 0.95 * paper_row["rms_xtrack"] and row["law"] != paper_row["law"]
    ]
    if better:
        return f"Tighter (RMS more than 5 % lower) than the paper's law here: {', '.join(better)}."
    return "No other law tracks more than 5 % tighter (RMS) than the paper's here."


def _laws_md(res: _Results, seconds: float) -> list[str]:
    """Subsection "The paper's law among other path-following laws", closed by the section's compute time."""
    law_tab = res.laws["table"]
    return [
        "#### The paper's law among other path-following laws",
        "",
        "Same model, limits, switching and corner set; pure pursuit and LOS alone use the paper law's gains, "
        "carrot chasing the same K with a lookahead K1/R1 (the same linearization), NLGL (Park, Deyst and How "
        "2004, ArduPilot's L1 law, `L1 = zeta T V / pi`, `a = 4 zeta^2 V^2 / L1 sin eta`) with its period matched "
        "to the paper law's natural period and with ArduPlane's 17 s. RMS is the mean over the cases of the RMS "
        "distance to the path; effort is `integral |a| dt` summed over the cases (m/s); settle is the worst over the "
        "settling cases.",
        "",
        markdown_table(law_tab),
        _law_ranking(law_tab)
        + "The LOS term alone has no term on the heading error and so no damping (its linearization is "
        "`e'' = -R e`); pure pursuit alone has only the weak stiffness `K/D` toward the line, which is why the "
        "paper combines them. Carrot chasing with lookahead K1/R1 has the same linearization as the paper's law, "
        "so any difference between the two rows is nonlinear (large errors, saturation, corners). "
        + _tighter_than_paper(law_tab),
        "",
        f"![laws]({_rel('laws/laws.png')})",
        "",
        f"Files: [`laws.csv`]({_rel('laws/laws.csv')}), [`laws_cases.csv`]({_rel('laws/laws_cases.csv')}). "
        f"Section computed in {seconds:.0f} s" + (" (quick mode)." if res.quick else "."),
        "",
    ]
