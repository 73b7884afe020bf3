"""Writes docs/results/env_steps.{json,md} from `crisp bench-env` and two `mujoco_steps.py` runs.
    python scripts/env_steps_report.py OURS.json FETCH.json KITCHEN.json OUT_DIR SECONDS CRISP_BIN"""
import json
import os
import platform
import sys

ours = json.load(open(sys.argv[1]))
fetch = json.load(open(sys.argv[2]))
kitchen = json.load(open(sys.argv[3]))
out, seconds, binary = sys.argv[4], sys.argv[5], os.path.basename(os.path.dirname(sys.argv[6]))
# Simulated seconds per env step of our tasks (their configs: substeps x substep_dt; a rope step
# is one poke of 36 substeps of 10 ms; the maze moves a kinematic ball 20 substeps).
STEP_SECONDS = {"maze": None, "pick": 0.04, "bin": 0.04, "hollow": 0.04, "rope": 0.36, "kitchen": 0.04}
rows = []
for r in ours:
    other = kitchen if r["task"] == "kitchen" else fetch
    row = dict(r, versus=other["task"], ratio=r["steps_per_s"] / other["steps_per_s"], step_seconds=STEP_SECONDS.get(r["task"]))
    if row["step_seconds"]:
        row["ratio_per_simulated_second"] = row["ratio"] * row["step_seconds"] / other["step_seconds"]
    rows.append(row)
json.dump({"ours": rows, "mujoco": [fetch, kitchen], "seconds": float(seconds), "build": binary, "cpu": platform.processor() or platform.machine()}, open(os.path.join(out, "env_steps.json"), "w"), indent=2)
with open(os.path.join(out, "env_steps.md"), "w") as f:
    f.write("# Env steps/s: our rapier3d tasks against gymnasium-robotics' MuJoCo tasks\n\n")
    f.write(f"Written by `bash scripts/bench_env_vs_mujoco.sh {seconds}` (our `crisp` from the `{binary}` build). ")
    f.write("One thread each, uniformly random actions, episodes reset at their time limit (resets count in the time); ")
    f.write(f"MuJoCo {fetch['mujoco']} through gymnasium-robotics {fetch['gymnasium_robotics']}, measured in the same run on the same machine. ")
    f.write("The table-top tasks, the maze and the rope are set against FetchPickAndPlace-v4 (20 substeps of 2 ms per step, as ours), ")
    f.write("the kitchen against FrankaKitchen-v1 with the same two tasks (microwave, bottom burner; 40 substeps of 2 ms = 0.08 s per step). ")
    f.write("Our kitchen step is 10 substeps of 4 ms = 0.04 s, so the last column also compares simulated time per wall second.\n\n")
    f.write("| task | env steps/s | simulated s per step | versus | its steps/s | ratio (steps) | ratio (simulated time) |\n|---|---|---|---|---|---|---|\n")
    for r in rows:
        sim = f"{r['step_seconds']:.2f}" if r["step_seconds"] else "-"
        per_sim = f"{r['ratio_per_simulated_second']:.2f}x" if "ratio_per_simulated_second" in r else "-"
        f.write(f"| {r['task']} | {r['steps_per_s']:.0f} | {sim} | {r['versus']} | {[fetch, kitchen][r['versus'] == kitchen['task']]['steps_per_s']:.0f} | {r['ratio']:.2f}x | {per_sim} |\n")
    for m in (fetch, kitchen):
        f.write(f"| {m['task']} (MuJoCo) | {m['steps_per_s']:.0f} | {m['step_seconds']:.2f} | | | 1.00x | |\n")
    f.write("""
## What the numbers mean and what limits ours

- The table-top tasks simulate less than FetchPickAndPlace: a floating gripper (kinematic palm,
  two dynamic fingers on force-capped joints) instead of the 7-DoF arm with its links, and one
  object. Per substep rapier runs its whole pipeline (broad phase, narrow phase, an island solve
  with 8 solver iterations, the two finger joints with motors), and our gripper adds a
  symmetry-linkage force; bin and hollow also sweep the gripper shape against the fixtures with
  rapier's character controller every substep, which is why they are slower than pick.
- The kitchen likewise: the same floating gripper instead of the 9-DoF Franka arm, and eight
  articulated parts (four knobs, light switch, slide cabinet, two hinge doors, microwave door) as
  one-link multibodies plus a free kettle; FrankaKitchen-v1 also simulates the whole arm under a
  joint-velocity controller and 40 substeps per step. Random actions rarely touch the parts, as
  on the MuJoCo side.
- The maze is a kinematic ball and wall cuboids: nothing to solve but the sweep.
- The rope is slow per env step because one poke is 36 substeps of a 15-link multibody chain in
  contact with the table, and its resets replay 8 or more pokes to build the goal.
""")
print(open(os.path.join(out, "env_steps.md")).read())
