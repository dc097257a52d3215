"""Guidance: the paper's 5-state UAV model, the pursuit + LOS law, path following and its analysis.

Public names
------------
- :class:`UAVParams` (speed and limits), :mod:`guidance.model` (``dynamics``, ``rk4_step``),
- :class:`Gains`, :class:`PursuitLOS` and the law's functions in :mod:`guidance.law`,
- :class:`PathFollower` (one UAV, step by step, ``set_path`` mid-flight), :func:`follow`
  (-> :class:`Trajectory`), :func:`simulate_batch`, :func:`path_deviation`,
- :func:`deviation_margin` (worst deviation over the standard corner set, the
  clearance to give :class:`planners.Problem`), :mod:`guidance.tuning`,
- the python-control linearization in :mod:`guidance.linearize`,
- comparison laws in :mod:`guidance.laws`.
"""

from .follow import PathFollower, Trajectory, follow, path_deviation, polyline_distance, simulate_batch
from .law import Gains, PursuitLOS, to_controls, wrap_angle
from .model import UAVParams, dynamics, rk4_step
from .tuning import corner_set, deviation_margin, path_margin

__all__ = [
    "UAVParams",
    "dynamics",
    "rk4_step",
    "Gains",
    "PursuitLOS",
    "to_controls",
    "wrap_angle",
    "PathFollower",
    "Trajectory",
    "follow",
    "simulate_batch",
    "path_deviation",
    "polyline_distance",
    "deviation_margin",
    "path_margin",
    "corner_set",
]
