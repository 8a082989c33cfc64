"""The plume bank: written once, replayed bit-identically to the live plume, selected by the config."""

from __future__ import annotations

import copy
import json
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main
from odor_marl import parallel_env
from odor_marl.plume import BankPlume, FilamentPlume, PlumeConfig, make_plume, write_bank
from odor_marl.plume import bank as bank_module
from odor_marl.world.config import make_config

M, T = 6, 20
CONFIG = make_config("paper", max_steps=T)  # the task's plume (3-radius sensor cut-off), 20-step episodes


@pytest.fixture(scope="module")
def bank(tmp_path_factory):
    return write_bank(tmp_path_factory.mktemp("bank") / "paper", CONFIG.plume, M, T, progress=False, batch_size=4)


def _model(path, **fields) -> PlumeConfig:
    return replace(CONFIG.plume, model=f"bank:{path}", **fields)


def _points(rng: np.random.Generator, batch: int, n: int = 40) -> np.ndarray:
    p = CONFIG.plume  # the area plus a margin, so points beyond the ghost ring are covered too
    xs, ys = rng.uniform(p.x_min - 3, p.x_max + 3, (batch, n)), rng.uniform(p.y_min - 3, p.y_max + 3, (batch, n))
    return np.stack([xs, ys], -1)


def _same_queries(a, b, rng: np.random.Generator) -> bool:
    q = _points(rng, a.batch_size)
    return (np.array_equal(a.concentration_at(q), b.concentration_at(q))
            and np.array_equal(a.concentration_at(q, per_source=True), b.concentration_at(q, per_source=True))
            and np.array_equal(a.wind_at(q), b.wind_at(q)) and np.array_equal(a.n_live, b.n_live))  # fmt: skip


def test_a_replay_is_bit_identical_to_the_live_plume_at_every_step(bank):
    replay, live = make_plume(_model(bank), 3, T, 1.0), FilamentPlume(CONFIG.plume, 3)
    assert isinstance(replay, BankPlume)
    replay.reset(seed=[4, 1, 7])  # 7 mod 6: realisation 1, the live plume of seed 1
    live.reset(seed=[4, 1, 1])
    rng = np.random.default_rng(0)
    for t in range(T + 1):
        assert _same_queries(replay, live, rng), f"step {t}"
        assert np.allclose(replay.time, live.time)  # the live clock sums 0.2 s steps
        if t < T:
            replay.advance(1.0)
            live.advance(1.0)
    assert (replay.n_live > 0).all()


def test_seed_mod_m_selects_the_realisation(bank):
    replay = BankPlume(_model(bank), 4)
    replay.reset(seed=[0, 1, 2, 3])  # the bank's own seeds: no warning
    with pytest.warns(UserWarning, match="holds the plumes of seeds 0..5: plume seed 6 replays the plume of seed 0"):
        replay.reset(seed=[0, 6, 13, 2**40 + 1])  # e.g. a test config's seeds on a bank of training plumes
    assert replay.realisation.tolist() == [0, 0, 1, (2**40 + 1) % M]
    replay.reset(seed=5)  # an int gives 5, 6, 7, 8 as everywhere
    assert replay.realisation.tolist() == [5, 0, 1, 2]


def test_a_partial_reset_picks_another_realisation_and_matches_the_live_plume(bank):
    replay, live = BankPlume(_model(bank), 3), FilamentPlume(CONFIG.plume, 3)
    for plume in (replay, live):
        plume.reset(seed=[0, 1, 2])
        plume.advance(3.0)
        plume.reset(seed=[5], worlds=[1])  # world 1 restarts, worlds 0 and 2 go on
        plume.advance(2.0)
    assert replay.frame.tolist() == [5, 2, 5]
    assert _same_queries(replay, live, np.random.default_rng(1))
    with pytest.raises(RuntimeError, match="reset every world once"):
        BankPlume(_model(bank), 2).reset(seed=[0], worlds=[0])


def test_an_env_episode_from_the_bank_equals_the_live_one(bank):
    live, replay = parallel_env(CONFIG), parallel_env(CONFIG, model=f"bank:{bank}")
    assert isinstance(replay.core.plume, BankPlume)
    for seed in (0, 3, 5):
        rng = np.random.default_rng(seed)
        obs_a, _ = live.reset(seed=seed)
        obs_b, _ = replay.reset(seed=seed)
        assert all(np.array_equal(obs_a[a], obs_b[a]) for a in obs_a)
        while live.agents:
            actions = {a: rng.uniform(-1, 1, live.config.action_size) for a in live.agents}
            out_a, out_b = live.step(actions), replay.step(actions)
            for part_a, part_b in zip(out_a[:4], out_b[:4], strict=True):
                assert part_a.keys() == part_b.keys()
                assert all(np.array_equal(part_a[a], part_b[a]) for a in part_a)
        assert not replay.agents


