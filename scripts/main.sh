#!/usr/bin/env bash
# The main job: sets up .venv on first use, then runs it. Until the paper reproduction lands this is
# the plume demo (Figure-2-like snapshot and a GIF in results/plume).
source "$(dirname "$0")/env.sh"
odor-marl plume --out results/plume "$@"
