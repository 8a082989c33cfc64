#!/usr/bin/env bash
# The package as a stranger installs it: build the wheel and the sdist (python -m build), check their metadata
# (twine check --strict), install the wheel alone into a fresh venv and run an episode, a detection map (package
# data) and the command line from it, outside the source tree. scripts/test.sh runs it. About 2 minutes, most of it
# installing the dependencies into the fresh venv. Needs the dev extra (build, twine) in the calling environment.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
log="$work/log"

quiet() {  # a step's output kept in $log, shown only on failure
  if ! "$@" >>"$log" 2>&1; then
    echo "failed: $*" >&2
    tail -n 60 "$log" >&2
    exit 1
  fi
}

start=$SECONDS
quiet python -m build --outdir "$work/dist" "$root"
quiet python -m twine check --strict "$work"/dist/*
wheel="$(ls "$work"/dist/*.whl)"
echo "built $(basename "$wheel") and $(basename "$(ls "$work"/dist/*.tar.gz)"); twine check passed"
quiet python3 -m venv "$work/venv"
quiet "$work/venv/bin/python" -m pip install --quiet "$wheel"
cd "$work"  # away from the source tree: only the installed wheel can be imported
"$work/venv/bin/python" - <<'PY'
import odor_marl
from odor_marl.world.detection import stored_detection_map

assert "site-packages" in odor_marl.__file__, odor_marl.__file__
env = odor_marl.parallel_env("search_lateral_v0")
observations, infos = env.reset(seed=0)
steps = 0
while env.agents:
    observations, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    steps += 1
stored_detection_map(odor_marl.make_config("search_lateral_v0"))  # package data shipped
print(f"from the wheel: an episode of {steps} steps, the task's detection map loaded")
PY
quiet "$work/venv/bin/odor-marl" --help
echo "package: passed in $((SECONDS - start)) s"