def test_the_bank_is_plain_npy_and_json(bank):
    assert sorted(p.name for p in bank.iterdir()) == ["bank.json", "digests.npy", "n_live.npy", "puffs.npy",
                                                      "wind.npy"]  # fmt: skip
    assert not [p for p in bank.parent.iterdir() if "partial" in p.name]
    meta = json.loads((bank / "bank.json").read_text())
    assert (meta["realisations"], meta["n_intervals"], meta["interval"], meta["first_seed"]) == (M, T, 1.0, 0)
    assert PlumeConfig(**meta["config"]) == replace(CONFIG.plume, model="filament")
    arrays = {n: np.load(bank / f"{n}.npy", allow_pickle=False) for n in ("puffs", "n_live", "wind")}
    nx, ny = CONFIG.plume.wind_grid
    assert arrays["puffs"].shape == (5, M, T + 1, meta["width"]) and arrays["puffs"].dtype == np.float64
    assert arrays["n_live"].shape == (M, T + 1) and arrays["n_live"].max() == meta["width"]
    assert arrays["wind"].shape == (2, M, T + 1, nx + 2, ny + 2)
    plume = BankPlume(_model(bank), 2)
    plume.reset(seed=0)
    copied = pickle.loads(pickle.dumps(plume))
    assert len(pickle.dumps(plume)) < arrays["puffs"].nbytes / 10  # the arrays stay on disk
    assert _same_queries(copied, copy.deepcopy(plume), np.random.default_rng(2))


def test_a_bank_of_another_plume_is_refused_naming_the_fields(bank):
    with pytest.raises(ValueError, match=r"max_puffs = 50 \(bank: 1000\), noise_gain = 2\.0 \(bank: 5\.0\)"):
        BankPlume(_model(bank, noise_gain=2.0, max_puffs=50), 1)
    with pytest.raises(ValueError, match="noise_gain"):
        parallel_env(CONFIG, model=f"bank:{bank}", noise_gain=2.0)
    # The query-side fields do not change the stored states: the replay answers with the requester's.
    exact = replace(CONFIG.plume, conc_cutoff=None, sensor_scale=2e-9)
    replay, live = BankPlume(replace(exact, model=f"bank:{bank}"), 2), FilamentPlume(exact, 2)
    replay.reset(seed=2)
    live.reset(seed=2)
    assert _same_queries(replay, live, np.random.default_rng(3)) and replay.sensor_scale == 2e-9


def test_past_the_end_and_foreign_folders_are_refused(bank, tmp_path):
    replay = BankPlume(_model(bank), 1)
    with pytest.raises(RuntimeError, match="reset"):
        replay.advance(1.0)
    replay.reset(seed=0)
    replay.advance(float(T - 1))
    with pytest.raises(ValueError, match="past the end"):
        replay.advance(2.0)
    with pytest.raises(ValueError, match="holds 20 steps of 1.0 s; episodes need 21"):
        make_plume(_model(bank), 1, T + 1, 1.0)
    with pytest.raises(ValueError, match="holds 20 steps"):
        parallel_env(CONFIG, model=f"bank:{bank}", max_steps=T + 1)
    with pytest.raises(ValueError, match="not a plume bank"):
        BankPlume(_model(tmp_path), 1)
    with pytest.raises(ValueError, match="bank:PATH"):
        make_config("paper", model="bank: ")
    with pytest.raises(ValueError, match="bank:PATH"):
        make_plume(PlumeConfig(model="bank:"), 1)


@pytest.mark.parametrize(("field", "kwargs"), [
    ("realisations", {"realisations": 0}), ("n_intervals", {"n_intervals": -1}), ("interval", {"interval": 0.3}),
    ("first_seed", {"first_seed": -1}), ("batch_size", {"batch_size": 0}), ("config", {"config": {}}),
])  # fmt: skip
def test_bad_arguments_are_refused_naming_the_field(tmp_path, field, kwargs):
    args = {"config": CONFIG.plume, "realisations": 2, "n_intervals": 2} | kwargs
    with pytest.raises(ValueError, match=field):
        write_bank(tmp_path / "b", progress=False, **args)
    assert not list(tmp_path.iterdir())


