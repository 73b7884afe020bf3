"""Writes docs/results/fidelity/ladder.md from the runs of scripts/fidelity_ladder.sh: per
faithful task and method, the mean final success over the seeds done, on the training instances
(the authors' protocol) and the test instances, under both success rules, beside the paper's.
Usage: python3 scripts/fidelity_report.py [RUNS_DIR]. Runs still missing are listed as such."""
import json
import os
import statistics
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "docs/results/fidelity/runs"
out = os.path.join(os.path.dirname(root.rstrip("/")), "ladder.md")
# The paper's final values (docs/paper-settings.md; the authors' curves: training instances,
# success at the last step).
PAPER = {
    "maze": {"crisp-irl": "0.80", "crisp-bc": "0.57", "rpl": "0.51", "hier": "~0", "flat": "~0", "dac": "~0", "bc": "~0"},
    "pick": {"crisp-irl": "0.93", "crisp-bc": "0.82", "rpl": "0.02", "hier": "0", "flat": "0", "dac": "peak 0.10, then 0", "bc": "0"},
    "bin": {"crisp-irl": "0.74", "crisp-bc": "0.59", "rpl": "0.02", "hier": "0", "flat": "0", "dac": "0", "bc": "0"},
    "hollow": {"crisp-irl": "0.62", "crisp-bc": "0.30", "rpl": "0.25", "hier": "0", "flat": "0", "dac": "0", "bc": "0"},
}
METHODS = ["bc", "flat", "dac", "crisp-irl", "crisp-bc", "rpl", "hier"]
SEEDS = 3

runs = {}
for folder in sorted(os.listdir(root)) if os.path.isdir(root) else []:
    task, preset = folder.rsplit("-", 1)
    for run_dir in sorted(os.listdir(os.path.join(root, folder))):
        path = os.path.join(root, folder, run_dir)
        if not os.path.isfile(os.path.join(path, "eval_test.json")):
            continue
        method, _ = run_dir.rsplit("-seed", 1)
        rec = {}
        for split in ["train", "test"]:
            with open(os.path.join(path, f"eval_{split}.json")) as f:
                rec[split] = json.load(f)
        runs.setdefault((task, preset, method), []).append(rec)

lines = [
    "# The fidelity ladder's learning rungs (generated)",
    "",
    "Made by `python3 scripts/fidelity_report.py` from the runs of `bash scripts/fidelity_ladder.sh s2|s3|hrl`",
    "(our preset, `--preset cpu`, unless the preset column says `authors`; maze 300 epochs, pick, bin and hollow 500). Each cell is the mean",
    "final success over the seeds done; `train` is the authors' protocol (instances 0..100), `test`",
    "held out (100..200); `ever` is success at any step, `final` at the last step. The paper's",
    "numbers are the authors' protocol after 2100-3500 epochs. docs/results/fidelity.md reads them.",
    "",
]
for task in PAPER:
    lines += [f"## {task}", "", "| method | preset | seeds | train final | train ever | test final | test ever | paper |", "|---|---|---|---|---|---|---|---|"]
    presets = sorted({p for (t, p, _) in runs if t == task} | {"cpu"})
    for method, preset in [(m, p) for m in METHODS for p in presets]:
        rs = runs.get((task, preset, method), [])
        if not rs:
            if preset == "cpu":
                lines.append(f"| {method} | {preset} | 0 of {SEEDS} | - | - | - | - | {PAPER[task][method]} |")
            continue
        m = lambda split, key: f"{statistics.mean(r[split][key] for r in rs):.3f}"
        lines.append(
            f"| {method} | {preset} | {len(rs)} of {SEEDS} | {m('train', 'success_final')} | {m('train', 'success_ever')} | "
            f"{m('test', 'success_final')} | {m('test', 'success_ever')} | {PAPER[task][method]} |"
        )
    lines.append("")
tmp = out + ".tmp"
with open(tmp, "w") as f:
    f.write("\n".join(lines))
os.replace(tmp, out)
print(f"wrote {out}")
