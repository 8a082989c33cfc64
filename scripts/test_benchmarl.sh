#!/usr/bin/env bash
# Smoke test of the BenchMARL example (examples/benchmarl_mappo.py) in its own venv, .venv-benchmarl: BenchMARL
# 1.5.2 needs torchrl 0.11 (the main .venv has torchrl 0.15); scripts/test.sh runs it. Makes .venv-benchmarl on
# first use (scripts/stack_venv.sh), then trains MAPPO on multi_4x2 for 3 tiny iterations (1,200 frames) through
# odor_marl.integrations.benchmarl; exits non-zero if it fails. About 15 s, plus about 1.5 minutes for the first
# install. ODOR_MARL_BENCHMARL_VENV sets another venv folder; extra arguments go to the example (e.g. --algo ippo,
# --frames 4000).
source "$(dirname "${BASH_SOURCE[0]}")/stack_venv.sh"
stack_venv BenchMARL benchmarl "${ODOR_MARL_BENCHMARL_VENV:-$root/.venv-benchmarl}"
smoke benchmarl_mappo.py "$py" examples/benchmarl_mappo.py "$@"
echo "benchmarl smoke: 1 passed, 0 failed"
