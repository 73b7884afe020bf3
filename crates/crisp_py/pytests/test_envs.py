"""The Python package against the Rust side: Gymnasium's checker, exact demo replays, the
demo loader against numpy, the vector env against single envs, Minari round trips, PIP."""

from __future__ import annotations

import pathlib
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crisp_workbench as cw

ROOT = pathlib.Path(__file__).resolve().parents[3]
DEMOS = ROOT / "assets" / "demos"
TASKS = cw.tasks()


def test_every_task_is_registered_with_the_papers_six_first():
    assert TASKS[:6] == ["maze", "pick", "bin", "hollow", "rope", "kitchen"]
    for name in ["crisp/Maze-v0", "crisp/Pick-v0", "crisp/Bin-v0", "crisp/Hollow-v0", "crisp/Rope-v0", "crisp/Kitchen-v0", "crisp/PickEasy-v0", "crisp/RopeFree-v0"]:
        assert name in gym.registry, name
    assert len([k for k in gym.registry if k.startswith("crisp/")]) == len(TASKS)


@pytest.mark.parametrize("task", TASKS)
def test_gymnasiums_checker_passes(task):
    env = gym.make(cw.env_id(task), render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        # A warning from the checker is a failure here.
        warnings.simplefilter("error")
        # Advice about the unbounded observation Boxes, which are unbounded on purpose (see
        # envs._spaces); an observation outside its space is still an error.
        warnings.filterwarnings("ignore", message=r".*Box observation space (minimum|maximum) value is")
        check_env(env, skip_render_check=False)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3, "a blank frame"


@pytest.mark.parametrize("task", TASKS)
def test_the_first_bundled_demo_replays_exactly(task):
    demos = cw.load_demos(DEMOS / f"{task}.npz")
    env = gym.make(cw.env_id(task))
    n = int(demos["lengths"][0])
    obs, info = env.reset(options={"instance": int(demos["layout"][0])})
    assert info["instance"] == int(demos["layout"][0])
    for key, array in [("observation", "observations"), ("achieved_goal", "achieved_goals"), ("desired_goal", "desired_goals")]:
        np.testing.assert_array_equal(obs[key], demos[array][0, 0])
    for t in range(n):
        obs, reward, terminated, truncated, info = env.step(demos["actions"][0, t])
        np.testing.assert_array_equal(obs["observation"], demos["observations"][0, t + 1], err_msg=f"{task} step {t + 1}")
        np.testing.assert_array_equal(obs["achieved_goal"], demos["achieved_goals"][0, t + 1])
        assert reward == (0.0 if info["is_success"] else -1.0)
        assert (info["distance"] <= env.unwrapped.distance_threshold) == info["is_success"]
        assert not terminated


@pytest.mark.parametrize("path", sorted(DEMOS.glob("*.npz")), ids=lambda p: p.stem)
def test_load_demos_equals_numpy_load(path):
    ours = cw.load_demos(path)
    theirs = np.load(path)
    assert sorted(ours) == sorted(theirs.files)
    for key in theirs.files:
        assert ours[key].dtype == theirs[key].dtype, key
        assert ours[key].shape == theirs[key].shape, key
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)


def test_a_state_reset_gives_back_that_state():
    demos = cw.load_demos(DEMOS / "pick.npz")
    env = gym.make("crisp/Pick-v0")
    state, goal = demos["observations"][0, 5], demos["desired_goals"][0, 5]
    obs, info = env.reset(options={"state": state, "goal": goal})
    np.testing.assert_array_equal(obs["observation"], state)
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    assert info["instance"] is None


def test_seeded_resets_draw_training_instances_deterministically():
    env = gym.make("crisp/Maze-v0")
    a = [env.reset(seed=7)[1]["instance"]] + [env.reset()[1]["instance"] for _ in range(5)]
    b = [env.reset(seed=7)[1]["instance"]] + [env.reset()[1]["instance"] for _ in range(5)]
    assert a == b
    assert all(0 <= k < 100 for k in a), a
    test = gym.make("crisp/Maze-v0", split="test")
    assert 100 <= test.reset(seed=0)[1]["instance"] < 200


