"""``uavplan report``: the project's main job, the default comparison written up.

Runs the default sweep (the 20 paper problems of scenario seeds 0-3, every registered
planner of the default list, wall-clock budgets 0.1, 0.5 and 2 s (the budgets the
issues' tables use), one seed per problem (the spread in the tables is over the 20
problems; `uavplan compare --seeds N` gives more), one run for deterministic planners),
then the consistency study (50 seeds per planner at 0.2 s on one problem). With the
nine planners of the default list that is 20 x 9 x 2.6 s + 8 x 50 x 0.2 s, about 550
CPU seconds, under 5 minutes of wall time on 2 workers (plus process overhead), then
the guidance, mission and suite sections (about 6 minutes): about
11 minutes on 2 cores in all; and writes ``OUT/REPORT.md`` with the tables,
figures, the exact command, versions, git commit, machine, cores, workers and wall
times. Sweep results live in ``OUT/compare/`` and ``OUT/consistency/`` (each with its
results store, so an interrupted report resumes where it stopped). ``--quick`` runs a
tiny evaluation-budget version for tests.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..stats import stats_markdown
from .common import name_list, pos_int

__all__ = ["add_parser", "run", "default_setup", "SECTIONS", "section_markdown", "consistency_markdown"]

#: Problem of the consistency study: paper scenario seed 2, UAV 2, whose straight line
#: crosses 6 obstacles (the most of the 20 problems), so the route is a real choice.
#: (The quick mode, without that problem, uses its first problem.)
CONSISTENCY_PROBLEM = "paper-s2-u2"


def _guidance_section(out: Path, *, quick: bool) -> str:
    """The guidance section (:func:`experiments.report_guidance.write_guidance_section`)."""
    from ..report_guidance import write_guidance_section

    return write_guidance_section(out, quick=quick)


def _mission_section(out: Path, *, quick: bool) -> str:
    """The mission section (:func:`experiments.report_mission.write_mission_section`)."""
    from ..report_mission import write_mission_section

    return write_mission_section(out, quick=quick)


def _suite_section(out: Path, *, quick: bool) -> str:
    """The suite section (:func:`experiments.report_suite.write_suite_section`)."""
    from ..report_suite import write_suite_section

    return write_suite_section(out, quick=quick)


#: The sections written by other modules (imported when the section runs): name -> writer
#: ``(out, *, quick) -> Markdown``.
SECTIONS: dict[str, Callable[..., str]] = {
    "guidance": _guidance_section,
    "mission": _mission_section,
    "suite": _suite_section,
}


def section_list(text: str) -> list[str]:
    """argparse type: comma-separated section names from :data:`SECTIONS`, or ``none``."""
    names = [p.strip() for p in text.split(",") if p.strip()]
    if names == ["none"]:
        return []
    for n in names:
        if n not in SECTIONS:
            raise argparse.ArgumentTypeError(
                f"unknown section {n!r}; expected some of {', '.join(SECTIONS)} or none"
            )
    return names


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``report`` sub-command to ``sub``."""
    p = sub.add_parser(
        "report",
        help="run the default comparison and write REPORT.md",
        description="Run the default sweep (20 paper problems x the registered planners x budgets 0.1, 0.5, 2 s "
        "x 1 seed), the consistency study (50 seeds per planner at 0.2 s on one problem), the guidance and "
        "mission sections, and write OUT/REPORT.md with tables, figures, command, versions and machine.",
    )
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument("--quick", action="store_true", help="a tiny sweep (evaluation budgets, 2 problems) for tests")
    p.add_argument(
        "--planners", type=name_list, default=None, help="planners (default: every registered one of the default list)"
    )
    p.add_argument(
        "--sections",
        type=section_list,
        default=list(SECTIONS),
        help="other sections to include: guidance,mission,suite (default; suite reads the stores under OUT/suite, "
        "see experiments/report_suite.py) or none",
    )
    p.add_argument(
        "--executor", choices=["local", "dask"], default="local", help="local process pool (default) or Dask"
    )
    p.add_argument("--workers", type=pos_int, default=None, help="worker processes (default: the number of cores)")
    p.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask scheduler (with --executor dask)")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto", help="progress bars (default: auto)")
    p.set_defaults(func=run)
    return p


def default_setup(quick: bool) -> dict:
    """The sweep and consistency settings of the report (``quick`` for tests)."""
    if quick:
        return {
            "scenario_seeds": [0],
            "n_problems": 2,
            "budget_kind": "evaluations",
            "budgets": [200, 600],
            "seeds": 2,
            "consistency_runs": 10,
            "consistency_budget": 300,
        }
    return {
        "scenario_seeds": [0, 1, 2, 3],
        "n_problems": None,
        "budget_kind": "seconds",
        "budgets": [0.1, 0.5, 2.0],
        "seeds": 1,
        "consistency_runs": 50,
        "consistency_budget": 0.2,
    }


