"""Aggregates docs/results/<task>/<method>-seed<k>/metrics.csv into <task>.md,
<task>_curves.csv and the figure <task>_success.png and .pdf: per method the interquartile mean
over seeds with its 95 % bootstrap confidence band (2000 resamples; Agarwal et al. 2021, the
statistics `crisp sweep collect` computes), the evaluation interval read from the runs' configs.
Usage: task_report.py RESULTS_DIR EPOCHS JOBS TASK [NAME]
NAME (default TASK) names the outputs: <NAME>.md, <NAME>_curves.csv, <NAME>_success.png/.pdf.
CRISP_FIGURES_ONLY=1 redraws the CSV and the figure and leaves <NAME>.md as it is (a report
whose text was extended by hand)."""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import run_preset
from run_metrics import ordered, runs_in

results, epochs, jobs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
task = sys.argv[4] if len(sys.argv) > 4 else "maze"
name = sys.argv[5] if len(sys.argv) > 5 else task
title = {"maze": "Maze", "pick": "Pick and place", "bin": "Bin", "hollow": "Hollow", "rope": "Rope", "kitchen": "Kitchen"}.get(task, task)
root = os.path.dirname(results.rstrip("/"))
runs = {}
for method, seed, run_path, rows in runs_in(results, "test_success"):
    wall = open(os.path.join(run_path, "wall_seconds")).read().strip() if os.path.isfile(os.path.join(run_path, "wall_seconds")) else ""
    def final_eval(split):
        # The final checkpoint's success under the run's rule: `eval_<split>.json` as `crisp sweep
        # collect` writes it, or the one number the older benchmarks wrote (`<split>_success`).
        j = os.path.join(run_path, f"eval_{split}.json")
        if os.path.isfile(j):
            with open(j) as f:
                return float(json.load(f)["success"])
        p = os.path.join(run_path, f"{split}_success")
        text = open(p).read().strip() if os.path.isfile(p) else ""
        return float(text) if text else None

    train, val = final_eval("train"), final_eval("val")
    runs.setdefault(method, []).append({"seed": seed, "epoch": [int(r["epoch"]) for r in rows], "steps": [int(r["env_steps"]) for r in rows], "success": [float(r["test_success"]) for r in rows], "wall": wall, "train": train, "val": val})

configs = [run_preset.load(os.path.join(results, n, "config.toml")) for n in sorted(os.listdir(results)) if os.path.isfile(os.path.join(results, n, "config.toml"))]
setting = "; ".join(sorted({run_preset.describe(c) for c in configs})) or "the default CPU preset"
updates_label = ", ".join(str(u) for u in sorted({run_preset.updates(c) for c in configs})) or "10"
evals = sorted({run_preset.field(c, "budget", "eval_every", 50) for c in configs}) or [50]
eval_label = " or ".join(str(e) for e in evals)
order = ordered(runs)
BOOTSTRAP_RESAMPLES = 2000


def iqm(values):
    """The mean after cutting floor(n / 4) values from each end (scipy's trim_mean(x, 0.25))."""
    v = np.sort(np.asarray(values, dtype=float))
    cut = len(v) // 4
    return float(v[cut : len(v) - cut].mean())


def iqm_band(values, seed):
    """The 2.5th and 97.5th percentiles of the IQMs of seeded bootstrap resamples."""
    rng = np.random.default_rng(seed)
    v = np.asarray(values, dtype=float)
    samples = v[rng.integers(0, len(v), size=(BOOTSTRAP_RESAMPLES, len(v)))]
    iqms = [iqm(s) for s in samples]
    return float(np.percentile(iqms, 2.5)), float(np.percentile(iqms, 97.5))


with open(os.path.join(root, f"{name}_curves.csv"), "w") as f:
    f.write("method,epoch,seeds,mean_success,min_success,max_success,iqm_success,iqm_low,iqm_high\n")
    for m in order:
        n = min(len(r["epoch"]) for r in runs[m])
        for i in range(n):
            v = [r["success"][i] for r in runs[m]]
            epoch = runs[m][0]["epoch"][i]
            lo, hi = iqm_band(v, epoch)
            f.write(f"{m},{epoch},{len(v)},{np.mean(v):.4f},{min(v):.4f},{max(v):.4f},{iqm(v):.4f},{lo:.4f},{hi:.4f}\n")
