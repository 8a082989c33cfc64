"""The studies on a real Ray cluster: ``ray start --head`` and a second node on this machine (one CPU each), then
the reproduction (its groups of seeds as units), the ablations (variants as units) and the multi-robot study at
toy sizes with ``--address``: the same results as in turn.

The cluster is the suite's own: its nodes run ``--block`` and end with their ``ray start`` process (SIGTERM: each
kills the processes of its node, and no other Ray of this machine), every port it listens on is a free one
picked here, its session files go to a temporary folder, and its token is the suite's (``RAY_AUTH_TOKEN``, set
in ``conftest.py``), so ``~/.ray`` is neither read nor written."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # a two-node cluster of this machine

ray = pytest.importorskip("ray")

from experiments.paper.reproduce import default_tree, reproduce  # noqa: E402
from experiments.settings import apply  # noqa: E402

SIZES = {"teacher_trials": 4, "episodes": 4, "snapshot_every": 2, "test_trials": 8, "ceiling_trials": 4}
TOY = apply(default_tree(), SIZES)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node(cli: str, log: Path, *args: str) -> subprocess.Popen:
    """``ray start --block ARGS`` with every listening port its own; returns once the node is up."""
    ports = ("node-manager", "object-manager", "ray-client-server", "dashboard-agent-listen", "dashboard-agent-grpc",
             "runtime-env-agent", "metrics-export")  # fmt: skip
    own = [f"--{name}-port={_free_port()}" for name in ports]  # workers take theirs from Ray's range, checked free
    with log.open("w") as out:
        node = subprocess.Popen([cli, "start", "--block", "--num-cpus=1", "--disable-usage-stats", *own, *args],
                                stdout=out, stderr=subprocess.STDOUT)  # fmt: skip
    deadline = time.monotonic() + 120
    while "Ray runtime started" not in log.read_text():
        if node.poll() is not None or time.monotonic() > deadline:
            node.kill()
            raise RuntimeError(f"ray start failed:\n{log.read_text()[-3000:]}")
        time.sleep(0.5)
    return node


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if cli is None:
        pytest.skip("the ray command is not installed")
    ray.shutdown()  # a driver connected to an earlier local Ray would otherwise stay on it
    folder, port = tmp_path_factory.mktemp("ray"), _free_port()
    nodes = [_node(cli, folder / "head.log", "--head", f"--port={port}", "--include-dashboard=false",
                   f"--temp-dir={folder}")]  # fmt: skip
    try:
        nodes.append(_node(cli, folder / "worker.log", f"--address=127.0.0.1:{port}"))
        yield f"127.0.0.1:{port}"
    finally:
        ray.shutdown()
        for node in reversed(nodes):
            node.terminate()
            try:
                node.wait(60)
            except subprocess.TimeoutExpired:
                node.kill()


def _alive_nodes() -> int:
    return sum(node["Alive"] for node in ray.nodes())


@pytest.mark.slow
def test_the_reproduction_on_a_cluster_equals_the_sequential_run(cluster, tmp_path):
    """In turn: both seeds' four runs in one stack; on the cluster: each seed's two runs on a node of its own."""
    quiet = lambda *_: None  # noqa: E731
    reproduce(tmp_path / "seq", 2, TOY, log=quiet)
    reproduce(tmp_path / "ray", 2, TOY, log=quiet, backend="ray", address=cluster, runs_per_process=2)
    assert _alive_nodes() == 2 and ray.cluster_resources()["CPU"] == 2  # it ran on the two-node cluster
    ray.shutdown()
    for name in ("summary.json", "seed_0/evaluation/outcomes.json", "seed_1/evaluation/outcomes.json"):
        assert json.loads((tmp_path / "ray" / name).read_text()) == json.loads((tmp_path / "seq" / name).read_text())
    for arm in ("supervised_rl", "rl_only"):  # the trained actors, byte for byte
        assert (tmp_path / "ray" / "seed_1" / arm / "actor.pt").read_bytes() == (
            tmp_path / "seq" / "seed_1" / arm / "actor.pt").read_bytes()


@pytest.mark.slow
def test_the_ablations_on_a_cluster_equal_the_sequential_run(cluster, tmp_path):
    from experiments.paper.ablations import AblationConfig, ablations

    cfg = AblationConfig(world="paper", seeds=1, variants=("paper", "rho 0.99 (authors)"), base=tuple(SIZES.items()))
    seq = ablations(tmp_path / "seq", cfg, log=lambda *_: None)
    on_ray = ablations(tmp_path / "ray", AblationConfig(**{**cfg.__dict__, "backend": "ray", "address": cluster}),
                       log=lambda *_: None)  # fmt: skip
    ray.shutdown()
    assert on_ray["rows"] == seq["rows"]
    assert (tmp_path / "ray" / "ablations.md").read_text() == (tmp_path / "seq" / "ablations.md").read_text()


@pytest.mark.slow
def test_the_multi_robot_study_on_a_cluster_equals_the_sequential_run(cluster, tmp_path):
    from experiments.studies.multi import default_tree as multi_tree
    from experiments.studies.multi import run_units

    tiny = {"robots": [1, 2], "sources": [1], "seeds": 1, "teacher_trials": 4, "episodes": 4, "worlds": 2,
            "test_trials": 6, "methods": ["teacher", "bc", "bc + iddpg (shared)"]}  # fmt: skip
    tree = apply(multi_tree(), tiny)
    seq = run_units(tmp_path / "seq", tree["multi"], tree["ddpg"], log=lambda *_: None)
    on_ray = apply(tree, {"backend": "ray", "address": cluster})
    units = run_units(tmp_path / "ray", on_ray["multi"], on_ray["ddpg"], log=lambda *_: None)
    ray.shutdown()
    assert units.keys() == seq.keys()
    for key, value in units.items():
        assert value.pop("seconds") > 0 and seq[key].pop("seconds") > 0  # wall time, the one thing that may differ
        assert value == seq[key]
