"""The ask/tell interface every optimizer implements (cma / nevergrad style).

The caller owns evaluation: it asks for candidates, evaluates them however it
likes (in order, in parallel, on another machine) and tells the costs back by
candidate id. Optimizers never evaluate, log or read files.

Contract (checked over every implementation by tests/test_optimizers_contract.py):

* ``ask(n=None) -> list[Candidate]``: up to ``n`` new candidates (``None``: the
  optimizer's natural batch, e.g. a whole generation). It may return fewer,
  even none, but only while candidates are pending: a method that needs costs
  before it can propose more (the rest of a generation, a sequential RL agent)
  waits for tells. With nothing pending, ask always returns at least one.
* Every candidate has a unique integer ``id`` (0, 1, 2, ... in ask order) and an
  ``x`` of shape (dim,) inside the unit cube [0, 1]^dim (read-only array).
* With a warm start, the very first candidate asked is the warm start.
* ``tell(ids, costs)``: costs (lower is better) for any subset of the pending
  candidates, in any order. Unknown, already told or repeated ids are refused
  with :class:`TellError` before anything changes. ``+inf`` and NaN mean
  "infeasible" (the flight crashed or the run died): the optimizer sees a
  penalty instead, see :meth:`Optimizer.penalty`.
* ``best`` is the best feasible (x, cost) told so far; ``stop()`` returns why the
  method considers itself finished, or None. Budgets are the caller's job.
* ``state_dict()`` is plain data (dicts, lists, str, int, float, bool, None,
  numpy arrays) that a campaign checkpoints as JSON (``tuner.runs.run_dir.encode_state``;
  never a pickle, which runs code when loaded). ``load_state_dict(state)`` on a
  freshly made optimizer with the same name, dim, seed, warm start and options
  (or :func:`tuner.optimizers.restore_optimizer`) continues exactly as the
  original would have. Candidates that were pending when the state was taken
  are pending again after the load, with the same ids and x, so a campaign that
  crashed mid-batch evaluates (or re-uses results for) those and tells them.

Subclasses implement ``_ask`` / ``_tell`` (and optionally ``_stop``, ``_state``,
``_load_state``, ``close``); the public methods do all the bookkeeping.
"""
from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

STATE_FORMAT = 1
# Penalty for an infeasible cost told before any feasible one (nothing to scale it by).
FIRST_INFEASIBLE_PENALTY = 1.0e6


class OptimizerError(ValueError):
    """Base of the optimizers' errors; the message is one line."""


class TellError(OptimizerError):
    """A tell that does not match the asks: unknown, repeated or already told ids, bad costs."""


class StateError(OptimizerError):
    """A state dict that does not fit this optimizer."""


class OptionError(OptimizerError):
    """Unknown optimizer name or option, or an option value out of range."""


@dataclass(frozen=True)
class Candidate:
    """One point to evaluate: ``id`` to tell its cost with, ``x`` in [0, 1]^dim, shape (dim,)."""

    id: int
    x: np.ndarray


class Best(NamedTuple):
    """Best feasible point told so far (``x`` None and ``cost`` inf while there is none)."""

    x: np.ndarray | None
    cost: float


