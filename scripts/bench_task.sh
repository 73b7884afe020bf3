#!/usr/bin/env bash
# A task's benchmark: each method over 3 seeds, then a table (docs/results/<task>.md), the
# curves as CSV (<task>_curves.csv) and a PNG (<task>_success.png).
#   bash scripts/bench_task.sh TASK [EPOCHS] [JOBS]
# EPOCHS per run (default 2100, the paper's maze and pick budget); JOBS runs at once (default 2).
# METHODS and SEEDS override the lists; CRISP_BIN uses an already built `crisp` binary instead
# of building the release one. Every run is a plain `crisp train` with a fixed seed; its
# config.toml and metrics.csv land in docs/results/<task>/<method>-seed<k>/ (checkpoints and
# recordings stay in target/bench-<task>/), with `train_success` and `val_success`: the final
# checkpoint's success on the training instances 0..100 and the validation instances 200..300
# (`crisp eval --layouts ...`), next to the test instances' in metrics.csv.
# CONFIG=FILE passes `--config FILE` to every run (a partial file is laid over the task's
# preset) and NAME=TAG names the benchmark docs/results/<task>-<TAG> (its own table, CSV and
# PNG), so a variant does not overwrite the default benchmark.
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
name="$task${NAME:+-$NAME}"
results="docs/results/$name"
work="target/bench-$name"
config_args=()
if [ -n "${CONFIG:-}" ]; then
  config_args=(--config "$(realpath "$CONFIG")")
fi
mkdir -p "$results" "$work"
run() {
  local method="$1" seed="$2" dir="$work/$1-seed$2"
  local start; start=$(date +%s)
  rm -rf "$dir"  # a fresh run: `crisp train` refuses a folder that holds one
  "$CRISP_BIN" train --task "$task" --method "$method" --seed "$seed" --epochs "$epochs" --checkpoint-every 0 $CONFIG_ARGS --out "$dir" > "$dir.log" 2>&1
  local took=$(( $(date +%s) - start ))
  mkdir -p "$results/$method-seed$seed"
  cp "$dir/config.toml" "$dir/metrics.csv" "$results/$method-seed$seed/"
  "$CRISP_BIN" eval --checkpoint "$dir" --layouts 0..100 | awk '/^success/{print $2}' > "$results/$method-seed$seed/train_success"
  "$CRISP_BIN" eval --checkpoint "$dir" --layouts 200..300 | awk '/^success/{print $2}' > "$results/$method-seed$seed/val_success"
  echo "$method seed $seed: ${took}s; $(tail -1 "$dir.log")"
  echo "$took" > "$results/$method-seed$seed/wall_seconds"
}
export -f run
CONFIG_ARGS="${config_args[*]:-}"
export epochs work results task CRISP_BIN CONFIG_ARGS
for m in $methods; do for s in $seeds; do echo "$m $s"; done; done | xargs -P "$jobs" -n 2 bash -c 'run "$0" "$1"'
venv="${CRISP_PLOT_VENV:-/var/cache/crisp-bench/plot-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import matplotlib" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q matplotlib numpy
fi
"$venv/bin/python" scripts/task_report.py "$results" "$epochs" "$jobs" "$task" "$name"
