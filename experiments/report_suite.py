"""The benchmark suite in the report: every problem family, planners side by side.

The suite's sweeps are larger than the report's 15 minutes, so they run separately,
through ``uavplan compare``, into result stores the report reads::

    python -m experiments.report_suite --out results/suite      # the four sweeps below
    uavplan report --out results                                # reads results/suite/*/store.sqlite

The four sweeps (:data:`SWEEPS`), each ``uavplan compare --scenarios suite --budgets
0.1,0.5,2 --seeds 3`` with:

* ``polyline``: :data:`PLANNERS` on the polyline problems, the scenario's waypoint count;
* ``auto``: ``pso`` and ``pso+nlp`` with ``n_waypoints=auto`` (the planner chooses);
* ``flown``: ``pso`` and ``pso+nlp`` planning the path as flown (``--turn-radius auto``);
* ``flown-auto``: the same, choosing their waypoint count (the count respects the room
  each rounded corner needs).

Ratios are to the best known cost of each problem: the stored long reference run
(:mod:`experiments.reference_costs`) unless a run of the polyline or auto sweep did
better. Flown costs are rated against the polyline best known of the same problem
(what flying the rounded path costs over the best polyline). :func:`suite_markdown`
writes the tables; :func:`target_table` checks issue 12's targets per family.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from .script_args import ScriptParser

__all__ = [
    "PLANNERS", "BUDGETS", "SEEDS", "SWEEPS", "SWEEP_SEEDS", "SWEEP_DIR", "sweep_argv", "load_suite", "family_table", "target_table",
    "hardness_table", "suite_markdown", "write_suite_figures", "write_suite_section", "main",
]

#: Planners of the polyline sweep.
PLANNERS = ("pso", "pso+nlp", "de", "nlp", "pso-paper", "ompl:InformedRRTstar", "ompl:BITstar")
#: Wall-clock budgets (seconds) and seeds of every suite sweep.
BUDGETS = (0.1, 0.5, 2.0)
SEEDS = 3
#: Sweep name -> the ``uavplan compare`` arguments beyond the common ones.
SWEEPS = {
    "polyline": ["--planners", ",".join(PLANNERS)],
    "auto": ["--planners", "pso,pso+nlp", "--param", "pso:n_waypoints=auto", "--param", "pso+nlp:n_waypoints=auto"],
    "flown": ["--planners", "pso,pso+nlp", "--turn-radius", "auto"],
    "flown-auto": ["--planners", "pso,pso+nlp", "--turn-radius", "auto", "--param", "pso:n_waypoints=auto",
                   "--param", "pso+nlp:n_waypoints=auto"],
    "rival": ["--planners", "ompl:InformedRRTstar"],
}
#: Sweep name -> seeds per (problem, planner, budget), where not :data:`SEEDS`: the targets
#: are medians over 5 seeds of the candidates and of OMPL's rival.
SWEEP_SEEDS = {"auto": 5, "rival": 5}
#: Sweep name -> the store (directory) it adds to, where not its own: the rival's seeds 3-4
#: join its seeds 0-2 of the polyline sweep.
SWEEP_DIR = {"rival": "polyline"}
#: The directory under the suite's root of the curvature study's store
#: (:mod:`experiments.curvature_study`, run outside the report and read by it).
CURVATURE_DIR = "curvature"
#: Row labels of the sweeps beside the planner name.
VARIANT = {"polyline": "", "auto": " (waypoints: auto)", "flown": " (as flown)", "flown-auto": " (as flown, waypoints: auto)"}
#: The candidates of the targets (the default planner and the hybrid, choosing their waypoints).
CANDIDATES = ("pso", "pso+nlp")
#: OMPL's planner the targets compare with.
OMPL_RIVAL = "ompl:InformedRRTstar"

_FLOWN_TAG = re.compile(r"-R[0-9.]+$")


def sweep_argv(name: str, out: str | Path, *, workers: int = 1) -> list[str]:
    """The ``uavplan compare`` argument list of sweep ``name`` writing into its store under ``out``."""
    return ["compare", "--scenarios", "suite", "--budgets", ",".join(f"{b:g}" for b in BUDGETS),
            "--seeds", str(SWEEP_SEEDS.get(name, SEEDS)), *SWEEPS[name], "--workers", str(workers), "--progress", "off",
            "--out", str(Path(out) / SWEEP_DIR.get(name, name))]


def _stores() -> list[str]:
    """The store directories of the sweeps, in order."""
    return list(dict.fromkeys(SWEEP_DIR.get(n, n) for n in SWEEPS))


def _family(scenario: str) -> str:
    from .scenarios.families import parse_instance_name

    inst = parse_instance_name(scenario)
    return scenario if inst is None else inst[0]


def load_suite(root: str | Path) -> pd.DataFrame | None:
    """Every run of the suite's stores under ``root`` (``root/<sweep>/store.sqlite``) with
    columns ``sweep``, ``family``, ``base`` (problem id without the model tag) and ``ratio``;
    None when no store exists."""
    from .report import _best_known_with_reference
    from .store import ResultsStore

    frames = []
    for name in _stores():
        path = Path(root) / name / "store.sqlite"
        if path.exists():
            with ResultsStore(path) as store:
                frames.append(store.frame().assign(sweep=name))
    if not frames:
        return None
    df = pd.concat(frames, ignore_index=True)
    df["family"] = df["scenario"].astype(str).map(_family)
    df["base"] = df["problem"].astype(str).str.replace(_FLOWN_TAG, "", regex=True)
    best, _ = _best_known_with_reference(df[~df["sweep"].str.startswith("flown")])
    cost = df["cost"].where(df["feasible"].astype(bool), math.inf).astype(float)
    df["best"] = df["base"].map(best).astype(float)
    df["ratio"] = cost / df["best"]
    df["label"] = df["planner"] + df["sweep"].map(VARIANT)
    return df


def _cell(g: pd.DataFrame) -> str:
    if not len(g):
        return "-"
    med = float(np.median(g["ratio"]))
    text = "inf" if math.isinf(med) else f"{med:.4f}"
    return f"{text} ({100 * g['feasible'].astype(bool).mean():.0f} %)"


def family_table(df: pd.DataFrame, budget: float) -> pd.DataFrame:
    """At ``budget`` seconds: one row per planner (row label), one column per family, each cell
    the median ratio and the share of feasible runs."""
    at = df[np.isclose(df["budget"], budget)]
    families = list(dict.fromkeys(df["family"]))
    rows = []
    for lab in dict.fromkeys(df["label"]):
        g = at[at["label"] == lab]
        rows.append({"planner": lab, **{fam: _cell(g[g["family"] == fam]) for fam in families}})
    return pd.DataFrame(rows)


def _rival_margin(df: pd.DataFrame, cand: pd.DataFrame) -> tuple[int, float]:
    """Problems where OMPL's rival at 2 s beats the candidate by more than 0.5 % (medians over
    seeds), and the largest margin."""
    at2 = lambda d: d[np.isclose(d["budget"], BUDGETS[-1])]  # noqa: E731
    rival = at2(df[(df["sweep"] == "polyline") & (df["planner"] == OMPL_RIVAL)]).groupby("base")["ratio"].median()
    mine = at2(cand).groupby("base")["ratio"].median()
    both = pd.concat([mine, rival], axis=1, keys=["mine", "rival"]).dropna()
    if not len(both):
        return 0, math.nan
    margin = both["mine"] / both["rival"] - 1.0
    return int((margin > 0.005).sum()), float(margin.max())


def target_table(df: pd.DataFrame) -> pd.DataFrame:
    """Issue 12's targets per family for the candidates with ``n_waypoints=auto``: every run
    feasible, median ratio <= 1.002 at 0.5 s, every run <= 1.01 at 2 s, and no problem where
    OMPL's Informed RRT* at 2 s is more than 0.5 % better."""
    rows = []
    auto = df[df["sweep"] == "auto"]
    for fam in dict.fromkeys(df["family"]):
        for planner in CANDIDATES:
            c = auto[(auto["family"] == fam) & (auto["planner"] == planner)]
            if not len(c):
                continue
            med05 = float(np.median(c.loc[np.isclose(c["budget"], 0.5), "ratio"]))
            max2 = float(c.loc[np.isclose(c["budget"], 2.0), "ratio"].max())
            beaten, margin = _rival_margin(df, c)
            feasible = float(c["feasible"].astype(bool).mean())
            ok = feasible == 1.0 and med05 <= 1.002 and max2 <= 1.01 and beaten == 0
            rows.append({"family": fam, "planner": planner, "feasible": feasible, "median_0.5s": med05,
                         "max_2s": max2, "rival_better_problems": beaten, "rival_max_margin": margin, "met": ok})
    return pd.DataFrame(rows)


