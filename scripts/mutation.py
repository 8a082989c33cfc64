"""Mutation testing of the core modules with mutmut 3 (a tool, not part of CI).

    bash scripts/test.sh                      # once: makes .venv (the project and its dev tools)
    .venv/bin/pip install mutmut              # once: mutmut 3 (tested with 3.10)
    OMP_NUM_THREADS=1 .venv/bin/python scripts/mutation.py odor_marl/world/actions.py  # one module
    OMP_NUM_THREADS=1 .venv/bin/python scripts/mutation.py --all                       # every module in turn
    .venv/bin/python scripts/mutation.py --list                                        # the modules and their tests

The working tree is left alone: the files git knows about (tracked, plus untracked ones that are not
ignored) are copied to a temporary folder, a ``[tool.mutmut]`` section is appended to the copy's
pyproject.toml, and mutmut runs there. Per module it mutates that one file (for ``odor_marl/world/core.py`` only
the reward code, ``SearchCore._step_numpy`` and ``SearchCore._outcomes``), runs the test files listed in
``TARGETS`` once to learn which tests call which function (mutmut's stats phase), and then tests each
mutant against the tests that call the mutated function only. It prints the counts, the score
killed / (total - skipped) and the surviving mutants with their diffs, and writes
``results/mutation/<module>.json``.

Survivors that cannot change what the code computes are listed in ``EQUIVALENT`` with the reason; they
are still counted as survivors in the score (mutmut's number), and reported as "explained".
Functions with decorators (``@property``, ``@torch.no_grad()``, ...) are never mutated by mutmut 3.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "mutation"
PACKAGES = ("odor_marl", "mcofis", "baselines", "experiments")
# mutmut's own entry point, run by this interpreter (``python -m mutmut`` would import its main module twice).
MUTMUT = "import sys; from mutmut.__main__ import cli; sys.argv[0] = 'mutmut'; sys.exit(cli())"
SEP = "\u01c1"  # the separator mutmut puts around class names in mutant names: x<SEP>Class<SEP>method


@dataclass(frozen=True)
class Target:
    """One module to mutate: its file, the test files to draw the covering tests from and, optionally,
    the functions to mutate (``Class.method`` or ``function`` names; empty: the whole module) and test
    node ids to leave out (slow statistical tests whose checks faster known-answer tests make)."""

    path: str
    tests: tuple[str, ...]
    functions: tuple[str, ...] = ()
    deselect: tuple[str, ...] = ()
    note: str = ""

    @property
    def module(self) -> str:
        return self.path.removesuffix(".py").replace("/", ".")

    def patterns(self) -> list[str]:
        """mutmut mutant-name patterns of the functions to mutate ([] for the whole module)."""
        out = []
        for f in self.functions:
            cls, _, name = f.rpartition(".")
            key = f"x{SEP}{cls}{SEP}{name}" if cls else f"x_{name}"
            out.append(f"{self.module}.{key}__mutmut_*")
        return out

    def selects(self, mutant: str) -> bool:
        if not mutant.startswith(self.module + "."):
            return False
        return not self.functions or any(fnmatch.fnmatchcase(mutant, p) for p in self.patterns())


# The test files per module: every file whose tests exercise the module (mutmut then runs, for each mutant,
# only the tests of these files that call the mutated function).
TARGETS: dict[str, Target] = {
    t.path: t
    for t in (
        Target(
            "odor_marl/world/actions.py",
            (
                "tests/test_known_world.py",
                "tests/test_properties.py",
                "tests/test_env_rules.py",
                "tests/test_known_actions.py",
            ),
        ),  # fmt: skip
        Target(
            "odor_marl/world/core.py",
            (
                "tests/test_known_world.py",
                "tests/test_env_rules.py",
                "tests/test_env_api.py",
                "tests/test_known_rewards.py",
                "tests/test_core_kernel.py",
            ),  # fmt: skip
            # the numpy statement of the step; the tests above run the compiled kernel by default, which
            # tests/test_core_kernel.py ties to it bit for bit (a mutant there changes the episodes)
            functions=("SearchCore._step_numpy", "SearchCore._outcomes"),
            note="the rewards: SearchCore._step_numpy, _outcomes",
        ),
        Target(
            "mcofis/model.py",
            ("tests/test_mcotsk.py", "tests/test_known_learning.py", "tests/test_known_model.py"),
            deselect=("tests/test_mcotsk.py::test_behaviour_cloning_the_real_teacher",),
        ),
        Target(
            "odor_marl/evaluation/monte_carlo.py",
            ("tests/test_evaluation.py", "tests/test_known_statistics.py", "tests/test_studies.py"),
            deselect=(
                "tests/test_studies.py::test_ablations_small",
                "tests/test_studies.py::test_sensitivity_map_small",
                "tests/test_studies.py::test_ceiling_small",
                "tests/test_evaluation.py::test_evaluate_command_writes_results_and_figures",
            ),
        ),  # fmt: skip
        Target(
            "mcofis/algorithms/ddpg.py",
            ("tests/test_ddpg.py", "tests/test_known_learning.py"),
            deselect=("tests/test_ddpg.py::test_ddpg_with_an_mcotsk_actor_learns_a_task_with_a_known_optimum",),
        ),
        Target(
            "odor_marl/plume/puffs.py",
            ("tests/test_plume_analytic.py", "tests/test_plume_batch.py", "tests/test_known_world.py",
             "tests/test_wind_kernel.py"),
        ),  # fmt: skip
        Target(
            "odor_marl/plume/wind.py",
            ("tests/test_plume_analytic.py", "tests/test_known_world.py", "tests/test_plume_batch.py",
             "tests/test_wind_kernel.py"),
        ),  # fmt: skip
    )
}


@dataclass(frozen=True)
class Equivalent:
    """A surviving mutant that cannot change observable behaviour: its function (``Class.method`` or
    ``function``), the text of the mutated line as mutmut writes it, and why. Matched by content, not
    by mutmut's mutant number (which shifts when the function changes)."""

    function: str
    mutated: str
    reason: str


