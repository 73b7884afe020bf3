#!/usr/bin/env bash
# The maze benchmark: crisp-irl, crisp-bc, rpl, hier and flat over 3 seeds, then a table
# (docs/results/maze.md), the curves as CSV (maze_curves.csv) and a PNG (maze_success.png).
#   bash scripts/bench_maze.sh [EPOCHS] [JOBS]
# EPOCHS per run (default 2100, the paper's budget); JOBS runs at once (default 2).
# Every run is a plain `crisp train` with a fixed seed; its config.toml and metrics.csv land in
# docs/results/maze/<method>-seed<k>/ (checkpoints and recordings stay in target/bench-maze/).
set -euo pipefail
cd "$(dirname "$0")/.."
epochs="${1:-2100}"
jobs="${2:-2}"
methods="${METHODS:-crisp-irl crisp-bc rpl hier flat}"
seeds="${SEEDS:-0 1 2}"
cargo build --release -p crisp_cli
results=docs/results/maze
work=target/bench-maze
mkdir -p "$results" "$work"
run() {
  local method="$1" seed="$2" dir="$work/$1-seed$2"
  local start; start=$(date +%s)
  ./target/release/crisp train --method "$method" --seed "$seed" --epochs "$epochs" --checkpoint-every 0 --out "$dir" > "$dir.log" 2>&1
  local took=$(( $(date +%s) - start ))
  mkdir -p "$results/$method-seed$seed"
  cp "$dir/config.toml" "$dir/metrics.csv" "$results/$method-seed$seed/"
  echo "$method seed $seed: ${took}s; $(tail -1 "$dir.log")"
  echo "$took" > "$results/$method-seed$seed/wall_seconds"
}
export -f run
export epochs work results
for m in $methods; do for s in $seeds; do echo "$m $s"; done; done | xargs -P "$jobs" -n 2 bash -c 'run "$0" "$1"'
venv="${CRISP_PLOT_VENV:-/var/cache/crisp-bench/plot-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import matplotlib" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q matplotlib numpy
fi
"$venv/bin/python" scripts/maze_report.py "$results" "$epochs" "$jobs"
