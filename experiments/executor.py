"""Independent units of a study, run in turn or on Ray (``backend``: "sequential" or "ray").

A unit is a function call whose result is plain data and which caches itself on disk, so a study resumes
and gives the same results on either backend. On Ray each unit is a task of one CPU: ``ray.init()``
starts Ray on this machine, or ``address`` joins a running cluster (``ray start --head`` ...). Its
workers get the pinned numeric code paths of ``odor_marl.numerics`` (or the opt-out) in their
environment before they start, so a cluster of other CPUs gives the sequential run's numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

from tqdm.auto import tqdm

BACKENDS = ("sequential", "ray")
#: Training runs stacked in one process by default (``mcofis.trainer.Trainer``): five seeds' two arms of a
#: reproduction. 1 trains every run alone (a ``Trainer`` of one run).
RUNS_PER_PROCESS = 10


@dataclass(frozen=True, eq=False)
class Shared:
    """A unit argument that every unit of a study shares (its settings), hashed by identity: settings may hold
    lists or dicts, and a unit is a dictionary key."""

    value: Any


def run_units(fn: Callable[..., Any], units: Sequence[tuple], backend: str = "sequential",
              address: str | None = None, label: Callable[[tuple], str] = str,
              log: Callable[[str], None] = print) -> dict[Hashable, Any]:  # fmt: skip
    """``{unit: fn(*unit)}`` for every unit (a tuple of arguments), in turn or on Ray."""
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is not one of {list(BACKENDS)}")
    if backend == "sequential":
        done = {}
        for u in tqdm(units, desc="units", disable=None):
            done[u] = fn(*u)
            log(f"{label(u)}: done ({len(done)}/{len(units)})")
        return done
    try:
        import ray
    except ImportError:
        raise ValueError("backend = 'ray' needs the ray extra: pip install 'odor-marl[ray]'") from None
    from odor_marl import numerics

    env_vars = numerics.settings() if numerics.pinned() else {numerics.OPT_OUT: "1"}
    ray.init(address=address, ignore_reinit_error=True, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": env_vars})  # fmt: skip
    remote = ray.remote(num_cpus=1)(fn)
    futures = {remote.remote(*u): u for u in units}
    done, pending = {}, list(futures)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        done[futures[ready[0]]] = ray.get(ready[0])
        log(f"{label(futures[ready[0]])}: done ({len(done)}/{len(units)})")
    return {u: done[u] for u in units}