_TAN_PERIOD = "tan has period pi, so tan(pi (rnd -/+ 0.5 -/+ 1)) = tan(pi (rnd - 0.5)); only the rounding differs"
#: Reasons shared by the wind module's equivalent mutants.
_WIND = {
    'tap': "the fifth tap's indices are computed and never used",
    'neg': 'numpy infers a dimension from any negative size, not only -1',
    'placeholder': 'a placeholder that reset() replaces before any use',
    'counters': 'the counters become int64 or float64 holding the same integers (< 2^53), and rng casts them to uint64',
    'g0': 'g = (0, G w^2 dt): the noise enters through the velocity only, so g0 * n adds zero either way',
    'paths': 'the compiled and numpy paths are bit-identical (tests/test_wind_kernel.py)',
    'float': 'every caller passes float arrays; integer arrays give the same float64 arithmetic on both paths',
}
#: Reasons shared by the puff module's equivalent mutants.
_PUFFS = {
    'counters': 'the counters become int64 or float64 holding the same integers (< 2^53), and rng casts them to uint64',
    'tie': 'differs only when a uniform equals a Poisson CDF value exactly, a chance of ~1e-16 per draw',
    'dead': 'the one extra slot marked new lies past n_live: a dead slot in every world',
    'edge': "differs only for a puff exactly on the area's edge, a chance of ~0 with continuous noise",
    'axes': 'draws normals no axis uses; the counters are slot * 3 + axis, so the used axes keep their numbers',
    'defaults': "numpy's defaults: argsort and take_along_axis work on the last axis (1 here), and kind is case-blind",
    'floats': 'PlumeConfig stores the sources as floats',
    'placeholder': 'a placeholder that reset() or resize() replaces before any use',
    'table': 'a longer table only adds entries equal to 1.0, which no uniform in (0, 1) exceeds',
    'float_in': 'every caller passes float arrays; integer arrays give the same float64 arithmetic',
}
EQUIVALENT: dict[str, list[Equivalent]] = {
    "odor_marl/plume/puffs.py": [
        Equivalent(
            "PuffSet.concentration_at",
            "expo = np.where(expo >= -0.5 * cfg.conc_cutoff**2, expo, -np.inf)  # batches bit-identical",
            "differs only for a puff exactly at the cut-off distance, a chance of ~0 with continuous positions",
        ),
        Equivalent(
            'PuffSet.__init__',
            'self.src_xy = np.array(config.sources, dtype=None)  # (K, 2)',
            _PUFFS['floats'],
        ),
        Equivalent('PuffSet.__init__', 'self.src_xy = np.array(config.sources, )  # (K, 2)', _PUFFS['floats']),
        Equivalent('PuffSet.__init__', 'self.resize(1)', _PUFFS['placeholder']),
        Equivalent(
            'PuffSet._release_cdf',
            'n = int(lam.max() + 13 * np.sqrt(lam.max()) + 20)  # P(count >= n) < 1e-20',
            _PUFFS['table'],
        ),
        Equivalent(
            'PuffSet._release_cdf',
            'n = int(lam.max() + 12 * np.sqrt(lam.max()) + 21)  # P(count >= n) < 1e-20',
            _PUFFS['table'],
        ),
        Equivalent(
            'PuffSet.concentration_at',
            '_concentration_compiled(self.data, self.n_live, np.asarray(qx, dtype=None), np.asarray(qy,'
            ' dtype=float),',
            _PUFFS['float_in'],
        ),
        Equivalent(
            'PuffSet.concentration_at',
            '_concentration_compiled(self.data, self.n_live, np.asarray(qx, ), np.asarray(qy, '
            'dtype=float),',
            _PUFFS['float_in'],
        ),
        Equivalent(
            'PuffSet.concentration_at',
            '_concentration_compiled(self.data, self.n_live, np.asarray(qx, dtype=float), '
            'np.asarray(qy, dtype=None),',
            _PUFFS['float_in'],
        ),
        Equivalent(
            'PuffSet.concentration_at',
            '_concentration_compiled(self.data, self.n_live, np.asarray(qx, dtype=float), '
            'np.asarray(qy, ),',
            _PUFFS['float_in'],
        ),
        Equivalent(
            'PuffSet.release',
            'counters = np.asarray(step, dtype=None)[:, None] * np.uint64(k) + np.arange(k, '
            'dtype=np.uint64)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.release',
            'counters = np.asarray(step, )[:, None] * np.uint64(k) + np.arange(k, dtype=np.uint64)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.release',
            'counters = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(k) + np.arange(k, '
            'dtype=None)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.release',
            'counters = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(k) + np.arange(k, )',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'slots = np.asarray(step, dtype=None)[:, None] * np.uint64(cfg.max_puffs) + np.arange(w, '
            'dtype=np.uint64)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'slots = np.asarray(step, )[:, None] * np.uint64(cfg.max_puffs) + np.arange(w, '
            'dtype=np.uint64)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'slots = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(cfg.max_puffs) + '
            'np.arange(w, dtype=None)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'slots = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(cfg.max_puffs) + '
            'np.arange(w, )',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'counters = slots[..., None] * np.uint64(3) + np.arange(n_axes, dtype=None)  # (B, w, axes)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.transport',
            'counters = slots[..., None] * np.uint64(3) + np.arange(n_axes, )  # (B, w, axes)',
            _PUFFS['counters'],
        ),
        Equivalent(
            'PuffSet.release',
            'counts = (u[..., None] >= self._release_cdf(dt)[None]).sum(axis=-1)  # inverse Poisson CDF',
            _PUFFS['tie'],
        ),
        Equivalent('PuffSet.release', 'new = (rank >= 0) & (rank <= n_new[:, None])', _PUFFS['dead']),
        Equivalent('PuffSet.transport', 'n_axes = 3 if (cfg.vertical_dispersion) or True else 2', _PUFFS['axes']),
        Equivalent('PuffSet.transport', 'n_axes = 4 if cfg.vertical_dispersion else 2', _PUFFS['axes']),
        Equivalent('PuffSet.transport', 'n_axes = 3 if cfg.vertical_dispersion else 3', _PUFFS['axes']),
        Equivalent(
            'PuffSet.transport',
            'keep = (x > cfg.x_min) & (x <= cfg.x_max) & (y >= cfg.y_min) & (y <= cfg.y_max)',
            _PUFFS['edge'],
        ),
        Equivalent(
            'PuffSet.transport',
            'keep = (x >= cfg.x_min) & (x < cfg.x_max) & (y >= cfg.y_min) & (y <= cfg.y_max)',
            _PUFFS['edge'],
        ),
        Equivalent(
            'PuffSet.transport',
            'keep = (x >= cfg.x_min) & (x <= cfg.x_max) & (y > cfg.y_min) & (y <= cfg.y_max)',
            _PUFFS['edge'],
        ),
        Equivalent(
            'PuffSet.transport',
            'keep = (x >= cfg.x_min) & (x <= cfg.x_max) & (y >= cfg.y_min) & (y < cfg.y_max)',
            _PUFFS['edge'],
        ),
        Equivalent('PuffSet.transport', 'order = np.argsort(~keep, kind="stable")', _PUFFS['defaults']),
        Equivalent('PuffSet.transport', 'order = np.argsort(~keep, axis=1, kind="STABLE")', _PUFFS['defaults']),
        Equivalent(
            'PuffSet.transport',
            'self.data[:, :, :w] = np.take_along_axis(self.data[:, :, :w], order[None], )',
            _PUFFS['defaults'],
        ),
    ],
    "odor_marl/plume/wind.py": [
        Equivalent('_bicubic_numpy', 'cols = [np.clip(ix + k - 1, 0, n_x - 1) for k in range(5)]', _WIND['tap']),
        Equivalent('_bicubic_numpy', 'rows = [np.clip(iy + k - 1, 0, n_y - 1) for k in range(5)]', _WIND['tap']),
        Equivalent(
            '_set_ring_numpy',
            'corners = noise.reshape(-2, 2, 4) + mean[None, :, None]  # (B, component, corner)',
            _WIND['neg'],
        ),
        Equivalent(
            'ColouredNoise.reset',
            'z = rng.normal(key[:, None], np.arange(_INIT_COUNTERS, dtype=np.uint64)).reshape(-2, '
            '_N_CORNERS, 2)',
            _WIND['neg'],
        ),
        Equivalent('ColouredNoise.__init__', 'self.state = None', _WIND['placeholder']),
        Equivalent('ColouredNoise.__init__', 'self.state = np.zeros((1, _N_CORNERS, 2))', _WIND['placeholder']),
        Equivalent('ColouredNoise.__init__', 'self.state = np.zeros((0, _N_CORNERS, 3))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = None', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((3, 0, nx + 2, ny + 2))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((2, 1, nx + 2, ny + 2))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((2, 0, nx - 2, ny + 2))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((2, 0, nx + 3, ny + 2))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((2, 0, nx + 2, ny - 2))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self.grid = np.zeros((2, 0, nx + 2, ny + 3))', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self._noise_step = None', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self._noise_step = np.zeros(0, dtype=None)', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self._noise_step = np.zeros(0, )', _WIND['placeholder']),
        Equivalent('WindField.__init__', 'self._noise_step = np.zeros(1, dtype=np.int64)', _WIND['placeholder']),
        Equivalent(
            'ColouredNoise.reset',
            'z = rng.normal(key[:, None], np.arange(_INIT_COUNTERS, dtype=None)).reshape(-1, '
            '_N_CORNERS, 2)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.reset',
            'z = rng.normal(key[:, None], np.arange(_INIT_COUNTERS, )).reshape(-1, _N_CORNERS, 2)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'first = np.broadcast_to(np.asarray(first_step, dtype=None), key.shape)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'first = np.broadcast_to(np.asarray(first_step, ), key.shape)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'step = first[:, None] + np.arange(n_steps, dtype=None)  # (B, n_steps)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'step = first[:, None] + np.arange(n_steps, )  # (B, n_steps)',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'n = rng.normal(key[:, None, None], counters[:, :, None] + np.arange(_N_CORNERS, '
            'dtype=None))',
            _WIND['counters'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'n = rng.normal(key[:, None, None], counters[:, :, None] + np.arange(_N_CORNERS, ))',
            _WIND['counters'],
        ),
        Equivalent('WindField.reset', 'self._noise_step = np.zeros(len(key), dtype=None)', _WIND['counters']),
        Equivalent('WindField.reset', 'self._noise_step = np.zeros(len(key), )', _WIND['counters']),
        Equivalent(
            'ColouredNoise.run',
            'x, v = m00 * x + m01 * v - g0 * n[:, t], m10 * x + m11 * v + g1 * n[:, t]',
            _WIND['g0'],
        ),
        Equivalent(
            'ColouredNoise.run',
            'x, v = m00 * x + m01 * v + g0 / n[:, t], m10 * x + m11 * v + g1 * n[:, t]',
            _WIND['g0'],
        ),
        Equivalent(
            'WindField.advance',
            'step = _advance_compiled if (compiled.USE_NUMBA) and False else _advance_numpy',
            _WIND['paths'],
        ),
        Equivalent(
            'WindField.advance',
            'step = _advance_compiled if (compiled.USE_NUMBA) or True else _advance_numpy',
            _WIND['paths'],
        ),
        Equivalent(
            'WindField.velocity_at',
            'lookup = _bicubic_compiled if (compiled.USE_NUMBA) and False else _bicubic_numpy',
            _WIND['paths'],
        ),
        Equivalent(
            'WindField.velocity_at',
            'lookup = _bicubic_compiled if (compiled.USE_NUMBA) or True else _bicubic_numpy',
            _WIND['paths'],
        ),
        Equivalent(
            'WindField.velocity_at',
            'x, y = np.asarray(x, dtype=None), np.asarray(y, dtype=float)',
            _WIND['float'],
        ),
        Equivalent('WindField.velocity_at', 'x, y = np.asarray(x, ), np.asarray(y, dtype=float)', _WIND['float']),
        Equivalent(
            'WindField.velocity_at',
            'x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=None)',
            _WIND['float'],
        ),
        Equivalent('WindField.velocity_at', 'x, y = np.asarray(x, dtype=float), np.asarray(y, )', _WIND['float']),
    ],
    "odor_marl/world/actions.py": [
        Equivalent(
            "wrap_angle",
            "return (np.asarray(a) - np.pi) % (2 * np.pi) - np.pi",
            "a - pi and a + pi differ by 2 pi, which the % (2 pi) removes; only the rounding differs",
        ),
        Equivalent(
            "levy_turn",
            "spread = 2.0 * np.arctan((1.0 - alpha) / (1.0 + alpha) * np.tan(np.pi * (rnd + 0.5)))",
            _TAN_PERIOD,
        ),
        Equivalent(
            "levy_turn",
            "spread = 2.0 * np.arctan((1.0 - alpha) / (1.0 + alpha) * np.tan(np.pi * (rnd - 1.5)))",
            _TAN_PERIOD,
        ),
    ],
    "mcofis/model.py": [
        *(
            Equivalent("MCOTSK.__init__", line, "output_bounds are floats (MCOTSKConfig checks them), and torch.tensor "
                       "of Python floats is float32 by default")
            for line in ("bounds = torch.tensor(config.output_bounds, dtype=None)",
                         "bounds = torch.tensor(config.output_bounds, )")
        ),  # fmt: skip
        Equivalent(
            "MCOTSK.firing",
            "keep = torch.rand_like(log_fire) > self.config.drop_rule",
            "differs only when a float32 uniform equals drop_rule exactly, a chance of at most 2^-24 per draw",
        ),
        Equivalent(
            "MCOTSK.firing",
            'log_fire = log_fire.masked_fill(~keep, float("-INF"))',
            'float("-INF") is float("-inf")',
        ),
        Equivalent(
            "MCOTSK.forward",
            'y = torch.einsum("...M,NPM->...NP", z1, self.consequent)',
            "renaming every einsum label consistently (m, n, p to M, N, P) changes nothing",
        ),
        *(
            Equivalent(function, line, "copy_ into a float32 buffer casts float64 to float32 with the same "
                       "rounding as as_tensor(..., dtype=torch.float32) does")
            for function, line in (
                ("MCOTSK.fit_scaling", "self.input_mean.copy_(torch.as_tensor(inputs.mean(0), dtype=None))"),
                ("MCOTSK.fit_scaling", "self.input_mean.copy_(torch.as_tensor(inputs.mean(0), ))"),
                ("MCOTSK.fit_scaling",
                 "self.input_std.copy_(torch.as_tensor(np.maximum(inputs.std(0), 1e-8), dtype=None))"),
                ("MCOTSK.fit_scaling", "self.input_std.copy_(torch.as_tensor(np.maximum(inputs.std(0), 1e-8), ))"),
                ("MCOTSK.init_grid", "self.input_mean.copy_(torch.as_tensor(b.mean(1), dtype=None))"),
                ("MCOTSK.init_grid", "self.input_mean.copy_(torch.as_tensor(b.mean(1), ))"),
                ("MCOTSK.init_grid", "self.input_std.copy_(torch.as_tensor((b[:, 1] - b[:, 0]) / 2, dtype=None))"),
                ("MCOTSK.init_grid", "self.input_std.copy_(torch.as_tensor((b[:, 1] - b[:, 0]) / 2, ))"),
                ("MCOTSK.init_grid", "self.centres.copy_(torch.as_tensor(np.repeat(grid[:, None], "
                 "self.config.n_inputs, 1), dtype=None))"),
                ("MCOTSK.init_grid", "self.centres.copy_(torch.as_tensor(np.repeat(grid[:, None], "
                 "self.config.n_inputs, 1), ))"),
                ("MCOTSK.init_kmeans", "self.centres.copy_(torch.as_tensor(centres, dtype=None))"),
                ("MCOTSK.init_kmeans", "self.centres.copy_(torch.as_tensor(centres, ))"),
            )
        ),  # fmt: skip
        *(
            Equivalent("MCOTSK.init_grid", line, "float bounds give float64 either way; integer bounds give int64, "
                       "whose mean and half-range are the same float64 values")
            for line in ("b = np.asarray(bounds, dtype=None)", "b = np.asarray(bounds, )")
        ),  # fmt: skip
    ],
    "mcofis/algorithms/ddpg.py": [
        Equivalent(
            "Critic.forward",
            "return self.net(torch.cat([s, a], dim=+1))[..., 0]",
            "the critic's inputs are (batch, features): dim 1 is the last dim",
        ),
        Equivalent(
            "DDPG.observe",
            "step.terminated[rows].astype(None))  # fmt: skip",
            "ReplayBuffer.add assigns into its float32 arrays, which casts the float64 flags to the same 0.0 / 1.0",
        ),
        Equivalent(
            "DDPG.update",
            "actor_loss = -self.q(self.critics[:2], s, self.actor(s))[0].mean()",
            "[0] takes the first critic's estimate either way; the second is computed and discarded",
        ),
    ],
    "odor_marl/evaluation/monte_carlo.py": [
        *(
            Equivalent("describe", line, "integer values give the same float64 percentiles, mean and std")
            for line in ("v = np.asarray(values, dtype=None)", "v = np.asarray(values, )")
        ),
        Equivalent(
            "describe",
            'return {k: float("NAN") for k in ("n", "median", "q1", "q3", "mean", "mean_low", "mean_high")} | {"n": 0}',
            'float("NAN") is float("nan")',
        ),
        *(
            Equivalent("describe", line, "with one value t.ppf(0.975, 0) and std(ddof=1) are NaN: the same NaN")
            for line in (
                'half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size) if (v.size > 1) or True '
                'else float("nan")',
                'half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size) if v.size >= 1 '
                'else float("nan")',
                'half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 '
                'else float("NAN")',
            )
        ),
        Equivalent(
            "paired_test",
            'out["steps_p_value"] = float(stats.wilcoxon(da, db).pvalue) if (np.any(da != db)) or True else 1.0',
            "scipy's wilcoxon gives p = 1 when every difference is zero, the value the guard returns",
        ),
        Equivalent(
            "mcnemar",
            "p = stats.binomtest(only_a, only_a + only_b, ).pvalue if only_a + only_b else 1.0",
            "0.5 is binomtest's default p",
        ),
        Equivalent(
            "mcnemar",
            "p = stats.binomtest(only_a, only_a + only_b, 0.5).pvalue if only_a - only_b else 1.0",
            "with as many discordant pairs each way the exact two-sided p is 1 (checked for 1-399 pairs each way); "
            "with none both give 1",
        ),
        *(
            Equivalent("save_results", f'with atomic_path(folder / "{name}") as tmp, tmp.open("w", {arg}) as f:',
                       "on POSIX text mode writes \\n as \\n and csv's \\r\\n line ends pass through: the "
                       "same bytes (Windows would differ)")
            for name in ("trials.csv", "sources.csv")
            for arg in ("newline=None", "")
        ),  # fmt: skip
    ],
    "odor_marl/world/core.py": [
        *(
            Equivalent(
                "SearchCore._outcomes",
                f"newly = near.any(axis=1) & (self.found_by {op})",
                "near already requires found_by < 0, so near.any(axis=1) implies it: the second test is redundant",
            )
            for op in ("<= 0", "< 1")
        ),
        Equivalent(
            "SearchCore._step_numpy",
            "actions = np.minimum(np.maximum(np.where(act[..., None], actions, 1.0), -1.0), 1.0)  # np.clip, faster",
            "finished robots' decoded heading and length are discarded by np.where(act, ...) either way",
        ),
        *(
            Equivalent(
                "SearchCore._step_numpy",
                line,
                "the counters become float64 holding the same integers (< 2^53), and uniform() casts them back "
                "to uint64",
            )
            for line in (
                "rnd = uniform(self._keys[:, _LEVY, None, None], counters * np.uint64(2) + np.arange(2, dtype=None))",
                "rnd = uniform(self._keys[:, _LEVY, None, None], counters * np.uint64(2) + np.arange(2, ))",
            )
        ),
        Equivalent(
            "SearchCore._step_numpy",
            "rnd = uniform(self._keys[:, _LEVY, None, None], counters * np.uint64(2) + np.arange(3, dtype=np.uint64))",
            "draws a third number per robot that decode never reads; the counter-based generator has no "
            "state, so rnd[..., 0] and rnd[..., 1] are unchanged",
        ),
    ],
}


@dataclass
class Outcome:
    target: Target
    counts: dict[str, int] = field(default_factory=dict)
    not_killed: list[dict] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def score(self) -> float:
        tested = self.counts.get("total", 0) - self.counts.get("skipped", 0)
        return self.counts.get("killed", 0) / tested if tested else float("nan")


def tree_files() -> list[str]:
    """The files git knows about in the working tree (tracked, and untracked but not ignored)."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         check=True, capture_output=True).stdout.decode()  # fmt: skip
    return sorted({f for f in out.split("\0") if f and (ROOT / f).is_file()})


def toml_list(values: list[str]) -> str:
    return "[" + ", ".join(json.dumps(v) for v in values) + "]"


def mutmut_config(target: Target, tests: list[str], deselect: list[str], top_level: list[str]) -> str:
    """The ``[tool.mutmut]`` section: mutate one file of the packages, select the target's test files."""
    also_copy = [p for p in top_level if p not in PACKAGES and p not in ("tests", "pyproject.toml")]
    return "\n".join([
        "",
        "[tool.mutmut]",
        f"source_paths = {toml_list(list(PACKAGES))}",
        f"only_mutate = {toml_list([target.path])}",
        f"also_copy = {toml_list(also_copy)}",
        f"pytest_add_cli_args_test_selection = {toml_list(tests + [a for d in deselect for a in ('--deselect', d)])}",
        f"pytest_add_cli_args = {toml_list(['-p', 'no:cacheprovider'])}",
        "use_git_change_detection = false",
        "",
    ])  # fmt: skip


def strip_mutmut_section(text: str) -> str:
    """The pyproject.toml text without any ``[tool.mutmut]`` table (ours replaces it)."""
    out, skipping = [], False
    for line in text.splitlines(keepends=True):
        if re.match(r"\s*\[", line):
            skipping = re.match(r"\s*\[\s*tool\.mutmut\s*\]", line) is not None
        if not skipping:
            out.append(line)
    return "".join(out)


def prepare(work: Path, target: Target, tests: list[str], deselect: list[str]) -> None:
    """Copy the tree to ``work`` and write the mutmut configuration there."""
    files = tree_files()
    for f in files:
        dest = work / f
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, dest)
    missing = [t for t in tests if not (work / t.split("::")[0]).exists()]
    if missing:
        raise SystemExit(f"test files not found: {', '.join(missing)}")
    top_level = sorted({f.split("/")[0] for f in files})
    pyproject = work / "pyproject.toml"
    config = mutmut_config(target, tests, deselect, top_level)
    pyproject.write_text(strip_mutmut_section(pyproject.read_text()) + config)


def run_logged(cmd: list[str], cwd: Path, log: Path, env: dict[str, str], echo: bool) -> int:
    """Run ``cmd``, echo its output (spinner included) and keep its lines (without the spinner) in ``log``."""
    with log.open("w") as out, subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                                stderr=subprocess.STDOUT) as proc:  # fmt: skip
        pending = ""
        assert proc.stdout is not None
        while chunk := os.read(proc.stdout.fileno(), 65536):
            text = chunk.decode(errors="replace")
            if echo:
                sys.stdout.write(text)
                sys.stdout.flush()
            pending += text
            *lines, pending = pending.split("\n")
            out.writelines(line.rpartition("\r")[2] + "\n" for line in lines)
        out.write(pending.rpartition("\r")[2])
        return proc.wait()


