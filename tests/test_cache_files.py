"""Every cached file the studies read back: regular files of bounded size only, and a cached value that is not what
its writer writes (edited, copied from another task, damaged, a FIFO or /dev/zero) is computed again, never
reported or waited on."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from experiments.cache import Stage, cached_json, cached_unit
from experiments.judging import valid_blind_search
from experiments.studies.benchmark import POLICIES, valid_unit
from odor_marl.io import read_json, write_json


def test_the_reader_reads_regular_json_files_only(tmp_path):
    write_json(tmp_path / "a.json", {"x": 1})
    assert read_json(tmp_path / "a.json") == {"x": 1}
    assert read_json(tmp_path / "missing.json") is None
    (tmp_path / "bad.json").write_text("{")
    assert read_json(tmp_path / "bad.json") is None
    assert read_json(tmp_path / "a.json", max_bytes=3) is None  # larger than asked for
    os.mkfifo(tmp_path / "fifo.json")  # reading would hang
    assert read_json(tmp_path / "fifo.json") is None
    (tmp_path / "zero.json").symlink_to("/dev/zero")  # reading would never end
    assert read_json(tmp_path / "zero.json") is None
    assert read_json(tmp_path) is None  # a folder


def _count(calls: list) -> dict:
    calls.append(1)
    return {"answer": len(calls)}


@pytest.mark.parametrize("damage", ["fifo", "zero", "text", "null", "list", "invalid"])
def test_a_damaged_unit_is_computed_again(tmp_path, damage):
    calls: list = []
    valid = lambda unit: unit["answer"] >= 1  # noqa: E731
    assert cached_unit(tmp_path, {"s": 1}, lambda: _count(calls), valid) == {"answer": 1}
    assert cached_unit(tmp_path, {"s": 1}, lambda: _count(calls), valid) == {"answer": 1} and len(calls) == 1
    unit = tmp_path / "unit.json"
    unit.unlink()
    if damage == "fifo":
        os.mkfifo(unit)
    elif damage == "zero":
        unit.symlink_to("/dev/zero")
    else:
        unit.write_text({"text": "not json", "null": "null", "list": "[]", "invalid": '{"answer": -1}'}[damage])
    assert cached_unit(tmp_path, {"s": 1}, lambda: _count(calls), valid) == {"answer": 2}  # no hang, no traceback
    assert unit.is_file() and not unit.is_symlink()  # the writer replaced the special file with a regular one
    assert Stage(tmp_path, {"s": 1}, ["unit.json"]).done


def test_a_cached_value_its_check_refuses_is_computed_again(tmp_path):
    path = tmp_path / "v.json"
    assert cached_json(path, {"k": 1}, "value", lambda: [1, 2], lambda v: len(v) == 2) == [1, 2]
    write_json(path, {"key": {"k": 1}, "value": [1]})
    assert cached_json(path, {"k": 1}, "value", lambda: [3, 4], lambda v: len(v) == 2) == [3, 4]
    write_json(path, {"key": {"k": 1}, "value": None})  # the check trips over it: computed again, no traceback
    assert cached_json(path, {"k": 1}, "value", lambda: [5, 6], lambda v: len(v) == 2) == [5, 6]


def _blind(levy=(2.0, 0.5, 0.5), direct=(0.3, 0.5), rate=0.2, wind=(0.2, 0.4)) -> dict:
    return {"blind levy": {"params": list(levy), "calibration_success": rate, "candidates": 1331},
            "blind direct": {"params": list(direct), "calibration_success": rate, "candidates": 1460},
            "blind wind": {"params": list(wind), "calibration_success": rate, "candidates": 1460}}  # fmt: skip


def test_a_blind_search_file_is_checked_against_the_search_it_claims(tmp_path):
    assert valid_blind_search(_blind())
    path, calls = tmp_path / "blind_search.json", []
    for bad in (_blind(levy=(100, 100, 100)), _blind(levy=(1,)), _blind(levy=("a", "b", "c")),
                _blind(direct=(4.0, 0.5)), _blind(direct=(0.0, 0.0)), _blind(rate=1.5), None, [],
                {"blind levy": None}, _blind(wind=(-4.0, 0.5)),
                {k: v for k, v in _blind().items() if k != "blind wind"}):  # fmt: skip
        write_json(path, {"key": {"k": 1}, "chosen": bad})  # as cached_blind_search keeps it
        assert cached_json(path, {"k": 1}, "chosen", lambda: _count(calls), valid_blind_search)["answer"] == len(calls)
    assert len(calls) == 11  # every one searched again (a search without the wind model too)


def _unit(name="search_lateral_v0", trials=4) -> dict:
    outcomes = [1, 0, 0, 1][:trials]
    row = {"success": float(np.mean(outcomes)), "any_source": 0.5, "outcomes": outcomes, "calibration_success": 0.5}
    return {"task": name, "policies": {p: dict(row) for p in POLICIES},
            "blind_ceiling": {"policy": "blind wind", "success": 0.5},
            "best_odour": {"policy": "teacher", "success": 0.5}}  # fmt: skip


def test_a_benchmark_unit_is_this_tasks_and_its_rates_follow_its_outcomes():
    assert valid_unit(_unit(), "search_lateral_v0", 4)
    assert not valid_unit(_unit("search_far_v0"), "search_lateral_v0", 4)  # another task's unit copied over
    assert not valid_unit(_unit(trials=3), "search_lateral_v0", 4)  # other trial counts
    for success in (5.0, -1.0, float("nan"), 0.75):
        unit = _unit()
        unit["policies"]["teacher"]["success"] = success
        assert not valid_unit(unit, "search_lateral_v0", 4), success
    unit = _unit()
    unit["blind_ceiling"]["success"] = 2.0
    assert not valid_unit(unit, "search_lateral_v0", 4)
    assert not valid_unit(json.loads(json.dumps({**_unit(), "best_odour": {"policy": "straight"}})),
                          "search_lateral_v0", 4)  # fmt: skip
    assert not valid_unit({**_unit(), "blind_ceiling": {"policy": "teacher", "success": 0.5}}, "search_lateral_v0", 4)
    unit = _unit()
    del unit["policies"]["upwind"]["calibration_success"]  # a unit of the benchmark before calibration scores
    assert not valid_unit(unit, "search_lateral_v0", 4)


def test_a_report_without_a_benchmark_run_compares_with_the_shipped_reference_on_its_own_trials(tmp_path):
    from experiments.studies.memory_report import benchmark_unit
    from odor_marl.benchmark import reference

    shipped = reference()["tasks"]["search_far_v0"]
    assert benchmark_unit(str(tmp_path), "search_far_v0", 500) == shipped  # no run in tmp_path: the reference rows
    assert shipped["blind_ceiling"]["success"] == pytest.approx(0.22)
    assert benchmark_unit(str(tmp_path), "search_far_v0", 40) is None  # other trials: no comparison
    folder = tmp_path / "tasks" / "search_lateral_v0"
    folder.mkdir(parents=True)
    (folder / "unit.json").write_text(json.dumps(_unit()))
    assert benchmark_unit(str(tmp_path), "search_lateral_v0", 4) == _unit()  # a run of the study's own trials first


def _damaged_map(tmp_path, **fields):
    """The stored map of search_lateral_v0 with ``fields`` replaced, saved and loaded as a user's file would be."""
    from dataclasses import replace

    from odor_marl.world.config import make_config
    from odor_marl.world.detection import DetectionMap, stored_detection_map

    config = make_config("search_lateral_v0_test")
    stored = stored_detection_map(config)
    damaged = object.__new__(DetectionMap)  # past the constructor's checks, as a file edited by hand is
    for name, value in {**vars(replace(stored)), **fields}.items():
        object.__setattr__(damaged, name, value)
    damaged.save(tmp_path / "map.npz")
    return lambda: DetectionMap.load(tmp_path / "map.npz").check_world(config)


