"""The report's suite section (experiments/report_suite.py) from stores written by ``uavplan compare``."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from experiments.cli import main
from experiments.report_suite import SWEEP_DIR, SWEEPS, family_table, load_suite, suite_markdown, sweep_argv, target_table


def _sweep(out, name, *extra):
    argv = ["compare", "--scenarios", "walls-i0", "--budgets", "0.1,0.5,2", "--seeds", "1", "--workers", "1",
            "--no-figures", "--progress", "off", *extra, "--out", str(out / name)]
    assert main(argv) == 0


@pytest.fixture(scope="module")
def suite_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    _sweep(out, "polyline", "--planners", "pso,ompl:InformedRRTstar" if _has_ompl() else "pso")
    _sweep(out, "auto", "--planners", "pso", "--param", "pso:n_waypoints=auto")
    _sweep(out, "flown", "--planners", "pso", "--turn-radius", "auto")
    _sweep(out, "flown-auto", "--planners", "pso", "--turn-radius", "auto", "--param", "pso:n_waypoints=auto")
    return out


def _has_ompl() -> bool:
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


def test_sweep_commands_are_compare_commands():
    for name in SWEEPS:
        argv = sweep_argv(name, "DIR")
        assert argv[0] == "compare" and argv[-1].endswith(SWEEP_DIR.get(name, name)) and "--scenarios" in argv
    assert sweep_argv("rival", "DIR")[sweep_argv("rival", "DIR").index("--seeds") + 1] == "5"


def test_tables_from_the_stores(suite_dir):
    df = load_suite(suite_dir)
    assert set(df["sweep"]) == set(SWEEPS) - set(SWEEP_DIR) and set(df["family"]) == {"walls"}
    # flown problems are rated against the polyline best known of the same problem
    flown = df[df["sweep"] == "flown"]
    assert flown["problem"].str.contains("-R").all() and (flown["base"] == "walls-i0-u0").all()
    from experiments.reference_costs import best_known

    poly = df[(df["sweep"] != "flown") & df["feasible"].astype(bool)]
    digest = poly["scenario_digest"].iloc[0]
    ref = best_known("walls-i0-u0", digest)
    best = min([c for c in [ref, poly["cost"].min()] if c is not None])
    for _, r in flown[flown["feasible"].astype(bool)].iterrows():
        assert r["ratio"] == pytest.approx(r["cost"] / best, rel=1e-12)
    t = family_table(df, 2.0)
    assert list(t["planner"])[:1] == ["pso"] and "pso (waypoints: auto)" in set(t["planner"])
    assert {"pso (as flown)", "pso (as flown, waypoints: auto)"} <= set(t["planner"]) and "walls" in t.columns
    targets = target_table(df)
    assert list(targets["planner"]) == ["pso"]
    row = targets.iloc[0]
    expect = (row["feasible"] == 1.0 and row["median_0.5s"] <= 1.002 and row["max_2s"] <= 1.01
              and row["rival_better_problems"] == 0)
    assert bool(row["met"]) == bool(expect)


def test_markdown_says_what_ran_and_what_did_not(suite_dir, tmp_path):
    md = suite_markdown(suite_dir)
    assert "### Hardness" in md and "### At 2 s" in md and "### Targets" in md
    stores = len(set(SWEEP_DIR.get(n, n) for n in SWEEPS))
    assert "not run" not in md and md.count(" runs, `") == stores
    empty = suite_markdown(tmp_path / "nothing")
    assert "No suite store" in empty and empty.count("not run") == stores


def test_ratio_infinite_for_runs_without_a_feasible_path(suite_dir):
    df = load_suite(suite_dir)
    bad = df[~df["feasible"].astype(bool)]
    assert np.isinf(bad["ratio"]).all()
    assert math.isfinite(df.loc[df["feasible"].astype(bool), "ratio"].max())
    assert isinstance(df, pd.DataFrame)


def test_section_writes_figures_and_statistics(suite_dir, tmp_path):
    import shutil

    from experiments.report_suite import write_suite_section

    shutil.copytree(suite_dir, tmp_path / "suite")
    md = write_suite_section(tmp_path)
    assert (tmp_path / "suite" / "anytime_walls.png").stat().st_size > 0
    stats = (tmp_path / "suite" / "statistics.md").read_text()
    assert "pso (as flown)" in stats and "walls" in stats
    assert "suite/anytime_walls.png" in md and "suite/statistics.md" in md