class Optimizer(ABC):
    """Base class: ids, pending candidates, tell validation, penalties, best, state.

    ``seed`` seeds ``self.rng`` (an ``np.random.Generator``), the only source of
    randomness a subclass may draw from directly; libraries that use process-global
    generators are run inside :mod:`tuner.optimizers.global_rng` scopes.
    ``budget`` is the number of evaluations the caller plans (methods with
    schedules use it); ``infeasible_cost`` fixes the penalty for inf/NaN costs.
    """

    name: ClassVar[str] = ""
    # True where the candidates do not depend on how the caller batches its asks (a generation drawn
    # in one go): a campaign may then ask for all it has room for at once, one checkpoint per ask.
    batch_independent: ClassVar[bool] = False

    def __init__(
        self,
        dim: int,
        seed: int,
        warm_start: np.ndarray | Sequence[float] | None = None,
        *,
        budget: int | None = None,
        infeasible_cost: float | None = None,
    ) -> None:
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
            raise OptionError(f"{self.name}: dim must be a positive integer, got {dim!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise OptionError(f"{self.name}: seed must be a non-negative integer, got {seed!r}")
        if budget is not None and (isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1):
            raise OptionError(f"{self.name}: budget must be a positive integer or None, got {budget!r}")
        if infeasible_cost is not None and not math.isfinite(float(infeasible_cost)):
            raise OptionError(f"{self.name}: infeasible_cost must be finite, got {infeasible_cost!r}")
        self.dim = int(dim)
        self.seed = int(seed)
        self.budget = None if budget is None else int(budget)
        self.infeasible_cost = None if infeasible_cost is None else float(infeasible_cost)
        self.warm_start: np.ndarray | None = None
        if warm_start is not None:
            w = np.asarray(warm_start, dtype=float)
            if w.shape != (self.dim,) or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w > 1):
                raise OptionError(
                    f"{self.name}: warm_start must be a finite vector of shape ({self.dim},) inside [0, 1], got {w.tolist()}"
                )
            self.warm_start = w.copy()
        self.rng = np.random.default_rng(self.seed)
        # Options as given to make_optimizer (plain data), kept so a state can rebuild us.
        self._options: dict[str, Any] = {}
        self._next_id = 0
        self._pending: dict[int, np.ndarray] = {}
        self._n_told = 0
        self._n_infeasible = 0
        self._finite_min = math.inf
        self._finite_max = -math.inf
        self._best_x: np.ndarray | None = None
        self._best_cost = math.inf

    # -- public interface ---------------------------------------------------------------------
    def ask(self, n: int | None = None) -> list[Candidate]:
        """Up to ``n`` new candidates (None: the natural batch); see the module contract."""
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1):
            raise OptimizerError(f"{self.name}: ask(n): n must be a positive integer or None, got {n!r}")
        X = np.asarray(self._ask(None if n is None else int(n), self._next_id), dtype=float)
        X = X.reshape(-1, self.dim)
        if n is not None and len(X) > n:
            raise RuntimeError(f"{self.name}: _ask returned {len(X)} candidates for n={n}")
        if len(X) == 0 and not self._pending:
            raise RuntimeError(f"{self.name}: _ask proposed nothing with no candidate pending")
        if not np.all(np.isfinite(X)) or np.any(X < -1e-12) or np.any(X > 1 + 1e-12):
            raise RuntimeError(f"{self.name}: _ask proposed a point outside the unit cube")
        out = []
        for row in np.clip(X, 0.0, 1.0):
            x = row.copy()
            x.setflags(write=False)
            out.append(Candidate(self._next_id, x))
            self._pending[self._next_id] = x
            self._next_id += 1
        return out

    def tell(self, ids: Sequence[int | Candidate], costs: Sequence[float]) -> None:
        """Costs for pending candidates (ids or Candidates); inf/NaN = infeasible."""
        if isinstance(ids, (int, np.integer, Candidate)):
            raise TellError(f"{self.name}: tell: ids must be a sequence, got a single {type(ids).__name__}")
        id_list = [c.id if isinstance(c, Candidate) else c for c in ids]
        try:
            cost_arr = np.asarray(costs, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise TellError(f"{self.name}: tell: costs must be numbers, got {costs!r}") from None
        if len(cost_arr) != len(id_list):
            raise TellError(f"{self.name}: tell: {len(id_list)} ids but {len(cost_arr)} costs")
        seen = set()
        for i in id_list:
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
                raise TellError(f"{self.name}: tell: ids must be integers, got {i!r}")
            i = int(i)
            if i in seen:
                raise TellError(f"{self.name}: tell: id {i} appears twice")
            seen.add(i)
            if i not in self._pending:
                why = "was already told" if 0 <= i < self._next_id else "was never asked"
                raise TellError(f"{self.name}: tell: id {i} {why}")
        if not id_list:
            return
        ids_arr = np.array([int(i) for i in id_list], dtype=np.int64)
        xs = np.stack([self._pending[int(i)] for i in ids_arr]).astype(float)
        finite = np.isfinite(cost_arr)
        if finite.any():
            self._finite_min = min(self._finite_min, float(cost_arr[finite].min()))
            self._finite_max = max(self._finite_max, float(cost_arr[finite].max()))
            k = int(np.argmin(np.where(finite, cost_arr, np.inf)))
            if cost_arr[k] < self._best_cost:
                self._best_cost = float(cost_arr[k])
                self._best_x = xs[k].copy()
        seen_costs = np.where(finite, cost_arr, self.penalty())
        for i in ids_arr:
            del self._pending[int(i)]
        self._n_told += len(ids_arr)
        self._n_infeasible += int((~finite).sum())
        self._tell(ids_arr, xs, seen_costs)

    def penalty(self) -> float:
        """Cost the optimizer sees for an infeasible (inf/NaN) evaluation.

        ``infeasible_cost`` if given; else the worst feasible cost told so far plus
        the spread of feasible costs (at least 1), so an infeasible point ranks
        below every feasible one without a huge constant that would wreck a
        surrogate's scaling. Before any feasible cost: ``FIRST_INFEASIBLE_PENALTY``.
        """
        if self.infeasible_cost is not None:
            return self.infeasible_cost
        if not math.isfinite(self._finite_max):
            return FIRST_INFEASIBLE_PENALTY
        return self._finite_max + max(1.0, self._finite_max - self._finite_min)

    @property
    def best(self) -> Best:
        return Best(None if self._best_x is None else self._best_x.copy(), self._best_cost)

    @property
    def pending(self) -> list[Candidate]:
        """Asked but not yet told candidates, in id order."""
        return [Candidate(i, self._pending[i]) for i in sorted(self._pending)]

    @property
    def n_asked(self) -> int:
        return self._next_id

    @property
    def n_told(self) -> int:
        return self._n_told

    @property
    def n_infeasible(self) -> int:
        return self._n_infeasible

    def stop(self) -> str | None:
        """Why this method considers itself finished (one line), or None to go on."""
        return self._stop()

    def irrelevant_above(self, told=None) -> float | None:
        """A cost above which any value told for a candidate still pending changes nothing this method does
        (what it proposes, its state but for bookkeeping), or None where every told value may matter (the
        default). ``told``: a mapping id -> value of pending candidates whose values the caller has and will
        tell (it may tighten the bound). The campaign skips a candidate's readiness check when its plain cost
        already lies above this, and stops it once its penalised value is known to (tuner.campaign.readiness)."""
        return None

    def close(self) -> None:
        """Release resources (threads, models). Safe to call twice."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly; plain data (see module docstring)."""
        ids = sorted(self._pending)
        state = {
            "format": STATE_FORMAT,
            "name": self.name,
            "dim": self.dim,
            "seed": self.seed,
            "warm_start": None if self.warm_start is None else self.warm_start.copy(),
            "options": copy.deepcopy(self._options),
            "next_id": self._next_id,
            "pending_ids": np.array(ids, dtype=np.int64),
            "pending_x": np.array([self._pending[i] for i in ids], dtype=float).reshape(len(ids), self.dim),
            "n_told": self._n_told,
            "n_infeasible": self._n_infeasible,
            "finite_min": self._finite_min,
            "finite_max": self._finite_max,
            "best_x": None if self._best_x is None else self._best_x.copy(),
            "best_cost": self._best_cost,
            "rng": copy.deepcopy(self.rng.bit_generator.state),
            "impl": self._state(),
        }
        return copy.deepcopy(state)

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Continue from ``state_dict()`` output; only on a fresh optimizer built the same way."""
        if not isinstance(state, Mapping) or "format" not in state:
            raise StateError(f"{self.name}: load_state_dict: not an optimizer state")
        if state["format"] != STATE_FORMAT:
            raise StateError(f"{self.name}: load_state_dict: state format {state['format']!r}, expected {STATE_FORMAT}")
        if self._next_id != 0:
            raise StateError(f"{self.name}: load_state_dict: needs a freshly made optimizer (this one has asked already)")
        for key, mine in (("name", self.name), ("dim", self.dim), ("seed", self.seed)):
            if state[key] != mine:
                raise StateError(f"{self.name}: load_state_dict: state is for {key} {state[key]!r}, this optimizer has {mine!r}")
        theirs = state["warm_start"]
        if (theirs is None) != (self.warm_start is None) or (
            theirs is not None and not np.array_equal(np.asarray(theirs), self.warm_start)
        ):
            raise StateError(f"{self.name}: load_state_dict: state was made with a different warm start")
        if self._options and state["options"] != self._options:
            raise StateError(
                f"{self.name}: load_state_dict: state was made with options {state['options']!r}, this optimizer has {self._options!r}"
            )
        state = copy.deepcopy(dict(state))
        self._next_id = int(state["next_id"])
        self._pending = {}
        pending_x = np.asarray(state["pending_x"], dtype=float).reshape(-1, self.dim)
        for i, x in zip(np.asarray(state["pending_ids"]).tolist(), pending_x):
            x = x.copy()
            x.setflags(write=False)
            self._pending[int(i)] = x
        self._n_told = int(state["n_told"])
        self._n_infeasible = int(state["n_infeasible"])
        self._finite_min = float(state["finite_min"])
        self._finite_max = float(state["finite_max"])
        self._best_x = None if state["best_x"] is None else np.asarray(state["best_x"], dtype=float)
        self._best_cost = float(state["best_cost"])
        self.rng.bit_generator.state = state["rng"]
        self._options = state["options"]
        self._load_state(state["impl"])

    # -- subclass hooks --------------------------------------------------------------------------
    @abstractmethod
    def _ask(self, n: int | None, first_id: int) -> np.ndarray:
        """Up to ``n`` new points, shape (k, dim), in [0, 1]; they get ids first_id, first_id+1, ...

        May return k = 0 only while candidates are pending (``self._pending``).
        """

    @abstractmethod
    def _tell(self, ids: np.ndarray, xs: np.ndarray, costs: np.ndarray) -> None:
        """Finite costs (penalties in place of inf/NaN) for pending ids, with their points."""

    def _stop(self) -> str | None:
        return None

    def _state(self) -> dict[str, Any]:
        """The subclass's own state as plain data."""
        return {}

    def _load_state(self, state: dict[str, Any]) -> None:
        """Inverse of ``_state``; called after the base state is restored."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim}, seed={self.seed}, told={self._n_told}, best={self._best_cost:.6g})"
