"""``dep_arm/Reach-v0``: choose C0, and DEP reaches (or misses) the target — a contextual bandit.

One episode is one rollout of the search (paper §2.4): reset draws a start ee0 and a target (or
takes them from ``options``); the one action is C0; the step rolls DEP out from x0 for ``steps``
DEP steps under the reach driver (eq 11), stopping at the first step t ≥ 1 with |ee_t − target| ≤ ε,
and the episode terminates. The rollout is the SIMD engine's (:mod:`dep_arm.envs._kernel`): its hit
step is the search kernel's, and the reference stepper's (tested).

Goal-conditioned, as Gymnasium-Robotics' GoalEnv: the observation is a Dict of ``observation``
(the context: the start ee0 [m] and DEP's x0), ``desired_goal`` (the target [m]) and
``achieved_goal`` (after the step, the rollout's closest point to the target [m]; before it, ee0). The reward is
``compute_reward(achieved_goal, desired_goal, info)``: dense, −|achieved − desired| [m], which for
the episode's own target is −(the rollout's least distance); sparse, 0 within ε and −1 otherwise.
Relabelled with its own achieved goal (HER), a rollout scores 0 — true, since it passed through it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dep_arm.envs.problem import ReachProblem, check_reward, check_steps, default_steps, distance
from dep_arm.errors import ParameterError


def goal_space(problem) -> spaces.Dict:
    """observation (ee0 [m], x0), achieved and desired goals [m]."""
    box = spaces.Box(*problem.position_bounds(), dtype=np.float64)
    context = spaces.Box(*problem.context_bounds(), dtype=np.float64)
    return spaces.Dict({"observation": context, "achieved_goal": box, "desired_goal": box})


def reach_reward(achieved_goal, desired_goal, tolerance: float, kind: str) -> np.ndarray:
    """Dense −|a − g| [m] or sparse −(|a − g| > ε), over the last axis (vectorised)."""
    d = distance(achieved_goal, desired_goal)
    return -d if kind == "dense" else -(d > tolerance).astype(np.float64)


def episode_info(hit_step: int, best: float, best_step: int) -> dict:
    """A rollout's info: success, hit step (-1: none) [steps], least distance [m] and its step."""
    return {"is_success": bool(hit_step >= 0), "hit_step": int(hit_step), "distance": float(best),
            "best_step": int(best_step)}


class ReachEnv(gym.Env):
    """Reach with C0 as the action (a contextual bandit: one step per episode).

    Args:
        arm: None (the paper's 2-joint arm), a URDF path, or an Arm; ee_frame: its end effector.
        steps: the rollout's length [DEP steps] (default: the search's 20,000).
        tolerance: ε [m] (paper: 0.01).
        reward: "dense" (−distance [m]) or "sparse" (0 / −1).
        tau, kappa, rho, h, c_reset: DEP parameters (default: :class:`~dep_arm.params.DepParams`).
        start: a fixed start ee0 for every episode [m] (None: drawn at each reset).
    """

    metadata = {"render_modes": []}

    def __init__(self, arm=None, ee_frame=None, steps=None, tolerance=0.01, reward="dense", tau=None, kappa=None,
                 rho=None, h=None, c_reset=False, start=None, render_mode=None):
        if render_mode is not None:
            raise ParameterError("render_mode", render_mode, "must be None: open a search's recording to see a rollout")
        self.problem = ReachProblem.build(arm, ee_frame, tolerance, tau, kappa, rho, h, c_reset)
        self.fixed_start = self.problem.fixed_start(start)
        self.steps = check_steps("steps", default_steps() if steps is None else steps)
        self.reward_kind = check_reward(reward)
        self.render_mode = None
        n = self.problem.n
        self.action_space = spaces.Box(-1.0, 1.0, (n, n), dtype=np.float64)
        self.observation_space = goal_space(self.problem)
        self._start = self._target = self._x0 = None

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The reward of reaching ``achieved_goal`` when ``desired_goal`` was asked (…, 3) [m] → (…)."""
        return reach_reward(achieved_goal, desired_goal, self.problem.tolerance, self.reward_kind)

    def _obs(self, achieved) -> dict:
        return {"observation": np.concatenate([self._start, self._x0]),
                "achieved_goal": np.array(achieved, dtype=np.float64), "desired_goal": self._target.copy()}

    def reset(self, *, seed=None, options=None):
        """A new context: ``options`` may fix ``start`` and ``target`` (2 or 3 coordinates [m]);
        otherwise they are drawn from ``self.np_random``, attainable by construction."""
        from dep_arm.tasks import as_point

        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start", "target"}
        if unknown:
            raise ParameterError("options", sorted(unknown), "may hold only start and target")
        if "start" in options:
            self._start = as_point(options["start"], "start")
            _, self._x0 = self.problem.start(self._start)
        elif self.fixed_start is not None:
            self._start, _, self._x0 = self.fixed_start
        else:
            self._start, _, self._x0 = self.problem.random_start(self.np_random)
        if "target" in options:
            self._target = as_point(options["target"], "target")
            self.problem.arm.check_reachable(self._target)
        else:
            self._target = self.problem.random_position(self.np_random)
        return self._obs(self._start), {}

    def step(self, action):
        if self._x0 is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        C0 = self.problem.check_action(action)
        x0 = self._x0[None, :]
        out = self.problem.segments(x0, x0, x0, C0[None], np.zeros(1), self._target[None], self.steps, cycles=True)
        info = episode_info(out["hit_step"][0], out["best"][0], out["best_step"][0])
        obs = self._obs(out["ee_best"][0])
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"]))
        return obs, reward, True, False, info
