"""Base for methods that propose a whole generation and update once it is all told.

GWO, PSO, GA and CMA-ES share this bookkeeping: a generation is proposed at the
first ask after the previous one was fully told; asks hand its members out in
order (all of them for ``ask()``, or ``n`` at a time for a loop with ``n``
workers), tells may come in any order, and the method's update runs when the
last member's cost arrives. Asking while every member is out but not all are
told returns no candidates. Because a generation is drawn in one go, the
sequence of candidates does not depend on how the caller batches its asks.
"""
from __future__ import annotations

import math
from abc import abstractmethod
from typing import Any

import numpy as np

from tuner.optimizers.base import OptionError, Optimizer


class GenerationalOptimizer(Optimizer):
    """``population`` members per generation; ``iterations`` generations planned.

    ``iterations`` defaults to ``budget // population`` when a budget is given,
    else to the method's ``default_iterations``; once that many generations are
    told, ``stop()`` says so (methods keep working if asked on). The options
    every generational method takes are parsed here once; a method's
    ``__init__`` names only its own and passes ``**common`` on.
    """

    default_iterations: int | None = None
    batch_independent = True

    def __init__(self, dim, seed, warm_start=None, *, population: int | None = None, iterations: int | None = None,
                 **common) -> None:
        super().__init__(dim, seed, warm_start, **common)
        self.population = check_positive_int(self.name, "population",
                                             self.default_population() if population is None else population)
        if iterations is not None:
            iterations = check_positive_int(self.name, "iterations", iterations, what="a positive integer or None")
        elif self.budget is not None:
            iterations = max(1, self.budget // self.population)
        self.iterations = self.default_iterations if iterations is None else iterations
        self.generation = 0  # generations fully told so far
        self._gen_x: np.ndarray | None = None  # (k, dim) current generation
        self._gen_ids: np.ndarray | None = None  # (k,) candidate id per member, -1 while not asked
        self._gen_costs: np.ndarray | None = None  # (k,) NaN while not told

    def default_population(self) -> int:
        """Members per generation when the caller gives none (the paper's runs: 30)."""
        return 30

    # -- hooks for the method ------------------------------------------------------------
    @abstractmethod
    def _propose(self) -> np.ndarray:
        """The next generation's points, shape (k, dim) in [0, 1]; ``self.generation`` is how many came before."""

    @abstractmethod
    def _update(self, X: np.ndarray, costs: np.ndarray) -> None:
        """All of a generation told: points (k, dim) in member order and their (penalised) costs (k,)."""

    def _method_state(self) -> dict[str, Any]:
        return {}

    def _load_method_state(self, state: dict[str, Any]) -> None:
        pass

    # -- Optimizer hooks ---------------------------------------------------------------------
    def _ask(self, n: int | None, first_id: int) -> np.ndarray:
        if self._gen_x is None:
            X = np.asarray(self._propose(), dtype=float).reshape(-1, self.dim)
            self._gen_x = X
            self._gen_ids = np.full(len(X), -1, dtype=np.int64)
            self._gen_costs = np.full(len(X), np.nan)
        free = np.flatnonzero(self._gen_ids < 0)
        take = free if n is None else free[:n]
        self._gen_ids[take] = first_id + np.arange(len(take))
        return self._gen_x[take]

    def _tell(self, ids: np.ndarray, xs: np.ndarray, costs: np.ndarray) -> None:
        # Every pending id belongs to the current generation: the next one is only
        # proposed once this one is complete.
        member = {int(i): k for k, i in enumerate(self._gen_ids)}
        for i, c in zip(ids, costs):
            self._gen_costs[member[int(i)]] = c
        if not np.isnan(self._gen_costs).any():
            X, C = self._gen_x, self._gen_costs
            self._gen_x = self._gen_ids = self._gen_costs = None
            self._update(X, C)
            self.generation += 1

    def _stop(self) -> str | None:
        if self.iterations is not None and self.generation >= self.iterations:
            return f"iterations: the {self.iterations} planned generations are done"
        return None

    def _state(self) -> dict[str, Any]:
        return {"generation": self.generation, "gen_x": self._gen_x, "gen_ids": self._gen_ids,
                "gen_costs": self._gen_costs, "method": self._method_state()}

    def _load_state(self, state: dict[str, Any]) -> None:
        self.generation = int(state["generation"])
        self._gen_x, self._gen_ids, self._gen_costs = state["gen_x"], state["gen_ids"], state["gen_costs"]
        self._load_method_state(state["method"])

    # -- helpers -------------------------------------------------------------------------------
    def _initial_population(self, size: int) -> np.ndarray:
        """Uniform random members in the unit cube; member 0 is the warm start if there is one."""
        X = self.rng.random((size, self.dim))
        if self.warm_start is not None:
            X[0] = self.warm_start
        return X


def check_positive_int(name: str, option: str, value, *, what: str = "a positive integer") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise OptionError(f"{name}: {option} must be {what}, got {value!r}")
    return int(value)


def check_fraction(name: str, option: str, value: float, *, allow_zero: bool = True) -> float:
    """An option that must lie in [0, 1] (or (0, 1])."""
    v = float(value)
    lo_ok = v >= 0.0 if allow_zero else v > 0.0
    if not (math.isfinite(v) and lo_ok and v <= 1.0):
        raise OptionError(f"{name}: {option} must be in {'[0' if allow_zero else '(0'}, 1], got {value!r}")
    return v


def check_positive(name: str, option: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise OptionError(f"{name}: {option} must be a positive number, got {value!r}")
    return v
