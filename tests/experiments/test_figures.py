"""Figures say what they leave out (issue 10, 'Figures'): checked on their artists, not pixels."""

from __future__ import annotations

import json
import math
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from experiments.harness import ExperimentConfig, build_tasks, make_problems, run_task
from experiments.plots import NO_FEASIBLE, anytime_figure, path_gap, path_styles, same_routes
from experiments.report import anytime_figure as compare_anytime_figure
from experiments.report import gallery_figure


def texts(fig) -> list[str]:
    """Every text artist of a figure (figure texts, axes texts, titles)."""
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [t.get_text() for t in ax.texts] + [ax.get_title()]
    return out


def words(text_artist) -> str:
    """A text artist's text with its line wrapping undone."""
    return " ".join(text_artist.get_text().split())


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ---- plan's anytime.png (experiments.plots.anytime_figure)


def test_plan_anytime_without_a_feasible_path_says_so_without_a_warning():
    trace = np.array([[0.0004, 100, math.inf], [0.0012, 200, math.inf]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the empty legend used to warn
        fig = anytime_figure([("pso-paper", trace)], title="t")
    (ax,) = fig.axes
    assert ax.get_legend() is None and ax.get_lines() == []
    (note,) = ax.texts
    assert words(note) == f"pso-paper: {NO_FEASIBLE} (200 evaluations, 0.0012 s)"
    assert ax.get_xlim() == pytest.approx((0.0004, 0.004))  # the time the run searched, not matplotlib's 1-10 s


def test_plan_anytime_names_the_trace_it_could_not_draw():
    ok = np.array([[0.001, 10, 5.0], [0.01, 100, 4.0]])
    bad = np.array([[0.001, 10, math.inf]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = anytime_figure([("a", ok), ("b", bad)])
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["a"]
    assert [words(t) for t in ax.texts] == [f"b: {NO_FEASIBLE} (10 evaluations, 0.001 s)"]


# ---- compare's figures from runs


def run_frame(n_problems: int = 3, planners=("pso",), budget: int = 400) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Real runs (in this process) of ``planners`` on the first problems of paper seed 0,
    and the matching ``problems`` table."""
    probs = tuple(make_problems(["paper"], [0])[:n_problems])
    cfg = ExperimentConfig(probs, tuple(planners), (budget,), "evaluations", 1, 0)
    frame = pd.DataFrame([run_task(t) for t in build_tasks(cfg)])
    assert frame["feasible"].all()
    return frame, pd.DataFrame([p.record() for p in probs])


def renamed(frame: pd.DataFrame, planner: str, new: str, **changes) -> pd.DataFrame:
    g = frame[frame["planner"] == planner].assign(planner=new, **changes)
    g["key"] = g["key"] + new
    return g


@pytest.fixture(scope="module")
def runs():
    return run_frame()


def test_compare_anytime_lists_a_planner_with_no_feasible_median(runs):
    frame, _ = runs
    never = renamed(frame, "pso", "never", feasible=False, cost=math.inf,
                    trace=json.dumps([[0.001, 50, None], [0.002, 400, None]]))
    fig = compare_anytime_figure(pd.concat([frame, never], ignore_index=True))
    left, right = fig.axes
    assert [t.get_text() for t in right.get_legend().get_texts()] == ["pso (3 runs at 400 evals)"]
    (note,) = left.texts
    assert words(note).startswith(f"never: {NO_FEASIBLE} in the median run") and "0% of 3 runs" in words(note)


def test_compare_anytime_with_nothing_to_draw_says_so_on_both_panels(runs):
    frame, _ = runs
    never = renamed(frame, "pso", "never", feasible=False, cost=math.inf,
                    trace=json.dumps([[0.001, 50, None], [0.002, 400, None]]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = compare_anytime_figure(never)
    assert all(ax.get_legend() is None for ax in fig.axes)
    assert all(len(ax.texts) == 1 and NO_FEASIBLE in ax.texts[0].get_text() for ax in fig.axes)


def test_gallery_has_a_top_view_per_problem_and_names_what_it_leaves_out(runs):
    frame, problems = runs
    fig = gallery_figure(frame, problems, n_problems=2)
    views3d = [ax for ax in fig.axes if ax.name == "3d"]
    tops = [ax for ax in fig.axes if ax.get_title() == "top view"]
    assert len(views3d) == len(tops) == 2
    shown = {ax.get_title().split(" ")[0] for ax in views3d}
    (left_out,) = set(frame["problem"]) - shown
    footer = "\n".join(t.get_text() for t in fig.texts)
    assert "2 of 3 problems shown" in footer and f"not shown (shorter detours): {left_out}" in footer
    for top in tops:  # coloured by height (a colour bar) and with the path on it
        assert len(top.patches) >= 10 and len(top.get_lines()) == 1


def test_gallery_draws_an_unsolved_problem_with_a_note(runs):
    frame, problems = runs
    unsolved = frame["problem"] == frame["problem"].iloc[0]
    frame = frame.assign(feasible=~unsolved, cost=np.where(unsolved, math.inf, frame["cost"]))
    fig = gallery_figure(frame, problems, n_problems=3)
    pid = frame["problem"].iloc[0]
    assert f"{pid} (no feasible path)" in texts(fig)
    assert f"{NO_FEASIBLE}: pso" in texts(fig)


def test_gallery_shows_planners_with_the_same_route(runs):
    frame, problems = runs
    both = pd.concat([frame, renamed(frame, "pso", "copy")], ignore_index=True)
    fig = gallery_figure(both, problems, n_problems=1)
    top = next(ax for ax in fig.axes if ax.get_title() == "top view")
    labels = [t.get_text() for t in top.get_legend().get_texts()]
    assert len(labels) == 2 and labels[1].startswith("copy:") and labels[1].endswith("(same route as pso)")
    a, b = top.get_lines()
    assert np.array_equal(a.get_xydata(), b.get_xydata())  # the same path ...
    assert (a.get_linestyle(), a.get_marker()) != (b.get_linestyle(), b.get_marker())  # ... drawn so both show
    assert a.get_linewidth() > b.get_linewidth()  # the first underneath, wider


def test_same_routes_and_styles():
    a = np.array([[0.0, 0, 0], [50, 0, 0], [100, 0, 0]])
    b = a + [0, 4, 0]
    c = np.array([[0.0, 0, 0], [50, 60, 0], [100, 0, 0]])
    assert path_gap(a, b) == pytest.approx(4.0) and path_gap(a, c) == pytest.approx(60.0)
    assert same_routes([("a", a), ("b", b), ("c", c), ("d", c)], tol=5.0) == {"b": "a", "d": "c"}
    st = path_styles(5)
    assert len({(s["ls"], s["marker"]) for s in st}) == 5
    assert all(x["lw"] > y["lw"] for x, y in zip(st, st[1:]))


def test_profiles_without_any_feasible_run_say_so(runs):
    from experiments.report import profile_figure

    frame, _ = runs
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the empty legend used to warn
        fig = profile_figure(frame.assign(feasible=False, cost=math.inf))
    (ax,) = fig.axes
    assert ax.get_legend() is None and [words(t) for t in ax.texts] == [f"{NO_FEASIBLE} in any run"]


def test_anytime_minor_tick_labels_are_quiet_over_a_decade_or_more():
    tr = np.array([[1.5e-4, 10, 5.0], [9e-3, 100, 4.0]])
    fig = anytime_figure([("a", tr)])
    fig.canvas.draw()
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_xticklabels(minor=True) if t.get_text()] == []
    assert [t.get_text() for t in ax.get_xticklabels() if t.get_text()]  # the decade is labelled
    short = anytime_figure([("a", np.array([[2e-3, 10, 5.0], [5e-3, 100, 4.0]]))])  # under a decade: minor labels kept
    short.canvas.draw()
    assert [t.get_text() for t in short.axes[0].get_xticklabels(minor=True) if t.get_text()]


def test_compare_anytime_curves_on_one_another_both_show(runs):
    frame, _ = runs
    fig = compare_anytime_figure(pd.concat([frame, renamed(frame, "pso", "copy")], ignore_index=True))
    for ax in fig.axes:
        a, b = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert np.array_equal(a.get_ydata(), b.get_ydata(), equal_nan=True)
        assert a.get_linestyle() != b.get_linestyle() and a.get_linewidth() > b.get_linewidth()
