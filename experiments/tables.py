"""The anytime-quality table: per planner and budget, how good and how fast.

Input is a runs frame (:meth:`experiments.store.ResultsStore.frame`, or ``runs.csv``
read back); output is one row per (planner, budget kind, budget) with

``runs``, ``errors``
    Runs in the group, and those whose status is ``"error"`` (counted as failures).
``success_rate``
    Fraction of runs that returned a feasible path.
``cost_median``, ``cost_q25``, ``cost_q75``
    Median and quartiles of the final cost, a run without a feasible path counting
    as ``inf`` (so a median is ``inf`` when fewer than half the runs succeed).
``ratio_median``, ``ratio_q25``, ``ratio_q75``
    The same for the ratio of the cost to the best-known cost of the run's problem
    (:func:`best_known`: the best feasible cost over every run of every planner in the
    frame). Problems that no run solved have no best-known cost and are left out.
``ttff_median_s``, ``ttff_median_evals``
    Median time (seconds, evaluations) to the first feasible path over the runs that
    found one (the share that did is ``success_rate``).
``within5_rate``, ``within5_median_s``, ``within5_median_evals``
``within1_rate``, ``within1_median_s``, ``within1_median_evals``
    Share of runs whose best cost came within 5 % (1 %) of the best-known cost, and
    the median time and evaluations to get there over the runs that did (NaN when none
    did). Times come from the anytime traces.

Quantiles with ``inf`` follow linear interpolation between order statistics, an
interpolation that touches ``inf`` giving ``inf`` (:func:`quantile`).
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from .store import parse_trace

__all__ = [
    "quantile",
    "best_known",
    "add_ratios",
    "time_to_within",
    "anytime_table",
    "table_markdown",
    "fmt3",
    "fmt_ratio",
    "fmt_rate",
    "TABLE_COLUMNS",
]

TABLE_COLUMNS = (
    "planner",
    "budget_kind",
    "budget",
    "runs",
    "errors",
    "success_rate",
    "cost_median",
    "cost_q25",
    "cost_q75",
    "ratio_median",
    "ratio_q25",
    "ratio_q75",
    "ttff_median_s",
    "ttff_median_evals",
    "within5_rate",
    "within5_median_s",
    "within5_median_evals",
    "within1_rate",
    "within1_median_s",
    "within1_median_evals",
)


def quantile(values: Iterable[float], q: float) -> float:
    """The ``q`` quantile of ``values`` (linear interpolation), ``inf``-aware.

    ``numpy.quantile`` returns NaN when it interpolates between two infinite values;
    here an interpolation that involves ``inf`` is ``inf`` and an exact order
    statistic is returned as is. NaN values are dropped; an empty input gives NaN.

    Parameters
    ----------
    values : iterable of float
    q : float
        In [0, 1].

    Returns
    -------
    float

    Examples
    --------
    >>> quantile([1.0, 2.0, 3.0, math.inf], 0.5)
    2.5
    >>> quantile([1.0, math.inf, math.inf], 0.5)
    inf
    """
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"quantile: q must be in [0, 1], got {q}")
    v = np.sort(np.asarray([x for x in values if not (isinstance(x, float) and math.isnan(x))], dtype=float))
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    pos = q * (v.size - 1)
    lo = int(math.floor(pos))
    hi = min(lo + 1, v.size - 1)
    frac = pos - lo
    if frac == 0.0 or lo == hi:
        return float(v[lo])
    if math.isinf(v[hi]) or math.isinf(v[lo]):
        return math.inf
    return float(v[lo] + frac * (v[hi] - v[lo]))


def _cost(frame: pd.DataFrame) -> pd.Series:
    """Final cost with infeasible and failed runs as ``inf``."""
    c = pd.to_numeric(frame["cost"], errors="coerce").astype(float).fillna(math.inf)
    feas = frame["feasible"].astype(bool)
    return c.where(feas, math.inf)


def best_known(frame: pd.DataFrame) -> pd.Series:
    """Best feasible cost of each problem over every run in ``frame`` (NaN if none).

    Parameters
    ----------
    frame : DataFrame
        Runs with at least ``problem``, ``feasible``, ``cost``.

    Returns
    -------
    Series indexed by problem.
    """
    c = _cost(frame)
    best = c.groupby(frame["problem"]).min()
    return best.where(np.isfinite(best), math.nan)


def add_ratios(frame: pd.DataFrame, best: pd.Series | None = None) -> pd.DataFrame:
    """A copy of ``frame`` with ``best_known`` and ``ratio`` (cost / best-known; ``inf``
    for a run without a feasible path, NaN where the problem has no best-known cost)."""
    best = best_known(frame) if best is None else best
    out = frame.copy()
    out["best_known"] = out["problem"].map(best).astype(float)
    c = _cost(out)
    out["ratio"] = np.where(np.isfinite(out["best_known"]), c / out["best_known"], math.nan)
    return out


def time_to_within(trace: np.ndarray, target: float) -> tuple[float, float]:
    """First (seconds, evaluations) at which a trace's best cost is <= ``target``.

    Parameters
    ----------
    trace : ndarray, shape (T, 3)
        Rows of elapsed seconds, evaluations, best cost so far.
    target : float

    Returns
    -------
    (float, float)
        ``(inf, inf)`` if never reached (or ``target`` is NaN).
    """
    tr = np.asarray(trace, dtype=float).reshape(-1, 3)
    if not math.isfinite(target) or tr.shape[0] == 0:
        return math.inf, math.inf
    hit = np.nonzero(tr[:, 2] <= target)[0]
    if hit.size == 0:
        return math.inf, math.inf
    i = int(hit[0])
    return float(tr[i, 0]), float(tr[i, 1])


def _finite_median(values: Sequence[float]) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def anytime_table(frame: pd.DataFrame, best: pd.Series | None = None) -> pd.DataFrame:
    """The anytime-quality table (see the module notes for every column).

    Parameters
    ----------
    frame : DataFrame
        Runs: ``problem, planner, budget_kind, budget, status, feasible, cost,
        time_to_first_feasible_s, evaluations_to_first_feasible, trace``.
    best : Series, optional
        Best-known cost per problem (default: :func:`best_known` of ``frame``). Pass it
        when tabulating a subset of a larger store.

    Returns
    -------
    DataFrame
        One row per (planner, budget kind, budget), columns :data:`TABLE_COLUMNS`,
        planners in order of first appearance, budgets ascending.
    """
    if len(frame) == 0:
        return pd.DataFrame(columns=list(TABLE_COLUMNS))
    df = add_ratios(frame, best)
    rows = []
    order = list(dict.fromkeys(df["planner"]))
    for (planner, kind, budget), g in df.groupby(["planner", "budget_kind", "budget"], sort=False):
        cost = _cost(g)
        feas = g["feasible"].astype(bool).to_numpy()
        ratio = g["ratio"].to_numpy(dtype=float)
        ratio = ratio[~np.isnan(ratio)]
        w5, w1 = [], []
        for tr_text, bk in zip(g["trace"], g["best_known"]):
            tr = parse_trace(tr_text)
            w5.append(time_to_within(tr, 1.05 * bk) if math.isfinite(bk) else (math.inf, math.inf))
            w1.append(time_to_within(tr, 1.01 * bk) if math.isfinite(bk) else (math.inf, math.inf))
        w5a = np.array(w5, dtype=float).reshape(-1, 2)
        w1a = np.array(w1, dtype=float).reshape(-1, 2)
        n_ratio = int(np.isfinite(g["best_known"]).sum())
        ttff_s = pd.to_numeric(g["time_to_first_feasible_s"], errors="coerce").to_numpy(dtype=float)
        ttff_e = pd.to_numeric(g["evaluations_to_first_feasible"], errors="coerce").to_numpy(dtype=float)
        rows.append(
            {
                "planner": planner,
                "budget_kind": kind,
                "budget": float(budget),
                "runs": int(len(g)),
                "errors": int((g["status"] == "error").sum()),
                "success_rate": float(feas.mean()),
                "cost_median": quantile(cost, 0.5),
                "cost_q25": quantile(cost, 0.25),
                "cost_q75": quantile(cost, 0.75),
                "ratio_median": quantile(ratio, 0.5),
                "ratio_q25": quantile(ratio, 0.25),
                "ratio_q75": quantile(ratio, 0.75),
                "ttff_median_s": _finite_median(ttff_s[feas]),
                "ttff_median_evals": _finite_median(ttff_e[feas]),
                "within5_rate": float(np.isfinite(w5a[:, 0]).sum() / n_ratio) if n_ratio else math.nan,
                "within5_median_s": _finite_median(w5a[:, 0]),
                "within5_median_evals": _finite_median(w5a[:, 1]),
                "within1_rate": float(np.isfinite(w1a[:, 0]).sum() / n_ratio) if n_ratio else math.nan,
                "within1_median_s": _finite_median(w1a[:, 0]),
                "within1_median_evals": _finite_median(w1a[:, 1]),
            }
        )
    out = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    out["_p"] = out["planner"].map({p: i for i, p in enumerate(order)})
    out = out.sort_values(["budget_kind", "_p", "budget"], kind="stable").drop(columns="_p").reset_index(drop=True)
    return out


def fmt3(x: float) -> str:
    """Three significant digits; ``inf`` as ``inf``, NaN as an em dash.

    Examples
    --------
    >>> fmt3(1234.5), fmt3(0.012345), fmt3(math.inf), fmt3(math.nan)
    ('1230', '0.0123', 'inf', '—')
    """
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x != 0 and 1e-4 <= abs(x) < 1e5:
        # plain digits between 1e-4 and 1e5 (1234.5 -> '1230'), not exponent notation
        digits = 3 - int(math.floor(math.log10(abs(x)))) - 1
        return f"{round(x, digits):.{max(digits, 0)}f}"
    return f"{x:.3g}"


def fmt_ratio(x: float) -> str:
    """A cost ratio with four decimals, so that 1.0006 and 1.0048 differ; ``inf`` as
    ``inf``, NaN as an em dash.

    Examples
    --------
    >>> fmt_ratio(1.00057), fmt_ratio(2.5), fmt_ratio(math.inf), fmt_ratio(math.nan)
    ('1.0006', '2.5000', 'inf', '—')
    """
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.4f}"


def fmt_rate(x: float) -> str:
    """A fraction as a percentage (``0.95 -> '95%'``, one decimal below 10 %)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    p = 100.0 * x
    return f"{p:.0f}%" if p >= 10 or p == 0 else f"{p:.1f}%"


