"""A plume bank: M filament-plume realisations x T robot steps simulated once, stored, and replayed.

The plume does not depend on the robots, so its states at every robot step can be computed once and
read back by every episode. ``write_bank`` simulates the ``FilamentPlume`` of seeds first_seed, ...,
first_seed + M - 1 (in batches of worlds) and stores every snapshot ``RecordedPlume`` keeps, in plain
``.npy`` files (no pickle) plus ``bank.json``; ``BankPlume`` replays them through ``PlumeModel`` with the
live plume's query code, so its concentrations and wind are bit-identical to the live plume (tested).

Select a bank with ``PlumeConfig(model="bank:PATH")`` (``PATH`` a bank folder, relative to the working
directory). A world reset with seed s replays realisation (s - first_seed) mod M, which is the live plume
of seed s when s lies in [first_seed, first_seed + M) (seed mod M for the default first_seed = 0).

Layout of a bank folder (W: the most live puffs of any snapshot, T + 1 snapshots per realisation):

- ``puffs.npy``: (5, M, T + 1, W) float64, x, y, z (m), r^2 (m^2) and source index of the puff slots,
- ``n_live.npy``: (M, T + 1) int64, live puffs (the first n_live slots of a snapshot are live),
- ``wind.npy``: (2, M, T + 1, n_x + 2, n_y + 2) float64, u and v (m/s) on the wind grid with its ghost ring,
- ``digests.npy``: (M, 16) uint8, each realisation's BLAKE2b digest of its seed and its three slices
  (``realisation_digest``): a realisation moved to another index (the arrays rolled or reordered) or edited
  is refused when first replayed,
- ``bank.json``: the plume config, M, T, the interval (s), first_seed, W and the format version.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from odor_marl.checks import check_int, check_number
from odor_marl.io import read_json, write_json, writer_lock
from odor_marl.plume.config import PlumeConfig, bank_folder, steps
from odor_marl.plume.filament import MAX_SEED, FilamentPlume, PuffQueries, world_seeds
from odor_marl.plume.puffs import PuffSet
from odor_marl.plume.recorded import RecordedPlume
from odor_marl.plume.wind import WindField

FORMAT = "odor_marl.plume_bank"
VERSION = 2  # 2: per-realisation digests
#: Fields that only scale or truncate the queries: the stored states do not depend on them, so a bank
#: serves every value (the replay answers with the requesting config's).
QUERY_FIELDS = ("model", "sensor_scale", "conc_cutoff", "puff_mol_amount")
_ARRAYS = ("puffs", "n_live", "wind")
_DTYPES = {"puffs": np.float64, "n_live": np.int64, "wind": np.float64}  # the three arrays, written and read
_DIGEST_BYTES = 16
_R_SQ = 3  # row of r^2 in the puff block
#: The largest ``bank.json`` / ``job.json`` read (bytes): metadata, never data.
MAX_META_BYTES = 1 << 20
#: ``write_bank`` refuses a bank larger than this (bytes) unless told otherwise (``max_bytes``).
MAX_BANK_BYTES = 64 << 30
#: The marker a writer leaves in its ``.NAME.partial`` folder: only a folder holding it is ever deleted.
MARKER = ".odor_marl_bank_writer"


def write_bank(path: str | Path, config: PlumeConfig, realisations: int, n_intervals: int, interval: float = 1.0,
               first_seed: int = 0, progress: bool = True, batch_size: int = 32,
               max_bytes: int = MAX_BANK_BYTES) -> Path:  # fmt: skip
    """Simulate seeds first_seed, ..., first_seed + realisations - 1 for ``n_intervals`` steps of ``interval``
    s (after the warm-up) and store every snapshot in the new folder ``path``; returns ``path``.

    ``batch_size`` worlds are simulated at once and held in memory (~40 bytes x (T + 1) x live puffs
    each, ~1.4 MB per world at the paper's settings and T = 60). The bank is written into
    ``.NAME.partial`` beside ``path`` and renamed onto ``path`` when complete, one file per finished
    batch, so a killed run called again with the same arguments resumes after its last finished batch
    (other arguments start that folder afresh). ``config.model`` is not used: a bank is the filament model.
    """
    if not isinstance(config, PlumeConfig):
        raise ValueError(f"config must be a PlumeConfig, got {type(config).__name__}")
    check_int("realisations", realisations, 1, 10**7)
    check_int("n_intervals", n_intervals, 1, 10**6)
    check_number("interval", interval, config.puff_dt, 3600.0)
    steps("interval", interval, "puff_dt", config.puff_dt)
    check_int("first_seed", first_seed, 0, MAX_SEED - realisations)
    check_int("batch_size", batch_size, 1, 10_000)
    path = Path(path)
    if path.exists():
        raise ValueError(f"{path} exists; remove it or choose another folder")
    size, held = bank_bytes(config, realisations, n_intervals), bank_bytes(config, min(batch_size, realisations),
                                                                             n_intervals)  # fmt: skip
    if size > max_bytes:
        raise ValueError(f"a bank of {realisations} realisations x {n_intervals} steps would take up to "
                         f"{size / 2**30:.1f} GiB, more than max_bytes = {max_bytes / 2**30:.1f} GiB")  # fmt: skip
    if held > _memory_bytes() // 2:
        raise ValueError(f"a batch of {min(batch_size, realisations)} worlds x {n_intervals} steps would hold up to "
                         f"{held / 2**30:.1f} GiB in memory, more than half of this machine's; fewer steps or a "
                         "smaller batch_size")  # fmt: skip
    job = {"format": FORMAT, "version": VERSION, "config": config.to_dict() | {"model": "filament"},
           "realisations": int(realisations), "n_intervals": int(n_intervals), "interval": float(interval),
           "first_seed": int(first_seed), "batch_size": int(batch_size)}  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    with writer_lock(path):
        if path.exists():  # finished by another writer while this one waited for nothing: still refused
            raise ValueError(f"{path} exists; remove it or choose another folder")
        _write(path, config, job, progress)
    return path


def _write(path: Path, config: PlumeConfig, job: dict, progress: bool) -> None:
    """``write_bank``'s work, under its lock."""
    realisations, batch_size, first_seed = job["realisations"], job["batch_size"], job["first_seed"]
    n_intervals, interval = job["n_intervals"], job["interval"]
    tmp = path.with_name(f".{path.name}.partial")
    if tmp.exists() and not (tmp / MARKER).is_file():
        raise ValueError(f"{tmp} exists and was not made by write_bank; move it away (it is never deleted)")
    if tmp.exists() and read_json(tmp / "job.json", MAX_META_BYTES) != job:
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / MARKER).touch()
    write_json(tmp / "job.json", job)
    if not (tmp / "bank.json").exists():
        starts = range(0, realisations, batch_size)
        with tqdm(total=realisations, unit="realisation", desc="plume bank", disable=None if progress else True) as bar:
            for lo in starts:
                hi = min(lo + batch_size, realisations)
                if not _batch_done(tmp, lo):
                    _write_batch(tmp, lo, config, np.arange(first_seed + lo, first_seed + hi), n_intervals, interval)
                bar.update(hi - lo)
        width = _merge(tmp, config, starts, realisations, n_intervals, first_seed)
        meta = {k: v for k, v in job.items() if k != "batch_size"} | {"width": width}
        write_json(tmp / "bank.json", meta)
    for stale in [*tmp.glob("batch-*.npy"), tmp / "job.json", tmp / MARKER]:
        stale.unlink()
    tmp.rename(path)


