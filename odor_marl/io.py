"""Atomic file writes (results appear whole or not at all, even if a run is killed mid-write), one writer per
folder, and the one bounded reader of the JSON files the project reads back."""

from __future__ import annotations

import errno
import fcntl
import json
import shutil
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) to write to; rename it onto ``path`` on success.

    Creates the parent folder; on an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        yield tmp
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def writer_lock(path: Path) -> Iterator[None]:
    """Hold ``.NAME.lock`` beside ``path`` (an advisory ``flock``) while one writer works; a second writer into
    the same folder is refused at once (e.g. instead of mixing its plume realisations into the first's)."""
    lock = path.with_name(f".{path.name}.lock")
    with open(lock, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"{path} is being written by another process ({lock} is locked)") from None
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)
            fcntl.flock(handle, fcntl.LOCK_UN)


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2))
    return Path(path)


#: The largest JSON file read back (bytes): a unit of 20 policies x 5,000 trials is a few MB.
MAX_JSON_BYTES = 1 << 28


def read_json(path: str | Path, max_bytes: int = MAX_JSON_BYTES) -> Any | None:
    """The JSON in ``path``, or None when it is missing, not a regular file (a FIFO, a device, a folder), larger
    than ``max_bytes`` or not JSON: a cache reads None as "recompute", a data reader refuses it by name."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > max_bytes:
            return None
        return json.loads(path.read_text())
    except (OSError, ValueError):  # unreadable, not UTF-8, not JSON
        return None


def save_tensors(path: str | Path, kind: str, version: int, payload: dict) -> Path:
    """Write ``payload`` (tensors, numbers, strings, lists, dicts) as a torch file tagged with its ``kind``
    and format ``version``, atomically."""
    import torch

    with atomic_path(path) as tmp:
        try:
            torch.save({"kind": kind, "version": version, **payload}, tmp)
        except RuntimeError as err:  # torch reports a full disk as "enforce fail ... unexpected pos"
            free = shutil.disk_usage(tmp.parent).free
            raise OSError(errno.ENOSPC, f"could not write {path} ({free / 2**20:.0f} MiB free on its disk: "
                                        f"{str(err).strip().splitlines()[0][:80]})") from None  # fmt: skip
    return Path(path)


def load_tensors(path: str | Path, kind: str, version: int, legacy: tuple[str, ...] = ()) -> dict:
    """Read a file written by ``save_tensors`` as data only (``weights_only``: no code runs); a missing,
    truncated, foreign or other-version file raises ``ValueError`` (or ``FileNotFoundError``) naming it.
    ``legacy``: the keys of an untagged file written before the tags existed, read as version 0."""
    import pickle
    import zipfile

    import torch

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(f"{path} is not a readable {kind} file ({first})") from None
    if legacy and isinstance(data, dict) and "kind" not in data and set(data) == set(legacy):
        return {"kind": kind, "version": 0, **data}
    if not isinstance(data, dict) or data.get("kind") != kind:
        raise ValueError(f"{path} is not a {kind} file")
    if data.get("version") != version:
        raise ValueError(f"{path} is a {kind} file of format version {data.get('version')}, not {version}")
    return data
