"""The seed plan: which world seeds each purpose draws, in disjoint blocks, so that teacher data,
training episodes, calibration trials and test trials never share a plume realisation or a start.

A world seed (``SearchCore.reset``) is an episode seed plus the config's ``seed_offset``:

============================  ==============================================================  ===================
purpose                       world seeds                                                     where
============================  ==============================================================  ===================
teacher data, protocol seed s  s * trials + i, i < trials                                     ``paper*`` presets
training episodes, seed s      ``TRAINING_OFFSET`` + s * ``EPISODES_PER_SEED`` + e              ``mcofis.trainer``
replayed training plume        s (a teacher-data realisation: training-side only)              ``mcofis.trainer``
test trials                    ``TEST_OFFSET`` + s * trials + i, below ``CALIBRATION_FIRST``    ``*_test`` presets
calibration trials             ``TEST_OFFSET`` + ``CALIBRATION_FIRST`` + j                      calibrations
validation trials, seed s      ``TEST_OFFSET`` + ``VALIDATION_FIRST`` + s * trials + i         ablation studies
benchmark calibration         ``TEST_OFFSET`` + ``BENCHMARK_FIRST`` + j                        ``benchmark``
plume-model estimates         ``MODEL_OFFSET`` + j (the infotaxis likelihood)                  ``world.detection``
============================  ==============================================================  ===================

Validation trials let a study choose among variants without touching the test trials that the chosen
variant is then reported on.
"""

from __future__ import annotations

import numpy as np

#: ``seed_offset`` of the test presets: test and calibration trials live above it.
TEST_OFFSET = 1_000_000
#: Trial indices from here on (in a test preset) are calibration trials; test trials stay below.
CALIBRATION_FIRST = 5_000
#: The teacher's calibration used trials 5,000-6,199; the world's calibration starts here.
WORLD_CALIBRATION_FIRST = 10_000
#: The ceiling search's calibration trials start here (after the world's calibration trials).
CEILING_FIRST = 20_000
#: The benchmark's calibration trials (choosing tasks, tuning baselines, picking blind policies) start here.
BENCHMARK_FIRST = 30_000
#: Validation trials (for choosing among variants) start here, above every calibration trial.
VALIDATION_FIRST = 100_000
#: World seeds of the plume realisations that models of the plume are estimated from (the infotaxis
#: detection likelihood): above every trial, below every training episode.
MODEL_OFFSET = 500_000_000
#: Training episodes live above this (far above every test and calibration trial).
TRAINING_OFFSET = 10**9
#: Room for this many training episodes per seed.
EPISODES_PER_SEED = 10**6


def training_seeds(seed: int, first_episode: int, count: int) -> list[int]:
    """Episode seeds of training episodes ``first_episode``, ..., ``first_episode + count - 1`` of ``seed``."""
    if first_episode + count > EPISODES_PER_SEED:
        raise ValueError(f"at most {EPISODES_PER_SEED} training episodes per seed")
    base = TRAINING_OFFSET + seed * EPISODES_PER_SEED + first_episode
    return list(range(base, base + count))


def first_trial(block: str, seed: int, trials: int) -> int:
    """Index of the first of ``trials`` test (``block="test"``) or validation trials of protocol seed ``seed``."""
    if block not in ("test", "validation"):
        raise ValueError(f"trials = {block!r} is not one of ['test', 'validation']")
    return (0 if block == "test" else VALIDATION_FIRST) + seed * trials


def check_test_trials(seeds: int, trials: int) -> None:
    """Protocol seeds 0..seeds-1 test on trials s * trials + i: refuse a plan that reaches the calibration trials."""
    if seeds * trials > CALIBRATION_FIRST:
        raise ValueError(f"{seeds} seeds x {trials} test trials reach the calibration trials (index "
                         f"{CALIBRATION_FIRST}); use at most {CALIBRATION_FIRST // trials} seeds")  # fmt: skip


class EpisodeSeeds:
    """Each world's sequence of episode seeds, as a ParallelEnv reset with ``reset(seed=s)`` gives them: s
    first, then ``numpy.random.default_rng(s).integers(2**31)`` for every later episode. World b of a batch
    starts at ``first + b``, so world b of a batched env replays ``parallel_env(...)`` seeded with first + b."""

    def __init__(self, first: int, worlds: int) -> None:
        if isinstance(first, bool) or not isinstance(first, int) or not 0 <= first < 2**62 - worlds:
            raise ValueError(f"seed must be an integer in [0, 2**62 - {worlds}), got {first!r}")
        self._generators = [np.random.default_rng(first + b) for b in range(worlds)]
        self._pending = list(range(first, first + worlds))  # each world's first episode seed, until used
        self._used = np.zeros(worlds, dtype=bool)

    def next(self, worlds: np.ndarray) -> np.ndarray:
        """The next episode seed of each of ``worlds`` (indices)."""
        out = []
        for w in np.asarray(worlds, dtype=np.int64):
            out.append(self._pending[w] if not self._used[w] else int(self._generators[w].integers(2**31)))
            self._used[w] = True
        return np.array(out, dtype=np.int64)
