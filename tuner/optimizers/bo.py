"""Bayesian optimisation with botorch, kept cheap for thousands of evaluations (TuRBO-style).

Plain BO refits a GP on every point (O(n^3)) and searches the whole box; at the
paper's 3000 evaluations that is what made its BO the slowest method. Here the
cost per ask is bounded, independent of how many points were told:

* A trust region (Eriksson et al. 2019, TuRBO-1) around the incumbent of the
  current run: a box of side ``length`` (in unit-cube lengths) stretched per
  dimension by the GP's lengthscales (normalised to geometric mean 1).
* The GP (botorch ``SingleTaskGP``, its default priors, outcome standardised) is
  fitted on at most ``max_train`` told points: those nearest the incumbent,
  from all runs.
* The next points maximise qLogExpectedImprovement inside the trust region
  (``optimize_acqf`` with ``num_restarts`` / ``raw_samples``); candidates still
  pending are passed as ``X_pending`` so parallel asks don't duplicate.
* Each fit starts from the previous fit's hyperparameters and stops after
  ``fit_maxiter`` L-BFGS iterations: consecutive local sets overlap almost
  entirely, so the previous optimum is a close start (a cold fit of 100
  spread-out points takes ~260 iterations, ~1.4 s).
* ``fit_every`` k > 1 refits the hyperparameters on every k-th trust-region ask
  only; in between the GP is conditioned on the current local set with the last
  fit's hyperparameters (exact posterior, no L-BFGS), which is most of an ask's cost.
* ``acq_candidates`` N > 0 maximises the acquisition over N scrambled-Sobol points
  of the trust region (TuRBO's own discrete maximisation, one batched posterior)
  instead of ``optimize_acqf``'s gradient restarts; several points are picked
  greedily, each with the ones before it as ``X_pending``. With both, an ask at 3000
  told costs about half to three quarters of a bare evaluation, most of it the refit
  (``benchmarks/bench_study.py``).
* Costs above the local set's upper Tukey fence (Q3 + 1.5 IQR) are clipped to
  the fence before fitting: failure penalties (the cost's 1000-point completion
  term, infeasible runs) would otherwise dominate the GP's scale.

TuRBO schedule: after each tell of trust-region candidates, an improvement of
the run's best by more than 1e-3 relative counts a success, anything else a
failure; ``success_tolerance`` successes in a row double the length (up to
``length_max``), ``failure_tolerance`` failures halve it. Below ``length_min``
the run restarts: a fresh scrambled-Sobol design of ``n_init`` points over the
whole cube, whose best becomes the new centre (the GP still sees old data).
The first run's design starts with the warm start.

Randomness: torch draws (acquisition restarts, fit retries) run under
``torch.random.fork_rng`` seeded from ``self.rng``, so runs are reproducible and
the process's torch generator is untouched. ``torch_threads`` caps torch's
threads during each ask.
"""
from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from tuner.optimizers.base import OptionError, Optimizer
from tuner.optimizers.generational import check_positive, check_positive_int
from tuner.optimizers.torch_threads import check_threads, limited_threads


