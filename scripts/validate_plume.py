"""Print our plume's statistics beside pompy's (tests/data/pompy_reference.json) as a Markdown table.

The same numbers and the same agreement rule as ``tests/test_plume_vs_pompy.py``; about 15 s.

    python scripts/validate_plume.py [--seeds 8]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from odor_marl.plume import PlumeConfig
from odor_marl.plume.stats import PROBES, compare, model_statistics

REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "data" / "pompy_reference.json"


def _fmt(values: np.ndarray) -> str:
    mean = values.mean()
    scale = 1e9 if abs(mean) > 1e6 else 1.0
    unit = "e9" if scale != 1.0 else ""
    return f"{mean / scale:.3g}{unit} [{values.min() / scale:.3g}, {values.max() / scale:.3g}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    args = parser.parse_args()
    reference = json.loads(REFERENCE.read_text())
    duration = reference["settings"]["duration_s"]
    for variant in ("dt", "sqrt_dt"):
        config = PlumeConfig(noise_integration=variant)
        ours = model_statistics(config, seeds=range(args.seeds), duration=duration, sample_dt=config.puff_dt)
        ref = reference["variants"][variant]["runs"]
        failing = {f[0] for f in compare(ours, ref)}
        print(
            f"\n**noise_integration = {variant}** (pompy: {len(ref)} seeds; ours: {args.seeds} seeds; "
            f"{duration:.0f} s each; mean [min, max] over seeds)\n"
        )
        print("| statistic | pompy 0.1.1 | odor_marl | agrees |")
        print("|---|---|---|---|")
        for name in ref[0]:
            r = np.array([run[name] for run in ref], dtype=float)
            o = np.array([run[name] for run in ours], dtype=float)
            for i in range(r.shape[1] if r.ndim == 2 else 1):
                label = name if r.ndim == 1 else f"{name}{PROBES[i]}"
                key = name if r.ndim == 1 else f"{name}[{PROBES[i]}]"
                ri, oi = (r, o) if r.ndim == 1 else (r[:, i], o[:, i])
                print(f"| {label} | {_fmt(ri)} | {_fmt(oi)} | {'no' if key in failing else 'yes'} |")


if __name__ == "__main__":
    main()