def section_markdown(write: Callable[..., str], out: Path, *, quick: bool) -> tuple[str, bool]:
    """The Markdown of a section (``write(out, quick=quick)``) and whether it failed: an
    exception inside the writer is reported in the section (and counted as a failure),
    never replaced by made-up content."""
    try:
        return str(write(out, quick=quick)), False
    except Exception as exc:  # reported, not hidden
        return f"_This section failed: `{type(exc).__name__}: {exc}`._\n", True


def consistency_markdown(table, *, problem: str, budget_label: str) -> str:
    """The consistency table as Markdown."""
    from ..tables import fmt3, fmt_rate

    lines = [
        f"Each planner ran {int(table['runs'].max()) if len(table) else 0} times (seeds from the root seed) on "
        f"`{problem}` with a budget of {budget_label}. Two runs give *the same result* when their costs are within "
        "1 % of the modal cost (the cost with the most runs within 1 % of it) and they take the most common route "
        "(route signature: for every obstacle, over it or on which side, from the exact ground-track geometry; "
        "see `experiments/consistency.py`). Planners that declare themselves deterministic run once. The paper "
        "reports 48 of 50 (96 %) for its PSO on its own runs.",
        "",
        "| planner | runs | feasible | best cost | modal cost | within 1 % of modal | most common route | same result "
        "| distinct routes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['planner']} | {int(r['runs'])} | {fmt_rate(r['feasible_rate'])} | {fmt3(r['best_cost'])} | "
            f"{fmt3(r['modal_cost'])} | {fmt_rate(r['within_rate'])} | {fmt_rate(r['route_rate'])} | "
            f"**{fmt_rate(r['same_rate'])}** ({int(round(r['same_rate'] * r['runs']))}/{int(r['runs'])}) | "
            f"{int(r['n_routes'])} |"
        )
    return "\n".join(lines) + "\n"


def _versions_md(sweeps) -> str:
    """The package versions recorded with the last sweep, as ``name version, ...``."""
    import json

    last = sweeps.iloc[-1]
    versions = json.loads(last["versions"]) if isinstance(last["versions"], str) else {}
    return ", ".join(f"{k} {v}" for k, v in versions.items())


#: The other sections in report order: name in :data:`SECTIONS` -> heading.
SECTION_TITLES = (
    ("guidance", "Guidance"),
    ("mission", "Mission"),
    ("suite", "Benchmark suite (every problem family)"),
)


@dataclass(frozen=True, eq=False)
class _Plan:
    """What the report runs: settings, planners, problems and the two sweep configurations."""

    quick: bool
    setup: dict
    planners: list[str]
    skipped: list[str]  # registered planners of the default list that could not be loaded
    problems: list
    config: Any  # experiments.harness.ExperimentConfig of the comparison sweep
    cons_problem: list
    cons_config: Any  # ... and of the consistency study

    @property
    def unit(self) -> str:
        """The budgets' unit as the report writes it: ``s`` or ``evaluations``."""
        return "s" if self.setup["budget_kind"] == "seconds" else "evaluations"


def run(args: argparse.Namespace) -> int:
    """Run ``uavplan report``.

    Validates the arguments and the planners before writing anything, runs the
    comparison sweep, the consistency study and the other sections, and writes
    ``OUT/REPORT.md``.

    Returns
    -------
    int
        0, or 1 when one of the other sections failed (the failure is in REPORT.md).
    """
    from ..harness import build_tasks
    from ..io import ensure_out_dir
    from ..report import assemble_report
    from .compare import command_line

    if args.scheduler and args.executor != "dask":
        raise ValueError("--scheduler: only with --executor dask")
    plan = _make_plan(args)
    build_tasks(plan.config)  # every planner can be made: fail before writing anything
    out = ensure_out_dir(args.out)  # writable, before any run
    progress = {"auto": None, "on": True, "off": False}[args.progress]
    command = command_line()
    _announce_duration(plan, args.workers)
    t_all = time.perf_counter()
    kw = dict(
        executor=args.executor, workers=args.workers, scheduler=args.scheduler, command=command, progress=progress
    )
    res, cons, ctable = _run_sweeps(plan, out, kw)
    t_sweeps = time.perf_counter() - t_all
    other, failed = _other_sections(args.sections, out, quick=args.quick)
    t_total = time.perf_counter() - t_all
    sections = [
        ("Run", _run_md(plan, command, res, cons, t_total)),
        ("Anytime quality", _sweep_md(plan, res)),
        ("Statistics", stats_markdown(res["frame"], res["best"], planners=plan.planners)),
        ("Consistency (the paper's 48 of 50 runs)", _consistency_section_md(plan, ctable)),
        *other,
        ("Reproduce", _reproduce_md(plan, command)),
    ]
    assemble_report(out / "REPORT.md", "uavplan report: anytime multi-UAV path planning compared", sections)
    print(f"wrote {out}/REPORT.md ({t_total:.0f} s: sweeps {t_sweeps:.0f} s)")
    if failed:
        print(f"uavplan report: error: report section(s) {', '.join(failed)} failed (see REPORT.md)", file=sys.stderr)
        return 1
    return 0


