#!/usr/bin/env bash
# The main job: sets up .venv on first use, then reproduces the paper (odor-marl reproduce: teacher data,
# behaviour cloning, DDPG, RL-only, the Monte Carlo test of 29 models, report) into results/reproduce.
# Extra arguments go to odor-marl reproduce (e.g. --seeds 5). Finished stages are cached.
source "$(dirname "$0")/env.sh"
odor-marl reproduce --out results/reproduce "$@"
