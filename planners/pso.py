"""Anytime particle swarm optimisation over the waypoints (paper Section III).

Two variants share one loop (the paper's Algorithm 1: evaluate the swarm, keep the
best-ever particle, update with Eqs. 2-3, stop at the budget, return the best):

``variant="paper"`` (registered also as ``pso-paper``)
    The paper exactly: 20 particles, c1 = c2 = 0.5, lambda = 0.5, omega = 0.95,
    infinite cost for infeasible particles (Algorithm 2), initial swarm uniform in
    the bounds, no velocity clamp, no boundary handling, no restarts.

``variant="paper-params"`` (registered as ``pso-paper-params``)
    The paper's swarm parameters (Omega = 20, c1 = c2 = 0.5, lambda = 0.5,
    omega = 0.95) on the default's machinery below, with Deb's feasibility rules
    and a restart after 10 stalled iterations (:meth:`PSOConfig.paper_params`): the
    mission's default planner.

``variant="default"``
    Engineered for anytime quality; every choice is a field of :class:`PSOConfig`
    and its measured effect is in the README ("The default PSO"):

    * structured initial swarm: the straight line with noise, detours to either side
      and over the top of the obstacles the straight line crosses, and a few uniform
      particles for diversity;
    * constraint handling by the violation measure: the swarm minimises
      ``cost + w * violation`` (length inside obstacles, ``w = 0.6`` at first), so it
      is pulled toward feasibility instead of wandering among infinite costs, and may
      cut through a corner on its way to a better route; ``w`` doubles at each restart
      of a swarm that settled on an infeasible best (thick walls); the path returned
      is always the best *feasible* one evaluated (Deb's rules,
      ``constraint="violation"``, measured worse);
    * inertia decreasing linearly with the *iteration count* (never with the budget,
      so a larger budget replays the same prefix: more budget is never worse);
    * velocity clamping and position clipping to the bounds;
    * restarts on stagnation, alternating between a tight cloud around the best
      path (intensify) and a fresh, independent structured swarm that follows its
      own best (diversify: it can settle in another route around the obstacles).

Randomness comes only from the ``numpy.random.Generator`` of each solve, drawn in a
fixed order, so the same seed and evaluation budget give the same path bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .base import PlannerBase, PlanResult, Run, resample_path
from .problem import Problem

__all__ = ["PSOConfig", "PSOPlanner", "SwarmState", "structured_swarm", "resample_path"]


@dataclass(frozen=True)
class PSOConfig:
    """Hyper-parameters of the anytime PSO.

    Parameters
    ----------
    n_particles : int
        Swarm size (the paper's Omega).
    c_cognitive, c_social : float
        c1 and c2 of Eq. 2.
    constriction : float
        lambda of Eq. 2.
    inertia_start, inertia_end : float
        omega at iteration 0 and from iteration ``inertia_iters`` on (linear between).
    inertia_iters : int
        Length of the inertia schedule in iterations (since the last restart).
    init : {"structured", "uniform"}
        Initial swarm: see the module notes; ``"uniform"`` is the paper's.
    constraint : {"violation", "penalty", "infinite"}
        ``"violation"``: Deb's feasibility rules on the graded violation;
        ``"penalty"``: fitness ``cost + penalty_weight * violation`` (the incumbent
        returned is still the best *feasible* path);
        ``"infinite"``: the paper's infinite cost for infeasible particles.
    velocity_clamp : float or None
        Maximum speed per coordinate as a fraction of the bounds' extent.
    clip_to_bounds : bool
        Clip positions into the bounds (and stop the velocity component).
    restart_after : int or None
        Restart after this many iterations without improvement of the best.
    init_noise : float
        Standard deviation of the noise around structured seeds, as a fraction of
        the start-goal distance.
    uniform_fraction : float
        Fraction of uniform particles in a structured swarm.
    independent_restarts : bool
        Diversifying restarts forget the global best (the new swarm follows its own
        best, so it can settle in another route around the obstacles); the best-ever
        path is kept aside and intensifying restarts start from it. With ``False``
        every restarted swarm is pulled back to the best-ever path.
    penalty_weight : float
        Weight ``w`` of the violation in the fitness ``cost + w * violation`` when
        ``constraint="penalty"``.
    penalty_growth : float
        Factor by which the penalty weight grows at a restart (see ``penalty_adapt``):
        a thick wall is otherwise cheaper to cut through than to go around. Keyed to
        restarts, never to the budget.
    penalty_adapt : {"infeasible-epoch", "no-feasible"}
        Grow the weight when the swarm that is being restarted had settled on an
        infeasible best (costs one evaluation per restart), or only while no feasible
        path is known at all.
    stall_tol : float
        An iteration counts as stalled unless it lowers the swarm's best by more than
        this fraction (or lowers its violation).
    """

    n_particles: int = 60
    c_cognitive: float = 1.49618
    c_social: float = 1.49618
    constriction: float = 1.0
    inertia_start: float = 0.7298
    inertia_end: float = 0.7298
    inertia_iters: int = 60
    init: str = "structured"
    constraint: str = "penalty"
    velocity_clamp: float | None = 0.2
    clip_to_bounds: bool = True
    restart_after: int | None = 25
    init_noise: float = 0.03
    uniform_fraction: float = 0.1
    independent_restarts: bool = True
    penalty_weight: float = 0.6
    penalty_growth: float = 2.0
    stall_tol: float = 1e-4
    penalty_adapt: str = "infeasible-epoch"

    def __post_init__(self) -> None:
        if not isinstance(self.n_particles, int) or isinstance(self.n_particles, bool) or self.n_particles < 2:
            raise ValueError(f"PSOConfig.n_particles: must be an integer >= 2, got {self.n_particles!r}")
        for name in ("c_cognitive", "c_social", "constriction", "inertia_start", "inertia_end", "init_noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"PSOConfig.{name}: must be a finite number >= 0, got {v!r}")
        if not isinstance(self.inertia_iters, int) or self.inertia_iters < 1:
            raise ValueError(f"PSOConfig.inertia_iters: must be an integer >= 1, got {self.inertia_iters!r}")
        if self.init not in ("structured", "uniform"):
            raise ValueError(f"PSOConfig.init: must be 'structured' or 'uniform', got {self.init!r}")
        if self.constraint not in ("violation", "infinite", "penalty"):
            raise ValueError(f"PSOConfig.constraint: must be 'violation', 'penalty' or 'infinite', got {self.constraint!r}")
        if isinstance(self.penalty_weight, bool) or not isinstance(self.penalty_weight, (int, float)) or not self.penalty_weight > 0:
            raise ValueError(f"PSOConfig.penalty_weight: must be > 0, got {self.penalty_weight!r}")
        if self.penalty_adapt not in ("infeasible-epoch", "no-feasible"):
            raise ValueError(f"PSOConfig.penalty_adapt: must be 'infeasible-epoch' or 'no-feasible', got {self.penalty_adapt!r}")
        if isinstance(self.penalty_growth, bool) or not isinstance(self.penalty_growth, (int, float)) or not self.penalty_growth >= 1:
            raise ValueError(f"PSOConfig.penalty_growth: must be >= 1, got {self.penalty_growth!r}")
        if self.velocity_clamp is not None and not (0 < self.velocity_clamp <= 10):
            raise ValueError(f"PSOConfig.velocity_clamp: must be in (0, 10] or None, got {self.velocity_clamp!r}")
        if self.restart_after is not None and (not isinstance(self.restart_after, int) or self.restart_after < 1):
            raise ValueError(f"PSOConfig.restart_after: must be an integer >= 1 or None, got {self.restart_after!r}")
        if not 0.0 <= self.uniform_fraction <= 1.0:
            raise ValueError(f"PSOConfig.uniform_fraction: must be in [0, 1], got {self.uniform_fraction!r}")

    @classmethod
    def paper(cls) -> "PSOConfig":
        """The paper's settings (Section V)."""
        return cls(
            n_particles=20,
            c_cognitive=0.5,
            c_social=0.5,
            constriction=0.5,
            inertia_start=0.95,
            inertia_end=0.95,
            inertia_iters=1,
            init="uniform",
            constraint="infinite",
            velocity_clamp=None,
            clip_to_bounds=False,
            restart_after=None,
        )

    @classmethod
    def paper_params(cls) -> "PSOConfig":
        """The paper's swarm parameters on the default's machinery (``pso-paper-params``).

        The paper's Omega = 20, c1 = c2 = 0.5, lambda = 0.5 and omega = 0.95, with the
        default's structured initial swarm, velocity clamp, bounds handling and
        restarts, Deb's feasibility rules instead of the penalty, and a restart after
        10 stalled iterations: with lambda = 0.5 the paper's swarm contracts within a
        few iterations, so it restarts sooner. The mission's default planner
        (measured in the README, "The mission")."""
        return cls(
            n_particles=20,
            c_cognitive=0.5,
            c_social=0.5,
            constriction=0.5,
            inertia_start=0.95,
            inertia_end=0.95,
            constraint="violation",
            restart_after=10,
        )

    def inertia(self, iteration: int) -> float:
        """omega at ``iteration`` (counted since the last restart)."""
        f = min(1.0, iteration / self.inertia_iters)
        return self.inertia_start + (self.inertia_end - self.inertia_start) * f


@dataclass(frozen=True, eq=False)
class SwarmState:
    """The swarm at one iteration. Arrays have shape (n_particles, 3 * n_waypoints)
    except the per-particle scores (n_particles,) and the global best (D,)."""

    x: np.ndarray
    v: np.ndarray
    pbest_x: np.ndarray
    pbest_cost: np.ndarray
    pbest_viol: np.ndarray
    gbest_x: np.ndarray
    gbest_cost: float
    gbest_viol: float


def _crossed_height(problem: Problem) -> float:
    """Top of the tallest inflated obstacle the straight line's ground track crosses."""
    boxes = problem.inflated_boxes
    if boxes.shape[0] == 0:
        return -math.inf
    p, q = problem.start, problem.goal
    top = -math.inf
    # 2D slab test of the ground track against each footprint
    for b in boxes:
        t0, t1 = 0.0, 1.0
        ok = True
        for a in range(2):
            d = q[a] - p[a]
            if d == 0:
                if not b[a] <= p[a] <= b[a + 3]:
                    ok = False
                    break
                continue
            ta, tb = sorted(((b[a] - p[a]) / d, (b[a + 3] - p[a]) / d))
            t0, t1 = max(t0, ta), min(t1, tb)
        if ok and t0 <= t1:
            top = max(top, b[5])
    return top


def structured_swarm(problem: Problem, n: int, rng: np.random.Generator, config: PSOConfig) -> np.ndarray:
    """Initial positions around the straight line, detours to the sides and over the top.

    Returns
    -------
    ndarray, shape (n, 3 * n_waypoints)
    """
    q = problem.n_waypoints
    lo, hi = problem.world.lower, problem.world.upper
    start, goal = problem.start, problem.goal
    line = problem.straight_line()[1:-1]  # (q, 3)
    dist = float(np.linalg.norm(goal - start)) or 1.0
    horiz = goal[:2] - start[:2]
    hn = float(np.linalg.norm(horiz))
    lateral = np.array([-horiz[1], horiz[0], 0.0]) / hn if hn > 0 else np.array([1.0, 0.0, 0.0])
    s = np.linspace(0.0, 1.0, q + 2)[1:-1]
    bump = np.sin(np.pi * s)  # (q,), 0 at the ends
    top = _crossed_height(problem)
    n_uniform = int(round(config.uniform_fraction * n))
    n_struct = n - n_uniform
    kind = rng.integers(0, 4, size=n_struct)  # 0 line, 1 left/right detour, 2 over the top, 3 mixed
    amp_lat = rng.uniform(0.0, 1.0, size=n_struct) ** 1.5 * dist * rng.choice([-1.0, 1.0], size=n_struct)
    over = (top - line[:, 2].max() + 5.0) if math.isfinite(top) else 0.2 * dist
    amp_up = np.maximum(over, 0.0) * rng.uniform(0.9, 1.3, size=n_struct)
    noise = rng.normal(0.0, config.init_noise * dist, size=(n_struct, q, 3))
    # plateau profile for climbing over: reach the height early and keep it
    plateau = np.minimum(1.0, 3.0 * np.minimum(s, 1.0 - s) + 0.25)
    pos = np.repeat(line[None], n_struct, axis=0) + noise
    lat_mask = (kind == 1) | (kind == 3)
    up_mask = kind == 2
    # half of the detours are bumps (sin), half plateaus (reach the offset early, keep it)
    shape = np.where(rng.random(n_struct)[:, None] < 0.5, bump[None, :], plateau[None, :])
    pos[lat_mask] += (amp_lat[lat_mask, None] * shape[lat_mask])[..., None] * lateral[None, None, :]
    pos[up_mask, :, 2] += amp_up[up_mask, None] * plateau[None, :]
    mixed = kind == 3
    pos[mixed, :, 2] += (0.5 * amp_up[mixed, None] * rng.uniform(0, 1, size=(int(mixed.sum()), 1))) * bump[None, :]
    uni = rng.uniform(lo, hi, size=(n_uniform, q, 3))
    out = np.concatenate([pos, uni], axis=0)
    out = np.clip(out, lo, hi)
    return out.reshape(n, 3 * q)


class PSOPlanner(PlannerBase):
    """Anytime PSO path planner (``make("pso")``, ``make("pso-paper")``).

    Parameters
    ----------
    seed : int, optional
        Seed of the random stream; each :meth:`solve` starts from it.
    variant : {"default", "paper", "paper-params"}
        Base settings; see the module notes.
    **overrides
        Any :class:`PSOConfig` field, e.g. ``n_particles=60``.

    Raises
    ------
    ValueError
        On an unknown variant or parameter, or an invalid value.
    """

    name = "pso"
    anytime = True
    stochastic = True
    accepts_initial = True

    def __init__(self, seed: int | None = None, *, variant: str = "default", **overrides: Any) -> None:
        super().__init__(seed)
        bases = {"default": PSOConfig, "paper": PSOConfig.paper, "paper-params": PSOConfig.paper_params}
        if variant not in bases:
            raise ValueError(f"pso: unknown variant {variant!r} (expected 'default', 'paper' or 'paper-params')")
        base = bases[variant]()
        self.variant = variant
        self.config = self.configure("pso", base, overrides)

    # -- operators (pure functions of state, rng, config) ---------------------------------
    def _better(self, c_new, v_new, c_old, v_old):
        if self.config.constraint == "infinite":
            return c_new <= c_old  # Algorithm 1 keeps the later of equal values
        return (v_new < v_old) | ((v_new == 0.0) & (v_old == 0.0) & (c_new < c_old))

    def _initial_positions(self, problem: Problem, n: int, rng: np.random.Generator) -> np.ndarray:
        if self.config.init == "uniform":
            lo, hi = problem.world.lower, problem.world.upper
            return rng.uniform(lo, hi, size=(n, problem.n_waypoints, 3)).reshape(n, problem.dim)
        return structured_swarm(problem, n, rng, self.config)

    def _velocity_limit(self, problem: Problem) -> np.ndarray | None:
        if self.config.velocity_clamp is None:
            return None
        ext = problem.world.upper - problem.world.lower
        return np.tile(ext * self.config.velocity_clamp, problem.n_waypoints)

    def _step(self, st: SwarmState, rng: np.random.Generator, omega: float, vmax, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        r1 = rng.random(st.x.shape)
        r2 = rng.random(st.x.shape)
        v = cfg.constriction * (
            omega * st.v + cfg.c_cognitive * r1 * (st.pbest_x - st.x) + cfg.c_social * r2 * (st.gbest_x[None] - st.x)
        )
        if vmax is not None:
            v = np.clip(v, -vmax, vmax)
        x = st.x + v
        if cfg.clip_to_bounds:
            xc = np.clip(x, lo, hi)
            v = np.where(xc != x, 0.0, v)
            x = xc
        return x, v

    def _score(self, run: Run, problem: Problem, x: np.ndarray, w: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        costs, viol, raw = run.evaluate(problem.to_path(x))
        if self.config.constraint == "infinite":
            viol = np.where(np.isfinite(costs), 0.0, np.inf)
        elif self.config.constraint == "penalty":
            fit = raw + (self.config.penalty_weight if w is None else w) * viol
            fit = np.where(np.isfinite(fit), fit, np.inf)
            # compared as a feasible cost; cut (unevaluated) particles stay infinitely bad
            return fit, np.where(np.isfinite(fit), 0.0, np.inf)
        return costs, viol

    def _update_bests(self, st: SwarmState, x, v, costs, viol) -> SwarmState:
        imp = self._better(costs, viol, st.pbest_cost, st.pbest_viol)
        pbx = np.where(imp[:, None], x, st.pbest_x)
        pbc = np.where(imp, costs, st.pbest_cost)
        pbv = np.where(imp, viol, st.pbest_viol)
        if self.config.constraint == "infinite":
            i = int(np.argmin(costs))
            take = costs[i] <= st.gbest_cost
            gx, gc, gv = (x[i].copy(), float(costs[i]), float(viol[i])) if take else (st.gbest_x, st.gbest_cost, st.gbest_viol)
        else:
            order = np.lexsort((pbc, pbv))
            i = int(order[0])
            if self._better(pbc[i], pbv[i], st.gbest_cost, st.gbest_viol):
                gx, gc, gv = pbx[i].copy(), float(pbc[i]), float(pbv[i])
            else:
                gx, gc, gv = st.gbest_x, st.gbest_cost, st.gbest_viol
        return SwarmState(x, v, pbx, pbc, pbv, gx, gc, gv)

    def _fresh_swarm(self, problem: Problem, rng: np.random.Generator, center: np.ndarray | None, tight: bool) -> np.ndarray:
        n = self.config.n_particles
        if center is None:
            return self._initial_positions(problem, n, rng)
        if tight:
            dist = float(np.linalg.norm(problem.goal - problem.start)) or 1.0
            scale = rng.uniform(0.002, 0.05, size=(n, 1)) * dist
            x = center[None] + rng.normal(size=(n, center.size)) * scale
            x[0] = center
            return np.clip(x, np.tile(problem.world.lower, problem.n_waypoints), np.tile(problem.world.upper, problem.n_waypoints))
        x = self._initial_positions(problem, n, rng)
        x[0] = center
        return x

    # -- the anytime loop (Algorithm 1) ---------------------------------------------------------
    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Run the anytime PSO until ``run`` stops; the best path is ``run``'s incumbent.

        See :meth:`planners.base.PlannerBase.search`. ``initial`` puts half the swarm
        around it (its first particle on it).
        """
        problem = run.problem
        cfg = self.config
        n, d = cfg.n_particles, problem.dim
        lo = np.tile(problem.world.lower, problem.n_waypoints)
        hi = np.tile(problem.world.upper, problem.n_waypoints)
        vmax = self._velocity_limit(problem)
        x = self._initial_positions(problem, n, rng)
        if initial is not None:
            seed_x = initial[1:-1].reshape(-1)
            k = max(1, n // 2)
            dist = float(np.linalg.norm(problem.goal - problem.start)) or 1.0
            x[:k] = seed_x[None] + rng.normal(size=(k, d)) * (cfg.init_noise * dist * 0.3)
            x[0] = seed_x
            if cfg.clip_to_bounds:
                x = np.clip(x, lo, hi)
        if vmax is not None:
            v = rng.uniform(-1.0, 1.0, size=(n, d)) * vmax * 0.1
        else:
            v = np.zeros((n, d))
        if run.should_stop():
            return None
        costs, viol = self._score(run, problem, x)
        empty = SwarmState(
            x, v, x.copy(), np.full(n, np.inf), np.full(n, np.inf), x[0].copy(), math.inf, math.inf
        )
        st = self._update_bests(empty, x, v, costs, viol)
        if cfg.constraint == "infinite":
            # the paper's pbest starts at the initial positions with their cost
            st = SwarmState(st.x, st.v, x.copy(), costs.copy(), viol.copy(), st.gbest_x, st.gbest_cost, st.gbest_viol)
        since_restart = 0
        stall = 0
        restarts = 0
        best = (st.gbest_x, st.gbest_cost, st.gbest_viol)  # best-ever, kept across restarts
        w = cfg.penalty_weight
        epoch_best = (st.gbest_viol, st.gbest_cost)
        if not run.iteration_done():
            while True:
                omega = cfg.inertia(since_restart)
                x, v = self._step(st, rng, omega, vmax, lo, hi)
                costs, viol = self._score(run, problem, x, w)
                st = self._update_bests(st, x, v, costs, viol)
                since_restart += 1
                if self._better(st.gbest_cost, st.gbest_viol, best[1], best[2]):
                    best = (st.gbest_x, st.gbest_cost, st.gbest_viol)
                if st.gbest_viol < epoch_best[0] or st.gbest_cost < epoch_best[1] * (1.0 - cfg.stall_tol):
                    epoch_best = (st.gbest_viol, st.gbest_cost)
                    stall = 0
                else:
                    stall += 1
                if cfg.restart_after is not None and stall >= cfg.restart_after:
                    restarts += 1
                    tight = restarts % 2 == 1
                    if cfg.constraint == "penalty":
                        if cfg.penalty_adapt == "infeasible-epoch":
                            # the swarm settled on an infeasible path: the penalty is too weak here
                            _, gv, _ = run.evaluate(problem.to_path(st.gbest_x[None]))
                            if gv[0] > 0:
                                w *= cfg.penalty_growth
                        elif run.best_path is None:
                            w *= cfg.penalty_growth
                    if run.best_path is not None:
                        center = np.asarray(run.best_path)[1:-1].reshape(-1).copy()  # the feasible incumbent
                    else:
                        center = best[0] if math.isfinite(best[2]) else None
                    x = self._fresh_swarm(problem, rng, center if (tight or not cfg.independent_restarts) else None, tight)
                    v = rng.uniform(-1.0, 1.0, size=(n, d)) * vmax * 0.1 if vmax is not None else np.zeros((n, d))
                    if tight or not cfg.independent_restarts:
                        g = best  # follow the best-ever path
                    else:
                        g = (x[0].copy(), math.inf, math.inf)  # an independent swarm
                    fresh = SwarmState(x, v, x.copy(), np.full(n, np.inf), np.full(n, np.inf), g[0], g[1], g[2])
                    costs, viol = self._score(run, problem, x, w)
                    st = self._update_bests(fresh, x, v, costs, viol)
                    if self._better(st.gbest_cost, st.gbest_viol, best[1], best[2]):
                        best = (st.gbest_x, st.gbest_cost, st.gbest_viol)
                    epoch_best = (st.gbest_viol, st.gbest_cost)
                    since_restart = 0
                    stall = 0
                if run.iteration_done():
                    break
        run.extras.update({"variant": self.variant, "restarts": restarts, "n_particles": n})
        return None
