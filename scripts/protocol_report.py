"""Writes docs/results/protocol.md from the runs of sweeps/protocol.sweep.toml: per task, each
method's final success under our preset (cpu) and the authors' preset, on the training instances
and the test instances, under both success rules, beside the paper's numbers.
Usage: protocol_report.py RESULTS_DIR JOBS. Runs still missing are listed as such. The text under
`## Reading` in an existing protocol.md is kept (it is written by hand from the tables)."""
import json
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(__file__))
import run_preset
from run_metrics import ordered

results, jobs = sys.argv[1], sys.argv[2]
out = os.path.join(os.path.dirname(results.rstrip("/")), "protocol.md")
# The paper's final values (docs/paper-settings.md, "Published success rates"; read by eye from
# the authors' curves, which score on the training instances at the last step).
# The benchmark runs on the -easy variants (named `maze` and `pick` when it started); the paper's
# column is the paper's maze and pick.
PAPER = {
    "maze-easy": {"crisp-irl": "0.80", "crisp-bc": "0.57", "rpl": "0.51", "hier": "~0", "flat": "~0", "dac": "~0", "bc": "~0"},
    "pick-easy": {"crisp-irl": "0.93", "crisp-bc": "0.82", "rpl": "0.02", "hier": "0", "flat": "0", "dac": "peak 0.10, then 0", "bc": "0"},
}
PRESETS = ["cpu", "authors"]
COLUMNS = [("test", "success_ever"), ("test", "success_final"), ("train", "success_ever"), ("train", "success_final")]

runs = {}  # (task, preset, method) -> list of {seed, test: {...}, train: {...}, wall, epochs}
tasks = []
for folder in sorted(os.listdir(results)) if os.path.isdir(results) else []:
    task, preset = folder.rsplit("-", 1)
    if task not in tasks:
        tasks.append(task)
    for run_dir in sorted(os.listdir(os.path.join(results, folder))):
        path = os.path.join(results, folder, run_dir)
        if not os.path.isfile(os.path.join(path, "eval_test.json")):
            continue
        method, seed = run_dir.rsplit("-seed", 1)
        rec = {"seed": int(seed)}
        for split in ["train", "test"]:
            with open(os.path.join(path, f"eval_{split}.json")) as f:
                rec[split] = json.load(f)
        rec["wall"] = open(os.path.join(path, "wall_seconds")).read().strip()
        rec["epochs"] = rec["test"]["epoch"]
        rec["config"] = run_preset.describe(run_preset.load(os.path.join(path, "config.toml")))
        runs.setdefault((task, preset, method), []).append(rec)

# The benchmark's tasks are listed whether or not any of their runs is done yet.
tasks = list(PAPER) + [t for t in tasks if t not in PAPER]


def mean(task, preset, method, split, key):
    rs = runs.get((task, preset, method), [])
    return statistics.mean(r[split][key] for r in rs) if rs else None


def cell(v):
    return "-" if v is None else f"{v:.3f}"


previous_reading = ""
if os.path.isfile(out):
    text = open(out).read()
    if "\n## Reading\n" in text:
        previous_reading = text.split("\n## Reading\n", 1)[1]