def _resolve_planners(names: list[str] | None, skipped: list[str]) -> list[str]:
    """The planners to run: ``names`` checked against the registry, or the default list.

    Planners of the default list that cannot be loaded are appended to ``skipped`` (and
    named on stderr).

    Raises
    ------
    ValueError
        An unknown planner in ``names``, or no planner at all.
    """
    from ..harness import default_planners

    if names is not None:
        from planners import available

        planners = list(names)
        for name in planners:
            if name not in available():
                raise ValueError(f"--planners: unknown planner {name!r}; available: {', '.join(available())}")
    else:
        planners = default_planners(skipped=skipped)
        for msg in skipped:
            print(f"uavplan report: skipping planner {msg}", file=sys.stderr)
    if not planners:
        raise ValueError("no planner of the default list is registered")
    return planners


def _make_plan(args: argparse.Namespace) -> _Plan:
    """The settings, planners, problems and sweep configurations of this run."""
    from ..harness import ExperimentConfig, make_problems

    setup = default_setup(args.quick)
    skipped: list[str] = []
    planners = _resolve_planners(args.planners, skipped)
    problems = make_problems(["paper"], setup["scenario_seeds"])
    if setup["n_problems"]:
        problems = problems[: setup["n_problems"]]
    config = ExperimentConfig(
        problems=tuple(problems),
        planners=tuple(planners),
        budgets=tuple(setup["budgets"]),
        budget_kind=setup["budget_kind"],
        repetitions=setup["seeds"],
        root_seed=0,
    )
    cons_problem = [p for p in problems if p.problem_id == CONSISTENCY_PROBLEM] or problems[:1]
    cons_config = ExperimentConfig(
        problems=tuple(cons_problem),
        planners=tuple(planners),
        budgets=(setup["consistency_budget"],),
        budget_kind=setup["budget_kind"],
        repetitions=setup["consistency_runs"],
        root_seed=1,
    )
    return _Plan(args.quick, setup, planners, skipped, problems, config, cons_problem, cons_config)


def _announce_duration(plan: _Plan, workers: int | None) -> None:
    """With wall-clock budgets, print to stderr about how long the sweeps will take."""
    from ..harness import build_tasks

    if plan.config.budget_kind != "seconds":
        return
    n_workers = workers or (os.cpu_count() or 1)
    busy = sum(t.budget for c in (plan.config, plan.cons_config) for t in build_tasks(c))
    print(
        f"uavplan report: {busy:.0f} s of planner budgets on {n_workers} workers: about "
        f"{1.25 * busy / n_workers / 60:.0f} min for the sweeps (less for runs already in the store)",
        file=sys.stderr,
    )


def _run_sweeps(plan: _Plan, out: Path, kw: dict):
    """Run the comparison sweep and the consistency study; write the consistency table and figure.

    Returns
    -------
    (dict, dict, pandas.DataFrame)
        The results of :func:`experiments.commands.compare.execute` for the sweep and
        the study, and the consistency table.
    """
    from ..consistency import consistency_table
    from ..io import save_figure, write_csv
    from ..report import consistency_figure
    from .compare import execute

    res = execute(plan.config, out / "compare", desc="report: sweep", **kw)
    cons = execute(plan.cons_config, out / "consistency", desc="report: consistency", figures=False, **kw)
    cons_frame = cons["frame"]  # ordered like `planners`
    boxes = plan.cons_problem[0].build().inflated_boxes
    ctable = consistency_table(cons_frame, boxes)
    write_csv(out / "consistency" / "consistency.csv", ctable)
    save_figure(out / "consistency" / "consistency.png", consistency_figure(cons_frame, boxes))
    return res, cons, ctable


def _other_sections(names: list[str], out: Path, *, quick: bool) -> tuple[list[tuple[str, str]], list[str]]:
    """The sections of :data:`SECTION_TITLES` as ``(title, Markdown)``, and the names of those that failed."""
    other: list[tuple[str, str]] = []
    failed = []
    for name, title in SECTION_TITLES:
        if name not in names:
            other.append((title, "_Not included in this run (`--sections`)._\n"))
            continue
        t_sec = time.perf_counter()
        md, fail = section_markdown(SECTIONS[name], out, quick=quick)
        print(f"uavplan report: {name} section {time.perf_counter() - t_sec:.0f} s", file=sys.stderr)
        other.append((title, md))
        if fail:
            failed.append(name)
    return other, failed


