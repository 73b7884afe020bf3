"""Reading a benchmark's results folder: one <method>-seed<k>/ folder a run, each with the run's
metrics.csv (as `crisp train` writes it)."""
import csv
import os

# Every method, in the order the reports list them (`crisp::config::Method::ALL`).
METHOD_ORDER = ["crisp-irl", "crisp-bc", "crisp-rpl", "rpl", "hier", "hier-neg", "hac", "saga", "raps", "flat", "dac", "bc"]


def ordered(methods):
    """`methods` in METHOD_ORDER, any unknown ones after them, sorted."""
    return [m for m in METHOD_ORDER if m in methods] + sorted(m for m in methods if m not in METHOD_ORDER)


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
