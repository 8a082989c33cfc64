"""The switch between the numba-compiled plume kernels and their numpy references (bit-identical results).

Compiled: the whole puff step of ``FilamentPlume`` (``kernel.run_steps``: corner noise, wind steps, release,
transport), the wind steps alone (``wind._advance_compiled``), the wind lookup (``wind._bicubic_compiled``) and
the uniform random numbers (``rng._uniform_compiled``). ``ODOR_MARL_NO_NUMBA=1`` in the environment when the
package is imported, or ``compiled.USE_NUMBA = False`` at run time, selects the numpy references: slower,
kept as the readable statement of what the kernels compute and as their test oracle.

Batches of several worlds run their worlds in numba's threads (``numba.set_num_threads``; results do not
depend on the count). numba's thread pool is its own ``workqueue`` layer unless ``NUMBA_THREADING_LAYER`` says
otherwise: its OpenMP layer shares libgomp with torch and resets torch's thread count when it starts.
"""

from __future__ import annotations

import os

import numba

#: Use the compiled kernels (True) or the numpy references (False); read at every call.
USE_NUMBA = os.environ.get("ODOR_MARL_NO_NUMBA", "") != "1"
if numba.config.THREADING_LAYER == "default":  # no choice made by the user
    numba.config.THREADING_LAYER = "workqueue"