def mutmut(args: list[str], cwd: Path, env: dict[str, str]) -> str:
    res = subprocess.run([sys.executable, "-c", MUTMUT, *args], cwd=cwd, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"mutmut {' '.join(args)} failed:\n{res.stdout}\n{res.stderr}")
    return res.stdout


def mutated_lines(diff: str) -> list[str]:
    return [line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]


def function_of(target: Target, mutant: str) -> str:
    """``Class.method`` or ``function`` of a mutant name."""
    key = mutant[len(target.module) + 1 :].partition("__mutmut_")[0]
    return key[2:] if key.startswith("x_") else key[1:].strip(SEP).replace(SEP, ".")


def explanation(target: Target, mutant: str, diff: str) -> str | None:
    added = mutated_lines(diff)
    for e in EQUIVALENT.get(target.path, []):
        if e.function == function_of(target, mutant) and any(e.mutated == line for line in added):
            return e.reason
    return None


STATUSES = ("killed", "survived", "timeout", "suspicious", "segfault", "no tests", "skipped", "not checked",
            "caught by type check", "check was interrupted by user")  # fmt: skip


def collect(target: Target, work: Path, env: dict[str, str]) -> tuple[dict[str, int], list[dict]]:
    """Counts by status and the mutants not killed (with diffs), from ``mutmut results`` and ``show``."""
    status: dict[str, str] = {}
    for line in mutmut(["results", "--all", "true"], work, env).splitlines():
        m = re.match(r"\s+(\S+): (.+)$", line)
        if m and target.selects(m.group(1)):
            status[m.group(1)] = m.group(2).strip()
    counts = {s.replace(" ", "_"): 0 for s in STATUSES}
    for s in status.values():
        counts[s.replace(" ", "_")] = counts.get(s.replace(" ", "_"), 0) + 1
    counts["total"] = len(status)
    not_killed = []
    for name, s in sorted(status.items(), key=lambda kv: _natural(kv[0])):
        if s == "killed":
            continue
        diff = mutmut(["show", name], work, env).partition("\n")[2].strip("\n")
        not_killed.append({"name": name, "status": s, "diff": diff, "equivalent": explanation(target, name, diff)})
    return counts, not_killed


