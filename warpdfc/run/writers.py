"""Where a world's snapshots go as they are taken: a `SnapshotWriter`.

`World.snapshot` hands each snapshot's per-particle fields to its world's writer at once and
keeps no copy, so the host holds a snapshot only while it is written (a queued deferred
snapshot holds its stop's host copies until it runs). `MemoryWriter` keeps them for the
`CaseResult` (library use, tests, a result sent back from a remote worker); a writer that
streams them to a file (the case file of ``warpdfc run``: `warpdfc.study.output.CaseFileWriter`)
hands an empty `CaseResult.fields` back instead. The time series and wall records of the
snapshots (a few numbers each) stay in the `CaseResult`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class FieldSpec:
    """One per-particle output field: `name` (``output.fields``), its `units` and `long_name`,
    and its `components` per particle (3 for a vector, 4 for a quaternion)."""

    name: str
    units: str
    long_name: str
    components: int


class SnapshotWriter(Protocol):
    """What a `World` needs of its writer, in the order it calls it."""

    def open(self, specs: list[FieldSpec], n_particles: int) -> None:
        """Before the first snapshot: the fields each snapshot holds, and the particle count."""

    def write(self, snapshot: dict[str, np.ndarray]) -> None:
        """One snapshot: field name -> (n_particles, components) float64 (NaN where a particle is
        not inserted). The writer may keep the arrays; the world makes new ones each time."""

    def fields(self) -> dict[str, np.ndarray]:
        """After the run: `CaseResult.fields` (name -> (T, n_particles, components)), or an
        empty dict where the snapshots went elsewhere."""


class MemoryWriter:
    """Keeps every snapshot in memory; `fields` stacks them (the writer of library use)."""

    def __init__(self):
        self.snapshots: dict[str, list] = {}

    def open(self, specs: list[FieldSpec], n_particles: int) -> None:
        self.snapshots = {spec.name: [] for spec in specs}

    def write(self, snapshot: dict[str, np.ndarray]) -> None:
        for name, values in snapshot.items():
            self.snapshots[name].append(values)

    def fields(self) -> dict[str, np.ndarray]:
        return {name: np.stack(values) for name, values in self.snapshots.items()}
