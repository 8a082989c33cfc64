"""The studies' one cache: a stage of work is done when its folder's ``stage.json`` holds the settings it was made
with (and the numeric code paths, ``odor_marl.numerics``) and its outputs exist, so a study resumes where it
stopped and recomputes whatever its settings changed. ``cached_unit``: a study unit's plain-data result
(``unit.json``), computed once per settings; ``cached_json``: one value in a JSON file beside its key (a tuned
teacher, a blind search). Every file is read with ``odor_marl.io.read_json`` (regular files of bounded size
only), and a cached value that its ``valid`` check refuses (edited by hand, copied from elsewhere, damaged) is
recomputed rather than reported."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from odor_marl import numerics
from odor_marl.io import read_json, write_json


class Stage:
    """One cached stage: done when ``stage.json`` holds these settings (and the numeric code paths) and the outputs
    exist; ``finish`` marks it done (after its outputs are written)."""

    def __init__(self, folder: Path, settings: dict, outputs: list[str]) -> None:
        self.settings = json.loads(json.dumps({**settings, "numerics": numerics.record()}))
        self.folder, self.outputs = folder, outputs

    @property
    def done(self) -> bool:
        same = read_json(self.folder / "stage.json") == self.settings
        return same and all((self.folder / o).is_file() for o in self.outputs)

    def finish(self) -> None:
        write_json(self.folder / "stage.json", self.settings)


def cached_unit(folder: Path, settings: dict, compute: Callable[[], dict],
                valid: Callable[[Any], bool] = lambda unit: isinstance(unit, dict)) -> dict:  # fmt: skip
    """The unit's result in ``folder/unit.json`` if made with ``settings`` and ``valid``, else ``compute()`` written
    there (files it writes beside go in ``folder`` too); the same plain data (what JSON keeps) either way."""
    stage = Stage(folder, settings, ["unit.json"])
    unit = read_json(folder / "unit.json") if stage.done else None
    if unit is None or not _holds(valid, unit):
        write_json(folder / "unit.json", compute())
        stage.finish()
        unit = read_json(folder / "unit.json")
    return unit


def _holds(valid: Callable[[Any], bool], value: Any) -> bool:
    """``valid(value)``, False where the check trips over a value of another shape."""
    try:
        return bool(valid(value))
    except (KeyError, TypeError, ValueError, AttributeError, IndexError):
        return False


def cached_json(path: Path, key: dict, field: str, compute: Callable[[], Any],
                valid: Callable[[Any], bool] = lambda value: True) -> Any:  # fmt: skip
    """``compute()``'s value, plain data, kept in the JSON file ``path`` as ``{"key": key, field: value}``: read back
    while ``key`` (what it was made from) is the same and ``valid`` holds, recomputed when it changed or the file is
    damaged."""
    path, key = Path(path), json.loads(json.dumps(key))
    saved = read_json(path)
    if isinstance(saved, dict) and saved.get("key") == key and field in saved and _holds(valid, saved[field]):
        return saved[field]
    value = json.loads(json.dumps(compute(), default=float))
    write_json(path, {"key": key, field: value})
    return value
