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
- comparison laws in :mod:`guidance.laws`,
- the tracker of the rounded geometry of ``planners.Problem(turn_radius=R)``:
  ``PathFollower(..., turn_radius=R)``, ``follow(..., turn_radius=R)``, :mod:`guidance.tracking`
  (within 2 m of the geometry on :func:`guidance.tuning.flyable_corner_set`, for this
  kinematic model: no wind, no roll lag), ``deviation_margin(..., turn_radius=R)``,
- the arithmetic of the model, the law, the conversion and RK4, written once for one
  UAV and for a batch, in :mod:`guidance.kernel`; ``python -m guidance.bench`` times a step.

Examples
--------
Fly a path in one call, or step a UAV and replan mid-flight (the mission's loop):

>>> import numpy as np
>>> from guidance import Gains, PathFollower, UAVParams, follow
>>> traj = follow([[0, 0, 0], [200, 200, 200]], speed=12.0, gains=Gains(K1=10.0, K2=10.0))
>>> traj.reached, round(float(traj.to_frame()["eta"].iloc[-1]), 3)
(True, 1.0)
>>> f = PathFollower([[0, 0, 100], [500, 0, 100]], Gains(), UAVParams())
>>> for _ in range(100):
...     state, u = f.step(0.05)
>>> f.set_path([f.state[:3], f.state[:3] + [100.0, 100.0, 0.0], [600.0, 300.0, 100.0]])
>>> f.index, f.done
(1, False)

With a turn radius the UAV flies the rounded corners, starting with a turn from its heading:

>>> f = PathFollower([[0, 0, 100], [300, 0, 100], [300, 300, 100]], turn_radius=17.6)
>>> while not f.done:
...     state, u = f.step(0.1)
>>> round(float(f.state[3]), 3)  # on the last leg's course, pi / 2
1.571
"""

from .following import PathFollower, Trajectory, follow, path_deviation, polyline_distance, simulate_batch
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
