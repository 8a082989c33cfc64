"""The compiled plume kernels (the puff step, wind lookup, concentration) against numpy, side by side (bit-identical).

Times ``FilamentPlume.advance(1.0)`` at B = 1, 64, 200 worlds and a whole 60-step ``paper`` episode of the
PettingZoo env (``parallel_env("paper", action_model="direct")``, a robot that stands still so the episode
runs all 60 steps; reset and its 45 s plume warm-up included). The two paths alternate timing by timing
(``odor_marl.plume.compiled.USE_NUMBA``), so machine load hits both alike; medians of ``--repeats``. Also where
the time of ``advance`` goes on each path (cProfile, cumulative shares of the main parts; the numpy puff
transport includes the lookup, the compaction and its normals; the compiled path is one call of
``kernel.run_steps`` per ``advance``).

    OMP_NUM_THREADS=1 python scripts/bench_wind_kernel.py      # ~2 minutes on a loaded 2-core machine

Writes ``results/bench_wind_kernel.json`` and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import platform
import pstats
import statistics
import time
from collections.abc import Callable

import numba
import numpy as np

from odor_marl import parallel_env
from odor_marl.io import write_json
from odor_marl.plume import FilamentPlume, PlumeConfig, compiled

_PATHS = {"numpy": False, "numba": True}
#: Profile parts: label -> (file suffix, function name) of either path; cumulative time, as a share of the total.
_PARTS = {
    "wind steps (PDE + ghost ring)": [("wind.py", "_advance_numpy"), ("wind.py", "_advance_compiled")],
    "corner noise": [("wind.py", "run")],
    "puff release": [("puffs.py", "release")],
    "puff transport (all)": [("puffs.py", "transport")],
    "bicubic wind lookup": [("wind.py", "velocity_at")],
    "puff compaction": [("_shape_base_impl.py", "take_along_axis"), ("fromnumeric.py", "argsort")],
    "normal random numbers": [("rng.py", "normal")],
    "uniform hash (release, normals)": [("rng.py", "uniform")],
    "compiled puff step": [("kernel.py", "run_steps")],
}


def _alternate(runs: dict[str, Callable[[], None]], repeats: int) -> dict[str, float]:
    """Median wall seconds of each ``runs[path]()``, the paths taking turns."""
    times: dict[str, list[float]] = {path: [] for path in runs}
    for _ in range(repeats):
        for path, run in runs.items():
            compiled.USE_NUMBA = _PATHS[path]
            start = time.perf_counter()
            run()
            times[path].append(time.perf_counter() - start)
    return {path: statistics.median(t) for path, t in times.items()}


def bench_advance(batch: int, repeats: int) -> dict[str, float]:
    """Median seconds of ``advance(1.0)`` on a reset plume of ``batch`` worlds, per path."""
    plumes = {path: FilamentPlume(PlumeConfig(), batch_size=batch) for path in _PATHS}
    for plume in plumes.values():
        plume.reset(seed=0)
    return _alternate({path: (lambda p=plume: p.advance(1.0)) for path, plume in plumes.items()}, repeats)


def bench_episode(repeats: int) -> dict[str, float]:
    """Median seconds of a 60-step paper episode, reset included, per path."""
    env = parallel_env("paper", action_model="direct")
    seed = iter(range(10**6))

    def episode() -> None:
        env.reset(seed=next(seed))
        while env.agents:
            env.step({a: np.array([0.0, -1.0]) for a in env.agents})

    return _alternate({path: episode for path in _PATHS}, repeats)


def profile_shares(batch: int, seconds: float) -> dict[str, dict[str, float]]:
    """Cumulative share (%) of each profile part in ``advance(seconds)`` at ``batch`` worlds, per path."""
    out = {}
    for path, use_numba in _PATHS.items():
        compiled.USE_NUMBA = use_numba
        plume = FilamentPlume(PlumeConfig(), batch_size=batch)
        plume.reset(seed=0)
        prof = cProfile.Profile()
        prof.runcall(plume.advance, seconds)
        stats = pstats.Stats(prof).stats  # {(file, line, name): (cc, nc, tottime, cumtime, callers)}
        total = sum(tt for _, _, tt, _, _ in stats.values())
        shares = {"total_s": total}
        for label, functions in _PARTS.items():
            cum = sum(v[3] for (f, _, n), v in stats.items() if any(f.endswith(s) and n == m for s, m in functions))
            shares[label] = 100.0 * cum / total
        out[path] = shares
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 200])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--episodes", type=int, default=7, help="repeats of the env episode")
    parser.add_argument("--profile-seconds", type=float, default=5.0)
    parser.add_argument("--out", default="results/bench_wind_kernel.json")
    args = parser.parse_args()

    bench_advance(1, 1)  # compile (or load the cached kernel) outside the timings
    rows = []
    for batch in args.batches:
        rows.append({"case": f"FilamentPlume.advance(1.0), B = {batch}", **bench_advance(batch, args.repeats)})
        print(rows[-1], flush=True)
    rows.append({"case": "paper episode (60 steps, reset included)", **bench_episode(args.episodes)})
    print(rows[-1], flush=True)

    print("\n| case | numpy (s) | numba (s) | speed-up |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['numpy']:.4f} | {r['numba']:.4f} | {r['numpy'] / r['numba']:.2f}x |")

    profiles = {}
    for batch in (200, 1):
        profiles[batch] = profile_shares(batch, args.profile_seconds if batch > 1 else 4 * args.profile_seconds)
        print(f"\nWhere advance's time goes, B = {batch} (cumulative % of the profiled total):")
        for path, shares in profiles[batch].items():
            parts = ", ".join(f"{k} {v:.0f}%" for k, v in shares.items() if k != "total_s")
            print(f"  {path} ({shares['total_s']:.3f} s): {parts}")

    machine = {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
               "numpy": np.__version__, "numba": numba.__version__, "load_avg": os.getloadavg()}  # fmt: skip
    write_json(args.out, {"machine": machine, "args": vars(args), "rows": rows, "profiles": profiles})


if __name__ == "__main__":
    main()
