"""Stable-Baselines3's SAC + HER on our tasks, next to our `flat` method (SAC + HER, no demos):
an independent reference for our learner, through the Python package's Gymnasium envs.

    python3 scripts/sb3_her.py RUNS_DIR TASK SCHEDULE [SEEDS...]   one task, each seed, into docs/results/sb3/
    python3 scripts/sb3_her.py --report                     docs/results/sb3.md from what is there

RUNS_DIR is a committed results folder holding our flat runs (`RUNS_DIR/flat-seed<k>/`). Each
SB3 run gets the env-step budget our run of the same seed used (the last `env_steps` of its
metrics.csv) and our run's learner settings where SB3 has them (config.toml's `[low]`, the flat
method's learner, and `[budget]`): 3 hidden layers of 256 relu units, Adam at 1e-3, batch 256,
gamma 0.99, a fixed entropy coefficient of 0.05, tau 0.2, a 1e6 replay with HER's "future"
strategy at k = 4. SCHEDULE is when SB3 updates:
- `matched`: our run's number of updates (`epochs * updates_per_epoch`) spread over its env
  steps, one gradient step every `round(env_steps / updates)` env steps;
- `sb3`: SB3's own default, one gradient step per env step (about 11x our updates).
Each final policy is scored deterministically on the first 100 training and the first 100 test
instances, episodes run to T, under both success rules. Needs torch, stable-baselines3 and the
crisp_workbench wheel in one venv (`bash scripts/sb3_her.sh` makes it and runs everything).
"""

from __future__ import annotations

import csv
import json
import pathlib
import sys
import time
import tomllib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "sb3"


def our_run(runs: pathlib.Path, seed: int) -> dict:
    run = runs / f"flat-seed{seed}"
    config = tomllib.loads((run / "config.toml").read_text())
    with open(run / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    evals = {split: json.loads((run / f"eval_{split}.json").read_text()) for split in ("train", "test")}
    return {"folder": str(run.relative_to(ROOT)), "config": config, "env_steps": int(rows[-1]["env_steps"]), "epochs": int(rows[-1]["epoch"]), "evals": evals}


def evaluate(model, task: str, split: str, episodes: int = 100) -> dict:
    import gymnasium as gym
    import crisp_workbench as cw

    env = gym.make(cw.env_id(task))
    ever = final = 0
    for k in range(episodes):
        obs, info = env.reset(options={"instance": cw._native.instance(split, k)})
        reached = info["is_success"]
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            reached = reached or info["is_success"]
            done = terminated or truncated
        ever += reached
        final += info["is_success"]
    return {"success_ever": ever / episodes, "success_final": final / episodes, "episodes": episodes}


SCHEDULES = ("matched", "sb3")


def run(runs: pathlib.Path, task: str, schedule: str, seed: int) -> dict:
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer

    import crisp_workbench as cw

    ours = our_run(runs, seed)
    low, budget = ours["config"]["low"], ours["config"]["budget"]
    if low["activation"] != "relu":
        raise SystemExit(f"sb3_her: {ours['folder']} uses {low['activation']}; only relu is mapped")
    torch.set_num_threads(1)
    env = gym.make(cw.env_id(task))
    updates = ours["epochs"] * budget["updates_per_epoch"]
    every = max(1, round(ours["env_steps"] / updates)) if schedule == "matched" else 1
    model = SAC(
        "MultiInputPolicy",
        env,
        learning_rate=low["actor_lr"],
        buffer_size=budget["replay_capacity"],
        # HER samples from finished episodes only; ours also first updates after its first episode.
        learning_starts=env.spec.max_episode_steps,
        batch_size=budget["batch_size"],
        tau=low["tau"],
        gamma=low["gamma"],
        train_freq=(every, "step"),
        gradient_steps=1,
        ent_coef=low["alpha"],
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": ours["config"]["protocol"]["her_k"], "goal_selection_strategy": "future"},
        policy_kwargs={"net_arch": list(low["hidden"]), "activation_fn": torch.nn.ReLU},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=ours["env_steps"])
    seconds = time.perf_counter() - t0
    result = {
        "task": task,
        "schedule": schedule,
        "seed": seed,
        "updates": (ours["env_steps"] - env.spec.max_episode_steps) // every,
        "our_updates": updates,
        "env_steps": ours["env_steps"],
        "train_seconds": round(seconds, 1),
        "env_steps_per_s": round(ours["env_steps"] / seconds, 1),
        "train": evaluate(model, task, "train"),
        "test": evaluate(model, task, "test"),
        "ours": {"folder": ours["folder"], "epochs": ours["epochs"], **{split: {k: e[k] for k in ("success_ever", "success_final")} for split, e in ours["evals"].items()}},
        "versions": {"stable_baselines3": __import__("stable_baselines3").__version__, "torch": torch.__version__, "gymnasium": gym.__version__},
    }
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{task}-{schedule}-seed{seed}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=1) + "\n")
    tmp.replace(path)
    print(json.dumps(result))
    return result


