#!/usr/bin/env bash
# Env steps/s of our tasks (rapier3d) against gymnasium-robotics' MuJoCo tasks in one run, one
# thread each, random actions: the table-top tasks against FetchPickAndPlace-v4 (20 substeps per
# step on both sides), the kitchen against FrankaKitchen-v1.
# Installs gymnasium-robotics and mujoco from PyPI into a venv (CRISP_MUJOCO_VENV, default
# /var/cache/crisp-bench/mujoco-venv); writes docs/results/env_steps.{json,md}.
#   bash scripts/bench_env_vs_mujoco.sh [SECONDS]
# CRISP_BIN uses an already built `crisp` binary instead of building the release one.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-10}"
venv="${CRISP_MUJOCO_VENV:-/var/cache/crisp-bench/mujoco-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import gymnasium_robotics, mujoco" 2>/dev/null; then
  python3 -m venv "$venv"
  # gymnasium-robotics 1.4.2 breaks on mujoco 4 (a joint-type assertion in reset).
  "$venv/bin/pip" install -q "gymnasium-robotics==1.4.2" "mujoco>=3.1,<3.4"
fi
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
out=docs/results
tmp="$(mktemp -d)"
"$CRISP_BIN" bench-env --seconds "$seconds" --out "$tmp/ours.json" > "$tmp/ours.txt"
"$venv/bin/python" scripts/mujoco_steps.py FetchPickAndPlace-v4 "$seconds" 2>/dev/null | tail -1 > "$tmp/fetch.json"
"$venv/bin/python" scripts/mujoco_steps.py FrankaKitchen-v1 "$seconds" 2>/dev/null | tail -1 > "$tmp/kitchen.json"
"$venv/bin/python" scripts/env_steps_report.py "$tmp/ours.json" "$tmp/fetch.json" "$tmp/kitchen.json" "$out" "$seconds" "$CRISP_BIN"
