"""The planner interface: budgets, results, the anytime trace and the per-run tracker.

Every planner implements one method::

    solve(problem, budget, *, initial=None, callback=None, rng=None) -> PlanResult

and does its work through a :class:`Run`, which owns the clock, counts evaluations
(cutting the last batch short so an evaluation budget is never exceeded), keeps the
best feasible path found so far and records the anytime trace. PSO, DE, the NLP and
the hybrids therefore count and stop the same way.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, ClassVar, Mapping, Protocol, runtime_checkable

import numpy as np

from .problem import Problem

__all__ = [
    "Budget",
    "PlanStatus",
    "PlanResult",
    "Planner",
    "PlannerBase",
    "Run",
    "Callback",
    "TRACE_COLUMNS",
]

#: Column names of :attr:`PlanResult.trace`.
TRACE_COLUMNS = ("elapsed_s", "evaluations", "best_cost")


@dataclass(frozen=True, slots=True)
class Budget:
    """How much a planner may spend: whichever limit is reached first ends the run.

    Parameters
    ----------
    seconds : float, optional
        Wall-clock seconds (``time.perf_counter``).
    cpu_seconds : float, optional
        CPU seconds of the planner's process (``time.process_time``): a clock that does
        not run while the machine's other processes have the cores, so the same budget
        buys about the same work on a busy machine as on an idle one.
    evaluations : int, optional
        Path evaluations of the shared model (one path = one evaluation). Runs with
        only an evaluation budget are reproducible bit for bit.
    iterations : int, optional
        Planner iterations (a PSO generation, a DE generation, an IPOPT solve).

    Raises
    ------
    ValueError
        If a limit is negative, NaN, of the wrong type, or no limit is given.
    """

    seconds: float | None = None
    evaluations: int | None = None
    iterations: int | None = None
    cpu_seconds: float | None = None

    def __post_init__(self) -> None:
        for name in ("seconds", "cpu_seconds"):
            s = getattr(self, name)
            if s is None:
                continue
            if isinstance(s, bool) or not isinstance(s, (int, float, np.integer, np.floating)):
                raise ValueError(f"Budget.{name}: expected a number, got {s!r}")
            if not math.isfinite(float(s)) or s < 0:
                raise ValueError(f"Budget.{name}: must be a finite number >= 0, got {s!r}")
            object.__setattr__(self, name, float(s))
        for name in ("evaluations", "iterations"):
            v = getattr(self, name)
            if v is None:
                continue
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"Budget.{name}: expected an integer, got {v!r}")
            if v < 0:
                raise ValueError(f"Budget.{name}: must be >= 0, got {v}")
            object.__setattr__(self, name, int(v))
        if self.seconds is None and self.evaluations is None and self.iterations is None and self.cpu_seconds is None:
            raise ValueError("Budget: give seconds, cpu_seconds, evaluations or iterations (an unlimited run never ends)")

    def describe(self) -> str:
        """Short text such as ``'0.5 s'`` or ``'2000 evals'``."""
        parts = []
        if self.seconds is not None:
            parts.append(f"{self.seconds:g} s")
        if self.evaluations is not None:
            parts.append(f"{self.evaluations} evals")
        if self.iterations is not None:
            parts.append(f"{self.iterations} iters")
        if self.cpu_seconds is not None:
            parts.append(f"{self.cpu_seconds:g} cpu s")
        return " / ".join(parts)


class PlanStatus(str, enum.Enum):
    """Why a run ended. The string values are what tables and CSV files show."""

    #: The planner decided it was done (e.g. IPOPT converged) with a feasible path.
    CONVERGED = "converged"
    #: The budget ran out; the best feasible path found is returned.
    BUDGET_EXHAUSTED = "budget_exhausted"
    #: The callback asked to stop.
    STOPPED_BY_CALLBACK = "stopped_by_callback"
    #: No feasible path was found within the budget (the path returned is the least
    #: infeasible candidate, its cost is ``inf``).
    NO_FEASIBLE_FOUND = "no_feasible_found"
    #: The underlying solver failed; the path returned is the best feasible one known
    #: (e.g. the initial path) or the least infeasible.
    SOLVER_FAILED = "solver_failed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What a planner returns (and what a callback receives after each iteration).

    Attributes
    ----------
    path : ndarray, shape (K, 3), metres
        From start to goal. ``K = n_waypoints + 2`` for waypoint planners.
    cost : float
        Eq. 1 cost of ``path``; ``inf`` when infeasible.
    feasible : bool
        Whether ``path`` passes the exact shared check.
    trace : ndarray, shape (T, 3)
        The anytime trace, one row per improvement of the best feasible cost plus a
        final row: elapsed seconds, evaluations so far, best cost so far (``inf``
        before the first feasible path). Columns: :data:`TRACE_COLUMNS`.
    evaluations : int
        Path evaluations spent.
    wall_s : float
        Wall-clock seconds spent.
    status : PlanStatus
    message : str
    iterations : int
    violation : float
        Constraint violation of ``path`` (0 when feasible).
    planner : str
        Name of the planner that produced it.
    extras : Mapping
        Planner-specific data (read-only).
    """

    path: np.ndarray
    cost: float
    feasible: bool
    trace: np.ndarray
    evaluations: int
    wall_s: float
    status: PlanStatus
    message: str = ""
    iterations: int = 0
    violation: float = 0.0
    planner: str = ""
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        path = np.array(self.path, dtype=float)
        path.setflags(write=False)
        trace = np.array(self.trace, dtype=float).reshape(-1, 3)
        trace.setflags(write=False)
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "trace", trace)
        object.__setattr__(self, "extras", MappingProxyType(dict(self.extras)))

    @property
    def time_to_first_feasible(self) -> float:
        """Elapsed seconds at the first feasible path (``inf`` if none)."""
        finite = np.isfinite(self.trace[:, 2])
        return float(self.trace[finite, 0][0]) if finite.any() else math.inf

    @property
    def evaluations_to_first_feasible(self) -> float:
        """Evaluations at the first feasible path (``inf`` if none)."""
        finite = np.isfinite(self.trace[:, 2])
        return float(self.trace[finite, 1][0]) if finite.any() else math.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary (trace as a list of rows)."""
        def clean(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        extras = {}
        for k, v in self.extras.items():
            if isinstance(v, (str, int, float, bool)) or v is None:
                extras[k] = clean(v) if isinstance(v, float) else v
            elif isinstance(v, np.ndarray):
                extras[k] = v.tolist()
            else:
                extras[k] = str(v)
        return {
            "planner": self.planner,
            "status": self.status.value,
            "message": self.message,
            "feasible": self.feasible,
            "cost": clean(self.cost),
            "violation": self.violation,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "wall_s": self.wall_s,
            "time_to_first_feasible_s": clean(self.time_to_first_feasible),
            "path": self.path.tolist(),
            "trace": {"columns": list(TRACE_COLUMNS), "rows": [[clean(c) for c in r] for r in self.trace.tolist()]},
            "extras": extras,
        }


#: ``callback(partial: PlanResult) -> bool | None``; returning True stops the run.
Callback = Callable[[PlanResult], "bool | None"]


@runtime_checkable
class Planner(Protocol):
    """What every planner provides.

    Attributes
    ----------
    name : str
        Registry name.
    anytime : bool
        More budget never gives a worse result for the same seed (evaluation budgets).
    stochastic : bool
        The result depends on the seed.
    accepts_initial : bool
        ``initial=`` is used (warm start), not ignored.
    counts_evaluations_exactly : bool
        An evaluation budget is spent exactly (not merely never exceeded).
    reproducible : bool
        Same seed and evaluation budget give the same result.
    """

    name: str
    anytime: bool
    stochastic: bool
    accepts_initial: bool
    counts_evaluations_exactly: bool
    reproducible: bool

    def solve(
        self,
        problem: Problem,
        budget: Budget,
        *,
        initial: np.ndarray | None = None,
        callback: Callback | None = None,
        rng: np.random.Generator | None = None,
    ) -> PlanResult:
        """Plan a path for ``problem`` within ``budget``.

        Parameters
        ----------
        problem : Problem
        budget : Budget
        initial : ndarray, shape (K, 3), optional
            A path to warm-start from (e.g. the current plan when replanning).
        callback : callable, optional
            ``callback(partial: PlanResult) -> bool | None`` after each iteration;
            returning True stops the run with ``STOPPED_BY_CALLBACK``.
        rng : numpy.random.Generator, optional
            Random stream; by default one is made from the planner's seed, so repeated
            calls on one planner object give the same result.
        """
        ...


class PlannerBase:
    """Convenience base class: holds the seed and the capability flags.

    Subclasses implement :meth:`solve`, usually by creating a :class:`Run`.
    """

    name: ClassVar[str] = "planner"
    anytime: ClassVar[bool] = True
    stochastic: ClassVar[bool] = True
    accepts_initial: ClassVar[bool] = True
    counts_evaluations_exactly: ClassVar[bool] = True
    reproducible: ClassVar[bool] = True

    def __init__(self, seed: int | np.random.SeedSequence | None = None) -> None:
        if seed is not None and not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
            raise ValueError(f"seed: expected an integer or SeedSequence, got {seed!r}")
        if isinstance(seed, (int, np.integer)) and seed < 0:
            raise ValueError(f"seed: must be >= 0, got {seed}")
        self.seed = seed

    @staticmethod
    def configure(prefix: str, base: Any, overrides: Mapping[str, Any]) -> Any:
        """``dataclasses.replace(base, **overrides)`` with a clear error for unknown names.

        Parameters
        ----------
        prefix : str
            Planner name used in the error message.
        base : dataclass instance
            The default configuration (a frozen dataclass validating itself).
        overrides : Mapping
            Field values given to the planner's constructor.

        Raises
        ------
        ValueError
            On a parameter that is not a field of the configuration, or an invalid value.
        """
        import dataclasses

        known = {f.name for f in dataclasses.fields(base)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"{prefix}: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return dataclasses.replace(base, **overrides)

    def make_rng(self, rng: np.random.Generator | None = None) -> np.random.Generator:
        """The generator to use for one solve: ``rng`` if given, else a fresh one from the seed."""
        if rng is not None:
            if not isinstance(rng, np.random.Generator):
                raise ValueError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
            return rng
        return np.random.default_rng(self.seed)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, seed={self.seed!r})"


def evaluate_within(
    paths: np.ndarray,
    allowed: int | float,
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Evaluate only the first ``allowed`` paths of a batch (scipy's ``maxfun`` cut).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3)
    allowed : int or float
        Evaluations left (``inf`` for no limit).
    evaluate : callable
        ``evaluate(paths) -> (costs, violations, raw_costs)`` for the evaluated part.

    Returns
    -------
    costs, violations, raw_costs : ndarray, shape (N,)
        ``inf`` for the paths that were cut.
    m : int
        Number of paths evaluated.
    """
    n = paths.shape[0]
    m = n if allowed >= n else int(allowed)
    costs = np.full(n, math.inf)
    viol = np.full(n, math.inf)
    raw = np.full(n, math.inf)
    if m > 0:
        costs[:m], viol[:m], raw[:m] = evaluate(paths[:m])
    return costs, viol, raw, m