def _natural(name: str) -> tuple:
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def run_target(target: Target, args: argparse.Namespace) -> Outcome:
    tests = args.tests or list(target.tests)
    deselect = [] if args.tests else list(target.deselect)
    work = Path(tempfile.mkdtemp(prefix=f"mutation-{target.module}-"))
    RESULTS.mkdir(parents=True, exist_ok=True)
    log = RESULTS / f"{target.module}.log"
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(var, "1")  # the mutants run in forked workers: one thread each
    env.pop("PYTHONPATH", None)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    outcome = Outcome(target)
    print(
        f"\n=== {target.path}{' (' + target.note + ')' if target.note else ''}: tests {' '.join(tests)}"
        + "".join(f" --deselect {d}" for d in deselect)
    )
    print(f"    working copy {work}, log {log}")
    try:
        prepare(work, target, tests, deselect)
        cmd = [sys.executable, "-c", MUTMUT, "run", "--max-children", str(args.max_children), *target.patterns()]
        start = time.monotonic()
        rc = run_logged(cmd, work, log, env, echo=not args.quiet)
        outcome.wall_s = time.monotonic() - start
        if rc != 0:
            print(log.read_text()[-4000:])
            raise SystemExit(f"mutmut run failed (exit {rc}) on {target.path}; see {log}")
        outcome.counts, outcome.not_killed = collect(target, work, env)
    finally:
        if args.keep:
            print(f"    kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    report(outcome)
    write_json(outcome, tests, deselect, args)
    return outcome


def report(o: Outcome) -> None:
    c = o.counts
    print(f"\n--- {o.target.path}: {c['total']} mutants, {c['killed']} killed, {c['survived']} survived, "
          f"{c['timeout']} timeout, {c['suspicious']} suspicious, {c['no_tests']} no tests, {c['skipped']} skipped; "
          f"score {100 * o.score:.1f} % ({o.wall_s / 60:.1f} min)")  # fmt: skip
    for m in o.not_killed:
        note = f"  [equivalent: {m['equivalent']}]" if m["equivalent"] else ""
        print(f"\n{m['name']}: {m['status']}{note}\n{m['diff']}")


def summary(o: Outcome) -> dict:
    """The counts, scores and not-killed mutants of an outcome, as written to the JSON file."""
    explained = sum(1 for m in o.not_killed if m["status"] == "survived" and m["equivalent"])
    tested = o.counts["total"] - o.counts["skipped"]
    return {
        "counts": o.counts, "score": o.score, "survivors_explained_equivalent": explained,
        "score_without_equivalent": o.counts["killed"] / (tested - explained) if tested > explained else None,
        "not_killed": o.not_killed,
    }  # fmt: skip


def write_json(o: Outcome, tests: list[str], deselect: list[str], args: argparse.Namespace) -> None:
    data = {
        "module": o.target.module, "path": o.target.path, "functions": list(o.target.functions),
        "tests": tests, "deselected": deselect, "mutmut": metadata.version("mutmut"), "max_children": args.max_children,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "wall_s": round(o.wall_s, 1),
        **summary(o),
    }  # fmt: skip
    (RESULTS / f"{o.target.module}.json").write_text(json.dumps(data, indent=2) + "\n")


def rescore(target: Target) -> Outcome:
    """Re-apply ``EQUIVALENT`` to the saved results of ``target`` (no mutmut run) and rewrite its JSON."""
    path = RESULTS / f"{target.module}.json"
    if not path.exists():
        raise SystemExit(f"no saved results for {target.path} ({path}); run the module first")
    data = json.loads(path.read_text())
    o = Outcome(target, data["counts"], data["not_killed"], data["wall_s"])
    for m in o.not_killed:
        m["equivalent"] = explanation(target, m["name"], m["diff"])
    report(o)
    data.update(summary(o))
    path.write_text(json.dumps(data, indent=2) + "\n")
    return o


def table(outcomes: list[Outcome]) -> None:
    print(f"\n{'module':32} {'total':>6} {'killed':>6} {'surv.':>6} {'t/o':>5} {'susp.':>5} {'no t.':>5} "
          f"{'skip':>5} {'score':>7} {'expl.':>5} {'min':>6}")  # fmt: skip
    for o in outcomes:
        c = o.counts
        expl = sum(1 for m in o.not_killed if m["status"] == "survived" and m["equivalent"])
        print(f"{o.target.path:32} {c['total']:6} {c['killed']:6} {c['survived']:6} {c['timeout']:5} "
              f"{c['suspicious']:5} {c['no_tests']:5} {c['skipped']:5} {100 * o.score:6.1f}% {expl:5} "
              f"{o.wall_s / 60:6.1f}")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("modules", nargs="*", help="module files, e.g. odor_marl/world/actions.py (see --list)")
    parser.add_argument("--all", action="store_true", help="every module in TARGETS, one after the other")
    parser.add_argument("--list", action="store_true", help="print the modules and their test files")
    parser.add_argument("--tests", nargs="+", help="test files (or node ids) to use instead of the module's own")
    parser.add_argument("--max-children", type=int, default=os.cpu_count() or 1, help="parallel mutant workers")
    parser.add_argument("--keep", action="store_true", help="keep the temporary working copy")
    parser.add_argument("--quiet", action="store_true", help="do not echo mutmut's progress")
    parser.add_argument("--rescore", action="store_true",
                        help="no run: re-apply EQUIVALENT to the saved results/mutation/<module>.json")  # fmt: skip
    args = parser.parse_args(argv)
    if args.list:
        for t in TARGETS.values():
            print(f"{t.path}{' (' + t.note + ')' if t.note else ''}: {' '.join(t.tests)}")
        return
    try:
        metadata.version("mutmut")
    except metadata.PackageNotFoundError:
        if not args.rescore:
            raise SystemExit(f"mutmut is not installed: {sys.executable} -m pip install mutmut") from None
    names = list(TARGETS) if args.all else [str(Path(m).as_posix()) for m in args.modules]
    if not names:
        parser.error("name a module or give --all")
    unknown = [n for n in names if n not in TARGETS]
    if unknown:
        parser.error(f"unknown module(s) {', '.join(unknown)}; choose from {', '.join(TARGETS)}")
    outcomes = [rescore(TARGETS[n]) if args.rescore else run_target(TARGETS[n], args) for n in names]
    table(outcomes)


if __name__ == "__main__":
    main()
