"""Summarizes one full-budget maze run (metrics.csv) into docs/results/maze_full_budget.md.

    python3 scripts/full_budget_report.py target/full-maze/crisp-irl-seed0
"""
import csv
import pathlib
import shutil
import sys

import run_preset

run = pathlib.Path(sys.argv[1])
rows = list(csv.DictReader(open(run / "metrics.csv")))
evals = [(int(r["epoch"]), float(r["test_success"]), r["nonstationarity"]) for r in rows if r["test_success"]]
out = pathlib.Path("docs/results/maze_full/crisp-irl-seed0")
out.mkdir(parents=True, exist_ok=True)
shutil.copy(run / "metrics.csv", out / "metrics.csv")
shutil.copy(run / "config.toml", out / "config.toml")
setting = run_preset.describe(run_preset.load(run / "config.toml"))
last = evals[-1]
best = max(evals, key=lambda e: e[1])
tail = [e[1] for e in evals if e[0] > last[0] - 500]
lines = [
    "# crisp-irl on the maze at the paper's full budget (2100 epochs), seed 0",
    "",
    "```sh",
    f"cargo run --release -p crisp_cli -- train --task maze --method crisp-irl --seed 0 --epochs 2100 --out {run}",
    f"python3 scripts/full_budget_report.py {run}",
    "```",
    "",
    f"CPU preset ({setting}, from the run's config.toml), 100 test-layout episodes per evaluation. Epochs run: {int(rows[-1]['epoch'])}.",
    "",
    f"- final test success (epoch {last[0]}): **{last[1]:.2f}**",
    f"- best evaluation: {best[1]:.2f} at epoch {best[0]}",
    f"- mean over the last 500 epochs' evaluations: {sum(tail) / len(tail):.3f}",
    "- the paper's CRISP-IRL: 0.80 at 470k steps (2100 epochs)",
    "",
    "| epoch | test success | non-stationarity |",
    "|---|---|---|",
]
lines += [f"| {e} | {s:.2f} | {float(n):.3f} |" for e, s, n in evals if e % 100 == 0 or e == last[0]]
pathlib.Path("docs/results/maze_full_budget.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines[:14]))
