"""The same numbers on any x86-64 machine (``odor_marl.numerics``).

A machine with other SIMD units picks other code paths in torch (its CPU capability), MKL (its branch),
oneDNN (its ISA) and numpy (its dispatched loops); these environment variables make this machine pick
what another would. The short pipeline of ``experiments.fingerprint`` (teacher data, behaviour cloning,
200 DDPG steps, a Monte Carlo test) must give the committed golden bytes under every one of them, and
must not with the native paths (which is what makes the check able to fail).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from odor_marl import numerics

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests/data/fingerprint.json").read_text())

#: What other CPUs pick (this one is an AVX2 machine): torch's AVX2 / scalar kernels, MKL's automatic and
#: AVX2 branches, oneDNN's AVX2 kernels, numpy with and without its AVX2 (x86-64-v3) loops.
OTHER_MACHINES = [
    {},
    {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"},
    {"MKL_CBWR": "AUTO"},
    {"ONEDNN_MAX_CPU_ISA": "AVX2"},
    {"NPY_DISABLE_CPU_FEATURES": ""},
]


def run(code: str, **env: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in (*numerics.settings(), numerics.OPT_OUT)}
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**clean, **env}, capture_output=True,
                          text=True, timeout=600)  # fmt: skip


def fingerprint(**env: str) -> dict:
    done = run("from experiments.fingerprint import main; main()", **env)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("machine", OTHER_MACHINES, ids=lambda m: " ".join(f"{k}={v}" for k, v in m.items()) or "as is")
def test_pinned_pipeline_gives_the_golden_bytes_whatever_the_machine_picks(machine):
    assert fingerprint(**machine) == GOLDEN


@pytest.mark.slow
def test_native_code_paths_move_the_numbers():
    native = fingerprint(**{numerics.OPT_OUT: "1"})
    if native["torch_cpu_capability"] == "DEFAULT":
        pytest.skip("this CPU has no SIMD unit that torch uses: native and pinned paths coincide")
    assert native["clone"] != GOLDEN["clone"] and native["ddpg"] != GOLDEN["ddpg"]


@pytest.mark.slow
def test_pinning_sets_the_variables_and_the_opt_out_keeps_the_native_ones():
    code = "import os, odor_marl, torch; print(torch.backends.cpu.get_cpu_capability(), os.environ.get('MKL_CBWR'))"
    assert run(code).stdout.split() == ["DEFAULT", "COMPATIBLE,STRICT"]
    assert run(code, **{numerics.OPT_OUT: "1"}).stdout.split()[1] == "None"


@pytest.mark.slow
def test_a_library_imported_before_odor_marl_is_named_in_a_warning():
    late = run("import torch, mcofis", PYTHONWARNINGS="error::UserWarning")
    assert late.returncode != 0 and "was imported before odor_marl" in late.stderr
    assert "torch" in late.stderr or "numpy" in late.stderr
    first = run("import odor_marl, torch, mcofis, baselines", PYTHONWARNINGS="error::UserWarning")
    assert first.returncode == 0, first.stderr[-2000:]
    opted_out = run("import torch, mcofis", PYTHONWARNINGS="error::UserWarning", **{numerics.OPT_OUT: "1"})
    assert opted_out.returncode == 0, opted_out.stderr[-2000:]


def test_resolved_configs_record_the_numerics():
    assert numerics.record() == {"pinned": True, "settings": numerics.settings()}
    assert numerics.unpinned() == []  # the suite imports odor_marl first (tests/conftest.py)


@pytest.mark.parametrize("value, pinned", [("", True), ("0", True), ("false", True), ("No", True), ("OFF", True),
                                           ("1", False), (" 1", False), ("true", False), ("Yes", False),
                                           ("on", False)])  # fmt: skip
def test_the_opt_out_reads_as_a_boolean(monkeypatch, value, pinned):
    monkeypatch.setenv(numerics.OPT_OUT, value)
    assert numerics.pinned() is pinned


@pytest.mark.parametrize("value", ["1.0", "01", "maybe", "2"])
def test_an_opt_out_that_is_no_boolean_is_refused_by_name(monkeypatch, value):
    monkeypatch.setenv(numerics.OPT_OUT, value)
    with pytest.raises(ValueError, match=f"{numerics.OPT_OUT} = '{value}' is neither true"):
        numerics.pinned()


def test_a_library_loaded_before_the_pin_is_recorded_and_the_run_not_called_pinned():
    code = ("import json, torch, numpy, warnings; torch.ones(2).exp(); warnings.simplefilter('ignore'); "
            "import odor_marl.numerics as n; print(json.dumps(n.record()))")  # fmt: skip
    done = run(code)
    assert done.returncode == 0, done.stderr[-2000:]
    record = json.loads(done.stdout)
    if "native" not in record:
        pytest.skip("this CPU has no SIMD unit that torch or numpy uses: native and pinned paths coincide")
    assert record["pinned"] is False and set(record["native"]) <= {"numpy", "torch"} and record["native"]
    assert record["settings"] == numerics.settings()  # what was asked, beside what runs


def test_the_launcher_pins_a_script_that_imports_numpy_and_torch_first(tmp_path):
    script = tmp_path / "user.py"
    script.write_text("import sys, json, numpy, torch\nimport odor_marl.numerics as n\nprint(json.dumps("
                      "[n.record(), torch.backends.cpu.get_cpu_capability(), sys.argv[1:]]))\n")  # fmt: skip
    launch = (f"import runpy, sys; sys.argv = ['odor_marl.run', {str(script)!r}, 'x', '--y']; "
              "runpy.run_module('odor_marl.run', run_name='__main__')")  # fmt: skip
    done = run(launch, PYTHONWARNINGS="error::UserWarning")
    assert done.returncode == 0, done.stderr[-2000:]
    record, capability, argv = json.loads(done.stdout)
    assert record == {"pinned": True, "settings": numerics.settings()} and capability == "DEFAULT"
    assert argv == ["x", "--y"]