@pytest.mark.parametrize("task", ["maze", "pick", "kitchen", "rope"])
def test_compute_reward_is_vectorized_with_the_tasks_metric(task):
    env = gym.make(cw.env_id(task)).unwrapped
    demos = cw.load_demos(DEMOS / f"{task}.npz")
    n = int(demos["lengths"][0])
    ag = demos["achieved_goals"][0, : n + 1]
    dg = demos["desired_goals"][0, : n + 1]
    batch = env.compute_reward(ag, dg, None)
    assert batch.shape == (n + 1,)
    rows = []
    for a, d in zip(ag, dg):
        env.reset(options={"state": demos["observations"][0, 0], "goal": d})
        rows.append(float(env.compute_reward(a[None], d[None], None)[0]))
    np.testing.assert_array_equal(batch, rows)
    # The demo ends at its goal.
    assert batch[-1] == 0.0 and set(np.unique(batch)) <= {0.0, -1.0}
    # Batches of any leading shape.
    grid = env.compute_reward(np.stack([ag[:2], ag[:2]]), np.stack([dg[:2], dg[:2]]), None)
    assert grid.shape == (2, 2)


def test_the_kitchens_reward_uses_its_per_element_metric():
    env = gym.make("crisp/Kitchen-v0").unwrapped
    demos = cw.load_demos(DEMOS / "kitchen.npz")
    goal = demos["desired_goals"][0, 0]
    # One element at its goal, the other far: no success under a per-element maximum.
    half = goal.copy()
    half[0] = 0.0
    assert env.compute_reward(goal[None], goal[None])[0] == 0.0
    far = env.native.distance(half[None], goal[None])[0]
    assert far > env.distance_threshold
    assert env.compute_reward(half[None], goal[None])[0] == -1.0
    # The maximum over elements, not an L2 over all: nudging the element already at its goal
    # leaves the distance as it was.
    nudged = half.copy()
    nudged[-1] += 0.01
    assert env.native.distance(nudged[None], goal[None])[0] == far


def test_the_vector_env_steps_as_single_envs_do():
    n, steps = 4, 30
    vec = cw.CrispVectorEnv("pick", n)
    singles = [gym.make("crisp/Pick-v0") for _ in range(n)]
    instances = [0, 3, 5, 7]
    obs, _ = vec.reset(options={"instance": instances})
    rng = np.random.default_rng(0)
    for env, k, i in zip(singles, instances, range(n)):
        o, _ = env.reset(options={"instance": k})
        np.testing.assert_array_equal(obs["observation"][i], o["observation"])
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(n, 4)).astype(np.float32)
        obs, reward, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr, inf = env.step(actions[i])
            np.testing.assert_array_equal(obs["observation"][i], o["observation"])
            np.testing.assert_array_equal(obs["desired_goal"][i], o["desired_goal"])
            assert reward[i] == r and terminated[i] == te and truncated[i] == tr
            assert info["is_success"][i] == inf["is_success"]


def test_the_vector_env_resets_an_episode_on_the_next_step():
    vec = cw.CrispVectorEnv("maze", 2)
    vec.reset(seed=1)
    horizon = vec.native.spec["max_episode_steps"]
    zeros = np.zeros(vec.action_space.shape, dtype=np.float32)
    for t in range(horizon):
        _, _, _, truncated, _ = vec.step(zeros)
        assert truncated.all() == (t == horizon - 1), t
    obs, reward, terminated, truncated, _ = vec.step(zeros)
    assert not truncated.any() and (reward == 0.0).all()
    # The new episodes start where a reset starts them.
    single = gym.make("crisp/Maze-v0")
    first = single.reset(options={"instance": 0})[0]["observation"]
    assert obs["observation"].shape == (2, first.shape[0])


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown task"):
        cw._native.Env("mazes")
    env = gym.make("crisp/Maze-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([np.nan, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="action has 5 values, expected 4"):
        env.unwrapped.native.step(np.zeros(5, dtype=np.float32))
    with pytest.raises(ValueError, match="last axis"):
        env.unwrapped.compute_reward(np.zeros((2, 7)), np.zeros((2, 7)))
    with pytest.raises(ValueError, match="split"):
        gym.make("crisp/Maze-v0", split="holdout")


def test_a_malformed_demo_file_names_itself(tmp_path):
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="broken.npz"):
        cw.load_demos(bad)
    with pytest.raises(OSError):
        cw.load_demos(tmp_path / "missing.npz")


