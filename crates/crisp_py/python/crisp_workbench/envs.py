"""The tasks as Gymnasium goal-conditioned environments (``observation``, ``achieved_goal``,
``desired_goal``; sparse rewards; ``compute_reward`` on any goals, for HER)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

SPLITS = ("train", "test", "validation")


def env_id(task: str) -> str:
    """The Gymnasium id of a task: ``maze`` -> ``crisp/Maze-v0``, ``pick-easy`` ->
    ``crisp/PickEasy-v0``."""
    return "crisp/" + "".join(part.capitalize() for part in task.split("-")) + "-v0"


def register_all() -> None:
    """Registers every task (idempotent)."""
    for task in _native.tasks():
        name = env_id(task)
        if name in gym.registry:
            continue
        steps = _native.Env(task).spec["max_episode_steps"]
        gym.register(id=name, entry_point="crisp_workbench.envs:CrispEnv", kwargs={"task": task}, max_episode_steps=steps)


def _spaces(spec: dict) -> tuple[spaces.Dict, spaces.Box]:
    """The Dict observation space and the action Box of a task.

    The observation and goal Boxes are unbounded: the tasks' spec ranges (``obs_low``,
    ``goal_low``, ...) are nominal workspaces that real states leave (a random policy takes the
    table-top object's velocity and the rope's hinge angles past them), so they are kept as
    ``CrispEnv.nominal_bounds`` instead of being promised as bounds. Actions are bounded.
    """
    unbounded = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)  # noqa: E731
    observation = spaces.Dict(
        {
            "observation": unbounded(spec["obs_dim"]),
            "achieved_goal": unbounded(spec["goal_dim"]),
            "desired_goal": unbounded(spec["goal_dim"]),
        }
    )
    return observation, spaces.Box(spec["action_low"], spec["action_high"], dtype=np.float32)


def _nominal(spec: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {
        "observation": (spec["obs_low"], spec["obs_high"]),
        "goal": (spec["goal_low"], spec["goal_high"]),
    }


def _obs(o, a, d) -> dict[str, np.ndarray]:
    return {"observation": o, "achieved_goal": a, "desired_goal": d}


def _check_split(split: str, instances: int) -> None:
    if split not in SPLITS:
        raise ValueError(f"split {split!r}: expected one of {SPLITS}")
    if not 1 <= instances <= 1_000_000:
        raise ValueError(f"instances = {instances}: expected 1..=1000000")


class CrispEnv(gym.Env):
    """One task, as the trainer steps it.

    ``reset(seed=..., options=...)``:
      - ``options={"instance": k}`` starts task instance ``k`` (the seed of its layout, start and
        goal; a demo's ``layout``);
      - ``options={"state": observation, "goal": desired_goal}`` resets to any state;
      - otherwise an instance of ``split`` (the first ``instances`` of it) is drawn from the
        env's seeded generator, as the trainer draws its training episodes.

    ``step`` returns ``info["is_success"]`` and ``info["distance"]`` (the task's goal metric).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, task: str = "maze", render_mode: str | None = None, split: str = "train", instances: int = 100, width: int = 480, height: int = 480):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        _check_split(split, instances)
        self.native = _native.Env(task)
        self.task = task
        spec = self.native.spec
        self.distance_threshold = float(spec["distance_threshold"])
        self.observation_space, self.action_space = _spaces(spec)
        #: The spec's nominal ranges, ``{"observation": (low, high), "goal": (low, high)}``;
        #: the high level's subgoals are confined to the goal range.
        self.nominal_bounds = _nominal(spec)
        self.render_mode = render_mode
        self.split, self.instances = split, instances
        self.width, self.height = width, height
        self.instance: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "state" in options:
            if "goal" not in options:
                raise ValueError('reset: options {"state": ...} needs a "goal" too')
            state = np.asarray(options["state"], dtype=np.float32)
            goal = np.asarray(options["goal"], dtype=np.float32)
            obs = self.native.reset_to_state(state, goal)
            self.instance = None
        else:
            instance = options.get("instance")
            if instance is None:
                instance = _native.instance(self.split, int(self.np_random.integers(self.instances)))
            self.instance = int(instance)
            obs = self.native.reset(self.instance)
        o = _obs(*obs)
        distance = float(self.native.distance(o["achieved_goal"], o["desired_goal"]))
        return o, {"instance": self.instance, "is_success": distance <= self.distance_threshold, "distance": distance}

    def step(self, action):
        action = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        o, a, d, reward, terminated, truncated, success, distance = self.native.step(action)
        return _obs(o, a, d), float(reward), bool(terminated), bool(truncated), {"is_success": bool(success), "distance": float(distance)}

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The sparse reward (0 on success, -1 otherwise) of each pair of goals, over batches of
        shape ``(..., goal_dim)``."""
        a = np.asarray(achieved_goal, dtype=np.float32)
        d = np.asarray(desired_goal, dtype=np.float32)
        return self.native.compute_reward(a, d)

    def compute_terminated(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The tasks never terminate: an episode ends at the time limit."""
        return np.zeros(np.asarray(achieved_goal).shape[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """Truncation is the time limit's, not the goals'."""
        return np.zeros(np.asarray(achieved_goal).shape[:-1], dtype=bool)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.native.render(self.width, self.height)
        return None


class CrispVectorEnv(VectorEnv):
    """``num_envs`` instances of one task, stepped in parallel in Rust with the GIL released.

    Autoreset is Gymnasium's default (next step): the step after an episode ends resets that
    instance and returns its first observation with reward 0. ``reset(options={"instance":
    [k0, k1, ...]})`` chooses the instances; otherwise they are drawn as :class:`CrispEnv` draws
    them.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, task: str, num_envs: int, split: str = "train", instances: int = 100):
        _check_split(split, instances)
        self.native = _native.VecEnv(task, num_envs)
        self.task = task
        self.num_envs = num_envs
        spec = self.native.spec
        self.single_observation_space, self.single_action_space = _spaces(spec)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.split, self.instances = split, instances
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def _draw(self) -> int:
        return _native.instance(self.split, int(self.np_random.integers(self.instances)))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        instances = options.get("instance")
        if instances is None:
            instances = [self._draw() for _ in range(self.num_envs)]
        instances = [int(k) for k in instances]
        self._autoreset[:] = False
        return _obs(*self.native.reset(instances)), {"instance": np.asarray(instances)}

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float32).reshape(self.action_space.shape)
        restart = self._autoreset.copy()
        o, a, d, reward, terminated, truncated, success, distance = self.native.step(actions, (~restart).tolist())
        for i in np.flatnonzero(restart):
            o[i], a[i], d[i] = self.native.reset_one(int(i), self._draw())
        self._autoreset = terminated | truncated
        infos = {"is_success": success, "distance": distance}
        return _obs(o, a, d), reward, terminated, truncated, infos
