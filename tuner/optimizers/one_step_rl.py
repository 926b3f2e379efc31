"""The paper's one-step reinforcement-learning formulation, driven through ask/tell.

Section 'Reinforcement Learning' of the paper: an episode is one decision. The
agent observes a context s (fixed, or resampled at every reset), acts with the
whole gain vector a in the box, receives r = -J and the episode ends, so the
critics regress the reward and the actor becomes a learned proposal
distribution. :class:`OneStepEnv` is that gymnasium environment, with the action
box [-1, 1]^d mapped to the unit cube by x = (a + 1) / 2.

Driving stable-baselines3 by hand. ``model.learn`` wants to call ``env.step``
itself, which would need a worker thread blocked inside the environment until
the campaign tells a cost. Instead this module runs the steps of SB3's own
``OffPolicyAlgorithm.collect_rollouts`` / ``learn`` loop one at a time, in the
caller's thread: ``ask`` = ``_sample_action`` (random during ``learning_starts``,
then the policy, plus TD3's action noise); ``tell`` = ``env.step``, storing the
transition and the gradient steps that ``learn`` would run after it. There is no
thread to deadlock or shut down, and runs are deterministic: every SB3 call runs
in a private :class:`GlobalRngScope` (SB3 seeds and draws from the global
generators), with torch capped at ``torch_threads``. This uses SB3's
underscored methods; tests/test_optimizers_contract.py pins their behaviour.

Reward normalisation. Costs are 100s to 1000s and failure penalties jump by
1000, which would swamp the critics' regression and SAC's entropy balance.
Rewards are robust z-scores of the costs, r = -clip((J - median) / s, -5, 5),
s = 1.4826 MAD (a standard deviation for Gaussian data; the plain standard
deviation if the MAD is 0; 1 if that is 0 too), with median and MAD over all
costs told so far. At every tell the rewards of the whole replay buffer are
recomputed from the raw costs, so all transitions share one scale.

State. ``state_dict`` keeps the told (x, cost) pairs and the optimizer rebuilds
SB3 by replaying them: a fresh model from the same seed asks and is told each
pair again with the recorded action forced, which repeats every random draw and
gradient step. Restoring thus costs one gradient step per told evaluation
(tens of seconds at 3000 evaluations) instead of serialising torch objects.
"""
from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np

from tuner.optimizers.base import OptionError, Optimizer
from tuner.optimizers.generational import check_positive
from tuner.optimizers.global_rng import GlobalRngScope
from tuner.optimizers.torch_threads import check_threads, limited_threads

OBSERVATIONS = ("fixed", "resampled")
REWARD_CLIP = 5.0


def normalised_rewards(costs: np.ndarray) -> np.ndarray:
    """Rewards for costs (see module docstring): -clip(robust z-score, -5, 5)."""
    c = np.asarray(costs, dtype=float)
    med = np.median(c)
    scale = 1.4826 * np.median(np.abs(c - med))
    if not scale > 0.0:
        scale = float(np.std(c))
    if not scale > 0.0:
        scale = 1.0
    return -np.clip((c - med) / scale, -REWARD_CLIP, REWARD_CLIP)


