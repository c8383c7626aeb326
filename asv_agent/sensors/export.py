"""Samples out of the store: CSV for spreadsheets, GeoJSON for GIS."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable

from asv_agent.sensors.store import COLUMNS, Sample


def samples_csv(samples: Iterable[Sample]) -> str:
    """One row per reading, with every column of the store."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for sample in samples:
        writer.writerow(["" if v is None else v for v in (getattr(sample, c) for c in COLUMNS)])
    return buffer.getvalue()


def samples_geojson(samples: Iterable[Sample]) -> str:
    """A FeatureCollection with one Point per sampled waypoint, its sensor values as properties."""
    grouped: dict[tuple[str, int], dict] = {}
    for s in samples:
        key = (s.mission_id, s.step)
        feature = grouped.setdefault(
            key,
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [s.lon_deg, s.lat_deg]},
                "properties": {
                    "mission_id": s.mission_id,
                    "step": s.step,
                    "row": s.row,
                    "col": s.col,
                    "time_unix_s": s.time_unix_s,
                    "time_source": s.time_source,
                },
            },
        )
        feature["properties"][s.sensor] = s.value
    collection = {"type": "FeatureCollection", "features": list(grouped.values())}
    return json.dumps(collection, indent=1)
