"""``dep_arm/ReachSequence-v0``: a new C0 every K DEP steps, the DEP state carrying on, through a
sequence of targets.

Reset draws a start ee0 and ``n_targets`` targets (attainable, as ReachEnv's). DEP starts as the
search starts it (x^{-1} = x^0 = x^1 = x0, t = 0). Each step sets C to the action (the agent's C0 for
this segment) and runs DEP for at most ``segment_steps`` steps under the reach driver, keeping
x^{t-1}, x^t, x^{t+1} and t from the last segment (the C reset, if asked, still acts at t = 2). A
segment ends early at a hit (|ee − target| ≤ ε): that target is reached and the next one becomes
the goal, from the state at the hit. The episode terminates when the last target is reached, and
is truncated after ``max_segments`` steps.

Goal-conditioned: ``observation`` is the end effector now [m] and the DEP state (x^{t-1}, x^t,
x^{t+1}); ``desired_goal`` the target in effect for the next action; ``achieved_goal`` the last
segment's closest point to its target (ee now, after a reset). The reward is
``compute_reward(achieved_goal, goal of that segment)`` (ReachEnv's): dense −distance [m] or sparse.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dep_arm.envs.problem import ReachProblem, check_reward, check_steps
from dep_arm.envs.reach import reach_reward
from dep_arm.errors import ParameterError

#: Default DEP steps per action [steps]: most reach hits of the paper's protocol come before step 1,000.
DEFAULT_SEGMENT = 1000


class ReachSequenceEnv(gym.Env):
    """Reach a sequence of targets, choosing C every ``segment_steps`` DEP steps.

    Args:
        arm, ee_frame, tolerance, reward, tau, kappa, rho, h, c_reset: as ReachEnv.
        n_targets: targets per episode, ≥ 1.
        segment_steps: K, DEP steps per action at most [steps].
        max_segments: actions before truncation (default 10 per target).
    """

    metadata = {"render_modes": []}

    def __init__(self, arm=None, ee_frame=None, n_targets=3, segment_steps=DEFAULT_SEGMENT, max_segments=None,
                 tolerance=0.01, reward="dense", tau=None, kappa=None, rho=None, h=None, c_reset=False,
                 render_mode=None):
        if render_mode is not None:
            raise ParameterError("render_mode", render_mode, "must be None")
        self.problem = ReachProblem.build(arm, ee_frame, tolerance, tau, kappa, rho, h, c_reset)
        self.n_targets = check_steps("n_targets", n_targets)
        self.segment_steps = check_steps("segment_steps", segment_steps)
        self.max_segments = check_steps("max_segments", 10 * self.n_targets if max_segments is None else max_segments)
        self.reward_kind = check_reward(reward)
        self.render_mode = None
        n = self.problem.n
        low, high = self.problem.position_bounds()
        self.action_space = spaces.Box(-1.0, 1.0, (n, n), dtype=np.float64)
        # x = tanh(·) and x0 = driver⁻¹(θ0) both lie in [-1, 1].
        state = spaces.Box(np.concatenate([low, -np.ones(3 * n)]), np.concatenate([high, np.ones(3 * n)]),
                           dtype=np.float64)
        box = spaces.Box(low, high, dtype=np.float64)
        self.observation_space = spaces.Dict({"observation": state, "achieved_goal": box, "desired_goal": box})
        self._state = None

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        return reach_reward(achieved_goal, desired_goal, self.problem.tolerance, self.reward_kind)

    def _obs(self, achieved) -> dict:
        x_prev, x, x_next, _, _ = self._state
        return {"observation": np.concatenate([self._ee, x_prev, x, x_next]),
                "achieved_goal": np.array(achieved, dtype=np.float64),
                "desired_goal": self._targets[min(self._reached, self.n_targets - 1)].copy()}

    def reset(self, *, seed=None, options=None):
        """``options`` may fix ``start`` [m] and ``targets`` (a list of positions [m])."""
        from dep_arm.tasks import as_point

        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start", "targets"}
        if unknown:
            raise ParameterError("options", sorted(unknown), "may hold only start and targets")
        if "start" in options:
            start = as_point(options["start"], "start")
            _, x0 = self.problem.start(start)
        else:
            start, _, x0 = self.problem.random_start(self.np_random)
        if "targets" in options:
            targets = [as_point(g, "target") for g in options["targets"]]
            if len(targets) != self.n_targets:
                raise ParameterError("targets", len(targets), f"must be {self.n_targets} positions (n_targets)")
            for g in targets:
                self.problem.arm.check_reachable(g)
        else:
            targets = [self.problem.random_position(self.np_random) for _ in range(self.n_targets)]
        self._targets = np.array(targets)
        self._state = (x0.copy(), x0.copy(), x0.copy(), None, 0)
        self._ee = np.array(start, dtype=np.float64)
        self._reached = 0
        self._segments = 0
        return self._obs(self._ee), {"reached": 0, "t": 0}

    def step(self, action):
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._reached >= self.n_targets or self._segments >= self.max_segments:
            raise gym.error.ResetNeeded("the episode has ended: call reset()")
        C = self.problem.check_action(action)
        x_prev, x, x_next, _, t = self._state
        goal = self._targets[self._reached].copy()
        out = self.problem.segments(x_prev[None], x[None], x_next[None], C[None], np.array([float(t)]), goal[None],
                                    self.segment_steps, cycles=False)
        ran = int(out["steps_run"][0])
        self._state = (out["x_prev"][0], out["x"][0], out["x_next"][0], out["C"][0], t + ran)
        self._ee = out["ee"][0].copy()
        self._segments += 1
        hit = int(out["hit_step"][0])
        achieved = out["ee_best"][0]
        reward = float(self.compute_reward(achieved, goal))
        if hit >= 0:
            self._reached += 1
        terminated = self._reached >= self.n_targets
        truncated = not terminated and self._segments >= self.max_segments
        info = {"is_success": hit >= 0, "hit_step": hit, "distance": float(out["best"][0]), "reached": self._reached,
                "t": t + ran, "C": out["C"][0].copy()}
        return self._obs(achieved), reward, terminated, truncated, info
