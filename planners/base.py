"""The planner interface: budgets, results, the anytime trace, the per-run tracker, the template.

A planner is any object with the capability flags and a method::

    solve(problem, budget, *, initial=None, callback=None, rng=None) -> PlanResult

:class:`PlannerBase` implements ``solve`` once, as a template (as OMPL's planners
implement only ``solve(ptc)``): it makes the generator, checks ``initial``, opens a
:class:`Run`, answers the degenerate problem without free waypoints with the
straight line, and calls the one method a planner implements::

    search(self, run: Run, rng: numpy.random.Generator, initial: ndarray | None) -> PlanResult | None

The :class:`Run` owns the clock, counts evaluations (cutting the last batch short so
an evaluation budget is never exceeded), keeps the best feasible path found so far
and records the anytime trace, so PSO, DE, the NLP and the hybrids count and stop the
same way. A composite planner gives each phase its share through the run itself:
:meth:`Run.phase` returns a :class:`Run` limited to some evaluations and seconds that
counts into its parent. A planner may still override ``solve`` (and build its own
:class:`Run`): both kinds keep the same contract.

Compiled code is loaded before any clock starts: :func:`warm_up` runs, once per
process, every callable given to :func:`register_warm_up` (the numba kernels of the
shared model register theirs); :class:`PlannerBase` calls it when a planner is
constructed and :class:`Run` before its clock starts, so the first ``solve`` of a
process stays within its budget and the caller waits for the compilation in the
planner's constructor (or in an explicit ``planners.warm_up()``) instead.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping, Protocol, runtime_checkable

import numpy as np

from .problem import Problem

if TYPE_CHECKING:
    from .waypoints import WaypointChoice

__all__ = [
    "Budget",
    "PlanStatus",
    "PlanResult",
    "Planner",
    "PlannerBase",
    "Run",
    "Callback",
    "TRACE_COLUMNS",
    "warm_up",
    "register_warm_up",
    "resample_path",
]

#: Column names of :attr:`PlanResult.trace`.
TRACE_COLUMNS = ("elapsed_s", "evaluations", "best_cost")


# ----------------------------------------------------------------------------------------------
# warm-up: compiled code is loaded once per process, before any clock starts

_WARM_UPS: dict[str, Callable[[], object]] = {}
_WARMED: set[str] = set()
_WARM_LOCK = threading.RLock()


def register_warm_up(name: str, fn: Callable[[], object]) -> None:
    """Add a callable that :func:`warm_up` runs once per process.

    A module with compiled kernels (numba) registers one that calls them on tiny
    inputs of the argument types its real calls use, so that compiling them (or
    loading them from numba's on-disk cache) happens before a planner's clock starts.

    Parameters
    ----------
    name : str
        Unique key, e.g. ``"model"``; registering a name again replaces its callable
        (and runs it again at the next :func:`warm_up`).
    fn : callable
        ``fn()``; its return value is ignored.

    Raises
    ------
    ValueError
        If ``name`` is not a non-empty string or ``fn`` is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"register_warm_up: name must be a non-empty string, got {name!r}")
    if not callable(fn):
        raise ValueError(f"register_warm_up: {name!r}: expected a callable, got {type(fn).__name__}")
    with _WARM_LOCK:
        _WARM_UPS[name] = fn
        _WARMED.discard(name)


def warm_up() -> float:
    """Run every registered warm-up callable that has not run yet in this process.

    Called by :class:`PlannerBase` when a planner is constructed and by :class:`Run`
    before its clock starts; call it yourself to pay the compilation at a moment of
    your choice (e.g. at start-up). Without numba's on-disk cache (a fresh install)
    it compiles the kernels (several seconds: 3-10 s on 2 shared cores), with it
    it loads them (a fraction of a second).

    Returns
    -------
    float
        Seconds spent (0 when everything was already warm).
    """
    if _WARMED.issuperset(_WARM_UPS):
        return 0.0
    t0 = time.perf_counter()
    with _WARM_LOCK:
        for name, fn in list(_WARM_UPS.items()):
            if name not in _WARMED:
                fn()
                _WARMED.add(name)
    return time.perf_counter() - t0


