"""The detection likelihood of a task: P(reading > threshold | the robot's offset from the source).

Infotaxis (Vergassola et al. 2007) needs the probability of a detection ("hit") at a position r given a
source at r0. Rather than the mean-field Bessel form, it is estimated from the task's own plume, as is
usual for a filament plume: over many plume realisations and robot steps, the fraction of time the reading
at each offset (r - r0) on a grid exceeds the threshold. The offsets are in the world frame (the tasks'
mean wind blows along +x). Readings are what the robots' sensor gives (``SearchConfig``: sensor scale,
cut-off, noise and detection threshold), from one source alone (``concentration_at(per_source=True)``).

``DetectionMap`` holds the table and answers lookups (nearest bin; offsets beyond the table take the
nearest edge bin, so far downwind keeps the last measured column and far cross-wind the, ~0, edge);
``estimate_detection_map`` measures it; maps are stored as ``.npz`` data (no pickles). The benchmark
tasks' maps ship with the package (``data/detection/``, one file per world, named by a hash of what the
map depends on, ``world_key``; made by ``python scripts/detection_maps.py``): ``stored_detection_map``.
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from odor_marl.io import atomic_path
from odor_marl.plume import make_plume
from odor_marl.plume.rng import normal, stream_keys
from odor_marl.seeds import MODEL_OFFSET
from odor_marl.world.config import SearchConfig

#: The detection thresholds (reading units) of the stored maps, among which the benchmark's infotaxis chooses on
#: calibration trials (``scripts/detection_maps.py``).
THRESHOLDS = (0.03, 0.1, 0.3, 1.0)
#: Where the package's detection maps live.
DATA = Path(__file__).resolve().parents[1] / "data" / "detection"
#: Bins are clipped to [EPS, 1 - EPS] so that no hit or miss makes a cell impossible.
EPS = 1e-4
FORMAT = 1


@dataclass(frozen=True)
class DetectionMap:
    """P(hit) per threshold on a grid of offsets: ``p_hit`` (n_thresholds, nx, ny), bin (i, j) at offset
    (x0 + i cell, y0 + j cell) m from the source; ``samples`` readings per bin; ``world`` the JSON of the
    settings it was measured in (``world_key``), so a map is never used for another world unnoticed."""

    p_hit: np.ndarray
    thresholds: tuple[float, ...]
    cell: float
    x0: float
    y0: float
    samples: int
    world: str = ""

    def __post_init__(self) -> None:
        p = np.asarray(self.p_hit, dtype=float)
        if p.ndim != 3 or p.shape[0] != len(self.thresholds) or not np.isfinite(p).all():
            raise ValueError(f"p_hit must be finite, (n_thresholds={len(self.thresholds)}, nx, ny); got {p.shape}")
        low, high = p.min(initial=np.inf), p.max(initial=0.0)
        if low < 0.0 or high > 1.0 or high == 0.0:
            raise ValueError(f"p_hit must be probabilities in [0, 1] with a hit somewhere; got {low:g}..{high:g}")
        thresholds = np.asarray(self.thresholds, dtype=float)
        if not (np.isfinite(thresholds).all() and (thresholds >= 0).all() and (np.diff(thresholds) > 0).all()):
            raise ValueError(f"thresholds must be finite, >= 0 and rising; got {self.thresholds}")
        if not (math.isfinite(self.cell) and self.cell > 0 and math.isfinite(self.x0) and math.isfinite(self.y0)):
            raise ValueError(f"cell = {self.cell} m must be > 0 and the origin ({self.x0}, {self.y0}) m finite")
        object.__setattr__(self, "p_hit", np.clip(p, EPS, 1.0 - EPS))
        object.__setattr__(self, "thresholds", tuple(float(t) for t in self.thresholds))

    def table(self, threshold: float) -> np.ndarray:
        """(nx, ny) P(hit) for one of ``thresholds``."""
        matches = [k for k, t in enumerate(self.thresholds) if math.isclose(t, threshold, rel_tol=1e-9)]
        if not matches:
            raise ValueError(f"threshold = {threshold!r} is not in this map's thresholds {list(self.thresholds)}")
        return self.p_hit[matches[0]]

    def bins(self, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest bin indices of offsets (m), clamped to the table."""
        nx, ny = self.p_hit.shape[1:]
        i = np.clip(np.rint((np.asarray(dx) - self.x0) / self.cell), 0, nx - 1).astype(np.int64)
        j = np.clip(np.rint((np.asarray(dy) - self.y0) / self.cell), 0, ny - 1).astype(np.int64)
        return i, j

    def at(self, dx: np.ndarray, dy: np.ndarray, threshold: float) -> np.ndarray:
        """P(hit) at offsets (dx, dy) from the source (m), nearest bin."""
        i, j = self.bins(dx, dy)
        return self.table(threshold)[i, j]

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        with atomic_path(path) as tmp, tmp.open("wb") as f:
            np.savez(f, p_hit=self.p_hit, thresholds=np.array(self.thresholds), grid=np.array([self.cell, self.x0,
                     self.y0]), samples=np.array(self.samples), world=np.array(self.world),
                     format=np.array(FORMAT))  # fmt: skip
        return path

    @classmethod
    def load(cls, path: str | Path) -> DetectionMap:
        """The map in ``path``; ``ValueError`` naming the file for anything else (its arrays' headers are checked
        against the bytes the file holds before any array is read)."""
        try:
            _check_headers(Path(path))
            return cls._load(path)
        except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as err:
            raise ValueError(f"{path} is no usable detection map: {err}") from None

    @classmethod
    def _load(cls, path: str | Path) -> DetectionMap:
        with np.load(path, allow_pickle=False) as f:
            if int(f["format"]) != FORMAT:
                raise ValueError(f"{path}: detection map format {int(f['format'])}, expected {FORMAT}")
            cell, x0, y0 = (float(v) for v in f["grid"])
            return cls(f["p_hit"], tuple(f["thresholds"].tolist()), cell, x0, y0, int(f["samples"]), str(f["world"]))

    def check_world(self, config: SearchConfig) -> DetectionMap:
        """Self, or ``ValueError`` if it was measured in another world than ``config``'s, or its grid is not the one
        ``estimate_detection_map`` lays over that world at its cell (origin, shape: a table shifted, transposed
        or cut is refused)."""
        if self.world != world_key(config):
            ours, theirs = json.loads(world_key(config)), json.loads(self.world or "{}")
            diff = sorted(k for k in ours.keys() | theirs.keys() if ours.get(k) != theirs.get(k))
            raise ValueError(f"this detection map was measured in another world (fields {diff} differ); "
                             "measure it again (python scripts/detection_maps.py)")  # fmt: skip
        lo, hi = grid_bins(config, self.cell)
        origin, shape = tuple(lo * self.cell), (len(self.thresholds), *(hi - lo + 1))
        if not np.allclose((self.x0, self.y0), origin, rtol=0, atol=1e-9 * self.cell) or self.p_hit.shape != shape:
            raise ValueError(f"this detection map's grid (origin ({self.x0:g}, {self.y0:g}) m, p_hit "
                             f"{self.p_hit.shape}) is not the {self.cell:g} m grid of its world (origin "
                             f"({origin[0]:g}, {origin[1]:g}) m, {shape}); measure it again")  # fmt: skip
        return self


