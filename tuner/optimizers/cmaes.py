"""CMA-ES through the ``cma`` package, bounded to the unit cube.

cma's own ask/tell maps one to one onto a generation. Bounds [0, 1] use cma's
default ``BoundTransform``: cma samples an unbounded genotype and maps it
smoothly into the box, so every candidate is inside it. The start mean is the
warm start (else the cube's centre); the warm start is injected (as its
genotype) so that it is exactly the first candidate.

Randomness: cma samples through its ``randn`` option, here a picklable
:class:`_NormalSource` over a ``np.random.Generator`` seeded from ``self.rng``
(cma's default is the global ``np.random.randn``, whose pickled copy would
detach from the global generator on restore). Any other draw cma makes from
``np.random`` happens inside a private :class:`GlobalRngScope`. cma is told to
print nothing and write no files.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from tuner.optimizers.base import StateError
from tuner.optimizers.generational import GenerationalOptimizer, check_positive
from tuner.optimizers.global_rng import GlobalRngScope


class _NormalSource:
    """cma's ``randn(*shape)``: standard normal draws from a private generator."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class CMAES(GenerationalOptimizer):
    name = "cmaes"

    def __init__(self, dim: int, seed: int, warm_start=None, *, sigma0: float = 0.3, **common) -> None:
        import cma

        super().__init__(dim, seed, warm_start, **common)
        self.sigma0 = check_positive(self.name, "sigma0", sigma0)
        self._scope = GlobalRngScope(int(self.rng.integers(2**31 - 1)))
        x0 = self.warm_start if self.warm_start is not None else np.full(self.dim, 0.5)
        opts = {
            "bounds": [0.0, 1.0],
            "popsize": self.population,
            "randn": _NormalSource(int(self.rng.integers(2**62))),
            "seed": np.nan,  # seeding is _NormalSource's job; cma would reseed np.random
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "verb_filenameprefix": "",
        }
        with self._scope.active():
            self._es = cma.CMAEvolutionStrategy(x0, self.sigma0, opts)
            if self.warm_start is not None:
                self._es.inject([self._es.boundary_handler.inverse(self.warm_start)], force=True)
        self._cma_x: list[np.ndarray] | None = None  # cma's own arrays for the generation out
        self._told_x: list[np.ndarray] = []  # every generation told to cma, and its costs: the state
        self._told_costs: list[np.ndarray] = []

    def default_population(self) -> int:
        """cma's own default, 4 + 3 ln(d)."""
        return int(4 + 3 * np.log(self.dim))

    def _propose(self) -> np.ndarray:
        with self._scope.active():
            self._cma_x = self._es.ask()
        X = np.clip(np.array(self._cma_x, dtype=float), 0.0, 1.0)
        if self.generation == 0 and self.warm_start is not None:
            X[0] = self.warm_start  # equal up to the bound transform's round-off
        return X

    def _update(self, X: np.ndarray, costs: np.ndarray) -> None:
        with self._scope.active():
            self._es.tell(self._cma_x, costs.tolist())
        self._told_x.append(np.array(self._cma_x, dtype=float))
        self._told_costs.append(np.array(costs, dtype=float))
        self._cma_x = None

    def _stop(self) -> str | None:
        reasons = self._es.stop()
        if reasons:
            return "cma: " + ", ".join(f"{k}={v}" for k, v in reasons.items())
        return super()._stop()

    # cma's state is its ask/tell history: a fresh strategy with the same seed, told the same
    # generations again, is the same strategy (a pickle of it would be smaller, but loading a
    # pickle runs whatever code it names).
    def _method_state(self) -> dict[str, Any]:
        return {
            "told_x": np.array(self._told_x, dtype=float).reshape(-1, self.population, self.dim),
            "told_costs": np.array(self._told_costs, dtype=float).reshape(-1, self.population),
            "cma_x": None if self._cma_x is None else np.array(self._cma_x),
        }

    def _load_method_state(self, state: dict[str, Any]) -> None:
        for X, costs in zip(np.asarray(state["told_x"], dtype=float), np.asarray(state["told_costs"], dtype=float)):
            self._cma_x = self._replayed_ask(X)
            with self._scope.active():
                self._es.tell(self._cma_x, costs.tolist())
            self._told_x.append(X.copy())
            self._told_costs.append(costs.copy())
        self._cma_x = None if state["cma_x"] is None else self._replayed_ask(np.asarray(state["cma_x"], dtype=float))

    def _replayed_ask(self, expected: np.ndarray) -> list[np.ndarray]:
        with self._scope.active():
            xs = self._es.ask()
        if not np.array_equal(np.array(xs, dtype=float), expected):
            raise StateError(f"{self.name}: load_state_dict: the replayed generation differs from the state's")
        return xs
