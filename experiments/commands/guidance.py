"""``uavplan guidance``: the Fig. 3 case with its linearization, the gain sweep, the law comparison."""

from __future__ import annotations

import argparse
import math

from guidance import Gains, UAVParams

from ..io import ensure_out_dir
from .common import nonneg_float, pos_float

__all__ = ["add_parser", "run"]


def _deg_limit(text: str) -> float:
    v = pos_float(text)
    if v >= 85.0:
        raise argparse.ArgumentTypeError(f"must be below 85 degrees, got {text!r}")
    return v


def add_parser(sub) -> argparse.ArgumentParser:
    """Register the ``guidance`` sub-command."""
    p = sub.add_parser(
        "guidance",
        help="guidance law: Fig. 3, linearization, gain sweep, law comparison",
        description="Fly the paper's pursuit + LOS guidance law on the 5-state UAV model. "
        "--case fig3 writes trajectory.csv (t, x, y, z, psi, theta, phi, eta), linearization.json "
        "(per channel: poles, damping ratio, natural frequency, linear and nonlinear settling time), fig3.json "
        "and figures; --sweep writes the gain sweep over the standard corner set (sweep.csv, limits.md, "
        "recommended.json with the deviation margin, heat map, pole map); --compare-laws writes the comparison "
        "with pure pursuit, LOS alone, carrot chasing and NLGL (laws.csv, laws.md, laws.png). "
        "Several may be given; each writes into its own sub-directory of --out when more than one is asked for.",
    )
    p.add_argument("--case", choices=["fig3"], default=None, help="reproduce a paper case (fig3)")
    p.add_argument("--sweep", action="store_true", help="gain sweep over the corner set")
    p.add_argument("--quick", action="store_true", help="with --sweep: a small grid (seconds)")
    p.add_argument("--compare-laws", action="store_true", help="compare with other path-following laws")
    p.add_argument("--K1", type=nonneg_float, default=10.0, help="pursuit gain, heading (m/s^2/rad; default 10)")
    p.add_argument("--K2", type=nonneg_float, default=10.0, help="pursuit gain, pitch (m/s^2/rad; default 10)")
    p.add_argument("--R1", type=nonneg_float, default=0.5, help="LOS gain, horizontal (1/s^2; default 0.5)")
    p.add_argument("--R2", type=nonneg_float, default=0.5, help="LOS gain, vertical (1/s^2; default 0.5)")
    p.add_argument("--speed", type=pos_float, default=12.0, help="UAV speed in m/s (default 12)")
    p.add_argument("--max-bank", type=_deg_limit, default=45.0, help="maximum bank angle, degrees (default 45)")
    p.add_argument("--max-climb", type=_deg_limit, default=40.0, help="maximum climb angle, degrees (default 40)")
    p.add_argument("--max-descent", type=_deg_limit, default=40.0, help="maximum descent angle, degrees (default 40)")
    p.add_argument("--dt", type=pos_float, default=0.02, help="simulation step in seconds for --case (default 0.02)")
    p.add_argument("--out", default="out/guidance", help="output directory (default: out/guidance)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the requested guidance experiments; returns the exit status."""
    modes = [m for m, on in (("fig3", args.case == "fig3"), ("sweep", args.sweep), ("laws", args.compare_laws)) if on]
    if not modes:
        raise ValueError("choose at least one of --case fig3, --sweep, --compare-laws")
    if args.quick and not args.sweep:
        raise ValueError("--quick only applies to --sweep")
    if args.dt > 0.5:
        raise ValueError(f"--dt {args.dt} s is too coarse for the guidance loop (use <= 0.5 s)")
    gains = Gains(K1=args.K1, K2=args.K2, R1=args.R1, R2=args.R2)
    params = UAVParams(
        V=args.speed,
        max_bank=math.radians(args.max_bank),
        max_climb=math.radians(args.max_climb),
        max_descent=math.radians(args.max_descent),
    )
    if args.case == "fig3" and math.degrees(math.atan2(200.0, math.hypot(200.0, 200.0))) >= args.max_climb:
        raise ValueError(f"the Fig. 3 segment climbs at 35.3 deg, above --max-climb {args.max_climb}")
    out = ensure_out_dir(args.out)
    several = len(modes) > 1

    from ..guidance_tuning import markdown_table, run_compare, run_fig3, run_sweep

    if "fig3" in modes:
        d = out / "fig3" if several else out
        r = run_fig3(d, gains, params, dt=args.dt)
        m = r["metrics"]
        print(f"Fig. 3 (K1 = {gains.K1:g}, K2 = {gains.K2:g}, R1 = {gains.R1:g}, R2 = {gains.R2:g}, V = {params.V:g} m/s)")
        print(f"  on the path (< 1 m) after   {m['settling_time']:.2f} s   (paper: less than 8 s)")
        print(f"  heading within 1 deg after  {m['settle_heading']:.2f} s, final {m['final_heading_deg']:.2f} deg (segment {m['segment_heading_deg']:.2f})")
        print(f"  pitch within 1 deg after    {m['settle_pitch']:.2f} s, final {m['final_pitch_deg']:.2f} deg (segment {m['segment_pitch_deg']:.2f})")
        print(f"  load factor within 0.01 of 1 after {m['settle_eta']:.2f} s, final {m['final_eta']:.4f}; peak {m['peak_eta']:.2f}")
        for ch in ("horizontal", "vertical"):
            c = r["linearization"][ch]
            print(
                f"  {ch:10s} zeta {c['damping_ratio']:.3f}  wn {c['natural_frequency']:.3f} rad/s  "
                f"Ts linear {c['settling_time_linear']:.2f} s  nonlinear {c['settling_time_nonlinear']:.2f} s"
            )
        print(f"  wrote {d}/" + ", ".join(r["files"]))
    if "sweep" in modes:
        d = out / "sweep" if several else out
        r = run_sweep(d, params, quick=args.quick)
        g = r["gains"]
        print(f"sweep: {len(r['summary'])} gain sets, {int(r['summary']['meets_limits'].sum())} within the limits")
        print(f"  recommended K1 = {g.K1:g}, K2 = {g.K2:g}, R1 = R2 = {g.R1:g}: worst corner settling {r['recommended']['settle']:.2f} s, deviation margin {r['margin']:.2f} m")
        print(f"  wrote {d}/" + ", ".join(r["files"]))
    if "laws" in modes:
        d = out / "laws" if several else out
        r = run_compare(d, gains, params)
        print(markdown_table(r["table"]), end="")
        print(f"  wrote {d}/" + ", ".join(r["files"]))
    return 0
