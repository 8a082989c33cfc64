"""The same numbers on any x86-64 machine: pin the numeric code paths the results depend on.

numpy, torch and MKL each pick the widest SIMD code their CPU offers, and those paths round differently:
on one 2-core AMD EPYC (AVX2) torch's AVX2 kernels and MKL's automatic branch gave another clone and
another DDPG run than the scalar ones, and numpy's AVX2 (x86-64-v3) loops other teacher data than its
x86-64-v2 baseline (``python -m experiments.fingerprint`` under each setting; ``tests/test_numerics.py``).
``pin()`` fixes every one of them to a path that every x86-64 CPU runs alike:

- ``ATEN_CPU_CAPABILITY=default``: torch's scalar kernels instead of its AVX2 / AVX-512 ones;
- ``MKL_CBWR=COMPATIBLE,STRICT``: MKL's conditional numerical reproducibility, the SSE2 branch that Intel
  documents as reproducible on any Intel or compatible CPU, strict also across thread counts;
- ``ONEDNN_MAX_CPU_ISA=SSE41``: oneDNN's kernels, for the operators that torch hands to it;
- ``NPY_DISABLE_CPU_FEATURES``: numpy's loops beyond its x86-64-v2 baseline (AVX2, AVX-512).

numba compiles without fastmath (no reassociation, no fused multiply-add), so its results do not depend
on the instruction set it targets. What no environment variable reaches is the C library's ``exp`` /
``log`` / ``sin``, which glibc may pick per CPU; identical bytes also need the same library versions.

The variables are read when each library loads, so ``pin()`` runs first thing when ``odor_marl`` is
imported and at the start of the ``odor-marl`` command; a library imported before that keeps its native
paths, and ``warn_if_unpinned`` says so. ``ODOR_MARL_NATIVE_NUMERICS=1`` (or true / yes / on, any case)
keeps every library's own choice (faster on some machines; the numbers then depend on the CPU); unset, empty, 0,
false, no or off pin; any other value is refused. ``record()`` says what really runs: a library loaded before
the pin is named there and the run is not recorded as pinned. This module imports nothing but the standard
library, so that it can run before numpy.
"""

from __future__ import annotations

import os
import sys
import warnings
from importlib import metadata

OPT_OUT = "ODOR_MARL_NATIVE_NUMERICS"

#: numpy's dispatched targets above its x86-64-v2 baseline (numpy >= 2.4 names them by level).
NUMPY_TARGETS_V2 = ("X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR")
NUMPY_TARGETS_V1 = ("AVX", "F16C", "FMA3", "AVX2", "AVX512F", "AVX512CD", "AVX512_KNL", "AVX512_KNM",
                    "AVX512_SKX", "AVX512_CLX", "AVX512_CNL", "AVX512_ICL", "AVX512_SPR")  # fmt: skip


def _numpy_targets() -> tuple[str, ...]:
    try:
        major, minor = (int(p) for p in metadata.version("numpy").split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return NUMPY_TARGETS_V2
    return NUMPY_TARGETS_V2 if (major, minor) >= (2, 4) else NUMPY_TARGETS_V1


def settings() -> dict[str, str]:
    """The environment variables ``pin()`` sets."""
    return {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE,STRICT", "ONEDNN_MAX_CPU_ISA": "SSE41",
            "NPY_DISABLE_CPU_FEATURES": " ".join(_numpy_targets())}  # fmt: skip


_NATIVE, _PINNED = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")


def pinned() -> bool:
    """Whether results are meant to be machine-independent: ``ODOR_MARL_NATIVE_NUMERICS`` unset or false (a
    boolean word, see the module docstring); ValueError for a value that is neither."""
    value = os.environ.get(OPT_OUT, "").strip().lower()
    if value not in _NATIVE + _PINNED:
        raise ValueError(f"{OPT_OUT} = {os.environ[OPT_OUT]!r} is neither true (1, true, yes, on: native code "
                         "paths) nor false (0, false, no, off or unset: pinned)")  # fmt: skip
    return value in _PINNED


def pin() -> None:
    """Set ``settings()`` in this process's environment (and so its children's), unless opted out."""
    if pinned():
        os.environ.update(settings())


def unpinned() -> list[str]:
    """The libraries of this process that run native code paths although pinning is on."""
    if not pinned():
        return []
    found = []
    if "numpy" in sys.modules:
        try:
            from numpy._core._multiarray_umath import __cpu_features__
        except ImportError:  # numpy < 2
            from numpy.core._multiarray_umath import __cpu_features__
        if any(__cpu_features__.get(f) for f in _numpy_targets()):
            found.append("numpy")
    if "torch" in sys.modules and sys.modules["torch"].backends.cpu.get_cpu_capability() != "DEFAULT":
        found.append("torch")
    return found


_warned: set[str] = set()


def warn_if_unpinned() -> None:
    """Warn once per library that was imported before ``pin()`` and so runs its native code paths."""
    for name in set(unpinned()) - _warned:
        _warned.add(name)
        warnings.warn(f"{name} was imported before odor_marl, so its numbers may depend on this CPU and differ from "
                      "the project's pinned figures; import odor_marl first, or run the script with `python -m "
                      f"odor_marl.run SCRIPT` (or set {OPT_OUT}=1 to accept native code paths)",
                      stacklevel=3)  # fmt: skip


def record() -> dict[str, object]:
    """For a run's resolved config (and its resume check): whether the run is pinned and the settings; a
    library that runs its native paths although pinning was asked (imported first) is listed under
    ``"native"``, and the run is then not ``"pinned"``, so its cache keys differ from a pinned run's."""
    if not pinned():
        return {"pinned": False, "settings": {}}
    native = unpinned()
    return {"pinned": not native, "settings": settings(), **({"native": native} if native else {})}


__all__ = ["OPT_OUT", "record", "pin", "pinned", "settings", "unpinned", "warn_if_unpinned"]
