"""CRISP Workbench's tasks from Python.

Importing the package registers every task with Gymnasium as ``crisp/<Task>-v0``: the paper's
six (``crisp/Maze-v0``, ``crisp/Pick-v0``, ``crisp/Bin-v0``, ``crisp/Hollow-v0``,
``crisp/Rope-v0``, ``crisp/Kitchen-v0``) and the other variants (``crisp/MazeEasy-v0``,
``crisp/PickEasy-v0``, ..., ``crisp/RopeFree-v0``).

>>> import gymnasium, crisp_workbench
>>> env = gymnasium.make("crisp/Pick-v0")
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
>>> info["is_success"], info["distance"]

Also here: :func:`load_demos` (a demo ``.npz`` as numpy arrays, checked by the Rust loader),
:func:`parse` (PIP, Algorithm 1 of the paper, on demos), :func:`to_minari` (demos as a Minari
dataset), :class:`CrispVectorEnv` (N instances stepped in parallel in Rust) and
:class:`Primitive` (a trained low level's deterministic actions).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _native
from .envs import CrispEnv, CrispVectorEnv, env_id, register_all

#: A trained low level: a ``.safetensors`` policy file or a run folder. ``act(observation,
#: subgoal)`` and ``act_batch(observations, subgoals)`` give its deterministic actions, as PIP
#: and the workbench roll it out; ``scripts/policy_torch.py`` loads the same file into torch.
Primitive = _native.Primitive

__all__ = [
    "CrispEnv",
    "CrispVectorEnv",
    "Primitive",
    "env_id",
    "load_demos",
    "parse",
    "tasks",
    "to_minari",
]

__version__ = _native.__version__

_SCALARS = {"format_version": np.int64, "generator_seed": np.uint64}


def tasks() -> list[str]:
    """Every task's name, the paper's six first."""
    return list(_native.tasks())


def load_demos(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a demo file, as ``numpy.load`` gives them (scalars as 0-d arrays).

    The Rust loader checks the file first (arrays, dtypes, shapes, the task's dimensions, finite
    values), so a malformed file raises ``ValueError`` naming it.
    """
    raw = _native.load_demos(os.fspath(path))
    out = {}
    for key, value in raw.items():
        if key in _SCALARS:
            out[key] = np.asarray(value, dtype=_SCALARS[key])
        elif isinstance(value, str):
            out[key] = np.asarray(value)
        else:
            out[key] = value
    return out


def _plain(demos: Any) -> Any:
    if isinstance(demos, dict):
        return {k: (v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v) for k, v in demos.items()}
    return os.fspath(demos)


def parse(demos: Any, primitive: str | os.PathLike = "hand-made", variant: str | int | None = None) -> list[dict]:
    """PIP on demos (a path or what :func:`load_demos` returns).

    ``primitive`` is ``"hand-made"`` (the task's scripted primitive) or a trained run's folder
    or checkpoint (its learned low level). ``variant`` is ``"paper"`` (Algorithm 1),
    ``"authors"``, ``"window:K"`` or an int ``K`` (fixed windows); default the primitive's own.
    Returns one dict per demo: ``segments``, ``attempts`` (each with its ``path``),
    ``subgoals`` and ``transitions``.
    """
    prim = primitive if primitive == "hand-made" else os.fspath(primitive)
    return list(_native.parse(_plain(demos), prim, variant))


def to_minari(demo_path: str | os.PathLike, dataset_id: str, *, author: str | None = None, description: str | None = None):
    """Writes a demo file as the Minari dataset ``dataset_id`` and returns it loaded.

    Each demo is one episode: its observations (dicts of ``observation``, ``achieved_goal``,
    ``desired_goal``), actions, sparse rewards recomputed with the task's own metric, no
    terminations (the tasks never terminate), a truncation at the demo's last step, and
    ``infos["success"]``. The episode's reset options are ``{"instance": layout}``, and the
    environment spec is the registered ``crisp/...`` id, so ``recover_environment()`` gives a
    steppable env that replays the demo from ``reset(options=...)``.
    """
    import gymnasium as gym
    import minari
    from minari.data_collector import EpisodeBuffer

    demos = load_demos(demo_path)
    task = str(demos["task"])
    env = gym.make(env_id(task))
    native = env.unwrapped.native
    buffers = []
    for i, (layout, length) in enumerate(zip(demos["layout"], demos["lengths"])):
        n = int(length)
        ag = demos["achieved_goals"][i, : n + 1]
        dg = demos["desired_goals"][i, : n + 1]
        distance = native.distance(ag, dg)
        success = distance <= env.unwrapped.distance_threshold
        buffers.append(
            EpisodeBuffer(
                id=i,
                options={"instance": int(layout)},
                observations={
                    "observation": demos["observations"][i, : n + 1],
                    "achieved_goal": ag,
                    "desired_goal": dg,
                },
                actions=demos["actions"][i, :n],
                rewards=list(native.compute_reward(ag[1:], dg[1:]).astype(np.float64)),
                terminations=[False] * n,
                truncations=[False] * (n - 1) + [True],
                infos={"success": success, "distance": distance},
            )
        )
    return minari.create_dataset_from_buffers(
        dataset_id=dataset_id,
        buffer=buffers,
        env=env.spec,
        algorithm_name=f"{demos['generator']} expert (CRISP Workbench, generator seed {int(demos['generator_seed'])})",
        author=author,
        description=description or f"{len(buffers)} expert demos of the {task} task, from {os.fspath(demo_path)}",
        code_permalink="https://example.invalid/crisp-workbench",
    )


register_all()