def _budget_label(kind: str, budget: float) -> str:
    return f"{budget:g} s" if kind == "seconds" else f"{int(budget)} evals"


def table_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown for people: 3 significant digits, ratios with four decimals
    (:func:`fmt_ratio`), rates in %.

    Time columns are in seconds for wall-clock budgets and in evaluations for
    evaluation budgets; a time with ``—`` means no run got there.
    """
    if len(table) == 0:
        return "_no runs_\n"
    lines = []
    for kind, t in table.groupby("budget_kind", sort=False):
        unit = "s" if kind == "seconds" else "evals"
        suffix = "s" if kind == "seconds" else "evals"
        head = (
            f"| planner | budget | runs | success | median cost [IQR] | median ratio to best [IQR] | "
            f"first feasible ({unit}) | within 5 %: share, median {unit} | within 1 %: share, median {unit} |"
        )
        lines += [head, "|---|---|---:|---:|---|---|---:|---|---|"]
        for _, r in t.iterrows():
            err = f" ({int(r['errors'])} errors)" if r["errors"] else ""
            lines.append(
                f"| {r['planner']} | {_budget_label(kind, r['budget'])} | {int(r['runs'])}{err} | {fmt_rate(r['success_rate'])} | "
                f"{fmt3(r['cost_median'])} [{fmt3(r['cost_q25'])}, {fmt3(r['cost_q75'])}] | "
                f"{fmt_ratio(r['ratio_median'])} [{fmt_ratio(r['ratio_q25'])}, {fmt_ratio(r['ratio_q75'])}] | "
                f"{fmt3(r[f'ttff_median_{suffix}'])} | "
                f"{fmt_rate(r['within5_rate'])}, {fmt3(r[f'within5_median_{suffix}'])} | "
                f"{fmt_rate(r['within1_rate'])}, {fmt3(r[f'within1_median_{suffix}'])} |"
            )
        lines.append("")
    return "\n".join(lines)