class BayesianOptimizer(Optimizer):
    name = "bo"

    def __init__(
        self,
        dim: int,
        seed: int,
        warm_start=None,
        *,
        # Options as keyword arguments, as in every optimizer (make_optimizer reads them by inspection;
        # mobo's list looks alike on purpose).
        n_init: int | None = None,
        max_train: int = 200,
        num_restarts: int = 4,
        raw_samples: int = 256,
        fit_maxiter: int = 100,
        fit_every: int = 1,
        acq_candidates: int = 0,
        length_init: float = 0.8,
        length_min: float = 0.5**7,
        length_max: float = 1.6,
        success_tolerance: int = 3,
        failure_tolerance: int | None = None,
        torch_threads: int = 1,
        **common,
    ) -> None:
        super().__init__(dim, seed, warm_start, **common)
        self.n_init = check_positive_int(self.name, "n_init", n_init if n_init is not None else 2 * self.dim)
        self.max_train = check_positive_int(self.name, "max_train", max_train)
        self.num_restarts = check_positive_int(self.name, "num_restarts", num_restarts)
        self.raw_samples = check_positive_int(self.name, "raw_samples", raw_samples)
        self.fit_maxiter = check_positive_int(self.name, "fit_maxiter", fit_maxiter)
        self.fit_every = check_positive_int(self.name, "fit_every", fit_every)
        if isinstance(acq_candidates, bool) or not isinstance(acq_candidates, (int, np.integer)) or acq_candidates < 0:
            raise OptionError(f"{self.name}: acq_candidates must be a non-negative integer, got {acq_candidates!r}")
        self.acq_candidates = int(acq_candidates)
        self.length_init = check_positive(self.name, "length_init", length_init)
        self.length_min = check_positive(self.name, "length_min", length_min)
        self.length_max = check_positive(self.name, "length_max", length_max)
        if not self.length_min < self.length_init <= self.length_max:
            raise OptionError(f"{self.name}: need length_min < length_init <= length_max, got {length_min}, {length_init}, {length_max}")
        self.success_tolerance = check_positive_int(self.name, "success_tolerance", success_tolerance)
        self.failure_tolerance = check_positive_int(
            self.name, "failure_tolerance", failure_tolerance if failure_tolerance is not None else max(4, self.dim)
        )
        self.torch_threads = check_threads(self.name, torch_threads)
        self._X = np.empty((0, self.dim))  # every told point, in told order
        self._y = np.empty(0)  # their costs (penalties in place of inf/NaN)
        self._run_start = 0  # index into _X of the current run's first told point
        self._init_queue = self._design(first=self.warm_start)
        self._tr_ids: set[int] = set()  # pending ids asked from the trust region
        self.length = self.length_init
        self._successes = 0
        self._failures = 0
        self.restarts = 0
        self._hyper: dict[str, np.ndarray] = {}  # the last fit's raw GP hyperparameters, by name
        self._since_fit = 0  # trust-region asks since the hyperparameters were last fitted

    # -- Optimizer hooks ---------------------------------------------------------------------------
    def _ask(self, n: int | None, first_id: int) -> np.ndarray:
        q = 1 if n is None else n
        if len(self._init_queue):
            take, self._init_queue = self._init_queue[:q], self._init_queue[q:]
            return take
        if len(self._y) == self._run_start:  # the run's design is all out, none told yet
            return np.empty((0, self.dim))
        X = self._trust_region_candidates(q)
        self._tr_ids.update(range(first_id, first_id + len(X)))
        return X

    def _tell(self, ids: np.ndarray, xs: np.ndarray, costs: np.ndarray) -> None:
        run_best = self._y[self._run_start :].min() if len(self._y) > self._run_start else math.inf
        self._X = np.vstack([self._X, xs])
        self._y = np.concatenate([self._y, costs])
        from_tr = np.array([int(i) in self._tr_ids for i in ids])
        self._tr_ids.difference_update(int(i) for i in ids)
        if not from_tr.any():
            return
        if costs[from_tr].min() < run_best - 1e-3 * abs(run_best):
            self._successes, self._failures = self._successes + 1, 0
        else:
            self._successes, self._failures = 0, self._failures + 1
        if self._successes >= self.success_tolerance:
            self.length, self._successes = min(2.0 * self.length, self.length_max), 0
        elif self._failures >= self.failure_tolerance:
            self.length, self._failures = self.length / 2.0, 0
        if self.length < self.length_min:
            self._restart()

    def _state(self) -> dict[str, Any]:
        return {
            "X": self._X,
            "y": self._y,
            "run_start": self._run_start,
            "init_queue": self._init_queue,
            "tr_ids": sorted(self._tr_ids),
            "length": self.length,
            "successes": self._successes,
            "failures": self._failures,
            "restarts": self.restarts,
            "hyper": self._hyper,
            "since_fit": self._since_fit,
        }

    def _load_state(self, state: dict[str, Any]) -> None:
        self._X, self._y = np.asarray(state["X"], dtype=float), np.asarray(state["y"], dtype=float)
        self._run_start = int(state["run_start"])
        self._init_queue = np.asarray(state["init_queue"], dtype=float).reshape(-1, self.dim)
        self._tr_ids = set(int(i) for i in state["tr_ids"])
        self.length = float(state["length"])
        self._successes, self._failures = int(state["successes"]), int(state["failures"])
        self.restarts = int(state["restarts"])
        self._hyper = {k: np.asarray(v) for k, v in state["hyper"].items()}
        self._since_fit = int(state.get("since_fit", 0))

    # -- internals -----------------------------------------------------------------------------------
    def _design(self, first: np.ndarray | None) -> np.ndarray:
        """Scrambled Sobol points over the cube; ``first`` (the warm start) replaces the first one."""
        m = max(1, math.ceil(math.log2(self.n_init)))
        X = self._sobol().random_base2(m)[: self.n_init]
        if first is not None:
            X[0] = first
        return X

    def _sobol(self):
        """A scrambled Sobol sequence drawn from ``self.rng``.

        Seeded with a number from ``self.rng``, not given ``self.rng`` itself: Sobol scrambles from
        the generator's seed sequence, which a restored state (bit generator state only) lacks, so a
        restored optimizer would draw other points than the original.
        """
        from scipy.stats import qmc

        return qmc.Sobol(self.dim, scramble=True, rng=np.random.default_rng(int(self.rng.integers(2**63))))

    def _restart(self) -> None:
        self.restarts += 1
        self.length, self._successes, self._failures = self.length_init, 0, 0
        self._run_start = len(self._y)
        self._tr_ids.clear()  # candidates still out belong to the abandoned region
        self._init_queue = self._design(first=None)

    def _local_training_set(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        run_y = self._y[self._run_start :]
        center = self._X[self._run_start + int(np.argmin(run_y))]
        dist2 = ((self._X - center) ** 2).sum(axis=1)
        idx = np.argsort(dist2, kind="stable")[: self.max_train]
        X, y = self._X[idx], self._y[idx].copy()
        q1, q3 = np.percentile(y, [25.0, 75.0])
        if q3 > q1:
            y = np.minimum(y, q3 + 1.5 * (q3 - q1))  # upper Tukey fence
        return center, X, y

    def _trust_region_candidates(self, q: int) -> np.ndarray:
        import torch
        from botorch.acquisition.logei import qLogExpectedImprovement
        from botorch.exceptions.errors import ModelFittingError
        from botorch.exceptions.warnings import BotorchWarning
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms.outcome import Standardize
        from botorch.optim import optimize_acqf
        from gpytorch.mlls import ExactMarginalLogLikelihood

        center, X, y = self._local_training_set()
        torch_seed = int(self.rng.integers(2**62))
        pending = np.array([self._pending[i] for i in sorted(self._pending)]).reshape(-1, self.dim)
        with limited_threads(self.torch_threads), torch.random.fork_rng(devices=[]), warnings.catch_warnings():
            torch.manual_seed(torch_seed)
            warnings.simplefilter("ignore", BotorchWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            tX = torch.as_tensor(X, dtype=torch.double)
            tY = -torch.as_tensor(y, dtype=torch.double).unsqueeze(-1)  # botorch maximises
            model = SingleTaskGP(tX, tY, outcome_transform=Standardize(m=1))
            with torch.no_grad():
                for key, param in model.named_parameters():
                    if key in self._hyper and self._hyper[key].shape == tuple(param.shape):
                        param.copy_(torch.as_tensor(self._hyper[key], dtype=param.dtype))
            if not self._hyper or self._since_fit + 1 >= self.fit_every:
                try:
                    fit_gpytorch_mll(
                        ExactMarginalLogLikelihood(model.likelihood, model),
                        optimizer_kwargs={"options": {"maxiter": self.fit_maxiter}},
                    )
                except ModelFittingError:
                    pass  # keep the last hyperparameters tried; the region still moves on
                self._hyper = {key: p.detach().numpy().copy() for key, p in model.named_parameters()}
                self._since_fit = 0
            else:
                self._since_fit += 1
                model.eval()  # the conditioned GP as fit_gpytorch_mll leaves a fitted one
            kernel = model.covar_module
            lengthscale = getattr(kernel, "base_kernel", kernel).lengthscale.detach().reshape(-1).numpy()
            weights = lengthscale / lengthscale.mean()
            weights = weights / np.prod(weights) ** (1.0 / self.dim)
            lower = np.clip(center - 0.5 * self.length * weights, 0.0, 1.0)
            upper = np.clip(center + 0.5 * self.length * weights, 0.0, 1.0)
            if self.acq_candidates:
                cand = self._discrete_maximum(model, tY.max(), pending, lower, upper, q)
            else:
                acq = qLogExpectedImprovement(
                    model,
                    best_f=tY.max(),
                    X_pending=torch.as_tensor(pending, dtype=torch.double) if len(pending) else None,
                )
                cand, _ = optimize_acqf(
                    acq,
                    bounds=torch.as_tensor(np.stack([lower, upper]), dtype=torch.double),
                    q=q,
                    num_restarts=self.num_restarts,
                    raw_samples=self.raw_samples,
                )
        return np.clip(cand.detach().numpy().reshape(q, self.dim), 0.0, 1.0)

    def _discrete_maximum(self, model, best_f, pending: np.ndarray, lower: np.ndarray, upper: np.ndarray, q: int):
        """q of ``acq_candidates`` Sobol points in the box, each maximising qLogEI given the ones before it.

        With nothing pending, the first point maximises the analytic LogEI (the same quantity
        for one point, without Monte-Carlo samples), from one joint posterior over the N points:
        LogExpectedImprovement over N one-point batches would repeat the N+train covariance per
        batch (its marginals are the same numbers; an ask without a refit is ~30 % cheaper at N = 256).
        """
        import torch
        from botorch.acquisition.analytic import _log_ei_helper
        from botorch.acquisition.logei import qLogExpectedImprovement

        m = max(1, math.ceil(math.log2(self.acq_candidates)))
        pts = lower + (upper - lower) * self._sobol().random_base2(m)
        pts = torch.as_tensor(pts[: self.acq_candidates], dtype=torch.double)
        chosen: list = []
        with torch.no_grad():
            for _ in range(q):
                before = [torch.as_tensor(pending, dtype=torch.double)] + [c.unsqueeze(0) for c in chosen]
                x_pending = torch.cat(before) if sum(len(b) for b in before) else None
                if x_pending is None:  # botorch's LogExpectedImprovement.forward, on the joint marginals
                    post = model.posterior(pts)
                    mean = post.mean.squeeze(-1)
                    sigma = post.variance.clamp_min(1e-12).sqrt().squeeze(-1)
                    value = _log_ei_helper((mean - best_f) / sigma) + sigma.log()
                else:
                    value = qLogExpectedImprovement(model, best_f=best_f, X_pending=x_pending)(pts.unsqueeze(1))
                for c in chosen:
                    value[(pts == c).all(dim=1)] = -math.inf
                chosen.append(pts[int(torch.argmax(value))])
        return torch.stack(chosen)
