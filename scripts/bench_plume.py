"""Plume speed: our batched model against pompy 0.1.1, side by side in one run, identical parameters.

Reports simulated seconds per wall second (median of ``--repeats`` timings) for pompy (dt = 0.01 s, one
world) and for ours at B = 1, 64, 200 worlds, per noise integration, and the ratio per world; also what
a reset (the warm-up to a developed plume) costs. ``--profile`` adds where our time goes (cProfile).

    python scripts/bench_plume.py                # ~2 minutes on a 2-core machine
    python scripts/bench_plume.py --profile --batches 200

Writes ``results/bench_plume.json`` (and prints a Markdown table for README).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import platform
import pstats
import statistics
import time

from pompy_reference import SETTINGS, make_models

from odor_marl.io import write_json
from odor_marl.plume import FilamentPlume, PlumeConfig


def _median_rate(run, sim_seconds: float, repeats: int) -> float:
    """Median simulated seconds per wall second of ``run()`` (which simulates ``sim_seconds``)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return sim_seconds / statistics.median(times)


def bench_pompy(variant: str, sim_seconds: float, repeats: int, warmup: float) -> dict:
    wind, plume = make_models(variant, seed=0, wind_spinup=100.0)
    dt = SETTINGS["dt"]

    def run(seconds: float = sim_seconds) -> None:
        for _ in range(round(seconds / dt)):
            wind.update(dt)
            plume.update(dt)

    run(warmup)
    return {"rate": _median_rate(run, sim_seconds, repeats), "live_puffs": len(plume.puffs)}


def bench_ours(config: PlumeConfig, batch: int, sim_seconds: float, repeats: int) -> dict:
    plume = FilamentPlume(config, batch_size=batch)
    start = time.perf_counter()
    plume.reset(seed=0)
    reset_s = time.perf_counter() - start
    rate = _median_rate(lambda: plume.advance(sim_seconds), sim_seconds, repeats)
    return {"rate": rate, "reset_s": reset_s, "live_puffs": float(plume.n_live.mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 200])
    parser.add_argument("--variants", nargs="+", default=["dt", "sqrt_dt"])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per timing")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pompy-warmup", type=float, default=40.0)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--out", default="results/bench_plume.json")
    args = parser.parse_args()

    rows = []
    for variant in args.variants:
        config = PlumeConfig(noise_integration=variant)
        ref = bench_pompy(variant, args.seconds, args.repeats, args.pompy_warmup)
        rows.append({"variant": variant, "model": "pompy", "batch": 1, **ref, "per_world_ratio": 1.0})
        print(f"{variant:8s} pompy        {ref['rate']:9.2f} sim-s/s   ({ref['live_puffs']} puffs)", flush=True)
        for batch in args.batches:
            ours = bench_ours(config, batch, args.seconds, args.repeats)
            ratio = ours["rate"] * batch / ref["rate"]
            rows.append({"variant": variant, "model": "odor_marl", "batch": batch, **ours, "per_world_ratio": ratio})
            print(
                f"{variant:8s} ours B={batch:<4d} {ours['rate']:9.2f} sim-s/s   x{ratio:7.1f} per world vs pompy   "
                f"reset {ours['reset_s']:.3f} s",
                flush=True,
            )

    print("\n| noise | model | worlds | sim-s per wall-s | per world vs pompy | reset (45 s warm-up) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        reset = f"{r['reset_s']:.3f} s" if "reset_s" in r else "-"
        print(
            f"| {r['variant']} | {r['model']} | {r['batch']} | {r['rate']:.1f} | {r['per_world_ratio']:.0f}x "
            f"| {reset} |"
        )

    profile_text = None
    if args.profile:
        plume = FilamentPlume(PlumeConfig(), batch_size=max(args.batches))
        plume.reset(seed=0)
        prof = cProfile.Profile()
        prof.runcall(plume.advance, args.seconds)
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(10)
        profile_text = buf.getvalue()
        print(profile_text)

    machine = {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()}
    write_json(args.out, {"machine": machine, "args": vars(args), "rows": rows, "profile": profile_text})


if __name__ == "__main__":
    main()
