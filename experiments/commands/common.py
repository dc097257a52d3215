"""Argument types and output helpers shared by the sub-commands.

The budget, evaluation and waypoint types are the one validation of those inputs for
every command: a wall-clock budget is a finite number of seconds > 0, an evaluation
budget an integer >= 1, a waypoint count an integer in ``[0, planners.MAX_WAYPOINTS]``
(0 is the straight line). The Python API is wider on purpose (``Budget(seconds=0)``
stays valid); these types are what a user can type.
"""

from __future__ import annotations

import argparse
import math
from typing import Callable, Iterable, TypeVar

__all__ = [
    "nonneg_float",
    "pos_float",
    "nonneg_int",
    "pos_int",
    "budget_seconds",
    "evaluation_count",
    "waypoint_count",
    "waypoint_count_or_auto",
    "AUTO_WAYPOINTS",
    "seconds_list",
    "evaluations_list",
    "name_list",
    "fmt_point",
]

T = TypeVar("T")


def nonneg_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def pos_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = nonneg_float(text)
    if v == 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def nonneg_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def pos_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    v = nonneg_int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


def budget_seconds(text: str) -> float:
    """argparse type: a wall-clock budget, a finite number of seconds > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    return v


def evaluation_count(text: str) -> int:
    """argparse type: an evaluation budget, an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer number of evaluations, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer number of evaluations >= 1, got {text!r}")
    return v


def waypoint_count(text: str) -> int:
    """argparse type: free waypoints, an integer from 0 (the straight line) to ``planners.MAX_WAYPOINTS``."""
    from planners import MAX_WAYPOINTS

    v = nonneg_int(text)
    if v > MAX_WAYPOINTS:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_WAYPOINTS} (planners.MAX_WAYPOINTS), got {text!r}")
    return v


#: The ``--n-waypoints`` value that lets the planner choose the count (``Problem(n_waypoints=None)``).
AUTO_WAYPOINTS = "auto"


def waypoint_count_or_auto(text: str) -> int | None:
    """argparse type: :func:`waypoint_count` or ``auto`` (None: the planner chooses the count)."""
    if text.strip().lower() == AUTO_WAYPOINTS:
        return None
    try:
        return waypoint_count(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (or {AUTO_WAYPOINTS!r}: the planner chooses)") from None


def _list_of(item: Callable[[str], T], text: str, example: str) -> list[T]:
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, e.g. {example}")
    return [item(p) for p in parts]


def seconds_list(text: str) -> list[float]:
    """argparse type: comma-separated wall-clock budgets, each as :func:`budget_seconds`."""
    return _list_of(budget_seconds, text, "0.1,0.5,2")


def evaluations_list(text: str) -> list[int]:
    """argparse type: comma-separated evaluation budgets, each as :func:`evaluation_count`."""
    return _list_of(evaluation_count, text, "2000,8000")


def name_list(text: str) -> list[str]:
    """argparse type: comma-separated names."""
    return _list_of(str, text, "pso,de")


def fmt_point(p: Iterable[float], digits: int = 1) -> str:
    """A point for the console, ``(50.0, 100.0, 60.0)``: ``digits`` decimals (metres: 1 is 0.1 m)."""
    return "(" + ", ".join(f"{float(v):.{digits}f}" for v in p) + ")"


def scenario_help() -> str:
    """Help text of ``--scenario``: the generated world, the shipped names, or a file."""
    from ..scenarios import packaged_names

    return (f"'paper' (generated from the seed), a shipped scenario ({', '.join(packaged_names())}; "
            "experiments/scenarios/README.md) or a scenario TOML file (default: paper)")


def finite_float(text: str) -> float:
    """argparse type: any finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def turn_radius_arg(text: str) -> float | str:
    """argparse type: ``auto`` or a turn radius in metres > 0 (the minimum is checked by the problem)."""
    return "auto" if text.strip().lower() == "auto" else pos_float(text)
