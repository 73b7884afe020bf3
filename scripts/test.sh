#!/usr/bin/env bash
# The test command of README.md: installs what the tests need (.ci/setup: Xvfb and lavapipe,
# the wasm32 target, a Python venv with numpy and rerun-sdk under the target directory), then
# runs every test of the workspace. Arguments go to `cargo test` (e.g. `-p crisp`).
# Idempotent: with everything installed, setup takes a few seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
exec cargo test --workspace "$@"
