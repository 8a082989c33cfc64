"""Package names that load their modules on first use (PEP 562): a package's settings can be read and checked
(the command line's one-line errors) without loading torch or the compiled kernels."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module


def lazy_names(package: str, homes: dict[str, str], namespace: dict) -> tuple[Callable, Callable]:
    """A package's ``__getattr__`` and ``__dir__``: its public name ``n`` is ``homes[n]``, "module" (the name in
    that module of the package) or "module:attribute"; a loaded name stays in ``namespace``, its globals."""

    def __getattr__(name: str):
        if name not in homes:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attribute = homes[name].partition(":")
        value = getattr(import_module(f"{package}.{module}"), attribute or name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted([*namespace, *homes])

    return __getattr__, __dir__