plt.figure(figsize=(8.4, 4.2))
for m in order:
    n = min(len(r["epoch"]) for r in runs[m])
    x = np.array(runs[m][0]["epoch"][:n])
    v = np.array([r["success"][:n] for r in runs[m]])
    centre = [iqm(v[:, i]) for i in range(n)]
    band = np.array([iqm_band(v[:, i], int(x[i])) for i in range(n)])
    plt.plot(x, centre, label=f"{m} ({len(runs[m])} seeds)")
    plt.fill_between(x, band[:, 0], band[:, 1], alpha=0.2)
plt.xlabel(f"epoch (one training episode, {updates_label} updates per level; evaluated every {eval_label})")
plt.ylabel("success rate, test instances 100..200")
plt.ylim(0, 1)
plt.title(f"{title}, {epochs} epochs per run: IQM over seeds, 95 % bootstrap band", fontsize=10)
# The legend beside the axes, not over the curves.
plt.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
plt.grid(alpha=0.3)
plt.tight_layout()
plt.savefig(os.path.join(root, f"{name}_success.png"), dpi=110)
plt.savefig(os.path.join(root, f"{name}_success.pdf"))
if os.environ.get("CRISP_FIGURES_ONLY") == "1":
    print(f"wrote {name}_curves.csv, {name}_success.png and .pdf; {name}.md left as it is")
    sys.exit(0)
with open(os.path.join(root, f"{name}.md"), "w") as f:
    f.write(f"# {title} benchmark" + (f" ({name})" if name != task else "") + "\n\n")
    sweep = os.environ.get("CRISP_SWEEP", name)
    f.write(f"Written by `bash scripts/bench_sweep.sh {sweep} {jobs}` (the sweep file `sweeps/{sweep}.sweep.toml`, {jobs} runs at once on this 2-core machine).\n")
    config = f" --config {os.environ['CONFIG']}" if os.environ.get("CONFIG") else ""
    preset = "the task's CPU preset with that file laid over it" if config else "the default CPU preset of the time"
    f.write(f"Each run: `crisp train --task {task} --method M --seed S --epochs {epochs}{config}` with {preset} ({setting}, read from the runs' config.toml); the success rate is measured every {eval_label} epochs (the runs' `budget.eval_every`) and at the end on the 100 held-out test instances 100..200, deterministic actions.\n")
    f.write(f"Per-run configs and metrics: `{name}/<method>-seed<k>/`; curves: `{name}_curves.csv` (mean, min, max, and the IQM with its 95 % bootstrap band); figure: `{name}_success.png` and `{name}_success.pdf` (the IQM over seeds with its bootstrap band).\n")
    f.write("The last two columns are the final checkpoint's success on the 100 held-out validation instances 200..300 (`crisp eval --checkpoint DIR --layouts 200..300`, `val_success` in each run's folder: a second held-out sample, as noisy as the first) and on the 100 training instances 0..100 (`--layouts 0..100`, `train_success`), the instances the agent trained on (and, for the methods with demos, the demos' own instances).\n\n")
    f.write("| method | seeds | final success (mean) | spread (min..max) | best during training (mean) | wall time per run (s) | validation instances, final (mean; per seed) | training instances, final (mean; per seed) |\n|---|---|---|---|---|---|---|---|\n")
    for m in order:
        finals = [r["success"][-1] for r in runs[m]]
        best = [max(r["success"]) for r in runs[m]]
        walls = ", ".join(r["wall"] for r in runs[m] if r["wall"])
        def column(key):
            v = [r[key] for r in runs[m] if r[key] is not None]
            return f"{np.mean(v):.3f}; " + " / ".join(f"{t:.2f}" for t in v) if v else ""

        f.write(f"| {m} | {len(finals)} | {np.mean(finals):.3f} | {min(finals):.2f}..{max(finals):.2f} | {np.mean(best):.3f} | {walls} | {column('val')} | {column('train')} |\n")
    f.write(f"\n![success curves]({name}_success.png)\n")
print(open(os.path.join(root, f"{name}.md")).read())