@pytest.mark.parametrize("fields, message", [
    ({"p_hit": "transposed"}, "is not the 1 m grid of its world"),
    ({"p_hit": 7.0}, "probabilities in"),
    ({"p_hit": -3.0}, "probabilities in"),
    ({"p_hit": 0.0}, "with a hit somewhere"),
    ({"p_hit": np.full((4, 1, 1), 0.5)}, "is not the 1 m grid"),
    ({"thresholds": (-1.0, 0.1, 0.2, 0.3)}, "thresholds must be"),
    ({"x0": -25.0}, "origin"),
    ({"cell": 0.0}, "cell = 0.0 m must be > 0"),
    ({"cell": 1e6}, "is not the 1e\\+06 m grid"),
    ({"cell": 1e-3}, "is not the 0.001 m grid"),
])  # fmt: skip
def test_a_damaged_detection_map_is_refused_by_name(tmp_path, fields, message):
    from odor_marl.world.config import make_config
    from odor_marl.world.detection import stored_detection_map

    p_hit = stored_detection_map(make_config("search_lateral_v0_test")).p_hit
    if isinstance(fields.get("p_hit"), str):
        fields = {"p_hit": np.ascontiguousarray(p_hit.transpose(0, 2, 1))}
    elif isinstance(fields.get("p_hit"), float):
        fields = {"p_hit": np.full_like(p_hit, fields["p_hit"])}
    with pytest.raises(ValueError, match=message):
        _damaged_map(tmp_path, **fields)()


