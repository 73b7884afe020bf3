#!/usr/bin/env bash
# A task's benchmark: each method over 3 seeds, then a table (docs/results/<task>.md), the
# curves as CSV (<task>_curves.csv) and a PNG (<task>_success.png).
#   bash scripts/bench_task.sh TASK [EPOCHS] [JOBS]
# EPOCHS per run (default 2100, the paper's maze and pick budget); JOBS runs at once (default 2).
# METHODS and SEEDS override the lists; CRISP_BIN uses an already built `crisp` binary instead
# of building the release one. Every run is a plain `crisp train` with a fixed seed; its
# config.toml and metrics.csv land in docs/results/<task>/<method>-seed<k>/ (checkpoints and
# recordings stay in target/bench-<task>/).
set -euo pipefail
cd "$(dirname "$0")/.."
task="${1:?usage: bench_task.sh TASK [EPOCHS] [JOBS]}"
epochs="${2:-2100}"
jobs="${3:-2}"
methods="${METHODS:-crisp-irl crisp-bc rpl hier flat}"
seeds="${SEEDS:-0 1 2}"
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
results="docs/results/$task"
work="target/bench-$task"
mkdir -p "$results" "$work"
run() {
  local method="$1" seed="$2" dir="$work/$1-seed$2"
  local start; start=$(date +%s)
  "$CRISP_BIN" train --task "$task" --method "$method" --seed "$seed" --epochs "$epochs" --checkpoint-every 0 --out "$dir" > "$dir.log" 2>&1
  local took=$(( $(date +%s) - start ))
  mkdir -p "$results/$method-seed$seed"
  cp "$dir/config.toml" "$dir/metrics.csv" "$results/$method-seed$seed/"
  echo "$method seed $seed: ${took}s; $(tail -1 "$dir.log")"
  echo "$took" > "$results/$method-seed$seed/wall_seconds"
}
export -f run
export epochs work results task CRISP_BIN
for m in $methods; do for s in $seeds; do echo "$m $s"; done; done | xargs -P "$jobs" -n 2 bash -c 'run "$0" "$1"'
venv="${CRISP_PLOT_VENV:-/var/cache/crisp-bench/plot-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import matplotlib" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q matplotlib numpy
fi
"$venv/bin/python" scripts/task_report.py "$results" "$epochs" "$jobs" "$task"