with open(out + ".tmp", "w") as f:
    f.write("# Our protocol and the authors', side by side\n\n")
    f.write(f"Written by `bash scripts/bench_sweep.sh protocol {jobs}` ({jobs} runs at once on this 2-core machine), which trains every run below and then `python3 scripts/protocol_report.py docs/results/protocol {jobs}`.\n")
    f.write("Each run: `crisp train --task T --method M --seed S --epochs E --preset P`, seeds 0, 1, 2, then `crisp eval --checkpoint RUN --instances train|test --json` on its final checkpoint (deterministic actions, every episode run to `T`, both rules from the same episodes). Per-run folders: `protocol/<task>-<preset>/<method>-seed<k>/` (`config.toml`, `metrics.csv`, `eval_train.json`, `eval_test.json`, `wall_seconds`).\n\n")
    f.write("- **cpu** (ours): success at any step (`ever`), the low level stops a subgoal it reaches, exploration 20 % random and 0.05 Gaussian noise, the BC term a mean, the discriminator on the expert rows' states, the 20-D table-top observation.\n")
    f.write("- **authors** (`--preset authors`, the authors' code, `../paper-settings.md`): success at the last step (`final`) for training and `test_success`, the low level running all `c` steps, no exploration but SAC's own sampling, the BC term summed over its rows, the discriminator on the agent's replay states, the 9-value table-top observation. Networks, batch and budget are the cpu preset's in both.\n")
    f.write("- **Tasks**: `maze-easy` and `pick-easy`, the tasks with exact motion and full-speed experts, whose demos fill 7-22 % of `T` (named `maze` and `pick` when the first runs were made; their `config.toml` and `eval_*.json` say so). The faithful tasks are in `fidelity.md`.\n")
    f.write("- **Instances**: train = `0..100`, the instances training draws from and the demos were made on (where the authors' evaluator scores); test = `100..200`, held out (the paper's text).\n")
    f.write("- **Rules**: ever = the goal reached at some step; final = the goal held at the episode's last step. **The authors' protocol number is the authors preset, train instances, final**; the paper's column is on that protocol.\n\n")
    for task in tasks:
        methods = ordered({m for (t, _, m) in runs if t == task} | set(PAPER.get(task, {})))
        configs = sorted({r["config"] for (t, _, _), rs in runs.items() if t == task for r in rs})
        epochs = sorted({r["epochs"] for (t, _, _), rs in runs.items() if t == task for r in rs})
        f.write(f"## {task}\n\n")
        budget = f"{', '.join(map(str, epochs))} epochs; {'; '.join(configs)}" if epochs else "No run done yet"
        f.write(f"{budget}. Mean over the seeds done (the `seeds` columns); `-`: not run yet.\n\n")
        f.write("| method | paper | cpu seeds | cpu test ever | cpu test final | cpu train ever | cpu train final | authors seeds | authors test ever | authors test final | authors train ever | **authors train final** |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for m in methods:
            row = [m, PAPER.get(task, {}).get(m, "")]
            for p in PRESETS:
                row.append(str(len(runs.get((task, p, m), []))))
                row += [cell(mean(task, p, m, s, k)) for s, k in COLUMNS]
            row[-1] = f"**{row[-1]}**"
            f.write("| " + " | ".join(row) + " |\n")
        f.write("\nWhat each choice moves (mean over seeds, in success points; `-` where a side is missing):\n\n")
        f.write("| method | rule: final - ever (cpu, test) | instances: train - test (cpu, ever) | training: authors - cpu (test, final) | training: authors - cpu (train, final) | all: authors train final - cpu test ever |\n|---|---|---|---|---|---|\n")
        for m in methods:
            def diff(a, b):
                return "-" if a is None or b is None else f"{a - b:+.3f}"
            f.write(f"| {m} | {diff(mean(task, 'cpu', m, 'test', 'success_final'), mean(task, 'cpu', m, 'test', 'success_ever'))} | {diff(mean(task, 'cpu', m, 'train', 'success_ever'), mean(task, 'cpu', m, 'test', 'success_ever'))} | {diff(mean(task, 'authors', m, 'test', 'success_final'), mean(task, 'cpu', m, 'test', 'success_final'))} | {diff(mean(task, 'authors', m, 'train', 'success_final'), mean(task, 'cpu', m, 'train', 'success_final'))} | {diff(mean(task, 'authors', m, 'train', 'success_final'), mean(task, 'cpu', m, 'test', 'success_ever'))} |\n")
        f.write("\nPer seed (authors train final / cpu test ever) and wall seconds per run:\n\n")
        for m in methods:
            for p in PRESETS:
                rs = sorted(runs.get((task, p, m), []), key=lambda r: r["seed"])
                if rs:
                    per = ", ".join(f"seed {r['seed']}: train final {r['train']['success_final']:.2f}, train ever {r['train']['success_ever']:.2f}, test final {r['test']['success_final']:.2f}, test ever {r['test']['success_ever']:.2f} ({r['wall']} s)" for r in rs)
                    f.write(f"- {m}, {p}: {per}\n")
        f.write("\n")
    f.write("## Reading\n")
    f.write(previous_reading if previous_reading else "\n(Written once the tables are complete.)\n")
os.replace(out + ".tmp", out)
print(open(out).read())
