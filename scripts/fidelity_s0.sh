#!/usr/bin/env bash
# Rung S0 of the fidelity ladder (docs/results/fidelity.md): the physics and the demos of the
# faithful tasks next to their -easy variants, with no learning:
#   bash scripts/fidelity_s0.sh
# Writes docs/results/fidelity/s0.txt: the gripper's fitted response (scripts/fit_tracking.py),
# each expert's success on the first 100 training instances within T, the bundled demos'
# length distribution (`crisp inspect`), and PIP's segments per demo with the hand-made
# primitive (`crisp parse --hand-made`; the kitchen's under both PIP rules). CRISP_BIN uses an already built `crisp` binary.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
cargo build --release -p crisp_expert --example demo_lengths
lengths="${CARGO_TARGET_DIR:-target}/release/examples/demo_lengths"
out=docs/results/fidelity/s0.txt
mkdir -p "$(dirname "$out")"
{
  echo "# S0: physics and demos (bash scripts/fidelity_s0.sh)"
  echo
  echo "## The gripper's response (python3 scripts/fit_tracking.py)"
  python3 scripts/fit_tracking.py
  for task in maze pick bin hollow kitchen maze-easy pick-easy bin-easy hollow-easy kitchen-easy maze-small; do
    echo
    echo "## $task"
    "$lengths" "$task" 100 | sed -n 1p
    "$CRISP_BIN" inspect "assets/demos/$task.npz" | grep -E '^(steps|active|fill|replay) '
    "$CRISP_BIN" parse --demos "assets/demos/$task.npz" --hand-made | grep -E '^(primitive|variant|segments|attempts) '
    # The kitchen parses with the authors' rule by default; Algorithm 1's too, for comparison.
    if [ "$task" = kitchen ]; then
      "$CRISP_BIN" parse --demos "assets/demos/$task.npz" --hand-made --variant paper | grep -E '^(variant|segments|attempts) '
    fi
  done
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
