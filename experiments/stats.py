"""Statistics a reviewer asks for: intervals and significance tests over a sweep.

Input is a runs frame (:meth:`experiments.store.ResultsStore.frame`, or ``runs.csv``).
Runs are grouped by family and budget. The family of a run is its ``family`` column
when the frame has one, else its problem id without the trailing ``-s<seed>`` and
``-u<uav>`` parts (``paper-s0-u3`` -> ``paper``, ``corridor-u0`` -> ``corridor``).

Per (family, budget, planner):

- the median ratio of the cost to the best known cost of the run's problem
  (:func:`experiments.tables.add_ratios`; a run without a feasible path has ratio
  ``inf``, so the median is ``inf`` when half the runs failed), with a 95 % percentile
  bootstrap interval (:func:`scipy.stats.bootstrap`, an explicitly seeded generator per
  group, so the interval does not depend on which other groups are in the frame);
- the success rate with its 95 % Wilson interval
  (``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``).

Per (family, budget), over the blocks (problem, repetition) in which every planner has
a run: the Friedman test across the planners (three or more) and two-sided Wilcoxon
signed-rank tests for every pair of planners, with Holm's correction over the pairs.
Both compare ratios; a run without a feasible path ranks after every feasible one
(in the Wilcoxon test its ratio is replaced by one more than the largest finite ratio of
the group, so two failures tie). A difference is called significant when its Holm-adjusted
p-value is below 0.05.
"""

from __future__ import annotations

import itertools
import math
import re
import zlib
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats as st

from .tables import add_ratios

__all__ = [
    "ALPHA",
    "family_of",
    "holm",
    "median_ci",
    "wilson_ci",
    "PairTest",
    "GroupTests",
    "summary_table",
    "group_tests",
    "stats_markdown",
]

#: Significance level of the tests (after Holm's correction).
ALPHA = 0.05

_SUFFIX = re.compile(r"(-s\d+)?(-u\d+)?$")


