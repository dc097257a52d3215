"""Harness problems planned as flown: :class:`FlownSpec`, a :class:`~experiments.harness.ProblemSpec`
with a turn radius (the flyable model, ``Problem(turn_radius=R, start_heading=...)``) and,
optionally, another clearance.

The scenario TOML has no turn-radius key (a turn radius belongs to the UAV and the
study, not to the world), so the model travels in the problem spec: its
:meth:`~FlownSpec.build` passes it to :meth:`experiments.scenarios.Scenario.problem`,
and its problem id carries it (``walls-i0-u0-R17.6``; ``-poly`` for the polyline
problem of a study that changes the clearance), so the task keys of the two models
differ. Used by ``uavplan compare --turn-radius`` and :mod:`experiments.curvature_study`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields

import numpy as np

from .harness import ProblemSpec

__all__ = ["FlownSpec", "AUTO_HEADROOM", "auto_turn_radius"]

#: ``--turn-radius auto``: this many times the minimum turn radius at the scenario's speed
#: (headroom for the tracker's feedback on top of the arc's feed-forward bank angle).
AUTO_HEADROOM = 1.2


def auto_turn_radius(speed: float) -> float:
    """:data:`AUTO_HEADROOM` times the UAV's minimum turn radius at ``speed`` (m/s)."""
    from planners.flyable import min_turn_radius

    return AUTO_HEADROOM * min_turn_radius(speed)


def _scenario(spec: ProblemSpec):
    from .scenarios import from_dict

    return from_dict(tomllib.loads(spec.scenario_toml), source=spec.scenario)


@dataclass(frozen=True)
class FlownSpec(ProblemSpec):
    """A harness problem with a turn radius and, when given, another clearance.

    Parameters
    ----------
    clearance : float or None, metres
        Replaces the scenario's clearance (None: the scenario's).
    turn_radius : float or None, metres
        With a radius: ``Problem(turn_radius=R, start_heading=<heading from start to goal>)``;
        None: the polyline problem.
    """

    clearance: float | None = None
    turn_radius: float | None = None

    def build(self, **overrides):
        """The :class:`planners.Problem` of this UAV with this spec's clearance and turn radius
        (``overrides`` as for :meth:`ProblemSpec.build`, applied last)."""
        sc = _scenario(self)
        kw: dict = {} if self.clearance is None else {"clearance": self.clearance}
        if self.turn_radius is not None:
            u = sc.uavs[self.uav]
            d = np.asarray(u.goal, dtype=float) - np.asarray(u.start, dtype=float)
            kw.update(turn_radius=self.turn_radius, start_heading=math.atan2(d[1], d[0]))
        return sc.problem(self.uav, **{**kw, **overrides})

    @classmethod
    def of(cls, spec: ProblemSpec, *, clearance: float | None = None, turn_radius: float | str | None) -> "FlownSpec":
        """``spec`` with ``clearance`` and ``turn_radius`` (metres, or ``"auto"``: :func:`auto_turn_radius`
        at the scenario's speed), the model in its id."""
        if turn_radius == "auto":
            turn_radius = auto_turn_radius(_scenario(spec).speed)
        base = {f.name: getattr(spec, f.name) for f in fields(ProblemSpec)}
        tag = "poly" if turn_radius is None else f"R{turn_radius:g}"
        base["problem_id"] = f"{spec.problem_id}-{tag}"
        return cls(**base, clearance=clearance, turn_radius=turn_radius)
