#!/usr/bin/env python3
"""Writes docs/results/epoch_profile.md from docs/results/epoch_profile/<task>/profile.csv
(`bash scripts/epoch_profile.sh`): per task, the mean seconds per epoch of each phase over the
run, and PIP's share of the run's time."""
import csv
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
        "| task | epochs | pip | rollout | update | update low | update high | eval | epoch | PIP share |",
        "|---|---|---|---|---|---|---|---|---|---|",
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
        lines.append(f"| {task} | {n} | " + " | ".join(fmt) + f" | {100 * pip / total:.1f} % |")
    lines += [
        "",
        "PIP's target is at most 5 % of the training time at each task's default `p`. These runs",
        "hold one rebuild, the first, made with an untrained primitive whose attempts mostly run",
        "all `c` steps: an upper bound on a rebuild's cost later in training.",
    ]
    out = os.path.join(ROOT, "epoch_profile.md")
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
