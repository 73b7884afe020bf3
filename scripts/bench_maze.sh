#!/usr/bin/env bash
# The maze benchmark (crisp-irl, crisp-bc, rpl, hier, flat over 3 seeds): see bench_task.sh.
#   bash scripts/bench_maze.sh [EPOCHS] [JOBS]
exec bash "$(dirname "$0")/bench_task.sh" maze "$@"