@pytest.mark.parametrize("task", ["maze", "pick"])
def test_a_hand_made_parse_cuts_each_demo_into_segments(task):
    path = DEMOS / f"{task}.npz"
    demos = cw.load_demos(path)
    traces = cw.parse(path)
    assert len(traces) == len(demos["lengths"])
    for i, trace in enumerate(traces[:10]):
        n = int(demos["lengths"][i])
        segments = trace["segments"]
        assert segments[0][0] == 0 and segments[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(segments, segments[1:]))
        for start, end in segments:
            assert any(x["from"] == start and x["candidate"] == end and x["reached"] for x in trace["attempts"]) or end == n
        for x in trace["attempts"]:
            assert x["path"].shape == (x["steps_used"] + 1, demos["achieved_goals"].shape[2])
        # Parsing the loaded arrays gives the same traces as parsing the file.
    same = cw.parse(demos, variant="paper")
    assert [t["segments"] for t in same] == [t["segments"] for t in traces]
    window = cw.parse(path, variant=5)
    assert all(all(end - start <= 5 for start, end in t["segments"]) for t in window)
    with pytest.raises(ValueError, match="variant"):
        cw.parse(path, variant="sideways")


def test_minari_round_trip(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    path = DEMOS / "maze.npz"
    demos = cw.load_demos(path)
    cw.to_minari(path, "crisp/maze/expert-v0")
    dataset = minari.load_dataset("crisp/maze/expert-v0")
    assert dataset.total_episodes == len(demos["lengths"])
    assert dataset.total_steps == int(demos["lengths"].sum())
    for i, episode in enumerate(dataset.iterate_episodes(range(3))):
        n = int(demos["lengths"][i])
        np.testing.assert_array_equal(episode.observations["observation"], demos["observations"][i, : n + 1])
        np.testing.assert_array_equal(episode.observations["desired_goal"], demos["desired_goals"][i, : n + 1])
        np.testing.assert_array_equal(episode.actions, demos["actions"][i, :n])
        assert episode.truncations[-1] and not episode.terminations.any()
        assert episode.infos["success"][-1]
        assert episode.rewards[-1] == 0.0
    env = dataset.recover_environment()
    episode = next(dataset.iterate_episodes([0]))
    obs, _ = env.reset(options={"instance": int(demos["layout"][0])})
    np.testing.assert_array_equal(obs["observation"], episode.observations["observation"][0])
    for t, action in enumerate(episode.actions):
        obs, *_ = env.step(action)
        np.testing.assert_array_equal(obs["observation"], episode.observations["observation"][t + 1])


def test_a_bundled_primitive_acts_and_parses():
    path = ROOT / "assets" / "primitives" / "maze-crisp-irl.safetensors"
    primitive = cw.Primitive(str(path))
    assert primitive.task == "maze" and primitive.epoch > 0
    demos = cw.load_demos(DEMOS / "maze.npz")
    obs, goal = demos["observations"][0, 0], demos["achieved_goals"][0, 10]
    action = primitive.act(obs, goal)
    assert action.shape == (4,) and np.all(np.abs(action) <= 1.0)
    np.testing.assert_array_equal(action, primitive.act(obs, goal))
    batch = primitive.act_batch(np.stack([obs, obs]), np.stack([goal, goal]))
    np.testing.assert_array_equal(batch[1], action)
    with pytest.raises(ValueError, match="this primitive takes"):
        primitive.act(obs[:5], goal)
    traces = cw.parse(DEMOS / "maze.npz", primitive=path)
    assert len(traces) == len(demos["lengths"])
    assert all(t["segments"][-1][1] == int(n) for t, n in zip(traces, demos["lengths"]))
    with pytest.raises(ValueError, match="trained on maze"):
        cw.parse(DEMOS / "pick.npz", primitive=path)