def bank_bytes(config: PlumeConfig, realisations: int, n_intervals: int) -> int:
    """The most bytes a bank (or a batch of its worlds in memory) can take: every snapshot's wind grid,
    live-puff count and ``max_puffs`` puff slots."""
    nx, ny = config.wind_grid
    return 8 * realisations * (n_intervals + 1) * (5 * config.max_puffs + 2 * (nx + 2) * (ny + 2) + 1)


def _memory_bytes() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 40


def _batch_file(folder: Path, lo: int, name: str) -> Path:
    return folder / f"batch-{lo:09d}-{name}.npy"


def _batch_done(folder: Path, lo: int) -> bool:
    return all(_batch_file(folder, lo, name).exists() for name in _ARRAYS)


def _write_batch(folder: Path, lo: int, config: PlumeConfig, seeds: np.ndarray, n_intervals: int,
                 interval: float) -> None:  # fmt: skip
    """Simulate the worlds of ``seeds`` and write their snapshots, padded to the batch's widest, as three files."""
    live = FilamentPlume(config, len(seeds))
    live.reset(seed=seeds)
    worlds = np.arange(len(seeds))
    frames = [RecordedPlume._snapshot(live, worlds)]
    for _ in range(n_intervals):
        live.advance(interval)
        frames.append(RecordedPlume._snapshot(live, worlds))
    width = max(1, *(data.shape[-1] for data, _, _ in frames))  # one dead slot at least: no empty arrays
    arrays = {
        "puffs": _padded_puffs((5, len(seeds), n_intervals + 1, width), config),
        "n_live": np.stack([n for _, n, _ in frames], axis=1),
        "wind": np.stack([grid for _, _, grid in frames], axis=2),
    }
    for t, (data, _, _) in enumerate(frames):
        arrays["puffs"][:, :, t, : data.shape[-1]] = data
    for name in _ARRAYS:  # n_live last: its file marks the batch finished
        part = folder / f".{name}.partial.npy"
        np.save(part, arrays[name], allow_pickle=False)
        part.replace(_batch_file(folder, lo, name))


