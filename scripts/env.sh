# Sourced by scripts/main.sh and scripts/test.sh: make .venv on first use and keep it in step with
# pyproject.toml (re-installs when pyproject.toml changes). Set ODOR_MARL_VENV to use another folder.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${ODOR_MARL_VENV:-$root/.venv}"
stamp="$venv/.odor-marl-installed"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$root/pyproject.toml" -nt "$stamp" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -e "$root[dev,docs,torchrl,sb3,skrl,ray]"
  touch "$stamp"
fi
export PATH="$venv/bin:$PATH"
cd "$root"