def report() -> None:
    results = [json.loads(p.read_text()) for p in sorted(OUT.glob("*.json"))]
    tasks = sorted({r["task"] for r in results})
    lines = [
        "# Stable-Baselines3 SAC + HER next to our flat SAC + HER (generated)",
        "",
        "Made by `bash scripts/sb3_her.sh` (`scripts/sb3_her.py`): SB3's SAC with `HerReplayBuffer` on the",
        "Python package's envs, at the env-step budget of our committed `flat` run of the same task and",
        "seed (our preset), with that run's learner settings where SB3 has them (3x256 relu, Adam 1e-3,",
        "batch 256, gamma 0.99, entropy coefficient 0.05, tau 0.2, HER future k = 4), under two update",
        "schedules: `matched`, our run's number of updates spread evenly over its env steps (one every",
        "~11 steps), and `sb3`, SB3's default of one per env step. Both scored deterministically on the first",
        "100 training and the first 100 test instances, episodes run to `T`: success at any step (ever)",
        "and at the last step (final). SB3 has no counterpart of our `action_l2` penalty, our random and",
        "noisy exploration (`random_eps`, `noise_eps`), or our end of a training episode at the goal",
        "(`success_rule = \"ever\"`): its episodes always run to `T`, so it sees fewer episodes in the same",
        "env steps. One thread each, this project's 2-core machine; `env steps/s` is SB3's training end to",
        "end (env, replay, updates).",
        "",
        "| task | schedule | seed | env steps | SB3 updates (ours) | SB3 train ever / final | SB3 test ever / final | ours train ever / final | ours test ever / final | SB3 env steps/s | our run |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    f = lambda e: f"{e['success_ever']:.2f} / {e['success_final']:.2f}"  # noqa: E731
    for task in tasks:
        for schedule in SCHEDULES:
            rs = sorted((r for r in results if r["task"] == task and r.get("schedule") == schedule), key=lambda r: r["seed"])
            for r in rs:
                o = r["ours"]
                lines.append(
                    f"| {task} | {schedule} | {r['seed']} | {r['env_steps']} | {r['updates']} ({r['our_updates']}) | {f(r['train'])} | {f(r['test'])} | {f(o['train'])} | {f(o['test'])} | {r['env_steps_per_s']:.0f} | `{o['folder']}` |"
                )
            if len(rs) > 1:
                m = lambda get: {"success_ever": np.mean([get(r)["success_ever"] for r in rs]), "success_final": np.mean([get(r)["success_final"] for r in rs])}  # noqa: E731
                speed = np.mean([r["env_steps_per_s"] for r in rs])
                lines.append(f"| {task} | {schedule} | mean of {len(rs)} | | | {f(m(lambda r: r['train']))} | {f(m(lambda r: r['test']))} | {f(m(lambda r: r['ours']['train']))} | {f(m(lambda r: r['ours']['test']))} | {speed:.0f} | |")
    path = ROOT / "docs" / "results" / "sb3.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    print(path)


def main() -> None:
    if sys.argv[1:] == ["--report"]:
        report()
        return
    if len(sys.argv) < 4 or sys.argv[3] not in SCHEDULES:
        raise SystemExit(__doc__)
    runs, task, schedule = ROOT / sys.argv[1], sys.argv[2], sys.argv[3]
    seeds = [int(s) for s in sys.argv[4:]] or [0, 1, 2]
    for seed in seeds:
        run(runs, task, schedule, seed)


if __name__ == "__main__":
    main()
