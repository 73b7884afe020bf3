"""The paper's Q3 metric across benchmark runs: the non-stationarity distance (mean distance,
in the task's subgoal metric, between each subgoal the high level proposed in the evaluation
episodes and the state the primitive reached for it; the `nonstationarity` column of each run's
metrics.csv), mean over seeds at every evaluation, per hierarchical method.
Usage: nonstationarity_report.py OUT_NAME TITLE RESULTS_DIR... (folders of <method>-seed<k>/)
Writes docs/results/OUT_NAME.md and OUT_NAME.png next to the results folders."""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from run_metrics import ordered, runs_in

out_name, title, dirs = sys.argv[1], sys.argv[2], sys.argv[3:]
root = os.path.dirname(dirs[0].rstrip("/"))
runs = {}
for d in dirs:
    for method, seed, _, rows in runs_in(d, "nonstationarity"):
        if not rows:
            continue  # a flat method proposes no subgoals
        runs.setdefault(method, {})[seed] = {
            "epoch": [int(r["epoch"]) for r in rows],
            "dist": [float(r["nonstationarity"]) for r in rows],
            "success": [float(r["test_success"]) for r in rows],
        }

order = ordered(runs)


def curve(method, key):
    seeds = runs[method].values()
    epochs = min((s["epoch"] for s in seeds), key=len)
    return epochs, np.array([s[key][: len(epochs)] for s in seeds])


with open(os.path.join(root, out_name + ".md"), "w") as f:
    f.write(f"# {title}: the non-stationarity distance\n\n")
    f.write("Written by `/var/cache/crisp-bench/plot-venv/bin/python scripts/nonstationarity_report.py " + " ".join([out_name, repr(title)] + [os.path.relpath(d) for d in dirs]) + "` from the runs' committed `metrics.csv` (any Python with numpy and matplotlib; `scripts/bench_task.sh` makes that venv).\n")
    f.write("The paper's Q3: the mean distance (m) between each subgoal the high level proposes in the evaluation episodes (the held-out test instances, deterministic actions) and the state the primitive reached for it within `c` steps. Small means the high level asks for what the current primitive can do. Mean over seeds (min..max), at the first, middle and last evaluation; the last column is the final test success, for context.\n\n")
    epochs = curve(order[0], "dist")[0]
    picks = sorted({epochs[0], epochs[len(epochs) // 2], epochs[-1]})
    f.write("| method | seeds | " + " | ".join(f"epoch {e}" for e in picks) + " | final test success |\n")
    f.write("|---|---|" + "---|" * len(picks) + "---|\n")
    for m in order:
        ep, d = curve(m, "dist")
        _, s = curve(m, "success")
        cells = []
        for e in picks:
            if e in ep:
                col = d[:, ep.index(e)]
                cells.append(f"{col.mean():.3f} ({col.min():.3f}..{col.max():.3f})")
            else:
                cells.append("")
        f.write(f"| {m} | {d.shape[0]} | " + " | ".join(cells) + f" | {s[:, -1].mean():.3f} |\n")
    f.write(f"\n![non-stationarity distance]({out_name}.png)\n")

fig, ax = plt.subplots(figsize=(7.5, 4.2))
for m in order:
    ep, d = curve(m, "dist")
    ax.plot(ep, d.mean(0), label=f"{m} ({d.shape[0]} seeds)")
    ax.fill_between(ep, d.min(0), d.max(0), alpha=0.15)
ax.set_xlabel("epoch")
ax.set_ylabel("subgoal to reached state (m)")
ax.set_title(f"{title}: non-stationarity distance, mean over seeds, band = min..max")
ax.set_ylim(bottom=0)
ax.grid(alpha=0.3)
ax.legend(fontsize=8, ncol=2)
fig.tight_layout()
fig.savefig(os.path.join(root, out_name + ".png"), dpi=100)
