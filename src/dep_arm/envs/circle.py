"""``dep_arm/Circle-v0``: choose C0, and DEP traces (or fails to trace) a circle of a given radius.

One episode is one rollout of the circle search (paper §2.4, eq 12): reset draws a start ee0 and
a radius r the circle driver can trace from it (or takes them from ``options``); the one action is
C0; the step rolls DEP out (:func:`dep_arm.engine.trajectory.replay`, bit for bit the reference's
DEP states and hit step) and the episode terminates. Success: the first step t ≥ T whose window of
the last T steps has a mean squared radius error below ε [m²].

Goal-conditioned. A window's mean squared error about r is (ρ̄ − r)² + s², with ρ̄ the mean and s the
RMS deviation of the radial distances ρ in it, so the goal space is (radius, spread) [m]: the
desired goal is (r, 0); the achieved goal is (ρ̄, s) of the rollout's best window, and
``compute_reward`` is −((a₀ − g₀)² + (a₁ − g₁)²): for the episode's own goal, −(the best window's
mean squared radius error), to rounding (the kernel sums its window as a running sum). A rollout
with no window scored (DEP at rest, eq 12 degenerate) achieves (0, the largest spread).
The observation is the start ee0 [m] and DEP's x0; ``info["is_success"]`` is the search's verdict.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dep_arm.envs.problem import ReachProblem, check_reward, check_steps, default_steps
from dep_arm.errors import ParameterError
from dep_arm.experiments.protocols import RADIUS_MARGIN


def circle_reward(achieved_goal, desired_goal, tolerance: float, kind: str) -> np.ndarray:
    """Dense −((ρ̄ − r)² + (s − s*)²) [m²] or sparse −(that ≥ ε), over the last axis (…, 2)."""
    a, g = np.asarray(achieved_goal, dtype=np.float64), np.asarray(desired_goal, dtype=np.float64)
    d0, d1 = a[..., 0] - g[..., 0], a[..., 1] - g[..., 1]
    error = d0 * d0 + d1 * d1
    return -error if kind == "dense" else -(error >= tolerance).astype(np.float64)


class CircleEnv(gym.Env):
    """Circle with C0 as the action (a contextual bandit: one step per episode).

    Args:
        arm, ee_frame, steps, reward, tau, kappa, rho, h, c_reset: as ReachEnv.
        tolerance: ε [m²] on the window's mean squared radius error (paper: 0.01).
        omega: joint 1's speed [rad/step] (default the driver's, 2π/100); degenerate: "miss" or "hold".
    """

    metadata = {"render_modes": []}

    def __init__(self, arm=None, ee_frame=None, steps=None, tolerance=0.01, reward="dense", omega=None,
                 degenerate="miss", tau=None, kappa=None, rho=None, h=None, c_reset=False, render_mode=None):
        if render_mode is not None:
            raise ParameterError("render_mode", render_mode, "must be None: open a search's recording to see a rollout")
        self.problem = ReachProblem.build(arm, ee_frame, 1.0, tau, kappa, rho, h, c_reset)
        if self.problem.n < 2:
            raise ParameterError("arm", self.problem.arm.urdf_path.name, "needs at least two joints for eq 12")
        self.tolerance, self.omega, self.degenerate = tolerance, omega, degenerate
        self.steps = check_steps("steps", default_steps() if steps is None else steps)
        self.reward_kind = check_reward(reward)
        self.render_mode = None
        n = self.problem.n
        self.spread_max = float(self.problem.arm.reach_range[1]) * 2
        self.action_space = spaces.Box(-1.0, 1.0, (n, n), dtype=np.float64)
        goal = spaces.Box(np.zeros(2), np.full(2, self.spread_max), dtype=np.float64)
        self.observation_space = spaces.Dict({"observation": spaces.Box(*self.problem.context_bounds(),
                                                                        dtype=np.float64),
                                              "achieved_goal": goal, "desired_goal": goal})
        self._task = None

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The reward of achieving (ρ̄, s) when (r, s*) was asked, (…, 2) [m] → (…)."""
        return circle_reward(achieved_goal, desired_goal, self._tolerance(), self.reward_kind)

    def _tolerance(self) -> float:
        return self._task.tolerance if self._task is not None else float(self.tolerance)

    def _make_task(self, radius):
        from dep_arm.search.search import make_circle_task

        return make_circle_task(self.problem.arm, self._q_start, radius, self.omega, self.tolerance, self.degenerate)

    def _obs(self, achieved) -> dict:
        return {"observation": np.concatenate([self._start, self._x0]),
                "achieved_goal": np.array(achieved, dtype=np.float64),
                "desired_goal": np.array([self._task.radius, 0.0])}

    def reset(self, *, seed=None, options=None):
        """A new context: ``options`` may fix ``start`` [m] and ``radius`` [m]; otherwise the start is
        drawn attainable and the radius uniform within what the driver can trace from it (shrunk
        by the protocols' margin at both ends)."""
        from dep_arm.search.search import circle_radius_range
        from dep_arm.tasks import as_point

        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start", "radius"}
        if unknown:
            raise ParameterError("options", sorted(unknown), "may hold only start and radius")
        if "start" in options:
            self._start = as_point(options["start"], "start")
            self._q_start, self._x0 = self.problem.start(self._start)
        else:
            self._start, self._q_start, self._x0 = self.problem.random_start(self.np_random)
        if "radius" in options:
            radius = options["radius"]
        else:
            origin, direction = self.problem.arm.base_axis
            low, high = circle_radius_range(self.problem.arm, self._q_start, origin, direction)
            span = high - low
            radius = float(self.np_random.uniform(low + RADIUS_MARGIN * span, high - RADIUS_MARGIN * span))
        self._task = self._make_task(radius)
        return self._obs([0.0, self.spread_max]), {}

    def _achieved(self, trajectory) -> np.ndarray:
        """(ρ̄, s) of the best window of a replay kept at every step [m]."""
        from dep_arm.numerics.fixed_order import window_means

        t = int(trajectory.best_step[0])
        T = self._task.rotation_steps
        if not math.isfinite(float(trajectory.best[0])) or t < T:
            return np.array([0.0, self.spread_max])
        radial = self._task.radial_distance(trajectory.ee[0, t - T + 1:t + 1])
        mean = float(window_means(radial, T)[0])
        spread = math.sqrt(float(window_means((radial - mean) ** 2, T)[0]))
        return np.array([mean, spread])

    def step(self, action):
        from dep_arm.engine.trajectory import replay

        if self._task is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        C0 = self.problem.check_action(action)
        trajectory = replay(self.problem.arm, self._task, self.problem.params, C0[None], self._x0[None],
                            q_start=self._q_start, steps=self.steps, every=1, until="decided")
        obs = self._obs(self._achieved(trajectory))
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"]))
        hit = int(trajectory.hit_step[0])
        info = {"is_success": hit >= 0, "hit_step": hit, "mse": float(trajectory.best[0]),
                "best_step": int(trajectory.best_step[0])}
        return obs, reward, True, False, info