def hardness_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per family: instances, problems, and the stored reference run's hardness figures (best
    known over the straight line's cost; distinct route classes, and those within 2 % of the best)."""
    from .reference_costs import stored_hardness

    probs = df[df["sweep"] == "polyline"].drop_duplicates("problem")
    h = probs[["problem", "family", "scenario"]].merge(stored_hardness(probs), on="problem", how="left")
    return h.groupby("family", sort=False).agg(
        instances=("scenario", "nunique"), problems=("scenario", "size"),
        hardness_median=("hardness", "median"), hardness_max=("hardness", "max"),
        routes_median=("routes", "median"), near_routes_max=("near_routes", "max")).reset_index()


def _md(frame: pd.DataFrame) -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "**no**"
    if isinstance(v, (float, np.floating)):
        return "-" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.4g}")
    return str(v)


def _sweep_lines(root: Path) -> list[str]:
    from .store import ResultsStore

    lines = []
    for name in _stores():
        path = root / name / "store.sqlite"
        if not path.exists():
            cmds = [f"`uavplan {' '.join(sweep_argv(n, root))}`" for n in SWEEPS if SWEEP_DIR.get(n, n) == name]
            lines.append(f"- `{name}`: not run ({'; '.join(cmds)})")
            continue
        with ResultsStore(path) as store:
            sw = store.sweeps()
            n = store.count()
        last = sw.iloc[-1]
        cmds = "; ".join(f"`{c}`" for c in dict.fromkeys(sw["command"]))
        lines.append(f"- `{name}`: {n} runs, {cmds} (last: commit `{str(last['git_commit'])[:10]}`, {last['machine']}, "
                     f"{last['cores']} cores, {last['workers']} workers, finished {last['finished_at']})")
    return lines