def _warm_up_model() -> None:
    """The shared model's kernels, for every argument type a planner's search passes them.

    numba compiles one specialisation per argument type, and read-only arrays are a
    type of their own: the kernel receives the (read-only) sorted boxes of a problem
    as a view when there are 0 or 1 boxes and as a copy from 2 on, so both are warmed
    up, on a static problem and on one with moving boxes and flight limits, each also
    with the flyable model (``turn_radius``, ``start_heading``).
    """
    from .problem import Box, MovingBox, World

    boxes = [Box(40.0, 40.0, 0.0, 60.0, 60.0, 50.0), Box(70.0, 10.0, 0.0, 80.0, 20.0, 50.0)]
    moving = (MovingBox(Box(10.0, 70.0, 0.0, 20.0, 80.0, 30.0), (1.0, 0.0, 0.0)),)
    bounds = ((0.0, 100.0), (0.0, 100.0), (0.0, 100.0))
    ends = ((5.0, 50.0, 10.0), (95.0, 50.0, 10.0))
    for k in (1, 2):
        world = World(bounds, boxes[:k])
        for problem in (
            Problem(world, *ends, n_waypoints=2),
            Problem(world, *ends, n_waypoints=2, moving=moving, speed=10.0, max_turn=1.0, max_slope=1.0),
            Problem(world, *ends, n_waypoints=2, turn_radius=20.0),
            Problem(world, *ends, n_waypoints=2, turn_radius=20.0, start_heading=1.0, moving=moving, speed=10.0),
        ):
            paths = np.stack([problem.straight_line(), problem.straight_line()])
            paths[1, 1:-1, 2] += 60.0
            problem.evaluate(paths)
            problem.evaluate_full(paths)


register_warm_up("model", _warm_up_model)