def _padded_puffs(shape: tuple[int, ...], config: PlumeConfig) -> np.ndarray:
    """Empty puff slots as ``PuffSet.resize`` makes them: zeros, r^2 = ``puff_init_r_sq``."""
    puffs = np.zeros(shape)
    puffs[_R_SQ] = config.puff_init_r_sq
    return puffs


def _merge(folder: Path, config: PlumeConfig, starts: range, realisations: int, n_intervals: int,
           first_seed: int) -> int:  # fmt: skip
    """Copy the batch files into the bank's three arrays (written through memory maps) and write each
    realisation's digest; returns W."""
    batches = [{name: np.load(_batch_file(folder, lo, name), mmap_mode="r", allow_pickle=False) for name in _ARRAYS}
               for lo in starts]  # fmt: skip
    width = max(b["puffs"].shape[-1] for b in batches)
    nx, ny = config.wind_grid
    shapes = {"puffs": (5, realisations, n_intervals + 1, width), "n_live": (realisations, n_intervals + 1),
              "wind": (2, realisations, n_intervals + 1, nx + 2, ny + 2)}  # fmt: skip
    out = {name: np.lib.format.open_memmap(folder / f"{name}.npy", mode="w+", dtype=_DTYPES[name], shape=shapes[name])
           for name in _ARRAYS}  # fmt: skip
    for lo, b in zip(starts, batches, strict=True):
        hi, w = lo + len(b["n_live"]), b["puffs"].shape[-1]
        out["puffs"][:, lo:hi, :, :w] = b["puffs"]
        out["puffs"][:, lo:hi, :, w:] = _padded_puffs((5, 1, 1, width - w), config)
        out["n_live"][lo:hi] = b["n_live"]
        out["wind"][:, lo:hi] = b["wind"]
    digests = np.lib.format.open_memmap(folder / "digests.npy", mode="w+", dtype=np.uint8,
                                        shape=(realisations, _DIGEST_BYTES))  # fmt: skip
    for r in range(realisations):
        digests[r] = realisation_digest(first_seed + r, out["puffs"][:, r], out["n_live"][r], out["wind"][:, r])
    for array in (*out.values(), digests):
        array.flush()
    return width


