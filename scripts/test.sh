#!/usr/bin/env bash
# The test command of README.md: installs what the tests need (.ci/setup: Xvfb and lavapipe,
# the wasm32 target, a Python venv with numpy and rerun-sdk under the target directory,
# Chromium and playwright-core), runs every test of the workspace, then builds the web site
# (scripts/web.sh) and runs the browser test (web/test/browser.mjs) in Debian's Chromium.
# Arguments go to `cargo test` (e.g. `-p crisp`); with a package or test filter among them, or
# with CRISP_SKIP_WEB=1, the web build and its browser test are left out.
# Idempotent: with everything installed, setup takes a few seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
cargo test --workspace "$@"
web=1
for a in "$@"; do
  case "$a" in --locked|--release|--no-fail-fast) ;; *) web=0 ;; esac
done
if [ "${CRISP_SKIP_WEB:-0}" = 1 ] || [ "$web" = 0 ]; then
  echo "test.sh: the web build and browser test left out"
  exit 0
fi
t0=$(date +%s)
bash scripts/web.sh
node web/test/browser.mjs
echo "test.sh: web build and browser test took $(( $(date +%s) - t0 )) s"
