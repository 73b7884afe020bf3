#!/usr/bin/env python3
"""Writes docs/results/epoch_profile.md from docs/results/epoch_profile/<task>/profile.csv
(`bash scripts/epoch_profile.sh`): per task, the mean seconds per epoch of each phase over the
run, and PIP's share of the run's time."""
import csv
import json
import os
import sys

ROOT = os.path.join(os.path.dirname(__file__), "..", "docs", "results")
DIR = os.path.join(ROOT, "epoch_profile")


def read(task):
    with open(os.path.join(DIR, task, "profile.csv")) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{task}: profile.csv has no rows")
    return rows


def hand_made(task):
    """Seconds of one rebuild with the task's hand-made primitive, where measured."""
    path = os.path.join(DIR, task, "pip_hand_made.json")
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return float(json.load(f)["seconds"])


def main():
    if not os.path.isdir(DIR):
        sys.exit(f"no {DIR}: run scripts/epoch_profile.sh first")
    tasks = sorted(t for t in os.listdir(DIR) if os.path.isfile(os.path.join(DIR, t, "profile.csv")))
    lines = [
        "# Where an epoch's time goes (generated)",
        "",
        "Made by `bash scripts/epoch_profile.sh` (crisp-irl, seed 0, the task's defaults, one PIP",
        "period `p` of epochs, one run at a time; `crisp train --profile`) and",
        "`python3 scripts/epoch_profile_report.py`. Seconds per epoch, the mean over the run; `pip`",
        "is spent only in the rebuild epochs (the first, then every `p`) and `eval` only where the",
        "run evaluates, so both are spread over the run here. The two levels update at the same",
        "time, so `update` is about the longer of its two parts. Wall time on this project's",
        "2-core machine.",
        "",
        "| task | epochs | pip | rollout | update | update low | update high | eval | epoch | PIP share | first rebuild (s) | hand-made rebuild (s) | PIP share, hand-made rebuilds |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        rows = read(task)
        n = len(rows)

        def mean(key):
            vals = [float(r[key]) for r in rows if r[key] != ""]
            return sum(vals) / n if vals else None

        total = sum(float(r["total_s"]) for r in rows)
        pip = sum(float(r["pip_s"]) for r in rows)
        cells = [mean(k) for k in ["pip_s", "rollout_s", "update_s", "update_low_s", "update_high_s", "eval_s", "total_s"]]
        fmt = ["-" if c is None else f"{c:.3f}" for c in cells]
        first = sum(float(r["pip_s"]) for r in rows[:1])
        hand = hand_made(task)
        if hand is None:
            tail = "-", "-"
        else:
            # The same run with each of its rebuilds costing what the hand-made one did.
            rebuilds = sum(1 for r in rows if float(r["pip_s"]) > 0)
            tail = f"{hand:.2f}", f"{100 * rebuilds * hand / (total - pip + rebuilds * hand):.1f} %"
        lines.append(f"| {task} | {n} | " + " | ".join(fmt) + f" | {100 * pip / total:.1f} % | {first:.2f} | {tail[0]} | {tail[1]} |")
    lines += [
        "",
        "PIP's target is at most 5 % of the training time at each task's default `p`. These runs",
        "hold one rebuild, the first, made with an untrained primitive, which seldom moves the",
        "object: a candidate already within reach of the segment's start is judged there, without a",
        "rollout, and most others run all `c` steps. A trained primitive reaches farther candidates in several",
        "steps each, so a later rebuild can cost more: the last three columns time one rebuild with",
        "the task's hand-made primitive (`crisp parse --hand-made`: the scripted expert pursuing",
        "each candidate, the maze's straight line) over the same demos and PIP settings, and the share PIP would take if every",
        "rebuild of the run cost that.",
        "",
        "A rebuild is the physics of its rollouts: `perf record` of `crisp parse --hand-made` on",
        "bin puts over 85 % of it in rapier's solver (the fingers' joints and the contacts), 0.2 %",
        "in the gripper's sweep and next to nothing in resets, since an attempt already within",
        "reach of its start's last reset is judged without another reset and a sweep far from",
        "every fixture skips the character controller. What is left is what Algorithm 1 asks for:",
        "every candidate's rollout. The share is above 5 % on most tasks because our CPU preset's",
        "updates are cheap (10 updates of 3 x 256 relu networks at batch 256 per level and epoch);",
        "at the paper's shapes (below) the same rebuild is a small part of a period.",
    ]
    paper_dir = os.path.join(DIR, "paper")
    paper = sorted(t for t in os.listdir(paper_dir) if os.path.isfile(os.path.join(paper_dir, t, "profile.csv"))) if os.path.isdir(paper_dir) else []
    if paper:
        lines += [
            "",
            "## At the paper's network and batch",
            "",
            "A few epochs of the same run with `--paper` (3 x 512 tanh networks, batch 1024; `crisp train",
            "--paper --epochs 5 --profile`, in `epoch_profile/paper/<task>/`), and PIP's share of a",
            "period of `p` such epochs with one rebuild (the period's evaluations left out, which",
            "makes the share larger than it is):",
            "",
            "| task | epochs measured | epoch without PIP and eval (s) | `p` | first rebuild (s) | PIP share | hand-made rebuild (s) | PIP share, hand-made |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for task in paper:
            with open(os.path.join(paper_dir, task, "profile.csv")) as f:
                rows = list(csv.DictReader(f))
            with open(os.path.join(paper_dir, task, "config.toml")) as f:
                period = next(int(l.split("=")[1]) for l in f if l.strip().startswith("period"))
            epoch = sum(float(r["total_s"]) - float(r["pip_s"]) - float(r["eval_s"]) for r in rows) / len(rows)
            first = float(rows[0]["pip_s"])
            hand = hand_made(task)
            share = lambda rebuild: f"{100 * rebuild / (period * epoch + rebuild):.1f} %"
            hand_cells = ("-", "-") if hand is None else (f"{hand:.2f}", share(hand))
            lines.append(f"| {task} | {len(rows)} | {epoch:.2f} | {period} | {first:.2f} | {share(first)} | {hand_cells[0]} | {hand_cells[1]} |")
    out = os.path.join(ROOT, "epoch_profile.md")
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
