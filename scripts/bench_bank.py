"""The live plume against a plume bank, side by side in one run: a 60-step ``paper`` episode through the
ParallelEnv (reset included), with the compiled ``SearchCore.step`` and with its numpy statement, and the batched
core at B = 200 worlds (reset, then steps).

    python scripts/bench_bank.py                          # ~3 minutes on a 2-core machine
    python scripts/bench_bank.py --repeats 3 --core-steps 20 --bank results/bank_paper

The episode's robot stands still (direct actions, no move), so every episode runs all 60 steps; each case's env
is built once, as a user's env lives across episodes. A bank checks each realisation whole the first time a world
replays it (finite states, bounds, its digest), so the bank's episode is timed twice on the same seed: its first
replay (the check included) and then once checked, which is every later replay of a training run. The
analytic ``gaussian`` plume gives the env's own cost for reference. The bank (``--realisations`` of the
``paper`` plume, 60 steps each) is written first into ``--bank``, or a temporary folder removed at the
end, unless that folder already holds one. Medians over the repeats, one run on one machine (the load
average is recorded); writes results/bench_bank.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import odor_marl  # noqa: F401  isort: skip  (first: it pins the numeric code paths before numpy and torch load)
import numpy as np
import torch

from odor_marl import SearchCore, make_config, parallel_env
from odor_marl.io import write_json
from odor_marl.plume import write_bank

PRESET = "paper"


def make_env(model: str, compiled_step: bool = True):
    """The ParallelEnv on plume ``model`` (direct actions); ``compiled_step`` False: the core steps through its numpy
    statement (the plume stays compiled)."""
    env = parallel_env(PRESET, model=model, action_model="direct")
    if not compiled_step:
        env.core._step_compiled = env.core._step_numpy
    return env


def episode_s(env, seed: int) -> float:
    """Seconds of one full episode of ``env``, its reset included; the robot stands still (all 60 steps)."""
    still = np.array([0.0, -1.0])  # the direct model's no-move action
    start = time.perf_counter()
    env.reset(seed=seed)
    while env.agents:
        env.step(dict.fromkeys(env.agents, still))
    return time.perf_counter() - start


def core_s(model: str, batch: int, n_steps: int) -> tuple[float, float]:
    """(reset, per step) seconds of the batched core of ``batch`` worlds on plume ``model``."""
    core = SearchCore(make_config(PRESET, model=model), batch_size=batch)
    actions = np.random.default_rng(0).uniform(-1, 1, (batch, core.n_robots, 3))
    start = time.perf_counter()
    core.reset(seed=0)
    reset = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(n_steps):
        core.step(actions)
    return reset, (time.perf_counter() - start) / n_steps


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="episodes per plume (default: %(default)s)")
    parser.add_argument("--core-repeats", type=int, default=3, help="core runs per plume (default: %(default)s)")
    parser.add_argument("--batch", type=int, default=200)
    parser.add_argument("--core-steps", type=int, default=60, help="core steps timed after the reset")
    parser.add_argument("--realisations", type=int, default=200, help="bank size M (default: %(default)s)")
    parser.add_argument("--bank", default=None, help="bank folder (default: a temporary one)")
    parser.add_argument("--out", default="results/bench_bank.json")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    config = make_config(PRESET)
    scratch = None if args.bank else tempfile.mkdtemp(prefix="bench_bank_")
    folder = Path(args.bank or Path(scratch) / "bank")
    write_time = None
    if not (folder / "bank.json").exists():
        start = time.perf_counter()
        write_bank(folder, config.plume, args.realisations, config.max_steps, config.step_duration)
        write_time = time.perf_counter() - start
    size = sum(f.stat().st_size for f in folder.iterdir())
    realisations = int(np.load(folder / "n_live.npy", mmap_mode="r").shape[0])
    bank = f"bank:{folder}"
    plumes = (("filament", "live"), (bank, "bank, first replay"), (bank, "bank"), ("gaussian", "gaussian"))
    envs = {key: {"": make_env(model), ", numpy step": make_env(model, compiled_step=False)}
            for model, key in plumes if key != "bank"}  # fmt: skip
    envs["bank"] = envs["bank, first replay"]  # the same envs: their realisations checked by the first replay
    times: dict[str, list[float]] = {f"{k}{s}": [] for _, k in plumes for s in ("", ", numpy step")}
    for rep in range(args.repeats):  # interleaved, so a change of load hits every case alike
        for _, key in plumes:  # the bank's episode seed rep replays realisation rep, checked whole the first time
            for step, env in envs[key].items():
                times[f"{key}{step}"].append(episode_s(env, rep))
    core: dict[str, list[tuple[float, float]]] = {"live": [], "bank": []}
    for _ in range(args.core_repeats):
        for model, key in (("filament", "live"), (bank, "bank")):
            core[key].append(core_s(model, args.batch, args.core_steps))
    if scratch:
        shutil.rmtree(scratch)
    med = {k: statistics.median(v) for k, v in times.items()}
    reset = {k: statistics.median(r for r, _ in v) for k, v in core.items()}
    step = {k: statistics.median(s for _, s in v) for k, v in core.items()}
    print("| ParallelEnv episode, 60 steps, reset incl. | compiled step | numpy step | numpy / compiled |")
    print("|---|---|---|---|")
    labels = {"live": "live plume", "bank, first replay": "plume bank, a realisation's first replay",
              "bank": "plume bank, replayed", "gaussian": "analytic gaussian plume"}  # fmt: skip
    for _, key in plumes:
        slow = med[f"{key}, numpy step"]
        print(f"| {labels[key]} | {med[key]:.4g} s | {slow:.4g} s | {slow / med[key]:.1f}x |")
    print()
    rows = [
        ("ParallelEnv episode, 60 steps, reset incl.", med["live"], med["bank"], "s"),
        (f"SearchCore reset, B = {args.batch}", reset["live"], reset["bank"], "s"),
        (f"SearchCore step, B = {args.batch}", step["live"], step["bank"], "s"),
    ]
    print("| case | live plume | plume bank | live / bank |")
    print("|---|---|---|---|")
    for name, live, from_bank, _ in rows:
        print(f"| {name} | {live:.4g} s | {from_bank:.4g} s | {live / from_bank:.0f}x |")
    print(f"\nenv with the analytic gaussian plume (the env's own cost): {med['gaussian']:.4g} s per episode; "
          f"bank: {realisations} realisations, {size / realisations / 1e6:.2f} MB each"
          + (f", written in {write_time:.1f} s" if write_time is not None else ""))  # fmt: skip
    machine = {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
               "torch_threads": torch.get_num_threads(), "load_average_before": load_before,
               "load_average_after": os.getloadavg()}  # fmt: skip
    result = {
        "preset": PRESET, "machine": machine, "repeats": args.repeats, "core_repeats": args.core_repeats,
        "batch": args.batch, "core_steps": args.core_steps,
        "episode_s": med, "episode_s_all": times,
        "core_reset_s": reset, "core_step_s": step,
        "core_world_steps_per_s": {k: args.batch / s for k, s in step.items()},
        "bank": {"realisations": realisations, "bytes": size, "bytes_per_realisation": size / realisations,
                 "write_s": write_time},
    }  # fmt: skip
    write_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
