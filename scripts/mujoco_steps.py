"""Env steps/s of a gymnasium-robotics MuJoCo task with uniformly random actions on one thread,
resetting at the time limit, as `crisp bench-env` does for our tasks. Prints one JSON object.
    python scripts/mujoco_steps.py ENV_ID SECONDS
ENV_ID: FetchPickAndPlace-v4 (20 substeps of 2 ms per step) or FrankaKitchen-v1 (40 of 2 ms;
made with the task set of our kitchen: microwave and bottom burner)."""
import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import gymnasium as gym
import gymnasium_robotics
import mujoco
import numpy as np

env_id = sys.argv[1] if len(sys.argv) > 1 else "FetchPickAndPlace-v4"
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 5.0
gym.register_envs(gymnasium_robotics)
if env_id.startswith("FrankaKitchen"):
    env = gym.make(env_id, tasks_to_complete=["microwave", "bottom burner"])
    sim = env.unwrapped.robot_env
    substeps = sim.frame_skip
else:
    env = gym.make(env_id)
    sim = env.unwrapped
    substeps = sim.n_substeps
substep_dt = float(sim.model.opt.timestep)
env.reset(seed=0)
rng = np.random.default_rng(0)
dim = env.action_space.shape[0]
steps, episode = 0, 0
start = time.perf_counter()
while time.perf_counter() - start < seconds:
    _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, dim).astype(np.float32))
    steps += 1
    if terminated or truncated:
        episode += 1
        env.reset(seed=episode)
took = time.perf_counter() - start
print(json.dumps({
    "task": env_id,
    "steps": steps,
    "seconds": took,
    "steps_per_s": steps / took,
    "substeps": substeps,
    "step_seconds": substeps * substep_dt,
    "mujoco": mujoco.__version__,
    "gymnasium_robotics": gymnasium_robotics.__version__,
}))
