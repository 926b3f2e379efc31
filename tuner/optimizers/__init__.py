"""Optimizers behind one ask/tell interface (see :mod:`tuner.optimizers.base` for the contract).

    opt = make_optimizer("gwo", dim=space.dim, seed=42, warm_start=space.warm_start, budget=3000)
    while not opt.stop():
        cands = opt.ask()
        opt.tell([c.id for c in cands], [evaluate(space.to_params(c.x)) for c in cands])

Implementations are imported when first made, and the interface (:mod:`.base`, which
needs numpy) when first named, so importing this package pulls in neither torch nor
cma, and reading the registry (``tuner --help``, the CLI's choices) not even numpy.
"""
from __future__ import annotations

import importlib
import inspect
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tuner.optimizers.base import Optimizer

_BASE_NAMES = ("Best", "Candidate", "OptimizerError", "OptionError", "Optimizer", "StateError", "TellError")


def __getattr__(name):
    if name in _BASE_NAMES:
        from tuner.optimizers import base

        return getattr(base, name)
    raise AttributeError(f"module 'tuner.optimizers' has no attribute {name!r}")

__all__ = [
    "MULTI_OBJECTIVE",
    "OPTIMIZERS",
    "Best",
    "Candidate",
    "Optimizer",
    "OptimizerError",
    "OptionError",
    "StateError",
    "TellError",
    "make_optimizer",
    "optimizer_class",
    "restore_optimizer",
]

# name -> "module:Class"
OPTIMIZERS: dict[str, str] = {
    "gwo": "tuner.optimizers.gwo:GreyWolfOptimizer",
    "pso": "tuner.optimizers.pso:ParticleSwarmOptimizer",
    "ga": "tuner.optimizers.ga:GeneticAlgorithm",
    "cmaes": "tuner.optimizers.cmaes:CMAES",
    "bo": "tuner.optimizers.bo:BayesianOptimizer",
    "sac": "tuner.optimizers.sac:SoftActorCritic",
    "td3": "tuner.optimizers.td3:TwinDelayedDDPG",
}
# Multi-objective methods: tell takes a vector per candidate (tuner.optimizers.multi_objective).
MULTI_OBJECTIVE: dict[str, str] = {
    "nsga2": "tuner.optimizers.nsga2:NSGA2",
    "mobo": "tuner.optimizers.mobo:MultiObjectiveBO",
    "random": "tuner.optimizers.random_search:RandomSearch",
}

_POSITIONAL = ("self", "dim", "seed", "warm_start")


def optimizer_class(name: str) -> type[Optimizer]:
    from tuner.optimizers.base import OptionError

    spec = OPTIMIZERS.get(name) or MULTI_OBJECTIVE.get(name)
    if spec is None:
        raise OptionError(f"unknown optimizer {name!r} (expected one of {', '.join([*OPTIMIZERS, *MULTI_OBJECTIVE])})")
    module, cls = spec.split(":")
    return getattr(importlib.import_module(module), cls)


def option_names(cls: type[Optimizer]) -> list[str]:
    """Keyword options a class accepts, following ``**options`` pass-through up its bases."""
    names: list[str] = []
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        params = inspect.signature(klass.__init__).parameters.values()
        names += [p.name for p in params if p.kind is p.KEYWORD_ONLY and p.name not in names]
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            break
    return names


def make_optimizer(name: str, dim: int, seed: int, warm_start=None, **options: Any) -> Optimizer:
    """An optimizer by name (gwo, pso, ga, cmaes, bo, sac, td3) over [0, 1]^dim.

    ``warm_start``: unit vector asked first (e.g. ``SearchSpace.warm_start``).
    ``options``: plain data (numbers, strings, lists), e.g. ``budget`` (planned
    evaluations), ``infeasible_cost``, or a method's own (``population``, ...).
    """
    from tuner.optimizers.base import OptionError

    cls = optimizer_class(name)
    known = option_names(cls)
    for key in options:
        if key not in known:
            raise OptionError(f"{name}: unknown option {key!r} (known: {', '.join(known)})")
    opt = cls(dim, seed, warm_start, **options)
    opt._options = dict(options)
    return opt


def restore_optimizer(state: dict[str, Any]) -> Optimizer:
    """Rebuild an optimizer made by :func:`make_optimizer` from its ``state_dict()``."""
    from tuner.optimizers.base import StateError

    try:
        name, dim, seed, warm, options = (state[k] for k in ("name", "dim", "seed", "warm_start", "options"))
    except (KeyError, TypeError):
        raise StateError("restore_optimizer: not an optimizer state") from None
    opt = make_optimizer(name, dim, seed, warm_start=warm, **options)
    opt.load_state_dict(state)
    return opt
