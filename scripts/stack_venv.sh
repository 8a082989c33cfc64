# Sourced by the smoke scripts of the stacks that need venvs of their own (scripts/test_rllib.sh,
# test_benchmarl.sh, test_agilerl.sh): `stack_venv NAME EXTRA VENV` makes VENV on first use with the project and
# its EXTRA, again when pyproject.toml or the calling script changes, and sets $py; `smoke LABEL CMD...` runs a
# smoke command showing its stdout, and everything on failure. torch is pinned to the CPU build this machine ships:
# pip must not pull a CUDA torch (gigabytes of nvidia-* wheels), so a dry run of the whole install checks that first.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
torch_pin="torch==2.13.0"

stack_venv() {  # NAME EXTRA VENV
  local name="$1" extra="$2" venv="$3"
  local stamp="$venv/.odor-marl-$extra-installed" log="$venv/install.log" start report
  py="$venv/bin/python"
  [ -x "$py" ] || python3 -m venv "$venv"
  if [ -f "$stamp" ] && [ "$stamp" -nt "$root/pyproject.toml" ] && [ "$stamp" -nt "$0" ] && [ "$stamp" -nt "${BASH_SOURCE[0]}" ]; then
    return 0
  fi
  echo "installing $name into $venv (once; see $log)"
  : >"$log"
  start=$SECONDS
  _pip "$log" install --upgrade pip
  # one resolve: the project, its core dependencies and the extra (which may pin versions the main venv does not)
  if ! report="$("$py" -m pip install --quiet --dry-run --report - "$torch_pin" -e "$root[$extra]" 2>>"$log")"; then
    echo "pip install --dry-run of $root[$extra] failed; its output:" >&2
    cat "$log" >&2
    exit 1
  fi
  if ! "$py" -c 'import json, sys; sys.exit(any(p["metadata"]["name"].lower().startswith(("nvidia-", "triton"))
                 for p in json.load(sys.stdin)["install"]))' <<<"$report"; then
    echo "pip would install a CUDA build of torch with $root[$extra]; install a CPU build into $venv first" \
         "(pip install $torch_pin --index-url https://download.pytorch.org/whl/cpu)" >&2
    exit 1
  fi
  _pip "$log" install "$torch_pin" -e "$root[$extra]"
  _pip "$log" check
  touch "$stamp"
  echo "installed in $((SECONDS - start)) s"
}

_pip() {  # LOG ARGS...: pip, its output kept in LOG and shown only on failure
  local log="$1"
  shift
  if ! "$py" -m pip "$@" >>"$log" 2>&1; then
    echo "pip $* failed; its output:" >&2
    cat "$log" >&2
    exit 1
  fi
}

smoke() {  # LABEL CMD...: the libraries' warnings and progress bars go to stderr, shown only on failure
  local label="$1" start=$SECONDS out err
  shift
  echo "== $label"
  out="$(mktemp)"
  err="$(mktemp)"
  if ! (cd "$root" && OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 "$@") >"$out" 2>"$err"; then
    cat "$out" "$err" >&2
    rm -f "$out" "$err"
    echo "FAILED: $label" >&2
    exit 1
  fi
  cat "$out"
  rm -f "$out" "$err"
  echo "$label: passed in $((SECONDS - start)) s"
}