def suite_markdown(root: str | Path) -> str:
    """The suite section's Markdown from the stores under ``root``."""
    root = Path(root)
    df = load_suite(root)
    head = ["Every problem family of `experiments/scenarios/families.py` (`--scenarios suite`; the instances, "
            "their generators and the format are in `experiments/scenarios/README.md`), wall-clock budgets "
            f"{', '.join(f'{b:g}' for b in BUDGETS)} s, {SEEDS} seeds per (problem, planner, budget) (5 for the planners "
            "of the targets: the auto sweep and `ompl:InformedRRTstar`), one run for "
            "deterministic planners. Each cell: median ratio of the cost to the best known cost of the problem "
            "(stored reference run, or a better run of these sweeps; a run without a feasible path counts as inf), "
            "and the share of feasible runs. Rows *(as flown...)* plan the rounded path (`--turn-radius auto`, "
            "R = 17.6 m) and are rated against the polyline best known. The sweeps (read from their stores, "
            "`python -m experiments.report_suite --out DIR` reruns what is missing):", "", *_sweep_lines(root), ""]
    if df is None:
        return "\n".join(head + ["_No suite store: run the command above._", ""])
    parts = head + ["### Hardness", "", _md(hardness_table(df))]
    for b in sorted(set(df["budget"].astype(float))):
        parts += [f"### At {b:g} s: median ratio to the best known (share of feasible runs)", "", _md(family_table(df, b))]
    targets = target_table(df)
    parts += ["### Targets (issue 12)", "",
              "With `n_waypoints=auto`: every run feasible, median ratio <= 1.002 at 0.5 s, every run <= 1.01 at 2 s, "
              f"and no problem where `{OMPL_RIVAL}` at 2 s is more than 0.5 % better (medians over the seeds; "
              f"`rival_max_margin` > 0: the candidate is worse by that share).", "",
              _md(targets) if len(targets) else "_The auto sweep is not in the store._\n"]
    return "\n".join(parts)


