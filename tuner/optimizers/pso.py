"""Particle Swarm Optimization (Kennedy & Eberhart), the paper's eqs. (pso-v) and (pso-x).

    v' = w v + c1 r1 * (p_i - x) + c2 r2 * (g - x)     (pso-v; the paper's chi is w)
    x' = x + v'                                          (pso-x)

with personal bests p_i, global best g, r1, r2 ~ U[0, 1]^d. Defaults are the
paper's: w = 0.7, c1 = c2 = 1.5, 30 particles. Two safeguards that the paper does
not state but a bounded search needs:

* each velocity component is clamped to ``v_max`` (unit-cube lengths), so a
  particle cannot cross the whole box in one step and pile up on a wall;
* walls absorb: a position beyond [0, 1] is clipped and that velocity
  component is zeroed, so the particle does not keep pushing into the wall.

Initial velocities are uniform in [-v_max, v_max] / 2.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from tuner.optimizers.generational import GenerationalOptimizer, check_positive


class ParticleSwarmOptimizer(GenerationalOptimizer):
    name = "pso"

    def __init__(self, dim: int, seed: int, warm_start=None, *, inertia: float = 0.7, c1: float = 1.5, c2: float = 1.5,
                 v_max: float = 0.5, **common) -> None:
        super().__init__(dim, seed, warm_start, **common)
        self.inertia = float(inertia)
        self.c1 = check_positive(self.name, "c1", c1)
        self.c2 = check_positive(self.name, "c2", c2)
        self.v_max = check_positive(self.name, "v_max", v_max)
        self._x: np.ndarray | None = None  # positions of the last told generation
        self._v: np.ndarray | None = None
        self._p_x: np.ndarray | None = None  # personal bests
        self._p_cost: np.ndarray | None = None
        self._g_x: np.ndarray | None = None  # global best
        self._g_cost = np.inf

    def _propose(self) -> np.ndarray:
        if self.generation == 0:
            self._v = self.rng.uniform(-0.5 * self.v_max, 0.5 * self.v_max, (self.population, self.dim))
            return self._initial_population(self.population)
        x = self._x
        r1 = self.rng.random(x.shape)
        r2 = self.rng.random(x.shape)
        v = self.inertia * self._v + self.c1 * r1 * (self._p_x - x) + self.c2 * r2 * (self._g_x - x)  # pso-v
        v = np.clip(v, -self.v_max, self.v_max)
        x_new = x + v  # pso-x
        outside = (x_new < 0.0) | (x_new > 1.0)
        v[outside] = 0.0
        self._v = v
        return np.clip(x_new, 0.0, 1.0)

    def _update(self, X: np.ndarray, costs: np.ndarray) -> None:
        self._x = X.copy()
        if self._p_x is None:
            self._p_x, self._p_cost = X.copy(), costs.copy()
        else:
            better = costs < self._p_cost
            self._p_x[better], self._p_cost[better] = X[better], costs[better]
        k = int(np.argmin(self._p_cost))
        if self._p_cost[k] < self._g_cost:
            self._g_x, self._g_cost = self._p_x[k].copy(), float(self._p_cost[k])

    def _method_state(self) -> dict[str, Any]:
        return {"x": self._x, "v": self._v, "p_x": self._p_x, "p_cost": self._p_cost, "g_x": self._g_x, "g_cost": self._g_cost}

    def _load_method_state(self, state: dict[str, Any]) -> None:
        self._x, self._v = state["x"], state["v"]
        self._p_x, self._p_cost = state["p_x"], state["p_cost"]
        self._g_x, self._g_cost = state["g_x"], float(state["g_cost"])
