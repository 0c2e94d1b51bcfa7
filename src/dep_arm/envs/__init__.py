"""Gymnasium environments whose action is C0 (needs ``pip install 'dep_arm[gym]'``).

Importing this package registers:

- ``dep_arm/Reach-v0`` (:class:`~.reach.ReachEnv`): one rollout per episode, reach a target;
  ``gym.make_vec('dep_arm/Reach-v0', num_envs=N)`` gives the natively batched
  :class:`~.vector.ReachVectorEnv` (the N rollouts in one SIMD kernel call);
- ``dep_arm/Circle-v0`` (:class:`~.circle.CircleEnv`): one rollout per episode, trace a circle;
- ``dep_arm/ReachSequence-v0`` (:class:`~.sequence.ReachSequenceEnv`): a new C0 every K DEP steps,
  the DEP state carrying on, through a sequence of targets.

Every environment takes ``arm`` (None: the paper's arm; a URDF path; an Arm) and the DEP parameters
as arguments; the observations are goal-conditioned Dicts (``observation``, ``achieved_goal``,
``desired_goal``) with a vectorised ``compute_reward``, as Gymnasium-Robotics' GoalEnv, for HER.
"""

from __future__ import annotations

try:
    import gymnasium as gym
except ImportError:  # the optional extra
    raise ImportError("dep_arm.envs needs gymnasium: pip install 'dep_arm[gym]'") from None

from dep_arm.envs.circle import CircleEnv
from dep_arm.envs.reach import ReachEnv
from dep_arm.envs.sequence import ReachSequenceEnv
from dep_arm.envs.vector import ReachVectorEnv

__all__ = ["CircleEnv", "ReachEnv", "ReachSequenceEnv", "ReachVectorEnv", "register"]

#: The registered ids and their entry points (an episode of Reach and Circle is one step, which
#: terminates it: no time limit).
ENVIRONMENTS = {
    "dep_arm/Reach-v0": dict(entry_point="dep_arm.envs.reach:ReachEnv",
                             vector_entry_point="dep_arm.envs.vector:ReachVectorEnv"),
    "dep_arm/Circle-v0": dict(entry_point="dep_arm.envs.circle:CircleEnv"),
    "dep_arm/ReachSequence-v0": dict(entry_point="dep_arm.envs.sequence:ReachSequenceEnv"),
}


def register() -> None:
    """Register the ids with gymnasium (done on import; again is harmless)."""
    for env_id, spec in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **spec)


register()
