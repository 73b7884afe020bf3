"""A CRISP policy file (`.safetensors`, as `crisp export-primitive` and the trainer write them) as
a `torch.nn.Module`, and the on-demand check that it acts as the Rust policy does.

    from policy_torch import load_policy
    policy = load_policy("assets/primitives/maze-crisp-irl.safetensors")
    action = policy(observation, subgoal)      # float32 tensors (..., obs_dim), (..., goal_dim)

The file holds the actor's layers as `low.actor.<i>.weight` (`[d_in, d_out]`, burn's layout, so
a `torch.nn.Linear` takes the transpose) and `low.actor.<i>.bias`, and in its metadata entry
`crisp.state` the JSON of the network's config (`low.policy`: SAC config, input and action
widths) and of the primitive (`primitive`: task, the observation and goal normalizers, the
views). The module rebuilds the whole input path: the view of the observation, each
normalizer (raw clip, `(x - mean) / std`, clip, the per-dimension scale), the MLP, and the
deterministic action `tanh(mean)`, the first half of the last layer's outputs.

    python3 scripts/policy_torch.py [POLICY.safetensors ...]

checks each file (default: the bundled primitives) against `crisp_workbench.Primitive` on states
and subgoals from the task's bundled demos, prints the largest difference per file, and exits 1
above 1e-5. It needs torch, safetensors and the crisp_workbench wheel in one venv; torch's
PyPI wheel is large, so CI does not run it (docs/results/python.md has its output).
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np
import torch
from safetensors import safe_open

ROOT = pathlib.Path(__file__).resolve().parents[1]
TOLERANCE = 1e-5
AUTHORS9 = 9


class Normalizer(torch.nn.Module):
    """`crisp_learn::normalizer::Normalizer::normalize` with frozen statistics."""

    def __init__(self, stored: dict):
        super().__init__()
        config = stored["config"]
        self.raw_clip, self.clip = float(config["raw_clip"]), float(config["clip"])
        mean = torch.tensor(stored["mean"], dtype=torch.float32)
        self.register_buffer("mean", mean)
        self.register_buffer("std", torch.tensor(stored["std"], dtype=torch.float32))
        scale = stored.get("scale") or [1.0] * len(mean)
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = ((x.clamp(-self.raw_clip, self.raw_clip) - self.mean) / self.std).clamp(-self.clip, self.clip)
        return x * self.scale


class CrispPolicy(torch.nn.Module):
    """The deterministic low-level action for (observation, subgoal)."""

    def __init__(self, path: str | pathlib.Path):
        super().__init__()
        path = pathlib.Path(path)
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
            if "crisp.state" not in meta:
                raise ValueError(f"{path}: no crisp.state metadata: not a CRISP policy file")
            state = json.loads(meta["crisp.state"])
            tensors = {k: f.get_tensor(k) for k in f.keys()}
        sac, self.obs_dim_in, self.action_dim = state["low.policy"]
        primitive = state["primitive"]
        if primitive.get("view", "absolute") != "absolute":
            raise NotImplementedError(f"{path}: grid_view {primitive['view']!r}: only the absolute grid is rebuilt here")
        self.observation_view = primitive.get("observation", "full")
        if self.observation_view not in ("full", "authors9"):
            raise ValueError(f"{path}: unknown observation view {self.observation_view!r}")
        self.task = primitive["task"]
        self.label = primitive["label"]
        self.obs_norm = Normalizer(primitive["obs_norm"])
        self.goal_norm = Normalizer(primitive["goal_norm"])
        activations = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}
        if sac["activation"] not in activations:
            raise ValueError(f"{path}: activation {sac['activation']!r}")
        layers: list[torch.nn.Module] = []
        i = 0
        while f"low.actor.{i}.weight" in tensors:
            weight = tensors[f"low.actor.{i}.weight"]
            linear = torch.nn.Linear(weight.shape[0], weight.shape[1], bias=f"low.actor.{i}.bias" in tensors)
            with torch.no_grad():
                linear.weight.copy_(weight.T)
                if linear.bias is not None:
                    linear.bias.copy_(tensors[f"low.actor.{i}.bias"])
            layers += [linear, activations[sac["activation"]]()]
            i += 1
        if i == 0:
            raise ValueError(f"{path}: no low.actor layers")
        self.body = torch.nn.Sequential(*layers[:-1])  # no activation after the last layer
        if self.body[-1].out_features != 2 * self.action_dim:
            raise ValueError(f"{path}: the last layer has {self.body[-1].out_features} outputs for {self.action_dim} actions")

    def forward(self, observation: torch.Tensor, subgoal: torch.Tensor) -> torch.Tensor:
        if self.observation_view == "authors9":
            observation = observation[..., :AUTHORS9]
        x = torch.cat([self.obs_norm(observation), self.goal_norm(subgoal)], dim=-1)
        out = self.body(x)
        return torch.tanh(out[..., : self.action_dim])


def load_policy(path: str | pathlib.Path) -> CrispPolicy:
    """The policy file at `path` as an evaluation-mode module."""
    return CrispPolicy(path).eval()


def check(path: pathlib.Path) -> float:
    """The largest |torch - Rust| over 200 (state, subgoal) pairs from the task's bundled demos."""
    import crisp_workbench as cw

    policy = load_policy(path)
    rust = cw._native.Primitive(str(path))
    demos = cw.load_demos(ROOT / "assets" / "demos" / f"{policy.task}.npz")
    rng = np.random.default_rng(0)
    obs, goals = [], []
    for _ in range(200):
        i = int(rng.integers(len(demos["lengths"])))
        n = int(demos["lengths"][i])
        t = int(rng.integers(n))
        later = int(rng.integers(t + 1, n + 1))
        obs.append(demos["observations"][i, t])
        goals.append(demos["achieved_goals"][i, later])
    obs_np, goals_np = np.stack(obs), np.stack(goals)
    with torch.no_grad():
        ours = policy(torch.from_numpy(obs_np), torch.from_numpy(goals_np)).numpy()
    theirs = rust.act_batch(obs_np, goals_np)
    return float(np.abs(ours - theirs).max())


def main() -> None:
    paths = [pathlib.Path(p) for p in sys.argv[1:]] or sorted((ROOT / "assets" / "primitives").glob("*.safetensors"))
    torch.set_num_threads(1)
    worst = 0.0
    print(f"torch {torch.__version__}; tolerance {TOLERANCE}")
    for path in paths:
        diff = check(path)
        worst = max(worst, diff)
        print(f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}: max |torch - rust| = {diff:.3g} over 200 (state, subgoal) pairs")
    sys.exit(0 if worst <= TOLERANCE else 1)


if __name__ == "__main__":
    main()
