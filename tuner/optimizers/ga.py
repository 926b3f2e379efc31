"""Generational Genetic Algorithm, as in the paper's section 'Genetic Algorithm'.

Per generation (defaults from the paper's runs: 30 individuals, crossover 0.8,
mutation 0.1, tournament of 3, elitism 0.1):

1. Elitism: the ``round(elite_fraction * population)`` best individuals pass
   unchanged. They keep their cost and are not asked again unless
   ``reevaluate_elites`` (worth it when the cost is noisy, e.g. with turbulence,
   so that one lucky flight does not stay elite forever).
2. Selection of each parent: a tournament of ``tournament_size`` individuals
   drawn with replacement, or with ``selection='proportional'`` the paper's
   fitness-proportionate rule p_i = F_i / sum_j F_j. Since costs can have any
   sign, fitness is shifted to F_i = J_max - J_i + 1e-12 (J_max: worst cost of
   the population), which keeps the rule's "better is likelier" meaning.
3. Arithmetic crossover with probability ``crossover_rate``: two children
   lambda P1 + (1 - lambda) P2 and (1 - lambda) P1 + lambda P2, lambda ~ U[0, 1]
   (the paper's crossover equation); otherwise the parents are copied.
4. Gaussian mutation of each gene with probability ``mutation_rate``:
   P_k += sigma xi, xi ~ N(0, 1), sigma = ``mutation_sigma`` in unit-cube lengths
   (the paper's mutation equation). Children are clipped to the unit cube.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from tuner.optimizers.base import OptionError
from tuner.optimizers.generational import GenerationalOptimizer, check_fraction, check_positive, check_positive_int

SELECTIONS = ("tournament", "proportional")


class GeneticAlgorithm(GenerationalOptimizer):
    name = "ga"

    def __init__(
        self,
        dim: int,
        seed: int,
        warm_start=None,
        *,
        selection: str = "tournament",
        tournament_size: int = 3,
        crossover_rate: float = 0.8,
        mutation_rate: float = 0.1,
        mutation_sigma: float = 0.1,
        elite_fraction: float = 0.1,
        reevaluate_elites: bool = False,
        **common,
    ) -> None:
        super().__init__(dim, seed, warm_start, **common)
        if selection not in SELECTIONS:
            raise OptionError(f"{self.name}: selection must be one of {', '.join(SELECTIONS)}, got {selection!r}")
        self.selection = selection
        self.tournament_size = check_positive_int(self.name, "tournament_size", tournament_size)
        self.crossover_rate = check_fraction(self.name, "crossover_rate", crossover_rate)
        self.mutation_rate = check_fraction(self.name, "mutation_rate", mutation_rate)
        self.mutation_sigma = check_positive(self.name, "mutation_sigma", mutation_sigma)
        self.n_elite = int(round(check_fraction(self.name, "elite_fraction", elite_fraction) * self.population))
        if self.n_elite >= self.population:
            raise OptionError(f"{self.name}: elite_fraction {elite_fraction!r} leaves no room for children")
        self.reevaluate_elites = bool(reevaluate_elites)
        if common.get("iterations") is None and self.budget is not None:
            # Later generations ask only the children unless elites are re-evaluated.
            later = self.population if self.reevaluate_elites else self.population - self.n_elite
            self.iterations = 1 + max(0, self.budget - self.population) // later
        self._pop_x: np.ndarray | None = None  # current population and its costs
        self._pop_cost: np.ndarray | None = None
        self._elite_x = np.empty((0, self.dim))  # carried into the generation being evaluated
        self._elite_cost = np.empty(0)

    def _propose(self) -> np.ndarray:
        if self.generation == 0:
            return self._initial_population(self.population)
        order = np.argsort(self._pop_cost, kind="stable")
        elite = order[: self.n_elite]
        children = self._children(self.population - self.n_elite)
        if self.reevaluate_elites:
            self._elite_x, self._elite_cost = np.empty((0, self.dim)), np.empty(0)
            return np.vstack([self._pop_x[elite], children])
        self._elite_x, self._elite_cost = self._pop_x[elite].copy(), self._pop_cost[elite].copy()
        return children

    def _update(self, X: np.ndarray, costs: np.ndarray) -> None:
        self._pop_x = np.vstack([self._elite_x, X])
        self._pop_cost = np.concatenate([self._elite_cost, costs])

    def _children(self, count: int) -> np.ndarray:
        out = []
        while len(out) < count:
            p1, p2 = self._pop_x[self._select()], self._pop_x[self._select()]
            if self.rng.random() < self.crossover_rate:
                lam = self.rng.random()
                pair = (lam * p1 + (1.0 - lam) * p2, (1.0 - lam) * p1 + lam * p2)  # arithmetic crossover
            else:
                pair = (p1.copy(), p2.copy())
            for child in pair:
                mutate = self.rng.random(self.dim) < self.mutation_rate
                child = child + mutate * self.mutation_sigma * self.rng.standard_normal(self.dim)  # Gaussian mutation
                out.append(np.clip(child, 0.0, 1.0))
        return np.array(out[:count])

    def _select(self) -> int:
        n = len(self._pop_cost)
        if self.selection == "tournament":
            contenders = self.rng.integers(0, n, self.tournament_size)
            return int(contenders[np.argmin(self._pop_cost[contenders])])
        fitness = self._pop_cost.max() - self._pop_cost + 1e-12  # p_i = F_i / sum F_j with F shifted >= 0
        return int(self.rng.choice(n, p=fitness / fitness.sum()))

    def _method_state(self) -> dict[str, Any]:
        return {"pop_x": self._pop_x, "pop_cost": self._pop_cost, "elite_x": self._elite_x, "elite_cost": self._elite_cost}

    def _load_method_state(self, state: dict[str, Any]) -> None:
        self._pop_x, self._pop_cost = state["pop_x"], state["pop_cost"]
        self._elite_x, self._elite_cost = state["elite_x"], state["elite_cost"]