def family_of(problem: str) -> str:
    """The family of a problem id: the id without trailing ``-s<seed>`` / ``-u<uav>``."""
    return _SUFFIX.sub("", problem) or problem


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order as given).

    ``scipy.stats.false_discovery_control`` offers Benjamini-Hochberg/-Yekutieli only.
    """
    p = np.asarray(pvalues, dtype=float)
    m = p.size
    order = np.argsort(p, kind="stable")
    adj = np.maximum.accumulate((m - np.arange(m)) * p[order]).clip(max=1.0)
    out = np.empty(m)
    out[order] = adj
    return out


def _stable_seed(seed: int, *parts: object) -> np.random.Generator:
    key = zlib.crc32("|".join(map(str, parts)).encode())
    return np.random.default_rng([seed, key])


def median_ci(values: Sequence[float], rng: np.random.Generator, *, n_resamples: int = 2000,
              level: float = 0.95) -> tuple[float, float, float]:
    """Median of ``values`` (``inf`` allowed) with a percentile bootstrap interval.

    Returns
    -------
    (median, low, high)
        ``low == high == median`` when all values are equal; NaN everywhere for no
        values; with a single value the interval is that value.
    """
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    med = float(np.median(v))
    if v.size == 1 or np.all(v == v[0]):
        return med, med, med
    finite = v[np.isfinite(v)]
    top = float(finite.max()) if finite.size else 0.0
    big = 2.0 * abs(top) + 1.0  # stands for inf; order is all the median needs
    res = st.bootstrap((np.where(np.isinf(v), big, v),), np.median, n_resamples=n_resamples,
                       confidence_level=level, method="percentile", vectorized=True, rng=rng)
    lo, hi = (float(x) for x in (res.confidence_interval.low, res.confidence_interval.high))
    return med, (math.inf if lo > top else lo), (math.inf if hi > top else hi)


def wilson_ci(successes: int, n: int, *, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate (NaN for ``n == 0``)."""
    if n == 0:
        return math.nan, math.nan
    ci = st.binomtest(int(successes), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def _prepare(frame: pd.DataFrame, best: pd.Series | None) -> pd.DataFrame:
    df = add_ratios(frame, best)
    df["ratio"] = df["ratio"].where(df["feasible"].astype(bool), math.inf)  # also where no run is feasible
    fam = df["family"].astype(str) if "family" in df.columns else df["problem"].astype(str).map(family_of)
    return df.assign(family=fam, feasible=df["feasible"].astype(bool))


def _groups(df: pd.DataFrame):
    return df.groupby(["family", "budget_kind", "budget"], sort=True)


def summary_table(frame: pd.DataFrame, best: pd.Series | None = None, *, seed: int = 0,
                  n_resamples: int = 2000) -> pd.DataFrame:
    """One row per (family, budget_kind, budget, planner): runs, median ratio with its
    bootstrap interval (``ratio_median, ratio_low, ratio_high``) and success with its
    Wilson interval (``successes, success_rate, success_low, success_high``)."""
    df = _prepare(frame, best)
    rows = []
    for (fam, kind, budget, planner), g in df.groupby(["family", "budget_kind", "budget", "planner"], sort=True):
        ratio = g["ratio"].to_numpy(dtype=float)
        med, lo, hi = median_ci(ratio, _stable_seed(seed, fam, kind, budget, planner), n_resamples=n_resamples)
        k, n = int(g["feasible"].sum()), len(g)
        slo, shi = wilson_ci(k, n)
        rows.append(dict(family=fam, budget_kind=kind, budget=float(budget), planner=planner, runs=n,
                         ratio_median=med, ratio_low=lo, ratio_high=hi, successes=k,
                         success_rate=k / n, success_low=slo, success_high=shi))
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class PairTest:
    """A Wilcoxon signed-rank test of two planners over common blocks."""

    a: str
    b: str
    blocks: int
    a_better: int
    b_better: int
    p: float
    p_holm: float
    note: str
    direction: int = 0  # -1: a has the smaller ratios (signed-rank sums), 1: b, 0: neither

    @property
    def better(self) -> str | None:
        """The planner with the smaller ratios if the difference is significant, else None."""
        if not self.significant or self.direction == 0:
            return None
        return self.a if self.direction < 0 else self.b

    @property
    def significant(self) -> bool:
        return bool(self.p_holm < ALPHA)


@dataclass(frozen=True)
class GroupTests:
    """Friedman and pairwise tests of one (family, budget).

    ``friedman_p`` is NaN when the test was not run; ``friedman_note`` says why.
    """

    planners: tuple[str, ...]
    blocks: int
    friedman_stat: float
    friedman_p: float
    friedman_note: str
    pairs: tuple[PairTest, ...]


def _blocks(g: pd.DataFrame, planners: Sequence[str]) -> pd.DataFrame:
    """Ratios as a (problem, repetition) x planner table, complete blocks only, inf kept."""
    wide = g.pivot_table(index=["problem", "repetition"], columns="planner", values="ratio", aggfunc="first")
    return wide.reindex(columns=list(planners)).dropna()


def _wilcoxon(x: np.ndarray, y: np.ndarray) -> tuple[float, int, str]:
    """Two-sided Wilcoxon p-value, the direction (-1: ``x`` smaller, 1: ``y`` smaller, 0) by
    the signed-rank sums, and a note on dropped ties."""
    d = x - y
    nz = d[d != 0]
    if nz.size == 0:
        return 1.0, 0, "identical in every block"
    ties = np.unique(np.abs(nz)).size < nz.size
    method = "exact" if nz.size <= 50 and not ties and nz.size == d.size else "approx"
    p = float(st.wilcoxon(x, y, zero_method="wilcox", method=method).pvalue)
    r = st.rankdata(np.abs(nz))
    direction = int(np.sign(r[nz > 0].sum() - r[nz < 0].sum()))
    dropped = d.size - nz.size
    notes = [f"{dropped} tied block{'s' if dropped != 1 else ''} dropped"] if dropped else []
    if nz.size < 6:  # two-sided exact p >= 2 / 2**n > 0.05
        notes.append(f"{nz.size} untied blocks are too few to reach {ALPHA}")
    return p, direction, "; ".join(notes)


def _friedman(m: np.ndarray) -> tuple[float, float, str]:
    k = m.shape[1]
    if k < 3:
        return math.nan, math.nan, "needs three or more planners (with two, the Wilcoxon test below is the test)"
    if m.shape[0] < 2:
        return math.nan, math.nan, f"needs two or more complete blocks, has {m.shape[0]}"
    if np.all(m == m[:, :1]):
        return math.nan, math.nan, "not run, every planner has the same result in every block"
    res = st.friedmanchisquare(*m.T)
    return float(res.statistic), float(res.pvalue), ""


def group_tests(g: pd.DataFrame, planners: Sequence[str]) -> GroupTests:
    """The tests of one (family, budget) group of a prepared frame (ratio column)."""
    wide = _blocks(g, planners)
    m = wide.to_numpy(dtype=float)
    finite = m[np.isfinite(m)]
    m = np.where(np.isinf(m), (finite.max() if finite.size else 0.0) + 1.0, m)
    stat, p, note = _friedman(m) if m.size else (math.nan, math.nan, "no block in which every planner has a run")
    raw = []
    for i, j in itertools.combinations(range(len(planners)), 2):
        if m.shape[0] == 0:
            continue
        pv, sign, pnote = _wilcoxon(m[:, i], m[:, j])
        wins = int((m[:, i] < m[:, j]).sum()), int((m[:, j] < m[:, i]).sum())
        raw.append((planners[i], planners[j], *wins, pv, pnote, sign))
    adj = holm([r[4] for r in raw]) if raw else []
    pairs = tuple(PairTest(a, b, m.shape[0], aw, bw, pv, float(h), n, sg)
                  for (a, b, aw, bw, pv, n, sg), h in zip(raw, adj))
    return GroupTests(tuple(planners), int(m.shape[0]), stat, p, note, pairs)


def _num(x: float, digits: int = 4) -> str:
    if math.isnan(x):
        return "n/a"
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


def _pval(p: float) -> str:
    return "n/a" if math.isnan(p) else ("< 0.0001" if p < 1e-4 else f"{p:.4f}")


def _p_is(p: float) -> str:
    return "p < 0.0001" if p < 1e-4 else f"p = {p:.4f}"


def _budget_label(kind: str, budget: float) -> str:
    return f"{budget:g} s" if kind == "seconds" else f"{int(budget)} evaluations"


def _group_markdown(summary: pd.DataFrame, tests: GroupTests) -> list[str]:
    lines = ["| planner | runs | median ratio [95 % CI] | success [95 % Wilson CI] |", "|---|---:|---|---|"]
    for r in summary.itertuples():
        lines.append(f"| {r.planner} | {r.runs} | {_num(r.ratio_median)} [{_num(r.ratio_low)}, {_num(r.ratio_high)}] | "
                     f"{r.successes}/{r.runs} = {r.success_rate:.0%} [{r.success_low:.0%}, {r.success_high:.0%}] |")
    lines.append("")
    if len(tests.planners) < 2:
        return lines + ["One planner: nothing to compare.", ""]
    if tests.friedman_note:
        lines.append(f"Friedman test: {tests.friedman_note}.")
    else:
        verdict = "the planners differ" if tests.friedman_p < ALPHA else "no significant difference between the planners"
        lines.append(f"Friedman test over {tests.blocks} blocks (problem x repetition): chi2 = {tests.friedman_stat:.2f}, "
                     f"{_p_is(tests.friedman_p)}: {verdict} at {ALPHA}.")
    if not tests.pairs:
        return lines + [""]
    lines += ["", "| pair | blocks | wins | p (Wilcoxon) | p (Holm) | significant at 0.05 |", "|---|---:|---|---:|---:|---|"]
    for t in tests.pairs:
        if t.better is not None:
            verdict = f"yes: {t.better} better"
        else:
            verdict = "no" + (f" ({t.note})" if t.note else "")
        lines.append(f"| {t.a} vs {t.b} | {t.blocks} | {t.a_better} : {t.b_better} | {_pval(t.p)} | {_pval(t.p_holm)} | {verdict} |")
    return lines + [""]


def stats_markdown(frame: pd.DataFrame, best: pd.Series | None = None, *, planners: Sequence[str] | None = None,
                   seed: int = 0, n_resamples: int = 2000) -> str:
    """The statistics section of the report, as Markdown (starting with ``## Statistics``).

    Parameters
    ----------
    frame : DataFrame
        Runs (the frame that writes ``runs.csv``).
    best : Series, optional
        Best known cost per problem (default: the best feasible cost in ``frame``).
    planners : sequence of str, optional
        Order of the planners (default: alphabetical).
    seed : int
        Root seed of the bootstrap generators.
    n_resamples : int
        Bootstrap resamples per interval.
    """
    head = ["## Statistics", "",
            "Median ratio of the cost to the best known cost with a 95 % percentile bootstrap interval, success with a "
            "95 % Wilson interval; Friedman test across planners and pairwise Wilcoxon signed-rank tests (Holm-corrected) "
            "over the (problem, repetition) blocks where every planner has a run. A run without a feasible path has "
            "ratio inf and ranks last. Families are problem ids without their -s/-u suffixes.", ""]
    if frame is None or not len(frame):
        return "\n".join(head + ["_No runs._", ""])
    df = _prepare(frame, best)
    order = list(dict.fromkeys(list(planners or []) + sorted(set(df["planner"]))))
    summary = summary_table(frame, best, seed=seed, n_resamples=n_resamples)
    out = head
    for (fam, kind, budget), g in _groups(df):
        present = [p for p in order if p in set(g["planner"])]
        s = summary[(summary["family"] == fam) & (summary["budget_kind"] == kind) & (summary["budget"] == float(budget))]
        s = s.set_index("planner").loc[present].reset_index()
        out += [f"### {fam}, {_budget_label(kind, float(budget))}", ""]
        out += _group_markdown(s, group_tests(g, present))
    return "\n".join(out).rstrip() + "\n"
