#!/usr/bin/env bash
# Regenerates screenshots/*.png: the real workbench in a virtual X window (Xvfb, wgpu on
# lavapipe), one start per panel, each saving its window with --screenshot.
#   bash scripts/screenshots.sh            (CRISP_PROFILE=dev uses the debug build)
# CRISP_BIN_DIR=DIR takes the crisp_workbench and crisp binaries already built there (the test
# build's target/debug, say) instead of building them.
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${CRISP_PROFILE:-release}"
dir=$([ "$profile" = dev ] && echo debug || echo "$profile")
bins="${CRISP_BIN_DIR:-${CARGO_TARGET_DIR:-target}/$dir}"
[ -n "${CRISP_BIN_DIR:-}" ] || cargo build --profile "$profile" -p crisp_workbench -p crisp_cli
bin="$bins/crisp_workbench"
display=":$((90 + RANDOM % 100))"
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb' EXIT
sleep 1
export DISPLAY="$display" XDG_RUNTIME_DIR="$(mktemp -d)"
chmod 700 "$XDG_RUNTIME_DIR"
mkdir -p screenshots
shot() { local name=$1; shift; "$bin" "$@" --screenshot "screenshots/$name.png"; }
shot scene --tab scene --demo 8
shot pip --tab pip --demo 0 --pip-steps 13
shot pip-compare --tab pip --demo 8 --compare --pip-steps 6
shot curriculum --tab curriculum
# The table-top tasks: a pick demo from the front, PIP on a hollow demo with the scripted expert.
shot scene-pick --task pick --tab scene --demo 3
shot pip-hollow --task hollow --tab pip --demo 1 --pip-steps 20
# The anchored rope: PIP with the poke expert (s_in green, the candidate's configuration laid out
# from its hinge angles, goal in red).
shot pip-rope --task rope --tab pip --demo 2 --pip-steps 2 --shot-delay 8
# The kitchen from the front: a demo's grip-point path, and PIP with the scripted expert under
# both rules, its element bars beside the scene.
shot scene-kitchen --task kitchen --tab scene --demo 0
shot pip-kitchen --task kitchen --tab pip --demo 0 --compare --pip-steps 2
# The 3-D view: a pick demo, the kitchen with each part in its colour, PIP on hollow.
shot scene-pick-3d --task pick --tab scene --demo 3 --view 3d
shot scene-kitchen-3d --task kitchen --tab scene --demo 0 --view 3d
shot pip-hollow-3d --task hollow --tab pip --demo 1 --pip-steps 20 --view 3d
# The protocol benchmark's runs compared: each method's mean and seed band per preset and task.
shot compare --tab training --results docs/results/protocol --shot-delay 3
# Two small runs training side by side; their curves after half a minute.
shot training --tab training --train crisp-irl --train flat --shot-delay 30
# A figure for a paper: the protocol benchmark as SVG (`crisp figure`), rendered by Chromium, an
# independent reader of the SVG.
fig="$(mktemp -d)/protocol.svg"
"$bins/crisp" figure docs/results/protocol/maze-easy-cpu --panel compare --size 900x520 --out "$fig"
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=900,520 --screenshot=screenshots/figure-protocol.png "file://$fig" 2>/dev/null
ls -la screenshots
