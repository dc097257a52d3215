"""uavplan planners: the shared world/cost/collision model, the planner interface and registry.

>>> from planners import World, Box, Problem, CostModel, Budget, make
>>> world = World(bounds=((0, 1000), (0, 1000), (0, 600)), obstacles=[Box.from_footprint(500, 500, 100, 100, 300)])
>>> problem = Problem(world, start=(50, 500, 50), goal=(950, 500, 50))
>>> result = make("pso", seed=0).solve(problem, Budget(evaluations=5000))
>>> result.feasible
True
"""

from .base import (
    TRACE_COLUMNS,
    Budget,
    Callback,
    Planner,
    PlannerBase,
    PlanResult,
    PlanStatus,
    Run,
    register_warm_up,
    warm_up,
)
from .cost import CostModel, breakdown, path_cost, path_costs
from .problem import MAX_WAYPOINTS, Box, MovingBox, Problem, World
from .registry import PlannerSpec, available, make, register, spec
from .room import LoiterRoom

__all__ = [
    "World",
    "Box",
    "MovingBox",
    "Problem",
    "MAX_WAYPOINTS",
    "CostModel",
    "LoiterRoom",
    "Budget",
    "PlanResult",
    "PlanStatus",
    "Planner",
    "PlannerBase",
    "Run",
    "Callback",
    "TRACE_COLUMNS",
    "warm_up",
    "register_warm_up",
    "make",
    "available",
    "register",
    "spec",
    "PlannerSpec",
    "path_cost",
    "path_costs",
    "breakdown",
]

__version__ = "0.1.0"