def realisation_digest(seed: int, puffs: np.ndarray, n_live: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """(16,) uint8: BLAKE2b of the plume seed (int64) and one realisation's puff, live-count and wind slices
    (their bytes as stored, little-endian on x86-64), so a realisation is tied to its seed."""
    h = hashlib.blake2b(np.int64(seed).tobytes(), digest_size=_DIGEST_BYTES)
    for part in (puffs, n_live, wind):
        h.update(np.ascontiguousarray(part).data)
    return np.frombuffer(h.digest(), dtype=np.uint8)


class Bank:
    """A bank folder opened read-only: ``meta`` (``bank.json``), ``config`` and the memory-mapped
    ``puffs``, ``n_live`` and ``wind`` arrays (shapes in the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        meta = read_json(self.path / "bank.json", MAX_META_BYTES)
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError(f"{self.path} is not a plume bank (no readable bank.json; write one with write_bank)")
        if meta.get("version") != VERSION:
            raise ValueError(f"{self.path} is a plume bank of format version {meta.get('version')}, not {VERSION}")
        self.meta = meta
        try:
            self.config = PlumeConfig(**meta["config"])
        except (TypeError, ValueError, KeyError) as err:
            raise ValueError(f"{self.path / 'bank.json'} holds no valid plume config ({err})") from None
        try:
            check_int("realisations", meta["realisations"], 1, 10**7)
            check_int("n_intervals", meta["n_intervals"], 1, 10**6)
            check_int("width", meta["width"], 1, 10**8)
            check_int("first_seed", meta["first_seed"], 0, MAX_SEED)
            check_number("interval", meta["interval"], self.config.puff_dt, 3600.0)
        except (KeyError, ValueError) as err:
            raise ValueError(f"{self.path / 'bank.json'} is damaged: {err}") from None
        self.realisations, self.n_intervals = int(meta["realisations"]), int(meta["n_intervals"])
        self.interval, self.first_seed = float(meta["interval"]), int(meta["first_seed"])
        nx, ny = self.config.wind_grid
        m, t = self.realisations, self.n_intervals + 1
        shapes = {"puffs": (5, m, t, meta["width"]), "n_live": (m, t), "wind": (2, m, t, nx + 2, ny + 2),
                  "digests": (m, _DIGEST_BYTES)}  # fmt: skip
        for name, shape in shapes.items():
            file = self.path / f"{name}.npy"
            if not file.is_file():  # a link is followed: to a device or a FIFO it is refused
                raise ValueError(f"{file} is missing or not a regular file")
            try:  # the header is checked against the file's real size before anything is mapped
                array = np.load(file, mmap_mode="r", allow_pickle=False)
            except (OSError, ValueError) as err:
                raise ValueError(f"{file} is unreadable ({err})") from None
            dtype = _DTYPES.get(name, np.uint8)
            if array.shape != shape or array.dtype != dtype:
                raise ValueError(f"{file} holds {array.dtype} {array.shape}, bank.json says "
                                 f"{np.dtype(dtype)} {shape}")  # fmt: skip
            setattr(self, name, np.asarray(array))  # a plain ndarray view: fancy indexing copies out rows
        live = self.n_live
        if live.min() < 0 or live.max() > meta["width"]:
            raise ValueError(f"{self.path / 'n_live.npy'} counts {live.min()}..{live.max()} live puffs, outside "
                             f"0..{meta['width']} (the stored width)")  # fmt: skip

    def check_config(self, config: PlumeConfig) -> None:
        """Refuse ``config`` unless its simulated fields (all but ``QUERY_FIELDS``) equal the bank's."""
        mine, theirs = self.config.to_dict(), config.to_dict()
        differ = [k for k in mine if k not in QUERY_FIELDS and mine[k] != theirs[k]]
        if differ:
            detail = ", ".join(f"{k} = {theirs[k]!r} (bank: {mine[k]!r})" for k in differ)
            raise ValueError(f"plume bank {self.path} was written for another plume config: {detail}")


class BankPlume(PuffQueries):
    """B worlds replaying a plume bank (``PlumeModel``); each world has its own realisation and frame.

    ``n_intervals`` steps of ``interval`` s (an episode's length, 0: unchecked) must fit in the bank.
    Memory: the bank is memory-mapped; each step copies out the B current snapshots. A realisation is checked
    once, whole, when a world first replays it (``_check``).
    """

    def __init__(self, config: PlumeConfig, batch_size: int, n_intervals: int = 0,
                 interval: float | None = None) -> None:  # fmt: skip
        check_int("batch_size", batch_size, 1)
        self.bank = Bank(bank_folder(config.model))
        self.bank.check_config(config)
        self.config = config
        self.batch_size = int(batch_size)
        self.interval = self.bank.interval
        if n_intervals and interval is not None:
            k = steps("interval", interval, "the bank's interval", self.interval)
            if n_intervals * k > self.bank.n_intervals:
                raise ValueError(f"plume bank {self.bank.path} holds {self.bank.n_intervals} steps of {self.interval} "
                                 f"s; episodes need {n_intervals} of {interval} s")  # fmt: skip
        self.puffs = PuffSet(config)
        self.wind = WindField(config)
        self.realisation = np.zeros(self.batch_size, dtype=np.int64)  # (B,) realisation each world replays
        self.frame = np.zeros(self.batch_size, dtype=np.int64)  # (B,) its snapshot (steps since its reset)
        self._checked = np.zeros(self.bank.realisations, dtype=bool)  # (M,) realisations found finite
        self._started = self._warned = False

    def __getstate__(self) -> dict:
        """Pickle and deepcopy keep the bank's path, not its arrays (reopened on load)."""
        return {k: v for k, v in vars(self).items() if k != "bank"}

    def __setstate__(self, state: dict) -> None:
        vars(self).update(state)
        self.bank = Bank(bank_folder(self.config.model))
        self._checked = np.zeros(self.bank.realisations, dtype=bool)  # the folder may hold other data now

    @property
    def time(self) -> np.ndarray:
        """(B,) s since each world's reset."""
        return self.frame * self.interval

    def reset(self, seed: int | Sequence[int], worlds: Sequence[int] | None = None) -> None:
        """Start worlds at the first snapshot of realisation (seed - first_seed) mod M (``seed`` as in
        ``FilamentPlume.reset``); ``worlds``: only these worlds (one seed each), the others go on."""
        if worlds is None:
            rows = np.arange(self.batch_size)
        elif not self._started:
            raise RuntimeError("reset every world once before resetting some")
        else:
            rows = np.asarray(worlds, dtype=np.int64)
            if rows.ndim != 1 or rows.size == 0 or rows.min() < 0 or rows.max() >= self.batch_size:
                raise ValueError(f"worlds must list indices in [0, {self.batch_size}), got {worlds!r}")
        seeds = world_seeds(seed, len(rows))
        self.realisation[rows] = (seeds - self.bank.first_seed) % self.bank.realisations
        replayed = self.bank.first_seed + self.realisation[rows]
        if not self._warned and (replayed != seeds).any():  # e.g. a test config on a bank of training plumes
            self._warned = True
            s = int(seeds[replayed != seeds][0])
            lo, hi = self.bank.first_seed, self.bank.first_seed + self.bank.realisations - 1
            warnings.warn(f"plume bank {self.bank.path} holds the plumes of seeds {lo}..{hi}: plume seed {s} "
                          f"replays the plume of seed {lo + (s - lo) % self.bank.realisations}, not its own "
                          "(a bank written with --first-seed at the config's seed_offset holds its own)",
                          stacklevel=2)  # fmt: skip
        self._check(self.realisation[rows])
        self.frame[rows] = 0
        self._started = True
        self._load()

    def advance(self, duration: float) -> None:
        """Move every world ``duration`` s on (a whole number of the bank's interval)."""
        if not self._started:
            raise RuntimeError("call reset(seed) before advance()")
        k = steps("duration", duration, "interval", self.interval)
        if int(self.frame.max()) + k > self.bank.n_intervals:
            raise ValueError(f"advance past the end of plume bank {self.bank.path} "
                             f"({self.bank.n_intervals} steps of {self.interval} s)")  # fmt: skip
        self.frame += k
        self._load()

    def _check(self, realisations: np.ndarray) -> None:
        """Refuse a realisation that no plume of this config could hold, checked whole (every snapshot) the first
        time a world replays it, so the steps copy without checking: non-finite states, a wind faster than ten
        times the config's ``max_wind_speed``, a live puff outside the arena, a negative r^2, a source index
        that is not one of the config's sources, or a digest that is not this realisation's (moved or edited)."""
        cfg = self.config
        wind_limit = 10.0 * max(cfg.max_wind_speed, 1.0)
        for r in np.unique(realisations[~self._checked[realisations]]):
            puffs, wind = self.bank.puffs[:, r], self.bank.wind[:, r]  # (5, T + 1, W), (2, T + 1, n_x + 2, n_y + 2)
            live = np.arange(puffs.shape[2]) < self.bank.n_live[r][:, None]  # (T + 1, W)
            x, y, _, r_sq, source = (field[live] for field in puffs)
            digest = realisation_digest(self.bank.first_seed + int(r), puffs, self.bank.n_live[r], wind)
            problems = {
                "non-finite states": not (np.isfinite(puffs[: _R_SQ + 1]).all() and np.isfinite(wind).all()),
                f"a wind above {wind_limit:.3g} m/s": bool(np.abs(wind).max(initial=0.0) > wind_limit),
                "a puff outside the arena": bool(((x < cfg.x_min) | (x > cfg.x_max) | (y < cfg.y_min)
                                                  | (y > cfg.y_max)).any()),
                "a negative puff r^2": bool((r_sq < 0).any()),
                f"a source index outside 0..{cfg.n_sources - 1}": bool(((source != np.round(source)) | (source < 0)
                                                                        | (source >= cfg.n_sources)).any()),
                f"data that is not the plume of seed {self.bank.first_seed + int(r)} (its digest differs: "
                "realisations moved or edited)": not np.array_equal(digest, self.bank.digests[r]),
            }  # fmt: skip
            for problem, found in problems.items():
                if found:
                    raise ValueError(f"plume bank {self.bank.path} is damaged: realisation {int(r)} holds {problem}")
            self._checked[r] = True

    def _load(self) -> None:
        """Copy the current snapshot of every world out of the bank (one gather per array)."""
        r, f = self.realisation, self.frame
        n_live = self.bank.n_live[r, f]
        self.puffs.data = self.bank.puffs[:, r, f, : int(n_live.max())]
        self.puffs.x, self.puffs.y, self.puffs.z, self.puffs.r_sq, self.puffs.source = self.puffs.data
        self.puffs.n_live = n_live
        self.wind.grid = self.bank.wind[:, r, f]
