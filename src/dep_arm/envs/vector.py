"""``gym.make_vec('dep_arm/Reach-v0', num_envs=N)``: N reach episodes per step, in one SIMD kernel call.

Natively batched: the N rollouts of a step are the lanes of :mod:`dep_arm.envs._kernel`, each with its
own start state and target (blocks of 64 lanes, one per thread). Sub-environment i is, step for step,
``ReachEnv`` reset with seed ``seed + i`` (gymnasium's SyncVectorEnv convention) and reset again
after each episode without a seed: same contexts, observations, rewards and infos (tested).

Every episode is one step, so the autoreset is SAME_STEP: ``step`` returns the next episode's first
observation, and the finished episode's in ``info["final_obs"]`` (with its info in
``info["final_info"]``), as gymnasium's vector envs do in that mode.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from dep_arm.envs.problem import ReachProblem, check_reward, check_steps, default_steps
from dep_arm.envs.reach import episode_info, goal_space, reach_reward
from dep_arm.errors import ParameterError


class ReachVectorEnv(gym.vector.VectorEnv):
    """N reach bandits (``ReachEnv``), their rollouts in one batched kernel call per step.

    Args:
        num_envs: N ≥ 1; the other arguments are ReachEnv's (``max_episode_steps`` is accepted
            and must be 1 or None: an episode is one step).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int, arm=None, ee_frame=None, steps=None, tolerance=0.01, reward="dense", tau=None,
                 kappa=None, rho=None, h=None, c_reset=False, start=None, render_mode=None, max_episode_steps=None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ParameterError("num_envs", num_envs, "must be a whole number ≥ 1")
        if render_mode is not None:
            raise ParameterError("render_mode", render_mode, "must be None")
        if max_episode_steps not in (None, 1):
            raise ParameterError("max_episode_steps", max_episode_steps, "must be 1 or None: an episode is one step")
        self.problem = ReachProblem.build(arm, ee_frame, tolerance, tau, kappa, rho, h, c_reset)
        self.fixed_start = self.problem.fixed_start(start)
        self.steps = check_steps("steps", default_steps() if steps is None else steps)
        self.reward_kind = check_reward(reward)
        self.num_envs = int(num_envs)
        self.render_mode = None
        n = self.problem.n
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (n, n), dtype=np.float64)
        self.single_observation_space = goal_space(self.problem)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._starts = self._targets = self._x0 = None

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        return reach_reward(achieved_goal, desired_goal, self.problem.tolerance, self.reward_kind)

    def _new_context(self, i: int) -> None:
        start, _, x0 = self.fixed_start or self.problem.random_start(self._rngs[i])
        self._starts[i], self._x0[i] = start, x0
        self._targets[i] = self.problem.random_position(self._rngs[i])

    def _obs(self, achieved) -> dict:
        return {"observation": np.concatenate([self._starts, self._x0], axis=1),
                "achieved_goal": np.array(achieved, dtype=np.float64),
                "desired_goal": self._targets.copy()}

    def reset(self, *, seed=None, options=None):
        """Seeds sub-environment i with ``seed + i`` (a list: one seed each); ``options`` is not
        supported (use ReachEnv for chosen starts and targets)."""
        if options:
            raise ParameterError("options", options, "is not supported by the vector env; reset ReachEnv with options")
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ParameterError("seed", seed, f"must be one whole number or {self.num_envs} of them")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        n = self.problem.n
        self._starts, self._targets, self._x0 = np.empty((self.num_envs, 3)), np.empty((self.num_envs, 3)), \
            np.empty((self.num_envs, n))
        for i in range(self.num_envs):
            self._new_context(i)
        return self._obs(self._starts), {}

    def step(self, actions):
        if self._x0 is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        n, N = self.problem.n, self.num_envs
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (N, n, n):
            raise ParameterError("actions", actions.shape, f"must have shape ({N}, {n}, {n})")
        C0s = np.stack([self.problem.check_action(a) for a in actions])
        out = self.problem.segments(self._x0, self._x0, self._x0, C0s, np.zeros(N), self._targets, self.steps,
                                    cycles=True)
        final_obs = self._obs(out["ee_best"])
        rewards = self.compute_reward(final_obs["achieved_goal"], final_obs["desired_goal"])
        infos = [episode_info(out["hit_step"][i], out["best"][i], out["best_step"][i]) for i in range(N)]
        final_info = {key: np.array([d[key] for d in infos]) for key in infos[0]}
        final_info.update({f"_{key}": np.ones(N, dtype=bool) for key in infos[0]})
        every = np.ones(N, dtype=bool)
        info = {"final_obs": np.empty(N, dtype=object), "_final_obs": every, "final_info": final_info,
                "_final_info": every.copy()}  # SyncVectorEnv's layout in SAME_STEP mode
        for i in range(N):
            info["final_obs"][i] = {key: value[i].copy() for key, value in final_obs.items()}
        for i in range(N):
            self._new_context(i)
        terminated = np.ones(N, dtype=bool)
        return self._obs(self._starts), rewards, terminated, np.zeros(N, dtype=bool), info
