"""Grey Wolf Optimizer (Mirjalili et al. 2014), as written in the paper's section 'Grey Wolf Optimizer'.

Each generation is the pack's current positions. Once a generation is told, the
leaders alpha, beta, delta become the three best points seen so far, and every
wolf moves to the mean of three leader-guided points:

    D_j = |C_j * X_leader_j - X|,  X_j = X_leader_j - A_j * D_j,  X' = (X_1 + X_2 + X_3) / 3
    A_j = 2 a r_1j - a,  C_j = 2 r_2j,  r ~ U[0, 1]^d

with ``a`` falling linearly from 2 to 0 over the planned iterations (``a`` stays 0
if asked beyond them). The paper writes one ``r_j`` for both A_j and C_j; as in
the original GWO, A and C use independent draws (a shared draw would tie
exploration to the encircling coefficient). New positions are clipped to the
unit cube, as in the original code.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from tuner.optimizers.generational import GenerationalOptimizer

# Planned generations when neither ``iterations`` nor ``budget`` is given (the paper's 100 x 30).
DEFAULT_ITERATIONS = 100


class GreyWolfOptimizer(GenerationalOptimizer):
    name = "gwo"

    default_iterations = DEFAULT_ITERATIONS

    def __init__(self, dim: int, seed: int, warm_start=None, **common) -> None:
        super().__init__(dim, seed, warm_start, **common)
        self._wolves: np.ndarray | None = None  # last told positions (population, dim)
        self._leaders_x = np.empty((0, self.dim))  # alpha, beta, delta (best first)
        self._leaders_cost = np.empty(0)

    def a(self, iteration: int) -> float:
        """The paper's a: 2 at iteration 0, falling linearly to 0 at the planned end."""
        return max(0.0, 2.0 * (1.0 - iteration / self.iterations))

    def _propose(self) -> np.ndarray:
        if self.generation == 0:
            return self._initial_population(self.population)
        a = self.a(self.generation - 1)  # schedule value of the generation just told
        X = self._wolves
        guided = np.zeros_like(X)
        for leader in self._leaders_x:
            r1 = self.rng.random(X.shape)
            r2 = self.rng.random(X.shape)
            A = 2.0 * a * r1 - a
            C = 2.0 * r2
            D = np.abs(C * leader - X)  # paper: D_alpha = |C_1 . X_alpha - X|
            guided += leader - A * D  # paper: X_1 = X_alpha - A_1 . D_alpha
        return np.clip(guided / len(self._leaders_x), 0.0, 1.0)  # paper: X(t+1) = (X_1 + X_2 + X_3) / 3

    def _update(self, X: np.ndarray, costs: np.ndarray) -> None:
        self._wolves = X.copy()
        pool_x = np.vstack([self._leaders_x, X])
        pool_c = np.concatenate([self._leaders_cost, costs])
        order = np.argsort(pool_c, kind="stable")[:3]
        self._leaders_x, self._leaders_cost = pool_x[order].copy(), pool_c[order].copy()

    def irrelevant_above(self, told=None) -> float | None:
        """The third-best of the leaders' costs and the values ``told`` for members of the pending generation:
        the update only moves the leaders, the three best of (leaders, generation) with the leaders first on
        ties (then the lower member), so a value above three known ones is never one of them, whatever the
        members still unknown bring. None while fewer than three values are known."""
        pool = [float(c) for c in self._leaders_cost]
        if told and self._gen_ids is not None:
            for i in self._gen_ids.tolist():
                v = told.get(int(i)) if i >= 0 else None
                if v is not None:
                    pool.append(float(v))
        if len(pool) < 3:
            return None
        third = sorted(pool)[2]
        return third if math.isfinite(third) else None

    def _method_state(self) -> dict[str, Any]:
        return {"wolves": self._wolves, "leaders_x": self._leaders_x, "leaders_cost": self._leaders_cost}

    def _load_method_state(self, state: dict[str, Any]) -> None:
        self._wolves = state["wolves"]
        self._leaders_x, self._leaders_cost = state["leaders_x"], state["leaders_cost"]