def test_a_detection_map_whose_header_claims_more_than_the_file_holds_is_refused_before_reading(tmp_path):
    load = _damaged_map(tmp_path)
    load()  # the undamaged copy loads
    path = tmp_path / "map.npz"
    data = path.read_bytes()
    old, new = b"'shape': (4, 41, 21), }", b"'shape': (4, 100000, 100000), }"
    assert data.count(old) == 1
    at = data.index(old) + len(old)  # the header's padding (spaces up to its newline) takes the longer shape
    assert data[at : at + len(new) - len(old)] == b" " * (len(new) - len(old))
    path.write_bytes(data.replace(old + b" " * (len(new) - len(old)), new))
    with pytest.raises(ValueError, match="claims"):
        load()


def test_a_results_folder_made_with_other_settings_is_refused_without_overwrite(tmp_path, capsys):
    from experiments.cli import main
    from experiments.study import claim_folder

    write_json(tmp_path / "config.json", {"learning": {"budget": 10, "seeds": 2, "tasks": ["a"]}, "numerics": {}})
    claim_folder(str(tmp_path), {"learning": {"budget": 10, "seeds": 5, "tasks": ["a", "b"]}}, False)  # grows
    with pytest.raises(ValueError, match=r"learning.budget = 10 there\); the same settings resume"):
        claim_folder(str(tmp_path), {"learning": {"budget": 20, "seeds": 2, "tasks": ["a"]}}, False)
    claim_folder(str(tmp_path), {"learning": {"budget": 20}}, True)  # --overwrite
    claim_folder(str(tmp_path / "fresh"), {"learning": {"budget": 20}}, False)  # no results there yet

    reproduction = tmp_path / "reproduce"
    write_json(reproduction / "config.json", {"train": {"episodes": 2}})  # a finished --episodes 2 run
    assert main(["reproduce", "--out", str(reproduction), "--episodes", "3"]) == 2
    assert "train.episodes = 2 there" in capsys.readouterr().err
    bench = tmp_path / "benchmark"
    write_json(bench / "config.json", {"benchmark": {"test_trials": 7}})
    assert main(["benchmark", "--quick", "--out", str(bench)]) == 2
    assert "benchmark.test_trials = 7 there" in capsys.readouterr().err
