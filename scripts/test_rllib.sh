#!/usr/bin/env bash
# Smoke test of the RLlib example (examples/rllib_ppo.py) in its own venv, .venv-rllib: RLlib pins gymnasium 1.2.2,
# the main .venv has a newer one; scripts/test.sh runs it. Makes .venv-rllib on first use (scripts/stack_venv.sh),
# then trains 2 PPO iterations in native and in frozen-agent mode and checks that RLlib's wrapper ends every
# episode, a forced mixed ending included (scripts/rllib_endings.py), and scores a trained policy on the benchmark
# (scripts/rllib_score.py); exits non-zero if any fails. About 2
# minutes, plus about 1.5 minutes for the first install. ODOR_MARL_RLLIB_VENV sets another venv folder; extra
# arguments go to both PPO runs (e.g. --iterations 3).
source "$(dirname "${BASH_SOURCE[0]}")/stack_venv.sh"
stack_venv RLlib rllib "${ODOR_MARL_RLLIB_VENV:-$root/.venv-rllib}"
smoke "rllib_ppo.py, native agents" "$py" examples/rllib_ppo.py --iterations 2 "$@"
smoke "rllib_ppo.py, frozen agents" "$py" examples/rllib_ppo.py --iterations 2 --frozen "$@"
smoke "RLlib's wrapper ends every episode" "$py" scripts/rllib_endings.py
smoke "an RLlib policy scored on the benchmark" "$py" scripts/rllib_score.py
echo "rllib smoke: 4 passed, 0 failed"