def test_an_existing_folder_is_refused(bank):
    with pytest.raises(ValueError, match="exists"):
        write_bank(bank, CONFIG.plume, 2, 2, progress=False)


class Killed(Exception):
    """A run killed mid-write."""


def test_a_killed_write_resumes_after_its_last_finished_batch(tmp_path, monkeypatch):
    small = replace(CONFIG.plume, warmup_time=5.0)
    whole = write_bank(tmp_path / "whole", small, 5, 4, first_seed=3, progress=False, batch_size=2)
    calls, dies_at = [], [2]
    real = bank_module._write_batch

    def dies_on_the_second_batch(folder, lo, *rest):
        calls.append(lo)
        if lo in dies_at:
            raise Killed
        real(folder, lo, *rest)

    monkeypatch.setattr(bank_module, "_write_batch", dies_on_the_second_batch)
    with pytest.raises(Killed):
        write_bank(tmp_path / "resumed", small, 5, 4, first_seed=3, progress=False, batch_size=2)
    assert not (tmp_path / "resumed").exists() and (tmp_path / ".resumed.partial").is_dir()
    calls.clear()
    dies_at.clear()
    write_bank(tmp_path / "resumed", small, 5, 4, first_seed=3, progress=False, batch_size=2)
    assert calls == [2, 4]  # batch 0 was kept
    for name in ("puffs", "n_live", "wind"):
        assert np.array_equal(np.load(whole / f"{name}.npy"), np.load(tmp_path / "resumed" / f"{name}.npy"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["resumed", "whole"]


def test_the_plume_bank_command(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["plume-bank", "--out", str(out), "--config", "paper_test", "--realisations", "2", "--steps", "3",
            "--set", "warmup_time=2.0"]  # fmt: skip
    assert main(args) == 0
    assert f"model=bank:{out}" in capsys.readouterr().out
    meta = json.loads((out / "bank.json").read_text())
    assert (meta["realisations"], meta["n_intervals"], meta["first_seed"]) == (2, 3, 1_000_000)
    env = parallel_env("paper_test", model=f"bank:{out}", warmup_time=2.0, max_steps=3)
    env.reset(seed=1)
    assert env.core.plume.realisation.tolist() == [1]
    assert main(args) == 2 and "exists" in capsys.readouterr().err


def _copy(bank, tmp_path):
    import shutil

    return Path(shutil.copytree(bank, tmp_path / "copy"))


def test_a_damaged_bank_is_refused_in_one_line(bank, tmp_path):
    """Banks are validated data: a wider n_live than the stored width, a wrong dtype or shape, a device or a
    FIFO in place of a file, NaN puffs (at reset, not after a step)."""
    import os

    copy = _copy(bank, tmp_path)
    n_live = np.load(copy / "n_live.npy")
    np.save(copy / "n_live.npy", n_live + 10**6)
    with pytest.raises(ValueError, match="outside 0..[0-9]+ \\(the stored width\\)"):
        BankPlume(_model(copy), 1)
    np.save(copy / "n_live.npy", -n_live)
    with pytest.raises(ValueError, match="outside"):
        BankPlume(_model(copy), 1)
    np.save(copy / "n_live.npy", n_live.astype(np.int32))
    with pytest.raises(ValueError, match="holds int32 .* bank.json says int64"):
        BankPlume(_model(copy), 1)
    np.save(copy / "n_live.npy", n_live)
    (copy / "wind.npy").unlink()
    os.mkfifo(copy / "wind.npy")  # opening it would hang
    with pytest.raises(ValueError, match="not a regular file"):
        BankPlume(_model(copy), 1)
    (copy / "bank.json").rename(copy / "meta.json")
    (copy / "bank.json").symlink_to("/dev/zero")  # reading it would never end
    with pytest.raises(ValueError, match="not a plume bank"):
        BankPlume(_model(copy), 1)
    meta = json.loads((copy / "meta.json").read_text())
    (copy / "bank.json").unlink()
    (copy / "bank.json").write_text(json.dumps(meta | {"width": -3}))
    with pytest.raises(ValueError, match="damaged: width"):
        BankPlume(_model(copy), 1)


def test_non_finite_puffs_are_refused_at_reset(bank, tmp_path):
    copy = _copy(bank, tmp_path)
    puffs = np.load(copy / "puffs.npy")
    puffs[0, 2, 3, 0] = np.nan  # a later snapshot: the whole realisation is checked when a world first replays it
    np.save(copy / "puffs.npy", puffs)
    replay = BankPlume(_model(copy), 2)
    replay.reset(seed=[0, 1])
    with pytest.raises(ValueError, match="realisation 2 holds non-finite states"):
        replay.reset(seed=[0, 2])
    with pytest.raises(ValueError, match="non-finite"):
        parallel_env(CONFIG, model=f"bank:{copy}").reset(seed=2)


@pytest.mark.parametrize("array, where, value, problem", [
    ("wind", (0, 1, 4, 3, 3), 1e300, "a wind above"),
    ("puffs", (4, 1, 4, 0), 7.0, "a source index outside 0..0"),
    ("puffs", (4, 1, 4, 0), 0.5, "a source index outside"),
    ("puffs", (0, 1, 4, 0), -1e3, "a puff outside the arena"),
    ("puffs", (3, 1, 4, 0), -1.0, "a negative puff r"),
])  # fmt: skip
def test_a_realisation_no_plume_could_hold_is_refused_when_first_replayed(bank, tmp_path, array, where, value,
                                                                         problem):  # fmt: skip
    copy = _copy(bank, tmp_path)
    data = np.load(copy / f"{array}.npy")
    data[where] = value
    np.save(copy / f"{array}.npy", data)
    replay = BankPlume(_model(copy), 1)
    replay.reset(seed=0)  # realisation 0 is whole
    with pytest.raises(ValueError, match=f"realisation 1 holds {problem}"):
        replay.reset(seed=1)


@pytest.mark.parametrize("edit", ["rolled", "swapped", "nudged"])
def test_a_realisation_moved_or_edited_is_refused_by_its_digest(bank, tmp_path, edit):
    """Every array rolled by one realisation (digests too), two realisations swapped, or one puff moved by 1 mm:
    physically plausible data that is not the plume of its seed."""
    copy = _copy(bank, tmp_path)
    names = ("puffs", "n_live", "wind", "digests") if edit == "rolled" else ("puffs", "n_live", "wind")
    for name in names:
        data = np.load(copy / f"{name}.npy")
        axis = 0 if name in ("n_live", "digests") else 1
        if edit == "rolled":
            data = np.roll(data, 1, axis=axis)
        elif edit == "swapped":
            order = np.arange(M)
            order[[1, 2]] = order[[2, 1]]
            data = np.take(data, order, axis=axis)
        elif name == "puffs":
            data[0, 1, 4, 0] += 1e-3
        np.save(copy / f"{name}.npy", data)
    replay = BankPlume(_model(copy), 1)
    if edit != "rolled":
        replay.reset(seed=0)  # realisation 0 is untouched
    with pytest.raises(ValueError, match="realisation 1 holds data that is not the plume of seed 1"):
        replay.reset(seed=1)


def test_a_bank_of_the_first_format_is_refused_naming_the_version(bank, tmp_path):
    copy = _copy(bank, tmp_path)
    meta = json.loads((copy / "bank.json").read_text())
    (copy / "bank.json").write_text(json.dumps(meta | {"version": 1}))
    with pytest.raises(ValueError, match="format version 1, not 2"):
        BankPlume(_model(copy), 1)


def test_a_second_writer_into_one_folder_is_refused_while_the_first_writes(tmp_path):
    import fcntl

    lock = tmp_path / ".bank.lock"
    with open(lock, "a") as held:  # the first writer's lock, as write_bank takes it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ValueError, match="being written by another process"):
            write_bank(tmp_path / "bank", CONFIG.plume, 1, 2, progress=False)
    assert not (tmp_path / "bank").exists() and not (tmp_path / ".bank.partial").exists()
    write_bank(tmp_path / "bank", CONFIG.plume, 1, 2, progress=False)  # the lock released: written, lock removed
    assert (tmp_path / "bank" / "bank.json").is_file() and not lock.exists()


def test_a_bank_too_large_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ValueError, match="would take up to .* GiB, more than max_bytes"):
        write_bank(tmp_path / "big", CONFIG.plume, 100, 10**6, progress=False)
    with pytest.raises(ValueError, match="in memory, more than half of this machine's"):
        write_bank(tmp_path / "long", CONFIG.plume, 1, 10**6, progress=False, max_bytes=1 << 50)
    assert not list(tmp_path.iterdir())


def test_a_partial_folder_that_the_writer_did_not_make_is_never_deleted(tmp_path):
    foreign = tmp_path / ".b.partial"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("years of work")
    with pytest.raises(ValueError, match="was not made by write_bank"):
        write_bank(tmp_path / "b", CONFIG.plume, 2, 2, progress=False)
    assert (foreign / "thesis.tex").read_text() == "years of work"
