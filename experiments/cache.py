"""The studies' one cache: a stage of work is done when its folder's ``stage.json`` holds the settings it was made
with (and the numeric code paths, ``odor_marl.numerics``) and its outputs exist, so a study resumes where it
stopped and recomputes whatever its settings changed. ``cached_unit``: a study unit's plain-data result
(``unit.json``), computed once per settings; ``cached_json``: one value in a JSON file beside its key (a tuned
teacher, a blind search)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from odor_marl import numerics
from odor_marl.io import write_json


class Stage:
    """One cached stage: done when ``stage.json`` holds these settings (and the numeric code paths) and the outputs
    exist; ``finish`` marks it done (after its outputs are written)."""

    def __init__(self, folder: Path, settings: dict, outputs: list[str]) -> None:
        self.settings = json.loads(json.dumps({**settings, "numerics": numerics.record()}))
        self.folder, self.outputs = folder, outputs

    @property
    def done(self) -> bool:
        marker = self.folder / "stage.json"
        same = marker.exists() and json.loads(marker.read_text()) == self.settings
        return same and all((self.folder / o).exists() for o in self.outputs)

    def finish(self) -> None:
        write_json(self.folder / "stage.json", self.settings)


def cached_unit(folder: Path, settings: dict, compute: Callable[[], dict]) -> dict:
    """The unit's result in ``folder/unit.json`` if made with ``settings``, else ``compute()`` written there (files it
    writes beside go in ``folder`` too); the same plain data (what JSON keeps) either way."""
    stage = Stage(folder, settings, ["unit.json"])
    if not stage.done:
        write_json(folder / "unit.json", compute())
        stage.finish()
    return json.loads((folder / "unit.json").read_text())


def cached_json(path: Path, key: dict, field: str, compute: Callable[[], Any]) -> Any:
    """``compute()``'s value, plain data, kept in the JSON file ``path`` as ``{"key": key, field: value}``: read back
    while ``key`` (what it was made from) is the same, recomputed when it changed or the file is damaged."""
    path, key = Path(path), json.loads(json.dumps(key))
    try:
        saved = json.loads(path.read_text()) if path.exists() else None
    except ValueError:
        saved = None
    if isinstance(saved, dict) and saved.get("key") == key and field in saved:
        return saved[field]
    value = json.loads(json.dumps(compute(), default=float))
    write_json(path, {"key": key, field: value})
    return value
