"""Reading a benchmark's results folder: one <method>-seed<k>/ folder a run, each with the run's
metrics.csv (as `crisp train` writes it)."""
import csv
import os


def runs_in(results, column):
    """(method, seed, run folder, rows) for every run under `results`, sorted by folder name;
    `rows` are the metrics.csv rows whose `column` is filled (the evaluation epochs)."""
    out = []
    for run_dir in sorted(os.listdir(results)):
        path = os.path.join(results, run_dir, "metrics.csv")
        if not os.path.isfile(path):
            continue
        method, seed = run_dir.rsplit("-seed", 1)
        with open(path) as f:
            rows = [r for r in csv.DictReader(f) if r[column] != ""]
        out.append((method, int(seed), os.path.join(results, run_dir), rows))
    return out