def grid_bins(config: SearchConfig, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """The bin range (lo, hi) (2,) int of a map over ``config``'s world: the offsets from the area's edges to each
    source, in cells of ``cell`` m."""
    p = config.plume
    srcs = np.array(p.sources, dtype=float)
    lo = np.floor((np.array([p.x_min, p.y_min]) - srcs.max(0)) / cell).astype(int)
    hi = np.ceil((np.array([p.x_max, p.y_max]) - srcs.min(0)) / cell).astype(int)
    return lo, hi


def _check_headers(path: Path) -> None:
    """Refuse a ``.npz`` whose array headers claim more bytes than its members hold (a damaged header would
    otherwise make numpy allocate them), or that is not a regular file."""
    if not path.is_file():
        raise ValueError("not a regular file")
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            with archive.open(info) as member:
                major, _ = np.lib.format.read_magic(member)
                read = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
                shape, _, dtype = read(member)
                if math.prod(shape) * dtype.itemsize > info.file_size:
                    raise ValueError(f"{info.filename} claims {shape} {dtype}, more than its {info.file_size} bytes")


def stored_path(config: SearchConfig) -> Path:
    """Where the package keeps the detection map of ``config``'s world."""
    return DATA / f"{hashlib.sha256(world_key(config).encode()).hexdigest()[:16]}.npz"


def stored_detection_map(config: SearchConfig) -> DetectionMap:
    """The package's detection map of ``config``'s world, or ``ValueError`` if it has none."""
    path = stored_path(config)
    if not path.is_file():
        raise ValueError(f"no stored detection map for this world ({path.name}); measure one with "
                         "odor_marl.world.detection.estimate_detection_map or "
                         "python scripts/detection_maps.py")  # fmt: skip
    return DetectionMap.load(path).check_world(config)


def world_key(config: SearchConfig) -> str:
    """JSON of what a detection map depends on: the plume (its model and every number but the seeds' use; a
    recorded or banked filament plume is the filament plume) and the robots' sensor and step duration."""
    keys = ("sensor_noise", "detection_threshold", "step_duration")
    plume = config.plume.to_dict()
    if plume["model"] == "recorded" or plume["model"].startswith("bank:"):  # replays of the filament plume
        plume["model"] = "filament"
    return json.dumps({**plume, **{k: getattr(config, k) for k in keys}}, sort_keys=True)


def estimate_detection_map(config: SearchConfig, thresholds: tuple[float, ...], realisations: int = 100,
                           steps: int | None = None, cell: float = 1.0, batch: int = 50,
                           progress: bool = False) -> DetectionMap:  # fmt: skip
    """Measure P(reading > threshold | offset from a source) in ``config``'s plume.

    ``realisations`` plume worlds (seeds ``MODEL_OFFSET`` + j, which no trial or training episode uses) are
    each read for ``steps`` robot steps (default ``max_steps``) of ``step_duration`` after the warm-up, at
    every offset on a ``cell`` grid from every source that lies inside the area; the reading is the
    robots' (scale, noise, detection threshold) from that source alone. The map spans the offsets from
    the area's edges to each source, pooled over sources where they overlap.
    """
    steps = config.max_steps if steps is None else steps
    p = config.plume
    srcs = np.array(p.sources, dtype=float)
    lo, hi = grid_bins(config, cell)
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    offsets = np.stack([ii.ravel(), jj.ravel()], -1) * cell  # (G, 2)
    points, owner, where = [], [], []
    for k, s in enumerate(srcs):
        q = s + offsets
        inside = (q[:, 0] >= p.x_min) & (q[:, 0] <= p.x_max) & (q[:, 1] >= p.y_min) & (q[:, 1] <= p.y_max)
        points.append(q[inside]), owner.append(np.full(inside.sum(), k)), where.append(np.flatnonzero(inside))
    points, owner, where = np.concatenate(points), np.concatenate(owner), np.concatenate(where)
    thr = np.asarray(thresholds, dtype=float)
    hits = np.zeros((len(thr), len(offsets)))
    counts = np.zeros(len(offsets))
    bar = tqdm(total=realisations * steps, desc="detection map", disable=None if progress else True)
    for first in range(0, realisations, batch):
        b = min(batch, realisations - first)
        seeds = MODEL_OFFSET + first + np.arange(b)
        plume = make_plume(p, b)
        plume.reset(seed=seeds)
        keys = stream_keys(seeds, 1, first=6)[:, 0]
        query = np.broadcast_to(points, (b, *points.shape))
        for t in range(steps):
            plume.advance(config.step_duration)
            reading = plume.concentration_at(query, per_source=True)[:, np.arange(len(points)), owner]
            reading = reading * plume.sensor_scale
            if config.sensor_noise > 0:
                counter = np.uint64(t) * np.uint64(len(points)) + np.arange(len(points), dtype=np.uint64)
                reading = np.maximum(reading + config.sensor_noise * normal(keys[:, None], counter), 0.0)
            reading = np.where(reading < config.detection_threshold, 0.0, reading)
            for m, h in enumerate(thr):
                np.add.at(hits[m], where, (reading > h).sum(axis=0))
            np.add.at(counts, where, b)
            bar.update(b)
    bar.close()
    n = ii.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(counts > 0, (hits + 0.5) / (counts + 1.0), 0.0)  # Jeffreys' estimate; unseen bins: 0
    return DetectionMap(frac.reshape(len(thr), *n), tuple(thr), cell, lo[0] * cell, lo[1] * cell,
                        int(counts.max()), world_key(config))  # fmt: skip
