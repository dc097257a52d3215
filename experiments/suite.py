"""The benchmark suite as harness problems: family names to :class:`~experiments.harness.ProblemSpec`.

``--scenarios walls`` is the family's default instances, ``walls-i2`` one instance,
``suite`` every family (:data:`experiments.scenarios.families.FAMILIES`). Problem ids
are ``{family}-i{index}-u{uav}``; each problem carries its instance's TOML text.
"""

from __future__ import annotations

from .harness import ProblemSpec
from .scenarios import Scenario, to_toml
from .scenarios.families import FAMILIES, SUITE, instance, instances, parse_instance_name

__all__ = ["family_problems", "scenario_problems"]


def scenario_problems(sc: Scenario) -> list[ProblemSpec]:
    """One problem per UAV of family instance ``sc`` (ids ``{sc.name}-u{uav}``)."""
    text = to_toml(sc)
    return [ProblemSpec(f"{sc.name}-u{u}", sc.name, sc.seed, u, text) for u in range(len(sc.uavs))]


def family_problems(name: str) -> list[ProblemSpec] | None:
    """The problems of ``name``: ``suite``, a family (its default instances) or an
    instance (``walls-i2``); None if ``name`` is none of these.

    Raises
    ------
    experiments.scenarios.ScenarioError
        If an instance cannot be generated.
    """
    if name == SUITE:
        scs = [sc for fam in FAMILIES for sc in instances(fam)]
    elif name in FAMILIES:
        scs = instances(name)
    elif (inst := parse_instance_name(name)) is not None:
        scs = [instance(*inst)]
    else:
        return None
    return [p for sc in scs for p in scenario_problems(sc)]