def resample_path(path: np.ndarray, n_waypoints: int) -> np.ndarray:
    """Resample a polyline (K, 3) to ``n_waypoints + 2`` points evenly spaced by arc length.

    Keeps the end points; used to warm-start from a path with another number of points.
    A path that already has ``n_waypoints + 2`` points is returned as a copy.
    """
    p = np.asarray(path, dtype=float)
    if p.shape[0] == n_waypoints + 2:
        return p.copy()
    seg = np.sqrt((np.diff(p, axis=0) ** 2).sum(axis=1))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return np.repeat(p[:1], n_waypoints + 2, axis=0)
    target = np.linspace(0.0, s[-1], n_waypoints + 2)
    return np.stack([np.interp(target, s, p[:, a]) for a in range(3)], axis=1)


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
        From start to goal. ``K = n_waypoints + 2`` for waypoint planners (with
        ``n_waypoints=None``, the count they chose: ``extras["n_waypoints"]``).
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

    def __repr__(self) -> str:
        """One line: planner, status, cost, feasibility, evaluations, path points, trace rows
        (the arrays themselves are :attr:`path` and :attr:`trace`)."""
        return (
            f"PlanResult(planner={self.planner!r}, status={self.status.value}, cost={self.cost:.6g}, "
            f"feasible={self.feasible}, evaluations={self.evaluations}, iterations={self.iterations}, "
            f"path={self.path.shape[0]} points, trace={self.trace.shape[0]} rows, wall_s={self.wall_s:.3g})"
        )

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
            A path from the problem's start to its goal to warm-start from (e.g. the
            rest of the current plan when replanning); any ``K >= 2``.
        callback : callable, optional
            ``callback(partial: PlanResult) -> bool | None`` after each iteration;
            returning True stops the run with ``STOPPED_BY_CALLBACK``.
        rng : numpy.random.Generator, optional
            Random stream; by default one is made from the planner's seed, so repeated
            calls on one planner object give the same result.
        """
        ...


class PlannerBase:
    """Base class of the planners: the seed, the capability flags and the :meth:`solve` template.

    A planner derived from it implements :meth:`search` (the template does the rest)
    or, for full control, overrides :meth:`solve` itself.

    Attributes
    ----------
    waypoint_planner : bool
        The planner returns paths of ``n_waypoints + 2`` points: the template
        resamples ``initial`` to that count and answers a problem without free
        waypoints with the straight line, without calling :meth:`search`. False for
        adapters that return any number of points (OMPL).
    seeds_from_route : bool
        With ``n_waypoints=None`` and no ``initial``, :meth:`search` receives the
        planar route of :meth:`choose_waypoints` as ``initial``. False for a planner
        that starts from that route itself (the NLP, among its default starts).
    """

    name: ClassVar[str] = "planner"
    anytime: ClassVar[bool] = True
    stochastic: ClassVar[bool] = True
    accepts_initial: ClassVar[bool] = True
    counts_evaluations_exactly: ClassVar[bool] = True
    reproducible: ClassVar[bool] = True
    waypoint_planner: ClassVar[bool] = True
    seeds_from_route: ClassVar[bool] = True

    def __init__(self, seed: int | np.random.SeedSequence | None = None) -> None:
        if seed is not None and not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
            raise ValueError(f"seed: expected an integer or SeedSequence, got {seed!r}")
        if isinstance(seed, (int, np.integer)) and seed < 0:
            raise ValueError(f"seed: must be >= 0, got {seed}")
        self.seed = seed
        warm_up()  # compiled kernels: loaded here, so that no solve waits for them

    # -- the template ------------------------------------------------------------------------
    def solve(
        self,
        problem: Problem,
        budget: Budget,
        *,
        initial: np.ndarray | None = None,
        callback: Callback | None = None,
        rng: np.random.Generator | None = None,
    ) -> PlanResult:
        """Plan a path for ``problem`` within ``budget`` (see :meth:`Planner.solve`).

        The common part of every planner, in this order: the generator
        (:meth:`make_rng`), for ``n_waypoints=None`` the count
        (:meth:`choose_waypoints`: the search then runs on the problem with that
        count, a :attr:`waypoint_planner` seeded with its route (one counted
        evaluation; only a feasible route seeds) unless ``initial`` is given or
        :attr:`seeds_from_route` is False; for the others the count is the
        unit of their evaluation count; ``extras`` records ``n_waypoints`` and
        ``route_corners``; its time counts in the run's), the check of ``initial`` (:meth:`initial_path`), the
        :class:`Run` (whose clock starts here), the straight line when there are no
        free waypoints (for a :attr:`waypoint_planner`: one evaluation, one
        iteration, ``CONVERGED`` if it is feasible); then :meth:`search`, and
        ``run.result()`` unless the search returned a result itself.

        Raises
        ------
        ValueError
            On a bad ``rng``, ``initial``, problem or budget.
        """
        from .waypoints import route_deadline

        rng = self.make_rng(rng)
        limits = [s for s in (getattr(budget, "seconds", None), getattr(budget, "cpu_seconds", None)) if s is not None]
        with route_deadline(min(limits, default=math.inf)):  # a route through many boxes may not overrun
            return self._solve(problem, budget, rng, initial, callback)

    def _solve(self, problem, budget, rng, initial, callback) -> PlanResult:
        """:meth:`solve` after the generator, inside the route deadline."""
        choice, t_choose = None, time.perf_counter()
        if isinstance(problem, Problem) and problem.n_waypoints is None:
            choice = self.choose_waypoints(problem)
            problem = choice.problem(problem)
        t_choose = time.perf_counter() - t_choose
        start = self.initial_path(problem, initial)
        run = Run(problem, budget, planner=self.name, callback=callback)
        if choice is not None:
            run.t_start -= t_choose  # the choice is part of the solve's time
            run.extras["n_waypoints"] = choice.n_waypoints
            run.extras["route_corners"] = choice.corners
            if start is None and choice.route is not None and self.waypoint_planner and self.seeds_from_route:
                # one counted evaluation: an infeasible route (a large world's route ignores far
                # boxes) would pull the swarm onto it, a feasible one is the first incumbent
                _, viol, _ = run.evaluate(choice.route[None])
                start = choice.route.copy() if viol[0] == 0.0 else None
                run.extras["route_feasible"] = bool(viol[0] == 0.0)
        if self.waypoint_planner and problem.n_waypoints == 0:
            run.evaluate(problem.straight_line()[None])
            run.iterations = 1
            return run.result(PlanStatus.CONVERGED, "no free waypoints: the straight line")
        result = self.search(run, rng, start)
        return run.result() if result is None else result

    def choose_waypoints(self, problem: Problem) -> "WaypointChoice":
        """The free-waypoint count for a problem with ``n_waypoints=None`` (its time counts in the solve's).

        :func:`planners.waypoints.choose_waypoints` (one waypoint per corner of the
        planar route around the obstacles, merged for the turn radius, bounded);
        override to choose otherwise. Deterministic, no evaluations.
        """
        from .waypoints import choose_waypoints

        return choose_waypoints(problem)

    def search(self, run: "Run", rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """The planner's own work, inside ``run`` (the one method a planner implements).

        Parameters
        ----------
        run : Run
            Evaluate paths with ``run.evaluate`` (counted, incumbent, trace), end each
            iteration with ``run.iteration_done()`` (the callback; True when the run
            must end) and poll ``run.should_stop()``. ``run.problem`` is the problem,
            ``run.budget`` the budget; ``run.extras`` is copied into the result.
        rng : numpy.random.Generator
            The solve's only source of randomness.
        initial : ndarray or None
            The warm start checked by :meth:`initial_path`: from the problem's start
            to its goal, with ``n_waypoints + 2`` points for a :attr:`waypoint_planner`.

        Returns
        -------
        PlanResult or None
            None lets :meth:`solve` return ``run.result()``; return
            ``run.result(status, message)`` to set the status or message.
        """
        raise NotImplementedError(f"{type(self).__name__}: implement search(run, rng, initial) or override solve")

    def initial_path(self, problem: Problem, initial: np.ndarray | None) -> np.ndarray | None:
        """Check a warm-start path and bring it to the problem's form.

        Parameters
        ----------
        problem : Problem
        initial : array_like, shape (K, 3), or None
            Finite, ``K >= 2``, from ``problem.start`` to ``problem.goal`` (within
            1e-6 m; the end points are then set exactly).

        Returns
        -------
        ndarray or None
            A new array; resampled to ``n_waypoints + 2`` points evenly spaced by arc
            length (:func:`resample_path`) for a :attr:`waypoint_planner`.

        Raises
        ------
        ValueError
            If ``initial`` is not such a path.
        """
        if initial is None:
            return None
        try:
            path = np.array(initial, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{self.name}: initial must be a path of shape (K, 3): {exc}") from exc
        if path.ndim != 2 or path.shape[1] != 3 or path.shape[0] < 2 or not np.all(np.isfinite(path)):
            raise ValueError(f"{self.name}: initial must be a finite path of shape (K, 3) with K >= 2, got shape {path.shape}")
        for end, point, what in ((path[0], problem.start, "start"), (path[-1], problem.goal, "goal")):
            if not np.allclose(end, point, rtol=0.0, atol=1e-6):
                raise ValueError(f"{self.name}: initial must run from the problem's start to its goal: its {what} is "
                                 f"{end.tolist()}, the problem's {point.tolist()}")
        if self.waypoint_planner:
            path = resample_path(path, problem.n_waypoints)
        path[0], path[-1] = problem.start, problem.goal
        return path

    # -- helpers ----------------------------------------------------------------------------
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
    :meth:`should_stop` to poll the budget, then :meth:`result`. A composite planner
    runs each of its parts in a :meth:`phase` of the run.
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
        warm_up()  # compiled kernels before the clock starts (a no-op once the process is warm)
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

    # -- phases ------------------------------------------------------------------------------
    def phase(
        self,
        *,
        evaluations: int | None = None,
        seconds: float | None = None,
        observe: Callable[[np.ndarray, np.ndarray], object] | None = None,
    ) -> "Run":
        """A part of this run with limits of its own, e.g. one phase of a hybrid planner.

        The phase is a :class:`Run` that counts into this one: its evaluations,
        iterations, incumbent, trace and callback are this run's (a search run in the
        phase is one part of this run's anytime trace). It stops when this run stops,
        after ``evaluations`` more evaluations, or ``seconds`` after it was opened,
        whichever comes first; ``None`` adds no limit of its own. Its ``extras`` are its
        own (the search's book-keeping does not leak into the composite's result), and
        its :meth:`result` is this run's result so far (without a final trace row).

        Parameters
        ----------
        evaluations : int, optional
            Evaluations the phase may spend (>= 0).
        seconds : float, optional
            Seconds the phase may last (>= 0; ``math.inf`` is no limit).
        observe : callable, optional
            ``observe(paths, costs)`` after every batch evaluated in the phase, with the
            evaluated part of the batch (N, K, 3) and its costs (N,) (``inf`` =
            infeasible), e.g. to archive the distinct routes a search visits.

        Returns
        -------
        Run

        Raises
        ------
        ValueError
            On a negative, NaN or non-numeric limit.
        """
        return _PhaseRun(self, evaluations=evaluations, seconds=seconds, observe=observe)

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


class _PhaseRun(Run):
    """A :class:`Run` limited to a part of its parent's budget (made by :meth:`Run.phase`).

    The counts, the incumbent, the trace and the callback are the parent's: the
    attributes below read and write the parent's, and evaluations and offers go
    through the parent (which cuts at its own limit); the phase cuts batches at its
    own limit first.
    """

    def __init__(
        self,
        parent: Run,
        *,
        evaluations: int | None,
        seconds: float | None,
        observe: Callable[[np.ndarray, np.ndarray], object] | None,
    ) -> None:
        # no Run.__init__: the state is the parent's (the clock, the problem, the budget
        # and the callback are shared, the counts are read through the properties)
        if evaluations is not None:
            if isinstance(evaluations, bool) or not isinstance(evaluations, (int, np.integer)) or evaluations < 0:
                raise ValueError(f"Run.phase: evaluations must be an integer >= 0, got {evaluations!r}")
        if seconds is not None:
            if isinstance(seconds, bool) or not isinstance(seconds, (int, float, np.integer, np.floating)) or not seconds >= 0:
                raise ValueError(f"Run.phase: seconds must be a number >= 0, got {seconds!r}")
        self.parent = parent
        self.problem = parent.problem
        self.budget = parent.budget
        self.planner = parent.planner
        self.callback = parent.callback
        self.clock = parent.clock
        self.t_start = parent.t_start
        self.extras = {}
        self._observe = observe
        self._eval_stop = math.inf if evaluations is None else parent.evaluations + int(evaluations)
        self._until = math.inf if seconds is None else parent.elapsed() + float(seconds)

    # the parent's state
    evaluations = property(lambda self: self.parent.evaluations)
    best_path = property(lambda self: self.parent.best_path)
    best_cost = property(lambda self: self.parent.best_cost)
    best_violation = property(lambda self: self.parent.best_violation)
    trace = property(lambda self: self.parent.trace)

    @property
    def iterations(self) -> int:  # type: ignore[override]
        return self.parent.iterations

    @iterations.setter
    def iterations(self, value: int) -> None:
        self.parent.iterations = value

    @property
    def stopped_by_callback(self) -> bool:  # type: ignore[override]
        return self.parent.stopped_by_callback

    @stopped_by_callback.setter
    def stopped_by_callback(self, value: bool) -> None:
        self.parent.stopped_by_callback = value

    # the limits: the parent's and the phase's own
    def remaining_evaluations(self) -> int | float:
        return min(self.parent.remaining_evaluations(), max(0, self._eval_stop - self.parent.evaluations))

    def remaining_seconds(self) -> float:
        return min(self.parent.remaining_seconds(), max(0.0, self._until - self.elapsed()))

    def should_stop(self) -> bool:
        return self.parent.should_stop() or self.parent.evaluations >= self._eval_stop or self.elapsed() >= self._until

    # evaluations, offers, iterations and results go to the parent
    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        paths = np.asarray(paths, dtype=float)
        costs, viol, raw, m = evaluate_within(paths, self.remaining_evaluations(), self.parent.evaluate)
        if m > 0 and self._observe is not None:
            self._observe(paths[:m], costs[:m])
        return costs, viol, raw

    def offer(self, path: np.ndarray, cost: float, violation: float, raw: float = math.inf) -> None:
        self.parent.offer(path, cost, violation, raw)

    def iteration_done(self) -> bool:
        self.parent.iteration_done()
        return self.should_stop()

    def result(self, status: PlanStatus | None = None, message: str = "", *, final: bool = False) -> PlanResult:
        """The parent's result so far (no final trace row unless asked)."""
        return self.parent.result(status, message, final=final)
