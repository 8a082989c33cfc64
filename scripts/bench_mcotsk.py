"""MCOTSK speed: forward + backward throughput at batch 32 and 4,096, and behaviour cloning to early stop.

    python scripts/bench_mcotsk.py   # ~30 s; needs results/teacher_data.npz (odor-marl collect) for the BC row

Medians of 5 timings; torch on the CPU with its default threads, on the pinned code paths
(``odor_marl.numerics``; ``ODOR_MARL_NATIVE_NUMERICS=1`` for each library's own).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import odor_marl  # noqa: F401  isort: skip  (first: it pins the numeric code paths before numpy and torch load)
import numpy as np
import torch

from mcofis.config import MCOTSKConfig
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised


def throughput(batch: int, repeats: int = 5, iters: int = 200) -> float:
    model = MCOTSK(MCOTSKConfig()).train()
    model.init_grid()
    x = torch.randn(batch, 2) * 5
    target = torch.zeros(batch, 3)
    opt = torch.optim.AdamW(model.parameter_groups(), lr=0.01)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(iters):
            loss = ((model(x) - target) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        times.append((time.perf_counter() - start) / iters)
    return batch / statistics.median(times)


def main() -> None:
    print("| batch | samples/s (forward + backward + AdamW step) |")
    print("|---|---|")
    for batch in (32, 4096):
        print(f"| {batch} | {throughput(batch):,.0f} |")
    data = Path("results/teacher_data.npz")
    if data.exists():
        with np.load(data) as d:
            inputs, targets = d["state"], d["action"]
        start = time.perf_counter()
        _, history = train_supervised(inputs, targets)
        print(f"\nbehaviour cloning on {len(inputs)} pairs: {len(history['train'])} epochs to early stop in "
              f"{time.perf_counter() - start:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
