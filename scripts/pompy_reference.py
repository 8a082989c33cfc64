"""Reference plume statistics from pompy 0.1.1 (Farrell et al. 2002 filament plume model).

Runs the reference implementation ``pompy`` at paper-like settings (``SETTINGS`` below, from the
paper and the authors' code) for both wind-noise variants -- ``"sqrt_dt"`` (pompy's default,
``use_original_noise_updates=False``) and ``"dt"`` (Farrell's original updates) -- and a few seeds,
and writes the statistics of ``odor_marl.plume.stats.plume_statistics`` to
``tests/data/pompy_reference.json`` (written atomically).

Protocol per (variant, seed): the wind model alone is updated for 200 s (its coloured noise has a
~50 s time constant), then the plume is created and wind then plume are updated for 60 s of
discarded warm-up, then ``duration`` s (default 600) are recorded every 10 steps (0.1 s): wind
velocity at ``WIND_PROBE``, concentration at the ``PROBES`` (z = 0) and the live puff count.

Runtime (single core): about 1 min per ``sqrt_dt`` run and 2-3 min per ``dt`` run, so roughly
15 min for the default 2 variants x 4 seeds.

pompy 0.1.1 breaks on numpy >= 2.4: ``WindModel.velocity_at_pos`` calls ``float()`` on a 1x1
array. This script patches that method at import time with an equivalent using ``.item()``, so it
works on any numpy version.

Usage: ``python scripts/pompy_reference.py [--seeds 0 1 2 3] [--duration 600]
[--variants dt sqrt_dt] [--out tests/data/pompy_reference.json]``
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from pompy.models import PlumeModel, Rectangle, WindModel
from pompy.processors import ConcentrationValueCalculator

try:
    from odor_marl.io import write_json
    from odor_marl.plume.stats import PROBES, WIND_PROBE, plume_statistics
except ImportError:  # package not installed: use the repository checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from odor_marl.io import write_json
    from odor_marl.plume.stats import PROBES, WIND_PROBE, plume_statistics

REPO_ROOT = Path(__file__).resolve().parents[1]

SETTINGS: dict[str, Any] = {
    "region": {"x_min": 0.0, "x_max": 40.0, "y_min": -10.0, "y_max": 10.0},
    "wind": {
        "n_x": 21,
        "n_y": 11,
        "u_av": 1.0,
        "v_av": 0.0,
        "k_x": 20.0,
        "k_y": 20.0,
        "noise_gain": 5.0,
        "noise_damp": 0.1,
        "noise_bandwidth": 0.2,
    },
    "plume": {
        "source_pos": [5.0, 0.0, 0.0],
        "model_z_disp": True,
        "centre_rel_diff_scale": 2.0,
        "puff_init_rad": 0.001**0.5,
        "puff_spread_rate": 0.001,
        "puff_release_rate": 10,
        "init_num_puffs": 10,
        "max_num_puffs": 1000,
    },
    "variants": {"sqrt_dt": {"use_original_noise_updates": False}, "dt": {"use_original_noise_updates": True}},
    "puff_molecular_amount": 8.3e8,
    "dt": 0.01,
    "wind_spinup_s": 200.0,
    "warmup_s": 60.0,
    "duration_s": 600.0,
    "record_every": 10,
    "probes": [list(p) for p in PROBES],
    "probe_z": 0.0,
    "wind_probe": list(WIND_PROBE),
}


def _velocity_at_pos(self: WindModel, x: float, y: float) -> np.ndarray:
    """``WindModel.velocity_at_pos`` of pompy 0.1.1, with ``.item()`` instead of ``float()``.

    Also builds the interpolators if missing: pompy's constructor marks them as set without
    creating them, so the original fails when called before the first ``update``.
    """
    if not (self._interp_set and hasattr(self, "_interp_u")):
        self._set_interpolators()
    return np.array([self._interp_u(x, y).item(), self._interp_v(x, y).item()])


WindModel.velocity_at_pos = _velocity_at_pos


def _steps(seconds: float) -> int:
    return round(seconds / SETTINGS["dt"])


def make_models(variant: str, seed: int, wind_spinup: float = 0.0) -> tuple[WindModel, PlumeModel]:
    """Wind and plume models from ``SETTINGS`` sharing ``RandomState(seed)``.

    The wind alone is updated for ``wind_spinup`` seconds before the plume is created.
    """
    rng = np.random.RandomState(seed)
    region = Rectangle(**SETTINGS["region"])
    wind = WindModel(region, **SETTINGS["wind"], **SETTINGS["variants"][variant], rng=rng)
    dt = SETTINGS["dt"]
    for _ in range(_steps(wind_spinup)):
        wind.update(dt)
    plume_kwargs = {**SETTINGS["plume"], "source_pos": tuple(SETTINGS["plume"]["source_pos"])}
    plume = PlumeModel(region, wind_model=wind, rng=rng, **plume_kwargs)
    return wind, plume


def run_pompy(
    variant: str, seed: int, duration: float = SETTINGS["duration_s"], warmup: float = SETTINGS["warmup_s"]
) -> dict[str, Any]:
    """One reference run (protocol in the module docstring).

    Returns ``time`` (T,), ``wind`` (T, 2), ``concentration`` (T, P), ``live_puffs`` (T,) arrays,
    their ``stats`` (``plume_statistics``) and the run's ``wall_s``.
    """
    start = time.perf_counter()
    dt, every = SETTINGS["dt"], SETTINGS["record_every"]
    wind, plume = make_models(variant, seed, SETTINGS["wind_spinup_s"])
    for _ in range(_steps(warmup)):
        wind.update(dt)
        plume.update(dt)
    calc = ConcentrationValueCalculator(SETTINGS["puff_molecular_amount"])
    z = SETTINGS["probe_z"]
    times, winds, concs, counts = [], [], [], []
    for step in range(1, _steps(duration) + 1):
        wind.update(dt)
        plume.update(dt)
        if step % every:
            continue
        times.append(step * dt)
        winds.append(wind.velocity_at_pos(*WIND_PROBE))
        if plume.puffs:
            puffs = plume.puff_array
            concs.append([float(calc.calc_conc_point(puffs, x, y, z)) for x, y in PROBES])
        else:
            concs.append([0.0] * len(PROBES))
        counts.append(len(plume.puffs))
    series = {
        "time": np.array(times),
        "wind": np.array(winds),
        "concentration": np.array(concs),
        "live_puffs": np.array(counts),
    }
    series["stats"] = plume_statistics(series["wind"], series["concentration"], series["live_puffs"])
    series["wall_s"] = time.perf_counter() - start
    return series


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--duration", type=float, default=SETTINGS["duration_s"], help="recorded seconds per run")
    parser.add_argument("--variants", nargs="+", choices=list(SETTINGS["variants"]), default=["dt", "sqrt_dt"])
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "tests" / "data" / "pompy_reference.json")
    args = parser.parse_args(argv)

    settings = copy.deepcopy(SETTINGS)
    settings["duration_s"] = args.duration
    result: dict[str, Any] = {
        "pompy_version": metadata.version("pompy"),
        "numpy_version": np.__version__,
        "settings": settings,
        "variants": {},
    }
    for variant in args.variants:
        runs = []
        for seed in args.seeds:
            run = run_pompy(variant, seed, args.duration)
            runs.append(run["stats"])
            print(f"{variant} seed {seed}: {run['wall_s']:.1f} s, stats {run['stats']}", flush=True)
        result["variants"][variant] = {"seeds": list(args.seeds), "runs": runs}

    write_json(args.out, result)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
