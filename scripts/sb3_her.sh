#!/usr/bin/env bash
# docs/results/sb3.md: Stable-Baselines3 SAC + HER next to our flat runs (scripts/sb3_her.py).
#   bash scripts/sb3_her.sh
# Makes a venv (CRISP_BENCH_VENV, default /var/cache/crisp-bench/venv) with torch and
# stable-baselines3 from PyPI and the crisp_workbench wheel the workspace build made (run
# `bash scripts/test.sh` or `cargo build --workspace --lib --bins --tests --examples` with
# PYO3_BUILD_EXTENSION_MODULE=1 first), then runs three seeds on each task whose flat runs are
# committed, one after the other, and writes the report. Runs already in docs/results/sb3/ are
# kept (delete one to redo it).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${CRISP_BENCH_VENV:-/var/cache/crisp-bench/venv}"
target="${CARGO_TARGET_DIR:-target}"
if [ ! -x "$venv/bin/python" ]; then python3 -m venv "$venv"; fi
"$venv/bin/python" -c "import torch, stable_baselines3" 2>/dev/null || "$venv/bin/pip" install -q torch stable-baselines3
wheel=$(python3 scripts/py_wheel.py "$target/debug/libcrisp_py.so" "$target/wheels")
"$venv/bin/pip" install -q --force-reinstall --no-deps "$wheel"
# Our schedule first, on every task, then SB3's own (about 11x the updates, 10x the time).
for schedule in matched sb3; do
  for spec in "docs/results/protocol/maze-easy-cpu maze-easy" "docs/results/protocol/pick-easy-cpu pick-easy" "docs/results/fidelity/runs/maze-cpu maze"; do
    set -- $spec
    for seed in 0 1 2; do
      [ -f "docs/results/sb3/$2-$schedule-seed$seed.json" ] && continue
      [ -d "$1/flat-seed$seed" ] || { echo "sb3_her: no $1/flat-seed$seed yet, skipped"; continue; }
      "$venv/bin/python" scripts/sb3_her.py "$1" "$2" "$schedule" "$seed"
    done
  done
done
"$venv/bin/python" scripts/sb3_her.py --report
