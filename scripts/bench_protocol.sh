#!/usr/bin/env bash
# Our protocol next to the authors': every method of the table under `--preset cpu` (ours) and
# `--preset authors` (the authors' scoring and training choices on the same networks), then each
# final checkpoint scored on the training instances 0..100 and the test instances 100..200 under
# both success rules, and docs/results/protocol.md written from the runs:
#   bash scripts/bench_protocol.sh [JOBS]
# TASKS ("maze-easy:300 pick-easy:500", task:epochs), PRESETS ("cpu authors"), METHODS and SEEDS override
# the lists; CRISP_BIN uses an already built `crisp` binary; ROOT (docs/results/protocol) is where
# the run folders go and REPORT (scripts/protocol_report.py; empty: none) what writes the tables. A run whose folder already holds its
# eval_test.json is kept, so the command resumes where it stopped. Each run's config.toml,
# metrics.csv, wall_seconds and eval_{train,test}.json (`crisp eval --json`) land in
# docs/results/protocol/<task>-<preset>/<method>-seed<k>/; checkpoints stay in
# target/bench-protocol/.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="${1:-2}"
tasks="${TASKS:-maze-easy:300 pick-easy:500}"
presets="${PRESETS:-cpu authors}"
methods="${METHODS:-crisp-irl crisp-bc rpl hier flat dac bc}"
seeds="${SEEDS:-0 1 2}"
export ROOT="${ROOT:-docs/results/protocol}"
report="${REPORT-scripts/protocol_report.py}"
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
run() {
  # A failed or killed step fails the run: nothing of it is copied, so it reruns next time.
  set -euo pipefail
  local task=${1%%:*} epochs=${1##*:} preset=$2 method=$3 seed=$4
  local results="$ROOT/$task-$preset/$method-seed$seed" dir="target/bench-${ROOT#docs/results/}/$task-$preset/$method-seed$seed"
  [ -f "$results/eval_test.json" ] && return 0
  mkdir -p "$results" "$(dirname "$dir")"
  # A run killed part way left its folder behind; `crisp train` refuses a folder that holds a
  # run, so start it clean.
  rm -rf "$dir"
  local start; start=$(date +%s)
  "$CRISP_BIN" train --task "$task" --method "$method" --seed "$seed" --epochs "$epochs" --preset "$preset" --checkpoint-every 0 --no-recording --out "$dir" > "$dir.log" 2>&1
  echo $(( $(date +%s) - start )) > "$dir.wall"
  for split in train test; do
    "$CRISP_BIN" eval --checkpoint "$dir" --instances "$split" --json > "$dir.eval_$split.json"
  done
  cp "$dir/config.toml" "$dir/metrics.csv" "$results/"
  cp "$dir.wall" "$results/wall_seconds"
  cp "$dir.eval_train.json" "$results/eval_train.json"
  # Last: its presence marks the run done.
  cp "$dir.eval_test.json" "$results/eval_test.json"
  echo "$task $preset $method seed $seed: $(cat "$dir.wall")s; $(tail -1 "$dir.log")"
}
export -f run
export CRISP_BIN
# Seed outermost: a whole one-seed table lands before the second seed starts.
for s in $seeds; do for t in $tasks; do for p in $presets; do for m in $methods; do echo "$t $p $m $s"; done; done; done; done |
  xargs -P "$jobs" -n 4 bash -c 'run "$0" "$1" "$2" "$3"'
if [ -n "$report" ]; then python3 "$report" "$ROOT" "$jobs"; fi
