"""Random search over the unit cube: the baseline the multi-objective methods have to beat.

Uniform independent points from ``self.rng`` (the warm start first), whatever was told;
``population`` only sets how many make a generation in the run's hypervolume history, so
that it compares with NSGA-II's generation by generation at the same population.
"""
from __future__ import annotations

import numpy as np

from tuner.optimizers.multi_objective import MultiObjectiveOptimizer, check_count


class RandomSearch(MultiObjectiveOptimizer):
    name = "random"

    # The signature has every optimizer's shape (dim, seed, warm_start, keyword-only options that
    # make_optimizer reads by inspection); the repeat with the other methods is deliberate.

    def __init__(self, dim: int, seed: int, warm_start=None, *, n_objectives: int = 2, population: int = 40,
                 budget: int | None = None, infeasible_cost: float | None = None) -> None:
        super().__init__(dim, seed, warm_start, n_objectives=n_objectives, budget=budget, infeasible_cost=infeasible_cost)
        self.population = check_count(self.name, "population", population)

    def _ask(self, n: int | None, first_id: int) -> np.ndarray:
        X = self.rng.random((self.population if n is None else n, self.dim))
        if first_id == 0 and self.warm_start is not None:
            X[0] = self.warm_start
        return X

    def _tell_objectives(self, ids: np.ndarray, xs: np.ndarray, F: np.ndarray, cv: np.ndarray) -> None:
        """Nothing to learn."""
