"""Counter-based random numbers, one independent stream per world and purpose.

A batch of B worlds must behave as B separate simulations: world b of a batch gives bit-identical
results to the same seed run alone. With one ``numpy.random.Generator`` per world that needs a
Python loop over worlds on every draw; a counter-based generator does not. Every random number is
a hash of (world key, stream, counter), so a batch draws all worlds' numbers in one vectorised call,
and any number can be recomputed from its coordinates alone.

The hash is SplitMix64 (Steele, Lea & Flood 2014) applied to ``key + (counter + 1) * GAMMA``, the
construction SplitMix64 itself uses to walk its state; it passes BigCrush on such sequences.
Keys are 64-bit hashes of (seed, stream); two keys' sequences overlap only if their difference is a
multiple of GAMMA within the drawn range, a chance of about 2^-64 per draw.

``uniform`` runs as a numba ufunc (integer hash, one exact int-to-float conversion: bit-identical to the
numpy reference) unless ``odor_marl.plume.compiled`` selects numpy; ``uniform_scalar`` and ``normal_scalar``
are the per-number versions the compiled plume step calls.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numba
import numpy as np
from numba.extending import get_cython_function_address
from scipy.special import ndtri

from odor_marl.plume import compiled

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = (np.uint64(s) for s in (30, 27, 31, 11))
_ONE = np.uint64(1)
_TWO_M53 = 2.0**-53


def mix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser on a uint64 array (wrapping arithmetic)."""
    z = np.asarray(z, dtype=np.uint64)
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


def stream_keys(seeds: np.ndarray, n_streams: int, first: int = 0) -> np.ndarray:
    """Keys of shape (B, n_streams) uint64 of streams first, ..., first + n_streams - 1 for B seeds >= 0.

    Stream numbers in use: 0-2 the plume (wind noise, release, transport), 3-5 the robots (start poses,
    Levy steps, sensor noise), 6 the sensor noise of a detection-map estimate (``odor_marl.world.detection``).
    """
    seeds = np.asarray(seeds, dtype=np.int64)
    if np.any(seeds < 0):
        raise ValueError(f"seed must be >= 0, got {seeds[seeds < 0][0]}")
    s = mix64(seeds.astype(np.uint64) * _GAMMA + np.uint64(0x5851F42D4C957F2D))
    streams = np.arange(first + 1, first + n_streams + 1, dtype=np.uint64)
    return mix64(s[:, None] ^ mix64(streams * _GAMMA)[None, :])


def uniform(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """Uniform floats in the open interval (0, 1), one per element of broadcast(key, counter)."""
    key, counter = np.asarray(key, dtype=np.uint64), np.asarray(counter, dtype=np.uint64)
    if compiled.USE_NUMBA:
        return _uniform_compiled(key, counter)
    z = mix64(key + (counter + _ONE) * _GAMMA)
    return ((z >> _S11).astype(np.float64) + 0.5) * _TWO_M53


@numba.njit(cache=True)
def uniform_scalar(key: np.uint64, counter: np.uint64) -> float:
    """``uniform`` for one (key, counter), compiled: the same uint64 operations (wrapping) as the numpy code."""
    z = key + (counter + _ONE) * _GAMMA
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return (np.float64(z >> _S11) + 0.5) * _TWO_M53


@numba.vectorize(["float64(uint64, uint64)"], cache=True)
def _uniform_compiled(key: np.uint64, counter: np.uint64) -> np.float64:
    """``uniform``'s numpy reference per element, as a ufunc."""
    return uniform_scalar(key, counter)


# scipy's own ndtri (the function behind ``scipy.special.ndtri``), called from compiled code by its C address:
# bit-identical to the numpy path. Linked by symbol name, so the kernels that call it can be cached.
llvm.add_symbol("odor_marl_ndtri", get_cython_function_address("scipy.special.cython_special", "ndtri"))
_ndtri = numba.types.ExternalFunction("odor_marl_ndtri", numba.types.float64(numba.types.float64, numba.types.intc))


@numba.njit(cache=True)
def normal_scalar(key: np.uint64, counter: np.uint64) -> float:
    """``normal`` for one (key, counter), compiled."""
    return _ndtri(uniform_scalar(key, counter), 0)


def normal(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """Standard normal floats (inverse-CDF transform of ``uniform``)."""
    return ndtri(uniform(key, counter))