def _as_planners(df: pd.DataFrame) -> tuple[pd.DataFrame, pd.Series]:
    """The runs with the row label as planner and the base problem as problem (so the
    sweeps are blocks of the same problems), and the best known per problem."""
    runs = df.assign(planner=df["label"], problem=df["base"])
    return runs, df.groupby("base")["best"].first()


def write_suite_figures(df: pd.DataFrame, root: Path) -> list[str]:
    """Anytime curves per family (runs at the largest budget) as ``root/anytime_<family>.png``
    and the statistics per family and budget as ``root/statistics.md``; the file names."""
    from .io import save_figure, write_text
    from .report import anytime_figure
    from .stats import stats_markdown

    runs, best = _as_planners(df)
    runs = runs.assign(family=df["family"])
    top = float(runs["budget"].max())
    names = []
    for fam in dict.fromkeys(runs["family"]):
        g = runs[(runs["family"] == fam) & np.isclose(runs["budget"], top)]
        save_figure(root / f"anytime_{fam}.png", anytime_figure(g, best, by="seconds", title=f"{fam} ({top:g} s runs)"))
        names.append(f"anytime_{fam}.png")
    write_text(root / "statistics.md", stats_markdown(runs, best, planners=list(dict.fromkeys(runs["planner"]))))
    return names + ["statistics.md"]


def write_suite_section(out: str | Path, *, quick: bool = False) -> str:
    """The report's suite section: the tables of the stores under ``out/suite``, its anytime
    curves per family and its statistics (written beside the stores). No sweep is ever run
    by the report (``quick`` changes nothing)."""
    from .curvature_study import report_markdown

    del quick
    root = Path(out) / "suite"
    md = suite_markdown(root)
    df = load_suite(root)
    if df is not None:
        files = write_suite_figures(df, root)
        md += ("\nStatistics per family and budget (bootstrap and Wilson intervals, Friedman and Holm-corrected "
               "Wilcoxon tests): [suite/statistics.md](suite/statistics.md).\n\n")
        md += "\n".join(f"![anytime {f[8:-4]}](suite/{f})" for f in files if f.endswith(".png")) + "\n"
    return md + ("\n### Side by side with OMPL's curvature-constrained planners (issue 11)\n\n"
                 + report_markdown(root / CURVATURE_DIR))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m experiments.report_suite``: run the suite's sweeps (what is missing)."""
    from .cli import main as cli_main

    p = ScriptParser(prog="python -m experiments.report_suite", description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results/suite", help="directory of the sweeps' stores (default: results/suite)")
    p.add_argument("--sweeps", default=",".join(SWEEPS), help=f"comma-separated, of {', '.join(SWEEPS)} (default: all)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default: 1, fair wall-clock budgets)")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.sweeps.split(",") if n.strip()]
    bad = [n for n in names if n not in SWEEPS]
    if bad or args.workers < 1:
        print(f"python -m experiments.report_suite: error: unknown sweep {bad[0]!r}" if bad else
              "python -m experiments.report_suite: error: --workers must be >= 1", file=sys.stderr)
        return 2
    for name in names:
        rc = cli_main(sweep_argv(name, args.out, workers=args.workers))
        if rc != 0:
            return rc
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