def _run_md(plan: _Plan, command: str, res: dict, cons: dict, t_total: float) -> str:
    """Section "Run": command, finishing time, wall times, versions, machine and executor."""
    s = res["summary"]
    sweeps = res["sweeps"]
    last = sweeps.iloc[-1]
    ex = res["executor"]
    lines = [
        f"- command: `{command}`" + (" (quick mode: a tiny sweep for tests, not the results)" if plan.quick else ""),
        f"- finished: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
        f"- wall time: {t_total:.0f} s in total; comparison sweep {s.wall_s:.0f} s ({s.n_run} runs now, "
        f"{s.n_skipped} already in the store), consistency sweep {cons['summary'].wall_s:.0f} s",
        f"- package {last['package_version']}, git commit `{last['git_commit']}`",
        f"- machine: {last['machine']}, host `{last['hostname']}`, {last['cores']} cores; executor "
        f"{ex['executor']} with {ex['workers']} workers (one planner run per worker at a time)",
        f"- versions: {_versions_md(sweeps)}",
    ]
    if plan.skipped:
        lines.append(f"- registered but not loadable, left out: {'; '.join(plan.skipped)}")
    return "\n".join(lines)


def _sweep_md(plan: _Plan, res: dict) -> str:
    """Section "Anytime quality": what was run, the comparison tables, links and figures."""
    from ..report import FIGURES

    setup = plan.setup
    budgets_txt = ", ".join(f"{b:g}" for b in setup["budgets"]) + f" {plan.unit}"
    lines = [
        f"{len(plan.problems)} problems (one UAV's start and goal each: paper scenario, seeds "
        f"{', '.join(map(str, setup['scenario_seeds']))}), planners {', '.join(f'`{p}`' for p in plan.planners)}, "
        f"budgets {budgets_txt}, {setup['seeds']} seeds per (problem, planner, budget) for stochastic planners "
        f"(one run for deterministic ones), root seed 0: {res['summary'].n_tasks} runs. Ratios are to the "
        "best-known cost of each problem, the best feasible cost over every run of every planner in the store. A "
        "run without a feasible path counts as cost inf in medians and quartiles; times to the first feasible path "
        "and to within 5 % / 1 % of the best-known cost are medians over the runs that got there, the share that "
        "did is given beside them.",
        "",
        res["markdown"].rstrip(),
        "",
        "All runs: [compare/runs.csv](compare/runs.csv); table: [compare/table.csv](compare/table.csv); "
        "results store: `compare/store.sqlite`.",
        "",
    ]
    lines += [f"![{cap}](compare/{name})\n\n_{cap}_\n" for name, cap in FIGURES.items() if name in res["files"]]
    return "\n".join(lines)


def _consistency_section_md(plan: _Plan, ctable) -> str:
    """Section "Consistency": the table of :func:`consistency_markdown`, its figure and files."""
    label = f"{plan.setup['consistency_budget']:g} {plan.unit}"
    md = consistency_markdown(ctable, problem=plan.cons_problem[0].problem_id, budget_label=label)
    return md + (
        "\n![consistency](consistency/consistency.png)\n\n_Final cost of every run, filled when the run takes the "
        "planner's most common route; the grey band is the modal cost +- 1 %._\n\n"
        "Runs: `consistency/store.sqlite`, table: [consistency/consistency.csv](consistency/consistency.csv).\n"
    )


def _reproduce_md(plan: _Plan, command: str) -> str:
    """Section "Reproduce": this report's command and the equivalent ``uavplan compare`` sweep."""
    setup = plan.setup
    if plan.unit == "s":
        budget_flag = f" --budgets {','.join(f'{b:g}' for b in setup['budgets'])}"
    else:
        budget_flag = f" --evaluation-budgets {','.join(str(int(b)) for b in setup['budgets'])}"
    compare = (
        f"uavplan compare --scenarios paper --scenario-seeds {','.join(map(str, setup['scenario_seeds']))}"
        f" --planners {','.join(plan.planners)}{budget_flag} --seeds {setup['seeds']} --out results/compare"
    )
    return "\n".join(
        [
            "```bash",
            command if command.startswith("uavplan") else "uavplan report --out results",
            "```",
            "",
            "The same sweep by hand (any planners, budgets, seeds; `--executor dask --scheduler tcp://HOST:PORT` "
            "for a cluster; rerun the same command to finish an interrupted sweep):",
            "",
            "```bash",
            compare,
            "```",
        ]
    )