class Run:
    """Book-keeping of one solve: clock, evaluation count, incumbent, trace, stop rule.

    Parameters
    ----------
    problem : Problem
    budget : Budget
    planner : str
        Name recorded in the result.
    callback : callable, optional
        Called by :meth:`iteration_done`.
    clock : callable, optional
        Returns seconds; default ``time.perf_counter``. Tests pass a fake clock.

    Notes
    -----
    Planners call :meth:`evaluate` (counts, truncates, updates the incumbent),
    :meth:`iteration_done` once per iteration (calls the callback) and
    :meth:`should_stop` to poll the budget, then :meth:`result`.
    """

    def __init__(
        self,
        problem: Problem,
        budget: Budget,
        *,
        planner: str = "",
        callback: Callback | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not isinstance(problem, Problem):
            raise ValueError(f"problem: expected a Problem, got {type(problem).__name__}")
        if not isinstance(budget, Budget):
            raise ValueError(f"budget: expected a Budget, got {type(budget).__name__}")
        self.problem = problem
        self.budget = budget
        self.planner = planner
        self.callback = callback
        self.clock = clock
        # load the compiled kernel before the clock starts (not counted as an evaluation)
        problem.evaluate(problem.straight_line()[None])
        self.t_start = clock()
        self.cpu_start = time.process_time()
        self.evaluations = 0
        self.iterations = 0
        self.best_path: np.ndarray | None = None
        self.best_cost = math.inf
        self.best_violation = math.inf
        self._least_bad_path: np.ndarray | None = None
        self._least_bad_violation = math.inf
        self._least_bad_raw = math.inf
        self.trace: list[tuple[float, int, float]] = []
        self.stopped_by_callback = False
        self.extras: dict[str, Any] = {}

    # -- budget ------------------------------------------------------------------------
    def elapsed(self) -> float:
        """Seconds since the run started."""
        return self.clock() - self.t_start

    def remaining_evaluations(self) -> int | float:
        """Evaluations left (``inf`` without an evaluation budget)."""
        if self.budget.evaluations is None:
            return math.inf
        return max(0, self.budget.evaluations - self.evaluations)

    def cpu_elapsed(self) -> float:
        """CPU seconds of this process since the run started (``time.process_time``)."""
        return time.process_time() - self.cpu_start

    def remaining_seconds(self) -> float:
        """Seconds left (``inf`` without a time budget): of the wall clock, or of the CPU
        budget (as the wall-clock time a solver step may take), whichever is less."""
        left = math.inf
        if self.budget.seconds is not None:
            left = max(0.0, self.budget.seconds - self.elapsed())
        if self.budget.cpu_seconds is not None:
            left = min(left, max(0.0, self.budget.cpu_seconds - self.cpu_elapsed()))
        return left

    def should_stop(self) -> bool:
        """Whether the budget is spent or the callback asked to stop."""
        b = self.budget
        if self.stopped_by_callback:
            return True
        if b.evaluations is not None and self.evaluations >= b.evaluations:
            return True
        if b.iterations is not None and self.iterations >= b.iterations:
            return True
        if b.seconds is not None and self.elapsed() >= b.seconds:
            return True
        if b.cpu_seconds is not None and self.cpu_elapsed() >= b.cpu_seconds:
            return True
        return False

    # -- evaluation ----------------------------------------------------------------------
    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate full paths through the shared model, counting them.

        Only the first ``remaining_evaluations()`` paths are evaluated; the others get
        ``cost = raw = inf`` and ``violation = inf`` (like scipy's ``maxfun`` cut).

        Parameters
        ----------
        paths : ndarray, shape (N, K, 3)

        Returns
        -------
        costs, violations, raw_costs : ndarray, shape (N,)
        """
        paths = np.asarray(paths, dtype=float)
        costs, viol, raw, m = evaluate_within(paths, self.remaining_evaluations(), self.problem.evaluate_full)
        if m > 0:
            self.evaluations += m
            self._offer(paths[:m], costs[:m], viol[:m], raw[:m])
        return costs, viol, raw

    def offer(self, path: np.ndarray, cost: float, violation: float, raw: float = math.inf) -> None:
        """Tell the run about an already-evaluated path (no evaluation is counted)."""
        self._offer(np.asarray(path, float)[None], np.array([cost]), np.array([violation]), np.array([raw]))

    def _offer(self, paths: np.ndarray, c: np.ndarray, v: np.ndarray, r: np.ndarray) -> None:
        i = int(np.argmin(c))
        if c[i] < self.best_cost:
            self.best_cost = float(c[i])
            self.best_violation = 0.0
            self.best_path = np.array(paths[i], dtype=float)
            self.trace.append((self.elapsed(), self.evaluations, self.best_cost))
        if self.best_path is None:
            j = int(np.lexsort((r, v))[0])
            if (v[j], r[j]) < (self._least_bad_violation, self._least_bad_raw):
                self._least_bad_violation = float(v[j])
                self._least_bad_raw = float(r[j])
                self._least_bad_path = np.array(paths[j], dtype=float)

    # -- iterations and results -----------------------------------------------------------
    def iteration_done(self) -> bool:
        """Count an iteration and call the callback; returns :meth:`should_stop`."""
        self.iterations += 1
        if self.callback is not None:
            partial = self.result(PlanStatus.BUDGET_EXHAUSTED, "intermediate", final=False)
            if self.callback(partial) is True:
                self.stopped_by_callback = True
        return self.should_stop()

    def result(self, status: PlanStatus | None = None, message: str = "", *, final: bool = True) -> PlanResult:
        """The result so far.

        Parameters
        ----------
        status : PlanStatus, optional
            Defaults to ``STOPPED_BY_CALLBACK``, ``BUDGET_EXHAUSTED`` or
            ``NO_FEASIBLE_FOUND`` as appropriate.
        message : str
        final : bool
            Append the final trace row.
        """
        elapsed = self.elapsed()
        feasible = self.best_path is not None
        if feasible:
            path = self.best_path
            cost, viol = self.best_cost, 0.0
        elif self._least_bad_path is not None:
            path = self._least_bad_path
            cost, viol = math.inf, self._least_bad_violation
        else:
            path = self.problem.straight_line()
            cost, viol = math.inf, math.inf
        if status is None:
            if self.stopped_by_callback:
                status = PlanStatus.STOPPED_BY_CALLBACK
            elif not feasible:
                status = PlanStatus.NO_FEASIBLE_FOUND
            else:
                status = PlanStatus.BUDGET_EXHAUSTED
        elif not feasible and status in (PlanStatus.CONVERGED, PlanStatus.BUDGET_EXHAUSTED):
            status = PlanStatus.NO_FEASIBLE_FOUND
        trace = list(self.trace)
        if final:
            trace.append((elapsed, self.evaluations, self.best_cost))
        if not trace:
            trace = [(elapsed, self.evaluations, self.best_cost)]
        return PlanResult(
            path=path,
            cost=cost,
            feasible=feasible,
            trace=np.array(trace, dtype=float),
            evaluations=self.evaluations,
            wall_s=elapsed,
            status=status,
            message=message or status.value.replace("_", " "),
            iterations=self.iterations,
            violation=viol,
            planner=self.planner,
            extras=dict(self.extras),
        )
