#!/usr/bin/env bash
# Env steps/s of our tasks (rapier3d) against gymnasium-robotics' FetchPickAndPlace-v4 (MuJoCo),
# one thread each, random actions, 20 physics substeps per step on both sides, in one run.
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
"$venv/bin/python" scripts/fetch_steps.py "$seconds" 2>/dev/null | tail -1 > "$tmp/mujoco.json"
"$venv/bin/python" - "$tmp/ours.json" "$tmp/mujoco.json" "$out" "$seconds" "$CRISP_BIN" <<'PY'
import json, os, platform, sys
ours = json.load(open(sys.argv[1]))
mj = json.load(open(sys.argv[2]))
out, seconds, binary = sys.argv[3], sys.argv[4], os.path.basename(os.path.dirname(sys.argv[5]))
rows = [dict(r, ratio_vs_mujoco_pick=r["steps_per_s"] / mj["steps_per_s"]) for r in ours]
json.dump({"ours": rows, "mujoco": mj, "seconds": float(seconds), "build": binary, "cpu": platform.processor() or platform.machine()}, open(os.path.join(out, "env_steps.json"), "w"), indent=2)
with open(os.path.join(out, "env_steps.md"), "w") as f:
    f.write("# Env steps/s: our rapier3d tasks against MuJoCo's FetchPickAndPlace\n\n")
    f.write(f"Written by `bash scripts/bench_env_vs_mujoco.sh {seconds}` (our `crisp` from the `{binary}` build). ")
    f.write("One thread each, uniformly random actions, episodes reset at their time limit (resets count in the time), 20 physics substeps per env step on both sides for the maze and the table-top tasks (the rope: one poke = 36 substeps of 10 ms, and each reset makes its goal with 8 or more pokes); ")
    f.write(f"MuJoCo {mj['mujoco']} through gymnasium-robotics {mj['gymnasium_robotics']}, measured in the same run on the same machine.\n\n")
    f.write("| task | env steps/s | vs FetchPickAndPlace-v4 |\n|---|---|---|\n")
    for r in rows:
        f.write(f"| {r['task']} | {r['steps_per_s']:.0f} | {r['ratio_vs_mujoco_pick']:.2f}x |\n")
    f.write(f"| FetchPickAndPlace-v4 (MuJoCo) | {mj['steps_per_s']:.0f} | 1.00x |\n")
    f.write("""
## What the numbers mean and what limits ours

- The table-top tasks simulate less than FetchPickAndPlace: a floating gripper (kinematic palm,
  two dynamic fingers on force-capped joints) instead of the 7-DoF arm with its links, and one
  object. Per substep rapier runs its whole pipeline (broad phase, narrow phase, an island solve
  with 8 solver iterations, the two finger joints with motors), and our gripper adds a
  symmetry-linkage force; bin and hollow also sweep the gripper shape against the fixtures with
  rapier's character controller every substep, which is why they are slower than pick.
- The maze is a kinematic ball and wall cuboids: nothing to solve but the sweep.
- The rope is slow per env step because one poke is 36 substeps of a 15-link multibody chain in
  contact with the table, and its resets replay 8 or more pokes to build the goal.
""")
print(open(os.path.join(out, "env_steps.md")).read())
PY
