"""``python -m odor_marl.run SCRIPT [ARGS]``: run a script with the pinned numeric code paths, whatever it imports
first.

The pinning (``odor_marl.numerics``) must be set before numpy and torch load, and a script that imports either
before ``odor_marl`` keeps their native paths (a warning says so). This launcher imports ``odor_marl`` (so pins)
and then runs ``SCRIPT`` as ``__main__`` with ``ARGS`` as its ``sys.argv[1:]``, as ``python SCRIPT ARGS`` would;
``python -m odor_marl.run -m MODULE [ARGS]`` runs a module the same way.
"""

from __future__ import annotations

import runpy
import sys

import odor_marl  # noqa: F401  (pins before the script's imports)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or (argv[0] == "-m" and len(argv) < 2):
        print(__doc__.strip().splitlines()[0].replace("``", ""), file=sys.stderr)
        raise SystemExit(2)
    if argv[0] == "-m":
        sys.argv = argv[1:]
        runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
    else:
        sys.argv = argv
        runpy.run_path(argv[0], run_name="__main__")


if __name__ == "__main__":
    main()
