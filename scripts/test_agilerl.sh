#!/usr/bin/env bash
# Smoke test of the AgileRL example (examples/agilerl_ippo.py) in its own venv, .venv-agilerl: AgileRL 2.58 pins
# tensordict 0.13 (the main .venv has 0.15) and brings jax, transformers and peft; scripts/test.sh runs it.
# Makes .venv-agilerl on first use (scripts/stack_venv.sh), then trains AgileRL's IPPO on multi_4x2 in frozen-agent
# mode for 3 tiny iterations (600 steps); exits non-zero if it fails. About 15 s, plus about 2 minutes for the
# first install. ODOR_MARL_AGILERL_VENV sets another venv folder; extra arguments go to the example (e.g.
# --iterations 5, --envs 2).
source "$(dirname "${BASH_SOURCE[0]}")/stack_venv.sh"
stack_venv AgileRL agilerl "${ODOR_MARL_AGILERL_VENV:-$root/.venv-agilerl}"
smoke agilerl_ippo.py "$py" examples/agilerl_ippo.py "$@"
echo "agilerl smoke: 1 passed, 0 failed"
