"""The Gymnasium environments: the API checks, the reference rollout, the vector env as a loop of envs."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="dep_arm.envs needs gymnasium (pip install 'dep_arm[gym]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

import dep_arm.envs  # noqa: E402,F401  (registers the ids)
from dep_arm.dep import dep_step, initial_state  # noqa: E402
from dep_arm.envs import CircleEnv, ReachEnv, ReachSequenceEnv, ReachVectorEnv  # noqa: E402
from dep_arm.errors import ParameterError  # noqa: E402
from dep_arm.params import DepParams  # noqa: E402
from dep_arm.rollout import simulate  # noqa: E402
from dep_arm.search.search import make_circle_task, start_pose  # noqa: E402
from dep_arm.tasks import ReachTask  # noqa: E402

STEPS = 400


@pytest.mark.parametrize("make", [lambda: ReachEnv(steps=STEPS), lambda: ReachEnv(steps=STEPS, reward="sparse"),
                                  lambda: CircleEnv(steps=STEPS), lambda: ReachSequenceEnv(segment_steps=50)])
def test_every_environment_passes_gymnasiums_env_checker(make):
    check_env(make(), skip_render_check=True)  # warnings are errors in this suite


def test_the_ids_are_registered_and_make_vec_gives_the_batched_env():
    env = gym.make("dep_arm/Reach-v0", steps=STEPS)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"} and env.action_space.shape == (2, 2)
    _, reward, terminated, truncated, info = env.step(np.zeros((2, 2)) + 0.5)
    assert terminated and not truncated and reward == -info["distance"]
    assert isinstance(gym.make_vec("dep_arm/Reach-v0", num_envs=3, steps=STEPS), ReachVectorEnv)
    assert gym.make("dep_arm/Circle-v0", steps=STEPS).unwrapped.spec.id == "dep_arm/Circle-v0"
    assert isinstance(gym.make("dep_arm/ReachSequence-v0").unwrapped, ReachSequenceEnv)
    fixed = gym.make_vec("dep_arm/Reach-v0", num_envs=2, steps=STEPS, start=[0.6, 0.3])
    np.testing.assert_array_equal(fixed.reset(seed=1)[0]["observation"][:, :3], [[0.6, 0.3, 0.0]] * 2)


def test_a_reach_episode_is_the_reference_rollout(arm):
    env = ReachEnv(arm=arm, steps=3000)
    start, target = [0.6, 0.3, 0.0], [-0.5, 0.4, 0.0]
    q_start = start_pose(arm, start)
    x0 = env.problem.start(start)[1]
    hits = 0
    solution = [[0.6693521358538419, 0.36959300586022437], [-0.7073001684620976, 0.9226915803737938]]  # hit 148
    for C0 in [np.array(solution), *np.random.default_rng(7).uniform(-1, 1, size=(11, 2, 2))]:
        obs, _ = env.reset(options={"start": start, "target": target})
        obs, reward, _, _, info = env.step(C0)
        ref = simulate(arm, ReachTask(target=target), DepParams(), C0, x0, q_start, 3000)
        assert info["hit_step"] == (-1 if ref.hit_step is None else ref.hit_step)
        assert info["distance"] == pytest.approx(ref.best, abs=1e-12)  # FK: a few ulps from Pinocchio
        np.testing.assert_allclose(obs["achieved_goal"], ref.ee[info["best_step"]], atol=1e-12)
        assert reward == -info["distance"] == float(env.compute_reward(obs["achieved_goal"], obs["desired_goal"]))
        hits += info["is_success"]
        assert hits or info["hit_step"] == 148
    assert 0 < hits < 12  # both outcomes are tested


def test_compute_reward_is_vectorised_dense_or_sparse_and_her_relabelling_succeeds():
    env = ReachEnv(steps=STEPS, tolerance=0.1)
    a = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [0.05, 0.0, 0.0]])
    g = np.zeros((3, 3))
    np.testing.assert_array_equal(env.compute_reward(a, g, {}), [-0.0, -0.5, -0.05])
    sparse = ReachEnv(steps=STEPS, tolerance=0.1, reward="sparse")
    np.testing.assert_array_equal(sparse.compute_reward(a, g, {}), [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(sparse.compute_reward(a, a, {}), [0.0, 0.0, 0.0])  # its own achieved goal


def test_the_vector_env_equals_a_loop_of_single_envs_step_for_step():
    N = 5
    vec = gym.make_vec("dep_arm/Reach-v0", num_envs=N, steps=STEPS)
    loop = SyncVectorEnv([lambda: ReachEnv(steps=STEPS) for _ in range(N)], autoreset_mode=AutoresetMode.SAME_STEP)
    ov, _ = vec.reset(seed=11)
    ol, _ = loop.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(3):
        for key in ov:
            np.testing.assert_array_equal(ov[key], ol[key])
        actions = rng.uniform(-1, 1, size=(N, 2, 2))
        ov, rv, tv, uv, iv = vec.step(actions)
        ol, rl, tl, ul, il = loop.step(actions)
        np.testing.assert_array_equal(rv, rl)
        np.testing.assert_array_equal(tv, tl)
        np.testing.assert_array_equal(uv, ul)
        for i in range(N):
            for key in iv["final_obs"][i]:
                np.testing.assert_array_equal(iv["final_obs"][i][key], il["final_obs"][i][key])
        for key in il["final_info"]:
            np.testing.assert_array_equal(iv["final_info"][key], il["final_info"][key])
    assert rv.dtype == np.float64 and ov["observation"].shape == (N, 5)  # ee0 [m] and x0


def test_the_sequence_env_carries_the_dep_state_on_as_the_reference_stepper(arm):
    K = 300
    env = ReachSequenceEnv(arm=arm, n_targets=2, segment_steps=K, tolerance=0.02)
    start, targets = [0.6, 0.3, 0.0], [[-0.5, 0.4, 0.0], [0.2, -0.6, 0.0]]
    obs, _ = env.reset(options={"start": start, "targets": targets})
    x0 = env.problem.start(start)[1]
    state, goal, params = initial_state(x0, np.zeros((2, 2))), 0, DepParams()
    jr = env.problem.joints
    for C in np.random.default_rng(3).uniform(-1, 1, size=(6, 2, 2)):
        obs, reward, terminated, truncated, info = env.step(C)
        state = state._replace(C=C.copy())
        task = ReachTask(target=targets[goal], tolerance=0.02)
        hit = None
        for k in range(1, K + 1):  # the reference: DEP steps, the reach driver, Pinocchio FK
            state = dep_step(state, params)
            if np.linalg.norm(arm.fk(jr.centre + jr.half_range * state.x_next) - task.target) <= 0.02:
                hit = k
                break
        assert info["hit_step"] == (-1 if hit is None else hit) and info["t"] == state.t
        np.testing.assert_array_equal(obs["observation"][3:], np.concatenate([state.x_prev, state.x, state.x_next]))
        np.testing.assert_array_equal(info["C"], state.C)
        goal += hit is not None
        assert info["reached"] == goal and terminated == (goal == 2)
        if terminated or truncated:
            break


def test_a_circle_episode_scores_the_best_window(arm):
    # a solution of the circle protocol (docs/results/circle.csv, trial 0): the grid's C0, hit at step 816
    start, radius = [-0.37810392680406546, -0.19319240572503538, 0.0], 0.16465923133854998
    values = np.linspace(-1, 1, 8)
    C0 = np.array([[values[1], values[6]], [values[2], values[6]]])
    env = CircleEnv(arm=arm, steps=1500)
    env.reset(options={"start": start, "radius": radius})
    obs, reward, _, _, info = env.step(C0)
    q_start = start_pose(arm, start)
    task = make_circle_task(arm, q_start, radius)
    ref = simulate(arm, task, DepParams(), C0, env._x0, q_start, 1500)
    assert info["hit_step"] == ref.hit_step == 816
    assert reward == pytest.approx(-info["mse"], rel=1e-9) and reward == pytest.approx(-ref.best, rel=1e-9)
    assert obs["desired_goal"].tolist() == [radius, 0.0] and obs["achieved_goal"][1] >= 0


def test_bad_arguments_and_actions_are_refused():
    env = ReachEnv(steps=STEPS)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros((2, 2)))
    env.reset(seed=0)
    for action in (np.zeros((3, 3)), np.full((2, 2), np.nan)):
        with pytest.raises(ParameterError, match="action"):
            env.step(action)
    for kwargs, name in [(dict(reward="shaped"), "reward"), (dict(steps=0), "steps"), (dict(tolerance=-1), "tolerance"),
                         (dict(arm=3), "arm")]:
        with pytest.raises(ParameterError, match=name):
            ReachEnv(**kwargs)
    with pytest.raises(ParameterError, match="options"):
        env.reset(options={"goal": [0.1, 0.2]})
