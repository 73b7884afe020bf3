"""Env steps/s of gymnasium-robotics' FetchPickAndPlace-v4 (MuJoCo, 20 substeps per step) with
uniformly random actions on one thread, resetting at the time limit, as `crisp bench-env` does
for our tasks. Prints one JSON object."""
import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import gymnasium as gym
import gymnasium_robotics
import mujoco
import numpy as np

seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
gym.register_envs(gymnasium_robotics)
env = gym.make("FetchPickAndPlace-v4")
env.reset(seed=0)
rng = np.random.default_rng(0)
steps, episode = 0, 0
start = time.perf_counter()
while time.perf_counter() - start < seconds:
    _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 4).astype(np.float32))
    steps += 1
    if terminated or truncated:
        episode += 1
        env.reset(seed=episode)
took = time.perf_counter() - start
print(json.dumps({
    "task": "FetchPickAndPlace-v4",
    "steps": steps,
    "seconds": took,
    "steps_per_s": steps / took,
    "substeps": env.unwrapped.n_substeps,
    "mujoco": mujoco.__version__,
    "gymnasium_robotics": gymnasium_robotics.__version__,
}))