def _make_env(dim: int, observation: str, fixed_obs: np.ndarray):
    import gymnasium as gym

    class OneStepEnv(gym.Env):
        """Horizon-one bandit: act with a gain vector in [-1, 1]^d, get the reward set for it, done."""

        metadata: dict = {"render_modes": []}

        def __init__(self) -> None:
            self.observation_space = gym.spaces.Box(-1.0, 1.0, (dim,), dtype=np.float32)
            self.action_space = gym.spaces.Box(-1.0, 1.0, (dim,), dtype=np.float32)
            self.reward = 0.0  # set by the optimizer from the told cost before each step

        def _observe(self) -> np.ndarray:
            if observation == "fixed":
                return fixed_obs.copy()
            return self.np_random.uniform(-1.0, 1.0, dim).astype(np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self._observe(), {}

        def step(self, action):
            return self._observe(), float(self.reward), True, False, {}

    return OneStepEnv()


class OneStepRLOptimizer(Optimizer):
    """Shared driver for SAC and TD3; subclasses build the SB3 model in ``_make_model``.

    One candidate at a time: the agent learns from each reward before acting
    again, so ``ask`` returns nothing while a candidate is pending.
    ``observation``: 'fixed' (the warm start, else the centre, as the context)
    or 'resampled' (uniform in the box at every reset).
    """

    def __init__(
        self,
        dim: int,
        seed: int,
        warm_start=None,
        *,
        # Keyword options, the shape every optimizer's constructor has (deliberate, see nsga2/mobo).
        learning_starts: int = 20,
        batch_size: int = 256,
        gradient_steps: int = 1,
        learning_rate: float = 3e-4,
        net_arch: list[int] | None = None,
        buffer_size: int = 100_000,
        observation: str = "fixed",
        torch_threads: int = 1,
        budget: int | None = None,
        infeasible_cost: float | None = None,
    ) -> None:
        super().__init__(dim, seed, warm_start, budget=budget, infeasible_cost=infeasible_cost)
        for option, value in (("learning_starts", learning_starts), ("gradient_steps", gradient_steps)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise OptionError(f"{self.name}: {option} must be a non-negative integer, got {value!r}")
        for option, value in (("batch_size", batch_size), ("buffer_size", buffer_size)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise OptionError(f"{self.name}: {option} must be a positive integer, got {value!r}")
        if observation not in OBSERVATIONS:
            raise OptionError(f"{self.name}: observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}")
        if net_arch is not None and (not isinstance(net_arch, (list, tuple)) or not all(isinstance(k, int) and k > 0 for k in net_arch)):
            raise OptionError(f"{self.name}: net_arch must be a list of positive layer widths, got {net_arch!r}")
        self.learning_starts = learning_starts
        self.torch_threads = check_threads(self.name, torch_threads)
        centre = np.zeros(self.dim) if self.warm_start is None else 2.0 * self.warm_start - 1.0
        self._sb3_options = {
            "learning_starts": learning_starts,
            "batch_size": batch_size,
            "gradient_steps": gradient_steps,
            "learning_rate": check_positive(self.name, "learning_rate", learning_rate),
            "buffer_size": buffer_size,
            "train_freq": 1,
            "policy_kwargs": {"net_arch": list(net_arch)} if net_arch is not None else None,
        }
        self._observation = observation
        self._fixed_obs = centre.astype(np.float32)
        self._costs: list[float] = []  # every told (penalised) cost, in order
        self._xs: list[np.ndarray] = []
        self._action: np.ndarray | None = None  # buffer action of the pending candidate, shape (1, dim)
        self._build()

    @abstractmethod
    def _make_model(self, env, seed: int, sb3_options: dict[str, Any]):
        """The SB3 model (SAC or TD3) on ``env``, seeded, with SB3 defaults otherwise."""

    def _build(self) -> None:
        from stable_baselines3.common.logger import Logger

        self._scope = GlobalRngScope(self.seed, use_torch=True)
        self._env = _make_env(self.dim, self._observation, self._fixed_obs)
        with self._scope.active(), limited_threads(self.torch_threads):
            model = self._make_model(self._env, self.seed, dict(self._sb3_options))
            model.set_logger(Logger(folder=None, output_formats=[]))  # SB3 would otherwise make a log folder
            model._setup_learn(total_timesteps=self.budget or 10**9, callback=None)
        self._model = model

    # -- one SB3 step, split at the evaluation ---------------------------------------------
    def _sample(self, forced: np.ndarray | None) -> np.ndarray:
        model = self._model
        with self._scope.active(), limited_threads(self.torch_threads):
            model.policy.set_training_mode(False)
            _, buffer_action = model._sample_action(model.learning_starts, model.action_noise, n_envs=1)
        if forced is not None:  # the draws above still happen, so replays repeat them
            buffer_action = (2.0 * forced - 1.0).astype(np.float32).reshape(1, self.dim)
        self._action = np.asarray(buffer_action, dtype=np.float32).reshape(1, self.dim)
        return np.clip((self._action[0].astype(float) + 1.0) / 2.0, 0.0, 1.0)

    def _learn(self, x: np.ndarray, cost: float) -> None:
        model = self._model
        self._costs.append(float(cost))
        self._xs.append(np.asarray(x, dtype=float).copy())
        rewards = normalised_rewards(np.asarray(self._costs))
        self._env.reward = rewards[-1]
        with self._scope.active(), limited_threads(self.torch_threads):
            new_obs, reward, dones, infos = model.env.step(self._action)
            model.num_timesteps += 1
            model._update_info_buffer(infos, dones)
            model._store_transition(model.replay_buffer, self._action, new_obs, reward, dones, infos)
            model._update_current_progress_remaining(model.num_timesteps, model._total_timesteps)
            model._on_step()
            model._episode_num += 1
            if model.action_noise is not None:
                model.action_noise.reset()
            self._rescale_buffer(rewards)
            if model.num_timesteps > model.learning_starts and model.gradient_steps > 0:
                model.train(batch_size=model.batch_size, gradient_steps=model.gradient_steps)
        self._action = None

    def _rescale_buffer(self, rewards: np.ndarray) -> None:
        buf = self._model.replay_buffer
        n = len(rewards)
        kept = np.arange(max(0, n - buf.buffer_size), n)  # transitions still in the ring buffer
        buf.rewards[kept % buf.buffer_size, 0] = rewards[kept]

    # -- Optimizer hooks ------------------------------------------------------------------------
    def _ask(self, n: int | None, first_id: int) -> np.ndarray:
        if self._model is None:
            raise RuntimeError(f"{self.name}: optimizer is closed")
        if self._pending:
            return np.empty((0, self.dim))
        forced = self.warm_start if (self.warm_start is not None and not self._costs) else None
        x = self._sample(forced)
        if forced is not None:
            x = forced.copy()
        return x[None, :]

    def tell(self, ids, costs) -> None:
        if self._model is None:  # before the base class takes the ids off the pending list
            raise RuntimeError(f"{self.name}: optimizer is closed")
        super().tell(ids, costs)

    def _tell(self, ids: np.ndarray, xs: np.ndarray, costs: np.ndarray) -> None:
        self._learn(xs[0], float(costs[0]))

    def _state(self) -> dict[str, Any]:
        return {"xs": np.array(self._xs).reshape(-1, self.dim), "costs": np.array(self._costs, dtype=float)}

    def _load_state(self, state: dict[str, Any]) -> None:
        for x, c in zip(np.asarray(state["xs"], dtype=float), np.asarray(state["costs"], dtype=float)):
            self._sample(forced=x)
            self._learn(x, float(c))
        for x in self._pending.values():  # the one candidate that was out when the state was taken
            self._sample(forced=np.asarray(x, dtype=float))

    def close(self) -> None:
        if self._model is not None:
            self._model.env.close()
            self._model = None
