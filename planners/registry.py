"""The planner registry: ``make``, ``available``, ``register`` and entry-point plugins.

Built-in planners are listed in :data:`BUILTIN` as ``"module:attribute"`` strings so
that importing :mod:`planners` does not import CasADi or OMPL. Outside packages add
planners through the entry-point group ``uavplan.planners``::

    [project.entry-points."uavplan.planners"]
    my-planner = "my_package.module:MyPlanner"

The entry point names a factory: any callable ``factory(seed=None, **params) -> Planner``
(a planner class is one). Entry points are read once, the first time the registry
is consulted; :func:`register` adds planners at run time (the registry is the one
piece of process-wide state in :mod:`planners`, and only ``register`` changes it).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import re
import threading
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

from .base import warm_up

__all__ = ["PlannerSpec", "make", "available", "register", "spec", "ENTRY_POINT_GROUP", "BUILTIN"]

ENTRY_POINT_GROUP = "uavplan.planners"

#: name -> (factory reference, default parameters)
BUILTIN: Mapping[str, tuple[str, Mapping[str, Any]]] = MappingProxyType(
    {
        "pso": ("planners.pso:PSOPlanner", {}),
        "pso-paper": ("planners.pso:PSOPlanner", {"variant": "paper"}),
        "pso-paper-params": ("planners.pso:PSOPlanner", {"variant": "paper-params"}),
        "nlp": ("planners.nlp:NLPPlanner", {}),
        "pso+nlp": ("planners.hybrid:HybridPlanner", {}),
        "de": ("planners.de:DEPlanner", {}),
        # OMPL adapters, listed only where the optional extra is installed (uavplan[ompl])
        **(
            {
                f"ompl:{algorithm}": (
                    "planners.ompl_adapter:OMPLPlanner",
                    {"algorithm": algorithm, **({"simplify_each": True} if algorithm == "BITstar" else {})},
                )
                for algorithm in ("RRTstar", "InformedRRTstar", "BITstar", "PRMstar")
            }
            if importlib.util.find_spec("ompl") is not None
            else {}
        ),
        # curvature-constrained OMPL adapters (problems with a turn radius): Vana-Owen state space
        **(
            {
                f"ompl-vo:{algorithm}": ("planners.ompl_adapter:VanaOwenPlanner", {"algorithm": algorithm})
                for algorithm in ("RRTstar", "BITstar")
            }
            if importlib.util.find_spec("ompl") is not None
            else {}
        ),
    }
)

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.:+\-]*$")


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner.

    Attributes
    ----------
    name : str
    factory : callable or str
        ``factory(seed=None, **params) -> Planner``, or a ``"module:attribute"`` string.
    defaults : Mapping
        Parameters passed to the factory unless overridden in :func:`make`.
    source : str
        ``"builtin"``, ``"entry-point"`` or ``"register"``.
    """

    name: str
    factory: Callable[..., Any] | str
    defaults: Mapping[str, Any] = field(default_factory=dict)
    source: str = "builtin"

    def resolve(self) -> Callable[..., Any]:
        """The factory callable (importing its module if needed)."""
        if callable(self.factory):
            return self.factory
        mod, _, attr = str(self.factory).partition(":")
        try:
            obj: Any = importlib.import_module(mod)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"planner {self.name!r}: cannot load {self.factory!r}: {exc}") from exc
        return obj


class _Registry:
    def __init__(self) -> None:
        self._specs: dict[str, PlannerSpec] = {
            name: PlannerSpec(name, ref, dict(defaults)) for name, (ref, defaults) in BUILTIN.items()
        }
        self._entry_points_loaded = False
        self._lock = threading.Lock()

    def _load_entry_points(self) -> None:
        with self._lock:
            if self._entry_points_loaded:
                return
            self._entry_points_loaded = True
            for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
                if ep.name in self._specs:
                    continue  # built-ins and explicit registrations win
                self._specs[ep.name] = PlannerSpec(ep.name, ep.value, {}, "entry-point")

    def specs(self) -> Mapping[str, PlannerSpec]:
        self._load_entry_points()
        return MappingProxyType(self._specs)

    def add(self, spec: PlannerSpec, *, replace: bool) -> None:
        self._load_entry_points()
        with self._lock:
            if spec.name in self._specs and not replace:
                raise ValueError(f"planner {spec.name!r} is already registered (pass replace=True to override)")
            self._specs[spec.name] = spec


_REGISTRY = _Registry()


def register(
    name: str,
    factory: Callable[..., Any] | str,
    *,
    defaults: Mapping[str, Any] | None = None,
    replace: bool = False,
) -> None:
    """Add a planner to the registry.

    Parameters
    ----------
    name : str
        Registry name (letters, digits and ``_ . : + -``).
    factory : callable or str
        ``factory(seed=None, **params) -> Planner`` or ``"module:attribute"``.
    defaults : Mapping, optional
        Default parameters.
    replace : bool
        Allow replacing an existing name.

    Raises
    ------
    ValueError
        On a bad name, a non-callable factory or a name already taken.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"register: invalid planner name {name!r}")
    if not (callable(factory) or (isinstance(factory, str) and ":" in factory)):
        raise ValueError(f"register: factory for {name!r} must be callable or a 'module:attribute' string")
    _REGISTRY.add(PlannerSpec(name, factory, dict(defaults or {}), "register"), replace=replace)


def available() -> list[str]:
    """Names of every registered planner, sorted."""
    return sorted(_REGISTRY.specs())


def spec(name: str) -> PlannerSpec:
    """The :class:`PlannerSpec` of ``name``.

    Raises
    ------
    ValueError
        If no such planner is registered.
    """
    specs = _REGISTRY.specs()
    if name in specs:
        return specs[name]
    if isinstance(name, str) and name.startswith(("ompl:", "ompl-vo:")) and importlib.util.find_spec("ompl") is None:
        raise ValueError("ompl extra not installed: pip install 'uavplan[ompl]'")
    raise ValueError(f"unknown planner {name!r}; available: {', '.join(available())}")


def make(name: str, seed: int | None = None, **params: Any) -> Any:
    """Create a planner by name.

    Parameters
    ----------
    name : str
        A name from :func:`available`.
    seed : int, optional
        Seed of the planner's random stream (each ``solve`` starts from it).
    **params
        Planner parameters, overriding the registered defaults.

    Returns
    -------
    Planner

    Raises
    ------
    ValueError
        If the planner is unknown or a parameter is invalid.

    Notes
    -----
    The first call in a process runs :func:`planners.warm_up` (compiles or loads the
    shared model's kernels, about a second without numba's on-disk cache), so that
    no ``solve`` waits for them.

    Examples
    --------
    >>> planner = make("pso", seed=0)
    >>> planner.name
    'pso'
    """
    s = spec(name)
    factory = s.resolve()
    warm_up()  # compiled kernels before the planner exists (PlannerBase does it too)
    kwargs = {**s.defaults, **params}
    try:
        planner = factory(seed=seed, **kwargs)
    except TypeError as exc:
        raise ValueError(f"planner {name!r}: {exc}") from exc
    try:
        planner.name = name
    except AttributeError:
        pass
    return planner
