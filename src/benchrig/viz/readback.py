"""Read an .rrd back as plain Python: which entities it holds, and each component's rows.

For tests and checks (``rerun.chunk.RrdReader`` underneath): ``read_rrd(path)`` gathers every
chunk of the first recording; ``rows(entity, "Scalars:scalars")`` gives (log time ns, value)
pairs sorted by time, static rows under ``static(entity, component)``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
from rerun.chunk import RrdReader

from benchrig.viz.paths import TIMELINE

_CONTROL_PREFIX = "rerun.controls"


@dataclass
class RrdContents:
    """The temporal and static rows of one recording, by entity and component."""

    temporal: dict[str, dict[str, list[tuple[int, Any]]]] = field(default_factory=dict)
    static_rows: dict[str, dict[str, list[Any]]] = field(default_factory=dict)
    blueprints: int = 0

    @property
    def entities(self) -> set[str]:
        """Every entity with data, static or temporal (the SDK's own ``/__...`` excepted)."""
        names = set(self.temporal) | set(self.static_rows)
        return {name for name in names if not name.startswith("/__")}

    def components(self, entity: str) -> set[str]:
        """Component columns of an entity (e.g. ``Points2D:positions``)."""
        return set(self.temporal.get(entity, {})) | set(self.static_rows.get(entity, {}))

    def rows(self, entity: str, component: str) -> list[tuple[int, Any]]:
        """(log time ns, value) of one temporal component, sorted by time (stable). A value is
        the row's list of instances; an empty list is a row that clears (or breaks a line)."""
        found = self.temporal.get(entity, {}).get(component, [])
        return sorted(found, key=lambda row: row[0])

    def static(self, entity: str, component: str) -> list[Any]:
        """Values of one static component (the last one logged wins in the viewer)."""
        return self.static_rows.get(entity, {}).get(component, [])


def _time_values(column: pa.ChunkedArray | pa.Array) -> list[int]:
    return [int(v) for v in column.cast(pa.int64()).to_pylist()]


def _component_names(names: Iterable[str]) -> list[str]:
    return [n for n in names if not n.startswith(_CONTROL_PREFIX) and ":" in n]


def _add_static(contents: RrdContents, entity: str, batch: pa.RecordBatch) -> None:
    target = contents.static_rows.setdefault(entity, {})
    for name in _component_names(batch.schema.names):
        target.setdefault(name, []).extend(batch.column(name).to_pylist())


def _add_temporal(contents: RrdContents, entity: str, batch: pa.RecordBatch, timeline: str) -> None:
    times = _time_values(batch.column(timeline))
    per_entity = contents.temporal.setdefault(entity, {})
    for name in _component_names(batch.schema.names):
        values = batch.column(name).to_pylist()
        rows = per_entity.setdefault(name, [])
        rows.extend((t, v) for t, v in zip(times, values, strict=True) if v is not None)


def read_rrd(path: str | os.PathLike[str], timeline: str = TIMELINE) -> RrdContents:
    """Every chunk of the first recording in ``path``; rows without ``timeline`` count as
    static only when the chunk is static (temporal chunks on other timelines are skipped)."""
    reader = RrdReader(Path(path))
    contents = RrdContents(blueprints=len(reader.blueprints()))
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        if chunk.is_static:
            _add_static(contents, chunk.entity_path, batch)
        elif timeline in batch.schema.names:
            _add_temporal(contents, chunk.entity_path, batch, timeline)
    return contents
