#!/usr/bin/env bash
# The test command: sets up .venv on first use, then lint, the import contracts, the package build, the smoke
# trainings of the stacks that need venvs of their own (RLlib, BenchMARL, AgileRL; each makes its venv on first
# use) and the whole test suite (which also builds the docs site with warnings as errors and runs every code block
# of README and docs/). Arguments go to pytest and skip the package and stack steps (a quick loop while developing).
source "$(dirname "$0")/env.sh"
# One Ray token for every Ray this command starts (the stacks' smoke trainings, the suite's local Ray and its
# cluster), so that none of them reads or writes the user's ~/.ray/auth_token.
export RAY_AUTH_TOKEN="${RAY_AUTH_TOKEN:-$(python -c 'import secrets; print(secrets.token_hex(32))')}"
ruff check .
lint-imports
if [ "$#" -eq 0 ]; then
  bash scripts/test_package.sh
  bash scripts/test_rllib.sh
  bash scripts/test_benchmarl.sh
  bash scripts/test_agilerl.sh
fi
python -m pytest "$@"
